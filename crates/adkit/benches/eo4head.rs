//! The estimator-core issue's design (examples/eo-4head: four heads at
//! 10 Hz per tracker, a 10 Hz gyro with a Gauss-Markov bias, 1 s updates),
//! the case the merged estimator must make fast:
//!
//! - `covariance_full`: both covariance cases over 10 orbits with the error
//!   budget, every window stepped (`adkit covariance --full-transient`,
//!   and what `adkit report` runs);
//! - `covariance_summaries`: both cases' tables and budget as `adkit
//!   covariance` makes them (the periodic/steady-state engines where they
//!   apply, else the transient);
//! - `sweep_4_designs`: a 2 × 2 sweep (gyro ARW × every head's NEA), per
//!   design.
//!
//! The one-day `adkit mission` with the schedule is too long for a
//! criterion loop; its time is measured from the CLI (examples/eo-4head
//! README).

use adkit::scenario::{load_scenario, load_sweep_spec, Scenario, ScenarioSource};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn text() -> String {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/eo-4head/scenario.toml"
    );
    std::fs::read_to_string(path).expect("examples/eo-4head/scenario.toml")
}

fn scenario() -> Scenario {
    load_scenario("eo-4head.toml", &text(), &[])
        .unwrap()
        .scenario
}

const SPEC: &str = r#"
[sweep]
mode = "grid"
[sweep.keys]
"gyro.arw_deg_per_sqrt_hr_3sigma" = { from = 0.005, to = 0.02, count = 2 }
"trackers.ST1.nea_arcsec_3sigma" = { from = 4.0, to = 8.0, count = 2 }
"#;

fn bench(c: &mut Criterion) {
    let sc = scenario();
    let mut g = c.benchmark_group("eo4head");
    g.sample_size(10);
    g.bench_function("covariance_full", |b| {
        b.iter(|| adkit::study::covariance::analyse(&sc).unwrap())
    });
    g.bench_function("covariance_summaries", |b| {
        b.iter(|| {
            (0..sc.covariance.cases.len())
                .map(|k| adkit::study::covariance::summarise_case(&sc, k).unwrap())
                .collect::<Vec<_>>()
        })
    });
    let source = ScenarioSource::parse("eo-4head.toml", &text()).unwrap();
    let spec = load_sweep_spec("bench", SPEC).unwrap();
    g.throughput(Throughput::Elements(spec.design_count() as u64));
    g.bench_function("sweep_4_designs", |b| {
        b.iter(|| adkit::study::sweep::run(&source, &[], &spec, &|| {}).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
