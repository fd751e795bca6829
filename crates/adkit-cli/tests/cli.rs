//! The real `adkit` binary: outputs, exit codes and bad-input messages.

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

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

const DEFAULT: &str = adkit::scenario::DEFAULT_SCENARIO_TOML;

#[test]
fn keepout_default_prints_tables_and_verdicts() {
    let o = adkit(&["keepout"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8(o.stdout).unwrap();
    assert!(s.contains("Minimum Sun angle of ST1"));
    assert!(s.contains("Minimum Sun angle of ST2"));
    assert!(s.contains("roll+30"));
    assert!(s.contains("ST1: Sun keep-out 30.0 deg: FAIL"));
    assert!(s.contains("Earth-limb keep-out 20.0 deg: PASS"));
}

#[test]
fn keepout_json_has_the_documented_keys() {
    let o = adkit(&["keepout", "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2 * 5 * 3);
    for c in cases {
        for k in [
            "tracker",
            "attitude",
            "season",
            "min_sun_angle_deg",
            "min_earth_limb_angle_deg",
            "sun_keepout_ok",
            "earth_keepout_ok",
            "violations",
        ] {
            assert!(c.get(k).is_some(), "missing {k}");
        }
        for v in c["violations"].as_array().unwrap() {
            assert!(v["start_s"].is_f64() && v["end_s"].is_f64() && v["body"].is_string());
        }
    }
    let fail = cases
        .iter()
        .find(|c| c["tracker"] == "ST2" && c["attitude"] == "roll+30" && c["season"] == "winter")
        .unwrap();
    assert_eq!(fail["sun_keepout_ok"], false);
    assert!(!fail["violations"].as_array().unwrap().is_empty());
}

#[test]
fn keepout_out_writes_csv_and_figures() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("ko");
    let o = adkit(&[
        "keepout",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "keepout.step_s=5",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let png = std::fs::read(out.join("sun_angle.png")).unwrap();
    assert_eq!(&png[..4], b"\x89PNG");
    let svg = std::fs::read_to_string(out.join("sun_angle.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("ST2"));
    let csv = std::fs::read_to_string(out.join("keepout_roll+30_winter.csv")).unwrap();
    assert!(csv
        .lines()
        .any(|l| l.starts_with("time_s,latitude_deg,ST1_sun_angle_deg")));
    // No staging folder is left behind.
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
}

#[test]
fn scenario_show_round_trips_and_check_accepts_it() {
    let d = tempfile::tempdir().unwrap();
    let o = adkit(&["scenario", "show", "--set", "orbit.altitude_km=700"]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("altitude_km = 700") && text.contains("# Circular sun-synchronous orbit.")
    );
    let p = write(d.path(), "s.toml", &text);
    let o = adkit(&["scenario", "check", &p]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("ok"));
}

/// Runs a failing command: exit code 2, a one-line message containing
/// every needle, and nothing written to `out`.
fn expect_input_error(args: &[&str], needles: &[&str]) {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    let mut a: Vec<&str> = args.to_vec();
    let out_s = out.to_str().unwrap().to_string();
    if a[0] == "keepout" {
        a.extend(["--out", &out_s]);
    }
    let o = adkit(&a);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    for n in needles {
        assert!(e.contains(n), "{args:?}: expected {n:?} in {e}");
    }
    assert!(!e.contains("panicked"));
    assert!(!out.exists(), "nothing written");
    assert!(o.stdout.is_empty());
}

#[test]
fn bad_input_is_refused_clearly() {
    let d = tempfile::tempdir().unwrap();
    let f = |name: &str, text: &str| write(d.path(), name, text);
    expect_input_error(
        &["keepout", "--scenario", "/nonexistent/s.toml"],
        &["cannot read scenario file", "/nonexistent/s.toml"],
    );
    let p = f("syntax.toml", "name = \"x\"\n[orbit\n");
    expect_input_error(
        &["keepout", "--scenario", &p],
        &["syntax.toml:2:", "syntax"],
    );
    let p = f("typo.toml", &DEFAULT.replace("ltan_hours", "ltan_hour"));
    expect_input_error(
        &["keepout", "--scenario", &p],
        &["typo.toml", "orbit.ltan_hour", "did you mean `ltan_hours`"],
    );
    let p = f(
        "type.toml",
        &DEFAULT.replace("altitude_km = 685.0", "altitude_km = true"),
    );
    expect_input_error(
        &["keepout", "--scenario", &p],
        &["orbit.altitude_km", "invalid type"],
    );
    let p = f(
        "nan.toml",
        &DEFAULT.replace("altitude_km = 685.0", "altitude_km = nan"),
    );
    expect_input_error(
        &["keepout", "--scenario", &p],
        &["orbit.altitude_km", "NaN", "finite"],
    );
    let p = f(
        "zero.toml",
        &DEFAULT.replace("[-0.5, -0.5, -0.5]", "[0, 0, 0]"),
    );
    expect_input_error(
        &["keepout", "--scenario", &p],
        &["trackers.ST2.boresight_body", "non-zero"],
    );
    expect_input_error(
        &["keepout", "--set", "trackers.ST1.sun_keepout_deg=200"],
        &["trackers.ST1.sun_keepout_deg", "200", "0 to 180"],
    );
    expect_input_error(
        &["keepout", "--set", "orbit.altitude_km=100"],
        &["orbit.altitude_km", "150 to 50000 km"],
    );
    expect_input_error(
        &["keepout", "--set", "orbit.inclination_deg=-3"],
        &["orbit.inclination_deg", "0 to 180"],
    );
    let p = f(
        "dup.toml",
        &DEFAULT.replace("name = \"ST2\"", "name = \"ST1\""),
    );
    expect_input_error(&["keepout", "--scenario", &p], &["duplicate name"]);
    let p = f(
        "none.toml",
        &DEFAULT[..DEFAULT.find("[[trackers]]").unwrap()],
    );
    expect_input_error(&["keepout", "--scenario", &p], &["trackers"]);
    expect_input_error(
        &["keepout", "--set", "keepout.figure_season=autumn"],
        &["keepout.figure_season", "autumn", "equinox, summer, winter"],
    );
    expect_input_error(
        &["keepout", "--set", "orbit.altitude=700"],
        &[
            "--set orbit.altitude=700",
            "no key",
            "did you mean `altitude_km`",
        ],
    );
    expect_input_error(
        &["scenario", "check", "/nonexistent.toml"],
        &["cannot read"],
    );
}

#[test]
fn unwritable_output_folder_is_an_input_error() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("plain-file");
    std::fs::write(&file, "x").unwrap();
    let target = file.join("sub");
    let o = adkit(&["keepout", "--out", target.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("output folder"));
    assert!(
        o.stdout.is_empty(),
        "no results printed when the folder fails"
    );
}

#[test]
fn covariance_json_has_the_documented_keys() {
    let o = adkit(&["covariance", "--json", "--set", "covariance.orbits=3"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cases = v["cases"].as_array().unwrap();
    let names: Vec<_> = cases.iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["no-gap", "lunar-gap"]);
    for c in cases {
        for k in [
            "attitude_3sigma_arcsec",
            "drift_3sigma_deg_per_hr",
            "peak_attitude_3sigma_arcsec",
            "peak_drift_3sigma_deg_per_hr",
            "filter_attitude_3sigma_arcsec",
            "filter_drift_3sigma_deg_per_hr",
        ] {
            let a = c[k].as_array().unwrap_or_else(|| panic!("{k}"));
            assert_eq!(a.len(), 3);
            assert!(a.iter().all(|x| x.as_f64().unwrap() > 0.0));
        }
        let b = c["budget"].as_object().unwrap();
        assert!(
            b.contains_key("tracker_bias")
                && b.contains_key("tracker_noise")
                && b.contains_key("angle_random_walk")
        );
    }
}

#[test]
fn covariance_text_and_out() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("cov");
    let o = adkit(&[
        "covariance",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "covariance.orbits=3",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8(o.stdout).unwrap();
    assert!(
        s.contains("Case no-gap") && s.contains("Case lunar-gap") && s.contains("error budget")
    );
    for f in [
        "fig4_attitude_lunar-gap.png",
        "fig5_drift_lunar-gap.svg",
        "covariance_no-gap.csv",
        "covariance.json",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
}

#[test]
fn covariance_bad_input() {
    let e = |sets: &[&str], needles: &[&str]| {
        let mut a = vec!["covariance"];
        for s in sets {
            a.push("--set");
            a.push(s);
        }
        expect_input_error(&a, needles);
    };
    e(
        &["gyro.arw_deg_per_sqrt_s_3sigma=-1"],
        &["gyro.arw_deg_per_sqrt_s_3sigma", "-1", "0 or more"],
    );
    e(
        &["fused_measurement.nea_arcsec_3sigma=nan"],
        &["fused_measurement.nea_arcsec_3sigma", "finite"],
    );
    e(
        &["filter.update_interval_s=10.25"],
        &[
            "filter.update_interval_s",
            "whole multiple",
            "fused_measurement.sample_period_s",
        ],
    );
    e(
        &["fused_measurement.sample_period_s=0.3"],
        &[
            "fused_measurement.sample_period_s",
            "whole multiple",
            "gyro.sample_period_s",
        ],
    );
    e(
        &["covariance.cases.lunar-gap.outages.0.duration_min=50"],
        &["duration_min", "fill the whole orbit"],
    );
    e(
        &["covariance.orbits=0.001"],
        &["covariance.orbits", "shorter than one update"],
    );
    e(
        &["filter.measurement=both"],
        &["filter.measurement", "fused", "per-tracker"],
    );
}

#[test]
fn ephem_json_and_errors() {
    // Vallado Example 5-1 (2 April 2006 0h UTC): the Sun's unit vector
    // from the example's r = [146 186 212, 28 788 976, 12 481 064] km.
    let o = adkit(&["ephem", "--epoch", "2006-04-02T00:00:00 UTC", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let r = [146_186_212.0f64, 28_788_976.0, 12_481_064.0];
    let n = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    for i in 0..3 {
        assert!((v["sun_eci"][i].as_f64().unwrap() - r[i] / n).abs() < 2e-4);
    }
    assert!(v["epoch"].is_string() && v["moon_eci"].as_array().unwrap().len() == 3);
    let o = adkit(&[
        "ephem",
        "--epoch",
        "2026-01-01",
        "--count",
        "5",
        "--step",
        "6h",
        "--json",
    ]);
    assert_eq!(
        serde_json::from_slice::<serde_json::Value>(&o.stdout)
            .unwrap()
            .as_array()
            .unwrap()
            .len(),
        5
    );
    for (args, needle) in [
        (vec!["ephem", "--epoch", "2026-13-01"], "cannot parse epoch"),
        (vec!["ephem", "--epoch", "2300-01-01"], "outside the range"),
        (
            vec![
                "ephem",
                "--epoch",
                "2026-01-01",
                "--count",
                "3",
                "--step",
                "0",
            ],
            "greater than zero",
        ),
        (
            vec!["ephem", "--epoch", "2026-01-01", "--count", "0"],
            "at least 1",
        ),
    ] {
        let o = adkit(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn report_is_atomic_and_refuses_foreign_folders() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("rep");
    fn args(o: &str) -> Vec<&str> {
        vec![
            "report",
            "--out",
            o,
            "--quiet",
            "--runs",
            "0",
            "--set",
            "covariance.orbits=2",
            "--set",
            "keepout.step_s=10",
            "--set",
            "mission.duration_days=1",
        ]
    }
    let o = adkit(&args(out.to_str().unwrap()));
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "index.html",
        "report.md",
        "results.json",
        "fig3_sun_angle.png",
        "fig4_attitude_lunar-gap.png",
        "covariance_no-gap.csv",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("id=\"verdicts\""));
    for fetch in [
        "src=\"http",
        "href=\"http",
        "<link",
        "<script",
        "url(http",
        "@import",
    ] {
        assert!(!html.contains(fetch), "self-contained: {fetch}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert!(v["keepout"]["cases"].is_array() && v["covariance"]["cases"].is_array());
    assert!(
        v["mission"]["timeline"]["trackers"].is_array(),
        "the dated study is in the report"
    );
    // Running again replaces our own report.
    let o = adkit(&args(out.to_str().unwrap()));
    assert!(o.status.success(), "{}", stderr(&o));
    // A folder with other files is refused without --force, untouched.
    let foreign = d.path().join("foreign");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("thesis.tex"), "x").unwrap();
    let o = adkit(&args(foreign.to_str().unwrap()));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert!(foreign.join("thesis.tex").exists() && !foreign.join("index.html").exists());
    let mut a = args(foreign.to_str().unwrap());
    a.push("--force");
    assert!(adkit(&a).status.success());
    assert!(foreign.join("index.html").exists() && !foreign.join("thesis.tex").exists());
    // An analysis error writes nothing.
    let bad = d.path().join("bad");
    let o = adkit(&[
        "report",
        "--out",
        bad.to_str().unwrap(),
        "--set",
        "orbit.altitude_km=-5",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!bad.exists());
    // No staging folders are left behind.
    assert!(std::fs::read_dir(d.path()).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .starts_with('.')));
}

#[test]
fn dated_keepout_and_mission() {
    let o = adkit(&[
        "keepout",
        "--start",
        "2026-04-10T00:00:00 UTC",
        "--end",
        "2026-04-12T00:00:00 UTC",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["trackers"].as_array().unwrap().len(), 2);
    assert!(v["all_blind"]["intervals"].is_array());
    let moon = &v["trackers"][1]["bodies"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["body"] == "moon")
        .unwrap()["intervals"];
    assert!(
        !moon.as_array().unwrap().is_empty(),
        "ST2 meets the Moon in this window"
    );
    let o = adkit(&[
        "mission",
        "--set",
        "mission.duration_days=3",
        "--set",
        "mission.start=2026-04-10T00:00:00 UTC",
        "--set",
        "covariance.orbits=3",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8(o.stdout).unwrap();
    assert!(
        s.contains("Worst single-tracker Moon outage") && s.contains("paper's assumed gaps"),
        "{s}"
    );
}

#[test]
fn dated_bad_input() {
    let e = |args: &[&str], needles: &[&str]| {
        let o = adkit(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: {n:?} not in {err}");
        }
        assert!(!err.contains("panicked"));
    };
    e(
        &["keepout", "--start", "2026-02-30", "--end", "2026-03-02"],
        &["--start", "cannot parse epoch"],
    );
    e(
        &["keepout", "--start", "2026-03-02", "--end", "2026-03-01"],
        &["empty or reversed"],
    );
    e(
        &["keepout", "--start", "2026-03-02", "--end", "2026-03-02"],
        &["empty or reversed"],
    );
    e(
        &[
            "keepout",
            "--start",
            "2026-03-01",
            "--end",
            "2026-03-02",
            "--step",
            "0",
        ],
        &["--step 0"],
    );
    e(
        &["keepout", "--start", "2140-01-01", "--end", "2140-01-02"],
        &["mission.start", "outside the range"],
    );
    // ISS TLE with its last checksum digit changed.
    let l1 = "1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927";
    let l2 = "2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563538";
    e(
        &[
            "mission",
            "--set",
            &format!("mission.tle=[\"{l1}\", \"{l2}\"]"),
        ],
        &["mission.tle", "checksum"],
    );
    let short = &l1[..60];
    e(
        &[
            "mission",
            "--set",
            &format!("mission.tle=[\"{short}\", \"{l2}\"]"),
        ],
        &["mission.tle"],
    );
}

#[test]
fn montecarlo_json_shards_and_merge() {
    let d = tempfile::tempdir().unwrap();
    let base = [
        "montecarlo",
        "--runs",
        "8",
        "--set",
        "montecarlo.orbits=1",
        "--quiet",
    ];
    let mut a = base.to_vec();
    a.push("--json");
    let o = adkit(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    let single = String::from_utf8(o.stdout.clone()).unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let c = &v["cases"][0];
    for k in [
        "attitude_3sigma_arcsec",
        "drift_3sigma_deg_per_hr",
        "predicted_attitude_3sigma_arcsec",
        "predicted_drift_3sigma_deg_per_hr",
    ] {
        assert_eq!(c[k].as_array().unwrap().len(), 3, "{k}");
    }
    assert_eq!(c["runs"], 8);
    assert_eq!(c["seed"], 1);
    assert!(c["nees"]["verdict"].is_string());
    // Two shards merged give the single-process result exactly.
    let mut dirs = Vec::new();
    for k in 0..2 {
        let dir = d.path().join(format!("shard{k}"));
        let shard = format!("{k}/2");
        let mut a = base.to_vec();
        a.extend(["--shard", &shard, "--out", dir.to_str().unwrap()]);
        assert!(adkit(&a).status.success());
        dirs.push(dir.to_str().unwrap().to_string());
    }
    let o = adkit(&[
        "montecarlo",
        "merge",
        &dirs[1],
        &dirs[0],
        "--json",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        String::from_utf8(o.stdout).unwrap(),
        single,
        "merged == single process, to the last digit"
    );
    // Refusals.
    let o = adkit(&["montecarlo", "merge", &dirs[0], &dirs[0]]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("refusing to merge"));
    let o = adkit(&["montecarlo", "merge", &dirs[0]]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("1 of 2 shards"));
    let other = d.path().join("other");
    let mut a = base.to_vec();
    a.extend([
        "--shard",
        "1/2",
        "--set",
        "gyro.arw_deg_per_sqrt_s_3sigma=1e-5",
        "--out",
        other.to_str().unwrap(),
    ]);
    assert!(adkit(&a).status.success());
    let o = adkit(&["montecarlo", "merge", &dirs[0], other.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("different scenario"), "{}", stderr(&o));
    for (args, needle) in [
        (vec!["montecarlo", "--runs", "2"], "at least 3 runs"),
        (vec!["montecarlo", "--shard", "2/2", "--out", "x"], "K/N"),
        (vec!["montecarlo", "--shard", "a"], "K/N"),
    ] {
        let o = adkit(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn examples_are_valid_and_the_paper_example_is_the_default() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let paper = std::fs::read_to_string(root.join("examples/paper/scenario.toml")).unwrap();
    assert_eq!(
        paper, DEFAULT,
        "examples/paper/scenario.toml is `adkit scenario show`"
    );
    for e in ["paper", "paper-fixed-placement", "low-grade", "filter"] {
        let p = root.join(format!("examples/{e}/scenario.toml"));
        let o = adkit(&["scenario", "check", p.to_str().unwrap()]);
        assert!(o.status.success(), "{e}: {}", stderr(&o));
    }
}

/// Copies a shard folder's three files into `to`.
fn copy_shard(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for f in ["stats.json", "scenario.toml", "shard.json"] {
        std::fs::copy(from.join(f), to.join(f)).unwrap();
    }
}

#[test]
fn montecarlo_merge_refuses_tampered_shards() {
    let d = tempfile::tempdir().unwrap();
    let base = [
        "montecarlo",
        "--runs",
        "6",
        "--set",
        "montecarlo.orbits=1",
        "--quiet",
    ];
    let shard = |spec: &str, name: &str, extra: &[&str]| {
        let dir = d.path().join(name);
        let mut a = base.to_vec();
        a.extend(["--shard", spec, "--out", dir.to_str().unwrap()]);
        a.extend(extra);
        let o = adkit(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        dir
    };
    let s3: Vec<_> = (0..3)
        .map(|k| shard(&format!("{k}/3"), &format!("s{k}of3"), &[]))
        .collect();
    let s2: Vec<_> = (0..2)
        .map(|k| shard(&format!("{k}/2"), &format!("s{k}of2"), &[]))
        .collect();
    let json = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let put = |p: &Path, v: &serde_json::Value| {
        std::fs::write(p, serde_json::to_string(v).unwrap() + "\n").unwrap()
    };
    let merge = |dirs: &[&Path], expect: &[&str]| {
        let mut a = vec!["montecarlo", "merge", "--quiet"];
        a.extend(dirs.iter().map(|p| p.to_str().unwrap()));
        let o = adkit(&a);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{expect:?}: {e}");
        assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
        for x in expect {
            assert!(e.contains(x), "expected {x:?} in: {e}");
        }
    };
    // The untampered sets merge.
    let ok = |dirs: &[&Path]| {
        let mut a = vec!["montecarlo", "merge", "--quiet"];
        a.extend(dirs.iter().map(|p| p.to_str().unwrap()));
        let o = adkit(&a);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    ok(&[&s3[0], &s3[1], &s3[2]]);
    ok(&[&s2[1], &s2[0]]);
    // An incomplete set.
    merge(&[&s3[0], &s3[2]], &["2 of 3 shards"]);
    let n = std::sync::atomic::AtomicUsize::new(0);
    // A copy of `from` with stats.json edited.
    let tampered = |from: &Path, edit: &dyn Fn(&mut serde_json::Value)| {
        let to = d.path().join(format!(
            "t{}",
            n.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        ));
        copy_shard(from, &to);
        let mut v = json(&to.join("stats.json"));
        edit(&mut v);
        put(&to.join("stats.json"), &v);
        to
    };
    // Shard list [1, 2] of 2 (it looked complete with shard 0... of nothing).
    let t = tampered(&s2[1], &|v| v["shards"] = serde_json::json!([1, 2]));
    merge(
        &[&t],
        &[
            t.to_str().unwrap(),
            "stats.json",
            "shards = [1, 2]",
            "not below shard_count 2",
        ],
    );
    // Shard index 5 of 3.
    let t = tampered(&s3[2], &|v| v["shards"] = serde_json::json!([5]));
    merge(
        &[&s3[0], &s3[1], &t],
        &["shards = [5]", "not below shard_count 3"],
    );
    // Run counts edited or zeroed.
    let t = tampered(&s3[1], &|v| v["runs"] = serde_json::json!(0));
    merge(&[&s3[0], &t, &s3[2]], &["runs = 0", "hold 2 runs"]);
    let t = tampered(&s3[1], &|v| {
        for e in v["epochs"].as_array_mut().unwrap() {
            e["count"] = serde_json::json!(0);
            e["updated"] = serde_json::json!(0);
        }
    });
    merge(&[&s3[0], &t, &s3[2]], &["epochs[0].count = 0"]);
    // Sums edited, or zeroed consistently with the counts: the digest.
    let t = tampered(&s3[1], &|v| {
        v["epochs"][0]["post"]["sum"][0] = serde_json::json!("12345");
    });
    merge(
        &[&s3[0], &t, &s3[2]],
        &[
            t.join("stats.json").to_str().unwrap(),
            "edited after the run",
            "stats_sha256",
        ],
    );
    // The epoch list shortened.
    let t = tampered(&s3[0], &|v| {
        v["epochs"].as_array_mut().unwrap().pop();
    });
    merge(
        &[&t, &s3[1], &s3[2]],
        &["stats.json", "edited after the run"],
    );
    // scenario.toml edited in every shard: the prediction would be made
    // from the edited file.
    let edited: Vec<_> = s2
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let to = d.path().join(format!("edited{k}"));
            copy_shard(s, &to);
            let doc = std::fs::read_to_string(to.join("scenario.toml")).unwrap();
            let doc = doc.replacen("[gyro]", "[gyro]\n# edited", 1);
            std::fs::write(to.join("scenario.toml"), doc).unwrap();
            to
        })
        .collect();
    merge(
        &[&edited[0], &edited[1]],
        &[
            edited[0].join("scenario.toml").to_str().unwrap(),
            "edited after the run",
            "scenario_sha256",
        ],
    );
    // A different scenario swapped in with its own digest (same layout): the
    // setup fingerprint of the statistics does not match it.
    let other = shard(
        "0/2",
        "other",
        &["--set", "gyro.arw_deg_per_sqrt_s_3sigma=1e-5"],
    );
    let swapped = d.path().join("swapped");
    copy_shard(&s2[0], &swapped);
    std::fs::copy(other.join("scenario.toml"), swapped.join("scenario.toml")).unwrap();
    let mut rec = json(&swapped.join("shard.json"));
    rec["scenario_sha256"] = json(&other.join("shard.json"))["scenario_sha256"].clone();
    put(&swapped.join("shard.json"), &rec);
    merge(
        &[&swapped, &s2[1]],
        &[
            swapped.to_str().unwrap(),
            "scenario.toml does not describe the runs of stats.json",
            "fingerprint",
        ],
    );
    // shard.json edited, or missing.
    let t = d.path().join("rec");
    copy_shard(&s2[0], &t);
    let mut rec = json(&t.join("shard.json"));
    rec["runs_total"] = serde_json::json!(7);
    put(&t.join("shard.json"), &rec);
    merge(&[&t, &s2[1]], &["shard.json", "runs_total = 7"]);
    std::fs::remove_file(t.join("shard.json")).unwrap();
    merge(&[&t, &s2[1]], &["cannot read shard.json"]);
}
