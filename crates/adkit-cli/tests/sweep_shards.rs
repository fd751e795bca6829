//! `adkit sweep --shard K/N --out DIR` and `adkit sweep merge DIR...`: the
//! merged sweep is byte for byte one run's (table, --json, every --out
//! file), and the merge refuses incomplete, inconsistent, duplicated and
//! edited sets and an --out among its inputs (exit 2, one line naming the
//! folder).

use std::path::{Path, PathBuf};

mod common;
use common::{adkit, stderr};

/// The tiny sweep of these tests: quick covariance and keep-out scan.
const QUICK: [&str; 4] = ["--set", "covariance.orbits=2", "--set", "keepout.step_s=20"];

/// Four designs (a 2 x 2 grid), two of them error rows (a negative ARW).
const SPEC4: &str = "[sweep]\n[sweep.keys]\n\"gyro.arw_deg_per_sqrt_s_3sigma\" = [2.9e-6, -1.0]\n\"trackers.ST1.sun_keepout_deg\" = { from = 25.0, to = 35.0, count = 2 }\n";

/// Two designs.
const SPEC2: &str = "[sweep]\n[sweep.keys]\n\"trackers.ST1.sun_keepout_deg\" = [25.0, 35.0]\n";

fn ok(args: &[&str]) -> Vec<u8> {
    let o = adkit(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    o.stdout
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Every file of a folder (hidden ones too), name to bytes, sorted.
fn folder(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// Runs shard `k/n` of `spec` into `dir`, with `extra` arguments.
fn shard(spec: &str, k: u64, n: u64, dir: &Path, extra: &[&str]) -> PathBuf {
    let kn = format!("{k}/{n}");
    let mut a = vec!["sweep", spec, "--quiet", "--shard", &kn, "--out", s(dir)];
    a.extend(QUICK);
    a.extend(extra);
    ok(&a);
    dir.to_path_buf()
}

#[test]
fn merged_shards_are_one_run_byte_for_byte() {
    let d = tempfile::tempdir().unwrap();
    let spec = d.path().join("spec.toml");
    std::fs::write(&spec, SPEC4).unwrap();
    let spec = s(&spec);
    // One run: its table, its JSON and its folder.
    let single = d.path().join("single");
    let mut a = vec!["sweep", spec, "--quiet", "--out", s(&single)];
    a.extend(QUICK);
    let text = ok(&a);
    let json = std::fs::read(single.join("sweep.json")).unwrap();
    let rows: serde_json::Value = serde_json::from_slice(&json).unwrap();
    assert_eq!(rows.as_array().unwrap().len(), 4);
    assert!(rows[2]["error"].as_str().unwrap().contains("-1"), "{rows}");
    let mut a = vec!["sweep", spec, "--quiet", "--json"];
    a.extend(QUICK);
    assert_eq!(ok(&a), json, "--json prints sweep.json");
    // N = 3 (shards of 2, 1 and 1 designs) and N = 5 (shard 4 holds none).
    for n in [3u64, 5] {
        let dirs: Vec<PathBuf> = (0..n)
            .map(|k| shard(spec, k, n, &d.path().join(format!("n{n}-{k}")), &[]))
            .collect();
        let rows: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dirs[0].join("rows.json")).unwrap())
                .unwrap();
        let index: Vec<u64> = rows
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r["index"].as_u64().unwrap())
            .collect();
        assert_eq!(index, if n == 3 { vec![0, 3] } else { vec![0] });
        // Any order.
        let merged = d.path().join(format!("merged{n}"));
        let mut a = vec!["sweep", "merge"];
        a.extend(dirs.iter().rev().map(|p| s(p)));
        a.extend(["--out", s(&merged)]);
        assert_eq!(ok(&a), text, "N = {n}: the text table");
        assert_eq!(
            folder(&merged),
            folder(&single),
            "N = {n}: every --out file"
        );
        let mut a = vec!["sweep", "merge", "--json"];
        a.extend(dirs.iter().map(|p| s(p)));
        assert_eq!(ok(&a), json, "N = {n}: --json");
    }
    // One shard of one is a shard folder too, and merges alone.
    let one = shard(spec, 0, 1, &d.path().join("one"), &[]);
    assert!(one.join("shard.json").is_file() && !one.join("sweep.csv").exists());
    assert_eq!(ok(&["sweep", "merge", s(&one)]), text);
    // The spec of a scenario's [sweep], not a file.
    let sc = d.path().join("scenario.toml");
    std::fs::write(
        &sc,
        format!("{}\n{SPEC2}", adkit::scenario::DEFAULT_SCENARIO_TOML),
    )
    .unwrap();
    let mut a = vec!["sweep", "--quiet", "--scenario", s(&sc)];
    a.extend(QUICK);
    let text2 = ok(&a);
    let dirs: Vec<PathBuf> = (0..2)
        .map(|k| {
            let dir = d.path().join(format!("sc{k}"));
            let kn = format!("{k}/2");
            let mut a = vec!["sweep", "--quiet", "--scenario", s(&sc), "--shard", &kn];
            a.extend(["--out", s(&dir)]);
            a.extend(QUICK);
            ok(&a);
            dir
        })
        .collect();
    assert_eq!(ok(&["sweep", "merge", s(&dirs[1]), s(&dirs[0])]), text2);
}

/// Expects `adkit ARGS` to fail as bad input, with one line holding every
/// needle.
fn refused(args: &[&str], needles: &[&str]) {
    let o = adkit(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    for x in needles {
        assert!(e.contains(x), "expected {x:?} in: {e}");
    }
}

/// Copies a shard folder's files (not its manifest) into `to`.
fn copy_shard(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for f in ["rows.json", "spec.json", "scenario.toml", "shard.json"] {
        std::fs::copy(from.join(f), to.join(f)).unwrap();
    }
}

#[test]
fn the_merge_refuses_sets_that_are_not_one_sweep() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name);
    std::fs::write(p("spec.toml"), SPEC2).unwrap();
    let spec = s(&p("spec.toml")).to_string();
    let spec = spec.as_str();
    let a: Vec<PathBuf> = (0..2)
        .map(|k| shard(spec, k, 2, &p(&format!("a{k}")), &[]))
        .collect();
    let merge = |dirs: &[&Path], extra: &[&str], needles: &[&str]| {
        let mut args = vec!["sweep", "merge"];
        args.extend(dirs.iter().map(|p| s(p)));
        args.extend(extra);
        refused(&args, needles);
    };
    // Incomplete, duplicated, another N.
    merge(
        &[&a[1]],
        &[],
        &["refusing to merge", "1 of 2 shards", "missing: 0/2"],
    );
    merge(
        &[&a[0], &a[1], &a[0]],
        &[],
        &[s(&a[0]), "shard 0/2", "given twice"],
    );
    let b = shard(spec, 1, 3, &p("b1of3"), &[]);
    merge(&[&a[0], &b], &[], &[s(&b), "shard 1/3", "shard 0/2"]);
    // Another spec (same design count), scenario, scenario file, --set.
    std::fs::write(
        p("other.toml"),
        SPEC2.replace("[25.0, 35.0]", "[25.0, 36.0]"),
    )
    .unwrap();
    let c = shard(s(&p("other.toml")), 1, 2, &p("spec1"), &[]);
    merge(&[&a[0], &c], &[], &[s(&c), "different sweep spec"]);
    // The same spec from another file is the same spec.
    std::fs::copy(p("spec.toml"), p("copy.toml")).unwrap();
    let same = shard(s(&p("copy.toml")), 1, 2, &p("copy1"), &[]);
    ok(&["sweep", "merge", s(&a[0]), s(&same)]);
    let sc = p("scenario.toml");
    std::fs::write(&sc, adkit::scenario::DEFAULT_SCENARIO_TOML).unwrap();
    let s0 = shard(spec, 0, 2, &p("sc0"), &["--scenario", s(&sc)]);
    std::fs::write(
        &sc,
        format!("{}\n# edited\n", adkit::scenario::DEFAULT_SCENARIO_TOML),
    )
    .unwrap();
    let s1 = shard(spec, 1, 2, &p("sc1"), &["--scenario", s(&sc)]);
    merge(&[&s0, &s1], &[], &[s(&s1), "different scenario", s(&s0)]);
    std::fs::write(p("moved.toml"), adkit::scenario::DEFAULT_SCENARIO_TOML).unwrap();
    let m1 = shard(
        spec,
        1,
        2,
        &p("moved1"),
        &["--scenario", s(&p("moved.toml"))],
    );
    merge(
        &[&s0, &m1],
        &[],
        &[
            s(&m1),
            "moved.toml",
            "scenario.toml",
            "error rows name the file",
        ],
    );
    let e1 = shard(
        spec,
        1,
        2,
        &p("set1"),
        &["--set", "gyro.arw_deg_per_sqrt_s_3sigma=1e-5"],
    );
    merge(
        &[&a[0], &e1],
        &[],
        &[
            s(&e1),
            "--set gyro.arw_deg_per_sqrt_s_3sigma=1e-5",
            s(&a[0]),
        ],
    );
    // Edited files: the digests.
    let n = std::sync::atomic::AtomicUsize::new(0);
    let edited = |file: &str, edit: &dyn Fn(String) -> String| {
        let to = p(&format!(
            "t{}",
            n.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        ));
        copy_shard(&a[1], &to);
        let text = std::fs::read_to_string(to.join(file)).unwrap();
        let new = edit(text.clone());
        assert_ne!(new, text, "{file} edited");
        std::fs::write(to.join(file), new).unwrap();
        to
    };
    let t = edited("rows.json", &|t| {
        t.replacen("\"passed\":true", "\"passed\":false", 1)
    });
    merge(
        &[&a[0], &t],
        &[],
        &[
            s(&t.join("rows.json")),
            "edited after the run",
            "rows_sha256",
        ],
    );
    let t = edited("spec.json", &|t| t.replacen("35.0", "34.0", 1));
    merge(
        &[&a[0], &t],
        &[],
        &["spec.json", "edited after the run", "spec_sha256"],
    );
    let t = edited("scenario.toml", &|t| t + "# x\n");
    merge(
        &[&a[0], &t],
        &[],
        &["scenario.toml", "edited after the run"],
    );
    let t = edited("shard.json", &|t| {
        t.replace("keepout.step_s=20", "keepout.step_s=30")
    });
    merge(
        &[&a[0], &t],
        &[],
        &[s(&t.join("shard.json")), "edited after the run"],
    );
    let t = edited("shard.json", &|t| t.replace("\"shard\": 1", "\"shard\": 0"));
    merge(&[&a[0], &t], &[], &["shard.json", "edited after the run"]);
    let t = edited("shard.json", &|t| t.replace("\"shard\": 1", "\"shard\": 2"));
    merge(
        &[&a[0], &t],
        &[],
        &["shard.json", "shard = 2", "below shard_count"],
    );
    let t = edited("shard.json", &|t| {
        t.replace("adkit-sweep-shard-v1", "adkit-montecarlo-shard-v1")
    });
    merge(
        &[&a[0], &t],
        &[],
        &[
            "shard.json",
            "adkit-montecarlo-shard-v1",
            "adkit sweep --shard",
        ],
    );
    std::fs::remove_file(t.join("rows.json")).unwrap();
    std::fs::write(
        t.join("shard.json"),
        std::fs::read_to_string(a[1].join("shard.json")).unwrap(),
    )
    .unwrap();
    merge(&[&a[0], &t], &[], &[s(&t), "rows.json", "shard folder"]);
    // Not a shard folder at all.
    merge(&[&a[0], d.path()], &[], &["shard.json", "shard folder"]);
    // An --out that is, holds or lies inside an input, --force or not.
    for (out, how) in [
        (a[0].clone(), "is the input folder"),
        (a[1].join("merged"), "lies inside the input folder"),
        (d.path().to_path_buf(), "contains the input folder"),
    ] {
        for force in [false, true] {
            let mut extra = vec!["--out", s(&out)];
            if force {
                extra.push("--force");
            }
            merge(&[&a[0], &a[1]], &extra, &[how, "--out"]);
        }
    }
    assert!(a[0].join("rows.json").is_file());
    // --shard's own checks, before any work.
    refused(&["sweep", spec, "--shard", "1/2"], &["--shard needs --out"]);
    refused(
        &[
            "sweep",
            spec,
            "--shard",
            "1/2",
            "--json",
            "--out",
            s(&p("x")),
        ],
        &["--json with --shard"],
    );
    for bad in ["2/2", "a", "1/0"] {
        refused(
            &["sweep", spec, "--shard", bad, "--out", s(&p("x"))],
            &["--shard", "K/N"],
        );
    }
    assert!(!p("x").exists());
}
