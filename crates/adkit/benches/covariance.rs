//! Covariance analysis: the whole default study, one update window
//! (filter + true-error propagation), one design's headline numbers by
//! the fast solvers (`summarise_case`, and without the budget as a sweep
//! asks), and what `adkit covariance` computes (`analyse_series`: the
//! tables and the last two orbits' series, against the whole transient it
//! stepped before), on the paper's scenario.

use adkit::covariance::run;
use adkit::covariance::SummaryMethod;
use adkit::scenario::Scenario;
use adkit::study::covariance::{
    analyse as analyse_scenario, analyse_case, analyse_case_series, analyse_series, summarise_case,
    summarise_case_without_budget,
};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn bench(c: &mut Criterion) {
    let sc = Scenario::paper_default();
    c.bench_function(
        "covariance_default_study_2_cases_30_orbits_with_budget",
        |b| b.iter(|| analyse_scenario(&sc).unwrap()),
    );

    // `adkit covariance` on the default: both cases' tables and the last two
    // orbits' series (in parallel as the command runs them, and one case
    // after the other: the CPU time), against the whole transient stepped
    // one case after the other (what the command did before).
    let mut g = c.benchmark_group("covariance_command");
    g.bench_function("default_series_2_cases_parallel", |b| {
        b.iter(|| analyse_series(&sc).unwrap())
    });
    g.bench_function("default_series_2_cases_sequential", |b| {
        b.iter(|| {
            (0..2)
                .map(|i| analyse_case_series(&sc, i).unwrap())
                .collect::<Vec<_>>()
        })
    });
    g.sample_size(10);
    g.bench_function("default_full_transient_2_cases_sequential", |b| {
        b.iter(|| {
            (0..2)
                .map(|i| analyse_case(&sc, i).unwrap())
                .collect::<Vec<_>>()
        })
    });
    g.finish();

    let mut setup = adkit::study::covariance::setup(&sc, 1);
    setup.compute_budget = false;
    let windows = (setup.duration_s / setup.update_interval_s).floor() as u64;
    let mut g = c.benchmark_group("covariance_window");
    g.throughput(Throughput::Elements(windows));
    g.bench_function("lunar_gap_30_orbits_no_budget_per_window", |b| {
        b.iter(|| run(&setup).unwrap())
    });
    g.finish();

    // One design: both paper cases with the error budget, as a sweep asks.
    let mut g = c.benchmark_group("covariance_summary");
    g.bench_function("one_design_2_cases_with_budget_auto", |b| {
        b.iter(|| {
            (0..2)
                .map(|i| summarise_case(&sc, i).unwrap())
                .collect::<Vec<_>>()
        })
    });
    // As a sweep asks: without the budget.
    g.bench_function("one_design_2_cases_without_budget_auto", |b| {
        b.iter(|| {
            (0..2)
                .map(|i| summarise_case_without_budget(&sc, i).unwrap())
                .collect::<Vec<_>>()
        })
    });
    for (i, name) in [(0, "no_gap_steady"), (1, "lunar_gap_periodic")] {
        g.bench_function(name, |b| b.iter(|| summarise_case(&sc, i).unwrap()));
    }
    let mut tr = sc.clone();
    tr.covariance.method = SummaryMethod::Transient;
    g.sample_size(10);
    g.bench_function("one_design_2_cases_with_budget_transient", |b| {
        b.iter(|| {
            (0..2)
                .map(|i| summarise_case(&tr, i).unwrap())
                .collect::<Vec<_>>()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
