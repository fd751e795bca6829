//! Resource bounds: what a scenario may ask of memory and time, checked at
//! validation, before anything is computed.
//!
//! Two kinds of checks:
//! - **counts** on the raw file (trackers, cases, outages), done first, so
//!   that nothing is expanded from an absurd count;
//! - **estimates** on the checked scenario: the memory each study holds at
//!   its peak (including its output files, which are built in memory) and
//!   the number of elementary steps it takes. Each estimate is an upper
//!   bound calibrated against measured peak resident memory (see the tests
//!   and `docs/architecture.md`), and each has a limit. An error names the
//!   keys that drive the estimate and the estimated figure.
//!
//! Long runs that are legitimate stay within the limits because the engines
//! bound their own storage: the covariance keeps at most
//! [`crate::covariance::MAX_STORED_EPOCHS`] epochs per case.

use super::raw::RawScenario;
use super::validate::Check;
use super::{MeasurementMode, OutageSpec, Scenario, ScenarioError};

/// At most this many star trackers.
pub const MAX_TRACKERS: usize = 16;
/// At most this many attitude cases.
pub const MAX_ATTITUDE_CASES: usize = 64;
/// At most this many seasons.
pub const MAX_SEASONS: usize = 64;
/// Most `[[obstructions]]` entries.
pub const MAX_OBSTRUCTIONS: usize = 64;
/// At most this many covariance cases.
pub const MAX_COVARIANCE_CASES: usize = 32;
/// At most this many outage entries per covariance case.
pub const MAX_OUTAGES_PER_CASE: usize = 1000;
/// At most this many gaps per orbit in one per-orbit outage entry.
pub const MAX_GAPS_PER_ORBIT: u32 = 1000;
/// At most this many designs in one sweep (checked on the spec, before any
/// design is made).
pub const MAX_SWEEP_DESIGNS: usize = 100_000;

/// Most `[[mission.attitude_schedule]]` segments.
pub const MAX_SCHEDULE_SEGMENTS: usize = 10_000;
/// Most samples the schedule's rate-bound table may take (one per second
/// of segments not held in LVLH, about 5 µs each: some 100 s).
pub const MAX_SCHEDULE_BOUND_SAMPLES: f64 = 2.0e7;

/// The memory a scenario may ask for, bytes (4 GiB): a laptop's share.
pub const MEMORY_LIMIT_BYTES: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;
/// At most this many covariance window steps over all cases (a step is one
/// update window of the filter and its truth passes, about 10 µs).
pub const MAX_COVARIANCE_WINDOWS: f64 = 5.0e7;
/// At most this many tracker samples in one update window of one channel
/// (each distinct window pattern is built sample by sample).
pub const MAX_SAMPLES_PER_WINDOW: f64 = 2000.0;
/// At most this many simulated gyro steps over all Monte Carlo runs (about
/// 4 million per second per core: some 7 core-hours).
pub const MAX_MONTECARLO_GYRO_STEPS: f64 = 1.0e11;
/// At most this many simulated gyro samples (per axis) in the `adkit gyro
/// allan` check (about 12 million per second: some 8 s).
pub const MAX_ALLAN_GYRO_SAMPLES: f64 = 1.0e8;
/// At most this many samples per axis are stored for the Allan check (3 axes
/// of f64 and the cumulative sums: about 130 MB); a longer simulation stores
/// block averages of consecutive samples.
pub const MAX_ALLAN_STORED_SAMPLES: usize = 4_000_000;
/// At most this many outage intervals expanded over a covariance run, over
/// all trackers and cases.
pub const MAX_OUTAGE_INTERVALS: f64 = 1.0e7;

/// Peak memory per keep-out sample of one (attitude, season) pair: the
/// sample time, and per tracker the Sun, limb and Moon angles and the Moon
/// margin (`8 + 32·n` bytes, measured exactly), with the CSV text built for
/// `--out` on top (about `8 + 40·n` bytes).
fn keepout_bytes_per_sample(n_trackers: usize) -> f64 {
    16.0 + 72.0 * n_trackers as f64
}
/// Peak memory per stored covariance epoch: the record (208 bytes) and its
/// CSV row for `--out`.
const COVARIANCE_BYTES_PER_EPOCH: f64 = 470.0;
/// More per stored epoch when some head has harmonics: the error's mean a
/// priori and a posteriori (`covariance::MeanError`, 2 × 6 numbers).
const MEAN_ERROR_BYTES_PER_EPOCH: f64 = 96.0;
/// At most this many `harmonics` terms per tracker.
pub const MAX_HARMONICS_PER_TRACKER: usize = 16;
/// Peak memory per Monte Carlo update epoch: the fixed-point sums of the
/// parallel accumulators, the summary and the prediction (measured 5.1 kB
/// on 2 threads; more threads hold more accumulators).
const MONTECARLO_BYTES_PER_EPOCH: f64 = 6000.0;
/// Bytes per expanded outage interval.
const BYTES_PER_INTERVAL: f64 = 16.0;

/// What a scenario's studies are estimated to need.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResourceEstimate {
    /// Keep-out samples per (attitude, season) pair.
    pub keepout_samples: f64,
    /// Peak memory of the seasonal keep-out study with its outputs, bytes.
    pub keepout_bytes: f64,
    /// Update windows over all covariance cases.
    pub covariance_windows: f64,
    /// Tracker samples per update window of the busiest channel.
    pub samples_per_window: f64,
    /// Peak memory of the covariance study with its outputs, bytes.
    pub covariance_bytes: f64,
    /// Outage intervals expanded over the covariance runs.
    pub outage_intervals: f64,
    /// Update epochs of one Monte Carlo run.
    pub montecarlo_epochs: f64,
    /// Gyro steps over all Monte Carlo runs.
    pub montecarlo_gyro_steps: f64,
    /// Peak memory of the Monte Carlo study, bytes.
    pub montecarlo_bytes: f64,
    /// Earth- and sun-sensor samples the two-axis covariance builds its
    /// window maps from, over all covariance cases (0 without them).
    pub two_axis_map_samples: f64,
    /// Earth- and sun-sensor samples simulated over all Monte Carlo runs
    /// (0 without them).
    pub montecarlo_two_axis_samples: f64,
}

impl Scenario {
    /// The estimated memory and work of this scenario's studies; validation
    /// refuses a scenario whose estimate passes the limits of this module.
    pub fn resource_estimate(&self) -> ResourceEstimate {
        let pairs = (self.attitude_cases.len() * self.seasons.len()) as f64;
        let keepout_samples = (self.keepout.duration_s / self.keepout.step_s).ceil() + 1.0;
        let keepout_bytes = pairs * keepout_samples * keepout_bytes_per_sample(self.trackers.len());

        let cv = &self.covariance;
        let windows = (cv.duration_s / cv.update_interval_s).floor();
        let n_cases = cv.cases.len() as f64;
        let n_peak = (self.orbit.period_s() / cv.update_interval_s).ceil() + 1.0;
        let stored = windows.min(crate::covariance::MAX_STORED_EPOCHS as f64 + n_peak);
        let tracker_periods: Vec<f64> = match cv.measurement {
            MeasurementMode::Fused => vec![cv.fused.sample_period_s],
            MeasurementMode::PerTracker => self
                .tracker_noise
                .iter()
                .map(|n| n.sample_period_s)
                .collect(),
        };
        let min_period = tracker_periods
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let samples_per_window = cv.update_interval_s / min_period;
        let orbits = (cv.duration_s / self.orbit.period_s()).ceil() + 1.0;
        let outage_intervals: f64 = cv
            .cases
            .iter()
            .flat_map(|c| c.outages.iter())
            .map(|o| match o {
                OutageSpec::PerOrbit {
                    trackers, count, ..
                } => orbits * f64::from(*count) * trackers.len() as f64,
                OutageSpec::Interval { trackers, .. } => trackers.len() as f64,
            })
            .sum();
        let per_epoch = COVARIANCE_BYTES_PER_EPOCH
            + if self.tracker_errors.iter().any(|e| e.has_harmonics()) {
                MEAN_ERROR_BYTES_PER_EPOCH
            } else {
                0.0
            };
        let covariance_bytes = n_cases * stored * per_epoch + outage_intervals * BYTES_PER_INTERVAL;

        let mc = &self.montecarlo;
        let montecarlo_epochs = (mc.duration_s / cv.update_interval_s).floor();
        let montecarlo_gyro_steps = f64::from(mc.runs) * mc.duration_s / cv.gyro.sample_period_s;
        let montecarlo_bytes = montecarlo_epochs * MONTECARLO_BYTES_PER_EPOCH;
        let two_axis_rate_per_s = self.two_axis_samples_per_s();
        ResourceEstimate {
            keepout_samples,
            keepout_bytes,
            covariance_windows: n_cases * windows,
            samples_per_window,
            covariance_bytes,
            outage_intervals,
            montecarlo_epochs,
            montecarlo_gyro_steps,
            montecarlo_bytes,
            two_axis_map_samples: n_cases * cv.duration_s * two_axis_rate_per_s,
            montecarlo_two_axis_samples: f64::from(mc.runs) * mc.duration_s * two_axis_rate_per_s,
        }
    }
}

impl Scenario {
    /// Earth- and sun-sensor samples per second over every channel (0
    /// without them).
    fn two_axis_samples_per_s(&self) -> f64 {
        let ta = &self.two_axis;
        ta.earth
            .iter()
            .map(|e| e.sample_period_s)
            .chain(ta.sun.iter().map(|s| s.sample_period_s))
            .map(|p| 1.0 / p)
            .sum()
    }
}

/// Bytes as a short figure: `21.6 GiB`, `512 MiB`.
fn bytes(b: f64) -> String {
    const GIB: f64 = 1024.0 * 1024.0 * 1024.0;
    if b >= GIB {
        format!("{:.1} GiB", b / GIB)
    } else {
        format!("{:.0} MiB", b / (1024.0 * 1024.0))
    }
}

/// A count of orbits as written by a person (`100`, not `100.00000000000001`).
fn orbits(duration_s: f64, period_s: f64) -> String {
    let n = duration_s / period_s;
    format!("{}", (n * 1e6).round() / 1e6)
}

impl Check<'_> {
    /// Counts on the raw file, checked before anything is expanded.
    pub(super) fn counts(&self, raw: &RawScenario) -> Result<(), ScenarioError> {
        let limit = |key: &str, n: usize, max: usize, what: &str| {
            if n > max {
                Err(self.invalid(
                    key,
                    format!("({n} entries)"),
                    format!("at most {max} {what}"),
                ))
            } else {
                Ok(())
            }
        };
        limit("trackers", raw.trackers.len(), MAX_TRACKERS, "trackers")?;
        for t in &raw.trackers {
            limit(
                &format!("trackers.{}.harmonics", t.name),
                t.harmonics.len(),
                MAX_HARMONICS_PER_TRACKER,
                "harmonic terms per tracker",
            )?;
        }
        limit(
            "attitude",
            raw.attitude.len(),
            MAX_ATTITUDE_CASES,
            "attitude cases",
        )?;
        limit("seasons", raw.seasons.len(), MAX_SEASONS, "seasons")?;
        if let Some(m) = &raw.mission {
            limit(
                "mission.attitude_schedule",
                m.attitude_schedule.len(),
                MAX_SCHEDULE_SEGMENTS,
                "schedule segments",
            )?;
        }
        limit(
            "obstructions",
            raw.obstructions.len(),
            MAX_OBSTRUCTIONS,
            "obstructions",
        )?;
        limit(
            "covariance.cases",
            raw.covariance.cases.len(),
            MAX_COVARIANCE_CASES,
            "covariance cases",
        )?;
        for case in &raw.covariance.cases {
            let key = format!("covariance.cases.{}.outages", case.name);
            limit(
                &key,
                case.outages.len(),
                MAX_OUTAGES_PER_CASE,
                "outages per case",
            )?;
            for (i, o) in case.outages.iter().enumerate() {
                if let Some(n) = o.count.filter(|&n| n > MAX_GAPS_PER_ORBIT) {
                    return Err(self.invalid(
                        format!("{key}[{i}].count"),
                        n,
                        format!("at most {MAX_GAPS_PER_ORBIT} gaps per orbit"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The estimates of a checked scenario against the limits.
    pub(super) fn resources(&self, sc: &Scenario) -> Result<(), ScenarioError> {
        if let Some(spec) = sc.mission.as_ref().and_then(|m| m.schedule.as_ref()) {
            // The rate-bound table samples every second of a segment not
            // held in LVLH (and its slews, at most two of 180° per gap).
            let slew_s = 2.0 * spec.slew.min_duration_s(std::f64::consts::PI);
            let n: f64 = spec
                .segments
                .iter()
                .filter(|g| !matches!(g.mode, super::ScheduleMode::Lvlh(_)))
                .map(|g| (g.end_s - g.start_s) / crate::attitude::schedule::RATE_BOUND_STEP_FAST_S)
                .sum::<f64>()
                + spec.segments.len() as f64 * slew_s
                    / crate::attitude::schedule::RATE_BOUND_STEP_FAST_S;
            if n > MAX_SCHEDULE_BOUND_SAMPLES {
                return Err(self.invalid(
                    "mission.attitude_schedule",
                    format!("({} segments)", spec.segments.len()),
                    format!("the schedule's rate bounds would take {n:.3e} samples (one per second of segments not held in LVLH and of their slews; at most {MAX_SCHEDULE_BOUND_SAMPLES:e}): use fewer or shorter segments"),
                ));
            }
        }
        let e = sc.resource_estimate();
        let limit_gb = bytes(MEMORY_LIMIT_BYTES);
        if e.keepout_bytes > MEMORY_LIMIT_BYTES {
            return Err(self.invalid(
                "keepout.orbits, keepout.step_s",
                format!(
                    "{} orbits at {} s",
                    orbits(sc.keepout.duration_s, sc.orbit.period_s()),
                    sc.keepout.step_s
                ),
                format!(
                    "the keep-out study would hold about {} ({:.3e} samples for each of {} attitude cases x {} seasons x {} trackers; at most {limit_gb}): use a larger step or fewer orbits",
                    bytes(e.keepout_bytes),
                    e.keepout_samples,
                    sc.attitude_cases.len(),
                    sc.seasons.len(),
                    sc.trackers.len()
                ),
            ));
        }
        let cv = &sc.covariance;
        if cv.measurement == MeasurementMode::PerTracker
            && sc.trackers.len() > crate::filter::MAX_CHANNELS
        {
            return Err(self.invalid(
                "filter.measurement",
                "\"per-tracker\"",
                format!(
                    "the flight filter takes at most {} tracker channels and the scenario has {} trackers: use \"fused\" or fewer trackers",
                    crate::filter::MAX_CHANNELS,
                    sc.trackers.len()
                ),
            ));
        }
        if e.samples_per_window > MAX_SAMPLES_PER_WINDOW {
            return Err(self.invalid(
                "filter.update_interval_s",
                cv.update_interval_s,
                format!(
                    "{:.0} tracker samples per update window (at most {MAX_SAMPLES_PER_WINDOW}): use a shorter update interval or a longer tracker sample period",
                    e.samples_per_window
                ),
            ));
        }
        if e.covariance_windows > MAX_COVARIANCE_WINDOWS {
            return Err(self.invalid(
                "covariance.orbits, filter.update_interval_s",
                format!(
                    "{} orbits at {} s",
                    orbits(cv.duration_s, sc.orbit.period_s()),
                    cv.update_interval_s
                ),
                format!(
                    "the covariance study would step {:.3e} update windows over {} case(s) (at most {MAX_COVARIANCE_WINDOWS:.0e}): use fewer orbits or a longer update interval",
                    e.covariance_windows,
                    cv.cases.len()
                ),
            ));
        }
        if e.outage_intervals > MAX_OUTAGE_INTERVALS || e.covariance_bytes > MEMORY_LIMIT_BYTES {
            return Err(self.invalid(
                "covariance.cases.outages, covariance.orbits",
                format!("{:.3e} outage intervals", e.outage_intervals),
                format!(
                    "the covariance study would hold about {} (at most {MAX_OUTAGE_INTERVALS:.0e} outage intervals and {limit_gb}): use fewer gaps per orbit or fewer orbits",
                    bytes(e.covariance_bytes)
                ),
            ));
        }
        self.two_axis_resources(sc)?;
        let mc = &sc.montecarlo;
        if e.montecarlo_bytes > MEMORY_LIMIT_BYTES {
            return Err(self.invalid(
                "montecarlo.orbits, filter.update_interval_s",
                format!(
                    "{} orbits at {} s",
                    orbits(mc.duration_s, sc.orbit.period_s()),
                    cv.update_interval_s
                ),
                format!(
                    "the Monte Carlo would hold about {} ({:.3e} update epochs; at most {limit_gb}): use fewer orbits or a longer update interval",
                    bytes(e.montecarlo_bytes),
                    e.montecarlo_epochs
                ),
            ));
        }
        if e.montecarlo_gyro_steps > MAX_MONTECARLO_GYRO_STEPS {
            return Err(self.invalid(
                "montecarlo.runs, montecarlo.orbits, gyro.sample_period_s",
                format!(
                    "{} runs of {} orbits at {} s",
                    mc.runs,
                    orbits(mc.duration_s, sc.orbit.period_s()),
                    cv.gyro.sample_period_s
                ),
                format!(
                    "the Monte Carlo would simulate {:.3e} gyro steps (at most {MAX_MONTECARLO_GYRO_STEPS:.0e}, about {:.0} core-hours): use fewer runs or orbits",
                    e.montecarlo_gyro_steps,
                    e.montecarlo_gyro_steps / 4.0e6 / crate::units::S_PER_HOUR
                ),
            ));
        }
        // The dated timeline stores only events, and mission.step_s already
        // bounds its sampling. Its dated series holds at most
        // `mission::series::SERIES_MAX_ROWS` samples (50 000: 2 + 6 per
        // tracker values each, a few MB of CSV for a year), whatever the
        // span, and the worst-by-effect search runs at most
        // `mission.outage_candidates_max` (≤ 64) covariance runs, each of
        // `covariance.orbits` + 1 orbit (bounded by the covariance checks
        // above).
        Ok(())
    }
}

/// With Earth or sun sensors, at most this many update windows over all
/// covariance cases (and over the Monte Carlo's own prediction run): every
/// window's map is built when met (about 0.7 ms each for two Earth and two
/// sun sensors, so about 12 CPU-minutes at the bound).
pub const MAX_TWO_AXIS_WINDOWS: f64 = 1.0e6;

/// At most this many Earth- and sun-sensor samples from which the two-axis
/// covariance builds its window maps, over all covariance cases (and over
/// the Monte Carlo's prediction run): each window's map is built sample by
/// sample, about 17 µs a sample (0.7 ms for the 40 samples of a 10 s window
/// of `examples/kompsat`), so about 12 CPU-minutes at the bound.
pub const MAX_TWO_AXIS_MAP_SAMPLES: f64 = 4.0e7;

/// At most this many Earth- and sun-sensor samples simulated over all
/// Monte Carlo runs (each with its filter update; about 3 million per
/// second per core with the gyro steps between them, measured on
/// `examples/kompsat`: some 9 core-hours).
pub const MAX_MONTECARLO_TWO_AXIS_SAMPLES: f64 = 1.0e11;

/// At most this many sampled Sun directions (24 bytes each) per run.
pub const MAX_SUN_DIRECTION_SAMPLES: f64 = 2.0e7;

impl Check<'_> {
    /// The two-axis sensors' bounds: windows stepped one map each and the
    /// samples the maps are built from (the covariance cases, and the
    /// Monte Carlo's prediction over its own span), the sampled Sun,
    /// samples per window, and the Monte Carlo's simulated samples.
    fn two_axis_resources(&self, sc: &Scenario) -> Result<(), ScenarioError> {
        let ta = &sc.two_axis;
        if !ta.any() {
            return Ok(());
        }
        let e = sc.resource_estimate();
        let cv = &sc.covariance;
        let mc = &sc.montecarlo;
        let n_cases = cv.cases.len();
        let sensors = "earth_sensors.*.sample_period_s, sun_sensors.*.sample_period_s";
        // Samples per window first: the most direct cause.
        let per_window: f64 = ta
            .earth
            .iter()
            .map(|e| e.sample_period_s)
            .chain(ta.sun.iter().map(|s| s.sample_period_s))
            .map(|p| cv.update_interval_s / p)
            .sum();
        if per_window > MAX_SAMPLES_PER_WINDOW {
            return Err(self.invalid(
                "filter.update_interval_s",
                cv.update_interval_s,
                format!(
                    "{per_window:.0} Earth- and sun-sensor samples per update window (at most {MAX_SAMPLES_PER_WINDOW}): use a shorter update interval or longer sample periods"
                ),
            ));
        }
        // The covariance cases, then the Monte Carlo's prediction (one
        // case over the Monte Carlo's span).
        for (keys, duration_s, cases, what) in [
            (
                "covariance.orbits, filter.update_interval_s",
                cv.duration_s,
                n_cases,
                format!("over {n_cases} covariance case(s)"),
            ),
            (
                "montecarlo.orbits, filter.update_interval_s",
                mc.duration_s,
                1,
                "in the Monte Carlo's prediction".to_string(),
            ),
        ] {
            let windows = cases as f64 * (duration_s / cv.update_interval_s);
            if windows > MAX_TWO_AXIS_WINDOWS {
                return Err(self.invalid(
                    keys,
                    format!(
                        "{} orbits at {} s",
                        orbits(duration_s, sc.orbit.period_s()),
                        cv.update_interval_s
                    ),
                    format!(
                        "with Earth or sun sensors every update window is built on its own: {windows:.3e} windows {what} (at most {MAX_TWO_AXIS_WINDOWS:.0e}): use fewer orbits or a longer update interval"
                    ),
                ));
            }
            let rate_per_s = sc.two_axis_samples_per_s();
            let samples = cases as f64 * duration_s * rate_per_s;
            if samples > MAX_TWO_AXIS_MAP_SAMPLES {
                return Err(self.invalid(
                    format!("{}, {sensors}", orbits_key_of(keys)),
                    format!(
                        "{} orbits, {} samples per second",
                        orbits(duration_s, sc.orbit.period_s()),
                        rate_per_s
                    ),
                    format!(
                        "the two-axis covariance would build its window maps from {samples:.3e} Earth- and sun-sensor samples {what} (at most {MAX_TWO_AXIS_MAP_SAMPLES:.0e}, about 12 CPU-minutes): use fewer orbits or cases, or longer sample periods"
                    ),
                ));
            }
            let sun = duration_s / crate::covariance::two_axis::SUN_SAMPLE_STEP_S;
            if !ta.sun.is_empty() && sun > MAX_SUN_DIRECTION_SAMPLES {
                return Err(self.invalid(
                    orbits_key_of(keys),
                    orbits(duration_s, sc.orbit.period_s()),
                    format!(
                        "the sun sensors' Sun direction would take {sun:.3e} samples (at most {MAX_SUN_DIRECTION_SAMPLES:.0e}): use fewer orbits"
                    ),
                ));
            }
        }
        if e.montecarlo_two_axis_samples > MAX_MONTECARLO_TWO_AXIS_SAMPLES {
            return Err(self.invalid(
                format!("montecarlo.runs, montecarlo.orbits, {sensors}"),
                format!(
                    "{} runs of {} orbits",
                    mc.runs,
                    orbits(mc.duration_s, sc.orbit.period_s()),
                ),
                format!(
                    "the Monte Carlo would simulate {:.3e} Earth- and sun-sensor samples (at most {MAX_MONTECARLO_TWO_AXIS_SAMPLES:.0e}, about {:.0} core-hours): use fewer runs or orbits, or longer sample periods",
                    e.montecarlo_two_axis_samples,
                    e.montecarlo_two_axis_samples / 3.0e6 / crate::units::S_PER_HOUR
                ),
            ));
        }
        Ok(())
    }
}

/// The orbits key of a pair of keys (`covariance.orbits` of
/// `covariance.orbits, filter.update_interval_s`).
fn orbits_key_of(keys: &str) -> &str {
    keys.split(',').next().unwrap_or(keys)
}
