//! Per-head tracker errors (issue 12): the anisotropic constant bias, the
//! head misalignment and the field-of-view Gauss-Markov error, in the
//! covariance analysis (against closed forms, limits and the fast solvers)
//! and in the Monte Carlo (against the covariance, within sampling bounds).

use adkit::attitude::AttitudeProfile;
use adkit::covariance::{
    self, run, summary, CovarianceSetup, CovarianceSummary, Source, StateVariance, SummaryMethod,
};
use adkit::montecarlo::{self, chi_square_quantile};
use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
use adkit::sensors::{FovError, Harmonic, TrackerErrors};
use adkit::units::*;
use nalgebra::{Matrix3, Rotation3, Vector3};

const W0: f64 = 2.0 * std::f64::consts::PI / (98.0 * 60.0);

/// A general mounting (no axis shared with the body).
fn mounting() -> Matrix3<f64> {
    *Rotation3::from_euler_angles(0.3, -0.7, 1.1).matrix()
}

/// The paper's gyro with one tracker through [`mounting`], 0.5 s samples,
/// NEA 5″ across and 20″ about the boresight (1σ), bias `(cross, about)`
/// 1σ rad, at the paper's pitch rate, with the budget.
fn head_setup(bias: (f64, f64), errors: TrackerErrors) -> CovarianceSetup {
    let mut s = super::covariance::paper_setup(Vector3::new(0.0, -W0, 0.0), 0.5, true);
    let ch = &mut s.channels[0];
    ch.name = "st1".into();
    ch.dcm_body_from_sensor = mounting();
    ch.noise.nea_about_boresight_rad = arcsec_to_rad(20.0);
    ch.noise.bias_rad = bias.0;
    ch.noise.bias_about_boresight_rad = bias.1;
    ch.errors = errors;
    s.truth_has_tracker_bias = bias.0 > 0.0 || bias.1 > 0.0;
    s.compute_budget = true;
    s
}

fn share(budget: &[(Source, StateVariance)], src: Source) -> StateVariance {
    budget
        .iter()
        .find(|(s, _)| *s == src)
        .unwrap_or_else(|| panic!("no {src:?} in the budget"))
        .1
}

/// The closed form of a constant tracker-axis error of covariance `b`
/// (tracker axes) seen through mounting `c` at body rate `w`: the filter
/// follows the measured attitude, so the attitude error is the constant
/// `−C ε` and the bias error the `Δb = [ω×] C ε` that holds it still
/// (`φ̇ = −[ω×]φ − Δb = 0`); a fixed point of the filter's recursion (every
/// residual is zero), to which it converges. Variances: `diag(C B Cᵀ)` and
/// `diag([ω×] C B Cᵀ [ω×]ᵀ)`.
fn constant_closed_form(c: &Matrix3<f64>, b: &Matrix3<f64>, w: &Vector3<f64>) -> [f64; 6] {
    let att = c * b * c.transpose();
    let wx = w.cross_matrix();
    let drift = wx * att * wx.transpose();
    [
        att[(0, 0)],
        att[(1, 1)],
        att[(2, 2)],
        drift[(0, 0)],
        drift[(1, 1)],
        drift[(2, 2)],
    ]
}

/// `|a − b|` relative to the largest `|b|` of its group (attitude states
/// 0-2, bias states 3-5), so that a state whose closed form is zero (the
/// pitch drift at a pitch rate) is held to the same scale.
fn rel_in_group(a: &[f64; 6], b: &[f64; 6], i: usize) -> f64 {
    let g = if i < 3 { 0..3 } else { 3..6 };
    let scale = g.map(|j| b[j].abs()).fold(0.0, f64::max);
    (a[i] - b[i]).abs() / scale
}

fn diag3(x: f64, z: f64) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(x * x, x * x, z * z))
}

#[test]
fn val_anisotropic_bias_and_misalignment_against_the_closed_form() {
    // Bias 3″ across and 15″ about the boresight, misalignment 8″ across
    // and 2″ about (1σ): each source's end-of-run share against the closed
    // form above, by the transient (40 orbits: 1 %, as the isotropic drift
    // floor test) and by the steady-state solver (exact fixed point: 1e-6).
    let (bc, ba) = (arcsec_to_rad(3.0), arcsec_to_rad(15.0));
    let (mc, ma) = (arcsec_to_rad(8.0), arcsec_to_rad(2.0));
    let errors = TrackerErrors {
        misalignment_cross_rad: mc,
        misalignment_about_boresight_rad: ma,
        ..TrackerErrors::default()
    };
    let s = head_setup((bc, ba), errors);
    let w = Vector3::new(0.0, -W0, 0.0);
    let transient = run(&s).unwrap().budget;
    let steady = summary(&s, SummaryMethod::Steady).unwrap().budget;
    for (src, b) in [
        (Source::TrackerBias, diag3(bc, ba)),
        (Source::TrackerMisalignment, diag3(mc, ma)),
    ] {
        let want = constant_closed_form(&mounting(), &b, &w);
        for (label, budget, tol) in [("transient", &transient, 0.01), ("steady", &steady, 1e-6)] {
            let got = share(budget, src).to_array();
            for i in 0..6 {
                let r = rel_in_group(&got, &want, i);
                assert!(
                    r < tol,
                    "{label} {src:?} state {i}: {} vs closed form {} ({r:e})",
                    got[i],
                    want[i]
                );
            }
        }
        // Power: the isotropic bias of the cross value is a different answer
        // (the about-boresight part is seen in the body through C).
        let iso = constant_closed_form(&mounting(), &diag3(b[(0, 0)].sqrt(), b[(0, 0)].sqrt()), &w);
        let got = share(&steady, src);
        assert!(
            (0..3).any(|i| (got[i] / iso[i] - 1.0).abs() > 0.1),
            "{src:?}: an isotropic model is not told apart"
        );
    }
}

#[test]
fn val_head_errors_fast_summary_equals_the_transient() {
    // The fast solvers carry the misalignment (a constant of the split
    // P + G Z_cc Gᵀ, sharing the bias block) and the anisotropic bias; a
    // field-of-view error falls back to the transient run under Auto and is
    // refused by Steady.
    let sets = [
        "filter.measurement=\"per-tracker\"",
        "trackers.ST1.bias_cross_arcsec_3sigma=4.0",
        "trackers.ST1.bias_about_boresight_arcsec_3sigma=40.0",
        "trackers.ST1.misalignment_cross_arcsec_3sigma=25.0",
        "trackers.ST2.misalignment_about_boresight_arcsec_3sigma=60.0",
    ]
    .map(String::from);
    let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
        .unwrap()
        .scenario;
    for case in 0..sc.covariance.cases.len() {
        let setup = adkit::study::covariance::setup(&sc, case);
        let b = run(&setup).unwrap().summary();
        assert!(b.budget.iter().any(|x| x.0 == Source::TrackerMisalignment));
        super::covariance_fast::check(&setup, &format!("head errors case {case}"));
    }
    let mut sets = sets.to_vec();
    sets.extend(
        [
            "trackers.ST1.fov_error_cross_arcsec_3sigma=6.0",
            "trackers.ST1.fov_error_correlation_time_s=300.0",
            "covariance.orbits=3",
        ]
        .map(String::from),
    );
    let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
        .unwrap()
        .scenario;
    let setup = adkit::study::covariance::setup(&sc, 1);
    let general = run(&setup).unwrap().summary();
    assert!(general
        .budget
        .iter()
        .any(|x| x.0 == Source::TrackerFovError));
    assert_eq!(summary(&setup, SummaryMethod::Auto).unwrap(), general);
    assert!(summary(&setup, SummaryMethod::Steady).is_err());
    assert_eq!(
        adkit::study::covariance::summarise_case(&sc, 1).unwrap(),
        general
    );
}

fn fov(sigma_c: f64, sigma_a: f64, tau: f64) -> TrackerErrors {
    TrackerErrors {
        fov: Some(FovError {
            sigma_cross_rad: sigma_c,
            sigma_about_boresight_rad: sigma_a,
            correlation_time_s: tau,
        }),
        ..TrackerErrors::default()
    }
}

/// A two-tracker setup of different sample periods (so a window's events
/// split the Gauss-Markov steps unevenly), head 1 with a field-of-view
/// error.
fn two_heads(errors: TrackerErrors, orbits: f64) -> CovarianceSetup {
    let mut s = head_setup((arcsec_to_rad(2.0), arcsec_to_rad(2.0)), errors);
    let mut second = s.channels[0].clone();
    second.name = "st2".into();
    second.dcm_body_from_sensor = *Rotation3::from_euler_angles(-1.2, 0.4, 0.2).matrix();
    second.noise.sample_period_s = 2.0;
    second.errors = TrackerErrors::default();
    s.channels.push(second);
    s.duration_s = orbits * 98.0 * 60.0;
    s
}

#[test]
fn val_fov_gauss_markov_state_stays_stationary() {
    // The filter never corrects a truth-only state, so the Gauss-Markov
    // block of the true-error covariance keeps its closed-form stationary
    // variance σ² (per tracker axis) through every window, however the
    // samples split the steps: Var = e^{−2Δt/τ}σ² + σ²(1 − e^{−2Δt/τ}).
    let (sc, sa, tau) = (arcsec_to_rad(6.0), arcsec_to_rad(20.0), 137.0);
    let s = two_heads(fov(sc, sa, tau), 2.0);
    let r = run(&s).unwrap();
    let z = &r.final_true_covariance;
    let n = z.nrows();
    // The block is the last three truth states.
    for (k, want) in [sc * sc, sc * sc, sa * sa].into_iter().enumerate() {
        let got = z[(n - 3 + k, n - 3 + k)];
        assert!(
            (got / want - 1.0).abs() < 1e-12,
            "axis {k}: {got} vs {want}"
        );
    }
}

#[test]
fn val_fov_limits_white_noise_and_constant_bias() {
    // τ → 0: every sample sees a fresh N(0, σ²) draw, white noise the filter
    // does not model. The budget is linear in each source's covariance with
    // the gains fixed, so its share is the tracker-noise share scaled by
    // σ²/NEA² when the two have the same axis ratio (here σ/NEA = 0.6 on
    // each axis, one tracker). τ → ∞: a constant, so its share is the
    // tracker-bias share of a bias of the same σ.
    let mut s = head_setup((0.0, 0.0), TrackerErrors::default());
    s.duration_s = 5.0 * 98.0 * 60.0;
    let (nc, na) = (
        s.channels[0].noise.nea_cross_rad,
        s.channels[0].noise.nea_about_boresight_rad,
    );
    let k = 0.6;
    s.channels[0].errors = fov(k * nc, k * na, 1e-9);
    let white = run(&s).unwrap().budget;
    let (f, n) = (
        share(&white, Source::TrackerFovError).to_array(),
        share(&white, Source::TrackerNoise)
            .to_array()
            .map(|v| k * k * v),
    );
    for i in 0..6 {
        let r = rel_in_group(&f, &n, i);
        assert!(
            r < 1e-9,
            "tau -> 0, state {i}: {} vs {} ({r:e})",
            f[i],
            n[i]
        );
    }
    let (bc, ba) = (arcsec_to_rad(3.0), arcsec_to_rad(15.0));
    let mut s = head_setup((bc, ba), fov(bc, ba, 1e15));
    s.duration_s = 5.0 * 98.0 * 60.0;
    let constant = run(&s).unwrap().budget;
    let (f, b) = (
        share(&constant, Source::TrackerFovError).to_array(),
        share(&constant, Source::TrackerBias).to_array(),
    );
    for i in 0..6 {
        let r = rel_in_group(&f, &b, i);
        assert!(
            r < 1e-6,
            "tau -> inf, state {i}: {} vs {} ({r:e})",
            f[i],
            b[i]
        );
    }
    // In between, the share differs from both limits (τ = the update
    // interval: partly averaged in a window, partly followed).
    let mut s = head_setup((0.0, 0.0), fov(bc, ba, 10.0));
    s.duration_s = 5.0 * 98.0 * 60.0;
    let mid = share(&run(&s).unwrap().budget, Source::TrackerFovError);
    assert!((mid[0] / b[0] - 1.0).abs() > 0.05);
}

#[test]
fn val_fov_and_head_errors_history_rate_equals_constant() {
    // A constant rate given as a rate history takes the general (dense)
    // window builder when a field-of-view block is present; it must give
    // the constant-rate result.
    let s = two_heads(
        TrackerErrors {
            misalignment_cross_rad: arcsec_to_rad(5.0),
            misalignment_about_boresight_rad: arcsec_to_rad(9.0),
            ..fov(arcsec_to_rad(6.0), arcsec_to_rad(20.0), 137.0)
        },
        0.3,
    );
    let a = run(&s).unwrap();
    let mut h = s.clone();
    let w = Vector3::new(0.0, -W0, 0.0);
    let n = (s.duration_s / 0.5) as usize + 1;
    h.body_rate =
        covariance::BodyRate::Piecewise(covariance::RateHistory::new(0.5, vec![w; n]).unwrap());
    let b = run(&h).unwrap();
    let (ea, eb) = (a.epochs.last().unwrap(), b.epochs.last().unwrap());
    for i in 0..6 {
        let r = (ea.true_post[i] / eb.true_post[i] - 1.0).abs();
        assert!(r < 1e-9, "state {i}: ({r:e})");
    }
}

/// The χ² bounds of `N·s²/σ²` for N zero-mean Gaussian samples, divided by
/// N, at two-sided probability 99.9 % (z = 3.2905).
fn variance_ratio_bounds(n: f64) -> (f64, f64) {
    let z = 3.290_526_731_491_925_5;
    (
        chi_square_quantile(n, -z) / n,
        chi_square_quantile(n, z) / n,
    )
}

/// The final mean squares of `stats` against `cov`'s final true
/// variances, every state, posterior then prior.
fn ratios(stats: &montecarlo::MonteCarloStats, cov: &covariance::CovarianceResult) -> Vec<f64> {
    let last = stats.epochs.last().unwrap();
    let n = last.count as f64;
    let e = cov.epochs.last().unwrap();
    let sq = |m: &adkit::montecarlo::stats::Moments, i: usize| {
        m.sum_sq[i].to_f64(adkit::montecarlo::stats::SQUARE_SCALE_LOG2) / n
    };
    let mut out = Vec::new();
    for i in 0..6 {
        out.push(sq(&last.post, i) / e.true_post[i]);
        out.push(sq(&last.prior, i) / e.true_prior[i]);
    }
    out
}

fn mc_setup(errors: TrackerErrors, bias: (f64, f64)) -> CovarianceSetup {
    let profile = super::montecarlo::paper_profile();
    let mut s = head_setup(bias, errors);
    s.body_rate = profile.body_rate_body(0.0).into();
    s.duration_s = 2.0 * profile.orbit.period_s();
    s.peak_window_s = profile.orbit.period_s();
    s.compute_budget = false;
    s
}

#[test]
fn val_mc_head_errors_match_covariance() {
    // 200 runs of 2 orbits, one tracker through a general mounting:
    // (a) anisotropic bias (3″/30″) with misalignment (10″/4″); (b) a
    // field-of-view error (8″/25″, τ = 60 s). At the final epoch, per state,
    // the MC mean square against the covariance's true-error variance, in
    // the χ²(200)/200 99.9 % interval [0.703, 1.362] (24 checks per case).
    // Power: the covariance without the head error is rejected.
    let (lo, hi) = variance_ratio_bounds(200.0);
    let cases = [
        (
            "bias+misalignment",
            mc_setup(
                TrackerErrors {
                    misalignment_cross_rad: arcsec_to_rad(10.0),
                    misalignment_about_boresight_rad: arcsec_to_rad(4.0),
                    ..TrackerErrors::default()
                },
                (arcsec_to_rad(3.0), arcsec_to_rad(30.0)),
            ),
        ),
        (
            "fov",
            mc_setup(
                fov(arcsec_to_rad(8.0), arcsec_to_rad(25.0), 60.0),
                (0.0, 0.0),
            ),
        ),
    ];
    let profile = super::montecarlo::paper_profile();
    for (what, setup) in cases {
        let stats = montecarlo::run(&setup, &profile, 200, 20261218, None).unwrap();
        assert!(stats.failures.is_empty(), "{:?}", stats.failures);
        assert_eq!(stats.epochs.last().unwrap().count, 200);
        for (j, r) in ratios(&stats, &run(&setup).unwrap()).iter().enumerate() {
            assert!(
                (lo..=hi).contains(r),
                "{what}: check {j}: MC/covariance variance ratio {r:.3} outside [{lo:.3}, {hi:.3}]"
            );
        }
        let mut without = setup.clone();
        without.channels[0].errors = TrackerErrors::default();
        without.channels[0].noise.bias_about_boresight_rad = without.channels[0].noise.bias_rad;
        let rejected = ratios(&stats, &run(&without).unwrap())
            .iter()
            .filter(|r| !(lo..=hi).contains(*r))
            .count();
        assert!(
            rejected >= 1,
            "{what}: the model without the head error was not rejected"
        );
    }
}

/// The default scenario's summary has no row for a zero head error, and
/// the keys load as documented (about defaults to cross; 3σ in the file).
#[test]
fn val_scenario_keys_load_and_default_has_no_rows() {
    let sc = adkit::scenario::Scenario::paper_default();
    assert!(sc.tracker_errors.iter().all(|e| e.is_none()));
    let setup = adkit::study::covariance::setup(&sc, 0);
    let s: CovarianceSummary = summary(&setup, SummaryMethod::Auto).unwrap();
    assert!(!s
        .budget
        .iter()
        .any(|b| matches!(b.0, Source::TrackerMisalignment | Source::TrackerFovError)));
    let sets = [
        "filter.measurement=\"per-tracker\"",
        "trackers.ST1.bias_about_boresight_arcsec_3sigma=30.0",
        "trackers.ST2.bias_cross_arcsec_3sigma=6.0",
        "trackers.ST2.misalignment_cross_arcsec_3sigma=9.0",
        "trackers.ST2.fov_error_about_boresight_arcsec_3sigma=12.0",
        "trackers.ST2.fov_error_correlation_time_s=50.0",
    ]
    .map(String::from);
    let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
        .unwrap()
        .scenario;
    let (n1, n2) = (sc.tracker_noise[0], sc.tracker_noise[1]);
    let a = |v: f64| arcsec_to_rad(v / 3.0);
    assert_eq!(
        (n1.bias_rad, n1.bias_about_boresight_rad),
        (a(10.0), a(30.0))
    );
    assert_eq!((n2.bias_rad, n2.bias_about_boresight_rad), (a(6.0), a(6.0)));
    let e2 = sc.tracker_errors[1];
    assert_eq!(
        (
            e2.misalignment_cross_rad,
            e2.misalignment_about_boresight_rad
        ),
        (a(9.0), a(9.0))
    );
    let f = e2.fov.unwrap();
    assert_eq!(
        (
            f.sigma_cross_rad,
            f.sigma_about_boresight_rad,
            f.correlation_time_s
        ),
        (0.0, a(12.0), 50.0)
    );
    assert!(sc.tracker_errors[0].is_none());
}

#[test]
fn val_scenario_key_errors_name_the_key() {
    let bad = [
        (
            "trackers.ST1.misalignment_cross_arcsec_3sigma=-1.0",
            "trackers.ST1.misalignment_cross_arcsec_3sigma",
        ),
        (
            "trackers.ST2.fov_error_cross_arcsec_3sigma=-2.0",
            "trackers.ST2.fov_error_cross_arcsec_3sigma",
        ),
        (
            "trackers.ST1.bias_about_boresight_arcsec_3sigma=-0.5",
            "trackers.ST1.bias_about_boresight_arcsec_3sigma",
        ),
    ];
    let base = "filter.measurement=\"per-tracker\"".to_string();
    for (set, key) in bad {
        let e = load_scenario(
            EMBEDDED_ORIGIN,
            DEFAULT_SCENARIO_TOML,
            &[base.clone(), set.into()],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains(key) && e.contains("0 or more"), "{set}: {e}");
    }
    let with = |extra: &[&str]| {
        let mut v = vec![base.clone()];
        v.extend(extra.iter().map(|s| s.to_string()));
        load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &v)
            .unwrap_err()
            .to_string()
    };
    for tau in ["0.0", "-3.0"] {
        let e = with(&[
            "trackers.ST1.fov_error_cross_arcsec_3sigma=5.0",
            &format!("trackers.ST1.fov_error_correlation_time_s={tau}"),
        ]);
        assert!(
            e.contains("trackers.ST1.fov_error_correlation_time_s") && e.contains("greater than 0"),
            "{e}"
        );
    }
    let e = with(&["trackers.ST1.fov_error_cross_arcsec_3sigma=5.0"]);
    assert!(
        e.contains("trackers.ST1.fov_error_correlation_time_s"),
        "{e}"
    );
    let e = with(&["trackers.ST1.fov_error_correlation_time_s=5.0"]);
    assert!(
        e.contains("trackers.ST1.fov_error_correlation_time_s"),
        "{e}"
    );
    let e = with(&[
        "trackers.ST1.bias_arcsec_3sigma=5.0",
        "trackers.ST1.bias_cross_arcsec_3sigma=5.0",
    ]);
    assert!(
        e.contains("trackers.ST1.bias_cross_arcsec_3sigma")
            && e.contains("trackers.ST1.bias_arcsec_3sigma"),
        "{e}"
    );
    // The fused filter never reads a head's keys: the trap names it.
    let e = load_scenario(
        EMBEDDED_ORIGIN,
        DEFAULT_SCENARIO_TOML,
        &["trackers.ST2.misalignment_cross_arcsec_3sigma=5.0".to_string()],
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("trackers.ST2.misalignment_cross_arcsec_3sigma") && e.contains("fused"),
        "{e}"
    );
}

/// Head errors with one harmonic term `A_i cos(ωt + φ)` per tracker axis.
fn harmonic(omega: f64, amplitude_rad: [f64; 3], phase_rad: [f64; 3]) -> TrackerErrors {
    TrackerErrors {
        harmonics: [
            Some(Harmonic::from_amplitude_phase(
                omega,
                amplitude_rad,
                phase_rad,
            )),
            None,
        ],
        ..TrackerErrors::default()
    }
}

#[test]
fn val_harmonic_mean_limits() {
    // (a) ω → 0 (here 1e-13 rad/s, a period of 2 million years): the
    // harmonic is the constant h = A (phase 0), and the mean converges to
    // the constant-error fixed point of the closed form above: φ = −C A,
    // Δb = [ω×] C A (truth minus estimate), to 1 % after 40 orbits.
    // (b) A period equal to the update window with its 20 evenly spaced
    // samples: every window's sum Σ cos(ω tᵢ + φ) is zero (roots of
    // unity), so the filter never sees it: the mean stays zero.
    // (c) Slow, a period of 20 orbits (ω ≪ the filter's bandwidth): the
    // attitude mean follows −C h(t) to within 5 % of |A| over the last
    // orbit (quasi-static tracking; the lag is O(ω / bandwidth)).
    // The harmonic never changes the covariance or the budget.
    let amp = [
        arcsec_to_rad(12.0),
        arcsec_to_rad(-5.0),
        arcsec_to_rad(30.0),
    ];
    let w = Vector3::new(0.0, -W0, 0.0);
    let ca = mounting() * Vector3::from(amp);
    let want = [ca.x, ca.y, ca.z].map(|v| -v);
    let drift = w.cross(&ca);
    let mut s = head_setup((0.0, 0.0), harmonic(1e-13, amp, [0.0; 3]));
    let r = run(&s).unwrap();
    let m = r.mean_error.as_ref().unwrap();
    let post = m.post.last().unwrap();
    let scale = ca.norm();
    for i in 0..3 {
        assert!(
            (post[i] - want[i]).abs() < 0.01 * scale,
            "attitude {i}: {} vs {}",
            post[i],
            want[i]
        );
        assert!(
            (post[3 + i] - drift[i]).abs() < 0.01 * drift.norm(),
            "drift {i}: {} vs {}",
            post[3 + i],
            drift[i]
        );
    }
    // Power: the opposite sign (the filter following +C A) is far off.
    assert!((0..3).any(|i| (post[i] - ca[i]).abs() > 0.5 * scale));
    s.channels[0].errors = TrackerErrors::default();
    let plain = run(&s).unwrap();
    assert!(plain.mean_error.is_none());
    assert_eq!(plain.epochs, r.epochs);
    assert_eq!(plain.budget, r.budget);

    let mut s = head_setup(
        (0.0, 0.0),
        harmonic(2.0 * std::f64::consts::PI / 10.0, amp, [0.3, -1.0, 2.0]),
    );
    s.duration_s = 2.0 * 98.0 * 60.0;
    let m = run(&s).unwrap().mean_error.unwrap();
    let peak = m
        .peak_abs_prior
        .iter()
        .chain(&m.peak_abs_post)
        .fold(0.0f64, |a, b| a.max(*b));
    assert!(peak < 1e-12 * scale, "synchronous harmonic seen: {peak:e}");

    let omega = W0 / 20.0;
    let phase = [0.4, 1.0, -0.7];
    let s = head_setup((0.0, 0.0), harmonic(omega, amp, phase));
    let r = run(&s).unwrap();
    let m = r.mean_error.as_ref().unwrap();
    let h = Harmonic::from_amplitude_phase(omega, amp, phase);
    let mut worst = 0.0f64;
    for (e, post) in r.epochs.iter().zip(&m.post) {
        if e.t_s <= r.peak_window_start_s {
            continue;
        }
        let follow = -(mounting() * h.value(e.t_s));
        for i in 0..3 {
            worst = worst.max((post[i] - follow[i]).abs() / Vector3::from(amp).norm());
        }
    }
    eprintln!("slow harmonic: largest departure from -C h(t): {worst:.2e} of |A|");
    assert!(worst < 0.05, "slow harmonic not followed: {worst}");
}

#[test]
fn val_harmonic_fast_summary_falls_back() {
    let s = head_setup(
        (arcsec_to_rad(2.0), arcsec_to_rad(2.0)),
        harmonic(W0, [arcsec_to_rad(5.0), 0.0, 0.0], [0.0; 3]),
    );
    let mut s = s;
    s.duration_s = 3.0 * 98.0 * 60.0;
    let general = run(&s).unwrap().summary();
    assert!(general.mean_error_peak_abs.is_some());
    assert_eq!(summary(&s, SummaryMethod::Auto).unwrap(), general);
    assert!(summary(&s, SummaryMethod::Steady).is_err());
}

#[test]
fn val_mc_harmonic_mean_matches_predicted_mean() {
    // 200 runs of 2 orbits with 1× and 2× orbit-rate harmonics on every
    // axis (no random tracker bias, so the spread is the noise's): at every
    // 10th epoch of the last orbit, per state, the MC sample mean against
    // the predicted mean, within 4.5 standard errors (σ_true/√N; p = 7e-6
    // per check). The MC error is estimate minus truth: its mean is −m.
    // Power: a prediction of zero mean is rejected.
    let profile = super::montecarlo::paper_profile();
    let n0 = profile.orbit.mean_motion_rad_per_s();
    let mut errors = harmonic(
        n0,
        [
            arcsec_to_rad(20.0),
            arcsec_to_rad(15.0),
            arcsec_to_rad(40.0),
        ],
        [0.5, -1.2, 2.0],
    );
    errors.harmonics[1] = Some(Harmonic::from_amplitude_phase(
        2.0 * n0,
        [arcsec_to_rad(10.0), arcsec_to_rad(0.0), arcsec_to_rad(25.0)],
        [1.0, 0.0, -0.3],
    ));
    let setup = mc_setup(errors, (0.0, 0.0));
    let runs = 200;
    let stats = montecarlo::run(&setup, &profile, runs, 77, None).unwrap();
    assert!(stats.failures.is_empty(), "{:?}", stats.failures);
    let cov = run(&setup).unwrap();
    let (checks, worst, rejected_zero) = assert_mc_mean_is_predicted(&cov, &stats);
    eprintln!("harmonic MC mean: {checks} checks, worst {worst:.2} SE; zero-mean rejected in {rejected_zero}");
}

/// The Monte Carlo's sample mean of the a-posteriori error against the
/// covariance's predicted mean (`cov.mean_error`; the MC error is estimate
/// minus truth, so its mean is −m): at every 10th epoch of the peak
/// window, per state, within 4.5 standard errors (σ_true/√N; p = 7e-6 per
/// check). Power: a prediction of zero mean must be rejected in more than
/// a quarter of the checks. Returns the checks, the worst distance in
/// standard errors and the zero-mean rejections.
pub(super) fn assert_mc_mean_is_predicted(
    cov: &adkit::covariance::CovarianceResult,
    stats: &adkit::montecarlo::MonteCarloStats,
) -> (usize, f64, usize) {
    let m = cov.mean_error.as_ref().unwrap();
    assert_eq!(stats.epochs.len(), cov.epochs.len());
    let z = 4.5;
    let (mut checks, mut rejected_zero, mut worst) = (0, 0, 0.0f64);
    for (k, (e, me)) in cov.epochs.iter().zip(&stats.epochs).enumerate() {
        if e.t_s <= cov.peak_window_start_s || k % 10 != 0 {
            continue;
        }
        let n = me.count as f64;
        for i in 0..6 {
            let mc_mean = me.post.sum[i].to_f64(adkit::montecarlo::stats::VALUE_SCALE_LOG2) / n;
            let se = (e.true_post[i] / n).sqrt();
            let d = (mc_mean + m.post[k][i]).abs() / se;
            worst = worst.max(d);
            assert!(
                d < z,
                "epoch {k} state {i}: MC mean {mc_mean:e} vs predicted {:e} ({d:.2} SE)",
                -m.post[k][i]
            );
            if mc_mean.abs() / se > z {
                rejected_zero += 1;
            }
            checks += 1;
        }
    }
    assert!(checks > 0);
    assert!(
        rejected_zero > checks / 4,
        "a zero-mean prediction was not rejected ({rejected_zero} of {checks})"
    );
    (checks, worst, rejected_zero)
}

#[test]
fn val_harmonic_keys_load_and_errors_name_the_key() {
    let base = "filter.measurement=\"per-tracker\"".to_string();
    let h = "trackers.ST1.harmonics=[{multiple=1, axis=\"cross\", amplitude_arcsec=6.0, phase_deg=90.0}, \
             {multiple=2, axis=\"z\", amplitude_arcsec=4.0, phase_deg=0.0}, \
             {multiple=1, axis=\"x\", amplitude_arcsec=3.0, phase_deg=90.0}]";
    let sc = load_scenario(
        EMBEDDED_ORIGIN,
        DEFAULT_SCENARIO_TOML,
        &[base.clone(), h.to_string()],
    )
    .unwrap()
    .scenario;
    let e = sc.tracker_errors[0];
    let n0 = sc.orbit.mean_motion_rad_per_s();
    let (h1, h2) = (e.harmonics[0].unwrap(), e.harmonics[1].unwrap());
    assert_eq!((h1.omega_rad_per_s, h2.omega_rad_per_s), (n0, 2.0 * n0));
    // 6″ cos(u + 90°) on x and y, plus 3″ on x: x is 9″ cos(u + 90°).
    let t = 1234.0;
    let v = h1.value(t);
    assert!(
        (v.x - arcsec_to_rad(9.0) * (n0 * t + std::f64::consts::FRAC_PI_2).cos()).abs() < 1e-15
    );
    assert!(
        (v.y - arcsec_to_rad(6.0) * (n0 * t + std::f64::consts::FRAC_PI_2).cos()).abs() < 1e-15
    );
    assert_eq!(v.z, 0.0);
    assert!((h2.value(t).z - arcsec_to_rad(4.0) * (2.0 * n0 * t).cos()).abs() < 1e-15);
    for (multiple, amplitude, key) in [
        ("3", "1.0", "harmonics[0].multiple"),
        ("0", "1.0", "harmonics[0].multiple"),
        ("-1", "1.0", "harmonics[0].multiple"),
        ("1.5", "1.0", "harmonics[0].multiple"),
        ("1", "-2.0", "harmonics[0].amplitude_arcsec"),
    ] {
        let set = format!(
            "trackers.ST2.harmonics=[{{axis=\"about\", phase_deg=0.0, \
             amplitude_arcsec={amplitude}, multiple={multiple}}}]"
        );
        let e = load_scenario(
            EMBEDDED_ORIGIN,
            DEFAULT_SCENARIO_TOML,
            &[base.clone(), set.clone()],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains(&format!("trackers.ST2.{key}")), "{set}: {e}");
    }
    let e = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[h.to_string()])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("trackers.ST1.harmonics") && e.contains("fused"),
        "{e}"
    );
}

#[test]
fn val_knowledge_verdicts_add_the_harmonic_mean_to_the_3sigma() {
    // A 20″ once-per-orbit cross-boresight harmonic on ST1: the knowledge
    // verdict of each axis is the peak 3σ plus the peak |mean| of the
    // case (the covariance report's bound), in the full study and in the
    // sweep's headline path alike, and the harmonic raises it above the
    // zero-mean 3σ alone.
    let sets = [
        "filter.measurement=\"per-tracker\"".to_string(),
        "covariance.orbits=3".to_string(),
        "trackers.ST1.harmonics=[{multiple=1, axis=\"cross\", amplitude_arcsec=20.0, phase_deg=30.0}]"
            .to_string(),
    ];
    let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
        .unwrap()
        .scenario;
    let cases = adkit::study::covariance::analyse(&sc).unwrap();
    let verdicts = adkit::requirements::knowledge_verdicts(&sc.requirements, &cases);
    let headlines: Vec<_> = (0..cases.len())
        .map(|i| adkit::study::sweep::covariance_headline(&sc, i).unwrap())
        .collect();
    for (i, axis) in ["roll", "pitch", "yaw"].iter().enumerate() {
        let want = cases
            .iter()
            .map(|c| {
                let m = c.result.mean_error.as_ref().expect("harmonics: a mean");
                3.0 * c.result.peak_true_prior_sigma()[i] + m.peak_abs_prior[i]
            })
            .fold(0.0, f64::max);
        let zero_mean = cases
            .iter()
            .map(|c| 3.0 * c.result.peak_true_prior_sigma()[i])
            .fold(0.0, f64::max);
        let v = verdicts
            .iter()
            .find(|v| {
                v.kind == adkit::requirements::RequirementKind::AttitudeKnowledge
                    && v.subject == *axis
            })
            .unwrap();
        assert!(
            (v.achieved - want).abs() <= 1e-12 * want,
            "{axis}: {} vs {want}",
            v.achieved
        );
        assert!(
            v.achieved > zero_mean * 1.01,
            "{axis}: the mean adds nothing"
        );
        // The sweep's headline carries the same mean.
        let h = headlines
            .iter()
            .map(|h| 3.0 * h.peak_true_prior_sigma[i] + h.mean_error_peak_abs.unwrap()[i])
            .fold(0.0, f64::max);
        assert!(
            (h - want).abs() <= 1e-9 * want,
            "{axis}: headline {h} vs {want}"
        );
    }
}
