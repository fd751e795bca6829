//! A 200-design sweep of the default scenario (gyro ARW x tracker NEA, 20 x
//! 10), every design with its keep-out verdicts (one keep-out study: the
//! geometry does not change) and both covariance cases. The time per
//! design is what the 10 000-design goal scales from.

use adkit::scenario::{load_sweep_spec, ScenarioSource, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

const SPEC: &str = r#"
[sweep]
mode = "grid"
[sweep.keys]
"gyro.arw_deg_per_sqrt_s_3sigma" = { log_from = 2.9e-6, to = 4.7e-5, count = 20 }
"fused_measurement.nea_arcsec_3sigma" = { log_from = 5.0, to = 40.0, count = 10 }
"#;

fn bench(c: &mut Criterion) {
    let source = ScenarioSource::parse(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML).unwrap();
    let spec = load_sweep_spec("bench", SPEC).unwrap();
    let n = spec.design_count() as u64;
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    g.throughput(Throughput::Elements(n));
    g.bench_function("default_200_designs_2_cases_30_orbits", |b| {
        b.iter(|| adkit::study::sweep::run(&source, &[], &spec, &|| {}).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
