//! MEKF + truth throughput on the paper scenario (0.25 s gyro, 0.5 s fused
//! tracker, 10 s updates, LVLH hold), in gyro steps per second:
//!
//! - `mekf_step/truth_and_filter`: one run of one orbit, single thread
//!   (what a Monte Carlo run costs, statistics excluded);
//! - `mekf_step/gyro_truth_only`, `mekf_step/filter_only`: the split of that
//!   cost (the filter fed pre-generated samples);
//! - `mekf_mc/…_threads`: 8 runs × 1 orbit with statistics on a 1- and a
//!   2-thread rayon pool (the speed-up is the ratio of the two times).

use adkit::attitude::{AttitudeProfile, LvlhHold};
use adkit::covariance::CovarianceSetup;
use adkit::filter::{Mekf, MekfConfig};
use adkit::montecarlo::{self, rng::run_rng, GyroSim, RunPlan, TrackerSim};
use adkit::scenario::Scenario;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use std::hint::black_box;
use std::time::Duration;

/// The paper's scenario: its LVLH hold and its lunar-gap covariance case,
/// with the unestimated tracker bias in the truth.
fn profile() -> LvlhHold {
    let sc = Scenario::paper_default();
    LvlhHold::new(sc.orbit, sc.attitude_cases[sc.covariance.attitude].offsets)
}

fn setup(duration_s: f64) -> CovarianceSetup {
    let sc = Scenario::paper_default();
    let mut s = adkit::study::covariance::setup(&sc, 0);
    s.duration_s = duration_s;
    s.peak_window_s = duration_s;
    s.compute_budget = false;
    s
}

fn bench(c: &mut Criterion) {
    let p = profile();
    let orbit_s = (p.orbit.period_s() / 10.0).floor() * 10.0;
    let s = setup(orbit_s);
    let plan = RunPlan::new(&s, p.q_eci_from_body(0.0)).unwrap();
    let steps = plan.gyro_steps();

    let mut g = c.benchmark_group("mekf_step");
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    g.throughput(Throughput::Elements(steps));
    let mut run = 0u64;
    g.bench_function("truth_and_filter", |b| {
        b.iter(|| {
            run += 1;
            let mut n = 0usize;
            plan.simulate(7, run, &mut |e| n += e.report.samples[0] as usize);
            black_box(n)
        })
    });
    g.bench_function("gyro_truth_only", |b| {
        b.iter(|| {
            let mut rng = run_rng(7, 1);
            let mut gy = GyroSim::new(&s.gyro, &s.body_rate.at(0.0), &mut rng);
            let mut acc = Vector3::zeros();
            for _ in 0..steps {
                acc += gy.sample(&mut rng);
            }
            black_box(acc)
        })
    });
    // Pre-generated samples for the filter alone.
    let mut rng = run_rng(7, 2);
    let mut gy = GyroSim::new(&s.gyro, &s.body_rate.at(0.0), &mut rng);
    let tr = TrackerSim::new(&Matrix3::identity(), &s.channels[0].noise, true, &mut rng);
    let gyro: Vec<Vector3<f64>> = (0..steps).map(|_| gy.sample(&mut rng)).collect();
    let meas: Vec<UnitQuaternion<f64>> = (0..steps / 2)
        .map(|j| tr.measure(&plan.truth_attitude((2 * j + 2) as f64 * 0.25), &mut rng))
        .collect();
    let cfg = MekfConfig::from_setup(&s);
    g.bench_function("filter_only", |b| {
        b.iter(|| {
            let mut f =
                Mekf::<6>::with_state(&cfg, 0.0, p.q_eci_from_body(0.0), Vector3::zeros()).unwrap();
            for (k, w) in gyro.iter().enumerate() {
                let t = (k + 1) as f64 * 0.25;
                f.feed_gyro(t, w).unwrap();
                if k % 2 == 1 {
                    f.feed_tracker(t, 0, &meas[k / 2]).unwrap();
                }
                if (k + 1) % 40 == 0 {
                    f.advance(t).unwrap();
                }
            }
            black_box(f.attitude())
        })
    });
    g.finish();

    let mut g = c.benchmark_group("mekf_mc");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.throughput(Throughput::Elements(8 * steps));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        g.bench_function(format!("8_runs_{threads}_threads"), |b| {
            b.iter(|| pool.install(|| montecarlo::run(&s, &p, 8, 11, None).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
