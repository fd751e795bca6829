//! Covariance analysis: the whole default study, and one update window
//! (filter + true-error propagation), on the paper's scenario.

use adkit::covariance::run;
use adkit::scenario::Scenario;
use adkit::study::covariance::analyse as analyse_scenario;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn bench(c: &mut Criterion) {
    let sc = Scenario::paper_default();
    c.bench_function(
        "covariance_default_study_2_cases_30_orbits_with_budget",
        |b| b.iter(|| analyse_scenario(&sc).unwrap()),
    );

    let mut setup = adkit::study::covariance::setup(&sc, 1);
    setup.compute_budget = false;
    let windows = (setup.duration_s / setup.update_interval_s).floor() as u64;
    let mut g = c.benchmark_group("covariance_window");
    g.throughput(Throughput::Elements(windows));
    g.bench_function("lunar_gap_30_orbits_no_budget_per_window", |b| {
        b.iter(|| run(&setup).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
