//! `adkit gyro allan`: text, JSON, the `--out` files (the CSV loads: header
//! first, units in the names, numeric cells) and bad input (exit code 2, the
//! option named, nothing written).

mod common;
use common::{adkit, stderr};

#[test]
fn allan_writes_the_files_and_the_csv_loads() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("allan");
    let o = adkit(&[
        "gyro",
        "allan",
        "--sim-hours",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("ARW: the N*T^-1/2 line at T = 1 h"), "{text}");
    assert!(text.contains("model inside the interval at "), "{text}");
    assert!(text.contains("period average") || text.contains("average rate over its period"));
    for f in [
        "allan.csv",
        "allan.json",
        "allan.svg",
        "allan.png",
        ".adkit-manifest.json",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("allan.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        &header[..8],
        &[
            "cluster_time_s",
            "model_adev_deg_per_hr",
            "arw_adev_deg_per_hr",
            "rrw_adev_deg_per_hr",
            "gm_adev_deg_per_hr",
            "arw_share",
            "rrw_share",
            "gm_share"
        ]
    );
    assert!(header.contains(&"sim_adev_deg_per_hr") && header.contains(&"sim_upper_deg_per_hr"));
    let mut rows = 0;
    let mut with_sim = 0;
    let mut last_t = 0.0;
    for l in lines {
        let cells: Vec<&str> = l.split(',').collect();
        assert_eq!(cells.len(), header.len(), "{l}");
        let t: f64 = cells[0].parse().unwrap();
        assert!(t > last_t, "ascending cluster times");
        last_t = t;
        for c in &cells[..8] {
            assert!(c.parse::<f64>().unwrap().is_finite(), "{l}");
        }
        if !cells[8].is_empty() {
            with_sim += 1;
            for c in &cells[8..] {
                assert!(c.parse::<f64>().unwrap().is_finite(), "{l}");
            }
            // The model (column 1) and the interval around the estimate.
            let (lo, hi): (f64, f64) = (cells[9].parse().unwrap(), cells[10].parse().unwrap());
            let est: f64 = cells[8].parse().unwrap();
            assert!(lo < est && est < hi, "{l}");
        }
        rows += 1;
    }
    assert!(rows > 40 && with_sim > 20, "{rows} {with_sim}");
    let svg = std::fs::read_to_string(out.join("allan.svg")).unwrap();
    assert!(svg.contains("deg/h") && svg.contains("ARW"));
    // --json: numbers as numbers, the same seed as the Monte Carlo.
    let o = adkit(&["gyro", "allan", "--sim-hours", "0.5", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["sim"]["seed"], 1);
    assert!(v["datasheet"]["arw_at_1h"]["adev_deg_per_hr"].is_f64());
    assert!(v["sim"]["points"][0]["sim_adev_deg_per_hr"].is_f64());
    assert!(v["model"]["arw_deg_per_sqrt_hr"].is_f64());
}

#[test]
fn allan_bad_input_exits_2_naming_the_option() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("allan");
    for (args, needle) in [
        (vec!["--sim-hours", "0"], "--sim-hours 0: must be from"),
        (vec!["--sim-hours", "1e9"], "--sim-hours 1e9"),
        (vec!["--sim-hours=-3"], "--sim-hours -3"),
        (
            vec!["--set", "gyro.sample_period_s=0"],
            "gyro.sample_period_s",
        ),
    ] {
        let mut a = vec!["gyro", "allan", "--out", out.to_str().unwrap()];
        a.extend(args.iter().copied());
        let o = adkit(&a);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(needle), "{args:?}: {e}");
        assert_eq!(e.trim().lines().count(), 1, "{e}");
        assert!(!e.contains("panicked"));
        assert!(!out.exists(), "nothing written");
    }
}
