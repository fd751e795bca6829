//! Filter replay: the flight-style MEKF of a scenario run over recorded
//! gyro and tracker samples, with the estimate at every update epoch.
//!
//! The filter is configured from the scenario's first covariance case
//! (gyro noise, channels, update interval, window policy, initial attitude
//! σ) with the scenario's innovation gate. When `[filter.estimate]`
//! carries a calibration source (gyro scale factor, misalignment, tracker
//! bias; estimate or consider) the replay flies the extended MEKF
//! (`Mekf<CARRIED_STATES>`, the Monte Carlo's and the covariance engine's
//! states and choices) and each row also holds every
//! carried state's estimate and 1σ ([`EstimateRow::carried`]); otherwise
//! the six-state `Mekf<6>`. Both have the same start-up from the first
//! tracker sample, innovation gate and re-initialisation after
//! [`crate::filter::REINIT_AFTER_WINDOWS`] locked-out windows. Gyro and
//! tracker rows are merged by time (gyro first on equal times); tracker
//! rows before the first gyro row are not used. The rows come from any iterator, such as the readers of
//! [`crate::io::measurements`]; memory does not grow with their number.
//!
//! ```
//! use adkit::io::measurements::{GyroRow, TrackerRow};
//! use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! use adkit::study::filter::FilterReplay;
//! let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap().scenario;
//! let replay = FilterReplay::new(&sc).unwrap();
//! assert_eq!(replay.channel_names(), ["fused"]);
//! // 60 s at rest: a gyro row every 0.25 s, a fused attitude every 0.5 s.
//! let gyro = (1..=240).map(|k| Ok(GyroRow { line: k + 1, t_s: 0.25 * k as f64, omega_body: [0.0; 3] }));
//! let tracker = (1..=120).map(|k| Ok(TrackerRow {
//!     line: k + 1,
//!     t_s: 0.5 * k as f64,
//!     tracker: "fused".to_string(),
//!     q: [1.0, 0.0, 0.0, 0.0],
//! }));
//! let run = replay.run(gyro, tracker, "gyro rows", "tracker rows").unwrap();
//! let last = run.rows.last().unwrap();
//! // Update epochs every 10 s from the first tracker sample.
//! assert_eq!((run.rows.len(), last.t_s), (5, 50.5));
//! assert!(last.q_eci_from_body[0] > 0.999_999);
//! // The filter's 1σ attitude after a minute of 15″ (3σ) measurements.
//! let sigma_arcsec = last.attitude_sigma_rad[0].to_degrees() * 3600.0;
//! assert!(sigma_arcsec > 0.1 && sigma_arcsec < 10.0, "{sigma_arcsec}");
//! assert_eq!(run.rejected.total, 0);
//! ```
//!
//! The filter itself can be driven sample by sample from the same
//! configuration:
//!
//! ```
//! use adkit::filter::Mekf;
//! use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! use nalgebra::{UnitQuaternion, Vector3};
//! let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap().scenario;
//! let config = adkit::study::filter::FilterReplay::new(&sc).unwrap().config().clone();
//! let mut f = Mekf::<6>::new(&config).unwrap();
//! let mut updates = 0;
//! for k in 1..=80 {
//!     let t = 0.25 * k as f64;
//!     if f.feed_gyro(t, &Vector3::zeros()).unwrap().is_some() {
//!         updates += 1;
//!     }
//!     if k % 2 == 0 {
//!         f.feed_tracker(t, 0, &UnitQuaternion::identity()).unwrap();
//!     }
//! }
//! assert_eq!(updates, 1);
//! assert!(f.attitude().angle() < 1e-9);
//! assert!(f.covariance()[(0, 0)] < f.prior_covariance()[(0, 0)]);
//! ```

use crate::covariance::{CarriedState, StateChoice};
use crate::filter::{
    normalise, Estimator, FilterError, Mekf, MekfConfig, UpdateReport, CARRIED_STATES,
};
use crate::io::measurements::{GyroRow, MeasurementError, TrackerRow};
use crate::scenario::{format_number, MeasurementMode, Scenario};

/// How many rejected tracker lines are named in a run's record.
pub const REJECTED_LINES_SHOWN: usize = 10;

/// Everything that can stop a replay.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// The scenario has no covariance case to build the filter from.
    #[error("the scenario has no [[covariance.cases]]: the filter is built from case 0")]
    NoCovarianceCase,
    /// `[filter.estimate]` carries a calibration source, which the
    /// sample-by-sample six-state filter (`Mekf<6>`, from
    /// [`FilterReplay::config`]) cannot; [`FilterReplay::run`] flies the
    /// extended filter instead.
    #[error(
        "filter.estimate: the sample-by-sample filter estimates attitude and gyro bias only; set \
         every filter.estimate source to \"ignore\", or replay whole data sets (adkit filter), \
         which fly the extended filter with the carried states"
    )]
    CarriedStates,
    /// The filter refused the scenario's configuration.
    #[error("scenario: {0}")]
    Config(FilterError),
    /// A measurement row could not be read.
    #[error(transparent)]
    Measurement(#[from] MeasurementError),
    /// The gyro rows have a gap: it would be integrated as one
    /// constant-rate step.
    #[error(
        "{gyro_source}:{line}: gap of {gap_s:.3} s in the gyro data after time_s = {after_s} (gyro.sample_period_s is {period_s} s); the filter needs every gyro sample"
    )]
    GyroGap {
        /// The gyro rows' name in messages.
        gyro_source: String,
        /// The row after the gap.
        line: usize,
        /// The gap, s.
        gap_s: f64,
        /// Time of the row before the gap, s.
        after_s: f64,
        /// The gyro sample period, s.
        period_s: f64,
    },
    /// Tracker rows run past the last gyro row.
    #[error(
        "{tracker_source}:{line}: tracker data run to time_s = {t_s} but the gyro data end at {gyro_end_s}; the filter needs gyro samples over the whole span"
    )]
    TrackerPastGyro {
        /// The tracker rows' name in messages.
        tracker_source: String,
        /// The tracker row.
        line: usize,
        /// Its time, s.
        t_s: f64,
        /// Time of the last gyro row, s.
        gyro_end_s: f64,
    },
    /// A tracker row names no channel of the filter.
    #[error(
        "{tracker_source}:{line}: tracker {} is not a channel of the filter; expected {}",
        crate::message::show_text(.name),
        expected_channels(*.mode, .channels)
    )]
    UnknownChannel {
        /// The tracker rows' name in messages.
        tracker_source: String,
        /// The tracker row.
        line: usize,
        /// The name given.
        name: String,
        /// The measurement mode.
        mode: MeasurementMode,
        /// The filter's channels.
        channels: Vec<String>,
    },
    /// A sample the filter refused (bad data), with where.
    #[error("{at}: {error}")]
    Sample {
        /// `source:line: at t = … s`.
        at: String,
        /// What the filter said.
        error: FilterError,
    },
    /// The filter failed numerically, with where.
    #[error("filter failed: {at}: {error}")]
    Numerical {
        /// `source:line: at t = … s`.
        at: String,
        /// What the filter said.
        error: FilterError,
    },
    /// The rows span no update epoch.
    #[error(
        "no update epoch: the tracker data ({tracker_source} from {} s) must span at least one update interval ({} s) after the first tracker sample, with gyro data",
        format_number(*.first_tracker_s),
        format_number(*.update_interval_s)
    )]
    NoUpdateEpoch {
        /// The tracker rows' name in messages.
        tracker_source: String,
        /// Time of the first tracker row, s.
        first_tracker_s: f64,
        /// The update interval, s.
        update_interval_s: f64,
    },
}

impl ReplayError {
    /// True when the filter failed numerically; every other error is bad
    /// input.
    pub fn is_numerical_failure(&self) -> bool {
        matches!(self, ReplayError::Numerical { .. })
    }
}

fn expected_channels(mode: MeasurementMode, channels: &[String]) -> String {
    match mode {
        MeasurementMode::Fused => {
            "\"fused\" (the scenario's filter.measurement is \"fused\")".to_string()
        }
        MeasurementMode::PerTracker => format!(
            "a tracker name of the scenario ({}; filter.measurement is \"per-tracker\")",
            channels.join(", ")
        ),
    }
}

/// A filter error at a sample: bad data, or the filter failing numerically.
fn sample_error(error: FilterError, at: String) -> ReplayError {
    match error {
        FilterError::NotPositiveDefinite { .. } => ReplayError::Numerical { at, error },
        _ => ReplayError::Sample { at, error },
    }
}

/// The filter's state right after one update epoch (a window end), SI, 1σ.
#[derive(Debug, Clone, PartialEq)]
pub struct EstimateRow {
    /// The update epoch (window end), s.
    pub t_s: f64,
    /// `q_eci_from_body` estimate after the update, `[w, x, y, z]`.
    pub q_eci_from_body: [f64; 4],
    /// Gyro bias estimate after the update, rad/s.
    pub bias_rad_per_s: [f64; 3],
    /// 1σ attitude error per body axis (roll, pitch, yaw), rad.
    pub attitude_sigma_rad: [f64; 3],
    /// 1σ bias error per axis, rad/s.
    pub bias_sigma_rad_per_s: [f64; 3],
    /// Names of the channels used in the update (empty: none; the window
    /// only propagated).
    pub channels_used: Vec<String>,
    /// Tracker samples of the window rejected by the innovation gate.
    pub rejected_samples: u32,
    /// Each carried state's estimate and 1σ after the update, in the order
    /// of [`FilterRun::carried_states`], SI (a ratio or rad): empty when
    /// nothing is carried.
    pub carried: Vec<CarriedEstimate>,
}

/// One carried calibration state's estimate and 1σ at an update epoch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CarriedEstimate {
    /// The estimate (zero for a considered state), SI.
    pub estimate: f64,
    /// Its 1σ from the filter's covariance, SI.
    pub sigma: f64,
}

/// The tracker samples the innovation gate rejected over a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejected {
    /// How many.
    pub total: u64,
    /// Line numbers of the first few (at most [`REJECTED_LINES_SHOWN`]).
    pub first_lines: Vec<usize>,
    /// The gate, σ (`inf`: no gate).
    pub gate_sigma: f64,
    /// Times the filter re-initialised from the tracker after the gate had
    /// rejected all of a channel's samples for
    /// [`crate::filter::REINIT_AFTER_WINDOWS`] consecutive windows.
    pub reinitialisations: u64,
    /// Tracker file lines of the samples it re-initialised from (the first
    /// few, at most [`REJECTED_LINES_SHOWN`]).
    pub reinit_lines: Vec<usize>,
}

/// What a replay produced.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterRun {
    /// The estimate at every update epoch (at least one).
    pub rows: Vec<EstimateRow>,
    /// The samples the innovation gate rejected.
    pub rejected: Rejected,
    /// Tracker rows before the first gyro row, not used.
    pub ignored_early: usize,
    /// Time of the first gyro row, s (NaN: none).
    pub first_gyro_s: f64,
    /// The carried calibration states of [`EstimateRow::carried`], in
    /// order (names, choice, unit, prior): empty for the six-state filter.
    pub carried_states: Vec<CarriedState>,
}

/// The filter of a scenario, ready to replay recorded samples.
#[derive(Debug, Clone)]
pub struct FilterReplay {
    /// The filter's configuration (with the carried states' layout).
    config: MekfConfig,
    /// The carried states shown (estimate or consider) and their filter
    /// state indices.
    carried: Vec<(CarriedState, usize)>,
    /// The tracker channels' names (the tracker rows' channel column).
    names: Vec<String>,
    /// The Earth horizon and fine sun sensors' names: the filter's
    /// direction channels, after the trackers (fed sample by sample, as
    /// from Python; the CSV replay has no direction rows yet).
    direction_names: Vec<String>,
    mode: MeasurementMode,
    gyro_period_s: f64,
    gate_sigma: f64,
}

impl FilterReplay {
    /// The filter of the scenario's first covariance case, with its
    /// innovation gate (recorded data are gated; an infinite gate still
    /// checks the covariance).
    ///
    /// ```
    /// let sc = adkit::scenario::Scenario::paper_default();
    /// let replay = adkit::study::filter::FilterReplay::new(&sc).unwrap();
    /// assert_eq!(replay.channel_names(), ["fused"]);
    /// assert_eq!(replay.config().update_interval_s, 10.0);
    /// ```
    pub fn new(sc: &Scenario) -> Result<Self, ReplayError> {
        if sc.covariance.cases.is_empty() {
            return Err(ReplayError::NoCovarianceCase);
        }
        let setup = super::covariance::setup(sc, 0);
        let two = super::two_axis::setup(sc, setup.clone())
            .map_err(|e| ReplayError::Config(FilterError::Config(e.to_string())))?;
        let mut config = match &two {
            Some(t) => MekfConfig::from_two_axis_setup(t),
            None => MekfConfig::from_setup(&setup),
        };
        let direction_names = two.as_ref().map_or_else(Vec::new, |t| {
            t.channels.iter().map(|c| c.name.clone()).collect()
        });
        config.innovation_gate_sigma = Some(sc.covariance.innovation_gate_sigma);
        let carried = if config.is_six_state() {
            Mekf::<6>::new(&config).map_err(ReplayError::Config)?;
            Vec::new()
        } else {
            Mekf::<CARRIED_STATES>::new(&config).map_err(ReplayError::Config)?;
            // An ignored half of the gyro block (zero prior) is not shown.
            config
                .layout
                .states
                .iter()
                .enumerate()
                .filter(|(_, s)| s.choice != StateChoice::Ignore)
                .map(|(i, s)| (s.clone(), 6 + i))
                .collect()
        };
        Ok(Self {
            config,
            carried,
            names: setup.channels.iter().map(|c| c.name.clone()).collect(),
            direction_names,
            mode: sc.covariance.measurement,
            gyro_period_s: sc.covariance.gyro.sample_period_s,
            gate_sigma: sc.covariance.innovation_gate_sigma,
        })
    }

    /// The filter's configuration, with the carried states' layout
    /// (`Mekf<6>` flies it when [`MekfConfig::is_six_state`], else
    /// `Mekf<CARRIED_STATES>`).
    pub fn config(&self) -> &MekfConfig {
        &self.config
    }

    /// The filter's configuration when `[filter.estimate]` carries a
    /// source (the replay then flies `Mekf<CARRIED_STATES>`).
    pub fn extended_config(&self) -> Option<&MekfConfig> {
        (!self.config.is_six_state()).then_some(&self.config)
    }

    /// The six-state filter's configuration for sample-by-sample use;
    /// [`ReplayError::CarriedStates`] when the scenario carries a source
    /// (use [`FilterReplay::extended_config`] or [`FilterReplay::run`]).
    pub fn six_state_config(&self) -> Result<&MekfConfig, ReplayError> {
        if self.config.is_six_state() {
            Ok(&self.config)
        } else {
            Err(ReplayError::CarriedStates)
        }
    }

    /// The carried calibration states a run reports (estimate or
    /// consider), in the order of [`EstimateRow::carried`].
    pub fn carried_states(&self) -> Vec<CarriedState> {
        self.carried.iter().map(|(s, _)| s.clone()).collect()
    }

    /// The channel names a tracker row may give, in channel order.
    pub fn channel_names(&self) -> &[String] {
        &self.names
    }

    /// The Earth horizon and fine sun sensors' names, in order: the
    /// filter's channels `channel_names().len() + j` (direction samples).
    pub fn direction_names(&self) -> &[String] {
        &self.direction_names
    }

    /// Runs the filter over gyro and tracker rows, each in increasing time.
    /// `gyro_source` and `tracker_source` name them in error messages.
    ///
    /// ```
    /// use adkit::io::measurements::{GyroRow, TrackerRow};
    /// let sc = adkit::scenario::Scenario::paper_default();
    /// let replay = adkit::study::filter::FilterReplay::new(&sc).unwrap();
    /// // 30 s at rest: gyro every 0.25 s, the fused attitude every 0.5 s.
    /// let gyro = (1..=120).map(|k| Ok(GyroRow { line: k, t_s: 0.25 * k as f64, omega_body: [0.0; 3] }));
    /// let q = [1.0, 0.0, 0.0, 0.0];
    /// let tracker = (1..=60).map(|k| Ok(TrackerRow { line: k, t_s: 0.5 * k as f64, tracker: "fused".into(), q }));
    /// let run = replay.run(gyro, tracker, "gyro", "tracker").unwrap();
    /// // An update every 10 s from the first tracker sample.
    /// assert_eq!(run.rows.len(), 2);
    /// assert_eq!(run.rejected.total, 0);
    /// ```
    pub fn run<G, T>(
        &self,
        gyro: G,
        tracker: T,
        gyro_source: &str,
        tracker_source: &str,
    ) -> Result<FilterRun, ReplayError>
    where
        G: IntoIterator<Item = Result<GyroRow, MeasurementError>>,
        T: IntoIterator<Item = Result<TrackerRow, MeasurementError>>,
    {
        if self.config.is_six_state() {
            let f = Mekf::<6>::new(&self.config).map_err(ReplayError::Config)?;
            self.run_with(f, gyro, tracker, gyro_source, tracker_source)
        } else {
            let f = Mekf::<CARRIED_STATES>::new(&self.config).map_err(ReplayError::Config)?;
            self.run_with(f, gyro, tracker, gyro_source, tracker_source)
        }
    }

    fn run_with<F, G, T>(
        &self,
        filter: F,
        gyro: G,
        tracker: T,
        gyro_source: &str,
        tracker_source: &str,
    ) -> Result<FilterRun, ReplayError>
    where
        F: Estimator,
        G: IntoIterator<Item = Result<GyroRow, MeasurementError>>,
        T: IntoIterator<Item = Result<TrackerRow, MeasurementError>>,
    {
        let (mut gyro, mut tracker) = (gyro.into_iter(), tracker.into_iter());
        let mut g_next = gyro.next().transpose()?;
        let first_gyro_s = g_next.map_or(f64::NAN, |g| g.t_s);
        let mut t_next = tracker.next().transpose()?;
        let first_tracker_s = t_next.as_ref().map_or(f64::NAN, |t| t.t_s);
        let period = self.gyro_period_s;
        let mut runner = Runner {
            f: filter,
            names: &self.names,
            carried: &self.carried,
            tol: self.config.time_tolerance_s,
            interval: self.config.update_interval_s,
            gyro_source,
            tracker_source,
            rows: Vec::new(),
            rejected_lines: Vec::new(),
            reinit_lines: Vec::new(),
            last_t: None,
        };
        let mut last_gyro: Option<GyroRow> = None;
        let mut ignored_early = 0usize;
        loop {
            let take_gyro = match (&g_next, &t_next) {
                (Some(g), Some(t)) => g.t_s <= t.t_s,
                (Some(_), None) => true,
                (None, Some(_)) => false,
                (None, None) => break,
            };
            if take_gyro {
                let g = g_next.take().expect("a gyro row");
                g_next = gyro.next().transpose()?;
                // Each gyro row is the average rate over the period before it:
                // a gap would be integrated as one long constant-rate step,
                // silently wrong.
                if let Some(p) = last_gyro {
                    if g.t_s - p.t_s > 2.5 * period {
                        return Err(ReplayError::GyroGap {
                            gyro_source: gyro_source.to_string(),
                            line: g.line,
                            gap_s: g.t_s - p.t_s,
                            after_s: p.t_s,
                            period_s: period,
                        });
                    }
                }
                last_gyro = Some(g);
                runner.feed(&Sample::Gyro(g), None)?;
            } else {
                let r = t_next.take().expect("a tracker row");
                t_next = tracker.next().transpose()?;
                // Channels: "fused" in fused mode, tracker names in per-tracker mode.
                let Some(channel) = self.names.iter().position(|n| *n == r.tracker) else {
                    return Err(ReplayError::UnknownChannel {
                        tracker_source: tracker_source.to_string(),
                        line: r.line,
                        name: r.tracker,
                        mode: self.mode,
                        channels: self.names.clone(),
                    });
                };
                // The filter needs a gyro rate to propagate: tracker samples
                // before the first gyro sample are not used.
                if r.t_s < first_gyro_s {
                    ignored_early += 1;
                    continue;
                }
                if let (None, Some(g)) = (&g_next, &last_gyro) {
                    if r.t_s > g.t_s + 2.5 * period {
                        return Err(ReplayError::TrackerPastGyro {
                            tracker_source: tracker_source.to_string(),
                            line: r.line,
                            t_s: r.t_s,
                            gyro_end_s: g.t_s,
                        });
                    }
                }
                let s = Sample::Tracker {
                    line: r.line,
                    t_s: r.t_s,
                    channel,
                    q_wxyz: r.q,
                };
                runner.feed(&s, g_next.as_ref())?;
            }
        }
        let reinit_lines = runner.reinit_lines.clone();
        let (rows, rejected_total, rejected_lines, reinitialisations) = runner.finish()?;
        if rows.is_empty() {
            return Err(ReplayError::NoUpdateEpoch {
                tracker_source: tracker_source.to_string(),
                first_tracker_s,
                update_interval_s: self.config.update_interval_s,
            });
        }
        Ok(FilterRun {
            rows,
            rejected: Rejected {
                total: rejected_total,
                first_lines: rejected_lines,
                gate_sigma: self.gate_sigma,
                reinitialisations,
                reinit_lines,
            },
            ignored_early,
            first_gyro_s,
            carried_states: self.carried_states(),
        })
    }
}

/// One sample of the merged stream.
enum Sample {
    Gyro(GyroRow),
    Tracker {
        line: usize,
        t_s: f64,
        channel: usize,
        q_wxyz: [f64; 4],
    },
}

impl Sample {
    fn t_s(&self) -> f64 {
        match self {
            Sample::Gyro(g) => g.t_s,
            Sample::Tracker { t_s, .. } => *t_s,
        }
    }
}

/// The estimate right after an update, from the filter's state.
fn row_from_state<F: Estimator>(
    f: &F,
    r: &UpdateReport,
    names: &[String],
    carried: &[(CarriedState, usize)],
) -> EstimateRow {
    let q = f.attitude();
    let b = f.bias();
    row(r, [q.w, q.i, q.j, q.k], [b.x, b.y, b.z], f, names, carried)
}

fn row<F: Estimator>(
    r: &UpdateReport,
    q: [f64; 4],
    b: [f64; 3],
    f: &F,
    names: &[String],
    carried: &[(CarriedState, usize)],
) -> EstimateRow {
    EstimateRow {
        t_s: r.t_s,
        q_eci_from_body: q,
        bias_rad_per_s: b,
        attitude_sigma_rad: std::array::from_fn(|i| f.covariance_entry(i, i).max(0.0).sqrt()),
        bias_sigma_rad_per_s: std::array::from_fn(|i| {
            f.covariance_entry(i + 3, i + 3).max(0.0).sqrt()
        }),
        channels_used: names
            .iter()
            .zip(r.used.iter())
            .filter(|(_, u)| **u)
            .map(|(n, _)| n.clone())
            .collect(),
        rejected_samples: r.rejected.iter().sum(),
        carried: carried
            .iter()
            .map(|&(_, i)| CarriedEstimate {
                estimate: f.state(i),
                sigma: f.covariance_entry(i, i).max(0.0).sqrt(),
            })
            .collect(),
    }
}

/// Feeds the merged samples one by one and collects the state at every
/// update epoch.
///
/// A gyro sample's rate is the average over the gyro period that ends at
/// its time, so a tracker sample inside that period is met by feeding the
/// *next* gyro sample's rate up to the tracker time first (the gyro sample
/// split in two; the filter alone would extrapolate with the previous
/// sample's rate and never revisit that stretch, which with jittered
/// tracker times adds unmodelled attitude noise). Only a tracker sample
/// after the last gyro sample is met with the last rate.
///
/// A gyro sample past a window end closes the window itself, with its own
/// rate up to the window end; the state at the epoch is then the update's
/// posterior, and the covariance (which gyro samples do not propagate) is
/// the posterior at the epoch. Windows that end before a tracker sample
/// past the last gyro sample, and all but the last window of a gap in the
/// gyro data, are closed with [`Mekf::advance`] at their end.
struct Runner<'a, F> {
    f: F,
    names: &'a [String],
    carried: &'a [(CarriedState, usize)],
    tol: f64,
    interval: f64,
    gyro_source: &'a str,
    tracker_source: &'a str,
    rows: Vec<EstimateRow>,
    rejected_lines: Vec<usize>,
    reinit_lines: Vec<usize>,
    last_t: Option<f64>,
}

impl<F: Estimator> Runner<'_, F> {
    /// Feeds one sample; `next` is, for a tracker sample, the gyro sample
    /// whose period holds it (none after the last one).
    fn feed(&mut self, s: &Sample, next: Option<&GyroRow>) -> Result<(), ReplayError> {
        let t = s.t_s();
        self.last_t = Some(t);
        let (source, line) = match s {
            Sample::Gyro(g) => (self.gyro_source, g.line),
            Sample::Tracker { line, .. } => (self.tracker_source, *line),
        };
        let at = |e: FilterError| sample_error(e, format!("{source}:{line}: at t = {t} s"));
        let (f, names, interval, carried) = (&mut self.f, self.names, self.interval, self.carried);
        // The rate that holds up to `t`: this gyro sample's, or for a
        // tracker sample the next gyro sample's (none after the last one).
        let rate = match s {
            Sample::Gyro(g) => Some(g.omega_body),
            Sample::Tracker { .. } => next.map(|g| g.omega_body),
        };
        if f.is_initialised() {
            // Windows not closed by a gyro feed at `t`: all that end before
            // `t` without a rate, all but the last with one (a gyro gap).
            while f.window_end() < t - self.tol
                && !(rate.is_some() && f.window_end() + interval >= t - self.tol)
            {
                let we = f.window_end();
                if let Some(r) = f.advance(we).map_err(at)? {
                    self.rows.push(row_from_state(f, &r, names, carried));
                }
            }
            if let Some(w) = rate {
                if let Some(r) = f.feed_gyro(t, &w.into()).map_err(at)? {
                    // The filter has moved on to `t`: the epoch's state is
                    // the update's posterior.
                    let (q, b) = (r.attitude_posterior, r.bias_posterior);
                    self.rows.push(row(
                        &r,
                        [q.w, q.i, q.j, q.k],
                        [b.x, b.y, b.z],
                        f,
                        names,
                        carried,
                    ));
                }
            }
        } else if let Sample::Gyro(g) = s {
            // Before the first tracker sample only the rate is kept.
            f.feed_gyro(t, &g.omega_body.into()).map_err(at)?;
        }
        if let Sample::Tracker {
            channel, q_wxyz, ..
        } = s
        {
            // nalgebra's quaternion coordinates are [x, y, z, w].
            let [w, x, y, z] = *q_wxyz;
            let q = normalise([x, y, z, w].into());
            let before = f.rejected_samples();
            let reinits = f.reinitialisations();
            if let Some(r) = f.feed_tracker(t, *channel, &q).map_err(at)? {
                // Not reached: the windows before `t` are closed above.
                self.rows.push(row_from_state(f, &r, names, carried));
            }
            if f.rejected_samples() > before && self.rejected_lines.len() < REJECTED_LINES_SHOWN {
                self.rejected_lines.push(line);
            }
            if f.reinitialisations() > reinits && self.reinit_lines.len() < REJECTED_LINES_SHOWN {
                self.reinit_lines.push(line);
            }
        }
        Ok(())
    }

    /// Closes a window that ends exactly at the last sample.
    #[allow(clippy::type_complexity)]
    fn finish(mut self) -> Result<(Vec<EstimateRow>, u64, Vec<usize>, u64), ReplayError> {
        if let Some(last) = self.last_t {
            if let Some(r) = self
                .f
                .advance(last)
                .map_err(|e| sample_error(e, format!("at t = {last} s")))?
            {
                self.rows
                    .push(row_from_state(&self.f, &r, self.names, self.carried));
            }
        }
        Ok((
            self.rows,
            self.f.rejected_samples(),
            self.rejected_lines,
            self.f.reinitialisations(),
        ))
    }
}
