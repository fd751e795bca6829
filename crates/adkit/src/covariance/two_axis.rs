//! Two-row measurement channels whose sensitivity varies with time: Earth
//! horizon sensors (roll and pitch) and fine sun sensors (the Sun's two
//! tangent angles), the KOMPSAT baseline of the paper's Table 3, in the
//! same covariance engine as the trackers.
//!
//! A [`TwoAxisChannel`] is a [`TwoAxisSensor`] looking at a direction given
//! in body axes along the run ([`LineOfSight`]: fixed, as the nadir in an
//! LVLH hold, or sampled, as the Sun turning in the body once per orbit).
//! A sample at `tᵢ` gives the residual of its two angles
//!
//! ```text
//! rᵢ = H(tᵢ) φ(tᵢ) + ρ(tᵢ) + νᵢ,   H(t) = J C [v_body(t)×]   (sensors::two_axis)
//! ```
//!
//! with ν white (per angle σ) and ρ the channel's slowly varying error, a
//! first-order Gauss-Markov process per angle (truth only, the Earth
//! sensors' radiance error: [`RadianceError`], one block that several
//! channels may share). A sample is valid when the direction is inside the
//! field of view (checked here at every sample time) and outside the
//! channel's outages (the study puts the eclipses of a sun sensor there).
//!
//! The window is the tracker path's: the residual sums of the active
//! channels join the state, and the map of `[x, s]` is built by stepping
//! the window event by event. Because `H` changes from sample to sample,
//! windows do not repeat, so every window's map is built when it is met
//! and dropped after it (no cache); the tracker-only path
//! ([`super::run`]) and its cache are untouched. Tracker channels of the
//! same setup enter as there (three rows, their bias and field-of-view
//! blocks), so a mixed design is possible. The error budget adds three
//! sources: [`Source::EarthSensorNoise`], [`Source::SunSensorNoise`] and
//! [`Source::EarthRadiance`] (its stationary start and its process noise).
//!
//! The trackers' harmonics enter as on the tracker path: the error's
//! mean follows the truth's window map, driven by each tracker sample's
//! harmonic ([`super::MeanError`]); the two-axis channels' rows have no
//! deterministic input.

use nalgebra::{DMatrix, Vector3};

use super::{
    diag6, filter_initial_covariance, initial_block, models, symmetrize, truth_diag6,
    CovarianceError, CovarianceResult, CovarianceSetup, EpochVariances, LinearModel, OutageIndex,
    PartialWindowPolicy, Source, StateVariance,
};
use crate::interval::Interval;
use crate::sensors::two_axis::TwoAxisSensor;

/// Spacing at which the study samples the Sun's direction in body axes, s:
/// in an LVLH hold the Sun turns by n·Δt ≈ 2 mrad between samples, and the
/// linear interpolation's direction error is (nΔt)²/8 ≈ 6·10⁻⁷ rad, far
/// below any sun sensor's noise.
pub const SUN_SAMPLE_STEP_S: f64 = 2.0;

/// The direction a two-axis sensor looks at, in body axes, along the run.
#[derive(Debug, Clone, PartialEq)]
pub enum LineOfSight {
    /// The same unit direction at every time (the nadir in an LVLH hold).
    Fixed(Vector3<f64>),
    /// Unit directions at `t0_s + k step_s`, linearly interpolated and
    /// renormalised in between (clamped at the ends).
    Sampled {
        /// Time of the first sample, s.
        t0_s: f64,
        /// Spacing, s.
        step_s: f64,
        /// The directions, body axes.
        dirs_body: Vec<Vector3<f64>>,
    },
}

impl LineOfSight {
    /// The unit direction at `t_s`, body axes.
    pub fn at(&self, t_s: f64) -> Vector3<f64> {
        match self {
            LineOfSight::Fixed(v) => v.normalize(),
            LineOfSight::Sampled {
                t0_s,
                step_s,
                dirs_body,
            } => {
                let n = dirs_body.len();
                if n == 1 {
                    return dirs_body[0].normalize();
                }
                let x = ((t_s - t0_s) / step_s).clamp(0.0, (n - 1) as f64);
                let k = (x.floor() as usize).min(n - 2);
                let f = x - k as f64;
                (dirs_body[k] * (1.0 - f) + dirs_body[k + 1] * f).normalize()
            }
        }
    }
}

/// What a two-axis channel is (its budget source).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TwoAxisKind {
    /// An Earth horizon sensor looking at the nadir.
    EarthSensor,
    /// A fine sun sensor looking at the Sun.
    SunSensor,
}

/// The slowly varying error of a two-axis channel (truth only): a
/// first-order Gauss-Markov process per angle, `ρ̇ = −ρ/τ + w`, stationary
/// 1σ per angle, started stationary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadianceError {
    /// Stationary 1σ of the two angles `[α, β]`, rad.
    pub sigma_rad: [f64; 2],
    /// Correlation time, s (> 0).
    pub correlation_time_s: f64,
}

/// One two-axis measurement channel.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoAxisChannel {
    /// Name.
    pub name: String,
    /// Earth or sun sensor.
    pub kind: TwoAxisKind,
    /// Mounting and field of view.
    pub sensor: TwoAxisSensor,
    /// The direction it looks at, body axes, along the run.
    pub line_of_sight: LineOfSight,
    /// White noise 1σ of the two angles `[α, β]`, rad.
    pub noise_sigma_rad: [f64; 2],
    /// Sample period, s (a whole fraction of the update interval).
    pub sample_period_s: f64,
    /// Times without output, `[start, end)` (eclipses for a sun sensor).
    pub outages: Vec<Interval>,
    /// Index of its slow error in [`TwoAxisSetup::radiance`], if any.
    pub radiance: Option<usize>,
}

impl TwoAxisChannel {
    /// The residual's sensitivity to the body attitude error at `t_s`
    /// (2×3), and whether the direction is in the field of view then.
    pub fn row_at(&self, t_s: f64) -> (nalgebra::Matrix2x3<f64>, bool) {
        let v = self.line_of_sight.at(t_s);
        let visible = self.sensor.fov.contains(&self.sensor.to_sensor(&v));
        (self.sensor.sensitivity(&v), visible)
    }
}

/// A covariance case with two-axis channels besides (or instead of) the
/// trackers of `base`.
#[derive(Debug, Clone, PartialEq)]
pub struct TwoAxisSetup {
    /// The gyro, trackers (may be none), timing and run length.
    pub base: CovarianceSetup,
    /// The two-axis channels.
    pub channels: Vec<TwoAxisChannel>,
    /// The slow errors the channels refer to.
    pub radiance: Vec<RadianceError>,
}

/// The truth model's extra columns: one 2-state block per slow error,
/// after every tracker-path state.
struct Extra {
    radiance_cols: Vec<usize>,
}

/// The map of one window, split by noise source.
struct Map {
    /// Tracker channels with samples, in the order of their 3-row blocks
    /// (the residual rows' first ones).
    active_trackers: Vec<usize>,
    b: DMatrix<f64>,
    q_total: DMatrix<f64>,
    q: Vec<(Source, DMatrix<f64>)>,
    m: usize,
}

/// The noise sources a window map carries, in this order.
const SOURCES: [Source; 8] = [
    Source::AngleRandomWalk,
    Source::RateRandomWalk,
    Source::TrackerNoise,
    Source::BiasInstability,
    Source::TrackerFovError,
    Source::EarthSensorNoise,
    Source::SunSensorNoise,
    Source::EarthRadiance,
];

/// Samples of one window: tracker channels' times, then two-axis ones.
struct WindowSamples {
    tracker: Vec<Vec<f64>>,
    two_axis: Vec<Vec<f64>>,
}

fn samples_of(
    t0: f64,
    t_up: f64,
    per: f64,
    valid: impl Fn(f64) -> bool,
    policy: PartialWindowPolicy,
    out: &mut Vec<f64>,
) {
    out.clear();
    let n_s = (t_up / per).round() as usize;
    let mut all = true;
    for i in 1..=n_s {
        let ts = t0 + i as f64 * per;
        if valid(ts) {
            out.push(ts);
        } else {
            all = false;
        }
    }
    if !all && policy == PartialWindowPolicy::Skip {
        out.clear();
    }
}

fn has(samples: &[f64], t: f64) -> bool {
    samples.iter().any(|&ts| (ts - t).abs() < 1e-9)
}

#[allow(clippy::too_many_arguments)]
fn build(
    model: &LinearModel,
    extra: Option<&Extra>,
    setup: &TwoAxisSetup,
    ws: &WindowSamples,
    t_start: f64,
    window: f64,
) -> Map {
    let base = &setup.base;
    let nx = model.nx;
    let act_t: Vec<usize> = (0..ws.tracker.len())
        .filter(|&c| !ws.tracker[c].is_empty())
        .collect();
    let act_a: Vec<usize> = (0..ws.two_axis.len())
        .filter(|&c| !ws.two_axis[c].is_empty())
        .collect();
    let m = 3 * act_t.len() + 2 * act_a.len();
    let n = nx + m;
    let events = super::event_times(
        model,
        ws.tracker.iter().chain(&ws.two_axis).flatten().copied(),
        t_start,
        window,
    );
    let mut a = DMatrix::<f64>::identity(n, n);
    let mut q: Vec<DMatrix<f64>> = vec![DMatrix::zeros(n, n); SOURCES.len()];
    let tracker_rows: Vec<DMatrix<f64>> = act_t
        .iter()
        .map(|&c| model.m_row(c, &base.channels[c]))
        .collect();
    let mut t = t_start;
    for &te in &events {
        let dt = te - t;
        if dt > 1e-12 {
            let omega = model.rate.over(t, te);
            let mut pa = DMatrix::identity(n, n);
            let mut phi = model.phi(&omega, dt);
            let mut q_rad = DMatrix::<f64>::zeros(nx, nx);
            if let Some(ex) = extra {
                for (r, &col) in setup.radiance.iter().zip(&ex.radiance_cols) {
                    let decay = (-dt / r.correlation_time_s).exp();
                    for i in 0..2 {
                        phi[(col + i, col + i)] = decay;
                        q_rad[(col + i, col + i)] = r.sigma_rad[i].powi(2) * (1.0 - decay * decay);
                    }
                }
            }
            pa.view_mut((0, 0), (nx, nx)).copy_from(&phi);
            a = &pa * &a;
            let own: [Option<DMatrix<f64>>; 8] = [
                Some(model.qd(&omega, dt, model.arw, 0.0)),
                Some(model.qd(&omega, dt, 0.0, model.rrw)),
                None,
                model.qd_gm(&omega, dt),
                model.has_fov().then(|| model.q_fov(dt)),
                None,
                None,
                extra.map(|_| q_rad),
            ];
            for (qk, add) in q.iter_mut().zip(own) {
                let mut full = &pa * &*qk * pa.transpose();
                if let Some(add) = add {
                    let mut v = full.view_mut((0, 0), (nx, nx));
                    v += add;
                }
                *qk = full;
            }
            t = te;
        }
        // Residual rows of the channels sampled now.
        let mut row = nx;
        let mut apply = |rows: DMatrix<f64>, row: usize, noise: DMatrix<f64>, src: usize| {
            let k = rows.nrows();
            let mut sa = DMatrix::identity(n, n);
            sa.view_mut((row, 0), (k, nx)).copy_from(&rows);
            a = &sa * &a;
            for qk in q.iter_mut() {
                *qk = &sa * &*qk * sa.transpose();
            }
            let mut v = q[src].view_mut((row, row), (k, k));
            v += noise;
        };
        for (ai, &c) in act_t.iter().enumerate() {
            if has(&ws.tracker[c], te) {
                let ch = &base.channels[c];
                let r = ch.dcm_body_from_sensor
                    * ch.noise.noise_covariance_tracker()
                    * ch.dcm_body_from_sensor.transpose();
                let r = DMatrix::from_fn(3, 3, |i, j| r[(i, j)]);
                apply(tracker_rows[ai].clone(), nx + 3 * ai, r, 2);
            }
        }
        row += 3 * act_t.len();
        for (ai, &c) in act_a.iter().enumerate() {
            if has(&ws.two_axis[c], te) {
                let ch = &setup.channels[c];
                let (h, _) = ch.row_at(te);
                let mut rows = DMatrix::<f64>::zeros(2, nx);
                rows.view_mut((0, 0), (2, 3)).copy_from(&h);
                if let (Some(ex), Some(ri)) = (extra, ch.radiance) {
                    let col = ex.radiance_cols[ri];
                    rows[(0, col)] = 1.0;
                    rows[(1, col + 1)] = 1.0;
                }
                let r = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
                    2,
                    ch.noise_sigma_rad.iter().map(|s| s * s),
                ));
                let src = match ch.kind {
                    TwoAxisKind::EarthSensor => 5,
                    TwoAxisKind::SunSensor => 6,
                };
                apply(rows, row + 2 * ai, r, src);
            }
        }
    }
    let b = a.columns(0, nx).into_owned();
    let mut q_total = DMatrix::zeros(n, n);
    for qk in &q {
        q_total += qk;
    }
    Map {
        active_trackers: act_t,
        b,
        q_total,
        q: SOURCES.into_iter().zip(q).collect(),
        m,
    }
}

/// Whether a budget source has anything in this setup.
fn present(setup: &TwoAxisSetup, src: Source) -> bool {
    let base = &setup.base;
    let g = &base.gyro;
    let trackers = !base.channels.is_empty();
    let kind = |k| setup.channels.iter().any(|c| c.kind == k);
    match src {
        Source::EarthSensorNoise => kind(TwoAxisKind::EarthSensor),
        Source::SunSensorNoise => kind(TwoAxisKind::SunSensor),
        Source::EarthRadiance => setup.channels.iter().any(|c| c.radiance.is_some()),
        Source::TrackerNoise
        | Source::TrackerBias
        | Source::TrackerMisalignment
        | Source::TrackerFovError
            if !trackers =>
        {
            false
        }
        Source::InitialAttitude => base.initial_attitude_sigma_rad > 0.0,
        Source::InitialBias => g.initial_bias_sigma_rad_per_s > 0.0,
        _ => super::source_present(base, src),
    }
}

/// All budget sources of a two-axis run, in report order.
pub const BUDGET_ORDER: [Source; 14] = [
    Source::EarthSensorNoise,
    Source::EarthRadiance,
    Source::SunSensorNoise,
    Source::TrackerNoise,
    Source::TrackerBias,
    Source::AngleRandomWalk,
    Source::RateRandomWalk,
    Source::InitialAttitude,
    Source::InitialBias,
    Source::ScaleFactor,
    Source::Misalignment,
    Source::TrackerMisalignment,
    Source::TrackerFovError,
    Source::BiasInstability,
];

/// One truth pass: its joint covariance and which noise it takes.
struct Pass {
    z: DMatrix<f64>,
    /// `None`: every noise source; `Some(None)`: none; `Some(Some(s))`: only `s`.
    noise: Option<Option<Source>>,
    gm: Option<usize>,
}

impl Pass {
    fn step(&mut self, map: &Map, gain: Option<&DMatrix<f64>>) -> StateVariance {
        let nx = self.z.nrows();
        let mut y = &map.b * &self.z * map.b.transpose();
        match self.noise {
            None => y += &map.q_total,
            Some(Some(s)) => {
                if let Some((_, q)) = map.q.iter().find(|(k, _)| *k == s) {
                    y += q;
                }
            }
            Some(None) => {}
        }
        let prior = truth_diag6(&y, self.gm);
        let mut z = y.view((0, 0), (nx, nx)).into_owned();
        if let Some(k) = gain {
            // e⁺ = e − K̃ s, K̃ = [K; 0].
            let m = map.m;
            let ysx = y.view((nx, 0), (m, nx));
            let yss = y.view((nx, nx), (m, m));
            let kys = k * ysx; // 6 × nx
            let c = k * yss * k.transpose();
            for j in 0..nx {
                for i in 0..6 {
                    z[(i, j)] -= kys[(i, j)];
                    z[(j, i)] -= kys[(i, j)];
                }
            }
            let mut v = z.view_mut((0, 0), (6, 6));
            v += c;
        }
        symmetrize(&mut z);
        self.z = z;
        prior
    }
}

/// Runs one covariance case with two-axis channels: the filter's covariance
/// and gains window by window, the truth (total and each budget source)
/// along them. The result is laid out as [`super::run`]'s.
pub fn run(setup: &TwoAxisSetup) -> Result<CovarianceResult, CovarianceError> {
    let base = &setup.base;
    let t_up = base.update_interval_s;
    if t_up.is_nan() || t_up <= 0.0 || base.duration_s < t_up {
        return Err(CovarianceError::Setup(format!(
            "run of {} s is shorter than one update interval ({} s)",
            base.duration_s, t_up
        )));
    }
    for ch in &setup.channels {
        let per = ch.sample_period_s;
        let ratio = t_up / per;
        if per.is_nan() || per <= 0.0 || (ratio - ratio.round()).abs() > 1e-9 || ratio < 0.5 {
            return Err(CovarianceError::Setup(format!(
                "{}: sample period {} s does not divide the update interval {} s",
                ch.name, per, t_up
            )));
        }
        if let Some(r) = ch.radiance {
            if r >= setup.radiance.len() {
                return Err(CovarianceError::Setup(format!(
                    "{}: no slow error {}",
                    ch.name, r
                )));
            }
        }
    }
    if let Some(r) = setup
        .radiance
        .iter()
        .find(|r| r.correlation_time_s.is_nan() || r.correlation_time_s <= 0.0)
    {
        return Err(CovarianceError::Setup(format!(
            "slow error correlation time {} s is not > 0",
            r.correlation_time_s
        )));
    }
    let n_windows = (base.duration_s / t_up + 1e-9).floor() as usize;
    let (filter, mut truth) = models(base);
    let extra = Extra {
        radiance_cols: setup
            .radiance
            .iter()
            .map(|_| {
                truth.nx += 2;
                truth.nx - 2
            })
            .collect(),
    };
    // Initial truth covariances per source.
    let init_of = |src: Source| -> DMatrix<f64> {
        if src == Source::EarthRadiance {
            let mut z = DMatrix::zeros(truth.nx, truth.nx);
            for (r, &col) in setup.radiance.iter().zip(&extra.radiance_cols) {
                for i in 0..2 {
                    z[(col + i, col + i)] = r.sigma_rad[i].powi(2);
                }
            }
            z
        } else {
            initial_block(base, &truth, src)
        }
    };
    let mut total = DMatrix::zeros(truth.nx, truth.nx);
    for s in [
        Source::InitialAttitude,
        Source::InitialBias,
        Source::TrackerBias,
        Source::ScaleFactor,
        Source::Misalignment,
        Source::TrackerMisalignment,
        Source::TrackerFovError,
        Source::BiasInstability,
        Source::EarthRadiance,
    ] {
        if present(setup, s) {
            total += init_of(s);
        }
    }
    let gm = truth.gyro_gm_cols;
    let mut passes = vec![Pass {
        z: total,
        noise: None,
        gm,
    }];
    let mut sources = Vec::new();
    if base.compute_budget {
        for src in BUDGET_ORDER {
            if !present(setup, src) {
                continue;
            }
            let is_noise = SOURCES.contains(&src);
            let is_init = !matches!(
                src,
                Source::AngleRandomWalk
                    | Source::RateRandomWalk
                    | Source::TrackerNoise
                    | Source::EarthSensorNoise
                    | Source::SunSensorNoise
            );
            passes.push(Pass {
                z: if is_init {
                    init_of(src)
                } else {
                    DMatrix::zeros(truth.nx, truth.nx)
                },
                noise: Some(is_noise.then_some(src)),
                gm,
            });
            sources.push(src);
        }
    }
    let mut p = filter_initial_covariance(base);
    let tracker_outages: Vec<OutageIndex> = base
        .channels
        .iter()
        .map(|c| OutageIndex::new(&c.outages))
        .collect();
    let axis_outages: Vec<OutageIndex> = setup
        .channels
        .iter()
        .map(|c| OutageIndex::new(&c.outages))
        .collect();
    let mut ws = WindowSamples {
        tracker: vec![Vec::new(); base.channels.len()],
        two_axis: vec![Vec::new(); setup.channels.len()],
    };
    let peak_window_start_s = (n_windows as f64 * t_up - base.peak_window_s).max(0.0);
    let n_peak = (base.peak_window_s / t_up).ceil() as usize + 1;
    let stride = super::epoch_stride(n_windows, n_peak, base.max_stored_epochs);
    let mut epochs = Vec::new();
    let mut mean = super::mean::MeanPass::new(
        base,
        truth.nx,
        truth.nx + 3 * base.channels.len() + 2 * setup.channels.len(),
    );
    for w in 0..n_windows {
        let t0 = w as f64 * t_up;
        for (c, ch) in base.channels.iter().enumerate() {
            let idx = &tracker_outages[c];
            samples_of(
                t0,
                t_up,
                ch.noise.sample_period_s,
                |t| idx.valid_at(t),
                base.partial_windows,
                &mut ws.tracker[c],
            );
        }
        for (c, ch) in setup.channels.iter().enumerate() {
            let idx = &axis_outages[c];
            samples_of(
                t0,
                t_up,
                ch.sample_period_s,
                |t| idx.valid_at(t) && ch.row_at(t).1,
                base.partial_windows,
                &mut ws.two_axis[c],
            );
        }
        let fmap = build(&filter, None, setup, &ws, t0, t_up);
        let tmap = build(&truth, Some(&extra), setup, &ws, t0, t_up);
        let t_end = t0 + t_up;
        // The filter's window (the tracker path's filter step, m rows).
        let not_pd = CovarianceError::NotPositiveDefinite {
            which: "filter",
            t_s: t_end,
        };
        let mut y = &fmap.b * &p * fmap.b.transpose() + &fmap.q_total;
        symmetrize(&mut y);
        let prior = diag6(&y);
        let m = fmap.m;
        let gain = if m > 0 {
            let yxs = y.view((0, 6), (6, m)).into_owned();
            let yss = y.view((6, 6), (m, m)).into_owned();
            let chol = yss.cholesky().ok_or(not_pd.clone())?;
            let k = chol.solve(&yxs.transpose()).transpose();
            let mut tf = DMatrix::<f64>::zeros(6, 6 + m);
            tf.view_mut((0, 0), (6, 6)).fill_with_identity();
            tf.view_mut((0, 6), (6, m)).copy_from(&(-&k));
            p = &tf * &y * tf.transpose();
            Some(k)
        } else {
            p = y.view((0, 0), (6, 6)).into_owned();
            None
        };
        symmetrize(&mut p);
        if p.clone().cholesky().is_none() {
            return Err(not_pd);
        }
        let true_prior = {
            use rayon::prelude::*;
            passes
                .par_iter_mut()
                .map(|pass| pass.step(&tmap, gain.as_ref()))
                .collect::<Vec<_>>()[0]
        };
        let true_post = truth_diag6(&passes[0].z, gm);
        if true_post.iter().any(|v| v.is_nan() || *v < 0.0) {
            return Err(CovarianceError::NotPositiveDefinite {
                which: "true-error",
                t_s: t_end,
            });
        }
        let keep = w % stride == 0 || w + n_peak >= n_windows;
        if let Some(mp) = mean.as_mut() {
            mp.step_rows(
                &tmap.b,
                tmap.active_trackers.iter().copied(),
                base,
                &ws.tracker,
                gain.as_ref(),
                t_end > peak_window_start_s,
                keep,
            );
        }
        if keep {
            epochs.push(EpochVariances {
                t_s: t_end,
                updated: gain.is_some(),
                filter_prior: prior,
                filter_post: diag6(&p),
                true_prior,
                true_post,
            });
        }
    }
    let mut passes = passes.into_iter();
    let final_true = passes.next().map(|t| t.z).unwrap_or_default();
    let budget = sources
        .into_iter()
        .zip(passes)
        .map(|(src, t)| (src, truth_diag6(&t.z, t.gm)))
        .collect();
    Ok(CovarianceResult {
        epochs,
        budget,
        final_filter_covariance: p,
        final_true_covariance: final_true,
        peak_window_start_s,
        mean_error: mean.map(super::mean::MeanPass::finish),
        snapshot: None,
        windows_jumped: 0,
        estimated: Vec::new(),
    })
}
