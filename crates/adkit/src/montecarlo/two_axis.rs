//! Monte Carlo with Earth horizon and fine sun sensors, with or without
//! star trackers: the truth of the covariance engine's two-axis channels
//! ([`crate::covariance::two_axis`]), flown by the tracker path's one run
//! loop ([`super::RunPlan`], [`super::RunPlan::with_directions`]) with the
//! MEKF's direction channels ([`crate::filter::Mekf`]), into the same
//! [`MonteCarloStats`] as the tracker runs. This module holds the
//! direction channels' part of the truth ([`DirectionPlan`]).
//!
//! # Truth
//!
//! The body and the gyro are the tracker path's ([`super`]): the attitude
//! stepped exactly per gyro period at the setup's body rate (constant, or
//! a [`crate::covariance::RateHistory`] on the gyro grid), and [`super::GyroSim`] with every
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
//! constants (12, [`super::GyroSim::new`]), the trackers' constants, each slow
//! error's stationary start (2 each), the initial attitude error (3); then
//! per gyro tick the gyro's 6, the due trackers' draws, and per direction
//! sample, in channel order, its slow error's step (2, when not yet read
//! at this instant) and its noise (2). Statistics are
//! the tracker path's fixed-point sums, so results do not depend on the
//! thread count or the sharding.

use nalgebra::{UnitQuaternion, Vector2, Vector3};
use rand::Rng;
use rand_distr::StandardNormal;

use super::stats::MonteCarloStats;
use super::{MonteCarloError, RunGrid, RunPlan, SampleClock};
use crate::attitude::AttitudeProfile;
use crate::covariance::two_axis::{RadianceError, TwoAxisChannel, TwoAxisSetup};
use crate::covariance::BodyRate;
use crate::filter::{FilterError, MAX_CHANNELS, MAX_DIRECTION_CHANNELS};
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

/// The direction channels' part of a plan: their truth (lines of sight,
/// sensors, noise, slow errors) and sample schedules.
#[derive(Debug, Clone)]
pub(crate) struct DirectionPlan {
    channels: Vec<TwoAxisChannel>,
    radiance: Vec<RadianceError>,
    ratio: Vec<u64>,
    outages: Vec<Vec<Interval>>,
}

/// One run's direction truth: the slow errors and the sample clock.
pub(crate) struct DirectionRun {
    slow: Vec<RadianceSim>,
    clock: SampleClock<MAX_DIRECTION_CHANNELS>,
}

impl DirectionPlan {
    /// Checks `setup`'s direction channels (refusing carried calibration
    /// states, more than [`MAX_CHANNELS`] trackers or
    /// [`MAX_DIRECTION_CHANNELS`] direction channels, sample periods that
    /// are not whole numbers of gyro periods, bad slow errors).
    pub(crate) fn new(setup: &TwoAxisSetup) -> Result<Self, MonteCarloError> {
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
        if setup.channels.len() > MAX_DIRECTION_CHANNELS {
            return bad(format!(
                "{} Earth and sun sensors (at most {MAX_DIRECTION_CHANNELS})",
                setup.channels.len()
            ));
        }
        let grid = RunGrid::of(base)?;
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
        let outages = setup
            .channels
            .iter()
            .map(|c| interval::union(c.outages.clone()))
            .collect();
        Ok(Self {
            channels: setup.channels.clone(),
            radiance: setup.radiance.clone(),
            ratio,
            outages,
        })
    }

    /// A run's start: each slow error's stationary start (2 numbers each).
    pub(crate) fn start<R: Rng + ?Sized>(&self, rng: &mut R) -> DirectionRun {
        DirectionRun {
            slow: self
                .radiance
                .iter()
                .map(|r| RadianceSim::new(r, 0.0, rng))
                .collect(),
            clock: SampleClock::new(&self.ratio, 0),
        }
    }

    /// The direction samples of one gyro tick at `t_s`, in channel order:
    /// each due channel whose line of sight is in its field of view
    /// measures it (module docs) and gives `feed(k, angles, ref_eci)`.
    #[inline]
    pub(crate) fn tick<R: Rng + ?Sized>(
        &self,
        run: &mut DirectionRun,
        t_s: f64,
        q_true: &UnitQuaternion<f64>,
        rng: &mut R,
        mut feed: impl FnMut(usize, &Vector2<f64>, &Vector3<f64>) -> Result<(), FilterError>,
    ) -> Result<(), FilterError> {
        for (k, ch) in self.channels.iter().enumerate() {
            if !run.clock.due(k, self.ratio[k], &self.outages[k], t_s) {
                continue;
            }
            let v_body = ch.line_of_sight.at(t_s);
            let v_sensor = ch.sensor.to_sensor(&v_body);
            if !ch.sensor.fov.contains(&v_sensor) {
                continue;
            }
            let [al, be] = tangent_angles(&v_sensor);
            let mut z = Vector2::new(al, be);
            if let Some(i) = ch.radiance {
                z += run.slow[i].at(t_s, rng);
            }
            let n = normal2(rng);
            z += Vector2::new(n.x * ch.noise_sigma_rad[0], n.y * ch.noise_sigma_rad[1]);
            feed(k, &z, &(q_true * v_body))?;
        }
        Ok(())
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
    let plan = RunPlan::with_directions(setup, profile.q_eci_from_body(0.0))?;
    super::run_plan_shard(&plan, runs, seed, shard_k, shard_n, progress)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::montecarlo::{rng, stats};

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
