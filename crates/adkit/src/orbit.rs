//! Circular sun-synchronous orbit (conventions points 3-5).
//!
//! The orbit is given by altitude, inclination (or the J2 sun-synchronous
//! condition) and the local time of the ascending node. The J2 node rate for a
//! circular orbit is (Vallado, 4th ed., eq. 9-41 with e = 0):
//!
//! ```text
//! Ω̇ = −(3/2) · n · J2 · (R⊕/a)² · cos i,      n = √(μ/a³)
//! ```
//!
//! and the sun-synchronous condition sets Ω̇ equal to the Sun's mean rate in
//! right ascension, 2π per tropical year.
//!
//! ```
//! use adkit::orbit::CircularOrbit;
//! let i = CircularOrbit::sun_synchronous_inclination_rad(685.0).unwrap();
//! assert!((i.to_degrees() - 98.13).abs() < 0.02);
//! ```

pub mod kepler;
pub mod tle;

use nalgebra::Vector3;

/// Anything that gives the spacecraft's inertial state over time: the
/// circular orbit of the paper, Keplerian elements, or a TLE through SGP4.
/// Time is seconds after the trajectory's own reference (conventions
/// point 12); position in km, velocity in km/s.
pub trait Trajectory: Sync {
    /// Position (km) and velocity (km/s) in the trajectory's inertial frame.
    fn state_eci(&self, t_s: f64) -> Result<(Vector3<f64>, Vector3<f64>), OrbitError>;
    /// The inertial frame of [`state_eci`](Self::state_eci).
    fn frame(&self) -> crate::frame::InertialFrame;
}

use crate::constants::{
    EARTH_RADIUS_KM, J2_EARTH, MU_EARTH_KM3_PER_S2, SUN_SYNCHRONOUS_NODE_RATE_RAD_PER_S,
};

/// Errors building an orbit.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OrbitError {
    /// No inclination makes the orbit sun-synchronous at this altitude.
    #[error("no sun-synchronous inclination exists at altitude {altitude_km} km (cos i would be {cos_i:.3})")]
    NoSunSynchronousSolution {
        /// Altitude asked for, km.
        altitude_km: f64,
        /// The cosine the J2 condition asks for.
        cos_i: f64,
    },
    /// A Keplerian element (or state component) is NaN or infinite.
    #[error("Keplerian element {name} is not finite ({value})")]
    NonFiniteElement {
        /// Which element.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The semi-major axis does not exceed the Earth's equatorial radius.
    #[error(
        "semi-major axis {a_km} km is not above the Earth's equatorial radius \
         {earth_radius_km} km"
    )]
    SemiMajorAxisTooSmall {
        /// Semi-major axis given, km.
        a_km: f64,
        /// The limit, km.
        earth_radius_km: f64,
    },
    /// The eccentricity is outside [0, 1).
    #[error(
        "eccentricity {e} is outside [0, 1): only circular and elliptical orbits \
         are supported"
    )]
    EccentricityOutOfRange {
        /// Eccentricity given.
        e: f64,
    },
    /// The inclination is outside [0°, 180°].
    #[error("inclination {i_deg}° is outside [0°, 180°]")]
    InclinationOutOfRange {
        /// Inclination given, degrees.
        i_deg: f64,
    },
    /// A propagation time is NaN or infinite.
    #[error("propagation time {t_s} s is not finite")]
    NonFiniteTime {
        /// The time asked for, s.
        t_s: f64,
    },
    /// A propagation time is too far from the reference to mean anything.
    #[error("propagation time {t_s} s is beyond the {max_s} s accepted")]
    TimeTooFar {
        /// The time asked for, s.
        t_s: f64,
        /// The limit, s.
        max_s: f64,
    },
    /// A time step is not positive.
    #[error("time step {step_s} s must be positive")]
    InvalidTimeStep {
        /// The step given, s.
        step_s: f64,
    },
    /// A TLE line does not have the 69 columns of the format.
    #[error(
        "TLE line {line} has {length} characters (after removing trailing white \
         space); a TLE line has exactly 69, the checksum in column 69"
    )]
    TleLineLength {
        /// 1 or 2.
        line: u8,
        /// Characters found.
        length: usize,
    },
    /// The modulo-10 checksum in column 69 does not match columns 1–68.
    #[error(
        "TLE line {line} fails its checksum: column 69 holds '{found}' but the \
         modulo-10 checksum of columns 1-68 (digits, plus 1 for each '-') is {expected}"
    )]
    TleChecksum {
        /// 1 or 2.
        line: u8,
        /// The checksum computed from columns 1–68.
        expected: u8,
        /// The character in column 69.
        found: char,
    },
    /// A TLE field cannot be read, or the line's layout is wrong.
    #[error("TLE line {line}, columns {first}-{last} ({field}): {reason}; found \"{text}\"")]
    TleField {
        /// 1 or 2.
        line: u8,
        /// First column (1-based, as in the format's definition).
        first: usize,
        /// Last column (1-based, inclusive).
        last: usize,
        /// The field's name.
        field: &'static str,
        /// The columns' content.
        text: String,
        /// What is wrong.
        reason: String,
    },
    /// A TLE text does not have 2 lines (or 3 with a name line).
    #[error("expected 2 TLE lines (or 3, the first a name), found {count} non-blank lines")]
    TleLineCount {
        /// Non-blank lines found.
        count: usize,
    },
    /// The sgp4 crate refused the TLE or could not initialise SGP4 from it
    /// (after our own checks passed).
    #[error("SGP4 cannot use TLE of NORAD {norad_id}: {message}")]
    TleRejected {
        /// Catalogue number from line 1 (0 if unreadable).
        norad_id: u64,
        /// The sgp4 crate's message.
        message: String,
    },
    /// SGP4 propagation failed (Vallado et al. 2006 error codes 1, 3, 4, 6).
    #[error(
        "SGP4 propagation of NORAD {norad_id} failed {t_min} min after the TLE epoch: {failure}"
    )]
    Sgp4Propagation {
        /// Catalogue number.
        norad_id: u64,
        /// Minutes since the TLE epoch (SGP4's time argument).
        t_min: f64,
        /// What went wrong.
        failure: tle::Sgp4Failure,
    },
}

impl Trajectory for CircularOrbit {
    fn state_eci(&self, t_s: f64) -> Result<(Vector3<f64>, Vector3<f64>), OrbitError> {
        Ok(CircularOrbit::state_eci(self, t_s))
    }
    /// The paper's seasonal frame: the node is fixed relative to the mean Sun.
    fn frame(&self) -> crate::frame::InertialFrame {
        crate::frame::InertialFrame::PaperSunFixed
    }
}

/// A circular orbit with its node fixed relative to the mean Sun.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircularOrbit {
    /// Altitude above the equatorial radius, km.
    pub altitude_km: f64,
    /// Inclination, rad.
    pub inclination_rad: f64,
    /// Right ascension of the ascending node measured from the Sun's right
    /// ascension, rad: `(LTAN − 12 h)·15°/h`.
    pub raan_from_sun_rad: f64,
}

impl CircularOrbit {
    /// Builds an orbit from the local time of the ascending node (hours).
    pub fn from_ltan(altitude_km: f64, inclination_rad: f64, ltan_hours: f64) -> Self {
        Self {
            altitude_km,
            inclination_rad,
            raan_from_sun_rad: (ltan_hours - 12.0) * crate::units::DEG_PER_HOUR_ANGLE.to_radians(),
        }
    }

    /// The J2 sun-synchronous inclination of a circular orbit, rad.
    pub fn sun_synchronous_inclination_rad(altitude_km: f64) -> Result<f64, OrbitError> {
        let a = EARTH_RADIUS_KM + altitude_km;
        let n = (MU_EARTH_KM3_PER_S2 / (a * a * a)).sqrt();
        let cos_i = -SUN_SYNCHRONOUS_NODE_RATE_RAD_PER_S
            / (1.5 * n * J2_EARTH * (EARTH_RADIUS_KM / a).powi(2));
        if !(-1.0..=1.0).contains(&cos_i) {
            return Err(OrbitError::NoSunSynchronousSolution { altitude_km, cos_i });
        }
        Ok(cos_i.acos())
    }

    /// Orbit radius, km.
    pub fn radius_km(&self) -> f64 {
        EARTH_RADIUS_KM + self.altitude_km
    }

    /// Keplerian mean motion n = √(μ/a³), rad/s.
    pub fn mean_motion_rad_per_s(&self) -> f64 {
        let a = self.radius_km();
        (MU_EARTH_KM3_PER_S2 / (a * a * a)).sqrt()
    }

    /// Keplerian period 2π/n, s.
    pub fn period_s(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.mean_motion_rad_per_s()
    }

    /// J2 node rate, rad/s (Vallado eq. 9-41, e = 0).
    pub fn node_rate_rad_per_s(&self) -> f64 {
        let a = self.radius_km();
        -1.5 * self.mean_motion_rad_per_s()
            * J2_EARTH
            * (EARTH_RADIUS_KM / a).powi(2)
            * self.inclination_rad.cos()
    }

    /// Argument of latitude at time `t_s` after the ascending node, rad.
    pub fn argument_of_latitude_rad(&self, t_s: f64) -> f64 {
        self.mean_motion_rad_per_s() * t_s
    }

    /// Unit orbit normal ĥ = r × v / |r × v| in the ECI frame.
    pub fn normal_eci(&self) -> Vector3<f64> {
        let (si, ci) = self.inclination_rad.sin_cos();
        let (so, co) = self.raan_from_sun_rad.sin_cos();
        Vector3::new(si * so, -si * co, ci)
    }

    /// Position (km) and velocity (km/s) in ECI at `t_s` after the ascending node.
    pub fn state_eci(&self, t_s: f64) -> (Vector3<f64>, Vector3<f64>) {
        let r = self.radius_km();
        let n = self.mean_motion_rad_per_s();
        let (su, cu) = self.argument_of_latitude_rad(t_s).sin_cos();
        let (si, ci) = self.inclination_rad.sin_cos();
        let (so, co) = self.raan_from_sun_rad.sin_cos();
        // Node direction and the in-plane direction 90° ahead of it.
        let node = Vector3::new(co, so, 0.0);
        let ahead = Vector3::new(-so * ci, co * ci, si);
        let pos = (node * cu + ahead * su) * r;
        let vel = (-node * su + ahead * cu) * (r * n);
        (pos, vel)
    }

    /// Geocentric latitude of the sub-satellite point, rad: `asin(sin i · sin u)`.
    pub fn latitude_rad(&self, t_s: f64) -> f64 {
        (self.inclination_rad.sin() * self.argument_of_latitude_rad(t_s).sin()).asin()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn val_sun_synchronous_inclination_published() {
        // Published J2 sun-synchronous inclinations of circular orbits
        // (Wertz & Larson, SMAD 3rd ed., Fig. 6-10 / Boain, "A-B-Cs of
        // sun-synchronous orbit mission design", AAS 04-108, Table 1):
        // 600 km: 97.79°, 700 km: 98.19°, 800 km: 98.60°.
        for (h, i_deg) in [(600.0, 97.79), (700.0, 98.19), (800.0, 98.60)] {
            let i = CircularOrbit::sun_synchronous_inclination_rad(h).unwrap();
            assert!(
                (i.to_degrees() - i_deg).abs() < 0.02,
                "h={h}: {}",
                i.to_degrees()
            );
        }
    }

    #[test]
    fn val_node_rate_matches_sun_for_sso() {
        let i = CircularOrbit::sun_synchronous_inclination_rad(685.0).unwrap();
        let o = CircularOrbit::from_ltan(685.0, i, 10.5);
        // 360° per tropical year ≈ 0.9856°/day.
        let deg_per_day = o.node_rate_rad_per_s().to_degrees() * crate::constants::S_PER_DAY;
        assert!((deg_per_day - 0.985_647).abs() < 1e-5, "{deg_per_day}");
    }

    #[test]
    fn val_period_685km() {
        // T = 2π√(a³/μ), a = 7063.137 km → 98.46 min (by hand: a³ = 3.5236e11,
        // √(a³/μ) = 940.21 s, ×2π = 5907.5 s).
        let o = CircularOrbit::from_ltan(685.0, 98.3f64.to_radians(), 13.0);
        assert!((o.period_s() - 5907.5).abs() < 0.5, "{}", o.period_s());
    }

    #[test]
    fn no_sso_at_great_altitude() {
        assert!(CircularOrbit::sun_synchronous_inclination_rad(8000.0).is_err());
    }

    #[test]
    fn state_is_circular_and_normal_consistent() {
        let o = CircularOrbit::from_ltan(685.0, 98.3f64.to_radians(), 10.83);
        for k in 0..50 {
            let t = k as f64 * 117.0;
            let (r, v) = o.state_eci(t);
            assert!((r.norm() - o.radius_km()).abs() < 1e-9);
            assert!(r.dot(&v).abs() < 1e-6);
            let h = r.cross(&v).normalize();
            assert!((h - o.normal_eci()).norm() < 1e-12);
            // Latitude from the position vector.
            let lat = (r.z / r.norm()).asin();
            assert!((lat - o.latitude_rad(t)).abs() < 1e-12);
        }
        // t = 0 is the ascending node: on the equator, moving north.
        let (r0, v0) = o.state_eci(0.0);
        assert!(r0.z.abs() < 1e-9 && v0.z > 0.0);
        // A quarter period later: the orbit's northernmost point, latitude 180° − i.
        let lat = o.latitude_rad(o.period_s() / 4.0).to_degrees();
        assert!((lat - (180.0 - 98.3)).abs() < 1e-9);
    }
}
