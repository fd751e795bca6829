//! `adkit gyro allan` costs:
//!
//! - `allan/overlapping_adev_1e6`: the overlapping Allan deviation of 10⁶
//!   samples at the 60 log-spaced cluster sizes up to n/5 (elements: samples
//!   × cluster sizes, the inner loop's work);
//! - `allan/study_default_48h`: the whole study on the default (48 h of the
//!   truth gyro at 4 Hz, three axes).

use adkit::scenario::Scenario;
use adkit::sensors::allan::{log_cluster_sizes, overlapping_adev};
use adkit::study::gyro::{allan, AllanOptions};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rand::Rng;
use rand_distr::StandardNormal;
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let n = 1_000_000usize;
    let mut rng = adkit::montecarlo::rng::run_rng(1, 0);
    let y: Vec<f64> = (0..n).map(|_| rng.sample(StandardNormal)).collect();
    let sizes = log_cluster_sizes(n / 5, 10);
    let mut g = c.benchmark_group("allan");
    g.measurement_time(Duration::from_secs(5)).sample_size(10);
    g.throughput(Throughput::Elements((n * sizes.len()) as u64));
    g.bench_function("overlapping_adev_1e6", |b| {
        b.iter(|| black_box(overlapping_adev(black_box(&y), 0.25, &sizes)))
    });
    let sc = Scenario::paper_default();
    g.throughput(Throughput::Elements(691_200));
    g.bench_function("study_default_48h", |b| {
        b.iter(|| black_box(allan(&sc, &AllanOptions::default()).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
