//! Gyro studies: `allan`, the Allan-deviation curve of the scenario's gyro
//! model with its datasheet points, checked against the truth gyro's
//! simulated overlapping Allan deviation.
//!
//! The truth gyro ([`GyroSim`]) outputs the average rate over each sample
//! period, and the average of consecutive period averages is the average
//! over the longer period. So the sampled series' Allan variance at every
//! cluster time `T = m·dt` (from `T = dt` up) is exactly the continuous
//! model's ([`AllanModel::avar`]): no aliasing or sampling correction
//! applies, and the check compares like with like. The same holds for the
//! block averages stored when the simulation is longer than
//! [`MAX_ALLAN_STORED_SAMPLES`].

use nalgebra::Vector3;

use crate::montecarlo::rng::run_rng;
use crate::montecarlo::truth::GyroSim;
use crate::scenario::Scenario;
use crate::scenario::{MAX_ALLAN_GYRO_SAMPLES, MAX_ALLAN_STORED_SAMPLES};
use crate::sensors::allan::{
    adev_interval, edf_overlapping, gauss_markov_peak, log_cluster_sizes, overlapping_adev,
    AllanCurvePoint, AllanDatasheet, AllanModel, AllanSimCheck, AllanSimPoint, AllanStudy,
    DatasheetPoint, PowerLaw, Z_95,
};
use crate::units::S_PER_HOUR;

/// Cluster times per decade of the curve and of the simulated check.
pub const POINTS_PER_DECADE: usize = 10;
/// The simulated check's largest cluster is this fraction of the record
/// (beyond it the estimate has fewer than about 3 degrees of freedom per axis).
pub const MAX_CLUSTER_FRACTION: usize = 5;
/// The random stream of the simulated check: `run_rng(montecarlo.seed,
/// ALLAN_STREAM)`, apart from every Monte Carlo run's.
pub const ALLAN_STREAM: u64 = u64::MAX;
/// The shortest simulation, in gyro samples.
pub const MIN_ALLAN_GYRO_SAMPLES: f64 = 100.0;

/// Options of [`allan`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllanOptions {
    /// Length of the simulated truth-gyro record, s.
    pub sim_duration_s: f64,
}

impl Default for AllanOptions {
    /// 48 h: cluster times up to 9.6 h, past the 3 h rate-random-walk point.
    fn default() -> Self {
        Self {
            sim_duration_s: 48.0 * S_PER_HOUR,
        }
    }
}

/// An option of [`allan`] out of its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("simulated duration {value_s} s: must be a number from {min_s} s ({MIN_ALLAN_GYRO_SAMPLES} gyro samples) to {max_s} s ({MAX_ALLAN_GYRO_SAMPLES:e} gyro samples at the {sample_period_s} s sample period)")]
pub struct AllanOptionError {
    /// The value given, s.
    pub value_s: f64,
    /// The smallest allowed, s.
    pub min_s: f64,
    /// The largest allowed, s.
    pub max_s: f64,
    /// The gyro's sample period, s.
    pub sample_period_s: f64,
}

/// The allowed simulated durations for the scenario's gyro, s: from
/// [`MIN_ALLAN_GYRO_SAMPLES`] to [`MAX_ALLAN_GYRO_SAMPLES`] samples.
pub fn sim_duration_range_s(sc: &Scenario) -> (f64, f64) {
    let dt = sc.covariance.gyro.sample_period_s;
    (MIN_ALLAN_GYRO_SAMPLES * dt, MAX_ALLAN_GYRO_SAMPLES * dt)
}

/// The Allan study of the scenario's gyro (`sc.covariance.gyro`): the
/// model curve at log-spaced multiples of the sample period with each
/// term's share, the datasheet points, and the truth gyro simulated at zero
/// rate for `opts.sim_duration_s` from the Monte Carlo seed, its three axes'
/// overlapping Allan variances pooled, with 95 % confidence intervals.
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// use adkit::study::gyro::{allan, AllanOptions};
/// let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap().scenario;
/// let st = allan(&sc, &AllanOptions { sim_duration_s: 3600.0 }).unwrap();
/// assert!(st.sim.within_count() > st.sim.points.len() / 2);
/// ```
pub fn allan(sc: &Scenario, opts: &AllanOptions) -> Result<AllanStudy, AllanOptionError> {
    let gyro = &sc.covariance.gyro;
    let dt = gyro.sample_period_s;
    let (min_s, max_s) = sim_duration_range_s(sc);
    let d = opts.sim_duration_s;
    if !(d.is_finite() && d >= min_s && d <= max_s) {
        return Err(AllanOptionError {
            value_s: d,
            min_s,
            max_s,
            sample_period_s: dt,
        });
    }
    let model = AllanModel::from_gyro(gyro);
    let sim = simulate(sc, &model, d);

    // The curve: every decade from dt to the longest of 30 h, 20 τ and the
    // simulated span, plus the simulated check's own cluster times.
    let sim_t_max = sim.points.last().map_or(dt, |p| p.cluster_time_s);
    let t_max = (30.0 * S_PER_HOUR)
        .max(20.0 * model.gm_correlation_time_s)
        .max(sim_t_max);
    let m_max = (t_max / dt).round().max(1.0) as usize;
    let mut sizes = log_cluster_sizes(m_max, POINTS_PER_DECADE);
    sizes.extend(sim.points.iter().map(|p| p.cluster_size * sim.block));
    sizes.sort_unstable();
    sizes.dedup();
    let curve = sizes
        .iter()
        .map(|&m| {
            let t = m as f64 * dt;
            let terms = model.terms(t);
            AllanCurvePoint {
                cluster_time_s: t,
                terms,
                adev_rad_per_s: terms.total().sqrt(),
            }
        })
        .collect::<Vec<_>>();
    let t_span_max = curve.last().map_or(dt, |p| p.cluster_time_s);

    let at = |t: f64, avar: f64| DatasheetPoint {
        cluster_time_s: t,
        adev_rad_per_s: avar.sqrt(),
    };
    let one_hour = S_PER_HOUR;
    let three_hours = 3.0 * S_PER_HOUR;
    let t0 = model.terms(one_hour);
    let t3 = model.terms(three_hours);
    let (floor_t, floor_adev) = model.floor(dt, t_span_max);
    let gauss_markov_peak = model.has_gauss_markov().then(|| {
        let (ratio, t_over_tau) = gauss_markov_peak();
        DatasheetPoint {
            cluster_time_s: t_over_tau * model.gm_correlation_time_s,
            adev_rad_per_s: ratio * model.gm_sigma_rad_per_s,
        }
    });
    let datasheet = AllanDatasheet {
        arw: (model.arw_rad_per_sqrt_s > 0.0).then(|| at(one_hour, t0.arw)),
        rrw: (model.rrw_rad_per_sqrt_s3 > 0.0).then(|| at(three_hours, t3.rrw)),
        floor: DatasheetPoint {
            cluster_time_s: floor_t,
            adev_rad_per_s: floor_adev,
        },
        gauss_markov_peak,
    };
    Ok(AllanStudy {
        model,
        sample_period_s: dt,
        curve,
        datasheet,
        sim,
    })
}

/// The truth gyro at zero rate for `duration_s`, stored (block-averaged if
/// needed), and its pooled overlapping Allan deviation against `model`.
fn simulate(sc: &Scenario, model: &AllanModel, duration_s: f64) -> AllanSimCheck {
    let gyro = &sc.covariance.gyro;
    let dt = gyro.sample_period_s;
    let seed = sc.montecarlo.seed;
    let n_gyro = (duration_s / dt).round() as usize;
    let block = n_gyro.div_ceil(MAX_ALLAN_STORED_SAMPLES).max(1);
    let n = n_gyro / block;
    let mut rng = run_rng(seed, ALLAN_STREAM);
    let mut sim = GyroSim::new(gyro, &Vector3::zeros(), &mut rng);
    let mut axes: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(n));
    let inv_block = 1.0 / block as f64;
    for _ in 0..n {
        let mut acc = Vector3::zeros();
        for _ in 0..block {
            acc += sim.sample(&mut rng);
        }
        for (k, axis) in axes.iter_mut().enumerate() {
            axis.push(acc[k] * inv_block);
        }
    }
    let period = dt * block as f64;
    let sizes = log_cluster_sizes(n / MAX_CLUSTER_FRACTION, POINTS_PER_DECADE);
    let per_axis: Vec<_> = axes
        .iter()
        .map(|a| overlapping_adev(a, period, &sizes))
        .collect();
    let points = (0..per_axis[0].len())
        .map(|i| {
            let e = per_axis[0][i];
            let t = e.cluster_time_s;
            let avar = per_axis.iter().map(|p| p[i].avar).sum::<f64>() / 3.0;
            let adev = avar.sqrt();
            let law = PowerLaw::from_log_slope(model.log_slope(t));
            let edf = 3.0 * edf_overlapping(law, n, e.cluster_size);
            let (lo, hi) = adev_interval(adev, edf, Z_95);
            AllanSimPoint {
                cluster_size: e.cluster_size,
                cluster_time_s: t,
                adev_rad_per_s: adev,
                lower_rad_per_s: lo,
                upper_rad_per_s: hi,
                edf,
                power_law: law,
                model_adev_rad_per_s: model.avar(t).sqrt(),
            }
        })
        .collect();
    AllanSimCheck {
        duration_s: n as f64 * period,
        gyro_samples: n * block,
        block,
        stored_period_s: period,
        seed,
        confidence: 0.95,
        points,
    }
}
