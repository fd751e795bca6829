//! Monte Carlo run throughput with Earth horizon and fine sun sensors, in
//! gyro steps per second, one run of one orbit on one thread (statistics
//! excluded), on examples/kompsat and examples/kompsat-tracker:
//!
//! - `mixed_run/two_axis_only`: gyros, two Earth sensors and two sun
//!   sensors (`Mekf<6>` with direction channels only);
//! - `mixed_run/with_trackers`: the same plus two star trackers at 2 Hz in
//!   the same filter (the mixed path);
//! - `mixed_run/trackers_only`: the kompsat-tracker example's trackers
//!   alone through `RunPlan` (the six-state `Mekf<6>`), the reference for
//!   what the tracker channels cost.

use adkit::attitude::AttitudeProfile;
use adkit::montecarlo::RunPlan;
use adkit::scenario::{load_scenario, Scenario};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use std::time::Duration;

const KOMPSAT: &str = include_str!("../../../examples/kompsat/scenario.toml");
const KOMPSAT_TRACKER: &str = include_str!("../../../examples/kompsat-tracker/scenario.toml");

fn scenario(name: &str, text: &str) -> Scenario {
    let sets = vec!["montecarlo.orbits=1".to_string()];
    load_scenario(name, text, &sets).unwrap().scenario
}

fn two_axis_plan(sc: &Scenario) -> RunPlan {
    let (mut setup, profile) = adkit::study::montecarlo::two_axis_setup(sc)
        .unwrap()
        .unwrap();
    setup.base.compute_budget = false;
    RunPlan::with_directions(&setup, profile.q_eci_from_body(0.0)).unwrap()
}

fn bench(c: &mut Criterion) {
    let alone = two_axis_plan(&scenario("kompsat.toml", KOMPSAT));
    let sc_mixed = scenario("kompsat-tracker.toml", KOMPSAT_TRACKER);
    let mixed = two_axis_plan(&sc_mixed);
    let (mut trackers, profile) = adkit::study::montecarlo::setup(&sc_mixed);
    trackers.compute_budget = false;
    let trackers_only = RunPlan::new(&trackers, profile.q_eci_from_body(0.0)).unwrap();

    let mut g = c.benchmark_group("mixed_run");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    let mut run = 0u64;
    g.throughput(Throughput::Elements(alone.gyro_steps()));
    g.bench_function("two_axis_only", |b| {
        b.iter(|| {
            run += 1;
            let mut n = 0usize;
            alone.simulate(7, run, &mut |_| n += 1);
            black_box(n)
        })
    });
    g.throughput(Throughput::Elements(mixed.gyro_steps()));
    g.bench_function("with_trackers", |b| {
        b.iter(|| {
            run += 1;
            let mut n = 0usize;
            mixed.simulate(7, run, &mut |_| n += 1);
            black_box(n)
        })
    });
    g.throughput(Throughput::Elements(trackers_only.gyro_steps()));
    g.bench_function("trackers_only", |b| {
        b.iter(|| {
            run += 1;
            let mut n = 0usize;
            trackers_only.simulate(7, run, &mut |_| n += 1);
            black_box(n)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
