//! Whole-set placement: the objective against the keep-out study, the
//! Moon-band bound against a brute-force Moon, k monotonicity, the
//! constraints, the optimiser against the grid, and mirror symmetry.

use adkit::attitude::LvlhHold;
use adkit::keepout::placement::objective::{Cone, SetObjective};
use adkit::keepout::placement::optimise::{fibonacci_sphere, grid_set, optimise, OptimiseSettings};
use adkit::keepout::{LvlhScene, Scene};
use adkit::scenario::{load_scenario, Scenario, DEFAULT_SCENARIO_TOML};
use adkit::study::placement::{objective, problem};
use nalgebra::Vector3;

const THREE_HEAD: &str = include_str!("../data/three_head.toml");
const STEP_S: f64 = 20.0;

fn load(text: &str, sets: &[String]) -> Scenario {
    load_scenario("test.toml", text, sets).unwrap().scenario
}

/// The scenario with the trackers' boresights set through `--set`
/// overrides, and the keep-out study sampled at the objective's step.
fn with_boresights(text: &str, names: &[&str], b: &[Vector3<f64>]) -> Scenario {
    let mut sets = vec![format!("keepout.step_s={STEP_S}")];
    for (n, v) in names.iter().zip(b) {
        sets.push(format!(
            "trackers.{n}.boresight_body=[{:?}, {:?}, {:?}]",
            v.x, v.y, v.z
        ));
    }
    load(text, &sets)
}

/// The objective of `sc` without the Moon (the seasonal keep-out study has none).
fn objective_without_moon(sc: &Scenario) -> SetObjective {
    let mut p = problem(sc);
    p.moon = None;
    SetObjective::new(&adkit::study::keepout::setup(sc), p, STEP_S)
}

/// The k-of-n margin computed from the keep-out study's own samples: at
/// every sample each tracker's smaller Sun/limb margin, the k-th largest,
/// the minimum over samples, attitude cases and seasons.
fn kofn_from_study(sc: &Scenario, k: usize) -> f64 {
    let study = adkit::study::keepout::analyse(sc);
    let mut worst = f64::INFINITY;
    for a in &sc.attitude_cases {
        for s in &sc.seasons {
            let cases: Vec<_> = sc
                .trackers
                .iter()
                .map(|t| study.case(&t.name, &a.name, &s.name).unwrap())
                .collect();
            for i in 0..study.times_s.len() {
                let mut m: Vec<f64> = cases
                    .iter()
                    .map(|c| {
                        (c.sun_rad[i] - c.keepouts.sun_rad)
                            .min(c.earth_limb_rad[i] - c.keepouts.earth_limb_rad)
                    })
                    .collect();
                m.sort_by(|x, y| y.total_cmp(x));
                worst = worst.min(m[k - 1]);
            }
        }
    }
    worst
}

fn some_sets(n: usize) -> Vec<Vec<Vector3<f64>>> {
    let pts = fibonacci_sphere(37);
    (0..4)
        .map(|s| {
            (0..n)
                .map(|i| pts[(7 * s + 11 * i + 3) % pts.len()])
                .collect()
        })
        .collect()
}

#[test]
fn val_placement_objective_equals_the_keepout_study() {
    for (text, names) in [
        (DEFAULT_SCENARIO_TOML, vec!["ST1", "ST2"]),
        (THREE_HEAD, vec!["ST1", "ST2", "ST3"]),
    ] {
        let n = names.len();
        for b in some_sets(n) {
            let sc = with_boresights(text, &names, &b);
            let obj = objective_without_moon(&sc);
            // Every k from the study's samples (same sample times).
            for k in 1..=n {
                let got = obj.with_k(k).score(&b).margin_rad;
                let want = kofn_from_study(&sc, k);
                assert!((got - want).abs() < 1e-7, "k = {k}: {got} vs {want}");
            }
            // k = n against the study's refined minima: the sampled minimum
            // is no smaller, and within the sampling error.
            let study = adkit::study::keepout::analyse(&sc);
            let refined = study
                .cases
                .iter()
                .map(|c| c.sun_margin_rad.min(c.earth_limb_margin_rad))
                .fold(f64::INFINITY, f64::min);
            let got = obj.with_k(n).score(&b).margin_rad;
            assert!(
                got >= refined - 1e-9 && got - refined < 2e-4,
                "{got} vs refined {refined}"
            );
        }
    }
}

/// The Moon band against a brute-force Moon: at every sample the Moon is
/// put at each of many points of the band (ECI), each head's margin is the
/// smaller of its Sun/limb margin and its Moon margin, and the k-th
/// largest is taken. The objective's single-Moon value is a lower bound of
/// that, equal to it (to the band's discretisation) for k = n.
#[test]
fn val_placement_moon_band_against_a_brute_force_moon() {
    for (text, names) in [
        (DEFAULT_SCENARIO_TOML, vec!["ST1", "ST2"]),
        (THREE_HEAD, vec!["ST1", "ST2", "ST3"]),
    ] {
        let sc = load(text, &[]);
        let step = 120.0;
        let obj = objective(&sc, step);
        let band = obj.problem().moon.expect("Moon keep-outs");
        let moons: Vec<Vector3<f64>> = fibonacci_sphere(40_000)
            .into_iter()
            .filter(|m| m.z.asin().abs() <= band.declination_max_rad)
            .collect();
        let setup = adkit::study::keepout::setup(&sc);
        let n = names.len();
        for b in some_sets(n).into_iter().take(2) {
            for k in 1..=n {
                let mut brute = f64::INFINITY;
                for (_, off) in &setup.attitudes {
                    for (_, sun) in &setup.seasons {
                        let scene = LvlhScene::seasonal(LvlhHold::new(sc.orbit, *off), sun);
                        for &t in obj.times_s() {
                            let snap = scene.snapshot(t);
                            let a: Vec<(f64, Vector3<f64>)> = sc
                                .trackers
                                .iter()
                                .zip(&b)
                                .map(|(tr, bi)| {
                                    let mut tr = tr.clone();
                                    tr.boresight_body = nalgebra::Unit::new_normalize(*bi);
                                    let ang = adkit::keepout::Angles::at(
                                        &tr,
                                        &snap,
                                        setup.settings.atmosphere_height_km,
                                    );
                                    let sl = (ang.sun_rad - tr.sun_keepout_rad)
                                        .min(ang.earth_limb_rad - tr.earth_limb_keepout_rad);
                                    (sl, snap.dcm_eci_from_body * bi)
                                })
                                .collect();
                            for m in &moons {
                                let mut v: Vec<f64> = a
                                    .iter()
                                    .zip(&sc.trackers)
                                    .map(|((sl, be), tr)| {
                                        let moon = be.angle(m)
                                            - band.angular_radius_rad
                                            - tr.moon_keepout_rad.unwrap();
                                        sl.min(moon)
                                    })
                                    .collect();
                                v.sort_by(|x, y| y.total_cmp(x));
                                brute = brute.min(v[k - 1]);
                            }
                        }
                    }
                }
                let got = obj.with_k(k).score(&b).margin_rad;
                // Fibonacci points of 40 000 are ≈ 1° apart: the brute force
                // may miss the worst Moon by half of that.
                assert!(got <= brute + 1e-9, "k = {k}: bound {got} > brute {brute}");
                if k == n {
                    assert!(brute - got < 0.6f64.to_radians(), "k = n: {got} vs {brute}");
                }
            }
        }
    }
}

/// The block-skipping minimum of `score` equals the minimum over every sample.
#[test]
fn val_placement_block_skipping_is_exact() {
    for text in [DEFAULT_SCENARIO_TOML, THREE_HEAD] {
        let sc = load(text, &[]);
        let obj = objective(&sc, STEP_S);
        let n = sc.trackers.len();
        let pts = fibonacci_sphere(101);
        for s in 0..40 {
            let b: Vec<Vector3<f64>> = (0..n)
                .map(|i| pts[(13 * s + 29 * i + 5) % pts.len()])
                .collect();
            for k in 1..=n {
                let o = obj.with_k(k);
                let full = o.score(&b);
                assert_eq!(full, o.score_every_sample(&b), "set {s}, k = {k}");
                // Against another set as the cutoff: exact unless worse.
                let other: Vec<Vector3<f64>> = (0..n)
                    .map(|i| pts[(17 * s + 31 * i + 2) % pts.len()])
                    .collect();
                let c = o.score(&other);
                let cut = o.score_unless_worse(&b, Some(&c));
                if c.better_than(&full) {
                    assert!(c.better_than(&cut), "set {s}: {cut:?} vs {c:?}");
                } else {
                    assert_eq!(cut, full, "set {s}");
                }
            }
        }
    }
}

#[test]
fn val_placement_margin_is_monotone_in_k() {
    for text in [DEFAULT_SCENARIO_TOML, THREE_HEAD] {
        let sc = load(text, &[]);
        let obj = objective(&sc, 60.0);
        let n = sc.trackers.len();
        for b in some_sets(n) {
            for k in 1..n {
                let (lo, hi) = (obj.with_k(k + 1).score(&b), obj.with_k(k).score(&b));
                assert!(hi.margin_rad >= lo.margin_rad);
                assert!(hi.margin_without_moon_rad >= lo.margin_without_moon_rad);
            }
        }
        // The optimiser's answers too: fewer required heads, no worse.
        let s = OptimiseSettings::with_spacing(20f64.to_radians());
        let a1 = optimise(&obj.with_k(1), &s).best().score;
        let an = optimise(&obj.with_k(n), &s).best().score;
        assert!(a1.margin_rad >= an.margin_rad, "{a1:?} vs {an:?}");
    }
}

#[test]
fn val_placement_answer_meets_separation_and_obstructions() {
    let sc = load(THREE_HEAD, &[]);
    let p =
        adkit::study::placement::place(&sc, adkit::study::placement::Method::Optimise, 15.0, false);
    let b: Vec<Vector3<f64>> = p
        .chosen
        .heads
        .iter()
        .map(|h| h.boresight_body.into_inner())
        .collect();
    let sep_min = sc.requirements.available_separation_min_rad.unwrap();
    for i in 0..b.len() {
        for o in &sc.obstructions {
            let ang = b[i].dot(&o.direction_body).clamp(-1.0, 1.0).acos();
            assert!(
                ang >= o.half_angle_rad,
                "{} in {}",
                sc.trackers[i].name,
                o.name
            );
        }
        for j in i + 1..b.len() {
            let ang = b[i].dot(&b[j]).clamp(-1.0, 1.0).acos();
            assert!(ang >= sep_min, "{i}-{j}: {} deg", ang.to_degrees());
        }
    }
    assert!(p.chosen.score.feasible());
    // The reported clearances and separations are those angles.
    for (i, h) in p.chosen.heads.iter().enumerate() {
        for (c, o) in h.obstruction_clearances_rad.iter().zip(&sc.obstructions) {
            let ang = b[i].dot(&o.direction_body).clamp(-1.0, 1.0).acos();
            assert!((c - (ang - o.half_angle_rad)).abs() < 1e-9);
        }
    }
}

/// The optimiser's global stage uses every third sample time: that copy
/// is the objective sampled at three times the step (built anew, compared
/// on every sample), its block skipping is exact too, and its margins are
/// never below those on every sample (a minimum over fewer samples).
#[test]
fn val_placement_subsampled_objective_is_the_coarser_sampling() {
    for text in [DEFAULT_SCENARIO_TOML, THREE_HEAD] {
        let sc = load(text, &[]);
        let obj = objective(&sc, STEP_S);
        let sub = obj.subsampled(3);
        let fresh = objective(&sc, 3.0 * STEP_S);
        assert_eq!(sub.times_s().len(), fresh.times_s().len());
        for (a, b) in sub.times_s().iter().zip(fresh.times_s()) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
        assert_eq!(
            obj.subsampled(1).score(&some_sets(sc.trackers.len())[0]),
            obj.score(&some_sets(sc.trackers.len())[0])
        );
        for b in some_sets(sc.trackers.len()) {
            let (s, f, all) = (sub.score(&b), fresh.score_every_sample(&b), obj.score(&b));
            assert_eq!(s, sub.score_every_sample(&b));
            assert_eq!(s.violation_rad, f.violation_rad);
            assert!((s.margin_rad - f.margin_rad).abs() < 1e-9, "{s:?} vs {f:?}");
            assert!((s.margin_without_moon_rad - f.margin_without_moon_rad).abs() < 1e-9);
            assert!(s.margin_rad >= all.margin_rad);
            assert!(s.margin_without_moon_rad >= all.margin_without_moon_rad);
        }
    }
}

#[test]
fn val_placement_optimiser_at_least_as_good_as_the_grid() {
    for text in [DEFAULT_SCENARIO_TOML, THREE_HEAD] {
        let sc = load(text, &[]);
        let obj = objective(&sc, STEP_S);
        let grid_deg = 10.0;
        let t0 = std::time::Instant::now();
        let (grid, _) = grid_set(
            &obj,
            &adkit::study::keepout::setup(&sc),
            &sc.trackers[0],
            grid_deg,
        );
        let t_grid = t0.elapsed();
        let t0 = std::time::Instant::now();
        let opt = optimise(&obj, &OptimiseSettings::with_spacing(grid_deg.to_radians()));
        let t_opt = t0.elapsed();
        let (g, o) = (grid.best().score, opt.best().score);
        let b: Vec<Vector3<f64>> = opt
            .best()
            .boresights_body
            .iter()
            .map(|u| u.into_inner())
            .collect();
        let t0 = std::time::Instant::now();
        for _ in 0..200 {
            std::hint::black_box(obj.score(std::hint::black_box(&b)));
        }
        let t_s = t0.elapsed() / 200;
        let t0 = std::time::Instant::now();
        for _ in 0..200 {
            std::hint::black_box(obj.score_every_sample(std::hint::black_box(&b)));
        }
        let t_a = t0.elapsed() / 200;
        eprintln!(
            "TIMING evals {} head {} score {t_s:?} every {t_a:?} samples {}",
            opt.set_evaluations,
            opt.head_evaluations,
            obj.sample_count()
        );
        eprintln!(
            "{}: grid {:?} in {t_grid:?}, optimiser {:?} in {t_opt:?}",
            sc.name, g, o
        );
        assert!(!g.better_than(&o), "grid {g:?} better than optimiser {o:?}");
    }
}

/// Mirror symmetry: reflecting the body x axis (with the attitude cases'
/// pitch signs, a set the paper's cases map onto themselves) is the
/// reflection of the whole geometry through the plane of the orbit normal
/// and the Sun, which reverses time along the orbit; over a full orbit the
/// margins are the same. (A y mirror is no symmetry here: it flips the
/// Sun's beta angle.) The Moon band is left out: the Earth's pole is not
/// in that plane.
#[test]
fn val_placement_mirror_symmetry() {
    let sc = load(DEFAULT_SCENARIO_TOML, &[]);
    let mirror = |v: &Vector3<f64>| Vector3::new(-v.x, v.y, v.z);
    let cone = |axis: Vector3<f64>| Cone {
        name: "array".into(),
        axis_body: nalgebra::Unit::new_normalize(axis),
        half_angle_rad: 40f64.to_radians(),
    };
    let axis = Vector3::new(0.6, 0.3, -0.7);
    let build = |axis: Vector3<f64>| {
        let mut p = problem(&sc);
        p.moon = None;
        p.cones = vec![cone(axis)];
        SetObjective::new(&adkit::study::keepout::setup(&sc), p, 10.0)
    };
    let (a, b) = (build(axis), build(mirror(&axis)));
    let s = OptimiseSettings::with_spacing(15f64.to_radians());
    let best_a = optimise(&a, &s).best().clone();
    let set_a: Vec<Vector3<f64>> = best_a
        .boresights_body
        .iter()
        .map(|u| u.into_inner())
        .collect();
    let set_b: Vec<Vector3<f64>> = set_a.iter().map(mirror).collect();
    let in_b = b.score(&set_b);
    assert!(in_b.feasible());
    assert!(
        (in_b.margin_rad - best_a.score.margin_rad).abs() < 1e-4,
        "{in_b:?} vs {:?}",
        best_a.score
    );
    // Sets in general, not only the answer: a minimum at a sharp turn (a
    // boresight sweeping past the Sun) is sampled to within half a step of
    // the orbit rate, the mirrored samples falling elsewhere.
    let tol = 0.5 * 10.0 * sc.orbit.mean_motion_rad_per_s() * 1.01;
    for set in some_sets(2) {
        let m: Vec<Vector3<f64>> = set.iter().map(mirror).collect();
        let (x, y) = (a.score(&set), b.score(&m));
        assert!((x.margin_rad - y.margin_rad).abs() < tol, "{x:?} vs {y:?}");
        assert!((x.violation_rad - y.violation_rad).abs() < 1e-12);
    }
    // The optimiser on the mirrored problem finds the same margin.
    let best_b = optimise(&b, &s).best().score;
    assert!(
        (best_b.margin_rad - best_a.score.margin_rad).abs() < 0.1f64.to_radians(),
        "{best_b:?} vs {:?}",
        best_a.score
    );
}
