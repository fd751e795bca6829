//! Hardening, round 3: bounded inputs, no silent wrong sweep rows, options
//! that do not apply, and messages that stay one short line. Each test
//! failed on the code before the fix it names.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{stderr, write};

const DEFAULT: &str = adkit::scenario::DEFAULT_SCENARIO_TOML;
const QUICK: [&str; 4] = ["--set", "covariance.orbits=2", "--set", "keepout.step_s=20"];

/// Runs adkit with stdin closed; a run still going after `limit` is killed
/// and fails the test (a FIFO input used to block forever).
fn adkit_within(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_adkit"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run adkit");
    let t0 = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("adkit {args:?} still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn adkit(args: &[&str]) -> Output {
    adkit_within(args, Duration::from_secs(300))
}

/// Exit 2 with one short line naming every word of `words`.
fn input_error(o: &Output, words: &[&str]) -> String {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    for w in words {
        assert!(e.contains(w), "{e:?} lacks {w:?}");
    }
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    e
}

fn mkfifo(p: &Path) {
    let s = Command::new("mkfifo").arg(p).status().expect("mkfifo");
    assert!(s.success());
}

#[test]
fn devices_and_fifos_are_refused_at_once_naming_the_option() {
    let d = tempfile::tempdir().unwrap();
    let fifo = d.path().join("in.fifo");
    mkfifo(&fifo);
    let f = fifo.to_str().unwrap();
    let quick = Duration::from_secs(20);
    for (args, words) in [
        (
            vec!["scenario", "show", "--scenario", "/dev/zero"],
            vec![
                "--scenario",
                "/dev/zero",
                "a character device, not a regular file",
            ],
        ),
        (
            vec!["scenario", "check", "/dev/zero"],
            vec!["scenario check FILE", "/dev/zero", "a character device"],
        ),
        (
            vec!["covariance", "--scenario", f],
            vec!["--scenario", "a FIFO (named pipe)"],
        ),
        (
            vec!["sweep", "/dev/zero"],
            vec!["sweep spec /dev/zero", "a character device"],
        ),
        (vec!["sweep", f], vec!["sweep spec", "a FIFO"]),
        (
            vec!["scenario", "show", "--scenario", "/dev/stdin"],
            vec!["--scenario", "/dev/stdin", "not a regular file"],
        ),
    ] {
        let o = adkit_within(&args, quick);
        input_error(&o, &words);
    }
    // The filter's CSVs and a shard's files.
    let gyro = write(
        d.path(),
        "g.csv",
        "time_s,wx_rad_per_s,wy_rad_per_s,wz_rad_per_s\n0.25,0,0,0\n",
    );
    let o = adkit_within(&["filter", "--gyro", &gyro, "--tracker", f], quick);
    input_error(
        &o,
        &["tracker file", "a FIFO (named pipe), not a regular file"],
    );
    let o = adkit_within(&["filter", "--gyro", "/dev/zero", "--tracker", f], quick);
    input_error(&o, &["gyro file", "/dev/zero", "a character device"]);
    let shard = d.path().join("shard");
    std::fs::create_dir(&shard).unwrap();
    mkfifo(&shard.join("stats.json"));
    let o = adkit_within(&["montecarlo", "merge", shard.to_str().unwrap()], quick);
    input_error(&o, &["stats.json", "a FIFO"]);
}

#[test]
fn an_aem_fifo_or_device_is_refused_naming_the_segment_key() {
    let d = tempfile::tempdir().unwrap();
    mkfifo(&d.path().join("plan.aem"));
    let schedule = "\n[[mission.attitude_schedule]]\nname = \"plan\"\nstart_offset_s = 0\nduration_s = 60\nmode = \"aem\"\nfile = \"plan.aem\"\n";
    let sc = write(d.path(), "s.toml", &format!("{DEFAULT}{schedule}"));
    let o = adkit_within(&["scenario", "check", &sc], Duration::from_secs(20));
    input_error(
        &o,
        &[
            "mission.attitude_schedule[0].file",
            "a FIFO (named pipe), not a regular file",
        ],
    );
}

#[test]
fn oversized_inputs_are_refused_before_they_are_parsed() {
    let d = tempfile::tempdir().unwrap();
    // 10⁵ schedule segments of padding: 12 MB, over the 8 MiB cap; it is
    // refused from its size, before a byte is parsed.
    let seg = "[[mission.attitude_schedule]]\nname = \"s\"\nstart_offset_s = 0\nduration_s = 1\nmode = \"nadir-yaw-steering\"\n# padding padding padding\n";
    let big = format!("{DEFAULT}{}", seg.repeat(100_000));
    assert!(big.len() > 8 * 1024 * 1024);
    let p = write(d.path(), "big.toml", &big);
    let o = adkit_within(&["scenario", "check", &p], Duration::from_secs(20));
    input_error(
        &o,
        &[
            "scenario file",
            "big.toml",
            "more than the 8388608 bytes allowed",
        ],
    );
    let o = adkit_within(&["sweep", &p], Duration::from_secs(20));
    input_error(
        &o,
        &[
            "sweep spec",
            "big.toml",
            "more than the 8388608 bytes allowed",
        ],
    );
    // Under the cap but with more tables than any scenario needs: refused
    // by the lexical count, before the TOML parser builds them.
    let many = format!("{DEFAULT}{}", "[[a]]\n".repeat(150_000));
    assert!(many.len() < 8 * 1024 * 1024);
    let p = write(d.path(), "many.toml", &many);
    let o = adkit_within(&["scenario", "check", &p], Duration::from_secs(20));
    input_error(&o, &["many.toml", "tables, more than the 50000"]);
}

#[test]
fn options_that_do_not_apply_exit_2_saying_where_they_apply() {
    let o = adkit(&["keepout", "--step", "30"]);
    input_error(
        &o,
        &[
            "--step 30",
            "only to the dated scan, with --start and --end",
        ],
    );
    let o = adkit(&["ephem", "--epoch", "2026-03-20", "--step", "1h"]);
    input_error(&o, &["--step 1h", "only with --count above 1"]);
    // The default step is still an hour.
    let o = adkit(&["ephem", "--epoch", "2026-03-20", "--count", "2", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v[1]["epoch"].as_str().unwrap().contains("01:00:00"), "{v}");
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("mc");
    let o = adkit(&[
        "montecarlo",
        "--shard",
        "0/2",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    input_error(&o, &["--json with --shard", "montecarlo merge"]);
    assert!(!out.exists());
}

#[test]
fn a_sweep_may_not_set_one_value_under_two_spellings() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(
        d.path(),
        "spec.toml",
        "[sweep]\nmode = \"zip\"\n[sweep.keys]\n\"trackers.ST1.sun_keepout_deg\" = [25.0, 30.0]\n\"trackers.0.sun_keepout_deg\" = [26.0, 31.0]\n",
    );
    let mut a = vec!["sweep", spec.as_str(), "--json", "--quiet"];
    a.extend(QUICK);
    let e = input_error(
        &adkit(&a),
        &[
            "spec.toml",
            "\"trackers.0.sun_keepout_deg\"",
            "same scenario value as the sweep key \"trackers.ST1.sun_keepout_deg\"",
        ],
    );
    assert!(!e.contains("embedded"), "{e}");
    // The two sigma forms of one noise key are one value too.
    let spec = write(
        d.path(),
        "spec2.toml",
        "[sweep]\n[sweep.keys]\n\"gyro.arw_deg_per_sqrt_s_3sigma\" = [3e-6]\n\"gyro.arw_deg_per_sqrt_s_1sigma\" = [1e-6]\n",
    );
    input_error(
        &adkit(&["sweep", &spec, "--quiet"]),
        &["arw_deg_per_sqrt_s_1sigma", "same scenario value"],
    );
    // A swept key that a --set also gives is the sweep's to set: the rows
    // show the values flown.
    let spec = write(
        d.path(),
        "spec3.toml",
        "[sweep]\n[sweep.keys]\n\"trackers.ST2.sun_keepout_deg\" = [25.0]\n",
    );
    let mut a = vec![
        "sweep",
        spec.as_str(),
        "--set",
        "trackers.1.sun_keepout_deg=20",
        "--json",
        "--quiet",
    ];
    a.extend(QUICK);
    let o = adkit(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    // And a --set list.
    input_error(
        &adkit(&[
            "scenario",
            "show",
            "--set",
            "trackers.ST1.sun_keepout_deg=25",
            "--set",
            "trackers.0.sun_keepout_deg=26",
        ]),
        &[
            "--set trackers.0.sun_keepout_deg=26",
            "same scenario value as --set trackers.ST1.sun_keepout_deg=25",
        ],
    );
    // Distinct keys of two trackers are fine.
    let o = adkit(&[
        "scenario",
        "show",
        "--set",
        "trackers.ST1.sun_keepout_deg=25",
        "--set",
        "trackers.ST2.sun_keepout_deg=26",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_sweep_spec_names_itself_and_a_huge_range_does_not_overflow() {
    let d = tempfile::tempdir().unwrap();
    let spec = write(
        d.path(),
        "myspec.toml",
        "[sweep]\n[sweep.keys]\n\"gyro.arw_deg_per_sqrt_s_3sgima\" = [1e-6]\n",
    );
    input_error(
        &adkit(&["sweep", &spec, "--quiet"]),
        &[
            "myspec.toml: `sweep.keys.\"gyro.arw_deg_per_sqrt_s_3sgima\"`",
            "did you mean",
        ],
    );
    // -1.7e308 to 1.7e308 in three steps: the middle value is 0, not inf.
    let spec = write(
        d.path(),
        "range.toml",
        "[sweep]\n[sweep.keys]\n\"orbit.altitude_km\" = { from = -1.7e308, to = 1.7e308, count = 3 }\n",
    );
    let o = adkit(&["sweep", &spec, "--json", "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let values: Vec<f64> = rows
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["orbit.altitude_km"].as_f64().unwrap())
        .collect();
    assert_eq!(values, vec![-1.7e308, 0.0, 1.7e308]);
}

#[test]
fn scenario_check_and_report_resolve_the_sweep_keys_before_any_work() {
    let d = tempfile::tempdir().unwrap();
    let sc = write(
        d.path(),
        "s.toml",
        &format!("{DEFAULT}\n[sweep]\n[sweep.keys]\n\"gyro.arw_nonsense\" = [1e-6]\n"),
    );
    input_error(
        &adkit(&["scenario", "check", &sc]),
        &[
            "sweep.keys.\"gyro.arw_nonsense\"",
            "not a scenario key path",
        ],
    );
    let out = d.path().join("rep");
    let o = adkit_within(
        &[
            "report",
            "--scenario",
            &sc,
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ],
        // Refused before the keep-out, covariance and Monte Carlo run.
        Duration::from_secs(20),
    );
    input_error(&o, &["sweep.keys.\"gyro.arw_nonsense\""]);
    assert!(!out.exists());
}

#[test]
fn the_largest_seed_is_accepted_by_set_as_by_seed() {
    let max = "18446744073709551615";
    let o = adkit(&[
        "scenario",
        "show",
        "--set",
        &format!("montecarlo.seed={max}"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let shown = String::from_utf8(o.stdout).unwrap();
    assert!(shown.contains(max), "{shown}");
    // The shown file loads back with that seed.
    let d = tempfile::tempdir().unwrap();
    let p = write(d.path(), "shown.toml", &shown);
    let text = std::fs::read_to_string(&p).unwrap();
    let sc = adkit::scenario::load_scenario(&p, &text, &[])
        .unwrap()
        .scenario;
    assert_eq!(sc.montecarlo.seed, u64::MAX);
    // A negative seed is still refused, naming the key.
    input_error(
        &adkit(&["scenario", "show", "--set", "montecarlo.seed=-1"]),
        &["montecarlo.seed", "18446744073709551615"],
    );
}

#[test]
fn a_repeated_design_param_is_searched_once() {
    let mut a = vec![
        "design",
        "--param",
        "gyro.initial_bias_deg_per_hr_3sigma",
        "--param",
        "gyro.initial_bias_deg_per_hr_3sigma",
        "--json",
        "--quiet",
    ];
    a.extend(QUICK);
    let o = adkit(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j.as_array().unwrap().len(), 1, "{j}");
}

#[test]
fn a_gauss_markov_time_of_1e300_s_keeps_the_allan_curve_finite() {
    let o = adkit(&[
        "gyro",
        "allan",
        "--json",
        "--sim-hours",
        "1",
        "--set",
        "gyro.bias_instability_deg_per_hr_1sigma=0.01",
        "--set",
        "gyro.bias_instability_correlation_time_s=1e300",
    ]);
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!text.contains("NaN") && !text.contains("null"), "{text}");
    let _: serde_json::Value = serde_json::from_str(&text).unwrap();
}

#[test]
fn messages_escape_control_characters_and_shorten_long_values() {
    // A long --set value and a key path with a newline.
    let long = "9".repeat(100_000);
    let o = adkit(&[
        "scenario",
        "show",
        "--set",
        &format!("orbit.altitude_km=x{long}"),
    ]);
    let e = input_error(&o, &["--set orbit.altitude_km=x999"]);
    assert!(e.len() < 2000, "{} bytes", e.len());
    let o = adkit(&["scenario", "show", "--set", "orbit.alt\nitude_km=700"]);
    let e = input_error(&o, &["orbit.alt\\nitude_km"]);
    assert!(!e.trim_end().contains('\n'));
    // A NUL in a CSV field.
    let d = tempfile::tempdir().unwrap();
    let g = write(
        d.path(),
        "g.csv",
        "time_s,wx_rad_per_s,wy_rad_per_s,wz_rad_per_s\n0.25,0\u{0}1,0,0\n",
    );
    let t = write(
        d.path(),
        "t.csv",
        "time_s,tracker,qw,qx,qy,qz\n0.5,fused,1,0,0,0\n",
    );
    let o = adkit(&["filter", "--gyro", &g, "--tracker", &t]);
    let e = input_error(&o, &["g.csv:2", "0\\01"]);
    assert!(!e.contains('\u{0}'));
}

#[test]
fn aem_files_bom_comments_and_foreign_files() {
    let d = tempfile::tempdir().unwrap();
    let schedule = "\n[[mission.attitude_schedule]]\nname = \"plan\"\nstart_offset_s = 0\nduration_s = 60\nmode = \"aem\"\nfile = \"plan.aem\"\n";
    let sc = write(d.path(), "s.toml", &format!("{DEFAULT}{schedule}"));
    // A file that is not an AEM at all: said so, its content not echoed.
    write(d.path(), "plan.aem", "SECRET-TOKEN=abcdef\nmore\n");
    let e = input_error(
        &adkit(&["scenario", "check", &sc]),
        &["plan.aem", "does not start like a CCSDS AEM"],
    );
    assert!(!e.contains("SECRET"), "{e}");
    // A 10 MB keyword value is not echoed whole.
    write(
        d.path(),
        "plan.aem",
        &format!("CCSDS_AEM_VERS = {}\n", "1".repeat(10_000_000)),
    );
    let e = input_error(&adkit(&["scenario", "check", &sc]), &["CCSDS_AEM_VERS"]);
    assert!(e.len() < 1000, "{} bytes", e.len());
}

#[test]
fn tabs_in_a_filter_csv_header_are_blanks() {
    // The shipped example with tabs around its header names gives the same
    // estimate as the example itself.
    let ex = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/filter");
    let d = tempfile::tempdir().unwrap();
    let tabbed = |name: &str| {
        let text = std::fs::read_to_string(format!("{ex}/{name}")).unwrap();
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let h = lines.iter().position(|l| !l.starts_with('#')).unwrap();
        lines[h] = format!("\t{}\t", lines[h].replace(',', "\t,\t"));
        write(d.path(), name, &(lines.join("\n") + "\n"))
    };
    let (g, t) = (tabbed("gyro.csv"), tabbed("tracker.csv"));
    let sc = format!("{ex}/scenario.toml");
    let o = adkit(&["filter", "--gyro", &g, "--tracker", &t, "--scenario", &sc]);
    assert!(o.status.success(), "{}", stderr(&o));
    let want = adkit(&[
        "filter",
        "--gyro",
        &format!("{ex}/gyro.csv"),
        "--tracker",
        &format!("{ex}/tracker.csv"),
        "--scenario",
        &sc,
    ]);
    assert!(want.status.success());
    assert_eq!(o.stdout, want.stdout);
}
