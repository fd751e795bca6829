//! `adkit filter` on recorded data: the shipped example against its known
//! truth, and bad input (exit code 2, the file and line named, nothing
//! written).

use std::path::{Path, PathBuf};

mod common;
use common::{adkit, stderr};

const HEADER: &str = "time_s,qw,qx,qy,qz,bias_x_deg_per_hr,bias_y_deg_per_hr,bias_z_deg_per_hr,\
attitude_roll_3sigma_arcsec,attitude_pitch_3sigma_arcsec,attitude_yaw_3sigma_arcsec,\
bias_x_3sigma_deg_per_hr,bias_y_3sigma_deg_per_hr,bias_z_3sigma_deg_per_hr,channels_used,\
rejected_samples";

const RAD_TO_ARCSEC: f64 = 180.0 / std::f64::consts::PI * 3600.0;

fn example(name: &str) -> String {
    let p: PathBuf = [
        env!("CARGO_MANIFEST_DIR"),
        "..",
        "..",
        "examples",
        "filter",
        name,
    ]
    .iter()
    .collect();
    p.display().to_string()
}

/// Data rows of a CSV (comments skipped) as (header, rows of cells).
fn csv(text: &str) -> (String, Vec<Vec<String>>) {
    let mut lines = text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
    let header = lines.next().expect("header").to_string();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn nums(row: &[String], cols: std::ops::Range<usize>) -> Vec<f64> {
    row[cols].iter().map(|c| c.parse().unwrap()).collect()
}

// Hamilton quaternions [w, x, y, z], written out so the check does not lean
// on the library under test.
fn qmul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

fn slerp(a: [f64; 4], mut b: [f64; 4], u: f64) -> [f64; 4] {
    let mut d: f64 = (0..4).map(|i| a[i] * b[i]).sum();
    if d < 0.0 {
        b = b.map(|x| -x);
        d = -d;
    }
    let th = d.min(1.0).acos();
    let (wa, wb) = if th < 1e-12 {
        (1.0 - u, u)
    } else {
        (((1.0 - u) * th).sin() / th.sin(), (u * th).sin() / th.sin())
    };
    let q: [f64; 4] = std::array::from_fn(|i| wa * a[i] + wb * b[i]);
    let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    q.map(|x| x / n)
}

/// Rotation vector of `q_true* ⊗ q_est` (estimate minus truth, body axes), rad.
fn attitude_error(q_true: [f64; 4], q_est: [f64; 4]) -> [f64; 3] {
    let c = [q_true[0], -q_true[1], -q_true[2], -q_true[3]];
    let mut d = qmul(c, q_est);
    if d[0] < 0.0 {
        d = d.map(|x| -x);
    }
    let s = (d[1] * d[1] + d[2] * d[2] + d[3] * d[3]).sqrt();
    let angle = 2.0 * s.atan2(d[0]);
    [1, 2, 3].map(|i| if s > 0.0 { angle * d[i] / s } else { 0.0 })
}

#[test]
fn example_estimate_matches_the_known_truth_within_its_3_sigma() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let (g, t, s) = (
        example("gyro.csv"),
        example("tracker.csv"),
        example("scenario.toml"),
    );
    let base = ["filter", "--gyro", &g, "--tracker", &t, "--scenario", &s];

    // Stdout: the CSV.
    let o = adkit(&base);
    assert!(o.status.success(), "{}", stderr(&o));
    let printed = String::from_utf8(o.stdout).unwrap();
    let (header, rows) = csv(&printed);
    assert_eq!(header, HEADER);

    // --out: the same CSV in DIR/estimate.csv, and a one-line summary.
    let mut args = base.to_vec();
    let out_s = out.display().to_string();
    args.extend(["--out", &out_s]);
    let o = adkit(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = String::from_utf8(o.stdout).unwrap();
    assert_eq!(summary.lines().count(), 1, "{summary}");
    assert!(summary.contains("estimate.csv") && summary.contains("3-sigma"));
    assert!(
        summary.contains("; 0 tracker samples rejected by the 8-sigma innovation gate\n"),
        "{summary}"
    );
    let written = std::fs::read_to_string(out.join("estimate.csv")).unwrap();
    assert_eq!(written, printed);

    // One row per 10 s window from the first tracker sample (~0.5 s) to the
    // data's end (600 s); the six windows of the 200-260 s outage only
    // propagate.
    assert_eq!(rows.len(), 59);
    assert_eq!(rows.iter().filter(|r| r[14] == "none").count(), 6);
    assert!(rows
        .iter()
        .all(|r| r.len() == 16 && (r[14] == "fused" || r[14] == "none") && r[15] == "0"));

    // The truth at the final epoch (slerp: exact for the constant rate).
    let truth = std::fs::read_to_string(example("truth.csv")).unwrap();
    let (_, truth) = csv(&truth);
    let last = rows.last().unwrap();
    let t_end: f64 = last[0].parse().unwrap();
    let k = truth
        .iter()
        .position(|r| r[0].parse::<f64>().unwrap() > t_end)
        .unwrap();
    let (t0, t1): (f64, f64) = (
        truth[k - 1][0].parse().unwrap(),
        truth[k][0].parse().unwrap(),
    );
    let q = |r: &[String]| -> [f64; 4] { nums(r, 1..5).try_into().unwrap() };
    let q_true = slerp(q(&truth[k - 1]), q(&truth[k]), (t_end - t0) / (t1 - t0));
    let bias_true = nums(&truth[k], 5..8);

    let err_att = attitude_error(q_true, q(last)).map(|x| x * RAD_TO_ARCSEC);
    let bias_est = nums(last, 5..8);
    let att_3s = nums(last, 8..11);
    let bias_3s = nums(last, 11..14);

    // What to expect, from the physics of the example (gyro ARW
    // σv = 5e-6 rad/√s, tracker σm = 5″ = 2.4e-5 rad at Δt = 0.5 s, bias
    // observed over T ≈ 590 s):
    //  * bias: the attitude drift b·t is seen through the gyro's angle
    //    random walk, so σ_b ≈ σv/√T = 5e-6/√590 = 2.1e-7 rad/s
    //    ≈ 0.042 deg/h (the tracker noise, averaged over ~1080 samples,
    //    adds little): 3σ ≈ 0.13 deg/h;
    //  * attitude: a random walk measured with white noise settles at
    //    σ ≈ √(σv·σm·√Δt) = √(5e-6 · 2.4e-5 · 0.71) ≈ 9e-6 rad ≈ 1.9″ per
    //    axis, a little more with the bias uncertainty and 10 s windows:
    //    3σ ≈ 6-7″.
    // So 0.05 deg/h and 2″ would be only ~1σ bounds; the error bounds
    // are set at about 4σ of these expectations (8″ per axis, 0.17 deg/h),
    // and the filter's own 3σ must agree with the expectation to within a
    // factor of about 1.4.
    for i in 0..3 {
        assert!(
            (4.5..9.0).contains(&att_3s[i]),
            "attitude 3σ {} arcsec, expected ~6-7",
            att_3s[i]
        );
        assert!(
            (0.09..0.18).contains(&bias_3s[i]),
            "bias 3σ {} deg/h, expected ~0.13",
            bias_3s[i]
        );
        let eb = (bias_est[i] - bias_true[i]).abs();
        assert!(
            eb < bias_3s[i],
            "axis {i}: bias error {eb} deg/h ≥ filter 3σ {}",
            bias_3s[i]
        );
        assert!(eb < 0.17, "axis {i}: bias error {eb} deg/h");
        let ea = err_att[i].abs();
        assert!(
            ea < att_3s[i],
            "axis {i}: attitude error {ea}″ ≥ filter 3σ {}″",
            att_3s[i]
        );
        assert!(ea < 8.0, "axis {i}: attitude error {ea}″");
    }
}

#[test]
fn gate_lock_out_after_a_gyro_glitch_re_initialises_and_recovers() {
    // A 0.1 rad/s glitch in one gyro row (line 500, t = 124.25 s) moves the
    // estimate 1.4° off, beyond the 8σ gate: before the re-initialisation
    // every later tracker sample was rejected (831) and the final attitude
    // was 1.41° off while the filter claimed 150″ 3σ.
    let gyro = std::fs::read_to_string(example("gyro.csv")).unwrap();
    let mut l: Vec<String> = gyro.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = l[499].split(',').map(str::to_string).collect();
    assert_eq!(cells[0], "124.25");
    cells[1] = "0.1".into();
    l[499] = cells.join(",");
    let tmp = tempfile::tempdir().unwrap();
    let gp = tmp.path().join("g.csv");
    std::fs::write(&gp, l.join("\n") + "\n").unwrap();
    let (g, t, s) = (
        gp.display().to_string(),
        example("tracker.csv"),
        example("scenario.toml"),
    );
    let out = tmp.path().join("out");
    let out_s = out.display().to_string();
    let o = adkit(&[
        "filter",
        "--gyro",
        &g,
        "--tracker",
        &t,
        "--scenario",
        &s,
        "--out",
        &out_s,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = String::from_utf8(o.stdout).unwrap();
    assert!(
        summary.contains("; filter re-initialised from the tracker 1 time after 3 update windows"),
        "{summary}"
    );
    let (_, rows) = csv(&std::fs::read_to_string(out.join("estimate.csv")).unwrap());
    let rejected: u64 = rows.iter().map(|r| r[15].parse::<u64>().unwrap()).sum();
    assert!((1..200).contains(&rejected), "{rejected} samples rejected");
    // Recovered: the final attitude against the truth within the filter's 3σ.
    let truth = std::fs::read_to_string(example("truth.csv")).unwrap();
    let (_, truth) = csv(&truth);
    let last = rows.last().unwrap();
    let t_end: f64 = last[0].parse().unwrap();
    let k = truth
        .iter()
        .position(|r| r[0].parse::<f64>().unwrap() > t_end)
        .unwrap();
    let (t0, t1): (f64, f64) = (
        truth[k - 1][0].parse().unwrap(),
        truth[k][0].parse().unwrap(),
    );
    let q = |r: &[String]| -> [f64; 4] { nums(r, 1..5).try_into().unwrap() };
    let q_true = slerp(q(&truth[k - 1]), q(&truth[k]), (t_end - t0) / (t1 - t0));
    let err = attitude_error(q_true, q(last)).map(|x| x * RAD_TO_ARCSEC);
    let att_3s = nums(last, 8..11);
    for i in 0..3 {
        assert!(
            err[i].abs() < att_3s[i],
            "axis {i}: attitude error {}″ ≥ filter 3σ {}″",
            err[i],
            att_3s[i]
        );
        assert!(att_3s[i] < 10.0, "axis {i}: 3σ {}″", att_3s[i]);
    }
}

/// A small valid data set: gyro every 0.25 s and a fused attitude every
/// 0.5 s for 20 s, at rest with a constant attitude.
fn gyro_text() -> String {
    let mut s = String::from("time_s,wx_rad_per_s,wy_rad_per_s,wz_rad_per_s\n");
    for k in 1..=80 {
        s.push_str(&format!("{},0.0,0.0,0.0\n", 0.25 * k as f64));
    }
    s
}

fn tracker_text() -> String {
    let mut s = String::from("time_s,tracker,qw,qx,qy,qz\n");
    for k in 1..=40 {
        s.push_str(&format!("{},fused,0.6,0.0,0.8,0.0\n", 0.5 * k as f64));
    }
    s
}

/// Replaces the data row on `line` (1-based; line 1 is the header).
fn with_line(text: &str, line: usize, row: &str) -> String {
    let mut l: Vec<&str> = text.lines().collect();
    l[line - 1] = row;
    l.join("\n") + "\n"
}

/// Runs `adkit filter --out DIR` on the given texts (None: a missing file)
/// and checks exit code 2, that stderr holds every `expect`, and that DIR
/// does not exist.
fn bad(gyro: Option<&str>, tracker: Option<&str>, extra: &[&str], expect: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let dir: &Path = tmp.path();
    let path = |name: &str, text: Option<&str>| {
        let p = dir.join(name);
        if let Some(t) = text {
            std::fs::write(&p, t).unwrap();
        }
        p.display().to_string()
    };
    let g = path("gyro.csv", gyro);
    let t = path("tracker.csv", tracker);
    let out = dir.join("out");
    let out_s = out.display().to_string();
    let mut args = vec!["filter", "--gyro", &g, "--tracker", &t, "--out", &out_s];
    args.extend(extra);
    let o = adkit(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    for x in expect {
        assert!(e.contains(x), "expected {x:?} in: {e}");
    }
    assert!(o.stdout.is_empty());
    assert!(!out.exists(), "output folder written on error");
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "gyro.csv" && n != "tracker.csv")
        .collect();
    assert!(leftovers.is_empty(), "left behind: {leftovers:?}");
}

#[test]
fn the_small_valid_data_set_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let g = tmp.path().join("g.csv");
    let t = tmp.path().join("t.csv");
    std::fs::write(&g, gyro_text()).unwrap();
    std::fs::write(&t, tracker_text()).unwrap();
    let o = adkit(&[
        "filter",
        "--gyro",
        &g.display().to_string(),
        "--tracker",
        &t.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (header, rows) = csv(&String::from_utf8(o.stdout).unwrap());
    assert_eq!(header, HEADER);
    // Windows from the first tracker sample (0.5 s): one ends at 10.5 s;
    // the next would end at 20.5 s, after the data.
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0][0], "10.500000");
}

#[test]
fn missing_timestamp_field_names_the_line() {
    let g = with_line(&gyro_text(), 4, ",0.0,0.0,0.0");
    bad(
        Some(&g),
        Some(&tracker_text()),
        &[],
        &["gyro.csv:4:", "time_s = \"\" is not a number"],
    );
}

#[test]
fn unsorted_timestamps_name_the_line() {
    let t = with_line(&tracker_text(), 5, "1.2,fused,0.6,0.0,0.8,0.0");
    bad(
        Some(&gyro_text()),
        Some(&t),
        &[],
        &[
            "tracker.csv:5:",
            "time_s = 1.2 is not after the previous row (1.5)",
        ],
    );
}

#[test]
fn non_numeric_field_names_the_line() {
    let g = with_line(&gyro_text(), 7, "1.5,0.0,abc,0.0");
    bad(
        Some(&g),
        Some(&tracker_text()),
        &[],
        &["gyro.csv:7:", "wy_rad_per_s = \"abc\" is not a number"],
    );
}

#[test]
fn wrong_column_count_names_the_line() {
    let t = with_line(&tracker_text(), 3, "1.0,fused,0.6,0.0,0.8");
    bad(
        Some(&gyro_text()),
        Some(&t),
        &[],
        &["tracker.csv:3:", "5 columns; expected 6"],
    );
}

#[test]
fn non_unit_quaternion_names_the_line() {
    // [0.606, 0, 0.808, 0] has norm 1.01.
    let t = with_line(&tracker_text(), 6, "2.5,fused,0.606,0.0,0.808,0.0");
    bad(
        Some(&gyro_text()),
        Some(&t),
        &[],
        &["tracker.csv:6:", "quaternion norm 1.010000 is not 1"],
    );
}

#[test]
fn unknown_tracker_name_names_the_line() {
    let t = with_line(&tracker_text(), 9, "4.0,ST9,0.6,0.0,0.8,0.0");
    bad(
        Some(&gyro_text()),
        Some(&t),
        &[],
        &[
            "tracker.csv:9:",
            "tracker \"ST9\" is not a channel",
            "\"fused\"",
        ],
    );
    // Per-tracker mode: "fused" is not a channel, the tracker names are.
    bad(
        Some(&gyro_text()),
        Some(&tracker_text()),
        &["--set", "filter.measurement=per-tracker"],
        &["tracker.csv:2:", "tracker \"fused\"", "ST1, ST2"],
    );
}

#[test]
fn missing_file_is_named() {
    bad(
        None,
        Some(&tracker_text()),
        &[],
        &["cannot read gyro file", "gyro.csv"],
    );
    bad(
        Some(&gyro_text()),
        None,
        &[],
        &["cannot read tracker file", "tracker.csv"],
    );
}

#[test]
fn implausible_gyro_rate_names_the_line_and_value() {
    // 1000 rad/s on line 31 (the data are at rest).
    let g = with_line(&gyro_text(), 31, "7.5,1000.0,0.0,0.0");
    bad(
        Some(&g),
        Some(&tracker_text()),
        &[],
        &[
            "gyro.csv:31:",
            "rate magnitude 57295.779513 deg/s ([1000.0, 0.0, 0.0] rad/s)",
            "filter.max_rate_deg_per_s = 10 deg/s",
        ],
    );
    // The bound is the scenario's: 0.2 rad/s (11.5 deg/s) passes at 12 deg/s.
    let g = with_line(&gyro_text(), 31, "7.5,0.2,0.0,0.0");
    bad(
        Some(&g),
        Some(&tracker_text()),
        &[],
        &["gyro.csv:31:", "11.459156 deg/s"],
    );
    let tmp = tempfile::tempdir().unwrap();
    let (gp, tp) = (tmp.path().join("g.csv"), tmp.path().join("t.csv"));
    std::fs::write(&gp, &g).unwrap();
    std::fs::write(&tp, tracker_text()).unwrap();
    let (gs, ts) = (gp.display().to_string(), tp.display().to_string());
    let o = adkit(&[
        "filter",
        "--gyro",
        &gs,
        "--tracker",
        &ts,
        "--set",
        "filter.max_rate_deg_per_s=12",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The key is checked.
    let o = adkit(&[
        "filter",
        "--gyro",
        &gs,
        "--tracker",
        &ts,
        "--set",
        "filter.max_rate_deg_per_s=0",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("filter.max_rate_deg_per_s"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn tracker_sample_rotated_180_deg_is_rejected_counted_and_named() {
    // [0.6, 0, 0.8, 0] turned 180° about x: [0, 0.6, 0, 0.8] (line 12, t = 5.5 s).
    let t = with_line(&tracker_text(), 12, "5.5,fused,0.0,0.6,0.0,0.8");
    let tmp = tempfile::tempdir().unwrap();
    let (gp, tp) = (tmp.path().join("g.csv"), tmp.path().join("t.csv"));
    std::fs::write(&gp, gyro_text()).unwrap();
    std::fs::write(&tp, &t).unwrap();
    let (gs, ts) = (gp.display().to_string(), tp.display().to_string());
    let out = tmp.path().join("out");
    let out_s = out.display().to_string();
    let o = adkit(&["filter", "--gyro", &gs, "--tracker", &ts, "--out", &out_s]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = String::from_utf8(o.stdout).unwrap();
    assert!(
        summary.contains(
            "; 1 tracker sample rejected by the 8-sigma innovation gate (tracker file line 12)"
        ),
        "{summary}"
    );
    let (header, rows) = csv(&std::fs::read_to_string(out.join("estimate.csv")).unwrap());
    assert_eq!(header, HEADER);
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0][15], "1");
    // The data are at rest with a zero bias: the estimate is unharmed.
    for b in nums(&rows[0], 5..8) {
        assert!(b.abs() < 1e-6, "bias {b} deg/h");
    }
    // Stdout CSV: the count goes to stderr as a note.
    let o = adkit(&["filter", "--gyro", &gs, "--tracker", &ts]);
    assert!(o.status.success());
    assert!(
        stderr(&o).contains(
            "1 tracker sample rejected by the 8-sigma innovation gate (tracker file line 12)"
        ),
        "{}",
        stderr(&o)
    );
    // Without the gate the flipped sample drags the bias tens of deg/h off.
    let o = adkit(&[
        "filter",
        "--gyro",
        &gs,
        "--tracker",
        &ts,
        "--set",
        "filter.innovation_gate_sigma=inf",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, rows) = csv(&String::from_utf8(o.stdout).unwrap());
    assert_eq!(rows[0][15], "0");
    let worst = nums(&rows[0], 5..8)
        .into_iter()
        .fold(0.0f64, |m, b| m.max(b.abs()));
    assert!(worst > 1.0, "bias {worst} deg/h");
    // A gate below 3 sigma is refused by name.
    bad(
        Some(&gyro_text()),
        Some(&tracker_text()),
        &["--set", "filter.innovation_gate_sigma=2"],
        &["filter.innovation_gate_sigma", "2"],
    );
}

#[test]
fn overlong_gyro_line_names_the_line() {
    let g = with_line(&gyro_text(), 5, &format!("1.0,{}", "0".repeat(5000)));
    bad(
        Some(&g),
        Some(&tracker_text()),
        &[],
        &["gyro.csv:5:", "line longer than 4096 bytes"],
    );
}

#[test]
fn carried_states_fly_the_extended_filter_with_their_columns_and_the_gate() {
    // A gyro scale factor estimated and the fused channel's tracker bias
    // considered: the extended filter flies, estimate.csv gains an estimate
    // and a 3σ column per carried state (ppm or arcsec), and the gate still
    // rejects the flipped sample on line 12. At rest the scale factors see
    // no rate (D(ω) = 0), so their 3σ stays at the 300 ppm prior and their
    // estimate at zero; a considered bias is never corrected and, constant,
    // keeps its 10″ prior 3σ (closed forms).
    let t = with_line(&tracker_text(), 12, "5.5,fused,0.0,0.6,0.0,0.8");
    let tmp = tempfile::tempdir().unwrap();
    let (gp, tp) = (tmp.path().join("g.csv"), tmp.path().join("t.csv"));
    std::fs::write(&gp, gyro_text()).unwrap();
    std::fs::write(&tp, &t).unwrap();
    let (gs, ts) = (gp.display().to_string(), tp.display().to_string());
    let out = tmp.path().join("out");
    let out_s = out.display().to_string();
    let sets = [
        "--set",
        "gyro.scale_factor_ppm_3sigma=300",
        "--set",
        "filter.estimate.gyro_scale_factor=\"estimate\"",
        "--set",
        "filter.estimate.tracker_bias=\"consider\"",
    ];
    let mut args = vec!["filter", "--gyro", &gs, "--tracker", &ts, "--out", &out_s];
    args.extend(sets);
    let o = adkit(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = String::from_utf8(o.stdout).unwrap();
    assert!(
        summary.contains("6 calibration states in the extended filter (3 estimated, 3 considered")
            && summary.contains(
                "1 tracker sample rejected by the 8-sigma innovation gate (tracker file line 12)"
            ),
        "{summary}"
    );
    let (header, rows) = csv(&std::fs::read_to_string(out.join("estimate.csv")).unwrap());
    let mut expected = HEADER.to_string();
    for (state, unit) in [
        ("tracker_bias_fused_x", "arcsec"),
        ("tracker_bias_fused_y", "arcsec"),
        ("tracker_bias_fused_z", "arcsec"),
        ("gyro_scale_factor_x", "ppm"),
        ("gyro_scale_factor_y", "ppm"),
        ("gyro_scale_factor_z", "ppm"),
    ] {
        expected.push_str(&format!(",{state}_{unit},{state}_3sigma_{unit}"));
    }
    assert_eq!(header, expected);
    assert_eq!(rows.len(), 1);
    let r = &rows[0];
    // One cell per column, every one but channels_used a number.
    assert_eq!(r.len(), header.split(',').count());
    // The rejected sample leaves the window partial: skipped, as the
    // six-state filter skips it.
    assert_eq!((r[14].as_str(), r[15].as_str()), ("none", "1"));
    // Stdout: the same CSV.
    let mut args = vec!["filter", "--gyro", &gs, "--tracker", &ts];
    args.extend(sets);
    let o = adkit(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        String::from_utf8(o.stdout).unwrap(),
        std::fs::read_to_string(out.join("estimate.csv")).unwrap()
    );
    // Clean data: the window updates, and the carried states keep their
    // closed-form values.
    std::fs::write(&tp, tracker_text()).unwrap();
    let o = adkit(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let (h, rows) = csv(&String::from_utf8(o.stdout).unwrap());
    assert_eq!(h, header);
    let r = &rows[0];
    assert_eq!((r[14].as_str(), r[15].as_str()), ("fused", "0"));
    let cal = nums(r, 16..28);
    for k in 0..3 {
        let (est, s3) = (cal[2 * k], cal[2 * k + 1]);
        assert_eq!(est, 0.0, "tracker bias {k}");
        assert!((s3 - 10.0).abs() < 1e-4, "tracker bias {k}: {s3}″");
        let (est, s3) = (cal[6 + 2 * k], cal[6 + 2 * k + 1]);
        assert!(est.abs() < 1e-6, "scale factor {k}: {est} ppm");
        assert!((s3 - 300.0).abs() < 1e-4, "scale factor {k}: {s3} ppm");
    }
    // The attitude did update: its 3σ is below the 100″-class prior.
    assert!(nums(r, 8..11).iter().all(|a| *a < 10.0), "{r:?}");
}

#[test]
fn a_carried_source_the_truth_lacks_is_refused_by_name() {
    // Estimating the gyro misalignment with no misalignment in the truth.
    bad(
        Some(&gyro_text()),
        Some(&tracker_text()),
        &["--set", "filter.estimate.gyro_misalignment=\"estimate\""],
        &["filter.estimate.gyro_misalignment", "no misalignment"],
    );
    // A per-head choice in fused mode.
    bad(
        Some(&gyro_text()),
        Some(&tracker_text()),
        &["--set", "trackers.ST1.estimate_bias=\"estimate\""],
        &["trackers.ST1.estimate_bias", "per-tracker"],
    );
}
