//! LVLH frame and attitude profiles (conventions points 5-8).
//!
//! ```
//! use adkit::attitude::EulerOffsets;
//! // A +30° roll turns the body's +y axis toward LVLH nadir (+z).
//! let r = EulerOffsets::from_deg(30.0, 0.0, 0.0).dcm_lvlh_from_body();
//! let y = r * nalgebra::Vector3::y();
//! assert!((y.z - 0.5).abs() < 1e-12);
//! ```

pub mod pointing;
pub mod sampled;
pub mod schedule;
pub mod slew;

pub use schedule::{
    AttitudeSchedule, PointingMode, ScheduleError, ScheduleSpan, Segment, SpanKind,
};
pub use slew::SlewLimits;

use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};

use crate::ephem::SunMoonSource;
use crate::orbit::{CircularOrbit, OrbitError, Trajectory};

/// Roll, pitch, yaw offsets of the body from LVLH, applied as the 3-2-1
/// sequence `dcm_lvlh_from_body = Rz(yaw)·Ry(pitch)·Rx(roll)` (conventions
/// point 6).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EulerOffsets {
    /// Rotation about body x, rad.
    pub roll_rad: f64,
    /// Rotation about body y, rad.
    pub pitch_rad: f64,
    /// Rotation about body z, rad.
    pub yaw_rad: f64,
}

impl EulerOffsets {
    /// From degrees (edge helper).
    pub fn from_deg(roll_deg: f64, pitch_deg: f64, yaw_deg: f64) -> Self {
        Self {
            roll_rad: roll_deg.to_radians(),
            pitch_rad: pitch_deg.to_radians(),
            yaw_rad: yaw_deg.to_radians(),
        }
    }

    /// `dcm_lvlh_from_body = Rz(ψ)·Ry(θ)·Rx(φ)`, active rotations.
    pub fn dcm_lvlh_from_body(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), self.yaw_rad)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), self.pitch_rad)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), self.roll_rad)
    }
}

/// `dcm_eci_from_lvlh` at position `r_eci` and velocity `v_eci`: columns are
/// the LVLH axes in ECI (x = y × z, y = −ĥ, z = −r̂).
pub fn dcm_eci_from_lvlh(r_eci: &Vector3<f64>, v_eci: &Vector3<f64>) -> Rotation3<f64> {
    let z = -r_eci.normalize();
    let y = -r_eci.cross(v_eci).normalize();
    let x = y.cross(&z);
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]))
}

/// An attitude as a function of time: the spacecraft's orientation and body rate.
pub trait AttitudeProfile: Sync {
    /// Orientation at `t_s`.
    fn dcm_eci_from_body(&self, t_s: f64) -> Rotation3<f64>;
    /// Angular velocity of the body with respect to ECI, in body axes, rad/s.
    fn body_rate_body(&self, t_s: f64) -> Vector3<f64>;
    /// The same orientation as a quaternion.
    fn q_eci_from_body(&self, t_s: f64) -> UnitQuaternion<f64> {
        UnitQuaternion::from_rotation_matrix(&self.dcm_eci_from_body(t_s))
    }
}

/// The attitude at one instant: orientation and body rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AttitudeSample {
    /// Orientation of the body.
    pub dcm_eci_from_body: Rotation3<f64>,
    /// Angular velocity of the body with respect to ECI, in body axes, rad/s.
    pub body_rate_body: Vector3<f64>,
}

/// An attitude law on an orbit: the body's attitude at a time from the
/// spacecraft's state and the Sun, so that one law serves the seasonal
/// circle, a dated circle and a TLE alike. Schedules of pointing modes and
/// slews implement it; [`LvlhFixed`] is the constant-offset LVLH hold.
pub trait AttitudeLaw: Sync {
    /// The attitude at `t_s`, given the spacecraft's ECI position (km) and
    /// velocity (km/s) and the Sun's direction from it (ECI, unit).
    fn sample(
        &self,
        t_s: f64,
        r_eci_km: &Vector3<f64>,
        v_eci_km_s: &Vector3<f64>,
        sun_eci: &Unit<Vector3<f64>>,
    ) -> AttitudeSample;

    /// An upper bound on the body's angular rate relative to LVLH over
    /// `[t0_s, t1_s]`, rad/s (0 for a body fixed in LVLH). Event finders
    /// add it to the LVLH frame's own rate to bound how fast any
    /// body-fixed direction can move.
    fn rate_from_lvlh_bound_rad_per_s(&self, t0_s: f64, t1_s: f64) -> f64;

    /// `Some(dcm_lvlh_from_body)` when the body is fixed in LVLH for the
    /// whole law, so that callers may take a faster path.
    fn fixed_in_lvlh(&self) -> Option<Rotation3<f64>> {
        None
    }

    /// Times (s, increasing) at which the body rate may jump, such as
    /// segment and slew edges; steppers should not step across them.
    fn breakpoints_s(&self) -> &[f64] {
        &[]
    }
}

/// LVLH hold with a constant `dcm_lvlh_from_body` on any orbit: the body
/// turns with the LVLH frame, at `−|r × v| / r²` about LVLH y
/// (conventions point 5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LvlhFixed {
    /// The constant mounting of the body in LVLH.
    pub dcm_lvlh_from_body: Rotation3<f64>,
}

impl LvlhFixed {
    /// From roll/pitch/yaw offsets.
    pub fn from_offsets(offsets: &EulerOffsets) -> Self {
        Self {
            dcm_lvlh_from_body: offsets.dcm_lvlh_from_body(),
        }
    }
}

impl AttitudeLaw for LvlhFixed {
    fn sample(
        &self,
        _t_s: f64,
        r_eci_km: &Vector3<f64>,
        v_eci_km_s: &Vector3<f64>,
        _sun_eci: &Unit<Vector3<f64>>,
    ) -> AttitudeSample {
        let orbit_rate = r_eci_km.cross(v_eci_km_s).norm() / r_eci_km.norm_squared();
        let w_lvlh = Vector3::new(0.0, -orbit_rate, 0.0);
        AttitudeSample {
            dcm_eci_from_body: dcm_eci_from_lvlh(r_eci_km, v_eci_km_s) * self.dcm_lvlh_from_body,
            body_rate_body: self.dcm_lvlh_from_body.inverse() * w_lvlh,
        }
    }

    fn rate_from_lvlh_bound_rad_per_s(&self, _t0_s: f64, _t1_s: f64) -> f64 {
        0.0
    }

    fn fixed_in_lvlh(&self) -> Option<Rotation3<f64>> {
        Some(self.dcm_lvlh_from_body)
    }
}

/// Why a [`Flown`] profile cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlownError {
    /// The trajectory and the ephemeris are in frames that do not combine.
    #[error(transparent)]
    Frame(#[from] crate::frame::FrameMismatch),
    /// The trajectory fails somewhere on the span's check grid.
    #[error("the trajectory fails at t = {t_s} s of the flown span: {error}")]
    Trajectory {
        /// The first grid time that failed, s.
        t_s: f64,
        /// Why.
        error: OrbitError,
    },
    /// The span is empty or not finite.
    #[error("flown span [{t0_s}, {t1_s}] s is empty or not finite")]
    Span {
        /// Start, s.
        t0_s: f64,
        /// End, s.
        t1_s: f64,
    },
}

/// An attitude law flown on a trajectory under a Sun ephemeris: the
/// time-only [`AttitudeProfile`] the covariance and Monte Carlo engines
/// consume.
///
/// [`Trajectory::state_eci`] may fail (a TLE that decays, a time too far
/// out). [`Flown::new`] evaluates the trajectory at both ends of the span
/// and every [`Flown::CHECK_STEP_S`] in between (as
/// [`crate::orbit::tle::TleOrbit::check_span`] does) and refuses the span at the
/// first failure, so the profile is defined over it. Outside the span the
/// time is clamped to it. Should the trajectory still fail between two
/// grid times that passed (an SGP4 dip shorter than the step), the
/// attitude of the nearest grid time is used: the profile never panics and
/// always returns a rotation. [`Flown::sample`] is the fallible form.
pub struct Flown<'a> {
    trajectory: &'a dyn Trajectory,
    ephem: &'a dyn SunMoonSource,
    law: &'a dyn AttitudeLaw,
    t0_s: f64,
    t1_s: f64,
}

impl<'a> Flown<'a> {
    /// The trajectory check grid, s (one minute, as
    /// [`crate::orbit::tle::TleOrbit::check_span`] is used).
    pub const CHECK_STEP_S: f64 = crate::units::S_PER_MIN;

    /// `law` flown on `trajectory` under `ephem` over `[t0_s, t1_s]`
    /// (module docs of [`Flown`] for the checks).
    pub fn new(
        trajectory: &'a dyn Trajectory,
        ephem: &'a dyn SunMoonSource,
        law: &'a dyn AttitudeLaw,
        t0_s: f64,
        t1_s: f64,
    ) -> Result<Self, FlownError> {
        crate::frame::check_scene_frames(trajectory.frame(), ephem.frame())?;
        if !(t0_s.is_finite() && t1_s.is_finite() && t1_s >= t0_s) {
            return Err(FlownError::Span { t0_s, t1_s });
        }
        let n = ((t1_s - t0_s) / Self::CHECK_STEP_S).ceil() as u64;
        for k in 0..=n {
            let t = (t0_s + k as f64 * Self::CHECK_STEP_S).min(t1_s);
            trajectory
                .state_eci(t)
                .map_err(|error| FlownError::Trajectory { t_s: t, error })?;
        }
        Ok(Self {
            trajectory,
            ephem,
            law,
            t0_s,
            t1_s,
        })
    }

    /// The span, s.
    pub fn span_s(&self) -> (f64, f64) {
        (self.t0_s, self.t1_s)
    }

    /// The attitude at `t_s` (not clamped), or the trajectory's error.
    pub fn sample(&self, t_s: f64) -> Result<AttitudeSample, OrbitError> {
        let (r, v) = self.trajectory.state_eci(t_s)?;
        Ok(self.law.sample(t_s, &r, &v, &self.ephem.sun_eci(t_s)))
    }

    /// The attitude at `t_s` clamped to the span, falling back to the
    /// nearest check-grid time (which passed at construction).
    fn sample_total(&self, t_s: f64) -> AttitudeSample {
        let t = if t_s.is_nan() {
            self.t0_s
        } else {
            t_s.clamp(self.t0_s, self.t1_s)
        };
        self.sample(t).unwrap_or_else(|_| {
            let k = ((t - self.t0_s) / Self::CHECK_STEP_S).round();
            let tg = (self.t0_s + k * Self::CHECK_STEP_S).min(self.t1_s);
            self.sample(tg).unwrap_or_else(|_| {
                // Unreachable after `new`'s check unless the trajectory is
                // not deterministic; the start was checked too.
                self.sample(self.t0_s).unwrap_or(AttitudeSample {
                    dcm_eci_from_body: Rotation3::identity(),
                    body_rate_body: Vector3::zeros(),
                })
            })
        })
    }
}

impl AttitudeProfile for Flown<'_> {
    fn dcm_eci_from_body(&self, t_s: f64) -> Rotation3<f64> {
        self.sample_total(t_s).dcm_eci_from_body
    }

    fn body_rate_body(&self, t_s: f64) -> Vector3<f64> {
        self.sample_total(t_s).body_rate_body
    }
}

/// LVLH hold with constant roll/pitch/yaw offsets on a circular orbit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LvlhHold {
    /// The orbit.
    pub orbit: CircularOrbit,
    /// Constant offsets of the body from LVLH.
    pub offsets: EulerOffsets,
    dcm_lvlh_from_body: Rotation3<f64>,
}

impl LvlhHold {
    /// LVLH hold with offsets.
    pub fn new(orbit: CircularOrbit, offsets: EulerOffsets) -> Self {
        Self {
            orbit,
            offsets,
            dcm_lvlh_from_body: offsets.dcm_lvlh_from_body(),
        }
    }

    /// The constant body-from-LVLH mounting of this profile.
    pub fn dcm_lvlh_from_body(&self) -> Rotation3<f64> {
        self.dcm_lvlh_from_body
    }
}

impl AttitudeProfile for LvlhHold {
    fn dcm_eci_from_body(&self, t_s: f64) -> Rotation3<f64> {
        let (r, v) = self.orbit.state_eci(t_s);
        dcm_eci_from_lvlh(&r, &v) * self.dcm_lvlh_from_body
    }

    fn body_rate_body(&self, _t_s: f64) -> Vector3<f64> {
        // LVLH rotates at −n about its own y axis (conventions point 5).
        let w_lvlh = Vector3::new(0.0, -self.orbit.mean_motion_rad_per_s(), 0.0);
        self.dcm_lvlh_from_body.inverse() * w_lvlh
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn orbit() -> CircularOrbit {
        CircularOrbit::from_ltan(685.0, 98.3f64.to_radians(), 13.1667)
    }

    #[test]
    fn lvlh_axes() {
        let o = orbit();
        let (r, v) = o.state_eci(1234.0);
        let m = dcm_eci_from_lvlh(&r, &v);
        let x = m * Vector3::x();
        let y = m * Vector3::y();
        let z = m * Vector3::z();
        assert!((x - v.normalize()).norm() < 1e-12, "x along velocity");
        assert!((y + o.normal_eci()).norm() < 1e-12, "y = −orbit normal");
        assert!((z + r.normalize()).norm() < 1e-12, "z nadir");
        assert!((m.matrix().determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn body_rate_matches_numerical_derivative() {
        // ω from the attitude history: (R(t)ᵀ Ṙ(t)) is [ω×] in body axes.
        let p = LvlhHold::new(orbit(), EulerOffsets::from_deg(30.0, -10.0, 5.0));
        let t = 900.0;
        let h = 1e-3;
        let rp = p.dcm_eci_from_body(t + h);
        let rm = p.dcm_eci_from_body(t - h);
        let r0 = p.dcm_eci_from_body(t);
        let rdot = (rp.matrix() - rm.matrix()) / (2.0 * h);
        let wx = r0.matrix().transpose() * rdot;
        let w = Vector3::new(wx[(2, 1)], wx[(0, 2)], wx[(1, 0)]);
        assert!(
            (w - p.body_rate_body(t)).norm() < 1e-10,
            "{w} vs {}",
            p.body_rate_body(t)
        );
    }

    #[test]
    fn lvlh_fixed_law_equals_the_circular_hold() {
        // The law, fed the circle's state, gives the hold's attitude and rate.
        let o = orbit();
        let off = EulerOffsets::from_deg(-20.0, 15.0, 40.0);
        let hold = LvlhHold::new(o, off);
        let law = LvlhFixed::from_offsets(&off);
        let sun = Unit::new_normalize(Vector3::new(1.0, 2.0, 3.0));
        for t in [0.0, 777.0, 4321.0] {
            let (r, v) = o.state_eci(t);
            let s = law.sample(t, &r, &v, &sun);
            assert!(
                (s.dcm_eci_from_body.matrix() - hold.dcm_eci_from_body(t).matrix()).norm() < 1e-12
            );
            assert!((s.body_rate_body - hold.body_rate_body(t)).norm() < 1e-15);
        }
        assert_eq!(law.rate_from_lvlh_bound_rad_per_s(0.0, 1e4), 0.0);
    }

    /// A circle that fails (as a decayed TLE would) inside `bad`.
    struct Failing {
        orbit: CircularOrbit,
        bad: (f64, f64),
    }
    impl Trajectory for Failing {
        fn state_eci(&self, t_s: f64) -> Result<(Vector3<f64>, Vector3<f64>), OrbitError> {
            if t_s > self.bad.0 && t_s < self.bad.1 {
                Err(OrbitError::NonFiniteTime { t_s })
            } else {
                Ok(self.orbit.state_eci(t_s))
            }
        }
        fn frame(&self) -> crate::frame::InertialFrame {
            crate::frame::InertialFrame::PaperSunFixed
        }
    }

    #[test]
    fn flown_lvlh_fixed_law_is_the_circular_hold() {
        let o = orbit();
        let off = EulerOffsets::from_deg(10.0, -25.0, 3.0);
        let hold = LvlhHold::new(o, off);
        let law = LvlhFixed::from_offsets(&off);
        let sun = crate::ephem::SeasonalSun::new(0.2);
        let flown = Flown::new(&o, &sun, &law, 0.0, 6000.0).unwrap();
        for t in [0.0, 1234.5, 6000.0] {
            let d = flown.dcm_eci_from_body(t).matrix() - hold.dcm_eci_from_body(t).matrix();
            assert!(d.norm() < 1e-12);
            assert!((flown.body_rate_body(t) - hold.body_rate_body(t)).norm() < 1e-15);
        }
        // Outside the span the time is clamped to it.
        assert_eq!(
            flown.dcm_eci_from_body(9e9),
            flown.dcm_eci_from_body(6000.0)
        );
        assert_eq!(
            flown.dcm_eci_from_body(f64::NAN),
            flown.dcm_eci_from_body(0.0)
        );
    }

    #[test]
    fn flown_refuses_a_span_the_trajectory_fails_in_and_never_panics() {
        let o = orbit();
        let law = LvlhFixed::from_offsets(&EulerOffsets::default());
        let sun = crate::ephem::SeasonalSun::new(0.0);
        // Failing from 1000 s on: the first check-grid time after it is named.
        let decays = Failing {
            orbit: o,
            bad: (1000.0, f64::INFINITY),
        };
        match Flown::new(&decays, &sun, &law, 0.0, 2000.0) {
            Err(FlownError::Trajectory { t_s, .. }) => assert_eq!(t_s, 1020.0),
            _ => panic!("the span was not refused"),
        }
        assert!(Flown::new(&decays, &sun, &law, 0.0, 900.0).is_ok());
        assert!(matches!(
            Flown::new(&decays, &sun, &law, 10.0, f64::NAN),
            Err(FlownError::Span { .. })
        ));
        // A failure between two grid times that passed: the nearest grid
        // time's attitude.
        let dip = Failing {
            orbit: o,
            bad: (30.0, 40.0),
        };
        let flown = Flown::new(&dip, &sun, &law, 0.0, 600.0).unwrap();
        assert!(flown.sample(35.0).is_err());
        let grid_1 = Flown::CHECK_STEP_S;
        assert_eq!(
            flown.dcm_eci_from_body(35.0),
            flown.dcm_eci_from_body(grid_1)
        );
        // Frames that do not combine.
        let almanac = crate::ephem::almanac::AlmanacSunMoon {
            epoch: crate::time::parse_epoch("2026-03-20T12:00:00").unwrap(),
        };
        assert!(matches!(
            Flown::new(&o, &almanac, &law, 0.0, 10.0),
            Err(FlownError::Frame(_))
        ));
    }

    #[test]
    fn euler_sequence_explicit() {
        // Hand-built 3-2-1 matrix for roll 10°, pitch 20°, yaw 30°.
        let (f, t, s) = (10f64.to_radians(), 20f64.to_radians(), 30f64.to_radians());
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, f.cos(), -f.sin(), 0.0, f.sin(), f.cos());
        let ry = Matrix3::new(t.cos(), 0.0, t.sin(), 0.0, 1.0, 0.0, -t.sin(), 0.0, t.cos());
        let rz = Matrix3::new(s.cos(), -s.sin(), 0.0, s.sin(), s.cos(), 0.0, 0.0, 0.0, 1.0);
        let m = EulerOffsets::from_deg(10.0, 20.0, 30.0).dcm_lvlh_from_body();
        assert!((m.matrix() - rz * ry * rx).norm() < 1e-14);
    }

    proptest! {
        #[test]
        fn prop_rotation_roundtrip(roll in -180.0..180.0f64, pitch in -89.0..89.0f64, yaw in -180.0..180.0f64,
                                   vx in -1.0..1.0f64, vy in -1.0..1.0f64, vz in -1.0..1.0f64) {
            let m = EulerOffsets::from_deg(roll, pitch, yaw).dcm_lvlh_from_body();
            let v = Vector3::new(vx, vy, vz);
            // Forward then back returns the vector; the quaternion form agrees.
            prop_assert!((m.inverse() * (m * v) - v).norm() < 1e-12);
            let q = UnitQuaternion::from_rotation_matrix(&m);
            prop_assert!((q * v - m * v).norm() < 1e-12);
            // Angles are preserved.
            prop_assert!(((m * v).norm() - v.norm()).abs() < 1e-12);
        }
    }
}
