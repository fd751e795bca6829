//! LVLH frame and attitude profiles (conventions points 5-8).
//!
//! ```
//! use adkit::attitude::EulerOffsets;
//! // A +30° roll turns the body's +y axis toward LVLH nadir (+z).
//! let r = EulerOffsets::from_deg(30.0, 0.0, 0.0).dcm_lvlh_from_body();
//! let y = r * nalgebra::Vector3::y();
//! assert!((y.z - 0.5).abs() < 1e-12);
//! ```

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

use crate::orbit::CircularOrbit;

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
