//! Two-line element sets propagated with SGP4/SDP4 (the `sgp4` crate 2.4).
//!
//! # Mode
//!
//! SGP4 runs in the sgp4 crate's **AFSPC-compatibility mode**
//! (`Constants::from_elements_afspc_compatibility_mode` and
//! `propagate_afspc_compatibility_mode`): WGS-72 constants, the AFSPC
//! sidereal-time and epoch expressions, and the AFSPC handling of the Lyddane
//! deep-space branch. That is the configuration of the standard verification
//! results, `tcppver.out` of Vallado, Crawford, Hujsak & Kelso, "Revisiting
//! Spacetrack Report #3", AIAA 2006-6753, checked in
//! `tests/validation/orbit.rs`.
//!
//! # Validation
//!
//! Before the sgp4 crate sees them, both lines are checked (the private
//! `format` submodule, `orbit/tle/format.rs`), so that a bad line gives an
//! error naming the line, the columns and the field, never a panic: ASCII only; exactly 69 columns once trailing white space
//! (including `\r`) is removed; line number in column 1; the modulo-10
//! checksum in column 69 ([`tle_checksum`]); the blank separator columns;
//! and every field's syntax and range (epoch day valid for its year,
//! inclination 0–180°, angles 0–360°, mean motion > 0, ...). Propagation
//! failures are reported as [`OrbitError::Sgp4Propagation`] with an
//! [`Sgp4Failure`] that mirrors the error codes of Vallado et al. (2006):
//! 1 (mean eccentricity out of range), 3 (perturbed eccentricity out of
//! range), 4 (negative semi-latus rectum) and 6 (decayed: radius below the
//! WGS-72 Earth radius, which the sgp4 crate does not check itself).
//!
//! Like Vallado's code 6, the decay check looks at the requested instant
//! only: SGP4 happily "orbits" a sub-orbital object through the Earth, so
//! for 28872 (decayed 2005-11-29) it fails at 55–60 min and 145–150 min but
//! returns a (meaningless) state at 120 min. Use [`TleOrbit::check_span`]
//! once over the span of interest to find the first failure.
//!
//! # Frame
//!
//! States are in **TEME** (true equator, mean equinox), km and km/s. TEME
//! differs from the mean equator and equinox of date (MOD, the frame of
//! [`crate::ephem::almanac`]) only through nutation: the TEME pole is the
//! true (nutated) pole, and its x axis is the mean equinox projected on the
//! true equator (the equation of the equinoxes), so the two frames are
//! within ≈ 12″ of each other (nutation in obliquity ≤ 9.2″, and in
//! longitude ≤ 17.2″ × sin ε ≈ 6.9″ out of the equator) — always < 20″,
//! negligible for keep-out work, and far below SGP4's own km-level error.
//! Vallado et al. (2006) take TEME *of date* (the propagated instant); the
//! sgp4 crate's documentation says "of epoch": over a TLE's useful life
//! (days to weeks) the two differ by precession, ≈ 1″ per week.
//!
//! # Time
//!
//! For [`Trajectory::state_eci`], `t_s` is SI seconds after the TLE epoch
//! ([`TleOrbit::epoch`], UTC). SGP4's own argument is minutes of UTC
//! since the epoch, which skips leap seconds: [`TleOrbit::tsince_minutes`]
//! removes any leap second inserted between the epoch and `epoch + t_s`
//! (none since 2017), so that `t_s = (instant − epoch).to_seconds()` with
//! hifitime gives the right state. [`TleOrbit::propagate_minutes`] takes
//! SGP4's minutes directly.

use hifitime::Epoch;
use nalgebra::Vector3;
use sgp4::chrono::{Datelike, Timelike};

use super::{OrbitError, Trajectory};
use crate::constants::DAYS_PER_JULIAN_YEAR;
use crate::units::{MIN_PER_DAY, S_PER_MIN};

mod format;
pub use format::tle_checksum;

/// Equatorial radius of the WGS-72 model that SGP4 uses, km. A propagated
/// radius below it is Vallado's error 6 ("satellite has decayed").
pub const WGS72_EARTH_RADIUS_KM: f64 = 6378.135;

/// Largest |time| from the TLE epoch accepted, minutes (100 Julian years).
/// SGP4 means nothing there; the limit only keeps the deep-space resonance
/// integrator, which steps 720 min at a time from the epoch on every call,
/// from running for hours on an absurd time.
pub const MAX_TSINCE_MIN: f64 = 100.0 * DAYS_PER_JULIAN_YEAR * MIN_PER_DAY;

/// Why SGP4 could not give a state (the error codes of Vallado et al. 2006).
#[derive(Debug, Clone, PartialEq)]
pub enum Sgp4Failure {
    /// Code 1: the drag-perturbed mean eccentricity left [0, 1), typically a
    /// decaying orbit.
    EccentricityOutOfRange {
        /// The eccentricity reached.
        eccentricity: f64,
    },
    /// Code 3: the eccentricity after the deep-space (lunar-solar) periodic
    /// terms left [0, 1].
    PerturbedEccentricityOutOfRange {
        /// The eccentricity reached.
        eccentricity: f64,
    },
    /// Code 4: the semi-latus rectum became negative.
    NegativeSemiLatusRectum,
    /// Code 6: the satellite has decayed, its radius is below the WGS-72
    /// Earth radius.
    Decayed {
        /// The propagated radius, km.
        radius_km: f64,
    },
    /// SGP4 returned NaN or infinite components.
    NonFinite,
}

impl std::fmt::Display for Sgp4Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::EccentricityOutOfRange { eccentricity } => write!(
                f,
                "the mean eccentricity {eccentricity:.6} left [0, 1) (SGP4 error 1: the \
                 drag model has decayed the orbit)"
            ),
            Self::PerturbedEccentricityOutOfRange { eccentricity } => write!(
                f,
                "the perturbed eccentricity {eccentricity:.6} left [0, 1] (SGP4 error 3)"
            ),
            Self::NegativeSemiLatusRectum => {
                f.write_str("the semi-latus rectum became negative (SGP4 error 4)")
            }
            Self::Decayed { radius_km } => write!(
                f,
                "the satellite has decayed: radius {radius_km:.3} km is below the WGS-72 \
                 Earth radius {WGS72_EARTH_RADIUS_KM} km (SGP4 error 6)"
            ),
            Self::NonFinite => f.write_str("SGP4 returned a non-finite state"),
        }
    }
}

/// A TLE ready for SGP4 propagation; see the module docs.
#[derive(Debug, Clone)]
pub struct TleOrbit {
    elements: sgp4::Elements,
    constants: sgp4::Constants,
    epoch: Epoch,
}

impl TleOrbit {
    /// Parses and checks the two lines of a TLE (trailing white space,
    /// including `\r`, is ignored) and initialises SGP4.
    pub fn from_lines(line1: &str, line2: &str) -> Result<Self, OrbitError> {
        Self::build(None, line1, line2)
    }

    /// Parses a 2-line TLE, or a 3-line one whose first line is the object's
    /// name (a leading `"0 "` on it, as in the 3LE format, is dropped).
    /// Blank lines are ignored.
    pub fn parse(text: &str) -> Result<Self, OrbitError> {
        let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
        match lines.as_slice() {
            [l1, l2] => Self::build(None, l1, l2),
            [name, l1, l2] => {
                let name = name.trim();
                let name = name.strip_prefix("0 ").unwrap_or(name).trim();
                Self::build(Some(name.to_string()), l1, l2)
            }
            _ => Err(OrbitError::TleLineCount { count: lines.len() }),
        }
    }

    fn build(name: Option<String>, line1: &str, line2: &str) -> Result<Self, OrbitError> {
        let (l1, l2) = format::check_lines(line1, line2)?;
        let norad_guess = l1[2..7].trim().parse().unwrap_or(0);
        let rejected = |message: String| OrbitError::TleRejected {
            norad_id: norad_guess,
            message,
        };
        let elements = sgp4::Elements::from_tle(name, l1.as_bytes(), l2.as_bytes())
            .map_err(|e| rejected(e.to_string()))?;
        let constants = sgp4::Constants::from_elements_afspc_compatibility_mode(&elements)
            .map_err(|e| rejected(e.to_string()))?;
        let dt = elements.datetime;
        let epoch = Epoch::maybe_from_gregorian_utc(
            dt.year(),
            dt.month() as u8,
            dt.day() as u8,
            dt.hour() as u8,
            dt.minute() as u8,
            dt.second() as u8,
            dt.nanosecond(),
        )
        .map_err(|e| rejected(format!("epoch {dt} is not a valid UTC date: {e}")))?;
        Ok(Self {
            elements,
            constants,
            epoch,
        })
    }

    /// The TLE epoch (UTC), `t_s = 0` of [`Trajectory::state_eci`]. It is
    /// the epoch field (year, day of year with 8 decimals, i.e. 0.864 ms
    /// resolution) rounded to the nanosecond.
    pub fn epoch(&self) -> Epoch {
        self.epoch
    }

    /// NORAD catalogue number (Alpha-5 numbers decoded).
    pub fn norad_id(&self) -> u64 {
        self.elements.norad_id
    }

    /// The object's name, for a 3-line TLE.
    pub fn name(&self) -> Option<&str> {
        self.elements.object_name.as_deref()
    }

    /// The parsed element set (degrees, rev/day, as in the TLE).
    pub fn elements(&self) -> &sgp4::Elements {
        &self.elements
    }

    /// SGP4's time argument for `t_s` SI seconds after the epoch: minutes of
    /// UTC, i.e. `(t_s − leap seconds inserted in between) / 60`.
    pub fn tsince_minutes(&self, t_s: f64) -> f64 {
        let later = self.epoch + hifitime::Duration::from_seconds(t_s);
        let leaps = match (later.leap_seconds(true), self.epoch.leap_seconds(true)) {
            (Some(a), Some(b)) => a - b,
            _ => 0.0,
        };
        (t_s - leaps) / S_PER_MIN
    }

    /// TEME position (km) and velocity (km/s) `t_min` minutes (SGP4's own
    /// time argument) after the epoch.
    pub fn propagate_minutes(
        &self,
        t_min: f64,
    ) -> Result<(Vector3<f64>, Vector3<f64>), OrbitError> {
        if !t_min.is_finite() {
            return Err(OrbitError::NonFiniteTime {
                t_s: t_min * S_PER_MIN,
            });
        }
        if t_min.abs() > MAX_TSINCE_MIN {
            return Err(OrbitError::TimeTooFar {
                t_s: t_min * S_PER_MIN,
                max_s: MAX_TSINCE_MIN * S_PER_MIN,
            });
        }
        let fail = |failure| OrbitError::Sgp4Propagation {
            norad_id: self.norad_id(),
            t_min,
            failure,
        };
        let p = self
            .constants
            .propagate_afspc_compatibility_mode(sgp4::MinutesSinceEpoch(t_min))
            .map_err(|e| {
                fail(match e {
                    sgp4::Error::OutOfRangeEccentricity { eccentricity, .. } => {
                        Sgp4Failure::EccentricityOutOfRange { eccentricity }
                    }
                    sgp4::Error::OutOfRangePerturbedEccentricity { eccentricity, .. } => {
                        Sgp4Failure::PerturbedEccentricityOutOfRange { eccentricity }
                    }
                    sgp4::Error::NegativeSemiLatusRectum { .. } => {
                        Sgp4Failure::NegativeSemiLatusRectum
                    }
                })
            })?;
        let r = Vector3::from(p.position);
        let v = Vector3::from(p.velocity);
        if !(r.iter().chain(v.iter()).all(|x| x.is_finite())) {
            return Err(fail(Sgp4Failure::NonFinite));
        }
        let radius_km = r.norm();
        if radius_km < WGS72_EARTH_RADIUS_KM {
            return Err(fail(Sgp4Failure::Decayed { radius_km }));
        }
        Ok((r, v))
    }
}

impl TleOrbit {
    /// Propagates from `t0_s` to `t1_s` (seconds after the epoch, either
    /// order) every `step_s` seconds and at `t1_s`, and returns the first
    /// error, if any: a cheap way to refuse a TLE that decays (or otherwise
    /// fails) during a mission span before scanning it. A 60 s step catches
    /// a LEO dip below the surface lasting more than a minute.
    pub fn check_span(&self, t0_s: f64, t1_s: f64, step_s: f64) -> Result<(), OrbitError> {
        for t in [t0_s, t1_s, step_s] {
            if !t.is_finite() {
                return Err(OrbitError::NonFiniteTime { t_s: t });
            }
        }
        if step_s <= 0.0 {
            return Err(OrbitError::InvalidTimeStep { step_s });
        }
        let n = ((t1_s - t0_s).abs() / step_s).ceil() as u64;
        let dir = (t1_s - t0_s).signum();
        for k in 0..n {
            self.state_eci(t0_s + dir * k as f64 * step_s)?;
        }
        self.state_eci(t1_s).map(|_| ())
    }
}

impl Trajectory for TleOrbit {
    /// TEME state `t_s` SI seconds after the TLE epoch (module docs).
    fn state_eci(&self, t_s: f64) -> Result<(Vector3<f64>, Vector3<f64>), OrbitError> {
        if !t_s.is_finite() {
            return Err(OrbitError::NonFiniteTime { t_s });
        }
        self.propagate_minutes(self.tsince_minutes(t_s))
    }
    fn frame(&self) -> crate::frame::InertialFrame {
        crate::frame::InertialFrame::Teme
    }
}

#[cfg(test)]
mod tests {
    use super::format::tests::{edit, L1, L2};
    use super::*;

    #[test]
    fn parses_and_exposes_epoch_and_ids() {
        let tle = TleOrbit::from_lines(L1, L2).unwrap();
        assert_eq!(tle.norad_id(), 5);
        assert_eq!(tle.name(), None);
        // Day 179.78495062 of 2000 = 27 June 2000 18:50:19.733568 UTC
        // (0.78495062 d = 67 819.733 568 s).
        let expected = Epoch::from_gregorian_utc(2000, 6, 27, 18, 50, 19, 733_568_000);
        assert!((tle.epoch() - expected).to_seconds().abs() < 1e-6);
        let named = TleOrbit::parse(&format!("0 VANGUARD 1\n{L1}\r\n{L2}\r\n\n")).unwrap();
        assert_eq!(named.name(), Some("VANGUARD 1"));
        assert!(matches!(
            TleOrbit::parse(L1),
            Err(OrbitError::TleLineCount { count: 1 })
        ));
        // Trailing blanks and CR are fine.
        assert!(TleOrbit::from_lines(&format!("{L1}  \r"), L2).is_ok());
    }

    #[test]
    fn garbage_never_panics() {
        // Every printable ASCII character in every column of both lines,
        // checksum fixed so that the field checks (and the sgp4 crate) run.
        let chars: Vec<char> = (0x20u8..0x7f).map(char::from).collect();
        for col in 1..=68 {
            for &c in &chars {
                let l1 = edit(L1, col, &c.to_string());
                let l2 = edit(L2, col, &c.to_string());
                let _ = TleOrbit::from_lines(&l1, L2).map(|t| t.state_eci(600.0));
                let _ = TleOrbit::from_lines(L1, &l2).map(|t| t.state_eci(600.0));
            }
        }
    }

    #[test]
    fn non_finite_times_are_errors() {
        let tle = TleOrbit::from_lines(L1, L2).unwrap();
        assert!(matches!(
            tle.state_eci(f64::NAN),
            Err(OrbitError::NonFiniteTime { .. })
        ));
        assert!(tle.propagate_minutes(f64::INFINITY).is_err());
        assert!(matches!(
            tle.state_eci(1e20),
            Err(OrbitError::TimeTooFar { .. })
        ));
        // A resonant deep-space TLE (08195, Molniya) 100 years out: an
        // answer or an error, quickly.
        let molniya = TleOrbit::from_lines(
            "1 08195U 75081A   06176.33215444  .00000099  00000-0  11873-3 0   813",
            "2 08195  64.1586 279.0717 6877146 264.7651  20.2257  2.00491383225656",
        )
        .unwrap();
        let _ = molniya.propagate_minutes(-MAX_TSINCE_MIN);
    }

    #[test]
    fn leap_seconds_are_removed_from_sgp4_time() {
        // A TLE at 2016-12-31 12:00 UTC (day 366.5): one leap second was
        // inserted at the end of that day.
        let l1 = edit(&edit(L1, 19, "16"), 21, "366.50000000");
        let tle = TleOrbit::from_lines(&l1, L2).unwrap();
        use crate::constants::S_PER_DAY;
        use crate::units::{MIN_PER_HOUR, S_PER_HOUR};
        assert_eq!(tle.tsince_minutes(S_PER_HOUR), MIN_PER_HOUR);
        assert!((tle.tsince_minutes(S_PER_DAY) - (S_PER_DAY - 1.0) / S_PER_MIN).abs() < 1e-12);
        // None inserted around the 00005 epoch (2000).
        let tle = TleOrbit::from_lines(L1, L2).unwrap();
        assert_eq!(tle.tsince_minutes(S_PER_DAY * 3.0), 3.0 * MIN_PER_DAY);
    }
}
