//! The scenario file as written: serde structs that mirror the TOML exactly.
//!
//! Every key carries its unit (and sigma level) in its name. Nothing here is
//! validated; [`super::Scenario::from_raw`] does that in one step.

use serde::{Deserialize, Deserializer, Serialize};

/// An optional fixed-length array that refuses extra elements as well as
/// missing ones (serde's own `[T; N]` silently drops extra elements).
fn exact_array<'de, D, T, const N: usize>(d: D) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    let Some(v) = Option::<Vec<T>>::deserialize(d)? else {
        return Ok(None);
    };
    let n = v.len();
    <[T; N]>::try_from(v).map(Some).map_err(|_| {
        serde::de::Error::invalid_length(n, &format!("an array of length {N}").as_str())
    })
}

/// A string choice (`filter.measurement = "fused"`): read as a string first,
/// so that a value of another type gets serde's "expected a string", then
/// as the enum `T`, whose unknown values get serde's "unknown variant `x`,
/// expected ..." (which the loader turns into a one-line error listing the
/// allowed values).
fn choice<'de, D, T>(d: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    let s = String::deserialize(d)?;
    T::deserialize(serde::de::value::StrDeserializer::<D::Error>::new(&s))
}

/// `filter.measurement`: how tracker measurements reach the filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Measurement {
    /// One attitude measurement from the tracker assembly, as the paper.
    Fused,
    /// One measurement per tracker through its mounting.
    PerTracker,
}

/// `filter.partial_windows`: update windows that touch an outage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PartialWindows {
    /// Skip the channel's update.
    Skip,
    /// Update with the samples outside the outage.
    UseValidSamples,
}

/// `covariance.method`: how the headline numbers of a case are computed
/// when only they are wanted (sweeps, inverse design).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum CovarianceMethod {
    /// The steady-state and periodic solvers where they apply, else the transient.
    #[default]
    Auto,
    /// The steady-state and periodic solvers only.
    Steady,
    /// Step the whole run.
    Transient,
}

/// A `filter.estimate` choice: what the filter does with one error source.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum EstimateChoice {
    /// Truth only: the filter does not model it.
    #[default]
    Ignore,
    /// Schmidt-Kalman consider states (covariance carried, never corrected).
    Consider,
    /// Extra filter states.
    Estimate,
}

/// `[filter.estimate]`: per error source, estimate it, consider it or
/// ignore it (the default; a table with every source ignored is not
/// written back).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RawEstimate {
    /// The gyro scale factors (3 states; the truth needs `gyro.scale_factor_ppm_*`).
    #[serde(deserialize_with = "choice")]
    pub gyro_scale_factor: EstimateChoice,
    /// The gyro misalignments (6 states; the truth needs `gyro.misalignment_arcsec_*`).
    #[serde(deserialize_with = "choice")]
    pub gyro_misalignment: EstimateChoice,
    /// Every measurement channel's tracker-axis bias block (3 states each:
    /// its constant bias and head misalignment).
    #[serde(deserialize_with = "choice")]
    pub tracker_bias: EstimateChoice,
}

impl RawEstimate {
    /// True when every source is ignored.
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// An outage's `kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutageKind {
    /// Evenly spaced gaps every orbit.
    PerOrbit,
    /// One absolute interval.
    Interval,
}

/// The whole file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    /// Free-text title.
    pub name: String,
    /// The orbit.
    pub orbit: RawOrbit,
    /// Keep-out analysis settings.
    #[serde(default)]
    pub keepout: RawKeepoutSettings,
    /// Attitude cases (`[[attitude]]`).
    pub attitude: Vec<RawAttitudeCase>,
    /// Seasons (`[[seasons]]`).
    pub seasons: Vec<RawSeason>,
    /// Star trackers (`[[trackers]]`; may be absent when the scenario has
    /// Earth or sun sensors).
    #[serde(default)]
    pub trackers: Vec<RawTracker>,
    /// Earth horizon sensors (`[[earth_sensors]]`), covariance only.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub earth_sensors: Vec<RawEarthSensor>,
    /// The Earth sensors' radiance error (`[earth_radiance]`), truth only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub earth_radiance: Option<RawEarthRadiance>,
    /// Fine sun sensors (`[[sun_sensors]]`), covariance only.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sun_sensors: Vec<RawSunSensor>,
    /// The gyro (`[gyro]`).
    #[serde(default)]
    pub gyro: RawGyro,
    /// Filter timing and measurement model (`[filter]`).
    #[serde(default)]
    pub filter: RawFilter,
    /// The fused attitude measurement (`[fused_measurement]`), used when
    /// `filter.measurement = "fused"`.
    #[serde(default)]
    pub fused_measurement: RawTrackerNoise,
    /// Covariance analysis cases (`[covariance]`).
    #[serde(default)]
    pub covariance: RawCovariance,
    /// Monte Carlo settings (`[montecarlo]`).
    #[serde(default)]
    pub montecarlo: RawMonteCarlo,
    /// Pointing-knowledge requirements (`[requirements]`).
    #[serde(default)]
    pub requirements: RawRequirements,
    /// A dated mission (`[mission]`): real Sun, Moon and orbit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mission: Option<RawMission>,
    /// Body-fixed obstruction cones (`[[obstructions]]`: solar arrays,
    /// antennas) that no tracker field of view may include.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstructions: Vec<RawObstruction>,
    /// A trade study (`[sweep]`), run by `adkit sweep` and `adkit report`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sweep: Option<RawSweep>,
    /// What `adkit report` adds (`[report]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub report: Option<RawReport>,
}

/// `[report]`: what the design report shows beyond the scenario's own
/// studies.
#[derive(Debug, Clone, Copy, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawReport {
    /// The conventional design the report sets beside this one on the same
    /// orbit (absent: `"none"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline: Option<ReportBaseline>,
}

/// `report.baseline`: the conventional attitude-determination design the
/// report compares with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ReportBaseline {
    /// No comparison.
    #[default]
    None,
    /// The paper's KOMPSAT baseline (`examples/kompsat/scenario.toml`:
    /// gyros, two Earth horizon sensors, two fine sun sensors) flown on the
    /// scenario's orbit.
    Kompsat,
}

impl ReportBaseline {
    /// The name as the file writes it.
    pub fn as_str(self) -> &'static str {
        match self {
            ReportBaseline::None => "none",
            ReportBaseline::Kompsat => "kompsat",
        }
    }
}

/// `[[obstructions]]`: a keep-out cone fixed in the body frame (a solar
/// array, an antenna): every tracker boresight must stay at least
/// `half_angle_deg` from `direction_body` (the half-angle includes the
/// tracker's field of view and any margin the user wants).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawObstruction {
    /// Name (used in messages and outputs).
    pub name: String,
    /// Cone axis in the body frame (normalised on load); required.
    #[serde(default, deserialize_with = "exact_array")]
    pub direction_body: Option<[f64; 3]>,
    /// Cone half-angle, deg, in (0, 180).
    pub half_angle_deg: f64,
}

/// `[sweep]`'s `mode`: how the keys' value lists make designs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SweepMode {
    /// Every combination of the keys' values (the first key varies slowest).
    Grid,
    /// The keys stepped together (all lists of one length).
    Zip,
}

fn default_sweep_mode() -> SweepMode {
    SweepMode::Grid
}

/// `[sweep]`: a trade study over scenario keys.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawSweep {
    /// `"grid"` (default) or `"zip"`.
    #[serde(default = "default_sweep_mode", deserialize_with = "choice")]
    pub mode: SweepMode,
    /// `[sweep.keys]`: scenario key paths (as `--set` takes them) with a
    /// list of values, `{ from, to, count }` or `{ log_from, to, count }`.
    pub keys: OrderedTable,
}

/// A separate sweep spec file: a `[sweep]` table and nothing else.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawSweepFile {
    /// The spec.
    pub sweep: RawSweep,
}

/// A TOML table kept in the order it is written (the order of a sweep's
/// keys is the order of its designs).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct OrderedTable(pub Vec<(String, toml::Value)>);

impl<'de> Deserialize<'de> for OrderedTable {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = OrderedTable;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a table")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<OrderedTable, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = map.next_entry::<String, toml::Value>()? {
                    out.push((k, v));
                }
                Ok(OrderedTable(out))
            }
        }
        d.deserialize_map(Visit)
    }
}

impl Serialize for OrderedTable {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

/// `[mission]`: dated keep-out timelines.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawMission {
    /// Start epoch (ISO 8601, UTC unless a time scale is given).
    pub start: String,
    /// Length, days.
    pub duration_days: f64,
    /// The event search's longest step, s (its steps are bounded by the
    /// angles' rates so that none crosses a keep-out boundary).
    #[serde(default = "default_mission_step")]
    pub step_s: f64,
    /// Attitude case flown (absent: `nominal` if there is one, else the first).
    pub attitude: Option<String>,
    /// Two-line elements; absent: the `[orbit]` circle at `start`, its node
    /// advancing at the J2 rate.
    #[serde(default, deserialize_with = "exact_array")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tle: Option<[String; 2]>,
    /// Most outage candidates (distinct outage patterns) `mission` runs the
    /// covariance through to find the worst by its effect, 1 to 64.
    #[serde(default = "default_outage_candidates")]
    pub outage_candidates_max: u32,
    /// Slew limits between schedule segments (`[mission.slew]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slew: Option<RawSlew>,
    /// The attitude schedule (`[[mission.attitude_schedule]]`): segments of
    /// pointing modes; outside them the mission's attitude case flies.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub attitude_schedule: Vec<RawScheduleSegment>,
}

/// `[mission.slew]`: eigenaxis slew limits.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawSlew {
    /// Largest slew rate, deg/s.
    #[serde(default = "default_slew_rate")]
    pub rate_max_deg_per_s: f64,
    /// Largest slew acceleration, deg/s².
    #[serde(default = "default_slew_accel")]
    pub accel_max_deg_per_s2: f64,
}

impl Default for RawSlew {
    fn default() -> Self {
        Self {
            rate_max_deg_per_s: default_slew_rate(),
            accel_max_deg_per_s2: default_slew_accel(),
        }
    }
}

fn default_slew_rate() -> f64 {
    1.0
}

fn default_slew_accel() -> f64 {
    0.1
}

/// A schedule segment's `mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ScheduleModeName {
    /// LVLH hold with roll/pitch/yaw offsets.
    Lvlh,
    /// Inertial hold.
    Inertial,
    /// A body axis on a ground site.
    Target,
    /// A body axis on the Sun.
    Sun,
    /// Nadir with ground-track yaw steering.
    NadirYawSteering,
    /// A CCSDS AEM file.
    Aem,
}

/// `[[mission.attitude_schedule]]`: one segment. Which keys a mode takes is
/// checked in `validate/schedule.rs`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawScheduleSegment {
    /// Name (messages, reports).
    pub name: String,
    /// Start epoch (ISO 8601); or `start_offset_s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<String>,
    /// Start, s after `mission.start`; or `start`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_offset_s: Option<f64>,
    /// End epoch (ISO 8601, exclusive); or `duration_s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end: Option<String>,
    /// Length, s; or `end`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// The pointing mode.
    #[serde(deserialize_with = "choice")]
    pub mode: ScheduleModeName,
    /// `lvlh`: roll offset, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub roll_deg: Option<f64>,
    /// `lvlh`: pitch offset, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch_deg: Option<f64>,
    /// `lvlh`: yaw offset, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw_deg: Option<f64>,
    /// `inertial`: `q_eci_from_body`, scalar first `[w, x, y, z]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q_eci_from_body: Option<Vec<f64>>,
    /// `target`: geodetic latitude, deg (WGS-84).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lat_deg: Option<f64>,
    /// `target`: east longitude, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lon_deg: Option<f64>,
    /// `target`: height above the ellipsoid, km (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alt_km: Option<f64>,
    /// `target`, `sun`: the pointed body axis (`"+z"` for targets, `"+x"`
    /// for the Sun by default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<String>,
    /// `target`: `"zero-yaw"` (default) or `"sun-in-xz"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub yaw: Option<String>,
    /// `sun`: the body axis turned toward `secondary` (default `"+z"`, or
    /// `"+x"` when `axis` is ±z).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub secondary_axis: Option<String>,
    /// `sun`: `"nadir"` (default), `"orbit-normal"` or `"celestial-pole"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub secondary: Option<String>,
    /// `aem`: the AEM file, relative to the scenario file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
}

fn default_mission_step() -> f64 {
    600.0
}

/// A campaign seed: a TOML integer from 0, or a string of decimal digits
/// for the seeds above TOML's integer range (2⁶³ − 1) that `--seed`
/// accepts (`--set montecarlo.seed=18446744073709551615` gives one).
fn seed_de<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
    struct Seed;
    const EXPECTED: &str =
        "a whole number from 0 to 18446744073709551615 (above 9223372036854775807 as a string of digits)";
    impl serde::de::Visitor<'_> for Seed {
        type Value = u64;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str(EXPECTED)
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<u64, E> {
            Ok(v)
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<u64, E> {
            u64::try_from(v)
                .map_err(|_| E::invalid_value(serde::de::Unexpected::Signed(v), &EXPECTED))
        }
        fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<u64, E> {
            v.trim()
                .parse()
                .map_err(|_| E::invalid_value(serde::de::Unexpected::Str(v), &EXPECTED))
        }
    }
    d.deserialize_any(Seed)
}

/// Writes a seed as [`seed_de`] reads it: an integer where TOML has one.
fn seed_ser<S: serde::Serializer>(seed: &u64, s: S) -> Result<S::Ok, S::Error> {
    match i64::try_from(*seed) {
        Ok(v) => s.serialize_i64(v),
        Err(_) => s.serialize_str(&seed.to_string()),
    }
}

fn default_outage_candidates() -> u32 {
    8
}

/// `[montecarlo]`: runs of truth simulation plus filter.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawMonteCarlo {
    /// Number of runs.
    pub runs: u32,
    /// Seed of the whole campaign (0 to 2⁶⁴ − 1, as `--seed`; above TOML's
    /// integer range, 2⁶³ − 1, written as a string of digits).
    #[serde(deserialize_with = "seed_de", serialize_with = "seed_ser")]
    pub seed: u64,
    /// Run length, orbits.
    pub orbits: f64,
    /// The covariance case whose outages the runs use (absent: `lunar-gap`
    /// if there is one, else the first).
    pub case: Option<String>,
    /// `adkit mission --runs`: how many orbits before the peak window (the
    /// worst outage's start) the runs start, from the covariance analysis's
    /// state there (absent: 1; at least the window's lead: the whole
    /// window).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mission_lead_orbits: Option<f64>,
}

impl Default for RawMonteCarlo {
    fn default() -> Self {
        Self {
            runs: 50,
            seed: 1,
            orbits: 10.0,
            case: None,
            mission_lead_orbits: None,
        }
    }
}

/// `[requirements]`: optional knowledge requirements, per axis (roll, pitch, yaw).
#[derive(Debug, Clone, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RawRequirements {
    /// Attitude knowledge, arcsec, 3σ, per axis.
    #[serde(deserialize_with = "exact_array")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub attitude_knowledge_arcsec_3sigma: Option<[f64; 3]>,
    /// Gyro drift (bias) knowledge, deg/h, 3σ, per axis.
    #[serde(deserialize_with = "exact_array")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub drift_deg_per_hr_3sigma: Option<[f64; 3]>,
    /// Keep-out availability: at least this many trackers must be available
    /// at every instant (absent: every tracker).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trackers_available_min: Option<u32>,
    /// Optional: the available trackers counted towards
    /// `trackers_available_min` must include a set of that size whose
    /// boresights are pairwise at least this far apart, deg.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub available_separation_min_deg: Option<f64>,
}

/// A noise or bias key in its two sigma forms, `<stem>_1sigma` and
/// `<stem>_3sigma`, as given (validation takes exactly one: see
/// `Check::sigma` in `validate/mod.rs`). Every such key of the file is a
/// pair of `Option<f64>` fields named so, read through [`SigmaPair::of`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SigmaPair {
    /// The dotted key path without its `_1sigma`/`_3sigma` suffix.
    pub stem: &'static str,
    /// `<stem>_1sigma`.
    pub one: Option<f64>,
    /// `<stem>_3sigma`.
    pub three: Option<f64>,
}

impl SigmaPair {
    /// The pair `stem` (a key name without its suffix) from its two fields.
    pub fn of(stem: &'static str, one: Option<f64>, three: Option<f64>) -> Self {
        Self { stem, one, three }
    }
    /// Whether either form is given.
    pub fn given(&self) -> bool {
        self.one.is_some() || self.three.is_some()
    }
}

/// Sets `<stem>_3sigma` to `default_3sigma` when neither form of the pair
/// is given (the resolved document shows the default in the default's form).
pub fn fill_sigma_default(one: &Option<f64>, three: &mut Option<f64>, default_3sigma: f64) {
    if one.is_none() && three.is_none() {
        *three = Some(default_3sigma);
    }
}

/// `[gyro]`: the Farrenkopf gyro, with a Gauss-Markov bias instability.
/// Every noise and bias key has a `_1sigma` and a `_3sigma` form.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawGyro {
    /// Sample period, s.
    pub sample_period_s: f64,
    /// Angle random walk, deg/√s, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arw_deg_per_sqrt_s_1sigma: Option<f64>,
    /// Angle random walk, deg/√s, 3σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arw_deg_per_sqrt_s_3sigma: Option<f64>,
    /// Angle random walk, deg/√h, 1σ (datasheet unit; alternative).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arw_deg_per_sqrt_hr_1sigma: Option<f64>,
    /// Angle random walk, deg/√h, 3σ (datasheet unit; alternative).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arw_deg_per_sqrt_hr_3sigma: Option<f64>,
    /// Rate random walk, deg/√s³, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rrw_deg_per_sqrt_s3_1sigma: Option<f64>,
    /// Rate random walk, deg/√s³, 3σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rrw_deg_per_sqrt_s3_3sigma: Option<f64>,
    /// Rate random walk, deg/h/√h, 1σ (datasheet unit; alternative).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rrw_deg_per_hr_per_sqrt_hr_1sigma: Option<f64>,
    /// Rate random walk, deg/h/√h, 3σ (datasheet unit; alternative).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rrw_deg_per_hr_per_sqrt_hr_3sigma: Option<f64>,
    /// Bias stability, deg/h, 1σ, reached after `bias_stability_tau_s` as a
    /// random walk (alternative to RRW).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_stability_deg_per_hr_1sigma: Option<f64>,
    /// Bias stability, deg/h, 3σ, reached after `bias_stability_tau_s` (alternative to RRW).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_stability_deg_per_hr_3sigma: Option<f64>,
    /// Time over which the bias stability holds, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_stability_tau_s: Option<f64>,
    /// Bias instability: the Allan-deviation floor, deg/h, 1σ; a
    /// first-order Gauss-Markov bias in the truth (with
    /// `bias_instability_correlation_time_s`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_instability_deg_per_hr_1sigma: Option<f64>,
    /// Bias instability (Allan-deviation floor), deg/h, 3σ (= 3 × the floor).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_instability_deg_per_hr_3sigma: Option<f64>,
    /// Correlation time of the bias-instability Gauss-Markov process, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_instability_correlation_time_s: Option<f64>,
    /// Initial bias uncertainty, deg/h, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_bias_deg_per_hr_1sigma: Option<f64>,
    /// Initial bias uncertainty, deg/h, 3σ (neither form: 0.1).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_bias_deg_per_hr_3sigma: Option<f64>,
    /// Scale-factor error, ppm, 1σ (truth only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale_factor_ppm_1sigma: Option<f64>,
    /// Scale-factor error, ppm, 3σ (truth only; neither form: 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale_factor_ppm_3sigma: Option<f64>,
    /// Misalignment per off-diagonal element, arcsec, 1σ (truth only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub misalignment_arcsec_1sigma: Option<f64>,
    /// Misalignment per off-diagonal element, arcsec, 3σ (truth only; neither form: 0).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub misalignment_arcsec_3sigma: Option<f64>,
}

/// Defaults of `[gyro]` keys whose absence means a value, 3σ.
pub const DEFAULT_INITIAL_BIAS_DEG_PER_HR_3SIGMA: f64 = 0.1;

impl Default for RawGyro {
    fn default() -> Self {
        Self {
            sample_period_s: 0.25,
            arw_deg_per_sqrt_s_1sigma: None,
            arw_deg_per_sqrt_s_3sigma: None,
            arw_deg_per_sqrt_hr_1sigma: None,
            arw_deg_per_sqrt_hr_3sigma: None,
            rrw_deg_per_sqrt_s3_1sigma: None,
            rrw_deg_per_sqrt_s3_3sigma: None,
            rrw_deg_per_hr_per_sqrt_hr_1sigma: None,
            rrw_deg_per_hr_per_sqrt_hr_3sigma: None,
            bias_stability_deg_per_hr_1sigma: None,
            bias_stability_deg_per_hr_3sigma: None,
            bias_stability_tau_s: None,
            bias_instability_deg_per_hr_1sigma: None,
            bias_instability_deg_per_hr_3sigma: None,
            bias_instability_correlation_time_s: None,
            initial_bias_deg_per_hr_1sigma: None,
            initial_bias_deg_per_hr_3sigma: None,
            scale_factor_ppm_1sigma: None,
            scale_factor_ppm_3sigma: None,
            misalignment_arcsec_1sigma: None,
            misalignment_arcsec_3sigma: None,
        }
    }
}

impl RawGyro {
    /// Fills the keys whose absence means a value (resolved document).
    pub fn fill_sigma_defaults(&mut self) {
        fill_sigma_default(
            &self.initial_bias_deg_per_hr_1sigma,
            &mut self.initial_bias_deg_per_hr_3sigma,
            DEFAULT_INITIAL_BIAS_DEG_PER_HR_3SIGMA,
        );
        fill_sigma_default(
            &self.scale_factor_ppm_1sigma,
            &mut self.scale_factor_ppm_3sigma,
            0.0,
        );
        fill_sigma_default(
            &self.misalignment_arcsec_1sigma,
            &mut self.misalignment_arcsec_3sigma,
            0.0,
        );
    }
}

/// `[filter]`: timing, measurement model and the filter's own tuning.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawFilter {
    /// Update interval, s (a whole multiple of every tracker period).
    pub update_interval_s: f64,
    /// `"fused"` (one attitude measurement, as the paper) or `"per-tracker"`.
    #[serde(deserialize_with = "choice")]
    pub measurement: Measurement,
    /// `"skip"` a channel's update when its window touches an outage, or `"use-valid-samples"`.
    #[serde(deserialize_with = "choice")]
    pub partial_windows: PartialWindows,
    /// Initial attitude uncertainty per axis, arcsec, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_attitude_arcsec_1sigma: Option<f64>,
    /// Initial attitude uncertainty per axis, arcsec, 3σ (neither form: 30).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_attitude_arcsec_3sigma: Option<f64>,
    /// The filter's assumed angle random walk, deg/√h, 1σ (absent: the gyro's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub assumed_arw_deg_per_sqrt_hr_1sigma: Option<f64>,
    /// The filter's assumed angle random walk, deg/√h, 3σ (absent: the gyro's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub assumed_arw_deg_per_sqrt_hr_3sigma: Option<f64>,
    /// The filter's assumed rate random walk, deg/h/√h, 1σ (absent: the gyro's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub assumed_rrw_deg_per_hr_per_sqrt_hr_1sigma: Option<f64>,
    /// The filter's assumed rate random walk, deg/h/√h, 3σ (absent: the gyro's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub assumed_rrw_deg_per_hr_per_sqrt_hr_3sigma: Option<f64>,
    /// `adkit filter`: largest plausible body rate in a gyro file, deg/s.
    pub max_rate_deg_per_s: f64,
    /// `adkit filter`: innovation gate on each tracker sample's residual,
    /// in σ of its predicted covariance (Mahalanobis distance).
    pub innovation_gate_sigma: f64,
    /// Estimate, consider or ignore each calibration source (absent: ignore all).
    #[serde(skip_serializing_if = "RawEstimate::is_default")]
    pub estimate: RawEstimate,
}

/// Default of `filter.initial_attitude_arcsec_3sigma`.
pub const DEFAULT_INITIAL_ATTITUDE_ARCSEC_3SIGMA: f64 = 30.0;

impl Default for RawFilter {
    fn default() -> Self {
        Self {
            update_interval_s: 10.0,
            measurement: Measurement::Fused,
            partial_windows: PartialWindows::Skip,
            initial_attitude_arcsec_1sigma: None,
            initial_attitude_arcsec_3sigma: None,
            assumed_arw_deg_per_sqrt_hr_1sigma: None,
            assumed_arw_deg_per_sqrt_hr_3sigma: None,
            assumed_rrw_deg_per_hr_per_sqrt_hr_1sigma: None,
            assumed_rrw_deg_per_hr_per_sqrt_hr_3sigma: None,
            max_rate_deg_per_s: 10.0,
            innovation_gate_sigma: 8.0,
            estimate: RawEstimate::default(),
        }
    }
}

impl RawFilter {
    /// Fills the keys whose absence means a value (resolved document).
    pub fn fill_sigma_defaults(&mut self) {
        fill_sigma_default(
            &self.initial_attitude_arcsec_1sigma,
            &mut self.initial_attitude_arcsec_3sigma,
            DEFAULT_INITIAL_ATTITUDE_ARCSEC_3SIGMA,
        );
    }
}

/// Tracker noise keys (in `[fused_measurement]` and in each `[[trackers]]`),
/// each in a `_1sigma` and a `_3sigma` form.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawTrackerNoise {
    /// Sample period, s.
    pub sample_period_s: f64,
    /// Noise-equivalent angle per cross-boresight axis, arcsec, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nea_arcsec_1sigma: Option<f64>,
    /// Noise-equivalent angle per cross-boresight axis, arcsec, 3σ (neither form: 15).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nea_arcsec_3sigma: Option<f64>,
    /// Noise-equivalent angle about the boresight, arcsec, 1σ (absent: same as cross).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nea_about_boresight_arcsec_1sigma: Option<f64>,
    /// Noise-equivalent angle about the boresight, arcsec, 3σ (absent: same as cross).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nea_about_boresight_arcsec_3sigma: Option<f64>,
    /// Constant bias per axis, arcsec, 1σ (not estimated by the filter).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_arcsec_1sigma: Option<f64>,
    /// Constant bias per axis, arcsec, 3σ (neither form: 10).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_arcsec_3sigma: Option<f64>,
}

impl Default for RawTrackerNoise {
    fn default() -> Self {
        Self {
            sample_period_s: DEFAULT_TRACKER_NOISE.sample_period_s,
            nea_arcsec_1sigma: None,
            nea_arcsec_3sigma: None,
            nea_about_boresight_arcsec_1sigma: None,
            nea_about_boresight_arcsec_3sigma: None,
            bias_arcsec_1sigma: None,
            bias_arcsec_3sigma: None,
        }
    }
}

impl RawTrackerNoise {
    /// Fills the keys whose absence means a value (resolved document).
    pub fn fill_sigma_defaults(&mut self) {
        let d = DEFAULT_TRACKER_NOISE;
        fill_sigma_default(
            &self.nea_arcsec_1sigma,
            &mut self.nea_arcsec_3sigma,
            d.nea_arcsec_3sigma,
        );
        fill_sigma_default(
            &self.bias_arcsec_1sigma,
            &mut self.bias_arcsec_3sigma,
            d.bias_arcsec_3sigma,
        );
    }
}

/// The defaults of absent tracker noise keys, 3σ (the same in
/// `[fused_measurement]` and `[[trackers]]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackerNoiseDefaults {
    /// Sample period, s.
    pub sample_period_s: f64,
    /// Cross-boresight NEA, arcsec, 3σ.
    pub nea_arcsec_3sigma: f64,
    /// Constant bias, arcsec, 3σ.
    pub bias_arcsec_3sigma: f64,
}

/// `[covariance]`: run length, attitude and cases.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawCovariance {
    /// Run length, orbits.
    pub orbits: f64,
    /// Attitude case whose body rate the analysis uses (absent: `nominal`
    /// if there is one, else the first).
    pub attitude: Option<String>,
    /// Cases (`[[covariance.cases]]`).
    pub cases: Vec<RawCovarianceCase>,
    /// `"auto"`, `"steady"` or `"transient"`: how a case's headline numbers
    /// are computed when only they are wanted, and (`"transient"`) whether
    /// the `covariance` command steps the whole run (the report always
    /// does, for its series).
    #[serde(deserialize_with = "choice")]
    pub method: CovarianceMethod,
    /// The time series of the `covariance` command (its CSV) and the
    /// covariance figures: the last this many orbits of the run (at least
    /// 1; `covariance.orbits` or more: the whole run).
    pub series_orbits: f64,
    /// Season whose Sun the sun sensors see (absent: the first season).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub season: Option<String>,
    /// The Earth's shadow for the sun sensors' eclipses: `"conical"` (the
    /// default: umbra and penumbra; a sun sensor is out while any part of
    /// the Sun's disc is hidden), `"cylindrical"`, or `"none"` (a what-if
    /// without eclipses).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shadow_model: Option<ShadowModelName>,
}

/// `covariance.shadow_model`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShadowModelName {
    /// Umbra and penumbra.
    Conical,
    /// A cylinder of the Earth's radius.
    Cylindrical,
    /// No eclipse at all: a what-if in which the sun sensors see the Sun
    /// the whole orbit (to show what the eclipse costs).
    None,
}

/// `[[earth_sensors]]`: an Earth horizon sensor whose output is the body's
/// roll and pitch (nadir along body +z in the LVLH hold; the scanner's own
/// mounting is calibrated into that output). Noise keys in `_1sigma` or
/// `_3sigma` form.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawEarthSensor {
    /// Unique name.
    pub name: String,
    /// Sample period, s (a whole fraction of `filter.update_interval_s`).
    pub sample_period_s: f64,
    /// Half-angle about body +z within which the nadir must lie for an
    /// output, deg (absent: 20).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fov_half_angle_deg: Option<f64>,
    /// Roll white noise, deg, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_roll_deg_1sigma: Option<f64>,
    /// Roll white noise, deg, 3σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_roll_deg_3sigma: Option<f64>,
    /// Pitch white noise, deg, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_pitch_deg_1sigma: Option<f64>,
    /// Pitch white noise, deg, 3σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_pitch_deg_3sigma: Option<f64>,
}

/// `[earth_radiance]`: the horizon's radiance error, a slowly varying
/// roll and pitch error common to every Earth sensor (first-order
/// Gauss-Markov, truth only).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawEarthRadiance {
    /// Stationary roll error, deg, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roll_deg_1sigma: Option<f64>,
    /// Stationary roll error, deg, 3σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roll_deg_3sigma: Option<f64>,
    /// Stationary pitch error, deg, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pitch_deg_1sigma: Option<f64>,
    /// Stationary pitch error, deg, 3σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pitch_deg_3sigma: Option<f64>,
    /// Correlation time, s (> 0).
    pub correlation_time_s: f64,
}

/// `[[sun_sensors]]`: a two-axis fine sun sensor. No output in eclipse
/// (`covariance.shadow_model`) or with the Sun outside its cone.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawSunSensor {
    /// Unique name.
    pub name: String,
    /// Boresight in the body frame (normalised on load).
    #[serde(deserialize_with = "exact_array")]
    pub boresight_body: Option<[f64; 3]>,
    /// Field-of-view half-angle about the boresight, deg (0 to 90).
    pub fov_half_angle_deg: f64,
    /// Sample period, s (a whole fraction of `filter.update_interval_s`).
    pub sample_period_s: f64,
    /// White noise per axis, deg, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_deg_1sigma: Option<f64>,
    /// White noise per axis, deg, 3σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_deg_3sigma: Option<f64>,
}

/// `covariance.series_orbits` when absent.
pub const DEFAULT_SERIES_ORBITS: f64 = 2.0;

impl Default for RawCovariance {
    fn default() -> Self {
        Self {
            orbits: 30.0,
            attitude: None,
            cases: vec![RawCovarianceCase {
                name: "no-gap".into(),
                outages: vec![],
            }],
            method: CovarianceMethod::Auto,
            series_orbits: DEFAULT_SERIES_ORBITS,
            season: None,
            shadow_model: None,
        }
    }
}

/// `[[covariance.cases]]`: a named case with its outages.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawCovarianceCase {
    /// Case name.
    pub name: String,
    /// Outages (`[[covariance.cases.outages]]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub outages: Vec<RawOutage>,
}

/// An outage: `kind = "per-orbit"` gaps or one `kind = "interval"`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutage {
    /// `"per-orbit"` or `"interval"`.
    #[serde(deserialize_with = "choice")]
    pub kind: OutageKind,
    /// Trackers blocked (absent: all).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub trackers: Option<Vec<String>>,
    /// per-orbit: gaps per orbit, evenly spaced.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub count: Option<u32>,
    /// per-orbit: length of each gap, min.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub duration_min: Option<f64>,
    /// per-orbit: start of the first gap after the ascending node, min.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_start_min: Option<f64>,
    /// interval: start, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start_s: Option<f64>,
    /// interval: end, s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end_s: Option<f64>,
}

/// `[orbit]`: a circular sun-synchronous orbit.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawOrbit {
    /// Altitude above the equatorial radius, km.
    pub altitude_km: f64,
    /// Inclination, deg; absent means "from the J2 sun-synchronous condition".
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inclination_deg: Option<f64>,
    /// Local time of the ascending node, hours (0-24). Give this or
    /// `ltdn_hours`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ltan_hours: Option<f64>,
    /// Local time of the descending node, hours (0-24): LTAN ± 12 h.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ltdn_hours: Option<f64>,
}

/// `[keepout]`: how the keep-out scan runs.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawKeepoutSettings {
    /// Number of orbits to scan, starting at the ascending node.
    pub orbits: f64,
    /// Sampling step of the scan's time series, s. Minima are refined below
    /// it; violation intervals come from the bounded-step event finder,
    /// whatever the step.
    pub step_s: f64,
    /// Height of the atmosphere added to the Earth radius for the limb, km.
    pub atmosphere_height_km: f64,
    /// Attitude case drawn in the sun-angle figure (the paper's Figure 3;
    /// absent: `roll+30` if there is one, else the first).
    pub figure_attitude: Option<String>,
    /// Season drawn in the sun-angle figure (absent: `winter` if there is
    /// one, else the first).
    pub figure_season: Option<String>,
}

impl Default for RawKeepoutSettings {
    fn default() -> Self {
        Self {
            orbits: 1.0,
            step_s: 1.0,
            atmosphere_height_km: 0.0,
            figure_attitude: None,
            figure_season: None,
        }
    }
}

/// `[[attitude]]`: constant offsets from LVLH (3-2-1 sequence).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawAttitudeCase {
    /// Case name, e.g. `roll+30`.
    pub name: String,
    /// Roll offset, deg.
    #[serde(default)]
    pub roll_deg: f64,
    /// Pitch offset, deg.
    #[serde(default)]
    pub pitch_deg: f64,
    /// Yaw offset, deg.
    #[serde(default)]
    pub yaw_deg: f64,
}

/// `[[seasons]]`: the paper's seasonal Sun (eq. 1).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawSeason {
    /// Season name, e.g. `winter`.
    pub name: String,
    /// Solar declination δ, deg (−23.5 winter, 0 equinox, +23.5 summer).
    pub sun_declination_deg: f64,
    /// Optional fixed Moon direction in ECI (normalised on load).
    #[serde(default, deserialize_with = "exact_array")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub moon_eci: Option<[f64; 3]>,
}

/// `[[trackers]]`: a star tracker's mounting and keep-outs.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawTracker {
    /// Unique name.
    pub name: String,
    /// Boresight in the body frame (normalised on load). Give this or
    /// `q_body_from_tracker`.
    #[serde(default, deserialize_with = "exact_array")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub boresight_body: Option<[f64; 3]>,
    /// Full mounting quaternion, scalar first `[w, x, y, z]`; tracker +z is
    /// the boresight.
    #[serde(default, deserialize_with = "exact_array")]
    #[serde(skip_serializing_if = "Option::is_none")]
    pub q_body_from_tracker: Option<[f64; 4]>,
    /// Sun exclusion half-angle, deg.
    pub sun_keepout_deg: f64,
    /// Minimum angle from the Earth limb, deg (from the sunlit limb when
    /// `dark_limb_keepout_deg` is given).
    pub earth_limb_keepout_deg: f64,
    /// Minimum angle from the Earth limb when the limb point nearest the
    /// boresight is in darkness, deg (absent: `earth_limb_keepout_deg`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dark_limb_keepout_deg: Option<f64>,
    /// Moon exclusion half-angle from the Moon's limb, deg (absent: no Moon rule).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub moon_keepout_deg: Option<f64>,
    // The noise keys below are used only when `filter.measurement =
    // "per-tracker"`; with "fused" giving any of them is an error.
    /// Sample period, s (absent: [`DEFAULT_TRACKER_NOISE`]'s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sample_period_s: Option<f64>,
    /// Noise-equivalent angle per cross-boresight axis, arcsec, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nea_arcsec_1sigma: Option<f64>,
    /// Noise-equivalent angle per cross-boresight axis, arcsec, 3σ (neither
    /// form: [`DEFAULT_TRACKER_NOISE`]'s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nea_arcsec_3sigma: Option<f64>,
    /// Noise-equivalent angle about the boresight, arcsec, 1σ (absent: same as cross).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nea_about_boresight_arcsec_1sigma: Option<f64>,
    /// Noise-equivalent angle about the boresight, arcsec, 3σ (absent: same as cross).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nea_about_boresight_arcsec_3sigma: Option<f64>,
    /// Constant bias per tracker axis, arcsec, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_arcsec_1sigma: Option<f64>,
    /// Constant bias per tracker axis, arcsec, 3σ (neither form:
    /// [`DEFAULT_TRACKER_NOISE`]'s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_arcsec_3sigma: Option<f64>,
    // ---- Per-head tracker errors (issue 12), 1σ or 3σ, tracker axes, used
    // only with `filter.measurement = "per-tracker"`; checked in
    // `validate/tracker_errors.rs`. Absent: zero (no such error), except
    // that each `_about_boresight_` key defaults to its `_cross_` key.
    /// Constant bias per cross-boresight axis, arcsec, 3σ (absent:
    /// `bias_arcsec_3sigma`; give one of the two).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_cross_arcsec_3sigma: Option<f64>,
    /// The same, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_cross_arcsec_1sigma: Option<f64>,
    /// Constant bias about the boresight, arcsec, 3σ (absent: the cross value).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_about_boresight_arcsec_3sigma: Option<f64>,
    /// The same, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bias_about_boresight_arcsec_1sigma: Option<f64>,
    /// Head misalignment relative to its nominal mounting, per
    /// cross-boresight axis, arcsec, 3σ (truth only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub misalignment_cross_arcsec_3sigma: Option<f64>,
    /// The same, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub misalignment_cross_arcsec_1sigma: Option<f64>,
    /// Head misalignment about the boresight, arcsec, 3σ (absent: the cross value).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub misalignment_about_boresight_arcsec_3sigma: Option<f64>,
    /// The same, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub misalignment_about_boresight_arcsec_1sigma: Option<f64>,
    /// Field-of-view error (first-order Gauss-Markov), stationary 3σ per
    /// cross-boresight axis, arcsec.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fov_error_cross_arcsec_3sigma: Option<f64>,
    /// The same, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fov_error_cross_arcsec_1sigma: Option<f64>,
    /// Field-of-view error about the boresight, arcsec, 3σ (absent: the cross value).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fov_error_about_boresight_arcsec_3sigma: Option<f64>,
    /// The same, 1σ.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fov_error_about_boresight_arcsec_1sigma: Option<f64>,
    /// Field-of-view error correlation time τ, s (> 0; required with a
    /// field-of-view error).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fov_error_correlation_time_s: Option<f64>,
    /// Orbit-periodic (thermo-elastic) harmonic terms, deterministic (absent:
    /// none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub harmonics: Vec<RawHarmonic>,
    // ---- end of the per-head tracker errors.
    /// What the covariance filter does with this head's bias block
    /// (`estimate`, `consider` or `ignore`), overriding
    /// `filter.estimate.tracker_bias` for it; per-tracker measurement only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimate_bias: Option<EstimateChoice>,
}

/// One orbit-periodic harmonic term of a head, `A cos(k·u + φ)` with `u`
/// the orbit's argument of latitude from the analysis's time origin (see
/// `docs/covariance.md`): an element of `[[trackers]] harmonics`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawHarmonic {
    /// Multiple k of the orbit frequency: 1 or 2.
    pub multiple: f64,
    /// The tracker axes it moves.
    pub axis: HarmonicAxis,
    /// Amplitude A, arcsec (0 or more; an amplitude, not a sigma).
    pub amplitude_arcsec: f64,
    /// Phase φ at the time origin, deg.
    pub phase_deg: f64,
}

/// The tracker axes of a harmonic term.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum HarmonicAxis {
    /// Both cross-boresight axes (x and y), in phase.
    Cross,
    /// About the boresight (z).
    About,
    /// Tracker x.
    X,
    /// Tracker y.
    Y,
    /// Tracker z (the same as `about`).
    Z,
}

impl RawTracker {
    /// The per-head tracker-error keys that are given, as `(key, value)`
    /// (the fused-measurement trap names the first).
    pub fn given_error_keys(&self) -> Vec<(&'static str, f64)> {
        [
            ("bias_cross_arcsec_3sigma", self.bias_cross_arcsec_3sigma),
            ("bias_cross_arcsec_1sigma", self.bias_cross_arcsec_1sigma),
            (
                "bias_about_boresight_arcsec_3sigma",
                self.bias_about_boresight_arcsec_3sigma,
            ),
            (
                "bias_about_boresight_arcsec_1sigma",
                self.bias_about_boresight_arcsec_1sigma,
            ),
            (
                "misalignment_cross_arcsec_3sigma",
                self.misalignment_cross_arcsec_3sigma,
            ),
            (
                "misalignment_cross_arcsec_1sigma",
                self.misalignment_cross_arcsec_1sigma,
            ),
            (
                "misalignment_about_boresight_arcsec_3sigma",
                self.misalignment_about_boresight_arcsec_3sigma,
            ),
            (
                "misalignment_about_boresight_arcsec_1sigma",
                self.misalignment_about_boresight_arcsec_1sigma,
            ),
            (
                "fov_error_cross_arcsec_3sigma",
                self.fov_error_cross_arcsec_3sigma,
            ),
            (
                "fov_error_cross_arcsec_1sigma",
                self.fov_error_cross_arcsec_1sigma,
            ),
            (
                "fov_error_about_boresight_arcsec_3sigma",
                self.fov_error_about_boresight_arcsec_3sigma,
            ),
            (
                "fov_error_about_boresight_arcsec_1sigma",
                self.fov_error_about_boresight_arcsec_1sigma,
            ),
            (
                "fov_error_correlation_time_s",
                self.fov_error_correlation_time_s,
            ),
        ]
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .collect()
    }

    /// The noise keys as given, with an absent sample period at its default.
    pub fn noise(&self) -> RawTrackerNoise {
        RawTrackerNoise {
            sample_period_s: self
                .sample_period_s
                .unwrap_or(DEFAULT_TRACKER_NOISE.sample_period_s),
            nea_arcsec_1sigma: self.nea_arcsec_1sigma,
            nea_arcsec_3sigma: self.nea_arcsec_3sigma,
            nea_about_boresight_arcsec_1sigma: self.nea_about_boresight_arcsec_1sigma,
            nea_about_boresight_arcsec_3sigma: self.nea_about_boresight_arcsec_3sigma,
            bias_arcsec_1sigma: self.bias_arcsec_1sigma,
            bias_arcsec_3sigma: self.bias_arcsec_3sigma,
        }
    }

    /// The noise keys that are given, as `(key, value)`.
    pub fn given_noise_keys(&self) -> Vec<(&'static str, f64)> {
        [
            ("sample_period_s", self.sample_period_s),
            ("nea_arcsec_1sigma", self.nea_arcsec_1sigma),
            ("nea_arcsec_3sigma", self.nea_arcsec_3sigma),
            (
                "nea_about_boresight_arcsec_1sigma",
                self.nea_about_boresight_arcsec_1sigma,
            ),
            (
                "nea_about_boresight_arcsec_3sigma",
                self.nea_about_boresight_arcsec_3sigma,
            ),
            ("bias_arcsec_1sigma", self.bias_arcsec_1sigma),
            ("bias_arcsec_3sigma", self.bias_arcsec_3sigma),
        ]
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .collect()
    }

    /// Fills the noise keys whose absence means a value (resolved document,
    /// per-tracker mode).
    pub fn fill_sigma_defaults(&mut self) {
        let d = DEFAULT_TRACKER_NOISE;
        self.sample_period_s.get_or_insert(d.sample_period_s);
        fill_sigma_default(
            &self.nea_arcsec_1sigma,
            &mut self.nea_arcsec_3sigma,
            d.nea_arcsec_3sigma,
        );
        fill_sigma_default(
            &self.bias_arcsec_1sigma,
            &mut self.bias_arcsec_3sigma,
            d.bias_arcsec_3sigma,
        );
    }
}

/// The defaults of absent tracker noise keys (the same as
/// `[fused_measurement]`'s).
pub const DEFAULT_TRACKER_NOISE: TrackerNoiseDefaults = TrackerNoiseDefaults {
    sample_period_s: 0.5,
    nea_arcsec_3sigma: 15.0,
    bias_arcsec_3sigma: 10.0,
};
