//! Dated keep-out timeline: 2 trackers × 3 bodies (Sun, Earth limb, Moon
//! from the spacecraft) with event finding, 10 s search step.

use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn bench(c: &mut Criterion) {
    let sc = load_scenario(
        "bench",
        DEFAULT_SCENARIO_TOML,
        &["mission.duration_days=30".into()],
    )
    .unwrap()
    .scenario;
    let mut g = c.benchmark_group("timeline");
    g.sample_size(10);
    g.throughput(Throughput::Elements((30.0 * 86_400.0 / 10.0) as u64));
    g.bench_function("30_days_2_trackers_3_bodies_10s_step", |b| {
        b.iter(|| adkit::study::mission::timeline(&sc, None).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
