//! Monte Carlo with Earth horizon and fine sun sensors (no star tracker):
//! the truth of the covariance engine's two-axis channels
//! ([`crate::covariance::two_axis`]) flown with the two-axis MEKF
//! ([`crate::filter::Mekf`] with tracker and direction channels), into the same
//! [`MonteCarloStats`] as the tracker runs.
//!
//! # Truth
//!
//! The body and the gyro are the tracker path's ([`super`]): the attitude
//! stepped exactly per gyro period at the setup's body rate (constant, or
//! a [`RateHistory`] on the gyro grid), and [`GyroSim`] with every
//! truth-only gyro term. The attitude follows the nominal profile the
//! channels' [`crate::covariance::two_axis::LineOfSight`]s were computed under, so the true direction
//! in body axes at a sample is the line of sight `v(t)`, and the inertial
//! reference the filter is given is `R(q_true) v(t)` (what the ephemeris or
//! the orbit gives it).
//!
//! Channel k samples at `j·T_k` (a whole number of gyro periods, as the
//! covariance engine's `t0 + i·T_k` in each window) when the time is
//! outside its outages (a sun sensor's eclipses, from the same shadow
//! model as the covariance) and `v(t)` is inside its field of view (the
//! same test the engine makes). It reports
//!
//! ```text
//! z = tangent_angles(C_bsᵀ v(t)) + ρ(t) + ν,   ν ~ N(0, diag(σα², σβ²))
//! ```
//!
//! with ρ the channel's slow error if it has one: a first-order
//! Gauss-Markov process per angle ([`RadianceSim`]), one process per
//! [`crate::covariance::two_axis::RadianceError`] shared by every channel
//! that refers to it (the Earth sensors' radiance error), started
//! stationary and stepped exactly between the times it is read,
//! `ρ ← a ρ + σ √(1 − a²) w`, `a = e^{−Δt/τ}` (the covariance's
//! discretisation).
//!
//! # Random streams
//!
//! Run i uses [`super::rng::run_rng`]`(seed, i)` only. It draws the gyro's
//! constants (12, [`GyroSim::new`]), each slow error's stationary start
//! (2 each), the initial attitude error (3); then per gyro tick the gyro's
//! 6, and per channel sample, in channel order, its slow error's step (2,
//! when not yet read at this instant) and its noise (2). Statistics are
//! the tracker path's fixed-point sums, so results do not depend on the
//! thread count or the sharding.

use nalgebra::{UnitQuaternion, Vector2, Vector3};
use rand::Rng;
use rand_distr::StandardNormal;

use super::stats::{MonteCarloStats, MAX_RUNS};
use super::{
    draw_initial_estimate, draw_trackers, estimate_errors, fnv1a, fold_six_state,
    precomputed_steps, rng, tracker_samples, window_report, GyroSim, MonteCarloError, Motion,
    RunGrid, RunOutcome, SampleClock, SixStateEpoch,
};
use crate::attitude::AttitudeProfile;
use crate::covariance::two_axis::{RadianceError, TwoAxisSetup};
use crate::covariance::{BodyRate, RateHistory};
use crate::filter::{
    rotation_step, Mekf, MekfConfig, UpdateReport, MAX_CHANNELS,
    MAX_DIRECTION_CHANNELS as MAX_TWO_AXIS_CHANNELS,
};
use crate::interval::{self, Interval};
use crate::sensors::two_axis::tangent_angles;

/// A slow two-angle error, first-order Gauss-Markov per angle, read at
/// increasing times (module docs).
#[derive(Debug, Clone)]
pub struct RadianceSim {
    model: RadianceError,
    value: Vector2<f64>,
    t_s: f64,
}

impl RadianceSim {
    /// Draws the stationary start at `t_s` (2 numbers).
    pub fn new<R: Rng + ?Sized>(model: &RadianceError, t_s: f64, rng: &mut R) -> Self {
        let w = normal2(rng);
        Self {
            model: *model,
            value: Vector2::new(w.x * model.sigma_rad[0], w.y * model.sigma_rad[1]),
            t_s,
        }
    }

    /// The value at `t_s` (≥ the last time read): stepped exactly from
    /// the last time (2 numbers), or unchanged at the same instant.
    pub fn at<R: Rng + ?Sized>(&mut self, t_s: f64, rng: &mut R) -> Vector2<f64> {
        let dt = t_s - self.t_s;
        if dt > 0.0 {
            let a = (-dt / self.model.correlation_time_s).exp();
            let g = (1.0 - a * a).max(0.0).sqrt();
            let w = normal2(rng);
            for i in 0..2 {
                self.value[i] = a * self.value[i] + self.model.sigma_rad[i] * g * w[i];
            }
            self.t_s = t_s;
        }
        self.value
    }
}

fn normal2<R: Rng + ?Sized>(rng: &mut R) -> Vector2<f64> {
    Vector2::new(
        rng.sample::<f64, _>(StandardNormal),
        rng.sample::<f64, _>(StandardNormal),
    )
}

/// One update epoch of a two-axis run, as the observer sees it.
#[derive(Debug)]
pub struct TwoAxisEpoch<'a> {
    /// Epoch index (0 = first update).
    pub epoch: usize,
    /// Its time, s.
    pub t_s: f64,
    /// The update.
    pub report: &'a UpdateReport,
    /// The filter after the update.
    pub filter: &'a Mekf<6>,
    /// True attitude `q_eci_from_body`.
    pub truth_attitude: UnitQuaternion<f64>,
    /// True gyro bias, rad/s.
    pub truth_bias: Vector3<f64>,
}

impl TwoAxisEpoch<'_> {
    /// `[attitude error (rad); drift error (rad/s)]` before the update.
    pub fn prior_errors(&self) -> [f64; 6] {
        estimate_errors(
            &self.report.attitude_prior,
            &self.report.bias_prior,
            &self.truth_attitude,
            &self.truth_bias,
        )
    }
    /// The same after the update.
    pub fn post_errors(&self) -> [f64; 6] {
        estimate_errors(
            &self.filter.attitude(),
            &self.filter.bias(),
            &self.truth_attitude,
            &self.truth_bias,
        )
    }
    /// The epoch as the six-state statistics take it.
    pub(crate) fn six_state(&self) -> SixStateEpoch<'_> {
        SixStateEpoch {
            epoch: self.epoch,
            updated: self.report.updated(),
            prior: (self.prior_errors(), self.filter.prior_covariance()),
            post: (self.post_errors(), self.filter.covariance()),
        }
    }
}

/// Everything the runs of a two-axis setup share.
#[derive(Debug, Clone)]
pub struct TwoAxisPlan {
    setup: TwoAxisSetup,
    config: MekfConfig,
    q0: UnitQuaternion<f64>,
    truth_step: UnitQuaternion<f64>,
    omega: Vector3<f64>,
    history: Option<RateHistory>,
    /// Along a history, each gyro period's rate and truth step
    /// ([`super::precomputed_steps`]; empty: computed per tick).
    steps: Vec<(Vector3<f64>, UnitQuaternion<f64>)>,
    gyro_dt: f64,
    steps_per_window: u64,
    n_windows: usize,
    ratio: Vec<u64>,
    outages: Vec<Vec<Interval>>,
    /// The tracker channels' (`setup.base.channels`) periods per sample
    /// and outages.
    tracker_ratio: Vec<u64>,
    tracker_outages: Vec<Vec<Interval>>,
    fingerprint: String,
}

impl TwoAxisPlan {
    /// Checks the setup and prepares the runs from `q0_eci_from_body` at
    /// t = 0. The tracker channels of `setup.base` fly beside the two-axis
    /// ones. Refused: carried calibration states, more than
    /// [`MAX_CHANNELS`] trackers or [`MAX_TWO_AXIS_CHANNELS`] two-axis
    /// channels, sample periods and an update interval that are not whole
    /// numbers of gyro periods.
    pub fn new(
        setup: &TwoAxisSetup,
        q0_eci_from_body: UnitQuaternion<f64>,
    ) -> Result<Self, MonteCarloError> {
        let bad = |m: String| Err(MonteCarloError::Setup(m));
        let base = &setup.base;
        if !base.estimate.all_ignored() {
            return bad(
                "carried calibration states (filter.estimate) with Earth or sun sensors: \
                 the Monte Carlo's filter with Earth and sun sensors estimates the attitude \
                 and gyro bias only"
                    .into(),
            );
        }
        if base.channels.len() > MAX_CHANNELS {
            return bad(format!(
                "{} star trackers (at most {MAX_CHANNELS})",
                base.channels.len()
            ));
        }
        if setup.channels.len() > MAX_TWO_AXIS_CHANNELS {
            return bad(format!(
                "{} Earth and sun sensors (at most {MAX_TWO_AXIS_CHANNELS})",
                setup.channels.len()
            ));
        }
        let grid = RunGrid::of(base)?;
        let dt = grid.dt;
        let config = MekfConfig::from_two_axis_setup(setup);
        Mekf::<6>::with_state(&config, 0.0, q0_eci_from_body, Vector3::zeros())?;
        let mut ratio = Vec::new();
        for c in &setup.channels {
            ratio.push(grid.sample_ratio(&c.name, c.sample_period_s)?);
            if c.radiance.is_some_and(|i| i >= setup.radiance.len()) {
                return bad(format!("{}: no slow error {:?}", c.name, c.radiance));
            }
        }
        if let Some(r) = setup.radiance.iter().find(|r| {
            r.correlation_time_s.is_nan()
                || r.correlation_time_s <= 0.0
                || r.sigma_rad.iter().any(|s| s.is_nan() || *s < 0.0)
        }) {
            return bad(format!("slow error {r:?}"));
        }
        let (tracker_ratio, tracker_outages) = grid.tracker_schedule(base)?;
        let RunGrid {
            steps_per_window,
            n_windows,
            omega,
            history,
            ..
        } = grid;
        let steps = precomputed_steps(history.as_ref(), 0, n_windows as u64 * steps_per_window, dt);
        let outages = setup
            .channels
            .iter()
            .map(|c| interval::union(c.outages.clone()))
            .collect();
        let fingerprint = format!(
            "{:016x}",
            fnv1a(&format!(
                "adkit-mc-two-axis-v1|{setup:?}|{q0_eci_from_body:?}"
            ))
        );
        Ok(Self {
            setup: setup.clone(),
            config,
            q0: q0_eci_from_body,
            truth_step: rotation_step(&omega, dt),
            omega,
            history,
            steps,
            gyro_dt: dt,
            steps_per_window,
            n_windows,
            ratio,
            outages,
            tracker_ratio,
            tracker_outages,
            fingerprint,
        })
    }

    /// Update epochs per run.
    pub fn n_epochs(&self) -> usize {
        self.n_windows
    }
    /// Gyro steps per run.
    pub fn gyro_steps(&self) -> u64 {
        self.n_windows as u64 * self.steps_per_window
    }
    /// The setup's fingerprint (FNV-1a of its `Debug` text and `q0`).
    pub fn fingerprint(&self) -> &str {
        &self.fingerprint
    }
    /// The filter's configuration.
    pub fn filter_config(&self) -> &MekfConfig {
        &self.config
    }

    /// Simulates run `run_index`, calling `observer` at every update epoch.
    pub fn simulate(
        &self,
        seed: u64,
        run_index: u64,
        observer: &mut dyn FnMut(&TwoAxisEpoch<'_>),
    ) -> RunOutcome {
        let mut rng = rng::run_rng(seed, run_index);
        let s = &self.setup;
        let mut gyro = GyroSim::new(&s.base.gyro, &self.omega, &mut rng);
        let mut trackers = draw_trackers(&s.base, &mut rng);
        let mut slow: Vec<RadianceSim> = s
            .radiance
            .iter()
            .map(|r| RadianceSim::new(r, 0.0, &mut rng))
            .collect();
        let q_hat0 = draw_initial_estimate(&s.base, &self.q0, &mut rng);
        let mut filter = match Mekf::<6>::with_state(&self.config, 0.0, q_hat0, Vector3::zeros()) {
            Ok(f) => f,
            Err(error) => return RunOutcome::Failed { t_s: 0.0, error },
        };
        let nt = self.tracker_ratio.len();
        let mut tracker_clock = SampleClock::<MAX_CHANNELS>::new(&self.tracker_ratio, 0);
        let mut clock = SampleClock::<MAX_TWO_AXIS_CHANNELS>::new(&self.ratio, 0);
        let motion = Motion {
            truth_step: &self.truth_step,
            history: self.history.as_ref(),
            steps: &self.steps,
            dt: self.gyro_dt,
        };
        let mut q_true = self.q0;
        let mut g: u64 = 0;
        for w in 0..self.n_windows {
            for _ in 0..self.steps_per_window {
                g += 1;
                let t = g as f64 * self.gyro_dt;
                let wm = motion.tick(&mut q_true, g, 0, &mut gyro, &mut rng);
                if let Err(error) = filter.feed_gyro(t, &wm) {
                    return RunOutcome::Failed { t_s: t, error };
                }
                if let Err(error) = tracker_samples(
                    &mut tracker_clock,
                    &mut trackers[..nt],
                    &self.tracker_ratio,
                    &self.tracker_outages,
                    t,
                    &q_true,
                    &mut rng,
                    |k, qm| filter.feed_tracker(t, k, qm).map(|_| ()),
                ) {
                    return RunOutcome::Failed { t_s: t, error };
                }
                for (k, ch) in s.channels.iter().enumerate() {
                    if !clock.due(k, self.ratio[k], &self.outages[k], t) {
                        continue;
                    }
                    let v_body = ch.line_of_sight.at(t);
                    let v_sensor = ch.sensor.to_sensor(&v_body);
                    if !ch.sensor.fov.contains(&v_sensor) {
                        continue;
                    }
                    let [al, be] = tangent_angles(&v_sensor);
                    let mut z = Vector2::new(al, be);
                    if let Some(i) = ch.radiance {
                        z += slow[i].at(t, &mut rng);
                    }
                    let n = normal2(&mut rng);
                    z += Vector2::new(n.x * ch.noise_sigma_rad[0], n.y * ch.noise_sigma_rad[1]);
                    let ref_eci = q_true * v_body;
                    if let Err(error) = filter.feed_direction(t, nt + k, &z, &ref_eci) {
                        return RunOutcome::Failed { t_s: t, error };
                    }
                }
            }
            let t = g as f64 * self.gyro_dt;
            let report = match window_report(filter.advance(t), t) {
                Ok(r) => r,
                Err(failed) => return failed,
            };
            observer(&TwoAxisEpoch {
                epoch: w,
                t_s: t,
                report: &report,
                filter: &filter,
                truth_attitude: q_true,
                truth_bias: gyro.bias(),
            });
        }
        RunOutcome::Completed
    }
}

/// [`run_shard`] of every run.
pub fn run(
    setup: &TwoAxisSetup,
    profile: &dyn AttitudeProfile,
    runs: u64,
    seed: u64,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<MonteCarloStats, MonteCarloError> {
    run_shard(setup, profile, runs, seed, 0, 1, progress)
}

/// Runs `runs` of a two-axis setup from the profile's attitude at t = 0
/// (shard `k` of `n`: runs i ≡ k mod n) in parallel, into the tracker
/// path's statistics (errors and NEES before and after each update).
#[allow(clippy::too_many_arguments)]
pub fn run_shard(
    setup: &TwoAxisSetup,
    profile: &dyn AttitudeProfile,
    runs: u64,
    seed: u64,
    shard_k: u64,
    shard_n: u64,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<MonteCarloStats, MonteCarloError> {
    if let BodyRate::Constant(w_setup) = setup.base.body_rate {
        let dw = (profile.body_rate_body(0.0) - w_setup).norm();
        if dw.is_nan() || dw > 1e-9 * w_setup.norm() + 1e-15 {
            return Err(MonteCarloError::Setup(format!(
                "profile body rate differs from setup.body_rate_body {w_setup:?}"
            )));
        }
    }
    let plan = TwoAxisPlan::new(setup, profile.q_eci_from_body(0.0))?;
    run_plan_shard(&plan, runs, seed, shard_k, shard_n, progress)
}

/// Runs shard `k` of `n` of a prepared plan.
pub fn run_plan_shard(
    plan: &TwoAxisPlan,
    runs: u64,
    seed: u64,
    shard_k: u64,
    shard_n: u64,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<MonteCarloStats, MonteCarloError> {
    if shard_n == 0 || shard_k >= shard_n {
        return Err(MonteCarloError::Setup(format!(
            "shard {shard_k} of {shard_n}"
        )));
    }
    if runs > MAX_RUNS {
        return Err(MonteCarloError::Setup(format!(
            "{runs} runs (at most {MAX_RUNS})"
        )));
    }
    let empty = || {
        MonteCarloStats::empty(
            plan.fingerprint.clone(),
            seed,
            plan.setup.base.update_interval_s,
            plan.n_epochs(),
            runs,
            (shard_k, shard_n),
        )
    };
    Ok(fold_six_state(
        runs,
        shard_k,
        shard_n,
        progress,
        empty,
        |i, record| plan.simulate(seed, i, &mut |e| record(e.six_state())),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::montecarlo::stats;

    #[test]
    fn radiance_is_stationary_with_the_exponential_autocorrelation() {
        // 4000 independent processes (σ = [2, 3], τ = 100 s) read at 0, 30
        // and 30 s again (no step) then 230 s: the sample variance of each
        // angle is σ² and the lag-30 s and lag-230 s correlations are
        // e^{−0.3} and e^{−2.3}. Bounds: variance within the χ²(4000)
        // 99.9 % interval (±7.5 %), correlations within 4.5/√n of the value.
        let model = RadianceError {
            sigma_rad: [2.0, 3.0],
            correlation_time_s: 100.0,
        };
        let n = 4000;
        let mut rng = rng::run_rng(3, 0);
        let mut x0 = Vec::new();
        let mut x1 = Vec::new();
        let mut x2 = Vec::new();
        for _ in 0..n {
            let mut r = RadianceSim::new(&model, 0.0, &mut rng);
            x0.push(r.at(0.0, &mut rng));
            let a = r.at(30.0, &mut rng);
            assert_eq!(r.at(30.0, &mut rng), a, "same instant, same value");
            x1.push(a);
            x2.push(r.at(230.0, &mut rng));
        }
        let nf = n as f64;
        for i in 0..2 {
            let s2 = model.sigma_rad[i].powi(2);
            for x in [&x0, &x1, &x2] {
                let v = x.iter().map(|v| v[i] * v[i]).sum::<f64>() / nf / s2;
                let (lo, hi) = (
                    stats::chi_square_quantile(nf, -3.29) / nf,
                    stats::chi_square_quantile(nf, 3.29) / nf,
                );
                assert!((lo..hi).contains(&v), "angle {i}: variance ratio {v}");
            }
            for (x, lag) in [(&x1, 30.0), (&x2, 230.0)] {
                let c = x0
                    .iter()
                    .zip(x.iter())
                    .map(|(a, b)| a[i] * b[i])
                    .sum::<f64>()
                    / nf
                    / s2;
                let want = (-lag / model.correlation_time_s).exp();
                assert!(
                    (c - want).abs() < 4.5 / nf.sqrt(),
                    "angle {i} lag {lag}: {c} vs {want}"
                );
            }
        }
    }
}
