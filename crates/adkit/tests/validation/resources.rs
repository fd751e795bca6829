//! Resource bounds: the estimates bound what the studies really hold, and a
//! scenario past a limit is refused at validation, naming its keys.

use adkit::scenario::{load_scenario, ScenarioError, DEFAULT_SCENARIO_TOML};

fn load(sets: &[&str]) -> Result<adkit::scenario::LoadedScenario, ScenarioError> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    load_scenario("s.toml", DEFAULT_SCENARIO_TOML, &sets)
}

fn err(sets: &[&str]) -> String {
    load(sets).expect_err("should be refused").to_string()
}

/// The keep-out estimate bounds the bytes the study's sample vectors hold
/// (counted from the vectors themselves). It is looser than that count by
/// the scan's transient copies and the CSV text built for `--out` (peak
/// resident memory measured at 100 orbits: 642 MB without `--out`, 1.34 GB
/// with it, against an estimate of 1.42 GB), but not by more.
#[test]
fn keepout_estimate_bounds_the_stored_samples() {
    let sc = load(&["keepout.orbits=2"]).unwrap().scenario;
    let study = adkit::study::keepout::analyse(&sc);
    let f = std::mem::size_of::<f64>();
    // Times are shared; count them once per (attitude, season) pair as the
    // scans hold them.
    let pairs = sc.attitude_cases.len() * sc.seasons.len();
    let mut held = pairs * study.times_s.len() * f;
    for c in &study.cases {
        let s = &c.scan;
        held += (s.sun_rad.len() + s.earth_limb_rad.len() + 2 * s.moon_rad.len()) * f;
    }
    let e = sc.resource_estimate();
    assert_eq!(e.keepout_samples as usize, study.times_s.len());
    assert!(
        e.keepout_bytes >= held as f64,
        "{} < {held}",
        e.keepout_bytes
    );
    assert!(
        e.keepout_bytes <= 4.5 * held as f64,
        "{} vs {held}",
        e.keepout_bytes
    );
}

/// The covariance estimate bounds the stored epochs, also past the
/// stored-epoch bound where the engine decimates.
#[test]
fn covariance_estimate_bounds_the_stored_epochs() {
    let sc = load(&["covariance.orbits=3"]).unwrap().scenario;
    let cases = adkit::study::covariance::analyse(&sc).unwrap();
    let held: usize = cases
        .iter()
        .map(|c| c.result.epochs.len() * std::mem::size_of::<adkit::covariance::EpochVariances>())
        .sum();
    let e = sc.resource_estimate();
    let windows: usize = cases.iter().map(|c| c.result.epochs.len()).sum();
    assert_eq!(e.covariance_windows as usize, windows);
    assert!(e.covariance_bytes >= held as f64);
    // 20000 orbits at 10 s is legitimate: the stored series is bounded, so
    // the estimate stays well inside the limit.
    let long = load(&["covariance.orbits=20000"]).unwrap().scenario;
    let e = long.resource_estimate();
    assert!(e.covariance_windows > 2.0e7);
    assert!(e.covariance_bytes < 1.0e9, "{}", e.covariance_bytes);
}

#[test]
fn each_limit_names_its_keys_and_the_estimate() {
    // The review's cases: 1 ms updates, a keep-out scan of 42 GiB, a
    // Monte Carlo of 35 GiB, 1e8 gaps per orbit, 1000 trackers.
    let m = err(&[
        "gyro.sample_period_s=0.001",
        "fused_measurement.sample_period_s=0.001",
        "filter.update_interval_s=0.001",
    ]);
    assert!(
        m.contains("`covariance.orbits, filter.update_interval_s`"),
        "{m}"
    );
    assert!(m.contains("3.545e8 update windows"), "{m}");

    let m = err(&["keepout.orbits=3000"]);
    assert!(
        m.contains("`keepout.orbits, keepout.step_s` = 3000 orbits at 1 s"),
        "{m}"
    );
    assert!(m.contains("GiB"), "{m}");

    let m = err(&["montecarlo.orbits=1000", "filter.update_interval_s=1"]);
    assert!(
        m.contains("`montecarlo.orbits, filter.update_interval_s` = 1000 orbits at 1 s"),
        "{m}"
    );
    assert!(m.contains("5.908e6 update epochs"), "{m}");

    let m = err(&["montecarlo.runs=100000", "montecarlo.orbits=100"]);
    assert!(m.contains("100000 runs of 100 orbits at 0.25 s"), "{m}");
    assert!(m.contains("gyro steps"), "{m}");

    let m = err(&["covariance.cases.lunar-gap.outages.0.count=100000000"]);
    assert!(
        m.contains("outages[0].count` = 100000000: at most 1000 gaps per orbit"),
        "{m}"
    );

    let m = err(&[
        "filter.update_interval_s=1500",
        "covariance.orbits=30",
        "fused_measurement.sample_period_s=0.5",
    ]);
    assert!(
        m.contains("`filter.update_interval_s` = 1500: 3000 tracker samples per update window"),
        "{m}"
    );
}

#[test]
fn too_many_entries_are_refused_before_expansion() {
    let block = DEFAULT_SCENARIO_TOML
        .split("[[trackers]]")
        .nth(1)
        .unwrap()
        .split("\n[")
        .next()
        .unwrap()
        .to_string();
    let mut text = DEFAULT_SCENARIO_TOML.to_string();
    for i in 0..15 {
        text.push_str(&format!(
            "\n[[trackers]]{}\n",
            block.replacen("name = \"ST1\"", &format!("name = \"X{i}\""), 1)
        ));
    }
    let m = load_scenario("s.toml", &text, &[])
        .expect_err("17 trackers")
        .to_string();
    assert!(
        m.contains("`trackers` = (17 entries): at most 16 trackers"),
        "{m}"
    );
    // Five trackers are fine fused, but the flight filter (per tracker)
    // takes four channels: refused at validation, not when the Monte Carlo
    // starts.
    let five: String = text
        .split("\n[[trackers]]")
        .take(6)
        .collect::<Vec<_>>()
        .join("\n[[trackers]]");
    load_scenario("s.toml", &five, &[]).unwrap();
    let m = load_scenario("s.toml", &five, &["filter.measurement=per-tracker".into()])
        .expect_err("5 channels")
        .to_string();
    assert!(
        m.contains("at most 4 tracker channels and the scenario has 5 trackers"),
        "{m}"
    );
}

#[test]
fn default_and_long_legitimate_runs_pass() {
    load(&[]).unwrap();
    load(&["covariance.orbits=20000"]).unwrap();
    load(&["montecarlo.orbits=1000"]).unwrap();
    load(&["keepout.orbits=1000", "keepout.step_s=10"]).unwrap();
}

fn kompsat(sets: &[&str]) -> Result<adkit::scenario::LoadedScenario, ScenarioError> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/kompsat/scenario.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    load_scenario("kompsat.toml", &text, &sets)
}

/// The two-axis estimates count what the engines do: every Earth- and
/// sun-sensor sample the covariance builds its window maps from, and every
/// sample the Monte Carlo simulates.
#[test]
fn two_axis_estimates_count_the_samples_the_engines_use() {
    let sc = kompsat(&["covariance.orbits=1", "montecarlo.orbits=0.5"])
        .unwrap()
        .scenario;
    let e = sc.resource_estimate();
    // The covariance: each window's map is built from the samples of each
    // channel inside it (2 Earth + 2 sun sensors at 1 Hz, 10 s windows);
    // counted from the engine's own channels and run length.
    let setup = adkit::study::covariance::setup(&sc, 0);
    let two = adkit::study::two_axis::setup(&sc, setup.clone())
        .unwrap()
        .unwrap();
    let per_window: f64 = two
        .channels
        .iter()
        .map(|c| (setup.update_interval_s / c.sample_period_s).round())
        .sum();
    let windows = (setup.duration_s / setup.update_interval_s).floor();
    assert_eq!(per_window, 40.0);
    let counted = per_window * windows * sc.covariance.cases.len() as f64;
    assert!(
        e.two_axis_map_samples >= counted && e.two_axis_map_samples <= counted + per_window,
        "{} vs {counted}",
        e.two_axis_map_samples
    );
    // The Monte Carlo: runs × samples per run.
    let mc = &sc.montecarlo;
    let per_run: f64 = two
        .channels
        .iter()
        .map(|c| (mc.duration_s / c.sample_period_s).floor())
        .sum();
    let counted = f64::from(mc.runs) * per_run;
    assert!(
        e.montecarlo_two_axis_samples >= counted
            && e.montecarlo_two_axis_samples <= counted + 4.0 * f64::from(mc.runs),
        "{} vs {counted}",
        e.montecarlo_two_axis_samples
    );
}

#[test]
fn a_two_axis_scenario_asking_too_much_is_refused_naming_its_keys() {
    kompsat(&[]).unwrap();
    // Monte Carlo: 5000 runs of 300 orbits with four 4 Hz sensors: fewer
    // gyro steps than their bound (4 Hz), but too many sensor samples.
    let four_hz = [
        "earth_sensors.ES1.sample_period_s=0.25",
        "earth_sensors.ES2.sample_period_s=0.25",
        "sun_sensors.FSS1.sample_period_s=0.25",
        "sun_sensors.FSS2.sample_period_s=0.25",
    ];
    let sets = [
        &four_hz[..],
        &["montecarlo.runs=5000", "montecarlo.orbits=300"],
    ]
    .concat();
    let sc = kompsat(&four_hz).unwrap().scenario;
    let span_s = 5000.0 * 300.0 * sc.orbit.period_s();
    assert!(span_s / sc.covariance.gyro.sample_period_s < 1.0e11);
    let samples = format!("{:.3e} Earth- and sun-sensor samples", span_s * 16.0);
    let m = kompsat(&sets)
        .expect_err("too many Monte Carlo samples")
        .to_string();
    assert!(
        m.contains(
            "`montecarlo.runs, montecarlo.orbits, earth_sensors.*.sample_period_s, sun_sensors.*.sample_period_s` = 5000 runs of 300 orbits"
        ),
        "{m}"
    );
    assert!(m.contains(&samples), "{samples} in {m}");
    // The covariance's window maps: 200 orbits with four 10 Hz sensors
    // (fewer windows than the window bound, but too many samples).
    let mut sets: Vec<String> = vec![
        "covariance.orbits=200".into(),
        "filter.update_interval_s=10".into(),
    ];
    for s in [
        "earth_sensors.ES1",
        "earth_sensors.ES2",
        "sun_sensors.FSS1",
        "sun_sensors.FSS2",
    ] {
        sets.push(format!("{s}.sample_period_s=0.1"));
    }
    let refs: Vec<&str> = sets.iter().map(String::as_str).collect();
    let m = kompsat(&refs)
        .expect_err("too many map samples")
        .to_string();
    assert!(
        m.contains(
            "`covariance.orbits, earth_sensors.*.sample_period_s, sun_sensors.*.sample_period_s` = 200 orbits, 40 samples per second"
        ),
        "{m}"
    );
    assert!(m.contains("window maps"), "{m}");
    // The Monte Carlo's prediction over its own span.
    let m = kompsat(&[
        "montecarlo.orbits=1000",
        "montecarlo.runs=3",
        "filter.update_interval_s=5",
    ])
    .expect_err("too many prediction windows")
    .to_string();
    assert!(
        m.contains("`montecarlo.orbits, filter.update_interval_s` = 1000 orbits at 5 s"),
        "{m}"
    );
    assert!(m.contains("Monte Carlo's prediction"), "{m}");
    // Legitimate: the example's own runs, and a long covariance run.
    kompsat(&["covariance.orbits=100"]).unwrap();
    kompsat(&["montecarlo.runs=1000"]).unwrap();
}
