//! The engines along a general attitude (issue 14): keep-out timelines
//! against dense sampling under a slewing law, the covariance with a body-rate
//! history against a hand calculation for one slew and against the constant
//! rate, and the Monte Carlo along a slewing profile against the covariance.

use std::f64::consts::PI;
use std::sync::OnceLock;

use adkit::attitude::{
    dcm_eci_from_lvlh, AttitudeLaw, AttitudeProfile, AttitudeSample, Flown, LvlhFixed,
};
use adkit::covariance::{self, BodyRate, CovarianceSetup, RateHistory};
use adkit::ephem::almanac::AlmanacSunMoon;
use adkit::ephem::SeasonalSun;
use adkit::interval::Interval;
use adkit::keepout::events::sign_intervals;
use adkit::keepout::timeline::{timeline, DatedScene, Timeline};
use adkit::keepout::visibility::{limb_margin_rad, moon_visibility_rad, sun_visibility_rad};
use adkit::keepout::{Angles, Body, TrackerGeometry};
use adkit::montecarlo::{self, chi_square_quantile, MonteCarloStats};
use adkit::orbit::kepler::KeplerianElements;
use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML};
use nalgebra::{Rotation3, Unit, Vector3};

/// A roll of the body about LVLH x by `φ(t)`: a smooth oscillation
/// `A sin(Ωt)` plus rest-to-rest slews `(start, duration, from, to)` with
/// the rate `Δ/T (1 − cos 2πτ)` (zero at both ends). The rate is
/// continuous, so breakpoints are optional: the edges of every other slew
/// are given, so that the test meets both the cut span and slews that only
/// the rate bound catches.
struct RollLaw {
    amplitude_rad: f64,
    omega_rad_per_s: f64,
    slews: Vec<(f64, f64, f64, f64)>,
    breakpoints: Vec<f64>,
}

impl RollLaw {
    fn new(amplitude_rad: f64, omega_rad_per_s: f64, slews: Vec<(f64, f64, f64, f64)>) -> Self {
        let breakpoints = slews
            .iter()
            .step_by(2)
            .flat_map(|s| [s.0, s.0 + s.1])
            .collect();
        Self {
            amplitude_rad,
            omega_rad_per_s,
            slews,
            breakpoints,
        }
    }

    /// `φ(t)` and `φ̇(t)`.
    fn roll(&self, t: f64) -> (f64, f64) {
        let (a, w) = (self.amplitude_rad, self.omega_rad_per_s);
        let mut phi = a * (w * t).sin();
        let mut rate = a * w * (w * t).cos();
        let mut held = 0.0;
        for &(ts, dur, from, to) in &self.slews {
            if t >= ts + dur {
                held = to;
            } else if t >= ts {
                let tau = (t - ts) / dur;
                held = from + (to - from) * (tau - (2.0 * PI * tau).sin() / (2.0 * PI));
                rate += (to - from) / dur * (1.0 - (2.0 * PI * tau).cos());
                break;
            } else {
                break;
            }
        }
        phi += held;
        (phi, rate)
    }
}

impl AttitudeLaw for RollLaw {
    fn sample(
        &self,
        t_s: f64,
        r_eci_km: &Vector3<f64>,
        v_eci_km_s: &Vector3<f64>,
        _sun_eci: &Unit<Vector3<f64>>,
    ) -> AttitudeSample {
        let (phi, phi_dot) = self.roll(t_s);
        let c_lvlh_body = Rotation3::from_axis_angle(&Vector3::x_axis(), phi);
        let n = r_eci_km.cross(v_eci_km_s).norm() / r_eci_km.norm_squared();
        AttitudeSample {
            dcm_eci_from_body: dcm_eci_from_lvlh(r_eci_km, v_eci_km_s) * c_lvlh_body,
            body_rate_body: c_lvlh_body.inverse() * Vector3::new(0.0, -n, 0.0)
                + Vector3::x() * phi_dot,
        }
    }

    fn rate_from_lvlh_bound_rad_per_s(&self, t0_s: f64, t1_s: f64) -> f64 {
        let mut b = self.amplitude_rad.abs() * self.omega_rad_per_s.abs();
        for &(ts, dur, from, to) in &self.slews {
            if t1_s > ts && t0_s < ts + dur {
                b += 2.0 * (to - from).abs() / dur;
            }
        }
        b
    }

    fn breakpoints_s(&self) -> &[f64] {
        &self.breakpoints
    }
}

/// The default's trackers, and a head along body +y (horizontal in LVLH,
/// about 26° above the limb) that the roll swings toward nadir: only the
/// law's rate bound keeps the finder from stepping over its limb dips (its
/// limb margin otherwise changes only with the Earth's angular radius).
fn trackers() -> Vec<TrackerGeometry> {
    let mut t = load_scenario("t", DEFAULT_SCENARIO_TOML, &[])
        .unwrap()
        .scenario
        .trackers;
    let y = Unit::new_normalize(Vector3::y());
    t.push(TrackerGeometry::new(
        "ST-Y".into(),
        TrackerGeometry::mounting_from_boresight(&y),
        30f64.to_radians(),
        20f64.to_radians(),
        Some(10f64.to_radians()),
    ));
    t
}

fn dated_orbit() -> (KeplerianElements, AlmanacSunMoon) {
    let epoch = adkit::time::parse_epoch("2026-04-12T00:00:00").unwrap();
    (
        KeplerianElements::new(epoch, 7063.0, 0.001, 1.7128, 0.3, 0.0, 0.0).unwrap(),
        AlmanacSunMoon { epoch },
    )
}

/// Slewing law of the timeline tests: a ±25° roll oscillation every 40 min,
/// with a quick excursion every 5 min on top (35° out in 15 s, 10 s held,
/// back in 15 s), brief enough that a finder blind to the law's rate would
/// step over the dips it causes (breakpoints at the outward slews only).
fn slewing_law(duration_s: f64) -> RollLaw {
    let mut slews = Vec::new();
    let mut t = 100.0;
    let out = 35f64.to_radians();
    while t + 40.0 < duration_s {
        slews.push((t, 15.0, 0.0, out));
        slews.push((t + 25.0, 15.0, out, 0.0));
        t += 300.0;
    }
    RollLaw::new(25f64.to_radians(), 2.0 * PI / 2400.0, slews)
}

fn body_intervals(tl: &Timeline, k: usize, body: Body) -> Vec<Interval> {
    let (_, v) = tl.trackers[k]
        .by_body
        .iter()
        .find(|(b, _)| *b == body)
        .unwrap();
    v.clone()
}

#[test]
fn val_timeline_along_a_slewing_law_finds_every_densely_sampled_interval() {
    // Eight orbits under a slewing roll law. A brute-force sampler every
    // 0.1 s of whether each tracker is blind by each body (the Sun and Moon
    // only when visible, the limb under the keep-out of its side), with
    // edges bisected to 10 µs, must find nothing the timeline lacks: every
    // dense interval has a timeline interval with both edges within 1 ms,
    // and every timeline interval longer than 0.2 s has a dense one.
    let duration = 8.0 * 5900.0;
    let (orbit, almanac) = dated_orbit();
    let law = slewing_law(duration);
    let scene = DatedScene::with_law(&orbit, &law, &almanac).unwrap();
    let trs = trackers();
    let tl = timeline(&scene, &trs, duration, 600.0, 0.0, 1e-3).unwrap();
    let dt = 0.1;
    let times: Vec<f64> = (0..=((duration / dt) as usize))
        .map(|i| i as f64 * dt)
        .collect();
    let bodies = [Body::Sun, Body::EarthLimb, Body::Moon];
    // −1 blind, +1 not: the sign intervals of the blind indicator.
    let blind = |tr: &TrackerGeometry, body: Body, s: &adkit::keepout::Snapshot| -> f64 {
        let a = Angles::at(tr, s, 0.0);
        let b = match body {
            Body::Sun => a.sun_rad < tr.sun_keepout_rad && sun_visibility_rad(s, 0.0) >= 0.0,
            Body::EarthLimb => limb_margin_rad(tr, s, 0.0).0 < 0.0,
            Body::Moon => {
                a.margin(tr, Body::Moon).is_some_and(|m| m < 0.0)
                    && moon_visibility_rad(s, 0.0).is_some_and(|v| v >= 0.0)
            }
        };
        if b {
            -1.0
        } else {
            1.0
        }
    };
    let mut samples = vec![Vec::with_capacity(times.len()); trs.len() * 3];
    for &t in &times {
        let snap = scene.snapshot(t).unwrap();
        for (k, tr) in trs.iter().enumerate() {
            for (j, body) in bodies.iter().enumerate() {
                samples[3 * k + j].push(blind(tr, *body, &snap));
            }
        }
    }
    let mut compared = 0;
    for (k, tr) in trs.iter().enumerate() {
        for (j, body) in bodies.iter().enumerate() {
            let exact = |t: f64| blind(tr, *body, &scene.snapshot(t).unwrap());
            let dense = sign_intervals(&samples[3 * k + j], &times, exact, 1e-5);
            let found = body_intervals(&tl, k, *body);
            for d in &dense {
                assert!(
                    found
                        .iter()
                        .any(|f| (f.start_s - d.start_s).abs() < 1e-3 + 1e-5
                            && (f.end_s - d.end_s).abs() < 1e-3 + 1e-5),
                    "tracker {k} {body:?}: dense {d:?} not in the timeline {found:?}"
                );
                compared += 1;
            }
            for f in found.iter().filter(|f| f.duration_s() > 0.2) {
                assert!(
                    dense
                        .iter()
                        .any(|d| d.start_s < f.end_s && f.start_s < d.end_s),
                    "tracker {k} {body:?}: timeline {f:?} not densely sampled"
                );
            }
        }
    }
    // The law matters: the same orbit in a plain LVLH hold has other outages.
    let hold = LvlhFixed {
        dcm_lvlh_from_body: Rotation3::identity(),
    };
    let plain = timeline(
        &DatedScene::with_law(&orbit, &hold, &almanac).unwrap(),
        &trs,
        duration,
        600.0,
        0.0,
        1e-3,
    )
    .unwrap();
    assert_ne!(plain.trackers, tl.trackers);
    assert!(compared >= 20, "only {compared} intervals compared");
}

#[test]
fn val_timeline_with_lvlh_fixed_equals_the_constant_mounting() {
    // The law path with a law fixed in LVLH is the constant-mounting path:
    // the timelines are equal, interval for interval, to the last bit.
    let (orbit, almanac) = dated_orbit();
    let trs = trackers();
    let off = adkit::attitude::EulerOffsets::from_deg(20.0, -10.0, 5.0);
    let law = LvlhFixed::from_offsets(&off);
    let a = DatedScene::with_law(&orbit, &law, &almanac).unwrap();
    let b = DatedScene::new(&orbit, off.dcm_lvlh_from_body(), &almanac).unwrap();
    let d = 2.0 * 86_400.0;
    let ta = timeline(&a, &trs, d, 600.0, 0.0, 1e-3).unwrap();
    let tb = timeline(&b, &trs, d, 600.0, 0.0, 1e-3).unwrap();
    assert!(ta.trackers.iter().any(|t| !t.blind.is_empty()));
    assert_eq!(ta, tb);
}

/// A rest-to-rest eigenaxis slew about body x, inertial otherwise: the
/// angle `θ (τ − sin 2πτ / 2π)` over `[t_a, t_a + T]`, 0 before, θ after.
#[derive(Clone, Copy)]
struct InertialSlew {
    t_a: f64,
    dur: f64,
    theta: f64,
}

impl InertialSlew {
    fn angle_rate(&self, t: f64) -> (f64, f64) {
        let tau = ((t - self.t_a) / self.dur).clamp(0.0, 1.0);
        let a = self.theta * (tau - (2.0 * PI * tau).sin() / (2.0 * PI));
        let inside = t > self.t_a && t < self.t_a + self.dur;
        let r = if inside {
            self.theta / self.dur * (1.0 - (2.0 * PI * tau).cos())
        } else {
            0.0
        };
        (a, r)
    }
}

impl AttitudeProfile for InertialSlew {
    fn dcm_eci_from_body(&self, t_s: f64) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::x_axis(), self.angle_rate(t_s).0)
    }
    fn body_rate_body(&self, t_s: f64) -> Vector3<f64> {
        Vector3::x() * self.angle_rate(t_s).1
    }
}

#[test]
fn val_covariance_growth_across_one_slew_matches_the_hand_calculation() {
    // Hand calculation. The attitude error obeys φ̇ = −[ω×]φ − Δb − D(ω)u
    // (u = scale factors and misalignments, truth only). Inertial before
    // the slew (ω = 0), so u has not entered and is uncorrelated with φ.
    // A slew about body x: ω = α̇ x̂, D(ω)u = α̇ (s_x, m_yx, m_zx). With no
    // tracker update during the slew and negligible gyro noise and bias
    // error, the error after it is R φ₀ − ∫ R(α_end − α) (s_x, m_yx, m_zx) dα
    // (R a rotation about x). The x row of R is x̂, so
    //   Z_xx(after) = Z_xx(before) + σ_s² θ²,
    // and in the y-z plane ∫₀^θ R₂(θ − α) dα = [[sin θ, ∓(1 − cos θ)],
    // [±(1 − cos θ), sin θ]], whose rows have squared norm
    // sin²θ + (1 − cos θ)² = 2(1 − cos θ), so (R preserving the trace)
    //   Z_yy + Z_zz (after) = (before) + 2·σ_m²·2(1 − cos θ).
    // The piecewise-constant history turns through exactly θ and the
    // y-z integral depends only on the angles, so the covariance must
    // match to rounding.
    let theta = 30f64.to_radians();
    let slew = InertialSlew {
        t_a: 600.0,
        dur: 60.0,
        theta,
    };
    let (s_sf, s_m) = (1e-3, 2e-3);
    let mut s = super::covariance::paper_setup(Vector3::zeros(), 0.5, false);
    s.gyro.arw_rad_per_sqrt_s = 1e-13;
    s.gyro.rrw_rad_per_sqrt_s3 = 1e-16;
    s.gyro.initial_bias_sigma_rad_per_s = 1e-13;
    s.gyro.scale_factor_sigma = s_sf;
    s.gyro.misalignment_sigma_rad = s_m;
    s.duration_s = 900.0;
    s.peak_window_s = 900.0;
    // No tracker sample from just after 600 s to just after 660 s.
    s.channels[0].outages = vec![Interval::new(600.1, 660.1)];
    let history = RateHistory::from_profile(&slew, s.gyro.sample_period_s, s.duration_s).unwrap();
    s.body_rate = BodyRate::Piecewise(history);
    let res = covariance::run(&s).unwrap();
    let at = |t: f64| {
        res.epochs
            .iter()
            .find(|e| (e.t_s - t).abs() < 1e-6)
            .unwrap()
    };
    let (before, after) = (at(600.0).true_post, at(660.0).true_prior);
    assert!(at(600.0).updated && !at(660.0).updated);
    let dx = after[0] - before[0];
    let dyz = after[1] + after[2] - before[1] - before[2];
    let want_x = s_sf * s_sf * theta * theta;
    let want_yz = 4.0 * s_m * s_m * (1.0 - theta.cos());
    assert!((dx / want_x - 1.0).abs() < 1e-6, "x: {dx:e} vs {want_x:e}");
    assert!(
        (dyz / want_yz - 1.0).abs() < 1e-6,
        "yz: {dyz:e} vs {want_yz:e}"
    );
    // The same without the slew (a constant zero rate): no growth from u.
    let mut still = s.clone();
    still.body_rate = BodyRate::Constant(Vector3::zeros());
    let r0 = covariance::run(&still).unwrap();
    let e = |r: &covariance::CovarianceResult, t: f64| {
        *r.epochs.iter().find(|e| (e.t_s - t).abs() < 1e-6).unwrap()
    };
    let g0 = e(&r0, 660.0).true_prior[0] - e(&r0, 600.0).true_post[0];
    assert!(g0.abs() < 1e-3 * want_x, "{g0:e}");
    // And the fast summary refuses the history (the steady state needs a
    // constant rate); auto falls back to the transient.
    assert!(covariance::summary(&s, covariance::SummaryMethod::Steady).is_err());
    let auto = covariance::summary(&s, covariance::SummaryMethod::Auto).unwrap();
    let tr = covariance::summary(&s, covariance::SummaryMethod::Transient).unwrap();
    assert_eq!(auto, tr);
}

#[test]
fn val_constant_rate_as_a_history_equals_the_constant_rate() {
    // A constant rate given as a history on the gyro grid (so every window
    // is cut at every gyro period) gives the constant-rate results to
    // 1e-12 relative, with biases, gyro truth errors, outages and the budget
    // (whose terms are compared relative to the total).
    let w = montecarlo_profile_rate();
    let mut s = super::covariance::paper_setup(w, 0.5, true);
    s.duration_s = 2.0 * 5900.0;
    s.gyro.scale_factor_sigma = 1e-4;
    s.gyro.misalignment_sigma_rad = 1e-4;
    s.compute_budget = true;
    s.channels[0].outages = vec![Interval::new(1000.2, 1400.0), Interval::new(5000.0, 5003.0)];
    let a = covariance::run(&s).unwrap();
    let n = (s.duration_s / 0.25) as usize;
    let constant_history = RateHistory::new(0.25, vec![w; n]).unwrap();
    // The same rate with every other piece one unit in the last place off,
    // with no run merging: every window is cut at every gyro period.
    let mut alternating = vec![w; n];
    for p in alternating.iter_mut().skip(1).step_by(2) {
        p.y = f64::from_bits(p.y.to_bits() + 1);
    }
    let cut_history = RateHistory::new(0.25, alternating)
        .unwrap()
        .with_map_tolerance(0.0)
        .unwrap();
    for history in [constant_history, cut_history] {
        let mut h = s.clone();
        h.body_rate = BodyRate::Piecewise(history);
        let b = covariance::run(&h).unwrap();
        assert_equal_to_1e12(&a, &b);
    }
}

/// `a` and `b` agree to 1e-12 relative in every epoch's variances and in
/// the budget (relative to the final total).
fn assert_equal_to_1e12(a: &covariance::CovarianceResult, b: &covariance::CovarianceResult) {
    assert_eq!(a.epochs.len(), b.epochs.len());
    let rel = |x: f64, y: f64| (x - y).abs() / x.abs().max(y.abs()).max(1e-300);
    let mut worst = 0.0f64;
    for (ea, eb) in a.epochs.iter().zip(&b.epochs) {
        for i in 0..6 {
            for (x, y) in [
                (ea.true_post[i], eb.true_post[i]),
                (ea.true_prior[i], eb.true_prior[i]),
                (ea.filter_post[i], eb.filter_post[i]),
                (ea.filter_prior[i], eb.filter_prior[i]),
            ] {
                worst = worst.max(rel(x, y));
            }
        }
    }
    // Budget terms relative to their state's total variance (a term that
    // cancels to 1e-14 of the total, as the misalignment's about the
    // orbit-rate axis does, keeps only that absolute precision).
    let total = a.epochs.last().unwrap().true_post;
    assert_eq!(a.budget.len(), b.budget.len());
    for ((sa, va), (sb, vb)) in a.budget.iter().zip(&b.budget) {
        assert_eq!(sa, sb);
        for i in 0..6 {
            worst = worst.max((va[i] - vb[i]).abs() / total[i]);
        }
    }
    assert!(worst < 1e-12, "worst relative difference {worst:e}");
}

#[test]
fn val_merged_rate_runs_match_the_gyro_grid() {
    // LVLH holds on a J2-precessing dated orbit (whose body rate drifts by
    // about 2e-7 rad/s over an orbit) with four rest-to-rest roll slews,
    // gyro scale factor and misalignment and tracker biases in the truth, a
    // tracker outage across a slew: the covariance with the history's runs
    // merged at the default map tolerance agrees with the covariance of
    // the gyro grid's own pieces (tolerance 0) to 1e-6 relative in every
    // epoch's sigmas, while most windows share their rate.
    let (orbit, ephem) = dated_orbit();
    let duration = 2.0 * 5900.0;
    let r = 30f64.to_radians();
    let slews = vec![
        (1500.0, 40.0, 0.0, r),
        (3000.0, 40.0, r, -r),
        (6100.0, 60.0, -r, 0.0),
        (9000.0, 30.0, 0.0, 0.5 * r),
    ];
    let law = RollLaw::new(0.0, 1.0, slews);
    let flown = Flown::new(&orbit, &ephem, &law, 0.0, duration + 1.0).unwrap();
    let mut s = super::covariance::paper_setup(Vector3::zeros(), 0.5, true);
    s.duration_s = duration;
    s.update_interval_s = 2.0;
    s.gyro.scale_factor_sigma = 3e-4;
    s.gyro.misalignment_sigma_rad = 3e-4;
    s.channels[0].outages = vec![Interval::new(2990.0, 3100.0)];
    let grid = RateHistory::from_profile(&flown, s.gyro.sample_period_s, duration).unwrap();
    let merged = grid.merged_runs(grid.map_tolerance_rad_per_s());
    let changes = merged
        .rates_body()
        .windows(2)
        .filter(|p| p[0] != p[1])
        .count();
    assert!(
        changes * 20 < merged.rates_body().len(),
        "{changes} rate changes in {} pieces",
        merged.rates_body().len()
    );
    let mut a = s.clone();
    a.body_rate = BodyRate::Piecewise(grid.clone());
    let mut b = s;
    b.body_rate = BodyRate::Piecewise(grid.with_map_tolerance(0.0).unwrap());
    let (a, b) = (covariance::run(&a).unwrap(), covariance::run(&b).unwrap());
    assert_eq!(a.epochs.len(), b.epochs.len());
    let rel = |x: f64, y: f64| (x - y).abs() / x.abs().max(y.abs()).max(1e-300);
    let mut worst = 0.0f64;
    for (ea, eb) in a.epochs.iter().zip(&b.epochs) {
        for i in 0..6 {
            for (x, y) in [
                (ea.true_post[i], eb.true_post[i]),
                (ea.true_prior[i], eb.true_prior[i]),
                (ea.filter_post[i], eb.filter_post[i]),
                (ea.filter_prior[i], eb.filter_prior[i]),
            ] {
                worst = worst.max(rel(x.sqrt(), y.sqrt()));
            }
        }
    }
    // (The largest difference, 5e-7, is in the bias sigmas about x and z
    // in the first 100 s, whose convergence depends on the rotation.)
    assert!(worst < 1e-6, "worst relative difference {worst:e}");
    // The merged maps are not the grid's (the two are different
    // computations).
    assert!(worst > 0.0);
}

fn montecarlo_profile_rate() -> Vector3<f64> {
    super::montecarlo::paper_profile().body_rate_body(0.0)
}

struct AlongCase {
    setup: CovarianceSetup,
    stats: MonteCarloStats,
    cov: covariance::CovarianceResult,
    constant: covariance::CovarianceResult,
}

const RUNS: u64 = 200;

/// 200 runs along a slewing profile on the paper's orbit: the roll law
/// flown (Flown) on the circle under the seasonal Sun, with gyro scale
/// factor and misalignment in the truth and tracker outages over two of
/// the slews.
fn along_case() -> &'static AlongCase {
    static CASE: OnceLock<AlongCase> = OnceLock::new();
    CASE.get_or_init(|| {
        let orbit = super::montecarlo::paper_profile().orbit;
        let sun = SeasonalSun::new(0.3);
        let duration = 3000.0;
        let slews = vec![
            (300.0, 60.0, 0.0, 30f64.to_radians()),
            (1100.0, 60.0, 30f64.to_radians(), -30f64.to_radians()),
            (1900.0, 90.0, -30f64.to_radians(), 0.0),
        ];
        let law = RollLaw::new(5f64.to_radians(), 2.0 * PI / 700.0, slews);
        let flown = Flown::new(&orbit, &sun, &law, 0.0, duration).unwrap();
        let mut s = super::covariance::paper_setup(Vector3::zeros(), 0.5, false);
        s.duration_s = duration;
        s.peak_window_s = 1000.0;
        s.gyro.scale_factor_sigma = 3e-4;
        s.gyro.misalignment_sigma_rad = 3e-4;
        s.channels[0].outages = vec![Interval::new(1090.0, 1170.0), Interval::new(1895.0, 2000.0)];
        let constant = {
            let mut c = s.clone();
            c.body_rate = BodyRate::Constant(flown.body_rate_body(0.0));
            covariance::run(&c).unwrap()
        };
        s.body_rate = BodyRate::Piecewise(
            RateHistory::from_profile(&flown, s.gyro.sample_period_s, duration).unwrap(),
        );
        let stats = montecarlo::run(&s, &flown, RUNS, 20261218, None).unwrap();
        let cov = covariance::run(&s).unwrap();
        AlongCase {
            setup: s,
            stats,
            cov,
            constant,
        }
    })
}

#[test]
fn val_montecarlo_along_a_slewing_profile_matches_the_covariance() {
    // At the epochs ending each outage (the prior after a slew flown
    // blind, where scale factor and misalignment show) and at the end, the
    // MC mean square of each state (N = 200 zero-mean runs) over the
    // covariance's true-error variance along the same rate history lies in
    // the χ²(N)/N 99.9 % interval [0.703, 1.362] (36 checks, family-wise
    // false alarm ≤ 3.6 %, fixed seed). The covariance for the constant
    // initial rate (the slews ignored) is rejected.
    let c = along_case();
    let s = &c.stats;
    assert!(s.failures.is_empty(), "{:?}", s.failures);
    assert_eq!(s.clipped, 0);
    let z = 3.290_526_731_491_925_5;
    let n = RUNS as f64;
    let (lo, hi) = (
        chi_square_quantile(n, -z) / n,
        chi_square_quantile(n, z) / n,
    );
    let t_up = c.setup.update_interval_s;
    let mut rejected_constant = 0;
    for t in [1170.0, 2000.0, 3000.0] {
        let k = (t / t_up).round() as usize - 1;
        let ep = &s.epochs[k];
        assert_eq!(ep.count, RUNS);
        let cov = c
            .cov
            .epochs
            .iter()
            .find(|e| (e.t_s - t).abs() < 1e-6)
            .unwrap();
        let con = c
            .constant
            .epochs
            .iter()
            .find(|e| (e.t_s - t).abs() < 1e-6)
            .unwrap();
        let sq = |m: &adkit::montecarlo::stats::Moments, i: usize| {
            m.sum_sq[i].to_f64(adkit::montecarlo::stats::SQUARE_SCALE_LOG2) / n
        };
        for i in 0..6 {
            for (label, ms, var, var_c) in [
                ("post", sq(&ep.post, i), cov.true_post[i], con.true_post[i]),
                (
                    "prior",
                    sq(&ep.prior, i),
                    cov.true_prior[i],
                    con.true_prior[i],
                ),
            ] {
                let r = ms / var;
                assert!(
                    (lo..=hi).contains(&r),
                    "t={t} {label} state {i}: MC/covariance {r:.3} outside [{lo:.3}, {hi:.3}]"
                );
                if !(lo..=hi).contains(&(ms / var_c)) {
                    rejected_constant += 1;
                }
            }
        }
    }
    assert!(
        rejected_constant >= 2,
        "the constant-rate covariance was not rejected ({rejected_constant})"
    );
}

#[test]
fn montecarlo_refuses_a_history_that_is_not_the_profiles() {
    // The truth flies the history; the profile gives its start. A history
    // built from another profile departs from it and is refused, as is a
    // grid that is not a whole number of gyro periods.
    let slew = InertialSlew {
        t_a: 100.0,
        dur: 60.0,
        theta: 0.5,
    };
    let other = InertialSlew { theta: 0.4, ..slew };
    let mut s = super::covariance::paper_setup(Vector3::zeros(), 0.5, false);
    s.duration_s = 300.0;
    s.body_rate = BodyRate::Piecewise(RateHistory::from_profile(&slew, 0.25, 300.0).unwrap());
    assert!(montecarlo::run(&s, &slew, 2, 1, None).is_ok());
    let e = montecarlo::run(&s, &other, 2, 1, None).unwrap_err();
    assert!(e.to_string().contains("departs"), "{e}");
    s.body_rate = BodyRate::Piecewise(RateHistory::from_profile(&slew, 0.3, 300.0).unwrap());
    let e = montecarlo::run(&s, &slew, 2, 1, None).unwrap_err();
    assert!(e.to_string().contains("gyro periods"), "{e}");
}
