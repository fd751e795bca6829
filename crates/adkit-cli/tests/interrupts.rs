//! The real `adkit` binary when its `--out` folder is wrong: `montecarlo
//! merge` refuses an `--out` that overlaps an input; an unwritable folder
//! is named (not adkit's probe).

use std::path::Path;
use std::process::{Command, Output};

fn adkit(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_adkit"))
        .args(args)
        .output()
        .expect("run adkit")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file of `dir` (a flat folder) with its bytes.
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

#[test]
fn merge_refuses_an_out_folder_that_overlaps_an_input() {
    let d = tempfile::tempdir().unwrap();
    let base = [
        "montecarlo",
        "--runs",
        "8",
        "--set",
        "montecarlo.orbits=1",
        "--quiet",
    ];
    let mut dirs = Vec::new();
    for k in 0..2 {
        let dir = d.path().join(format!("s{k}"));
        let shard = format!("{k}/2");
        let mut a = base.to_vec();
        a.extend(["--shard", &shard, "--out", dir.to_str().unwrap()]);
        let o = adkit(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        dirs.push(dir);
    }
    let (s0, s1) = (dirs[0].to_str().unwrap(), dirs[1].to_str().unwrap());
    let before = contents(&dirs[0]);
    let link = d.path().join("link");
    std::os::unix::fs::symlink(&dirs[0], &link).unwrap();
    let spelled = |rest: &str| d.path().join(rest).display().to_string();
    for (out, how, input) in [
        (s0.to_string(), "is", s0),
        (s1.to_string(), "is", s1),
        // Other spellings of the same folder.
        (spelled("./s0"), "is", s0),
        (spelled("not-yet/../s0"), "is", s0),
        (spelled("link"), "is", s0),
        // A folder that holds the inputs, and one inside an input.
        (d.path().display().to_string(), "contains", s0),
        (spelled("s1/merged"), "lies inside", s1),
        (spelled("link/new/deeper"), "lies inside", s0),
    ] {
        for force in [false, true] {
            let mut a = vec!["montecarlo", "merge", s0, s1, "--quiet", "--out", &out];
            if force {
                a.push("--force");
            }
            let o = adkit(&a);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{a:?}: {e}");
            assert!(
                e.contains(&format!("--out {out}:"))
                    && e.contains(&format!("it {how} the input folder {input}")),
                "{a:?}: {e}"
            );
            assert_eq!(e.lines().count(), 1, "{e}");
            assert!(o.stdout.is_empty());
        }
    }
    assert_eq!(contents(&dirs[0]), before, "the shard is untouched");
    assert!(!d.path().join("not-yet").exists() && !d.path().join("s1/merged").exists());
    // A folder apart from them is written.
    let merged = d.path().join("merged");
    let o = adkit(&[
        "montecarlo",
        "merge",
        s0,
        s1,
        "--quiet",
        "--out",
        merged.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(merged.join("stats.json").is_file());
}

#[test]
fn an_unwritable_output_folder_is_named_not_the_probe() {
    // Root writes through permission bits; sysfs refuses new folders even to
    // root (EPERM). Skipped where /sys is absent or lets one be made.
    let sys = Path::new("/sys");
    let probe = sys.join("adkit-test-probe");
    if !sys.is_dir() || std::fs::create_dir(&probe).is_ok() {
        let _ = std::fs::remove_dir(&probe);
        eprintln!("skipped: /sys is absent or writable here");
        return;
    }
    for out in ["/sys/adkit-test-out", "/sys/adkit-test-out/deeper"] {
        let o = adkit(&["keepout", "--out", out]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert!(
            e.contains(&format!(
                "cannot write output folder {out}: cannot create a folder in /sys: "
            )),
            "{e}"
        );
        assert!(e.contains("os error"), "{e}");
        assert!(!e.contains(".adkit-probe-"), "{e}");
        assert!(o.stdout.is_empty());
    }
}
