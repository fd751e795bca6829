//! The scenario file as written: serde structs that mirror the TOML exactly.
//!
//! Every key carries its unit (and sigma level) in its name. Nothing here is
//! validated; [`super::Scenario::from_raw`] does that in one step.

use serde::Deserialize;

/// The whole file.
#[derive(Debug, Clone, Deserialize)]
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
    /// Star trackers (`[[trackers]]`).
    pub trackers: Vec<RawTracker>,
}

/// `[orbit]`: a circular sun-synchronous orbit.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOrbit {
    /// Altitude above the equatorial radius, km.
    pub altitude_km: f64,
    /// Inclination, deg; absent means "from the J2 sun-synchronous condition".
    pub inclination_deg: Option<f64>,
    /// Local time of the ascending node, hours (0-24).
    pub ltan_hours: f64,
}

/// `[keepout]`: how the keep-out scan runs.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawKeepoutSettings {
    /// Number of orbits to scan, starting at the ascending node.
    pub orbits: f64,
    /// Sampling step of the scan, s. Minima and interval edges are refined
    /// by root finding below this step.
    pub step_s: f64,
    /// Height of the atmosphere added to the Earth radius for the limb, km.
    pub atmosphere_height_km: f64,
    /// Attitude case drawn in the sun-angle figure (the paper's Figure 3).
    pub figure_attitude: String,
    /// Season drawn in the sun-angle figure.
    pub figure_season: String,
}

impl Default for RawKeepoutSettings {
    fn default() -> Self {
        Self {
            orbits: 1.0,
            step_s: 1.0,
            atmosphere_height_km: 0.0,
            figure_attitude: "roll+30".into(),
            figure_season: "winter".into(),
        }
    }
}

/// `[[attitude]]`: constant offsets from LVLH (3-2-1 sequence).
#[derive(Debug, Clone, Deserialize)]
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
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSeason {
    /// Season name, e.g. `winter`.
    pub name: String,
    /// Solar declination δ, deg (−23.5 winter, 0 equinox, +23.5 summer).
    pub sun_declination_deg: f64,
    /// Optional fixed Moon direction in ECI (normalised on load).
    pub moon_eci: Option<[f64; 3]>,
}

/// `[[trackers]]`: a star tracker's mounting and keep-outs.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTracker {
    /// Unique name.
    pub name: String,
    /// Boresight in the body frame (normalised on load). Give this or
    /// `q_body_from_tracker`.
    pub boresight_body: Option<[f64; 3]>,
    /// Full mounting quaternion, scalar first `[w, x, y, z]`; tracker +z is
    /// the boresight.
    pub q_body_from_tracker: Option<[f64; 4]>,
    /// Sun exclusion half-angle, deg.
    pub sun_keepout_deg: f64,
    /// Minimum angle from the Earth limb, deg.
    pub earth_limb_keepout_deg: f64,
    /// Moon exclusion half-angle from the Moon's limb, deg (absent: no Moon rule).
    pub moon_keepout_deg: Option<f64>,
}
