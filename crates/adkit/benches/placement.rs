//! Whole-set placement: today's grid search (every boresight of a 10° grid
//! scanned with refined minima, its ranking combined into sets) against the
//! optimiser (10° Fibonacci coarse search, then Nelder-Mead of all heads on
//! every third sample, polished on every sample),
//! on the paper's two heads and on the three-head test design. The margins
//! each finds are printed once before timing (set margin with the Moon
//! band, then without the Moon, deg).

use adkit::keepout::placement::optimise::{grid_set, optimise, OptimiseSettings};
use adkit::scenario::{load_scenario, Scenario, DEFAULT_SCENARIO_TOML};
use adkit::study::placement::{objective, PLACEMENT_STEP_S};
use criterion::{criterion_group, criterion_main, Criterion};

const THREE_HEAD: &str = include_str!("../tests/data/three_head.toml");
const GRID_DEG: f64 = 10.0;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("placement");
    g.sample_size(10);
    for (label, text) in [
        ("paper_2_heads", DEFAULT_SCENARIO_TOML),
        ("three_heads", THREE_HEAD),
    ] {
        let sc: Scenario = load_scenario("bench", text, &[]).unwrap().scenario;
        let setup = adkit::study::keepout::setup(&sc);
        let obj = objective(&sc, PLACEMENT_STEP_S);
        let settings = OptimiseSettings::with_spacing(GRID_DEG.to_radians());
        let gs = grid_set(&obj, &setup, &sc.trackers[0], GRID_DEG).0;
        let os = optimise(&obj, &settings);
        let deg = |s: &adkit::keepout::placement::objective::SetScore| {
            (
                s.margin_rad.to_degrees(),
                s.margin_without_moon_rad.to_degrees(),
            )
        };
        eprintln!(
            "{label}: grid {:?} ({} set evaluations), optimiser {:?} ({} set evaluations)",
            deg(&gs.best().score),
            gs.set_evaluations,
            deg(&os.best().score),
            os.set_evaluations
        );
        g.bench_function(format!("{label}_grid_10deg"), |b| {
            b.iter(|| grid_set(&obj, &setup, &sc.trackers[0], GRID_DEG))
        });
        g.bench_function(format!("{label}_optimiser_10deg"), |b| {
            b.iter(|| optimise(&obj, &settings))
        });
        let pts = adkit::keepout::placement::optimise::fibonacci_sphere(sc.trackers.len());
        g.bench_function(format!("{label}_one_set_evaluation"), |b| {
            b.iter(|| obj.score(&pts))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
