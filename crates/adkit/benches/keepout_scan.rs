//! Keep-out scan throughput: samples per second for 2 trackers × 3 bodies
//! (Sun, Earth limb, Moon) on the paper's orbit.

use adkit::attitude::{EulerOffsets, LvlhHold};
use adkit::ephem::SeasonalSun;
use adkit::keepout::{scan, LvlhScene, ScanSettings};
use adkit::scenario::Scenario;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use nalgebra::{Unit, Vector3};

fn bench(c: &mut Criterion) {
    let mut sc = Scenario::paper_default();
    for t in &mut sc.trackers {
        t.moon_keepout_rad = Some(10f64.to_radians());
    }
    let sun = SeasonalSun {
        declination_rad: -23.5f64.to_radians(),
        moon_eci: Some(Unit::new_normalize(Vector3::new(-0.3, 0.8, 0.2))),
    };
    let scene = LvlhScene::seasonal(
        LvlhHold::new(sc.orbit, EulerOffsets::from_deg(30.0, 0.0, 0.0)),
        &sun,
    );
    let settings = ScanSettings {
        duration_s: sc.orbit.period_s(),
        step_s: 1.0,
        atmosphere_height_km: 0.0,
        tolerance_s: 1e-3,
    };
    let n = (settings.duration_s / settings.step_s).ceil() as u64 + 1;
    let mut g = c.benchmark_group("keepout_scan");
    g.throughput(Throughput::Elements(n));
    g.bench_function("one_orbit_2_trackers_3_bodies_1s", |b| {
        b.iter(|| scan(&scene, &sc.trackers, &settings))
    });
    g.finish();
    c.bench_function("keepout_default_study", |b| {
        b.iter(|| adkit::study::keepout::analyse(&sc))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
