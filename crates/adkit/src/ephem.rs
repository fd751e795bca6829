//! Sun and Moon directions (conventions point 3).
//!
//! [`SunMoonSource`] is what the keep-out engine asks for: unit directions in
//! ECI at a time, the Moon being optional. The paper's seasonal model (its
//! eq. 1) is [`SeasonalSun`]; date-based ephemerides implement the same trait.

pub mod almanac;
pub mod eclipse;

use nalgebra::{Unit, Vector3};

/// The Moon's mean radius, km (IAU).
pub const MOON_RADIUS_KM: f64 = 1_737.4;
/// The Moon's mean distance, km, used for its angular radius when the source
/// gives a direction only.
pub const MOON_MEAN_DISTANCE_KM: f64 = 384_400.0;

/// A direction to a body and its apparent angular radius.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyDirection {
    /// Unit vector from the spacecraft (≈ the geocentre) to the body, ECI.
    pub dir_eci: Unit<Vector3<f64>>,
    /// Apparent angular radius of the body's disk, rad.
    pub angular_radius_rad: f64,
}

/// Anything that gives Sun and Moon directions in ECI as a function of time.
pub trait SunMoonSource: Sync {
    /// Unit vector to the Sun, ECI, at `t_s`.
    fn sun_eci(&self, t_s: f64) -> Unit<Vector3<f64>>;
    /// Direction to the Moon at `t_s`, when this source models it.
    fn moon(&self, t_s: f64) -> Option<BodyDirection>;
    /// Geocentric Moon position, km, when the source knows its distance:
    /// lets a caller form the direction from the spacecraft (parallax up
    /// to ≈1° in LEO).
    fn moon_position_eci_km(&self, _t_s: f64) -> Option<Vector3<f64>> {
        None
    }
    /// The inertial frame of the directions.
    fn frame(&self) -> crate::frame::InertialFrame;
}

/// The paper's seasonal Sun, eq. 1: `sun_eci = [cos δ, 0, sin δ]`, fixed over
/// the analysis, with an optional fixed Moon direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeasonalSun {
    /// Solar declination δ, rad.
    pub declination_rad: f64,
    /// Optional fixed Moon direction (seasonal studies have no dates).
    pub moon_eci: Option<Unit<Vector3<f64>>>,
}

impl SeasonalSun {
    /// The Sun at declination δ, no Moon.
    pub fn new(declination_rad: f64) -> Self {
        Self {
            declination_rad,
            moon_eci: None,
        }
    }
}

impl SunMoonSource for SeasonalSun {
    fn sun_eci(&self, _t_s: f64) -> Unit<Vector3<f64>> {
        let (s, c) = self.declination_rad.sin_cos();
        Unit::new_unchecked(Vector3::new(c, 0.0, s))
    }

    fn moon(&self, _t_s: f64) -> Option<BodyDirection> {
        self.moon_eci.map(|dir_eci| BodyDirection {
            dir_eci,
            angular_radius_rad: (MOON_RADIUS_KM / MOON_MEAN_DISTANCE_KM).asin(),
        })
    }

    fn frame(&self) -> crate::frame::InertialFrame {
        crate::frame::InertialFrame::PaperSunFixed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seasonal_sun_is_unit_and_at_declination() {
        for d in [-23.5f64, 0.0, 23.5] {
            let s = SeasonalSun::new(d.to_radians()).sun_eci(0.0);
            assert!((s.norm() - 1.0).abs() < 1e-15);
            assert!((s.z.asin().to_degrees() - d).abs() < 1e-12);
            assert_eq!(s.y, 0.0);
        }
        // Moon's mean angular radius ≈ 0.259° (semi-diameter 15.5').
        let m = SeasonalSun {
            declination_rad: 0.0,
            moon_eci: Some(Vector3::x_axis()),
        };
        let r = m.moon(0.0).unwrap().angular_radius_rad.to_degrees();
        assert!((r - 0.259).abs() < 0.001, "{r}");
    }
}
