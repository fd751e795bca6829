//! The checked scenario and its parts: every value finite, in range and in
//! SI units. [`Scenario::from_raw`] is the only way the file becomes one.

use crate::attitude::EulerOffsets;
use crate::covariance::{PartialWindowPolicy, SummaryMethod};
use crate::ephem::SeasonalSun;
use crate::interval::Interval;
use crate::keepout::TrackerGeometry;
use crate::orbit::CircularOrbit;
use crate::sensors::{GyroModel, TrackerNoise};
use crate::units::DEG_PER_HOUR_ANGLE;

use super::format_number;

/// An Earth horizon sensor (`[[earth_sensors]]`): its output is the
/// body's roll and pitch.
#[derive(Debug, Clone, PartialEq)]
pub struct EarthSensor {
    /// Name.
    pub name: String,
    /// Sample period, s.
    pub sample_period_s: f64,
    /// The nadir must lie within this of body +z, rad.
    pub fov_half_angle_rad: f64,
    /// Roll and pitch white noise, rad, 1σ.
    pub noise_roll_rad: f64,
    /// Pitch white noise, rad, 1σ.
    pub noise_pitch_rad: f64,
}

/// A fine sun sensor (`[[sun_sensors]]`).
#[derive(Debug, Clone, PartialEq)]
pub struct SunSensor {
    /// Name.
    pub name: String,
    /// Boresight, body axes.
    pub boresight_body: nalgebra::Unit<nalgebra::Vector3<f64>>,
    /// Cone half-angle, rad.
    pub fov_half_angle_rad: f64,
    /// Sample period, s.
    pub sample_period_s: f64,
    /// White noise per axis, rad, 1σ.
    pub noise_rad: f64,
}

/// The Earth sensors' common radiance error (`[earth_radiance]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EarthRadiance {
    /// Stationary roll error, rad, 1σ.
    pub roll_rad: f64,
    /// Stationary pitch error, rad, 1σ.
    pub pitch_rad: f64,
    /// Correlation time, s.
    pub correlation_time_s: f64,
}

/// The two-axis sensors of a scenario and the settings only they use.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TwoAxisSensors {
    /// Earth horizon sensors, in file order.
    pub earth: Vec<EarthSensor>,
    /// Their common radiance error, when given.
    pub radiance: Option<EarthRadiance>,
    /// Fine sun sensors, in file order.
    pub sun: Vec<SunSensor>,
    /// Index into [`Scenario::seasons`] of the Sun the sun sensors see.
    pub season: usize,
    /// The Earth's shadow model for the sun sensors' eclipses.
    pub shadow_model: crate::ephem::eclipse::ShadowModel,
    /// False for the what-if `covariance.shadow_model = "none"`: no eclipse.
    pub eclipses: bool,
}

impl TwoAxisSensors {
    /// True when the scenario has any.
    pub fn any(&self) -> bool {
        !self.earth.is_empty() || !self.sun.is_empty()
    }
}

/// A named attitude case: constant offsets from LVLH.
#[derive(Debug, Clone, PartialEq)]
pub struct AttitudeCase {
    /// Case name.
    pub name: String,
    /// Offsets from LVLH.
    pub offsets: EulerOffsets,
}

/// A named season of the paper's seasonal Sun model.
#[derive(Debug, Clone, PartialEq)]
pub struct Season {
    /// Season name.
    pub name: String,
    /// Sun (and optional Moon) directions.
    pub sun: SeasonalSun,
}

/// Checked keep-out scan settings.
#[derive(Debug, Clone, PartialEq)]
pub struct KeepoutSettings {
    /// Scan length, s.
    pub duration_s: f64,
    /// Sampling step, s.
    pub step_s: f64,
    /// Atmosphere height added to the Earth radius for the limb, km.
    pub atmosphere_height_km: f64,
    /// Index into [`Scenario::attitude_cases`] of the figure case.
    pub figure_attitude: usize,
    /// Index into [`Scenario::seasons`] of the figure case.
    pub figure_season: usize,
}

/// A validated scenario: every value finite, in range and in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Title.
    pub name: String,
    /// The orbit.
    pub orbit: CircularOrbit,
    /// True when the inclination came from the J2 sun-synchronous condition.
    pub inclination_from_j2: bool,
    /// Keep-out scan settings.
    pub keepout: KeepoutSettings,
    /// Attitude cases, in file order.
    pub attitude_cases: Vec<AttitudeCase>,
    /// Seasons, in file order.
    pub seasons: Vec<Season>,
    /// Star trackers, in file order.
    pub trackers: Vec<TrackerGeometry>,
    /// Each tracker's noise and bias, parallel to `trackers`.
    pub tracker_noise: Vec<TrackerNoise>,
    /// Each tracker's misalignment and field-of-view error (truth only),
    /// parallel to `trackers` (all zero by default).
    pub tracker_errors: Vec<crate::sensors::TrackerErrors>,
    /// Covariance-analysis settings.
    pub covariance: CovarianceSettings,
    /// Monte Carlo settings.
    pub montecarlo: MonteCarloSettings,
    /// Knowledge requirements.
    pub requirements: Requirements,
    /// A dated mission, when given.
    pub mission: Option<Mission>,
    /// Body-fixed obstruction cones, in file order (may be empty).
    pub obstructions: Vec<Obstruction>,
    /// Earth horizon and fine sun sensors (covariance only; none by default).
    pub two_axis: TwoAxisSensors,
    /// A trade study (`[sweep]`), when given.
    pub sweep: Option<SweepSpec>,
    /// The conventional design `adkit report` sets beside this one
    /// (`report.baseline`; none by default).
    pub report_baseline: super::raw::ReportBaseline,
}

/// How the dated mission's orbit is given.
#[derive(Debug, Clone)]
pub enum MissionOrbit {
    /// The `[orbit]` circle placed at the start epoch (node from LTAN and the mean Sun).
    Circular(crate::orbit::kepler::KeplerianElements),
    /// A TLE through SGP4.
    Tle(Box<crate::orbit::tle::TleOrbit>),
}

impl PartialEq for MissionOrbit {
    fn eq(&self, other: &Self) -> bool {
        match (self, other) {
            (MissionOrbit::Circular(a), MissionOrbit::Circular(b)) => a == b,
            (MissionOrbit::Tle(a), MissionOrbit::Tle(b)) => {
                a.norad_id() == b.norad_id() && a.epoch() == b.epoch()
            }
            _ => false,
        }
    }
}

/// A checked dated mission.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    /// Start epoch.
    pub start: hifitime::Epoch,
    /// Length, s.
    pub duration_s: f64,
    /// The event search's longest step, s (an upper bound: the finder's
    /// steps are bounded by the angles' rates).
    pub step_s: f64,
    /// Attitude case index.
    pub attitude: usize,
    /// The orbit; time 0 is `start`.
    pub orbit: MissionOrbit,
    /// Seconds from the orbit's own epoch to `start` (TLE epochs differ).
    pub orbit_offset_s: f64,
    /// Most outage candidates the mission study runs the covariance through
    /// when it looks for the worst outage by its effect.
    pub outage_candidates_max: usize,
    /// The attitude schedule (`[[mission.attitude_schedule]]`), when given.
    pub schedule: Option<ScheduleSpec>,
}

/// A checked attitude schedule: segments in time order, not overlapping,
/// inside the mission span (times in s since `mission.start`).
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduleSpec {
    /// The segments, in time order.
    pub segments: Vec<ScheduleSegment>,
    /// The slew limits (`[mission.slew]`).
    pub slew: crate::attitude::SlewLimits,
    /// The scenario file named in messages about the schedule (errors found
    /// only when the schedule is flown, such as a slew that does not fit).
    pub origin: String,
}

/// One checked schedule segment.
#[derive(Debug, Clone, PartialEq)]
pub struct ScheduleSegment {
    /// Name.
    pub name: String,
    /// Start, s since `mission.start`.
    pub start_s: f64,
    /// End (exclusive), s since `mission.start`.
    pub end_s: f64,
    /// The mode and its parameters.
    pub mode: ScheduleMode,
}

/// A checked segment mode (SI; see docs/attitude-schedule.md).
#[derive(Debug, Clone, PartialEq)]
pub enum ScheduleMode {
    /// LVLH hold with offsets.
    Lvlh(crate::attitude::EulerOffsets),
    /// Inertial hold, `q_eci_from_body` (Hamilton, active).
    Inertial(nalgebra::UnitQuaternion<f64>),
    /// A body axis on a ground site.
    Target {
        /// The site.
        site: crate::attitude::pointing::GroundSite,
        /// The pointed body axis.
        axis_body: nalgebra::Unit<nalgebra::Vector3<f64>>,
        /// The yaw rule.
        yaw: crate::attitude::pointing::YawRule,
    },
    /// A body axis on the Sun.
    Sun {
        /// The body axis on the Sun.
        axis_body: nalgebra::Unit<nalgebra::Vector3<f64>>,
        /// The body axis toward the secondary reference.
        secondary_body: nalgebra::Unit<nalgebra::Vector3<f64>>,
        /// The secondary reference.
        secondary: crate::attitude::pointing::SunSecondary,
    },
    /// Nadir with ground-track yaw steering.
    NadirYawSteering,
    /// A CCSDS AEM file: `file` as written and its path resolved against
    /// the scenario file's folder.
    Aem {
        /// As written in the scenario.
        file: String,
        /// Resolved (relative to the scenario file; as written for the
        /// embedded default and absolute paths).
        path: std::path::PathBuf,
    },
}

/// Checked Monte Carlo settings.
#[derive(Debug, Clone, PartialEq)]
pub struct MonteCarloSettings {
    /// Number of runs.
    pub runs: u32,
    /// Campaign seed.
    pub seed: u64,
    /// Run length, s.
    pub duration_s: f64,
    /// Index of the covariance case whose outages the runs use.
    pub case: usize,
    /// A mission's Monte Carlo starts this long before the peak window
    /// (`montecarlo.mission_lead_orbits` × period), s.
    pub mission_lead_s: f64,
}

/// Knowledge requirements per axis (roll, pitch, yaw), 3σ, SI.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Requirements {
    /// Attitude knowledge, rad (3σ).
    pub attitude_knowledge_rad_3sigma: Option<[f64; 3]>,
    /// Drift knowledge, rad/s (3σ).
    pub drift_rad_per_s_3sigma: Option<[f64; 3]>,
    /// Keep-out availability: at least this many trackers available at
    /// every instant, 1 ≤ k ≤ number of trackers (absent in the file: every
    /// tracker, so k = n).
    pub trackers_available_min: usize,
    /// True when `trackers_available_min` was given (false: k = n by default).
    pub trackers_available_min_given: bool,
    /// Optional: the k available trackers must include k whose boresights
    /// are pairwise at least this far apart, rad.
    pub available_separation_min_rad: Option<f64>,
}

/// A body-fixed obstruction cone (`[[obstructions]]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Obstruction {
    /// Name.
    pub name: String,
    /// Cone axis, body frame.
    pub direction_body: nalgebra::Unit<nalgebra::Vector3<f64>>,
    /// Half-angle every boresight must stay outside, rad.
    pub half_angle_rad: f64,
}

/// How tracker measurements reach the filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeasurementMode {
    /// One body-attitude measurement from the tracker assembly (the paper).
    Fused,
    /// One measurement per tracker through its mounting.
    PerTracker,
}

/// An outage, resolved to tracker indices.
#[derive(Debug, Clone, PartialEq)]
pub enum OutageSpec {
    /// `count` evenly spaced gaps per orbit of `duration_s`, the first
    /// starting `first_start_s` after the ascending node.
    PerOrbit {
        /// Trackers blocked.
        trackers: Vec<usize>,
        /// Gaps per orbit.
        count: u32,
        /// Length of each gap, s.
        duration_s: f64,
        /// Start of the first gap, s after the node.
        first_start_s: f64,
    },
    /// One absolute interval.
    Interval {
        /// Trackers blocked.
        trackers: Vec<usize>,
        /// The interval, s.
        interval: Interval,
    },
}

/// A named covariance case.
#[derive(Debug, Clone, PartialEq)]
pub struct CovarianceCase {
    /// Case name.
    pub name: String,
    /// Its outages.
    pub outages: Vec<OutageSpec>,
}

/// `[filter.estimate]`, checked: every carried source exists in the truth.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct EstimateSettings {
    /// The gyro scale factors.
    pub gyro_scale_factor: crate::covariance::StateChoice,
    /// The gyro misalignments.
    pub gyro_misalignment: crate::covariance::StateChoice,
    /// Every measurement channel's tracker bias block (the filter-wide
    /// `filter.estimate.tracker_bias`).
    pub tracker_bias: crate::covariance::StateChoice,
    /// Per head, parallel to `Scenario::trackers`: `[[trackers]]
    /// estimate_bias` where given (per-tracker measurement only), which
    /// overrides `tracker_bias` for that head's channel. Empty when no head
    /// gives one.
    pub tracker_bias_per_head: Vec<Option<crate::covariance::StateChoice>>,
}

impl EstimateSettings {
    /// Head `i`'s tracker-bias choice: its own `estimate_bias`, else the
    /// filter-wide key.
    pub fn tracker(&self, i: usize) -> crate::covariance::StateChoice {
        self.tracker_bias_per_head
            .get(i)
            .copied()
            .flatten()
            .unwrap_or(self.tracker_bias)
    }

    /// True when some channel's tracker bias is carried.
    pub fn any_tracker_carried(&self) -> bool {
        self.tracker_bias.carried()
            || self
                .tracker_bias_per_head
                .iter()
                .flatten()
                .any(|c| c.carried())
    }
}

/// Checked covariance-analysis settings (SI, 1σ).
#[derive(Debug, Clone, PartialEq)]
pub struct CovarianceSettings {
    /// The gyro.
    pub gyro: GyroModel,
    /// Fused or per-tracker.
    pub measurement: MeasurementMode,
    /// The fused measurement's noise (fused mode).
    pub fused: TrackerNoise,
    /// Update interval, s.
    pub update_interval_s: f64,
    /// Windows touching an outage.
    pub partial_windows: PartialWindowPolicy,
    /// Initial attitude uncertainty, rad.
    pub initial_attitude_sigma_rad: f64,
    /// `adkit filter`: largest plausible measured body rate, rad/s.
    pub max_rate_rad_per_s: f64,
    /// `adkit filter`: innovation gate, σ (Mahalanobis distance of a
    /// tracker residual; `inf`: no gate).
    pub innovation_gate_sigma: f64,
    /// Run length, s.
    pub duration_s: f64,
    /// Index of the attitude case used for the body rate.
    pub attitude: usize,
    /// The cases.
    pub cases: Vec<CovarianceCase>,
    /// How a case's headline numbers are computed
    /// ([`crate::study::covariance::summarise_case`]).
    pub method: SummaryMethod,
    /// The span of the `covariance` command's time series and of the
    /// covariance figures: the last this many orbits (at least 1, so the
    /// peak window is inside; the run's length or more: the whole run).
    pub series_orbits: f64,
    /// What the filter does with each calibration source (`[filter.estimate]`;
    /// the tracker choice applies to every measurement channel).
    pub estimate: EstimateSettings,
}

impl Scenario {
    /// Index of the attitude case called `name`.
    pub fn attitude_index(&self, name: &str) -> Option<usize> {
        self.attitude_cases.iter().position(|c| c.name == name)
    }

    /// Index of the season called `name`.
    pub fn season_index(&self, name: &str) -> Option<usize> {
        self.seasons.iter().position(|c| c.name == name)
    }

    /// Local time of the ascending node, hours in [0, 24).
    pub fn ltan_hours(&self) -> f64 {
        (12.0 + self.orbit.raan_from_sun_rad.to_degrees() / DEG_PER_HOUR_ANGLE).rem_euclid(24.0)
    }

    /// Things the scenario allows but probably does not mean, one line each:
    /// an inclination given with a node local time that is more than
    /// [`SSO_WARNING_DEG`] from the J2 sun-synchronous one (the local time
    /// would drift, while the seasonal analyses hold it fixed).
    pub fn warnings(&self) -> Vec<String> {
        let mut out = self.sun_sensor_warnings();
        if self.inclination_from_j2 {
            return out;
        }
        let o = &self.orbit;
        let given = o.inclination_rad.to_degrees();
        match CircularOrbit::sun_synchronous_inclination_rad(o.altitude_km) {
            Ok(sso) if (given - sso.to_degrees()).abs() > SSO_WARNING_DEG => {
                let drift_deg_per_day = (o.node_rate_rad_per_s()
                    - crate::constants::SUN_SYNCHRONOUS_NODE_RATE_RAD_PER_S)
                    .to_degrees()
                    * crate::constants::S_PER_DAY;
                out.push(format!(
                    "orbit.inclination_deg = {} is {:.2} deg from the J2 sun-synchronous \
                     inclination at {} km ({:.2} deg): its node drifts {:+.3} deg/day \
                     against the mean Sun, but the seasonal analyses hold the node's local \
                     time fixed; omit inclination_deg to use the sun-synchronous value",
                    // Shown as written: the value went through radians.
                    format_number((given * 1e9).round() / 1e9),
                    (given - sso.to_degrees()).abs(),
                    format_number(o.altitude_km),
                    sso.to_degrees(),
                    drift_deg_per_day
                ));
            }
            Ok(_) => {}
            Err(_) => out.push(format!(
                "orbit: no sun-synchronous orbit exists at {} km: the node's local time \
                 drifts, but the seasonal analyses hold it fixed",
                format_number(o.altitude_km)
            )),
        }
        out
    }
}

impl Scenario {
    /// One warning per sun sensor that never sees the Sun over an orbit of
    /// the covariance attitude's LVLH hold in `covariance.season` (outside
    /// its cone at every 2 s, or only in eclipse): it would add nothing.
    pub fn sun_sensor_warnings(&self) -> Vec<String> {
        use crate::ephem::SunMoonSource;
        use crate::keepout::Scene;
        let ta = &self.two_axis;
        if ta.sun.is_empty() {
            return Vec::new();
        }
        let season = &self.seasons[ta.season];
        let hold = crate::attitude::LvlhHold::new(
            self.orbit,
            self.attitude_cases[self.covariance.attitude].offsets,
        );
        let scene = crate::keepout::LvlhScene::seasonal(hold, &season.sun);
        let period = self.orbit.period_s();
        let eclipses = if !ta.eclipses {
            Vec::new()
        } else {
            crate::keepout::eclipse::eclipse_intervals(
                &self.orbit,
                &season.sun,
                ta.shadow_model,
                1.0,
                Interval::new(0.0, period),
                &crate::keepout::events::StepLimits::new(period / 20.0, 1e-3),
            )
            .unwrap_or_default()
        };
        let step_s = 2.0;
        let sun_body: Vec<(f64, nalgebra::Vector3<f64>)> = (0..=(period / step_s) as usize)
            .map(|k| k as f64 * step_s)
            .filter(|t| !eclipses.iter().any(|e| e.contains(*t)))
            .map(|t| {
                let snap = scene.snapshot(t);
                (
                    t,
                    snap.dcm_eci_from_body.inverse() * season.sun.sun_eci(t).into_inner(),
                )
            })
            .collect();
        ta.sun
            .iter()
            .filter(|s| {
                let cos = s.fov_half_angle_rad.cos();
                !sun_body
                    .iter()
                    .any(|(_, v)| v.dot(&s.boresight_body) >= cos * v.norm())
            })
            .map(|s| {
                format!(
                    "sun_sensors.{}: the Sun never enters its {} deg field of view in season \"{}\" \
                     under the covariance attitude \"{}\" (or only in eclipse): it adds no \
                     measurement; check boresight_body and fov_half_angle_deg",
                    s.name,
                    format_number((s.fov_half_angle_rad.to_degrees() * 1e9).round() / 1e9),
                    season.name,
                    self.attitude_cases[self.covariance.attitude].name
                )
            })
            .collect()
    }
}

/// How far (deg) a given inclination may be from the J2 sun-synchronous one
/// before [`Scenario::warnings`] warns.
pub const SSO_WARNING_DEG: f64 = 0.5;

pub use super::raw::SweepMode;

/// One value of a swept key, as TOML has it.
#[derive(Debug, Clone, PartialEq)]
pub enum SweepValue {
    /// A float (ranges give floats).
    Float(f64),
    /// An integer.
    Integer(i64),
    /// A boolean.
    Bool(bool),
    /// A string.
    String(String),
}

impl SweepValue {
    /// The value as the right-hand side of a `--set` (TOML text that parses
    /// back to the same value; floats shortest, as messages write them).
    pub fn toml_text(&self) -> String {
        match self {
            SweepValue::Float(v) if v.is_nan() => "nan".into(),
            SweepValue::Float(v) if v.is_infinite() => {
                if *v > 0.0 {
                    "inf".into()
                } else {
                    "-inf".into()
                }
            }
            SweepValue::Float(v) => format_number(*v),
            SweepValue::Integer(i) => i.to_string(),
            SweepValue::Bool(b) => b.to_string(),
            SweepValue::String(s) => toml_edit::Value::from(s.as_str()).to_string(),
        }
    }

    /// The value as a number, when it is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            SweepValue::Float(v) => Some(*v),
            SweepValue::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }
}

/// One swept key: its path as `--set` takes it, and its values in order.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepKey {
    /// The key path exactly as written (`gyro.arw_deg_per_sqrt_s_3sigma`).
    pub path: String,
    /// Its values (ranges expanded).
    pub values: Vec<SweepValue>,
}

/// A checked sweep spec: keys in the order written, each with at least one
/// value, and at most [`super::resources::MAX_SWEEP_DESIGNS`] designs.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    /// The file the spec was read from (a spec file, or the scenario whose
    /// `[sweep]` it is), named in messages about its keys.
    pub origin: String,
    /// Grid or zip.
    pub mode: SweepMode,
    /// The keys.
    pub keys: Vec<SweepKey>,
}

impl SweepSpec {
    /// Number of designs: the product of the list lengths (grid) or their
    /// common length (zip).
    pub fn design_count(&self) -> usize {
        match self.mode {
            SweepMode::Grid => self
                .keys
                .iter()
                .fold(1usize, |n, k| n.saturating_mul(k.values.len())),
            SweepMode::Zip => self.keys.first().map_or(0, |k| k.values.len()),
        }
    }

    /// The value index of each key in design `i` (`i < design_count()`):
    /// in a grid the last key varies fastest.
    pub fn design_indices(&self, i: usize) -> Vec<usize> {
        match self.mode {
            SweepMode::Zip => vec![i; self.keys.len()],
            SweepMode::Grid => {
                let mut rest = i;
                let mut out = vec![0; self.keys.len()];
                for (k, key) in self.keys.iter().enumerate().rev() {
                    let n = key.values.len();
                    out[k] = rest % n;
                    rest /= n;
                }
                out
            }
        }
    }

    /// The values of design `i`, one per key.
    pub fn design(&self, i: usize) -> Vec<&SweepValue> {
        self.design_indices(i)
            .into_iter()
            .zip(&self.keys)
            .map(|(j, k)| &k.values[j])
            .collect()
    }

    /// The `--set` overrides that make design `i`.
    pub fn overrides(&self, i: usize) -> Vec<String> {
        self.design(i)
            .into_iter()
            .zip(&self.keys)
            .map(|(v, k)| format!("{}={}", k.path, v.toml_text()))
            .collect()
    }
}
