//! The real `adkit` binary: outputs, exit codes and bad-input messages.

use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::{adkit, stderr, write};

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
fn covariance_names_the_estimated_states() {
    let o = adkit(&[
        "covariance",
        "--json",
        "--set",
        "covariance.orbits=2",
        "--set",
        "gyro.scale_factor_ppm_3sigma=300",
        "--set",
        "filter.estimate.gyro_scale_factor=\"estimate\"",
        "--set",
        "filter.estimate.tracker_bias=\"consider\"",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for c in v["cases"].as_array().unwrap() {
        let st = c["estimated_states"].as_array().unwrap();
        let names: Vec<_> = st.iter().map(|s| s["name"].as_str().unwrap()).collect();
        assert_eq!(
            names,
            [
                "tracker_bias_fused_x",
                "tracker_bias_fused_y",
                "tracker_bias_fused_z",
                "gyro_scale_factor_x",
                "gyro_scale_factor_y",
                "gyro_scale_factor_z",
            ]
        );
        // Considered: never corrected, so the filter keeps the prior 3σ
        // (10 arcsec); the scale factor's prior is the truth's 300 ppm.
        assert_eq!(st[0]["choice"], "consider");
        let prior = st[0]["prior_3sigma_arcsec"].as_f64().unwrap();
        assert!((prior - 10.0).abs() < 1e-9, "{prior}");
        let p = st[3]["prior_3sigma_ppm"].as_f64().unwrap();
        assert!((p - 300.0).abs() < 1e-9, "{p}");
        assert!(st[3]["filter_3sigma_ppm"].as_f64().unwrap() <= p);
    }
    // Without the table, no key.
    let o = adkit(&["covariance", "--json", "--set", "covariance.orbits=1"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["cases"][0].get("estimated_states").is_none());
    // Estimating what the truth lacks: exit 2, the key and the source named.
    expect_input_error(
        &[
            "covariance",
            "--set",
            "filter.estimate.gyro_misalignment=\"estimate\"",
        ],
        &["filter.estimate.gyro_misalignment", "no misalignment"],
    );
}

#[test]
fn montecarlo_names_the_estimated_states() {
    // The Monte Carlo flies the extended filter when a source is carried:
    // the tracker bias estimated, the gyro scale factor considered. Its
    // JSON names every carried state with its sample and predicted 3σ in
    // the state's unit, and the NEES of all the filter's states.
    let o = adkit(&[
        "montecarlo",
        "--json",
        "--runs",
        "6",
        "--set",
        "montecarlo.orbits=0.2",
        "--set",
        "gyro.scale_factor_ppm_3sigma=300",
        "--set",
        "filter.estimate.gyro_scale_factor=\"consider\"",
        "--set",
        "filter.estimate.tracker_bias=\"estimate\"",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let c = &v["cases"][0];
    let st = c["estimated_states"].as_array().unwrap();
    let names: Vec<_> = st.iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "tracker_bias_fused_x",
            "tracker_bias_fused_y",
            "tracker_bias_fused_z",
            "gyro_scale_factor_x",
            "gyro_scale_factor_y",
            "gyro_scale_factor_z",
        ]
    );
    assert_eq!(st[0]["choice"], "estimate");
    assert_eq!(st[3]["choice"], "consider");
    assert!(st[0]["sample_3sigma_arcsec"].as_f64().unwrap() > 0.0);
    assert!(st[0]["predicted_3sigma_arcsec"].as_f64().unwrap() > 0.0);
    // Considered: the predicted true error is the prior, 300 ppm.
    let p = st[3]["predicted_3sigma_ppm"].as_f64().unwrap();
    assert!((p - 300.0).abs() < 1e-6, "{p}");
    assert_eq!(c["nees_all_states"]["states"], 12);
    // The text names them too.
    let o = adkit(&[
        "montecarlo",
        "--runs",
        "4",
        "--set",
        "montecarlo.orbits=0.1",
        "--set",
        "filter.estimate.tracker_bias=\"estimate\"",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8(o.stdout).unwrap();
    assert!(s.contains("Calibration states in the filter") && s.contains("tracker_bias_fused_z"));
    assert!(s.contains("NEES of all 9 filter states"));
    // The six-state default has neither.
    let o = adkit(&[
        "montecarlo",
        "--json",
        "--runs",
        "3",
        "--set",
        "montecarlo.orbits=0.1",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["cases"][0].get("estimated_states").is_none());
    assert!(v["cases"][0].get("nees_all_states").is_none());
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

/// The numbers of a covariance CSV: its header and its rows.
fn csv_rows(path: &Path) -> (String, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn covariance_series_equals_the_full_transient() {
    // `adkit covariance` steps only the last covariance.series_orbits (2)
    // orbits, from the periodic solver's state; `--full-transient` steps
    // the whole run, as the command did before. The tables, JSON and CSV
    // rows agree to 1e-9.
    let d = tempfile::tempdir().unwrap();
    let (fast_dir, full_dir) = (d.path().join("fast"), d.path().join("full"));
    let run = |dir: &Path, full: bool| {
        let mut a = vec![
            "covariance",
            "--json",
            "--set",
            "covariance.orbits=8",
            "--out",
            dir.to_str().unwrap(),
        ];
        if full {
            a.push("--full-transient");
        }
        let o = adkit(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let (fast, full) = (run(&fast_dir, false), run(&full_dir, true));
    let w_period = |v: &serde_json::Value| v["duration_s"].as_f64().unwrap() / 8.0;
    let rel = |a: f64, b: f64| if a == b { 0.0 } else { (a - b).abs() / b.abs() };
    let mut worst = 0.0f64;
    for (f, w) in fast["cases"]
        .as_array()
        .unwrap()
        .iter()
        .zip(full["cases"].as_array().unwrap())
    {
        let name = w["name"].as_str().unwrap();
        assert_eq!(f["name"], w["name"]);
        assert_eq!(f["outages"], w["outages"]);
        let keys =
            |v: &serde_json::Value| v.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
        assert_eq!(keys(f), keys(w));
        for (k, v) in w.as_object().unwrap() {
            if let Some(a) = v.as_array().filter(|a| a.len() == 3) {
                for i in 0..3 {
                    let (x, y) = (f[k][i].as_f64().unwrap(), a[i].as_f64().unwrap());
                    worst = worst.max(rel(x, y));
                }
            }
        }
        // Budget shares: variance, relative to the state's total.
        for (src, b) in w["budget"].as_object().unwrap() {
            for (k, v) in b.as_object().unwrap() {
                for i in 0..3 {
                    let (x, y) = (
                        f["budget"][src][k][i].as_f64().unwrap(),
                        v[i].as_f64().unwrap(),
                    );
                    let total = w[k][i].as_f64().unwrap();
                    worst = worst.max((x * x - y * y).abs() / (total * total));
                }
            }
        }
        // The CSV: the whole run's rows from the last two orbits on.
        let file = format!("covariance_{name}.csv");
        let (hf, rf) = csv_rows(&fast_dir.join(&file));
        let (hw, rw) = csv_rows(&full_dir.join(&file));
        assert_eq!(hf, hw);
        assert_eq!(f["epochs"].as_u64().unwrap() as usize, rf.len(), "{name}");
        assert_eq!(w["epochs"].as_u64().unwrap() as usize, rw.len(), "{name}");
        let t0 = rf[0][0];
        let shown: Vec<&Vec<f64>> = rw.iter().filter(|r| r[0] >= t0).collect();
        assert_eq!(shown.len(), rf.len(), "{name}");
        let period_s = w_period(&full);
        let t_end = rw.last().unwrap()[0];
        let before = rw[rw.len() - rf.len() - 1][0];
        // (The CSV's times have nine decimals.)
        let from = t_end - 2.0 * period_s;
        assert!(
            t0 >= from - 1e-6 && before < from + 1e-6,
            "{before} {t0} {from}"
        );
        assert!(rf.len() * 3 < rw.len());
        for (a, b) in rf.iter().zip(shown) {
            for (x, y) in a.iter().zip(b) {
                // (The CSV has nine decimals.)
                assert!(
                    (x - y).abs() <= 1e-9 * y.abs().max(1.0),
                    "{name} at {} s: {x} vs {y}",
                    a[0]
                );
            }
        }
    }
    assert!(worst < 1e-9, "{worst:e}");
    // The tables print the same.
    let text = |full: bool| {
        let mut a = vec!["covariance", "--set", "covariance.orbits=8"];
        if full {
            a.push("--full-transient");
        }
        String::from_utf8(adkit(&a).stdout).unwrap()
    };
    assert_eq!(text(false), text(true));
    // The span is a scenario key, at least the last orbit.
    expect_input_error(
        &["covariance", "--set", "covariance.series_orbits=0.5"],
        &["covariance.series_orbits", "1 to 20000"],
    );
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
    // Sigma forms and the bias instability (exit 2, the key named).
    e(
        &["gyro.bias_instability_deg_per_hr_1sigma=-0.01"],
        &["gyro.bias_instability_deg_per_hr_1sigma", "0 or more"],
    );
    e(
        &[
            "gyro.bias_instability_deg_per_hr_1sigma=0.01",
            "gyro.bias_instability_correlation_time_s=0",
        ],
        &["gyro.bias_instability_correlation_time_s", "greater than 0"],
    );
    e(
        &["gyro.bias_instability_deg_per_hr_3sigma=0.03"],
        &["gyro.bias_instability_correlation_time_s", "required"],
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
        "placement_candidates.csv",
        "skymap_ST1.png",
        "skymap_ST2.svg",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    // The placement section, its tables and the sky maps inline.
    assert!(html.contains("<h2 id=\"placement\">Star-tracker placement</h2>"));
    assert!(html.contains("id=\"skymap_ST1\""));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("## Star-tracker placement") && md.contains("![skymap_ST2](skymap_ST2.png)")
    );
    let rj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert_eq!(rj["placement"]["method"], "optimise");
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
        s.contains("Worst single-tracker Moon outage")
            && s.contains("the scenario's assumed outage case (lunar-gap)")
            && !s.contains("paper"),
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
    for e in [
        "paper",
        "paper-fixed-placement",
        "low-grade",
        "filter",
        "imaging-day",
        "kompsat",
        "kompsat-tracker",
        "eo-4head",
    ] {
        let p = root.join(format!("examples/{e}/scenario.toml"));
        let o = adkit(&["scenario", "check", p.to_str().unwrap()]);
        assert!(o.status.success(), "{e}: {}", stderr(&o));
    }
}

#[test]
fn kompsat_covariance_runs_and_tracker_commands_refuse_it() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let p = root.join("examples/kompsat/scenario.toml");
    let p = p.to_str().unwrap();
    let o = adkit(&[
        "covariance",
        "--scenario",
        p,
        "--set",
        "covariance.orbits=1",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let budget = j["cases"][0]["budget"].to_string();
    for src in ["earth_sensor_noise", "earth_radiance", "sun_sensor_noise"] {
        assert!(budget.contains(src), "{src} in {budget}");
    }
    assert!(!budget.contains("tracker_noise"));
    for cmd in ["placement", "mission", "report"] {
        expect_input_error(
            &[cmd, "--scenario", p],
            &["trackers", &format!("adkit {cmd}"), "adkit covariance"],
        );
    }
    // `scenario show` of it loads back.
    let d = tempfile::tempdir().unwrap();
    let o = adkit(&["scenario", "show", "--scenario", p]);
    assert!(o.status.success(), "{}", stderr(&o));
    let shown = write(d.path(), "k.toml", &String::from_utf8(o.stdout).unwrap());
    let o = adkit(&["scenario", "check", &shown]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn tracker_harmonics_beside_earth_and_sun_sensors_give_the_mean_rows() {
    // Refused before the estimator merge: examples/kompsat-tracker with a
    // 20″ orbit-rate harmonic on ST1 now runs, and the JSON has the
    // harmonic mean (case key tracker_harmonics) beside the budget.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let text =
        std::fs::read_to_string(root.join("examples/kompsat-tracker/scenario.toml")).unwrap();
    let at = text.find("\n[[trackers]]\nname = \"ST2\"").unwrap();
    let harm = "\nharmonics = [{ multiple = 1, axis = \"cross\", amplitude_arcsec = 20, phase_deg = 30 }]\n";
    let edited = format!("{}{harm}{}", &text[..at], &text[at..]);
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "kt.toml", &edited);
    let o = adkit(&[
        "covariance",
        "--scenario",
        &p,
        "--set",
        "covariance.orbits=2",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let h = &j["cases"][0]["tracker_harmonics"];
    let peak = h["peak_abs_mean_attitude_arcsec"].as_array().unwrap();
    assert_eq!(peak.len(), 3);
    // A 20″ cross-boresight harmonic on ST1 moves the mean by arcseconds.
    let biggest = peak.iter().map(|v| v.as_f64().unwrap()).fold(0.0, f64::max);
    assert!(biggest > 1.0 && biggest < 40.0, "{h}");
}

#[test]
fn kompsat_montecarlo_runs_and_carried_states_with_earth_sensors_are_refused() {
    // Gyros, Earth and sun sensors only: the Monte Carlo runs, checks the
    // two-axis covariance and names the unmodelled radiance error; shards
    // merge into the same statistics.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let p = root.join("examples/kompsat/scenario.toml");
    let p = p.to_str().unwrap();
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("mc");
    let args = |extra: &[&str]| {
        let mut a = vec![
            "montecarlo",
            "--scenario",
            p,
            "--runs",
            "4",
            "--set",
            "montecarlo.orbits=0.3",
        ];
        a.extend_from_slice(extra);
        a.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |extra: &[&str]| {
        let a = args(extra);
        adkit(&a.iter().map(|s| s.as_str()).collect::<Vec<_>>())
    };
    let o = run(&["--json", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("radiance"), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(j.to_string().contains("attitude"), "{j}");
    let csv = std::fs::read_to_string(out.join("montecarlo_baseline.csv")).unwrap();
    assert!(csv.starts_with("time_s,"));
    let whole = std::fs::read_to_string(out.join("stats.json")).unwrap();
    let (s0, s1) = (d.path().join("s0"), d.path().join("s1"));
    for (k, dir) in [("0/2", &s0), ("1/2", &s1)] {
        let o = run(&["--shard", k, "--out", dir.to_str().unwrap(), "--quiet"]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let merged = d.path().join("merged");
    let o = adkit(&[
        "montecarlo",
        "merge",
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(merged.join("stats.json")).unwrap()).unwrap();
    let w: serde_json::Value = serde_json::from_str(&whole).unwrap();
    assert_eq!(m["epochs"], w["epochs"]);
    // Trackers with Earth and sun sensors and carried calibration states:
    // refused, naming the key.
    let mixed = root.join("examples/kompsat-tracker/scenario.toml");
    expect_input_error(
        &[
            "montecarlo",
            "--scenario",
            mixed.to_str().unwrap(),
            "--runs",
            "3",
            "--set",
            "trackers.ST1.bias_arcsec_3sigma=10",
            "--set",
            "trackers.ST2.bias_arcsec_3sigma=10",
            "--set",
            "filter.estimate.tracker_bias=estimate",
        ],
        &[
            "filter.estimate.tracker_bias",
            "Earth or sun sensors",
            "six-state",
        ],
    );
}

#[test]
fn mixed_montecarlo_runs_and_agrees_with_the_covariance() {
    // Two star trackers with two Earth and two sun sensors in one filter
    // (examples/kompsat-tracker), 1.3 orbits: `adkit montecarlo` exits 0,
    // its prediction is `adkit covariance`'s end-of-run true error over
    // the same run, and each state's sample 3σ over it lies in the MC's
    // own stated 99 % interval for the ratio.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let p = root.join("examples/kompsat-tracker/scenario.toml");
    let p = p.to_str().unwrap();
    let o = adkit(&[
        "montecarlo",
        "--scenario",
        p,
        "--runs",
        "20",
        "--set",
        "montecarlo.orbits=1.3",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mc: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let o = adkit(&[
        "covariance",
        "--scenario",
        p,
        "--set",
        "covariance.orbits=1.3",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cov: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (m, c) = (&mc["cases"][0], &cov["cases"][0]);
    assert_eq!(m["failures"], 0);
    let lo = m["sigma_ratio_99_interval"][0].as_f64().unwrap();
    let hi = m["sigma_ratio_99_interval"][1].as_f64().unwrap();
    for (mc_key, pred_key, cov_key) in [
        (
            "attitude_3sigma_arcsec",
            "predicted_attitude_3sigma_arcsec",
            "attitude_3sigma_arcsec",
        ),
        (
            "drift_3sigma_deg_per_hr",
            "predicted_drift_3sigma_deg_per_hr",
            "drift_3sigma_deg_per_hr",
        ),
    ] {
        for i in 0..3 {
            let sample = m[mc_key][i].as_f64().unwrap();
            let predicted = m[pred_key][i].as_f64().unwrap();
            let covariance = c[cov_key][i].as_f64().unwrap();
            assert!(
                (predicted / covariance - 1.0).abs() < 1e-9,
                "{pred_key}[{i}]: {predicted} vs adkit covariance {covariance}"
            );
            let r = sample / covariance;
            assert!(
                (lo..=hi).contains(&r),
                "{mc_key}[{i}]: ratio {r} outside [{lo}, {hi}]"
            );
        }
    }
}

// ---- Output folders: staging, manifest, --force, checks before computing.

/// The cheap report used by the output-folder tests.
fn quick_report(out: &Path) -> Vec<String> {
    [
        "report",
        "--out",
        out.to_str().unwrap(),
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
    .map(String::from)
    .to_vec()
}

fn run_s(args: &[String]) -> Output {
    adkit(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

/// The PID of a process that has just exited: the next PIDs are the ones
/// the next process is likely to get.
fn dead_pid() -> u32 {
    let mut c = Command::new("true").spawn().expect("run true");
    let pid = c.id();
    c.wait().unwrap();
    pid
}

/// Names of the entries of `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[cfg(unix)]
#[test]
fn links_planted_at_staging_names_are_not_followed() {
    let d = tempfile::tempdir().unwrap();
    let victim = d.path().join("victim");
    std::fs::create_dir(&victim).unwrap();
    std::fs::write(victim.join("index.html"), "precious").unwrap();
    // Every name the staging or replaced folder could plausibly get: the
    // bare tags and the PIDs the next process may be given.
    let p = dead_pid();
    let mut planted = vec![".rep.adkit-tmp".to_string(), ".rep.adkit-tmp-".into()];
    for pid in p..p + 3000 {
        planted.push(format!(".rep.adkit-tmp-{pid}"));
        planted.push(format!(".rep.adkit-old-{pid}"));
    }
    for n in &planted {
        std::os::unix::fs::symlink(&victim, d.path().join(n)).unwrap();
    }
    let out = d.path().join("rep");
    let o = run_s(&quick_report(&out));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("index.html").is_file());
    assert_eq!(
        names(&victim),
        ["index.html"],
        "nothing written through a link"
    );
    assert_eq!(
        std::fs::read_to_string(victim.join("index.html")).unwrap(),
        "precious"
    );
    for n in &planted {
        let m = std::fs::symlink_metadata(d.path().join(n)).unwrap();
        assert!(m.file_type().is_symlink(), "{n}: links are left alone");
    }
    // An --out that is itself a link is refused, with --force too.
    let link = d.path().join("link");
    std::os::unix::fs::symlink(&victim, &link).unwrap();
    for force in [false, true] {
        let mut a = quick_report(&link);
        if force {
            a.push("--force".into());
        }
        let o = run_s(&a);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("symbolic link"), "{}", stderr(&o));
        assert_eq!(names(&victim), ["index.html"]);
    }
}

/// Sets the modification time of `path` (a file or a folder) `secs` ago.
#[cfg(target_os = "linux")]
fn age_by(path: &Path, secs: u64) {
    std::fs::File::open(path)
        .unwrap()
        .set_modified(std::time::SystemTime::now() - std::time::Duration::from_secs(secs))
        .unwrap();
}

#[cfg(target_os = "linux")]
#[test]
fn stale_staging_folders_do_not_leak_and_are_removed() {
    const DAY: u64 = 24 * 3600;
    let d = tempfile::tempdir().unwrap();
    let mk = |rel: &str, files: &[(&str, &str)], age_s: u64| {
        let p = d.path().join(rel);
        std::fs::create_dir_all(&p).unwrap();
        for (n, t) in files {
            std::fs::write(p.join(n), t).unwrap();
            age_by(&p.join(n), age_s);
        }
        age_by(&p, age_s);
    };
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .unwrap()
        .trim()
        .to_string();
    // Older versions' staging and replaced folders, named by PID, for the
    // PIDs the next process may be given (one of them would be ours), a day
    // old and holding only files adkit writes.
    let p = dead_pid();
    for pid in p..p + 3000 {
        mk(
            &format!(".ko.adkit-tmp-{pid}"),
            &[("leak.csv", "stale")],
            DAY + 60,
        );
    }
    mk(
        &format!(".ko.adkit-old-{p}"),
        &[(".adkit-report", ""), ("index.html", "old")],
        DAY + 60,
    );
    // This version's staging folder of a run killed on this host (owner
    // dead) 11 minutes ago ...
    let marker = |host: &str| format!("adkit staging folder\npid={p}\nhost={host}\n");
    let here = marker(&host);
    mk(".ko.adkit-tmp-Ab3xYz/new", &[("leak.txt", "stale")], 0);
    mk(
        ".ko.adkit-tmp-Ab3xYz",
        &[(".adkit-staging", &here)],
        11 * 60,
    );
    // ... and one killed after it moved the folder it replaced away: that
    // folder is put back.
    mk(
        ".prev.adkit-tmp-Qw7rTy/old",
        &[("index.html", "previous")],
        0,
    );
    mk(
        ".prev.adkit-tmp-Qw7rTy",
        &[(".adkit-staging", &here)],
        11 * 60,
    );
    // Another host's, a day old: its owner cannot be seen, but it is stale.
    mk(
        ".ko.adkit-tmp-Other2",
        &[(".adkit-staging", &marker("other-node"))],
        DAY + 60,
    );
    // Not provably adkit's or not provably stale: no marker, a marker naming
    // a live process, a subfolder in an old-style folder; a seconds-old
    // folder of a dead PID on this host, an hour-old one of another host
    // (shared folders: its PID is not in this host's /proc), a marker
    // without a host; old-style folders that are fresh or hold a user's file.
    mk(".ko.adkit-tmp-nomark", &[("notes.txt", "mine")], DAY + 60);
    let live = format!(
        "adkit staging folder\npid={}\nhost={host}\n",
        std::process::id()
    );
    mk(
        ".ko.adkit-tmp-Live01",
        &[(".adkit-staging", &live)],
        11 * 60,
    );
    mk(
        &format!(".ko.adkit-old-{p}1/sub"),
        &[("notes.csv", "mine")],
        DAY + 60,
    );
    mk(&format!(".ko.adkit-old-{p}1"), &[], DAY + 60);
    mk(".ko.adkit-tmp-Fresh1", &[(".adkit-staging", &here)], 0);
    mk(
        ".ko.adkit-tmp-Other1",
        &[(".adkit-staging", &marker("other-node"))],
        3600,
    );
    mk(
        ".ko.adkit-tmp-NoHost",
        &[(
            ".adkit-staging",
            &format!("adkit staging folder\npid={p}\n"),
        )],
        3600,
    );
    mk(
        &format!(".ko.adkit-old-{p}2"),
        &[("index.html", "recent")],
        60,
    );
    mk(
        ".thesis.adkit-old-3999999",
        &[("ch1.tex", "mine")],
        DAY + 60,
    );

    let out = d.path().join("ko");
    let o = adkit(&[
        "keepout",
        "--out",
        out.to_str().unwrap(),
        "--set",
        "keepout.step_s=10",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("sun_angle.png").is_file());
    assert!(
        !out.join("leak.txt").exists() && !out.join("leak.csv").exists(),
        "no stale file in the output"
    );
    assert!(!out.join("new").exists() && !out.join(".adkit-staging").exists());
    let left = names(d.path());
    for gone in [
        format!(".ko.adkit-tmp-{p}"),
        format!(".ko.adkit-tmp-{}", p + 2999),
        format!(".ko.adkit-old-{p}"),
        ".ko.adkit-tmp-Ab3xYz".into(),
        ".prev.adkit-tmp-Qw7rTy".into(),
        ".ko.adkit-tmp-Other2".into(),
    ] {
        assert!(!left.contains(&gone), "{gone} removed: {left:?}");
    }
    assert_eq!(
        std::fs::read_to_string(d.path().join("prev/index.html")).unwrap(),
        "previous"
    );
    for kept in [
        ".ko.adkit-tmp-nomark".to_string(),
        ".ko.adkit-tmp-Live01".into(),
        format!(".ko.adkit-old-{p}1"),
        ".ko.adkit-tmp-Fresh1".into(),
        ".ko.adkit-tmp-Other1".into(),
        ".ko.adkit-tmp-NoHost".into(),
        format!(".ko.adkit-old-{p}2"),
        ".thesis.adkit-old-3999999".into(),
    ] {
        assert!(left.contains(&kept), "{kept} kept: {left:?}");
    }
    assert_eq!(
        std::fs::read_to_string(d.path().join(".thesis.adkit-old-3999999/ch1.tex")).unwrap(),
        "mine"
    );
}

#[test]
fn report_folder_with_user_files_is_refused_naming_them() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("rep");
    let a = quick_report(&out);
    assert!(run_s(&a).status.success());
    let html = std::fs::read(out.join("index.html")).unwrap();
    std::fs::write(out.join("my_notes.txt"), "mine").unwrap();
    std::fs::create_dir(out.join("my_sub")).unwrap();
    std::fs::write(out.join("my_sub/data.csv"), "1,2").unwrap();
    let o = run_s(&a);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    for n in ["my_notes.txt", "my_sub/", "--force"] {
        assert!(e.contains(n), "{n} in {e}");
    }
    assert!(!e.contains("index.html"), "{e}");
    assert!(out.join("my_notes.txt").is_file() && out.join("my_sub/data.csv").is_file());
    assert_eq!(std::fs::read(out.join("index.html")).unwrap(), html);
    // A file of the report that was changed is named too.
    std::fs::remove_file(out.join("my_notes.txt")).unwrap();
    std::fs::remove_dir_all(out.join("my_sub")).unwrap();
    std::fs::write(out.join("report.md"), "my edits").unwrap();
    let o = run_s(&a);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("report.md (modified)"),
        "{}",
        stderr(&o)
    );
    assert_eq!(
        std::fs::read_to_string(out.join("report.md")).unwrap(),
        "my edits"
    );
    // A file of the report that was deleted loses nothing: replaced.
    std::fs::remove_file(out.join("report.md")).unwrap();
    assert!(run_s(&a).status.success());
    assert!(out.join("report.md").is_file());
    // --force replaces it all.
    std::fs::write(out.join("my_notes.txt"), "mine").unwrap();
    let mut f = a.clone();
    f.push("--force".into());
    let o = run_s(&f);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!out.join("my_notes.txt").exists() && out.join("index.html").is_file());
}

#[test]
fn a_marker_or_a_forged_manifest_does_not_make_a_folder_replaceable() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("rep");
    std::fs::create_dir(&out).unwrap();
    // Older versions took an empty .adkit-report as proof.
    std::fs::write(out.join(".adkit-report"), "").unwrap();
    let o = run_s(&quick_report(&out));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains(".adkit-report"), "{}", stderr(&o));
    std::fs::write(out.join("thesis.tex"), "x").unwrap();
    let o = run_s(&quick_report(&out));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("thesis.tex"), "{}", stderr(&o));
    // A manifest that lists the file with another size or hash.
    for (bytes, sha) in [(1, "00"), (9, "00")] {
        let m =
            serde_json::json!({"files": [{"name": "thesis.tex", "bytes": bytes, "sha256": sha}]});
        std::fs::write(out.join(".adkit-manifest.json"), m.to_string()).unwrap();
        let o = run_s(&quick_report(&out));
        assert_eq!(o.status.code(), Some(2));
        assert!(
            stderr(&o).contains("thesis.tex (modified)"),
            "{}",
            stderr(&o)
        );
    }
    std::fs::write(out.join(".adkit-manifest.json"), "").unwrap();
    let o = run_s(&quick_report(&out));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("thesis.tex"), "{}", stderr(&o));
    assert!(out.join("thesis.tex").is_file() && !out.join("index.html").exists());
}

/// `adkit montecarlo` shard arguments (cheap).
const MC_SHARD: [&str; 6] = [
    "montecarlo",
    "--runs",
    "4",
    "--set",
    "montecarlo.orbits=0.2",
    "--quiet",
];

#[test]
fn every_out_command_refuses_foreign_folders_and_replaces_its_own() {
    let d = tempfile::tempdir().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/filter");
    let ex = |f: &str| root.join(f).to_str().unwrap().to_string();
    let (gyro, tracker, filter_sc) = (ex("gyro.csv"), ex("tracker.csv"), ex("scenario.toml"));
    let s0 = d.path().join("s0").to_str().unwrap().to_string();
    let s1 = d.path().join("s1").to_str().unwrap().to_string();
    for (k, s) in [(0, &s0), (1, &s1)] {
        let shard = format!("{k}/2");
        let mut a = MC_SHARD.to_vec();
        a.extend(["--shard", &shard, "--out", s]);
        let o = adkit(&a);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let commands: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["keepout", "--set", "keepout.step_s=10"],
            "sun_angle.png",
        ),
        (
            vec![
                "keepout",
                "--start",
                "2026-04-10",
                "--end",
                "2026-04-10T06:00:00",
            ],
            "timeline.json",
        ),
        (
            vec!["covariance", "--set", "covariance.orbits=2"],
            "covariance_no-gap.csv",
        ),
        (
            vec![
                "mission",
                "--set",
                "mission.duration_days=0.5",
                "--set",
                "covariance.orbits=2",
            ],
            "mission.json",
        ),
        (
            [MC_SHARD.as_slice(), &["--shard", "0/2"]].concat(),
            "stats.json",
        ),
        (MC_SHARD.to_vec(), "montecarlo.json"),
        (
            vec!["montecarlo", "merge", &s0, &s1, "--quiet"],
            "montecarlo.json",
        ),
        (
            vec![
                "filter",
                "--gyro",
                &gyro,
                "--tracker",
                &tracker,
                "--scenario",
                &filter_sc,
            ],
            "estimate.csv",
        ),
    ];
    for (i, (args, file)) in commands.iter().enumerate() {
        let out = d.path().join(format!("out{i}"));
        let run = |force: bool| {
            let mut a = args.clone();
            a.extend(["--out", out.to_str().unwrap()]);
            if force {
                a.push("--force");
            }
            adkit(&a)
        };
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("thesis.tex"), "x").unwrap();
        let o = run(false);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(
            e.contains("thesis.tex") && e.contains("--force"),
            "{args:?}: {e}"
        );
        assert_eq!(names(&out), ["thesis.tex"], "{args:?}: untouched");
        let o = run(true);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let n = names(&out);
        assert!(n.contains(&file.to_string()), "{args:?}: {n:?}");
        assert!(
            n.contains(&".adkit-manifest.json".to_string()),
            "{args:?}: {n:?}"
        );
        assert!(!n.contains(&"thesis.tex".to_string()), "{args:?}: replaced");
        let o = run(false);
        assert!(
            o.status.success(),
            "{args:?}: its own folder: {}",
            stderr(&o)
        );
    }
    // Shard folders with a manifest still merge.
    let o = adkit(&["montecarlo", "merge", &s0, &s1, "--json", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // --force needs --out.
    let o = adkit(&["covariance", "--force"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--out"), "{}", stderr(&o));
}

/// Runs adkit, killing it if it is still running after `limit_s`.
fn adkit_within(args: &[&str], limit_s: u64) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_adkit"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run adkit");
    let t0 = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed().as_secs() >= limit_s {
            child.kill().unwrap();
            let _ = child.wait();
            panic!("{args:?}: still running after {limit_s} s: it computed before checking");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

#[test]
fn out_problems_are_found_before_computing() {
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("plain-file");
    std::fs::write(&file, "x").unwrap();
    let foreign = d.path().join("foreign");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("thesis.tex"), "x").unwrap();
    let (file_s, foreign_s) = (file.to_str().unwrap(), foreign.to_str().unwrap());
    let nested = file.join("sub");
    let nested_s = nested.to_str().unwrap();
    // Studies that take minutes to hours once started, yet pass the
    // scenario's resource bounds: the --out problem must come first.
    let text = DEFAULT.to_string();
    let heavy_sc = write(d.path(), "heavy.toml", &text);
    let sc = ["--scenario", heavy_sc.as_str()];
    let heavy: Vec<Vec<&str>> = vec![
        [
            &["keepout"][..],
            &sc,
            &["--set", "keepout.orbits=250", "--set", "keepout.step_s=1"],
        ]
        .concat(),
        [
            &["keepout"][..],
            &sc,
            &[
                "--start",
                "2026-01-01",
                "--end",
                "2027-07-01",
                "--step",
                "1",
            ],
        ]
        .concat(),
        vec!["covariance", "--set", "covariance.orbits=20000"],
        [
            &["mission"][..],
            &sc,
            &[
                "--set",
                "mission.duration_days=570",
                "--set",
                "mission.step_s=1",
                "--set",
                "covariance.orbits=20000",
            ],
        ]
        .concat(),
        vec![
            "montecarlo",
            "--runs",
            "400000",
            "--set",
            "montecarlo.orbits=10",
        ],
        [
            &["report"][..],
            &sc,
            &["--runs", "400000", "--set", "montecarlo.orbits=10"],
        ]
        .concat(),
    ];
    for args in &heavy {
        for (out, needle) in [
            (file_s, "not a folder"),
            (nested_s, "not a folder"),
            (foreign_s, "thesis.tex"),
        ] {
            let mut a = args.clone();
            a.extend(["--out", out]);
            let o = adkit_within(&a, 30);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{a:?}: {e}");
            assert!(e.contains(needle), "{a:?}: {e}");
            assert!(o.stdout.is_empty());
        }
    }
    // A shard needs --out.
    let o = adkit_within(
        &[
            "montecarlo",
            "--runs",
            "400000",
            "--set",
            "montecarlo.orbits=10",
            "--shard",
            "0/2",
        ],
        30,
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--shard needs --out"), "{}", stderr(&o));
    // Mission --runs is checked first too.
    let o = adkit_within(
        &[
            &["mission"][..],
            &sc,
            &[
                "--set",
                "mission.duration_days=570",
                "--set",
                "mission.step_s=1",
                "--runs",
                "2",
            ],
        ]
        .concat(),
        30,
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--runs 2"), "{}", stderr(&o));
    // The output folder is checked before the input files are read.
    let o = adkit(&[
        "filter",
        "--gyro",
        "/nonexistent/g.csv",
        "--tracker",
        "/nonexistent/t.csv",
        "--out",
        file_s,
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a folder"), "{}", stderr(&o));
    let o = adkit(&["montecarlo", "merge", "/nonexistent/s0", "--out", foreign_s]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("thesis.tex"), "{}", stderr(&o));
    assert_eq!(names(&foreign), ["thesis.tex"]);
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}

#[test]
fn scenario_names_that_would_leave_the_output_folder_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("cov");
    let o = adkit(&[
        "covariance",
        "--set",
        "covariance.orbits=2",
        "--set",
        "covariance.cases.0.name=\"../x\"",
        "--out",
        out.to_str().unwrap(),
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    // Refused at validation, naming the --set and the allowed set (the
    // writer's own plain-file-name check is a second line of defence,
    // tested in io.rs).
    assert!(
        e.contains("--set covariance.cases.0.name=\"../x\"")
            && e.contains("names become file names"),
        "{e}"
    );
    assert_eq!(names(d.path()), Vec::<String>::new(), "nothing written");
}

/// A user's own scenario: none of the paper's names (no `nominal`,
/// `roll+30`, `winter`, `lunar-gap`) and none of the keys that name them.
const USER_SCENARIO: &str = r#"name = "My <b>small</b> sat & co"
[orbit]
altitude_km = 550.0
ltan_hours = 22.5
[keepout]
step_s = 20.0
[[attitude]]
name = "a"
[[attitude]]
name = "b"
roll_deg = 20.0
[[seasons]]
name = "s1"
sun_declination_deg = 10.0
[[trackers]]
name = "t1"
boresight_body = [0.0, -0.6, -0.8]
sun_keepout_deg = 35.0
earth_limb_keepout_deg = 15.0
moon_keepout_deg = 10.0
[gyro]
arw_deg_per_sqrt_hr_3sigma = 0.01
bias_stability_deg_per_hr_3sigma = 0.05
bias_stability_tau_s = 100.0
[covariance]
orbits = 2.0
[[covariance.cases]]
name = "c1"
[[covariance.cases]]
name = "c2"
[[covariance.cases.outages]]
kind = "per-orbit"
count = 1
duration_min = 10.0
first_start_min = 5.0
[montecarlo]
runs = 3
orbits = 1.0
[requirements]
attitude_knowledge_arcsec_3sigma = [20.0, 20.0, 20.0]
[mission]
start = "2026-03-01T00:00:00 UTC"
duration_days = 1.0
"#;

#[test]
fn a_user_scenario_without_the_papers_names_runs_everything() {
    let d = tempfile::tempdir().unwrap();
    let sc = write(d.path(), "mine.toml", USER_SCENARIO);
    let o = adkit(&["scenario", "check", &sc]);
    assert!(o.status.success(), "{}", stderr(&o));
    let run = |args: &[&str]| -> String {
        let mut a = args.to_vec();
        a.extend(["--scenario", &sc]);
        let o = adkit(&a);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let out = String::from_utf8(o.stdout).unwrap();
        assert!(!out.to_lowercase().contains("paper"), "{args:?}: {out}");
        out
    };
    let ko_dir = d.path().join("ko");
    let ko = run(&["keepout", "--out", ko_dir.to_str().unwrap()]);
    assert!(ko.contains("t1") && ko.contains("s1"), "{ko}");
    let cov = run(&["covariance"]);
    assert!(cov.contains("Case c1") && cov.contains("Case c2"), "{cov}");
    let mc = run(&["montecarlo", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&mc).unwrap();
    assert_eq!(
        v["cases"][0]["name"], "c1",
        "no montecarlo.case: the first case"
    );
    let mission = run(&["mission"]);
    assert!(
        mission.contains("the scenario's assumed outage case (c2)"),
        "the last case with an outage: {mission}"
    );
    let mj = run(&["mission", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&mj).unwrap();
    assert_eq!(v["assumed_gap_case"]["name"], "c2");

    // The sun-angle figure falls back to the first attitude and season.
    let svg = std::fs::read_to_string(ko_dir.join("sun_angle.svg")).unwrap();
    assert!(svg.contains("(s1, a)"), "figure case");
    // CSV: the header is the first line, the metadata is beside it.
    let csv = std::fs::read(ko_dir.join("keepout_b_s1.csv")).unwrap();
    assert!(
        csv.starts_with(b"time_s,latitude_deg,t1_sun_angle_deg,"),
        "{:?}",
        String::from_utf8_lossy(&csv[..40])
    );
    let meta: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(ko_dir.join("keepout_b_s1.csv.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(meta["columns"][0], "time_s");

    let rep = d.path().join("rep");
    run(&["report", "--out", rep.to_str().unwrap(), "--quiet"]);
    for f in ["index.html", "report.md", "results.json"] {
        let t = std::fs::read_to_string(rep.join(f)).unwrap();
        assert!(
            !t.to_lowercase().contains("paper"),
            "{f} mentions the paper"
        );
    }
    let html = std::fs::read_to_string(rep.join("index.html")).unwrap();
    assert!(html.contains("My &lt;b&gt;small&lt;/b&gt; sat &amp; co") && !html.contains("<b>"));
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert!(md.starts_with("# adkit design report: My &lt;b&gt;small&lt;/b&gt; sat & co\n"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rep.join("results.json")).unwrap()).unwrap();
    assert!(v["reference_comparison"].is_null());
    // The headline k-of-n verdict first, then the per-tracker ones.
    assert!(
        v["verdicts"][0]["requirement"]
            .as_str()
            .unwrap()
            .starts_with("Trackers available"),
        "{}",
        v["verdicts"][0]
    );
    assert!(
        v["verdicts"][1]["margin_deg"].is_number(),
        "{}",
        v["verdicts"][1]
    );
    assert!(v["mission"]["assumed_gap_case"]["name"] == "c2");
    for f in std::fs::read_dir(&rep).unwrap() {
        let name = f.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".csv") {
            let text = std::fs::read_to_string(rep.join(&name)).unwrap();
            // Time series, except the placement's list of candidate sets.
            let first = if name == "placement_candidates.csv" {
                "rank,"
            } else {
                "time_s,"
            };
            assert!(text.starts_with(first), "{name}");
            assert!(rep.join(format!("{name}.json")).is_file(), "{name}");
        }
    }
}

#[test]
fn the_default_report_compares_with_the_paper() {
    let d = tempfile::tempdir().unwrap();
    let rep = d.path().join("rep");
    let o = adkit(&[
        "report",
        "--out",
        rep.to_str().unwrap(),
        "--quiet",
        "--runs",
        "0",
        "--set",
        "mission.duration_days=1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(rep.join("index.html")).unwrap();
    assert!(html.contains("<h2 id=\"paper\">Comparison with the paper</h2>"));
    // The paper's argument: its star trackers beside the KOMPSAT baseline.
    assert!(html.contains("<h2 id=\"baseline\">") && html.contains("id=\"baseline-table\""));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rep.join("results.json")).unwrap()).unwrap();
    assert_eq!(v["baseline_comparison"]["baseline"], "kompsat");
    assert!(v["reference_comparison"].as_str().unwrap().contains("Rhee"));
    assert_eq!(v["mission"]["assumed_gap_case"]["name"], "lunar-gap");
    assert_eq!(
        v["verdicts"][0]["requirement"],
        "Trackers available, 2 of 2"
    );
    assert_eq!(v["verdicts"][0]["pass"], false);
    let st1 = &v["verdicts"][1];
    assert_eq!(st1["requirement"], "ST1 Sun keep-out");
    assert_eq!(st1["limit"], "at_least");
    assert!((st1["required_deg"].as_f64().unwrap() - 30.0).abs() < 1e-9);
    assert!(
        (st1["margin_deg"].as_f64().unwrap() + 5.37).abs() < 0.01,
        "{st1}"
    );
    // A changed study is not the paper's: no comparison.
    let other = d.path().join("other");
    let o = adkit(&[
        "report",
        "--out",
        other.to_str().unwrap(),
        "--quiet",
        "--runs",
        "0",
        "--set",
        "covariance.orbits=2",
        "--set",
        "mission.duration_days=1",
        "--set",
        "report.baseline=\"none\"",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(other.join("index.html")).unwrap();
    assert!(!html.contains("id=\"paper\"") && !html.contains("Comparison with the paper"));
    // No baseline asked for: no section, no key.
    assert!(!html.contains("id=\"baseline\"") && !html.contains("baseline-table"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(other.join("results.json")).unwrap())
            .unwrap();
    assert!(v.get("baseline_comparison").is_none());
}

#[test]
fn names_that_become_file_names_are_checked() {
    let d = tempfile::tempdir().unwrap();
    let long = "x".repeat(300);
    for (from, to, key, shown) in [
        (
            "name = \"roll+30\"",
            "name = \"../../x\"",
            "attitude[1].name",
            "\"../../x\"",
        ),
        (
            "name = \"roll+30\"",
            "name = \"..\"",
            "attitude[1].name",
            "\"..\"",
        ),
        (
            "name = \"winter\"",
            "name = \"a/b\"",
            "seasons[2].name",
            "\"a/b\"",
        ),
        (
            "name = \"ST2\"",
            "name = \"S\\u0000T\"",
            "trackers[1].name",
            "\"S\\0T\"",
        ),
        (
            "name = \"lunar-gap\"",
            "name = 'x\"><img src=x onerror=alert(1)>'",
            "covariance.cases[1].name",
            "img src",
        ),
        (
            "name = \"no-gap\"",
            &format!("name = \"{long}\""),
            "covariance.cases[0].name",
            "(300 characters)",
        ),
        (
            "name = \"no-gap\"",
            "name = \"a b\"",
            "covariance.cases[0].name",
            "\"a b\"",
        ),
    ] {
        let text = DEFAULT.replacen(from, to, 1);
        assert_ne!(text, DEFAULT);
        let f = write(d.path(), "bad.toml", &text);
        expect_input_error(
            &["scenario", "check", &f],
            &[key, shown, "A-Z a-z 0-9 . _ + -"],
        );
        expect_input_error(&["keepout", "--scenario", &f], &[key]);
    }
    // The title is free text, but one line and bounded.
    let title = DEFAULT.replacen(
        "name = \"KARI candidate LEO spacecraft (Rhee & Kim)\"",
        &format!("name = \"{}\"", "t".repeat(201)),
        1,
    );
    let f = write(d.path(), "title.toml", &title);
    expect_input_error(
        &["scenario", "check", &f],
        &["`name`", "at most 200 characters"],
    );
    expect_input_error(
        &["keepout", "--set", "name=\"a\\nb\""],
        &["`name` = \"a\\nb\"", "control characters"],
    );
    // The paper's names and the default names are fine.
    let ok = DEFAULT.replacen("name = \"no-gap\"", "name = \"Case_2.v+1-b\"", 1);
    let f = write(d.path(), "ok.toml", &ok);
    assert!(adkit(&["scenario", "check", &f]).status.success());
}

#[test]
fn usage_errors_are_one_line_with_a_hint() {
    for (args, needles) in [
        (
            &["keepout", "--foo"][..],
            &[
                "adkit: error: unexpected argument '--foo'",
                "(try 'adkit keepout --help')",
            ][..],
        ),
        (
            &["report", "--sed", "x=1"][..],
            &["'--sed'", "'--set'", "try 'adkit report --help'"][..],
        ),
        (
            &["montecarlo", "--runs", "abc"][..],
            &[
                "invalid value 'abc' for '--runs",
                "try 'adkit montecarlo --help'",
            ][..],
        ),
        (
            &["montecarlo", "merge"][..],
            &["required", "<DIRS>", "try 'adkit montecarlo merge --help'"][..],
        ),
        (
            &["frobnicate"][..],
            &["unrecognized subcommand 'frobnicate'", "try 'adkit --help'"][..],
        ),
    ] {
        let o = adkit(args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert_eq!(e.lines().count(), 1, "{args:?}: one line: {e}");
        for n in needles {
            assert!(e.contains(n), "{args:?}: {n:?} not in {e}");
        }
        assert!(!e.contains("Usage:"), "{e}");
        assert!(o.stdout.is_empty());
    }
    // Help and version still print in full, exit 0.
    for args in [
        &["--help"][..],
        &["keepout", "--help"][..],
        &["--version"][..],
    ] {
        let o = adkit(args);
        assert_eq!(o.status.code(), Some(0), "{args:?}");
        let s = String::from_utf8_lossy(&o.stdout);
        assert!(
            s.contains("adkit") && s.lines().count() >= 1,
            "{args:?}: {s}"
        );
        if args[0] != "--version" {
            assert!(s.contains("Usage:") && s.lines().count() > 5, "{s}");
        }
    }
}

#[test]
fn errors_name_the_set_or_option_at_fault() {
    expect_input_error(
        &["keepout", "--set", "foo.bar=1"],
        &["adkit: error: --set foo.bar=1: the scenario has no key `foo`"],
    );
    expect_input_error(
        &["keepout", "--set", "gyro.foo=1"],
        &[
            "--set gyro.foo=1: the scenario has no key `gyro.foo`",
            "arw_deg_per_sqrt_s_3sigma",
        ],
    );
    expect_input_error(
        &["keepout", "--set", "orbit.altitude_km=100"],
        &["adkit: error: --set orbit.altitude_km=100: `orbit.altitude_km` = 100: allowed 150 to 50000 km"],
    );
    expect_input_error(
        &[
            "keepout",
            "--set",
            "covariance.cases.lunar-gap.outages.5.count=1",
        ],
        &["entry at index 5", "allowed: an index 0 to 0"],
    );
    // A fault in the file names the file, even with a --set.
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "f.toml",
        &DEFAULT.replace("altitude_km = 685.0", "altitude_km = 99.0"),
    );
    expect_input_error(
        &["keepout", "--scenario", &p, "--set", "keepout.step_s=2"],
        &["f.toml: `orbit.altitude_km` = 99"],
    );
    // The --set that --start/--end become is named as those options.
    expect_input_error(
        &["keepout", "--start", "2140-01-01", "--end", "2140-01-02"],
        &[
            "adkit: error: --start 2140-01-01 --end 2140-01-02: `mission.start`",
            "outside the range",
        ],
    );
    expect_input_error(
        &[
            "keepout",
            "--start",
            "2026-01-01",
            "--end",
            "2026-01-02",
            "--step",
            "1e308",
        ],
        &["adkit: error: --step 1e308: `mission.step_s` = 1e308: allowed up to 600 s"],
    );
    expect_input_error(
        &["mission", "--set", "mission.outage_candidates_max=0"],
        &["`mission.outage_candidates_max` = 0: allowed 1 to 64"],
    );
    expect_input_error(
        &["mission", "--set", "mission.outage_candidates_max=65"],
        &["`mission.outage_candidates_max` = 65: allowed 1 to 64"],
    );
    // Missing keys say so.
    let p = write(
        d.path(),
        "m.toml",
        &DEFAULT.replace("ltan_hours = 10.833333333333334\n", ""),
    );
    expect_input_error(
        &["keepout", "--scenario", &p],
        &["`orbit.ltan_hours` is missing", "orbit.ltdn_hours"],
    );
    let p = write(d.path(), "e.toml", "a = ");
    expect_input_error(
        &["keepout", "--scenario", &p],
        &["e.toml:1:", "TOML syntax error: a key or value"],
    );
}

#[test]
fn long_arrays_offsets_and_big_numbers_are_refused_briefly() {
    expect_input_error(
        &[
            "keepout",
            "--set",
            "trackers.ST1.boresight_body=[0.5,-0.5,-0.5,99,99]",
        ],
        &[
            "trackers.ST1.boresight_body",
            "invalid length 5, expected an array of length 3",
        ],
    );
    expect_input_error(
        &["keepout", "--set", "orbit.altitude_km=1e308"],
        &["`orbit.altitude_km` = 1e308: allowed 150 to 50000 km"],
    );
    let o = adkit(&["placement", "--grid-deg", "1e308"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--grid-deg 1e308: allowed"),
        "{}",
        stderr(&o)
    );
    for (epoch, utc) in [
        ("2026-03-20T12:00:00+10:00", "2026-03-20T02:00:00 UTC"),
        ("2026-03-20T12:00:00+13:45", "2026-03-19T22:15:00 UTC"),
        ("2026-03-20T12:00:00-05:45", "2026-03-20T17:45:00 UTC"),
    ] {
        let o = adkit(&["ephem", "--epoch", epoch, "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["epoch"], utc, "{epoch}");
    }
    for bad in [
        "2026-03-20T12:00:00+25:00",
        "2026-03-20T12:00:00+99:00",
        "2026-03-20T12:00:00+05:60",
    ] {
        expect_input_error(&["ephem", "--epoch", bad], &["--epoch", "UTC offset"]);
    }
}

#[test]
fn tracker_noise_with_fused_measurement_is_an_error() {
    expect_input_error(
        &["covariance", "--set", "trackers.ST1.nea_arcsec_3sigma=5"],
        &[
            "--set trackers.ST1.nea_arcsec_3sigma=5",
            "trackers.ST1.nea_arcsec_3sigma",
            "filter.measurement = \"fused\"",
            "filter.measurement = \"per-tracker\"",
        ],
    );
    let o = adkit(&[
        "covariance",
        "--json",
        "--set",
        "trackers.ST1.nea_arcsec_3sigma=5",
        "--set",
        "filter.measurement=per-tracker",
        "--set",
        "covariance.orbits=1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn scenario_show_prints_the_resolved_scenario() {
    let d = tempfile::tempdir().unwrap();
    // Without a file: the commented default, unchanged.
    let o = adkit(&["scenario", "show"]);
    assert!(o.status.success());
    assert_eq!(String::from_utf8(o.stdout).unwrap(), DEFAULT);
    // A file that leaves keys to their defaults: they are shown.
    let sparse = DEFAULT
        .replace("pitch_deg = 0.0\n", "")
        .replace("[keepout]\n", "[keepout]\n# my comment\n")
        .replace("step_s = 1.0\n", "");
    let p = write(d.path(), "sparse.toml", &sparse);
    let o = adkit(&["scenario", "show", "--scenario", &p]);
    assert!(o.status.success(), "{}", stderr(&o));
    let shown = String::from_utf8(o.stdout).unwrap();
    assert_ne!(shown, sparse, "not an echo of the file");
    assert!(shown.contains("pitch_deg = 0.0 # default"), "{shown}");
    assert!(shown.contains("step_s = 1.0 # default"), "{shown}");
    assert!(shown.contains("# my comment"), "{shown}");
    // It loads back: showing it again changes nothing.
    let p2 = write(d.path(), "shown.toml", &shown);
    let o = adkit(&["scenario", "show", "--scenario", &p2]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8(o.stdout).unwrap(), shown);
}

#[test]
fn scenario_show_round_trips_an_attitude_schedule_and_check_refuses_overlaps() {
    let d = tempfile::tempdir().unwrap();
    let schedule = "\n[mission.slew]\nrate_max_deg_per_s = 2.0\n\n[[mission.attitude_schedule]]\nname = \"roll\"\nstart_offset_s = 600.0\nduration_s = 300.0\nmode = \"lvlh\"\nroll_deg = 20.0\n\n[[mission.attitude_schedule]]\nname = \"cal\"\nstart = \"2026-01-01T01:00:00 UTC\"\nduration_s = 600.0\nmode = \"sun\"\naxis = \"-z\"\n\n[[mission.attitude_schedule]]\nname = \"plan\"\nstart_offset_s = 7200.0\nduration_s = 600.0\nmode = \"aem\"\nfile = \"plan.aem\"\n";
    let p = write(d.path(), "sched.toml", &format!("{DEFAULT}{schedule}"));
    let o = adkit(&["scenario", "show", "--scenario", &p]);
    assert!(o.status.success(), "{}", stderr(&o));
    let shown = String::from_utf8(o.stdout).unwrap();
    assert!(
        shown.contains("[[mission.attitude_schedule]]")
            && shown.contains("accel_max_deg_per_s2 = 0.1"),
        "{shown}"
    );
    let p2 = write(d.path(), "shown.toml", &shown);
    let o = adkit(&["scenario", "show", "--scenario", &p2]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(String::from_utf8(o.stdout).unwrap(), shown);
    // The check builds the schedule, so the missing AEM file is found.
    expect_input_error(&["scenario", "check", &p2], &["plan.aem"]);
    let no_aem = &shown[..shown.rfind("[[mission.attitude_schedule]]").unwrap()];
    let p2 = write(d.path(), "no_aem.toml", no_aem);
    let o = adkit(&["scenario", "check", &p2]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Overlapping segments: exit 2, naming the key, the value and the rule.
    let bad = format!(
        "{DEFAULT}{}",
        schedule.replace("start_offset_s = 7200.0", "start_offset_s = 3900.0")
    );
    let p3 = write(d.path(), "bad.toml", &bad);
    expect_input_error(
        &["scenario", "check", &p3],
        &[
            "mission.attitude_schedule[2].start_offset_s",
            "3900",
            "overlap",
            "`cal`",
        ],
    );
}

#[test]
fn scenario_check_builds_the_schedule_and_names_a_slew_that_does_not_fit() {
    let d = tempfile::tempdir().unwrap();
    // Roll +30 deg, then roll -30 deg: a 60 deg eigenaxis slew at 0.5 deg/s
    // and 0.1 deg/s^2 needs at least 60/0.5 + 0.5/0.1 = 125 s.
    let schedule = |gap_s: f64| {
        format!(
            "\n[mission.slew]\nrate_max_deg_per_s = 0.5\naccel_max_deg_per_s2 = 0.1\n\n[[mission.attitude_schedule]]\nname = \"east\"\nstart_offset_s = 1200.0\nduration_s = 300.0\nmode = \"lvlh\"\nroll_deg = 30.0\n\n[[mission.attitude_schedule]]\nname = \"west\"\nstart_offset_s = {}\nduration_s = 300.0\nmode = \"lvlh\"\nroll_deg = -30.0\n",
            1500.0 + gap_s
        )
    };
    let ok = write(
        d.path(),
        "ok.toml",
        &format!("{DEFAULT}{}", schedule(600.0)),
    );
    let o = adkit(&["scenario", "check", &ok]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    // Four slews: the 600 s gap holds two 30 deg slews of 30/0.5 + 0.5/0.1
    // = 65 s each, so the spacecraft returns to the default hold between
    // `east` and `west` (docs/attitude-schedule.md, Placement).
    assert!(
        out.contains("an attitude schedule of 2 segment(s) and 4 slew(s)"),
        "{out}"
    );
    let bad = write(
        d.path(),
        "bad.toml",
        &format!("{DEFAULT}{}", schedule(100.0)),
    );
    expect_input_error(&["scenario", "check", &bad], &["`east`", "`west`"]);
    // The mission header names the schedule rather than the hold alone.
    let o = adkit(&[
        "keepout",
        "--scenario",
        &ok,
        "--start",
        "2026-01-01T00:00:00 UTC",
        "--end",
        "2026-01-01T04:00:00 UTC",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8(o.stdout).unwrap();
    assert!(
        out.lines()
            .next()
            .unwrap()
            .ends_with("attitude schedule of 2 segment(s) (nominal outside them)"),
        "{out}"
    );
}

#[test]
fn orbit_node_by_ltdn_warnings_and_headers() {
    let d = tempfile::tempdir().unwrap();
    let p = write(
        d.path(),
        "ltdn.toml",
        &DEFAULT.replace("ltan_hours = 10.833333333333334", "ltdn_hours = 22.5"),
    );
    let o = adkit(&["keepout", "--scenario", &p, "--set", "keepout.step_s=10"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8(o.stdout.clone()).unwrap();
    assert!(
        s.lines()
            .nth(1)
            .unwrap()
            .starts_with("orbit 685 km circular, inclination 98.30 deg, LTAN 10:30"),
        "{s}"
    );
    assert!(
        stderr(&o).is_empty(),
        "no warning at 98.3 deg: {}",
        stderr(&o)
    );
    expect_input_error(
        &["keepout", "--scenario", &p, "--set", "orbit.ltan_hours=10"],
        &["orbit.ltdn_hours", "orbit.ltan_hours", "not both"],
    );
    let o = adkit(&[
        "covariance",
        "--set",
        "orbit.inclination_deg=97",
        "--set",
        "covariance.orbits=1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.starts_with(
            "adkit: warning: orbit.inclination_deg = 97 is 1.13 deg from the J2 sun-synchronous"
        ),
        "{e}"
    );
    let s = String::from_utf8(o.stdout).unwrap();
    assert!(
        s.contains("orbit 685 km circular, inclination 97.00 deg, LTAN 10:50"),
        "{s}"
    );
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

/// `mission --out` and `keepout --start/--end --out` write what their help
/// promises: CSV (every dated outage and the dated series, header first),
/// figures and JSON; the folders hold exactly these files.
#[test]
fn dated_out_folders_hold_csv_figures_and_json() {
    let listing = |dir: &std::path::Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    let dated = [
        "dated_beta_angle.png",
        "dated_beta_angle.svg",
        "dated_heads_available.png",
        "dated_heads_available.svg",
        "dated_outage_gantt.png",
        "dated_outage_gantt.svg",
        "dated_outage_gantt_zoom.png",
        "dated_outage_gantt_zoom.svg",
        "dated_series.csv",
        "dated_series.csv.json",
        "dated_worst_outage_angles.png",
        "dated_worst_outage_angles.svg",
    ];
    let d = tempfile::tempdir().unwrap();
    let mo = d.path().join("mo");
    let o = adkit(&[
        "mission",
        "--set",
        "mission.duration_days=5",
        "--out",
        mo.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut expect: Vec<String> = [
        ".adkit-manifest.json",
        "attitude.aem",
        "mission.json",
        "outages.csv",
        "outages.csv.json",
        "covariance.json",
        "covariance_real-outages.csv",
        "covariance_real-outages.csv.json",
        "fig4_attitude_real-outages.svg",
        "fig4_attitude_real-outages.png",
        "fig5_drift_real-outages.svg",
        "fig5_drift_real-outages.png",
    ]
    .iter()
    .chain(&dated)
    .map(|s| s.to_string())
    .collect();
    expect.sort();
    assert_eq!(listing(&mo), expect);
    let series = std::fs::read_to_string(mo.join("dated_series.csv")).unwrap();
    assert!(series.starts_with("time_s,time_utc,ST1_sun_angle_deg,ST1_sun_margin_deg,"));
    let ko = d.path().join("ko");
    let o = adkit(&[
        "keepout",
        "--start",
        "2026-01-01",
        "--end",
        "2026-01-10",
        "--out",
        ko.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(ko.join("outages.csv")).unwrap();
    assert!(csv.starts_with("tracker,body,start_s,end_s,duration_s,start_utc\n"));
    assert!(csv.lines().count() > 1, "nine days see the Moon");
    let mut expect: Vec<String> = [
        ".adkit-manifest.json",
        "timeline.json",
        "outages.csv",
        "outages.csv.json",
    ]
    .iter()
    .chain(&dated)
    .map(|s| s.to_string())
    .collect();
    expect.sort();
    assert_eq!(listing(&ko), expect);
    // Nine days at 60 s: 12961 samples, header first.
    let series = std::fs::read_to_string(ko.join("dated_series.csv")).unwrap();
    assert_eq!(series.lines().count(), 1 + 9 * 1440 + 1);
}

// ---- Trade studies: `adkit sweep` and `adkit design`.

/// The cheap settings of the sweep tests (the numbers compared are those
/// of the same settings run by the other commands).
const QUICK: [&str; 4] = ["--set", "covariance.orbits=2", "--set", "keepout.step_s=20"];

fn json_out(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_slice(&o.stdout).unwrap()
}

fn sweep_json(dir: &Path, spec: &str, extra: &[&str]) -> serde_json::Value {
    let f = write(dir, "spec.toml", spec);
    let mut a = vec!["sweep", f.as_str(), "--json", "--quiet"];
    a.extend(QUICK);
    a.extend(extra);
    json_out(&adkit(&a))
}

#[test]
fn the_sweep_row_of_the_default_equals_covariance_and_keepout_json() {
    let d = tempfile::tempdir().unwrap();
    // One design: the default's own ARW, written as the default writes it.
    let rows = sweep_json(
        d.path(),
        "[sweep]\n[sweep.keys]\n\"gyro.arw_deg_per_sqrt_s_3sigma\" = [5.8903e-6]\n",
        &[],
    );
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 1);
    let row = &rows[0];
    assert_eq!(row["gyro.arw_deg_per_sqrt_s_3sigma"], 5.8903e-6);
    // The same sweep through the transient run (what `covariance` prints).
    let rows_transient = sweep_json(
        d.path(),
        "[sweep]\n[sweep.keys]\n\"gyro.arw_deg_per_sqrt_s_3sigma\" = [5.8903e-6]\n",
        &["--set", "covariance.method=transient"],
    );
    let row_transient = &rows_transient.as_array().unwrap()[0];
    let mut a = vec!["covariance", "--json"];
    a.extend(QUICK);
    let cov = json_out(&adkit(&a));
    let mut n = 0;
    for case in cov["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        for field in [
            "attitude_3sigma_arcsec",
            "drift_3sigma_deg_per_hr",
            "peak_attitude_3sigma_arcsec",
            "peak_drift_3sigma_deg_per_hr",
            "filter_attitude_3sigma_arcsec",
            "filter_drift_3sigma_deg_per_hr",
            "filter_peak_attitude_3sigma_arcsec",
            "filter_peak_drift_3sigma_deg_per_hr",
        ] {
            for (i, ax) in ["roll", "pitch", "yaw"].iter().enumerate() {
                let key = format!("{name}.{ax}.{field}");
                // Transient: the very numbers `covariance --json` prints.
                assert_eq!(row_transient[&key], case[field][i], "{key}");
                // The default (fast solvers): the same to 1e-9 relative.
                let (x, y) = (
                    row[&key].as_f64().unwrap(),
                    case[field][i].as_f64().unwrap(),
                );
                assert!((x - y).abs() <= 1e-9 * y.abs(), "{key}: {x} vs {y}");
                n += 1;
            }
        }
    }
    assert_eq!(n, 2 * 8 * 3);
    // The keep-out minima: the smallest margin of every case of keepout --json.
    let mut a = vec!["keepout", "--json"];
    a.extend(QUICK);
    let ko = json_out(&adkit(&a));
    for (body, field) in [
        ("sun", "sun_margin_deg"),
        ("earth_limb", "earth_limb_margin_deg"),
    ] {
        let min = ko["cases"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c[field].as_f64().unwrap())
            .fold(f64::INFINITY, f64::min);
        let got = row[format!("keepout.{body}.min_margin_deg")]
            .as_f64()
            .unwrap();
        assert!((got - min).abs() < 1e-12, "{body}: {got} vs {min}");
    }
    // Verdicts: ST1's Sun keep-out fails (README), knowledge passes at the
    // default; the margins are the requirement minus the worst peak.
    assert_eq!(row["req.sun_keepout.ST1.pass"], false);
    let peak = cov["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["peak_attitude_3sigma_arcsec"][0].as_f64().unwrap())
        .fold(0.0, f64::max);
    let m = row["req.attitude_knowledge.roll.margin_arcsec"]
        .as_f64()
        .unwrap();
    assert!((m - (12.0 - peak)).abs() < 1e-9, "{m} {peak}");
    assert_eq!(row["req.attitude_knowledge.roll.pass"], true);
    assert_eq!(row["req.all_pass"], false);
}

#[test]
fn grid_and_zip_rows_come_in_order_with_log_values() {
    let d = tempfile::tempdir().unwrap();
    let grid = sweep_json(
        d.path(),
        "[sweep]\nmode = \"grid\"\n[sweep.keys]\n\"fused_measurement.nea_arcsec_3sigma\" = { log_from = 5.0, to = 40.0, count = 4 }\n\"trackers.ST1.sun_keepout_deg\" = [25, 35]\n",
        &[],
    );
    let rows = grid.as_array().unwrap();
    assert_eq!(rows.len(), 8);
    let nea: Vec<f64> = rows
        .iter()
        .map(|r| r["fused_measurement.nea_arcsec_3sigma"].as_f64().unwrap())
        .collect();
    assert_eq!(nea, [5.0, 5.0, 10.0, 10.0, 20.0, 20.0, 40.0, 40.0]);
    let ko: Vec<f64> = rows
        .iter()
        .map(|r| r["trackers.ST1.sun_keepout_deg"].as_f64().unwrap())
        .collect();
    assert_eq!(ko, [25.0, 35.0, 25.0, 35.0, 25.0, 35.0, 25.0, 35.0]);
    // The swept keys come first in each row, as written.
    let f = d.path().join("spec.toml");
    let mut a = vec!["sweep", f.to_str().unwrap(), "--json", "--quiet"];
    a.extend(QUICK);
    let o = adkit(&a);
    let text = String::from_utf8(o.stdout).unwrap();
    let first_row = &text[..text.find("},").unwrap()];
    let at = |k: &str| first_row.find(&format!("\"{k}\": ")).unwrap();
    assert!(at("fused_measurement.nea_arcsec_3sigma") < at("trackers.ST1.sun_keepout_deg"));
    assert!(at("trackers.ST1.sun_keepout_deg") < at("no-gap.roll.attitude_3sigma_arcsec"));
    assert!(at("no-gap.roll.attitude_3sigma_arcsec") < at("keepout.sun.min_margin_deg"));
    // More tracker noise, more attitude error; the keep-out angle moves ST1's margin by 10 deg.
    let att = |r: &serde_json::Value| r["no-gap.roll.attitude_3sigma_arcsec"].as_f64().unwrap();
    assert!(att(&rows[0]) < att(&rows[2]) && att(&rows[2]) < att(&rows[4]));
    let ko_margin = |r: &serde_json::Value| r["req.sun_keepout.ST1.margin_deg"].as_f64().unwrap();
    assert!((ko_margin(&rows[0]) - ko_margin(&rows[1]) - 10.0).abs() < 1e-9);
    let zip = sweep_json(
        d.path(),
        "[sweep]\nmode = \"zip\"\n[sweep.keys]\n\"fused_measurement.nea_arcsec_3sigma\" = [5.0, 40.0]\n\"trackers.ST1.sun_keepout_deg\" = { from = 25, to = 35, count = 2 }\n",
        &[],
    );
    let z = zip.as_array().unwrap();
    assert_eq!(z.len(), 2);
    assert_eq!(z[1]["fused_measurement.nea_arcsec_3sigma"], 40.0);
    assert_eq!(z[1]["trackers.ST1.sun_keepout_deg"], 35.0);
    // The zipped designs are the grid's first and last.
    assert_eq!(
        z[0]["no-gap.roll.attitude_3sigma_arcsec"],
        rows[0]["no-gap.roll.attitude_3sigma_arcsec"]
    );
    assert_eq!(
        z[1]["no-gap.roll.attitude_3sigma_arcsec"],
        rows[7]["no-gap.roll.attitude_3sigma_arcsec"]
    );
}

#[test]
fn a_failing_design_is_a_row_with_the_set_message() {
    let d = tempfile::tempdir().unwrap();
    let rows = sweep_json(
        d.path(),
        "[sweep]\n[sweep.keys]\n\"gyro.arw_deg_per_sqrt_s_3sigma\" = [5.8903e-6, -1.0, \"fast\"]\n",
        &[],
    );
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 3);
    assert!(rows[0].get("error").is_none());
    for (i, v) in [(1, "-1"), (2, "\"fast\"")] {
        let mut a = vec!["covariance".to_string()];
        a.extend(QUICK.map(String::from));
        a.extend([
            "--set".into(),
            format!("gyro.arw_deg_per_sqrt_s_3sigma={v}"),
        ]);
        let o = run_s(&a);
        assert_eq!(o.status.code(), Some(2));
        let want = stderr(&o)
            .trim()
            .strip_prefix("adkit: error: ")
            .unwrap()
            .to_string();
        assert_eq!(rows[i]["error"], want.as_str(), "row {i}");
        assert!(rows[i].get("no-gap.roll.attitude_3sigma_arcsec").is_none());
    }
}

#[test]
fn a_sweep_is_the_same_on_one_and_two_threads() {
    let d = tempfile::tempdir().unwrap();
    let f = write(
        d.path(),
        "spec.toml",
        "[sweep]\n[sweep.keys]\n\"gyro.rrw_deg_per_sqrt_s3_3sigma\" = { log_from = 1e-8, to = 1e-7, count = 3 }\n\"trackers.ST2.sun_keepout_deg\" = [20, 30]\n",
    );
    let run = |threads: &str| {
        let mut a = vec!["sweep", f.as_str(), "--json", "--quiet"];
        a.extend(QUICK);
        let o = Command::new(env!("CARGO_BIN_EXE_adkit"))
            .args(&a)
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        o.stdout
    };
    assert_eq!(run("1"), run("2"));
}

#[test]
fn bad_sweep_specs_are_refused_naming_the_key() {
    let d = tempfile::tempdir().unwrap();
    let f = |name: &str, text: &str| write(d.path(), name, text);
    let arw = "\"gyro.arw_deg_per_sqrt_s_3sigma\"";
    let cases: Vec<(String, Vec<String>)> = vec![
        (format!("[sweep]\nmode = \"diagonal\"\n[sweep.keys]\n{arw} = [1e-6]\n"), vec!["sweep.mode".into(), "\"grid\", \"zip\"".into()]),
        (format!("[sweep]\nmode = \"zip\"\n[sweep.keys]\n{arw} = [1e-6, 2e-6]\n\"fused_measurement.nea_arcsec_3sigma\" = [5.0]\n"), vec!["sweep.keys.\"fused_measurement.nea_arcsec_3sigma\"".into(), "zip".into()]),
        (format!("[sweep]\n[sweep.keys]\n{arw} = {{ from = 1e-6, to = 2e-6, count = 0 }}\n"), vec![format!("sweep.keys.{arw}.count"), "at least 1".into()]),
        (format!("[sweep]\n[sweep.keys]\n{arw} = {{ log_from = 0.0, to = 2e-6, count = 3 }}\n"), vec![format!("sweep.keys.{arw}.log_from"), "greater than 0".into()]),
        (format!("[sweep]\n[sweep.keys]\n{arw} = {{ log_from = 1.0, to = -2.0, count = 3 }}\n"), vec![format!("sweep.keys.{arw}.to"), "greater than 0".into()]),
        (format!("[sweep]\n[sweep.keys]\n{arw} = {{ from = 1.0, upto = 2.0, count = 3 }}\n"), vec![format!("sweep.keys.{arw}.upto")]),
        (format!("[sweep]\n[sweep.keys]\n{arw} = []\n"), vec![format!("sweep.keys.{arw}"), "at least one value".into()]),
        ("[sweep]\n[sweep.keys]\n\"gyro.arw_deg_per_sqrt_s_3sgima\" = [1e-6]\n".into(), vec!["sweep.keys.\"gyro.arw_deg_per_sqrt_s_3sgima\"".into(), "did you mean".into()]),
        ("[sweep]\n[sweep.keys]\n\"trackers.ST7.sun_keepout_deg\" = [30]\n".into(), vec!["sweep.keys.\"trackers.ST7.sun_keepout_deg\"".into(), "ST7".into()]),
        ("[sweep]\n[sweep.keys]\n\"gyro\" = [1]\n".into(), vec!["sweep.keys.gyro".into(), "is a table".into()]),
        (format!("[sweep]\n[sweep.keys]\n{arw} = {{ from = 1e-6, to = 2e-6, count = 1000 }}\n\"fused_measurement.nea_arcsec_3sigma\" = {{ from = 1, to = 2, count = 1000 }}\n"), vec!["sweep.keys".into(), "1000000 designs".into(), "at most 100000".into()]),
        ("[sweep]\n[sweep.keys]\n".into(), vec!["sweep.keys".into(), "at least one key".into()]),
        (format!("[sweep]\n[sweep.keys]\n{arw} = [1e-6]\n[gyro]\nx = 1\n"), vec!["unknown key `gyro`".into()]),
        ("[sweep]\nkeys = 3\n".to_string(), vec!["sweep.keys".into()]),
        (format!("[sweep]\n[sweep.keys]\n{arw} = [[1.0]]\n"), vec![format!("sweep.keys.{arw}[0]"), "a number, string or boolean".into()]),
    ];
    for (i, (text, needles)) in cases.iter().enumerate() {
        let p = f(&format!("bad{i}.toml"), text);
        let needles: Vec<&str> = needles.iter().map(String::as_str).collect();
        expect_input_error(&["sweep", &p, "--quiet"], &needles);
    }
    // The same checks in a scenario's own [sweep] (also for other commands).
    let sc = f(
        "sc.toml",
        &format!(
            "{DEFAULT}\n[sweep]\n[sweep.keys]\n{arw} = {{ from = 1e-6, to = 2e-6, count = 0 }}\n"
        ),
    );
    expect_input_error(
        &["keepout", "--scenario", &sc],
        &["sweep.keys", "count", "at least 1"],
    );
    // No spec and no [sweep].
    expect_input_error(&["sweep", "--quiet"], &["no sweep", "[sweep]"]);
    expect_input_error(
        &["sweep", "/nonexistent/spec.toml"],
        &["cannot read sweep spec"],
    );
}

#[test]
fn a_scenario_sweep_round_trips_and_leaves_other_commands_alone() {
    let d = tempfile::tempdir().unwrap();
    let sc = write(
        d.path(),
        "sc.toml",
        &format!("{DEFAULT}\n[sweep]\n[sweep.keys]\n# the gyro\n\"gyro.arw_deg_per_sqrt_s_3sigma\" = [2.9e-6, 5.8903e-6]\n\"fused_measurement.nea_arcsec_3sigma\" = {{ log_from = 5.0, to = 20.0, count = 3 }}\n"),
    );
    // `scenario show` prints a file that loads back, with the sweep in it.
    let shown = adkit(&["scenario", "show", "--scenario", &sc]);
    assert!(shown.status.success(), "{}", stderr(&shown));
    let text = String::from_utf8(shown.stdout).unwrap();
    assert!(text.contains("mode = \"grid\" # default"), "{text}");
    let back = write(d.path(), "back.toml", &text);
    let again = adkit(&["scenario", "show", "--scenario", &back]);
    assert_eq!(String::from_utf8(again.stdout).unwrap(), text);
    // Other commands do as they did without it.
    let mut a = vec!["keepout", "--json", "--scenario", sc.as_str()];
    a.extend(QUICK);
    let with = adkit(&a);
    let mut a = vec!["keepout", "--json"];
    a.extend(QUICK);
    let without = adkit(&a);
    assert!(with.status.success(), "{}", stderr(&with));
    assert_eq!(with.stdout, without.stdout);
    // `adkit sweep` without a spec runs the scenario's, and so do files
    // loaded back from `scenario show`.
    let mut a = vec!["sweep", "--json", "--quiet", "--scenario", back.as_str()];
    a.extend(QUICK);
    let rows = json_out(&adkit(&a));
    assert_eq!(rows.as_array().unwrap().len(), 6);
}

/// A scenario whose sweep's values are hostile strings (the free-text title).
fn hostile_sweep_scenario(dir: &Path) -> String {
    write(
        dir,
        "hostile.toml",
        &format!("{DEFAULT}\n[sweep]\n[sweep.keys]\nname = [\"=cmd|' /C calc'!A0\", \"a,b \\\"q\\\"\", \"<script>alert(1)</script>\"]\n"),
    )
}

#[test]
fn hostile_sweep_values_are_escaped_in_csv_and_html() {
    let d = tempfile::tempdir().unwrap();
    let sc = hostile_sweep_scenario(d.path());
    let out = d.path().join("sw");
    let mut a = vec![
        "sweep",
        "--quiet",
        "--scenario",
        sc.as_str(),
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend(QUICK);
    let o = adkit(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(
        lines[0].starts_with("name,no-gap.roll.attitude_3sigma_arcsec,"),
        "{}",
        lines[0]
    );
    assert_eq!(lines.len(), 4);
    assert!(lines[1].starts_with("'=cmd|' /C calc'!A0,"), "{}", lines[1]);
    assert!(lines[2].starts_with("\"a,b \"\"q\"\"\","), "{}", lines[2]);
    // Every row has as many fields as the header (quoted commas are one field).
    let fields = |l: &str| {
        let mut n = 1;
        let mut quoted = false;
        for c in l.chars() {
            match c {
                '"' => quoted = !quoted,
                ',' if !quoted => n += 1,
                _ => {}
            }
        }
        n
    };
    for l in &lines {
        assert_eq!(fields(l), fields(lines[0]), "{l}");
    }
    // The report's sweep section escapes them in HTML and Markdown.
    let rep = d.path().join("rep");
    let mut a = vec![
        "report",
        "--quiet",
        "--runs",
        "0",
        "--scenario",
        sc.as_str(),
        "--out",
        rep.to_str().unwrap(),
    ];
    a.extend(QUICK);
    let o = adkit(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    let html = std::fs::read_to_string(rep.join("index.html")).unwrap();
    assert!(html.contains("<h2 id=\"sweep\">"));
    assert!(!html.contains("<script>alert"), "raw script in the HTML");
    assert!(html.contains("&lt;script&gt;alert(1)&lt;/script&gt;"));
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert!(md.contains("## Trade study (sweep)") && !md.contains("<script>"));
    assert!(rep.join("sweep.csv").exists() && rep.join("sweep.json").exists());
}

#[test]
fn sweep_out_writes_the_table_and_figures() {
    let d = tempfile::tempdir().unwrap();
    let one_d = write(
        d.path(),
        "one.toml",
        "[sweep]\n[sweep.keys]\n\"fused_measurement.bias_arcsec_3sigma\" = { from = 6, to = 14, count = 3 }\n",
    );
    let out = d.path().join("one");
    let mut a = vec![
        "sweep",
        one_d.as_str(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend(QUICK);
    let o = adkit(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("Sweep: 3 design(s)"), "{text}");
    for f in [
        "sweep.csv",
        "sweep.csv.json",
        "sweep.json",
        "sweep_attitude.svg",
        "sweep_attitude.png",
        "sweep_drift.png",
        "sweep_keepout.png",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let svg = std::fs::read_to_string(out.join("sweep_attitude.svg")).unwrap();
    assert!(
        svg.contains("requirement 12"),
        "the requirement line is labelled"
    );
    let two_d = write(
        d.path(),
        "two.toml",
        "[sweep]\n[sweep.keys]\n\"gyro.arw_deg_per_sqrt_s_3sigma\" = [2.9e-6, 5.9e-6]\n\"fused_measurement.bias_arcsec_3sigma\" = [6, 14]\n",
    );
    let out = d.path().join("two");
    let mut a = vec![
        "sweep",
        two_d.as_str(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend(QUICK);
    let o = adkit(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("sweep_attitude_heatmap.png").exists());
    // CSV numbers read back to the JSON's.
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap()).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row1: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "lunar-gap.yaw.peak_attitude_3sigma_arcsec")
        .unwrap();
    assert_eq!(
        row1[col].parse::<f64>().unwrap(),
        json[0]["lunar-gap.yaw.peak_attitude_3sigma_arcsec"]
            .as_f64()
            .unwrap()
    );
    // --out refuses a foreign folder before computing.
    std::fs::write(out.join("mine.txt"), "x").unwrap();
    let o = adkit(&a);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn the_inverse_design_limit_meets_the_requirement_and_just_above_fails() {
    let mut a = vec![
        "design",
        "--param",
        "gyro.arw_deg_per_sqrt_s_3sigma",
        "--json",
        "--quiet",
    ];
    a.extend(QUICK);
    let j = json_out(&adkit(&a));
    let p = &j[0];
    assert_eq!(p["key"], "gyro.arw_deg_per_sqrt_s_3sigma");
    assert_eq!(p["current"], 5.8903e-6);
    let reqs = p["requirements"].as_array().unwrap();
    assert_eq!(reqs.len(), 6, "attitude and drift, three axes each");
    let roll = reqs
        .iter()
        .find(|r| r["requirement"] == "attitude_knowledge" && r["subject"] == "roll")
        .unwrap();
    assert_eq!(roll["outcome"], "found", "{roll}");
    assert_eq!(roll["monotone"], true);
    let x = roll["largest_meeting"].as_f64().unwrap();
    assert!(
        x > 5.8903e-6,
        "the default meets it, so the limit is above: {x}"
    );
    // Independently: the worst peak roll attitude of `adkit covariance` at x
    // and just above it.
    let worst_peak = |arw: f64| {
        let mut a = vec!["covariance".to_string(), "--json".into()];
        a.extend(QUICK.map(String::from));
        a.extend([
            "--set".into(),
            format!("gyro.arw_deg_per_sqrt_s_3sigma={arw:e}"),
        ]);
        let cov = json_out(&run_s(&a));
        cov["cases"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["peak_attitude_3sigma_arcsec"][0].as_f64().unwrap())
            .fold(0.0, f64::max)
    };
    let at = worst_peak(x);
    assert!(at <= 12.0, "meets at the limit: {at}");
    assert!(
        (12.0 - at) / 12.0 < 1e-3,
        "within the tolerance of the limit: {at}"
    );
    let above = worst_peak(x * (1.0 + 2e-3));
    assert!(above > 12.0, "fails just above the limit: {above}");
    // The text says it in words.
    let mut a = vec![
        "design",
        "--param",
        "gyro.arw_deg_per_sqrt_s_3sigma",
        "--quiet",
    ];
    a.extend(QUICK);
    let o = adkit(&a);
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("gyro.arw_deg_per_sqrt_s_3sigma may grow"),
        "{text}"
    );
    assert!(
        text.contains("before roll attitude knowledge fails"),
        "{text}"
    );
}

#[test]
fn design_reports_requirements_met_or_failed_everywhere_and_bad_params() {
    // The initial bias uncertainty only sets the start-up transient: met
    // for every value up to the end of the search.
    let mut a = vec![
        "design",
        "--param",
        "gyro.initial_bias_deg_per_hr_3sigma",
        "--json",
        "--quiet",
    ];
    a.extend(QUICK);
    let j = json_out(&adkit(&a));
    for r in j[0]["requirements"].as_array().unwrap() {
        assert_eq!(r["outcome"], "met_everywhere", "{r}");
    }
    // With a 1 arcsec requirement the tracker bias fails down to its
    // smallest value... and 0 is allowed, so the search halves to its end.
    let mut a = vec![
        "design",
        "--param",
        "fused_measurement.nea_arcsec_3sigma",
        "--json",
        "--quiet",
        "--set",
        "requirements.attitude_knowledge_arcsec_3sigma=[0.5,0.5,0.5]",
    ];
    a.extend(QUICK);
    let j = json_out(&adkit(&a));
    let roll = &j[0]["requirements"][0];
    assert_eq!(roll["outcome"], "fails_everywhere", "{roll}");
    expect_input_error(
        &["design", "--param", "gyro.nonsense"],
        &["--param gyro.nonsense"],
    );
    expect_input_error(
        &["design", "--param", "trackers.ST1.name"],
        &["--param trackers.ST1.name", "not a number"],
    );
}

#[test]
fn the_sweep_example_runs() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let spec = root.join("examples/sweep/gyro_tracker.toml");
    let mut a = vec!["sweep", spec.to_str().unwrap(), "--json", "--quiet"];
    a.extend(QUICK);
    let rows = json_out(&adkit(&a));
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 25);
    assert!(rows.iter().all(|r| r.get("error").is_none()));
}

#[test]
fn design_reports_a_non_monotone_metric_and_the_update_interval_lattice() {
    // The update interval is a whole multiple of the 0.5 s sample period;
    // with "skip" windows the peak error over the last orbit depends on how
    // the windows fall on the gaps, so it is not monotone.
    let mut a = vec![
        "design",
        "--param",
        "filter.update_interval_s",
        "--json",
        "--quiet",
    ];
    a.extend(QUICK);
    let j = json_out(&adkit(&a));
    let reqs = j[0]["requirements"].as_array().unwrap();
    let flagged: Vec<&serde_json::Value> = reqs.iter().filter(|r| r["monotone"] == false).collect();
    assert!(!flagged.is_empty(), "{reqs:?}");
    // Independently: the worst peak (the verdict's value) at the two points
    // reported, from `adkit covariance`: the margin does rise.
    for r in flagged {
        let field = if r["requirement"] == "attitude_knowledge" {
            "peak_attitude_3sigma_arcsec"
        } else {
            "peak_drift_3sigma_deg_per_hr"
        };
        let ax = ["roll", "pitch", "yaw"]
            .iter()
            .position(|a| r["subject"] == *a)
            .unwrap();
        let at = &r["not_monotone_at"];
        let worst_peak = |x: f64| {
            let mut a = vec!["covariance".to_string(), "--json".into()];
            a.extend(QUICK.map(String::from));
            a.extend(["--set".into(), format!("filter.update_interval_s={x}")]);
            let cov = json_out(&run_s(&a));
            cov["cases"]
                .as_array()
                .unwrap()
                .iter()
                .map(|c| c[field][ax].as_f64().unwrap())
                .fold(0.0, f64::max)
        };
        let (x0, x1) = (at["x0"].as_f64().unwrap(), at["x1"].as_f64().unwrap());
        assert!(x1 > x0);
        // The margin rises where the worst peak falls.
        assert!(worst_peak(x1) < worst_peak(x0), "{at}");
        // The answers are valid update intervals (whole multiples of 0.5 s).
        if let Some(x) = r["largest_meeting"].as_f64() {
            assert_eq!((x * 2.0).fract(), 0.0, "{x}");
        }
    }
    // A requirement met at every interval is met up to the end of the
    // key's range: 1000 s (2000 tracker samples per window at most).
    for r in reqs.iter().filter(|r| r["outcome"] == "met_everywhere") {
        assert_eq!(r["up_to"], 1000.0, "{r}");
    }
}

#[test]
fn dark_limb_keepout_is_checked() {
    for (bad, why) in [("200", "0 to 180"), ("-1", "0 to 180"), ("nan", "finite")] {
        expect_input_error(
            &[
                "keepout",
                "--set",
                &format!("trackers.ST1.dark_limb_keepout_deg={bad}"),
            ],
            &["trackers.ST1.dark_limb_keepout_deg", why],
        );
    }
    expect_input_error(
        &[
            "keepout",
            "--set",
            "trackers.ST1.dark_limb_keepout_deg=\"wide\"",
        ],
        &["trackers.ST1.dark_limb_keepout_deg"],
    );
}

/// Intervals `[start_s, end_s)` of a JSON array.
fn json_intervals(v: &serde_json::Value) -> Vec<(f64, f64)> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|i| (i["start_s"].as_f64().unwrap(), i["end_s"].as_f64().unwrap()))
        .collect()
}

#[test]
fn keepout_k_of_n_and_the_dark_limb_in_json() {
    // One of two heads: short only when both are blind at once. Checked
    // against the two heads' violations pointwise.
    let o = adkit(&[
        "keepout",
        "--json",
        "--set",
        "requirements.trackers_available_min=1",
        "--set",
        "trackers.ST1.dark_limb_keepout_deg=10",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let scenes = v["availability"].as_array().unwrap();
    assert_eq!(scenes.len(), 5 * 3);
    let cases = v["cases"].as_array().unwrap();
    for s in scenes {
        let k = &s["k_of_n"];
        assert_eq!(k["trackers_available_min"], 1);
        assert_eq!(k["trackers"], 2);
        let short = json_intervals(&k["fewer_than_k"]);
        let heads: Vec<Vec<(f64, f64)>> = cases
            .iter()
            .filter(|c| c["attitude"] == s["attitude"] && c["season"] == s["season"])
            .map(|c| json_intervals(&c["violations"]))
            .collect();
        assert_eq!(heads.len(), 2);
        let within = |set: &[(f64, f64)], t: f64| set.iter().any(|&(a, b)| a <= t && t < b);
        for step in 0..2000 {
            let t = (f64::from(step) + 0.5) * 3.0;
            assert_eq!(
                within(&short, t),
                heads.iter().all(|h| within(h, t)),
                "t {t} in {s}"
            );
        }
        assert_eq!(k["pass"].as_bool().unwrap(), short.is_empty());
    }
    // Only ST1 shows its dark-limb keep-out.
    for c in cases {
        assert_eq!(
            c.get("dark_limb_keepout_deg").is_some(),
            c["tracker"] == "ST1",
            "{c}"
        );
    }
}

#[test]
fn dated_timeline_reports_k_of_n() {
    let o = adkit(&[
        "keepout",
        "--start",
        "2026-04-10T00:00:00",
        "--end",
        "2026-04-12T00:00:00",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let a = &v["availability"];
    // Default k = n = 2: fewer than 2 whenever either head is blind.
    assert_eq!(a["trackers_available_min"], 2);
    let short = json_intervals(&a["fewer_than_k"]);
    let blind: Vec<Vec<(f64, f64)>> = v["trackers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| json_intervals(&t["blind"]["intervals"]))
        .collect();
    let within = |set: &[(f64, f64)], t: f64| set.iter().any(|&(a, b)| a <= t && t < b);
    for step in 0..17_280 {
        let t = (f64::from(step) + 0.5) * 10.0;
        assert_eq!(
            within(&short, t),
            blind.iter().any(|h| within(h, t)),
            "t {t}"
        );
    }
    let total: f64 = short.iter().map(|(a, b)| b - a).sum();
    let frac = a["fraction_available"].as_f64().unwrap();
    assert!((frac - (1.0 - total / 172_800.0)).abs() < 1e-12);
}

const THREE_HEAD: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../adkit/tests/data/three_head.toml"
);

#[test]
fn placement_optimises_the_whole_set_and_writes_its_folder() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("p");
    let o = adkit(&[
        "placement",
        "--scenario",
        THREE_HEAD,
        "--grid-deg",
        "20",
        "--top",
        "3",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["method"], "optimise");
    assert_eq!(v["trackers_available_min"], 2);
    let heads = v["heads"].as_array().unwrap();
    assert_eq!(heads.len(), 3);
    for h in heads {
        // The unit vector and its azimuth/elevation agree.
        let b: Vec<f64> = h["boresight_body"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let norm = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        assert!((norm - 1.0).abs() < 1e-9);
        let el = h["elevation_deg"].as_f64().unwrap();
        assert!((b[2].asin().to_degrees() - el).abs() < 1e-6);
        for c in h["obstruction_clearances_deg"]
            .as_object()
            .unwrap()
            .values()
        {
            assert!(c.as_f64().unwrap() >= 0.0, "{h}");
        }
        assert!(h["worst_sun"]["attitude"].is_string());
    }
    for s in v["separations"].as_array().unwrap() {
        assert!(s["separation_deg"].as_f64().unwrap() >= 40.0, "{s}");
    }
    assert_eq!(v["candidates"].as_array().unwrap().len(), 3);
    // The folder: the same JSON, the CSV with its header, a sky map per head.
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("placement.json")).unwrap())
            .unwrap();
    assert_eq!(j, v);
    let csv = std::fs::read_to_string(out.join("placement_candidates.csv")).unwrap();
    assert!(csv.starts_with("rank,stage,set_margin_deg,"));
    assert!(csv.lines().count() > 3);
    for h in ["ST1", "ST2", "ST3"] {
        let svg = std::fs::read_to_string(out.join(format!("skymap_{h}.svg"))).unwrap();
        assert!(svg.contains("body azimuth"));
        let png = std::fs::read(out.join(format!("skymap_{h}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
    // Text: the chosen set, its margins, separations and clearances.
    let o = adkit(&["placement", "--scenario", THREE_HEAD, "--grid-deg", "30"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8(o.stdout).unwrap();
    for want in [
        "Set worst 2-of-3 margin",
        "Pairwise separations",
        "Obstruction clearances",
        "solar-array clearance [deg]",
        "Best candidate sets",
    ] {
        assert!(s.contains(want), "{want}:\n{s}");
    }
}

#[test]
fn placement_grid_method_is_the_single_boresight_search() {
    let o = adkit(&[
        "placement",
        "--method",
        "grid",
        "--grid-deg",
        "30",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let c = v["candidates"].as_array().unwrap();
    assert_eq!(c.len(), 10);
    let s: Vec<f64> = c
        .iter()
        .map(|x| {
            x["worst_sun_margin_deg"]
                .as_f64()
                .unwrap()
                .min(x["worst_limb_margin_deg"].as_f64().unwrap())
        })
        .collect();
    assert!(s.windows(2).all(|w| w[0] >= w[1]), "ranked");
}

#[test]
fn placement_bad_options_exit_2_naming_the_option() {
    for (args, want) in [
        (&["placement", "--grid-deg", "0.1"][..], "--grid-deg 0.1"),
        (&["placement", "--grid-deg", "nan"][..], "--grid-deg"),
        (&["placement", "--top", "0"][..], "--top 0"),
        (&["placement", "--top", "1000000"][..], "--top 1000000"),
        (&["placement", "--top=-3"][..], "--top"),
        (&["placement", "--method", "anneal"][..], "--method"),
        (
            &["placement", "--method", "grid", "--grid-deg", "95"][..],
            "--grid-deg 95",
        ),
    ] {
        let o = adkit(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(o.stdout.is_empty());
    }
}

/// A known attitude: a spin of 0.01 rad/s about the mean-of-date z axis,
/// the body on the inertial axes at the mission start.
struct Spin;

const SPIN_RAD_PER_S: f64 = 0.01;

impl adkit::attitude::AttitudeProfile for Spin {
    fn dcm_eci_from_body(&self, t_s: f64) -> nalgebra::Rotation3<f64> {
        nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::z_axis(), SPIN_RAD_PER_S * t_s)
    }
    fn body_rate_body(&self, _t_s: f64) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::new(0.0, 0.0, SPIN_RAD_PER_S)
    }
}

/// The spin written as an AEM (EME2000, UTC, the writer's defaults) every
/// 10 s from 2950 s to 3350 s after the default mission start, and a
/// scenario flying it from 3000 s to 3300 s (relative path).
fn aem_scenario(dir: &Path) -> (String, String) {
    let epoch = adkit::time::parse_epoch("2026-01-01T00:00:00 UTC").unwrap();
    let times: Vec<f64> = (0..=40).map(|k| 2950.0 + 10.0 * k as f64).collect();
    let opts = adkit::io::aem::AemWriteOptions::new("SAT", "2026-001A", "ADKIT-TEST", epoch);
    let text = adkit::io::aem::write_aem(
        &Spin,
        adkit::frame::InertialFrame::MeanOfDate,
        epoch,
        &times,
        &opts,
    )
    .unwrap();
    std::fs::create_dir_all(dir.join("att")).unwrap();
    let aem = write(&dir.join("att"), "plan.aem", &text);
    let schedule = "\n[mission.slew]\nrate_max_deg_per_s = 2.0\naccel_max_deg_per_s2 = 0.5\n\n[[mission.attitude_schedule]]\nname = \"plan\"\nstart_offset_s = 3000.0\nduration_s = 300.0\nmode = \"aem\"\nfile = \"att/plan.aem\"\n";
    let sc = write(dir, "sched.toml", &format!("{DEFAULT}{schedule}"));
    (sc, aem)
}

#[test]
fn mission_flies_an_aem_segment_and_refuses_a_malformed_one() {
    use adkit::attitude::AttitudeProfile;
    use adkit::orbit::Trajectory;
    let d = tempfile::tempdir().unwrap();
    let (sc_path, aem_path) = aem_scenario(d.path());
    let sets = [
        "mission.duration_days=0.25".to_string(),
        "covariance.orbits=1".to_string(),
    ];
    // The flown law is the file's attitude inside the segment: SLERP
    // carries a constant rate exactly, and the EME2000 round trip (the
    // precession out and back) is exact to rounding.
    let text = std::fs::read_to_string(&sc_path).unwrap();
    let sc = adkit::scenario::load_scenario(&sc_path, &text, &sets)
        .unwrap()
        .scenario;
    let law = adkit::study::mission::attitude_law(&sc).unwrap();
    let m = sc.mission.as_ref().unwrap();
    let adkit::scenario::MissionOrbit::Circular(el) = &m.orbit else {
        panic!("the default flies the circle")
    };
    let sun = adkit::ephem::almanac::AlmanacSunMoon { epoch: m.start };
    for t in [3000.0, 3123.4, 3250.0, 3299.5] {
        let (r, v) = el.state_eci(t + m.orbit_offset_s).unwrap();
        let s = law.sample(t, &r, &v, &adkit::ephem::SunMoonSource::sun_eci(&sun, t));
        let want = Spin.dcm_eci_from_body(t);
        // The angle from the skew part (acos of the trace is blind below
        // about 1e-8 rad).
        let rel = (want.inverse() * s.dcm_eci_from_body).into_inner();
        let skew = nalgebra::Vector3::new(
            rel[(2, 1)] - rel[(1, 2)],
            rel[(0, 2)] - rel[(2, 0)],
            rel[(1, 0)] - rel[(0, 1)],
        );
        let err = (0.5 * skew.norm()).asin();
        assert!(err < 1e-9, "t {t}: {err:e} rad");
        assert!(
            (s.body_rate_body - Spin.body_rate_body(t)).norm() < 1e-9,
            "t {t}"
        );
    }
    // Through the CLI.
    let mut args = vec!["mission", "--scenario", &sc_path, "--json"];
    for s in &sets {
        args.extend(["--set", s]);
    }
    let o = adkit(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let _: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // A malformed record (not a unit quaternion): exit 2, naming the
    // scenario key, the file and the line.
    let aem = std::fs::read_to_string(&aem_path).unwrap();
    let (n, line) = aem
        .lines()
        .enumerate()
        .skip_while(|(_, l)| *l != "DATA_START")
        .nth(3)
        .unwrap();
    let mut fields: Vec<&str> = line.split_whitespace().collect();
    fields[4] = "0.5";
    let bad = aem.replace(line, &fields.join(" "));
    std::fs::write(&aem_path, bad).unwrap();
    let o = adkit(&args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let want_line = format!("line {}", n + 1);
    for w in ["mission.attitude_schedule[0].file", "plan.aem", &want_line] {
        assert!(err.contains(w), "{w:?} not in {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn mission_out_writes_the_flown_attitude_as_an_aem_that_reads_back() {
    use adkit::orbit::Trajectory;
    let d = tempfile::tempdir().unwrap();
    let schedule = "\n[mission.slew]\nrate_max_deg_per_s = 2.0\naccel_max_deg_per_s2 = 0.5\n\n[[mission.attitude_schedule]]\nname = \"stare\"\nstart_offset_s = 3000.0\nduration_s = 600.0\nmode = \"inertial\"\nq_eci_from_body = [0.5, 0.5, 0.5, 0.5]\n\n[[mission.attitude_schedule]]\nname = \"roll\"\nstart_offset_s = 5000.0\nduration_s = 900.0\nmode = \"lvlh\"\nroll_deg = 25.0\n";
    let sc_path = write(d.path(), "sched.toml", &format!("{DEFAULT}{schedule}"));
    let sets = [
        "mission.duration_days=0.25".to_string(),
        "covariance.orbits=1".to_string(),
    ];
    let out = d.path().join("out");
    let out_s = out.to_str().unwrap();
    let mut args = vec!["mission", "--scenario", &sc_path, "--out", out_s];
    for s in &sets {
        args.extend(["--set", s]);
    }
    let o = adkit(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    // The schedule's timeline figure comes with the dated figures, and its
    // spans are the schedule's own (one row per segment, then the slews).
    let fig = std::fs::read_to_string(out.join("dated_attitude_schedule.svg")).unwrap();
    assert!(
        fig.contains("stare (inertial)") && fig.contains("roll (lvlh)"),
        "{fig:.300}"
    );
    assert!(out.join("dated_attitude_schedule.png").exists());
    let aem = adkit::io::aem::read_aem(&out.join("attitude.aem")).unwrap();
    let text = std::fs::read_to_string(&sc_path).unwrap();
    let sc = adkit::scenario::load_scenario(&sc_path, &text, &sets)
        .unwrap()
        .scenario;
    let m = sc.mission.as_ref().unwrap();
    let profile = aem.to_sampled(m.start).unwrap();
    let seg = &profile.segments()[0];
    let (t, q) = (seg.times_s(), seg.q_eci_from_body());
    // The whole quarter day every 10 s, and the four slew edges and four
    // segment edges as records of their own.
    let law = adkit::study::mission::attitude_law(&sc).unwrap();
    let inside = law
        .breakpoints_s()
        .iter()
        .filter(|&&b| b > 0.0 && b < m.duration_s && (b / 10.0).fract().abs() > 1e-9)
        .count();
    assert_eq!(t.len(), 2161 + inside, "{inside}");
    assert!(t[0].abs() < 1e-9 && (t[t.len() - 1] - m.duration_s).abs() < 1e-9);
    let adkit::scenario::MissionOrbit::Circular(el) = &m.orbit else {
        panic!("the default flies the circle")
    };
    let sun = adkit::ephem::almanac::AlmanacSunMoon { epoch: m.start };
    let mut worst = 0.0f64;
    for (&tk, qk) in t.iter().zip(q) {
        let (r, v) = el.state_eci(tk + m.orbit_offset_s).unwrap();
        let s = law.sample(tk, &r, &v, &adkit::ephem::SunMoonSource::sun_eci(&sun, tk));
        let rel = (s.dcm_eci_from_body.inverse() * qk.to_rotation_matrix()).into_inner();
        let skew = nalgebra::Vector3::new(
            rel[(2, 1)] - rel[(1, 2)],
            rel[(0, 2)] - rel[(2, 0)],
            rel[(1, 0)] - rel[(0, 1)],
        );
        // Near identity (the trace would be near 3).
        assert!(rel.trace() > 2.9, "t {tk}");
        worst = worst.max((0.5 * skew.norm()).asin());
    }
    assert!(worst < 1e-9, "worst {worst:e} rad");
}

/// The per-head tracker-error keys: bad values exit 2 naming the key; a
/// run shows the new budget rows and the harmonics' mean, and `scenario
/// show` prints a file with them that loads back.
#[test]
fn tracker_head_error_keys() {
    let pt = "filter.measurement=\"per-tracker\"";
    for (set, key) in [
        (
            "trackers.ST1.misalignment_cross_arcsec_3sigma=-1",
            "trackers.ST1.misalignment_cross_arcsec_3sigma",
        ),
        (
            "trackers.ST2.fov_error_correlation_time_s=0",
            "trackers.ST2.fov_error_correlation_time_s",
        ),
        (
            "trackers.ST1.harmonics=[{multiple=3, axis=\"x\", amplitude_arcsec=1.0, phase_deg=0.0}]",
            "trackers.ST1.harmonics[0].multiple",
        ),
    ] {
        let fov = "trackers.ST2.fov_error_cross_arcsec_3sigma=5";
        expect_input_error(&["covariance", "--set", pt, "--set", fov, "--set", set], &[key]);
    }
    let sets = [
        pt,
        "covariance.orbits=2",
        "trackers.ST1.misalignment_cross_arcsec_3sigma=20",
        "trackers.ST2.fov_error_cross_arcsec_3sigma=5",
        "trackers.ST2.fov_error_correlation_time_s=120",
        "trackers.ST1.harmonics=[{multiple=1, axis=\"cross\", amplitude_arcsec=4.0, phase_deg=30.0}]",
    ];
    let mut args = vec!["covariance", "--json"];
    for s in &sets {
        args.extend(["--set", s]);
    }
    let o = adkit(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let case = &v["cases"][0];
    assert!(case["budget"]["tracker_misalignment"].is_object(), "{case}");
    assert!(case["budget"]["tracker_fov_error"].is_object(), "{case}");
    let h = &case["tracker_harmonics"];
    assert!(
        h["peak_abs_mean_attitude_arcsec"][0].as_f64().unwrap() > 0.0,
        "{h}"
    );
    assert!(h["combined"].as_str().unwrap().contains("3-sigma"));
    let mut args = vec!["scenario", "show"];
    for s in &sets {
        args.extend(["--set", s]);
    }
    let o = adkit(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "s.toml", &String::from_utf8(o.stdout).unwrap());
    let o = adkit(&["scenario", "check", &p]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn mission_montecarlo_starts_late_and_checks_its_lead() {
    let base = [
        "mission",
        "--json",
        "--runs",
        "3",
        "--set",
        "mission.duration_days=1",
        "--set",
        "covariance.orbits=3",
    ];
    let o = adkit(&base);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let case = &v["montecarlo"]["cases"][0];
    // One orbit (the default lead) before the peak window: after the
    // window's start, and the runs' statistics say so.
    let start = case["start_s"].as_f64().expect("a late start");
    assert!(start > 0.0, "{case}");
    assert_eq!(case["failures"], 0);
    // A lead at least the window's: the whole window, as before.
    let mut whole = base.to_vec();
    whole.extend(["--set", "montecarlo.mission_lead_orbits=3"]);
    let o = adkit(&whole);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["montecarlo"]["cases"][0].get("start_s").is_none());
    // A negative lead names the key.
    let mut bad = base.to_vec();
    bad.extend(["--set", "montecarlo.mission_lead_orbits=-1"]);
    let o = adkit(&bad);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("montecarlo.mission_lead_orbits"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn sweep_lists_the_estimated_states_only_when_carried() {
    let d = tempfile::tempdir().unwrap();
    let spec = d.path().join("spec.toml");
    std::fs::write(
        &spec,
        "[sweep]\nmode = \"grid\"\n[sweep.keys]\n\"gyro.scale_factor_ppm_3sigma\" = [100.0, 400.0]\n",
    )
    .unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec![
            "sweep",
            spec.to_str().unwrap(),
            "--json",
            "--quiet",
            "--set",
            "covariance.orbits=1",
            "--set",
            "mission.duration_days=1",
        ];
        args.extend_from_slice(extra);
        let o = adkit(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()
    };
    let v = run(&[
        "--set",
        "gyro.scale_factor_ppm_3sigma=1",
        "--set",
        "filter.estimate.gyro_scale_factor=\"estimate\"",
    ]);
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for (row, prior_ppm) in rows.iter().zip([100.0, 400.0]) {
        // At the LVLH hold's constant rate about the pitch axis the roll
        // and yaw scale factors see no rate: unobservable, the filter
        // keeps their prior (the swept value), and so does the truth.
        for axis in ["x", "z"] {
            for what in ["filter", "true"] {
                let k = format!("no-gap.gyro_scale_factor_{axis}.{what}_3sigma_ppm");
                let got = row[&k].as_f64().unwrap_or_else(|| panic!("no {k}: {row}"));
                assert!((got / prior_ppm - 1.0).abs() < 1e-6, "{k} = {got}");
            }
        }
        // The pitch one sees the orbit rate: observed, below its prior.
        let y = row["no-gap.gyro_scale_factor_y.filter_3sigma_ppm"]
            .as_f64()
            .unwrap();
        assert!(y < prior_ppm, "{y}");
    }
    // Nothing carried: no such column.
    let v = run(&["--set", "gyro.scale_factor_ppm_3sigma=1"]);
    let row = v.as_array().unwrap()[0].as_object().unwrap();
    assert!(
        !row.keys().any(|k| k.contains("gyro_scale_factor")),
        "{row:?}"
    );
}

#[test]
fn scenario_show_round_trips_a_per_head_tracker_bias_choice() {
    let d = tempfile::tempdir().unwrap();
    let sets = [
        "--set",
        "filter.measurement=\"per-tracker\"",
        "--set",
        "trackers.ST2.estimate_bias=\"consider\"",
        "--set",
        "covariance.orbits=1",
    ];
    let mut args = vec!["scenario", "show"];
    args.extend(sets);
    let o = adkit(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("estimate_bias = \"consider\""));
    let p = write(d.path(), "s.toml", &text);
    // The shown file gives the same covariance JSON as the --set's.
    let from_file = adkit(&["covariance", "--json", "--scenario", &p]);
    assert!(from_file.status.success(), "{}", stderr(&from_file));
    let mut args = vec!["covariance", "--json"];
    args.extend(sets);
    let from_sets = adkit(&args);
    let a: serde_json::Value = serde_json::from_slice(&from_file.stdout).unwrap();
    let b: serde_json::Value = serde_json::from_slice(&from_sets.stdout).unwrap();
    assert_eq!(a["cases"], b["cases"]);
    let names: Vec<&str> = a["cases"][0]["estimated_states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 3, "{names:?}");
    assert!(names.iter().all(|n| n.contains("ST2")), "{names:?}");
}

#[test]
fn mission_out_writes_the_final_runs_covariance_json() {
    // `adkit mission --out` writes covariance.json of the final run through
    // the worst real outage: the schema `adkit covariance --out` writes,
    // listed in the manifest, with the peaks `mission --json` reports and
    // an error budget whose shares add up to the run's final variance.
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("m");
    let sets = [
        "--set",
        "mission.duration_days=1",
        "--set",
        "covariance.orbits=2",
    ];
    let mut a = vec!["mission", "--out", out.to_str().unwrap()];
    a.extend_from_slice(&sets);
    let o = adkit(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    let cov: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("covariance.json")).unwrap())
            .unwrap();
    let manifest = std::fs::read_to_string(out.join(".adkit-manifest.json")).unwrap();
    assert!(manifest.contains("\"covariance.json\""), "{manifest}");
    let mut a = vec!["mission", "--json"];
    a.extend_from_slice(&sets);
    let o = adkit(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    let mj: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let case = &cov["cases"][0];
    assert_eq!(cov["cases"].as_array().unwrap().len(), 1);
    for (c, m) in [
        ("peak_attitude_3sigma_arcsec", "peak_attitude_3sigma_arcsec"),
        (
            "peak_drift_3sigma_deg_per_hr",
            "peak_drift_3sigma_deg_per_hr",
        ),
    ] {
        assert_eq!(case[c], mj["real_outages"][m], "{c}");
    }
    // Its epochs are the mission window's update epochs.
    let w = &mj["covariance_window"];
    let span = w["end_s"].as_f64().unwrap() - w["start_s"].as_f64().unwrap();
    let epochs = case["epochs"].as_u64().unwrap() as f64;
    assert!((epochs - span / 10.0).abs() <= 1.0, "{epochs} for {span} s");
    // The budget: independent sources, so their variances add up to the
    // final true variance.
    let budget = case["budget"].as_object().unwrap();
    assert!(budget.contains_key("tracker_noise") && budget.contains_key("angle_random_walk"));
    for (key, sum_key) in [
        ("attitude_3sigma_arcsec", "attitude_3sigma_arcsec"),
        ("drift_3sigma_deg_per_hr", "drift_3sigma_deg_per_hr"),
    ] {
        for i in 0..3 {
            let rss = budget
                .values()
                .map(|v| v[key][i].as_f64().unwrap().powi(2))
                .sum::<f64>()
                .sqrt();
            let total = case[sum_key][i].as_f64().unwrap();
            assert!(
                (rss / total - 1.0).abs() < 1e-9,
                "{key}[{i}]: {rss} vs {total}"
            );
        }
    }
    // The same keys as `adkit covariance --out`'s covariance.json.
    let cov_out = d.path().join("c");
    let o = adkit(&[
        "covariance",
        "--out",
        cov_out.to_str().unwrap(),
        "--set",
        "covariance.orbits=2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let plain: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cov_out.join("covariance.json")).unwrap())
            .unwrap();
    let keys =
        |v: &serde_json::Value| -> Vec<String> { v.as_object().unwrap().keys().cloned().collect() };
    assert_eq!(keys(&cov), keys(&plain));
    assert_eq!(keys(case), keys(&plain["cases"][0]));
}

#[test]
fn kompsat_sweeps_and_designs_and_bad_sweep_keys_exit_2() {
    // No star trackers: the sweep runs the two-axis covariance (CSV, JSON,
    // figures; no keep-out columns), and its rows are the covariance
    // command's numbers with the same `--set`s.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let p = root.join("examples/kompsat/scenario.toml");
    let p = p.to_str().unwrap();
    let d = tempfile::tempdir().unwrap();
    let spec = write(
        d.path(),
        "spec.toml",
        "[sweep]\nmode = \"zip\"\n[sweep.keys]\n\"earth_sensors.ES1.noise_roll_deg_3sigma\" = [0.02, 0.08]\n\"earth_sensors.ES2.noise_roll_deg_3sigma\" = [0.02, 0.08]\n",
    );
    let out = d.path().join("sw");
    let o = adkit(&[
        "sweep",
        &spec,
        "--scenario",
        p,
        "--set",
        "covariance.orbits=1.2",
        "--json",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for f in [
        "sweep.csv",
        "sweep.json",
        "sweep_attitude.svg",
        "sweep_drift.png",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    assert!(!out.join("sweep_keepout.svg").exists());
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.contains("baseline.roll.peak_attitude_3sigma_arcsec")
            && header.contains("req.attitude_knowledge.roll.margin_arcsec")
            && !header.contains("keepout."),
        "{header}"
    );
    for (row, noise) in rows.iter().zip(["0.02", "0.08"]) {
        assert!(row.get("error").is_none(), "{row}");
        let o = adkit(&[
            "covariance",
            "--scenario",
            p,
            "--set",
            "covariance.orbits=1.2",
            "--set",
            &format!("earth_sensors.ES1.noise_roll_deg_3sigma={noise}"),
            "--set",
            &format!("earth_sensors.ES2.noise_roll_deg_3sigma={noise}"),
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let c: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let c = &c["cases"][0];
        for (i, ax) in ["roll", "pitch", "yaw"].iter().enumerate() {
            for f in [
                "peak_attitude_3sigma_arcsec",
                "filter_drift_3sigma_deg_per_hr",
            ] {
                let a = row[format!("baseline.{ax}.{f}")].as_f64().unwrap();
                let b = c[f][i].as_f64().unwrap();
                assert!((a - b).abs() <= 1e-12 * b.abs(), "{ax} {f}: {a} vs {b}");
            }
        }
    }
    // Text: no keep-out columns, and why.
    let o = adkit(&[
        "sweep",
        &spec,
        "--scenario",
        p,
        "--set",
        "covariance.orbits=1.2",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("no star trackers") && !text.contains("Sun margin"),
        "{text}"
    );
    // Bad keys: named, exit 2, nothing written.
    for (key, needles) in [
        (
            "trackers.ST1.nea_arcsec_3sigma",
            &["sweep.keys", "no [[trackers]] entries"][..],
        ),
        (
            "earth_sensors.ES3.noise_roll_deg_3sigma",
            &["sweep.keys", "ES3", "ES1, ES2"][..],
        ),
    ] {
        let bad = write(
            d.path(),
            "bad.toml",
            &format!("[sweep]\n[sweep.keys]\n\"{key}\" = [0.05]\n"),
        );
        let o = adkit(&[
            "sweep",
            &bad,
            "--scenario",
            p,
            "--out",
            d.path().join("bad").to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{key}: {}", stderr(&o));
        for n in needles {
            assert!(stderr(&o).contains(n), "{key}: {n} in {}", stderr(&o));
        }
        assert!(!d.path().join("bad").exists());
    }
    // The inverse design: a key that is not a number is refused (exit 2);
    // the placement search stays refused (it places star trackers).
    expect_input_error(
        &[
            "design",
            "--param",
            "earth_sensors.ES1.name",
            "--scenario",
            p,
        ],
        &["--param earth_sensors.ES1.name"],
    );
    expect_input_error(
        &["placement", "--scenario", p],
        &["trackers", "adkit placement"],
    );
}
