//! Two-axis direction sensors: a fine sun sensor (the Sun's direction) and
//! an Earth horizon sensor (the nadir's, read as roll and pitch), the
//! KOMPSAT baseline of the paper's Table 3.
//!
//! **Measurement.** The sensor sees a unit direction `v` in its own axes
//! (boresight +z) and reports its two tangent angles
//!
//! ```text
//! α = atan2(v_x, v_z),   β = atan2(v_y, v_z)
//! ```
//!
//! (for a sun sensor the usual "α, β" slit angles; for a nadir-looking
//! Earth sensor whose axes are the body's, β = roll and α = −pitch, see
//! [`roll_pitch_from_nadir`]). The direction is visible when it lies inside
//! the field of view ([`FieldOfView`]) and, for the Sun, when the
//! spacecraft is lit ([`crate::ephem::eclipse`]).
//!
//! **Sensitivity to the attitude error** (conventions point 9:
//! `q_true = q_est ⊗ δq(φ)`, φ in body axes). A direction fixed in ECI is
//! seen in the true body frame as `v_true = R(δq)ᵀ v_est ≈ v_est − φ × v_est
//! = v_est + [v_est×] φ`, so the residual (measured minus predicted
//! angles) is `H φ` with
//!
//! ```text
//! H = J(v_sensor) · C_sensor_from_body · [v_body×]      (2×3)
//! J = [ v_z/(v_x²+v_z²)   0                −v_x/(v_x²+v_z²) ]
//!     [ 0                 v_z/(v_y²+v_z²)  −v_y/(v_y²+v_z²) ]
//! ```
//!
//! `H v_body = 0`: a direction says nothing about the rotation about it,
//! which is why a sun sensor leaves the attitude about the Sun line (and an
//! Earth sensor yaw) to the gyro and the orbit's coupling.

use nalgebra::{Matrix2x3, Matrix3, Rotation3, Vector2, Vector3};

/// The region of directions a two-axis sensor reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FieldOfView {
    /// A cone of this half-angle about the boresight, rad.
    Cone {
        /// Half-angle, rad.
        half_angle_rad: f64,
    },
    /// A square: each tangent angle within ± this, rad (slit sensors).
    Square {
        /// Largest |α| and |β|, rad.
        half_width_rad: f64,
    },
}

impl FieldOfView {
    /// Whether the direction `v_sensor` (unit, sensor axes) is inside.
    pub fn contains(&self, v_sensor: &Vector3<f64>) -> bool {
        if v_sensor.z <= 0.0 {
            return false;
        }
        match *self {
            FieldOfView::Cone { half_angle_rad } => {
                v_sensor.z >= half_angle_rad.cos() * v_sensor.norm()
            }
            FieldOfView::Square { half_width_rad } => {
                let [a, b] = tangent_angles(v_sensor);
                a.abs() <= half_width_rad && b.abs() <= half_width_rad
            }
        }
    }
}

/// The tangent angles `[α, β]` of a direction in sensor axes (module
/// docs), rad.
pub fn tangent_angles(v_sensor: &Vector3<f64>) -> [f64; 2] {
    [v_sensor.x.atan2(v_sensor.z), v_sensor.y.atan2(v_sensor.z)]
}

/// `∂[α, β]/∂v` at `v_sensor` (module docs).
pub fn tangent_jacobian(v_sensor: &Vector3<f64>) -> Matrix2x3<f64> {
    let (x, y, z) = (v_sensor.x, v_sensor.y, v_sensor.z);
    let dxz = x * x + z * z;
    let dyz = y * y + z * z;
    Matrix2x3::new(z / dxz, 0.0, -x / dxz, 0.0, z / dyz, -y / dyz)
}

/// A two-axis direction sensor mounted on the body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoAxisSensor {
    /// Mounting: sensor axes to body axes (sensor +z the boresight).
    pub dcm_body_from_sensor: Rotation3<f64>,
    /// What it reports.
    pub fov: FieldOfView,
}

impl TwoAxisSensor {
    /// The direction `v_body` (unit, body axes) in sensor axes.
    pub fn to_sensor(&self, v_body: &Vector3<f64>) -> Vector3<f64> {
        self.dcm_body_from_sensor.inverse() * v_body
    }

    /// The measured angles of `v_body` when it is in the field of view.
    pub fn measure(&self, v_body: &Vector3<f64>) -> Option<[f64; 2]> {
        let v = self.to_sensor(v_body);
        self.fov.contains(&v).then(|| tangent_angles(&v))
    }

    /// `H` (module docs): the angles' residual per body attitude error φ.
    pub fn sensitivity(&self, v_body: &Vector3<f64>) -> Matrix2x3<f64> {
        let c_sensor_from_body: Matrix3<f64> = self.dcm_body_from_sensor.inverse().into_inner();
        tangent_jacobian(&(c_sensor_from_body * v_body))
            * c_sensor_from_body
            * v_body.cross_matrix()
    }
}

/// Roll and pitch of the body from LVLH read off the nadir direction in
/// body axes, for an Earth sensor whose axes are the body's (boresight
/// +z toward nadir in the LVLH hold, conventions point 4): a roll φ about
/// +x (`dcm_lvlh_from_body = R_x(φ)`) puts nadir at `R_x(φ)ᵀ ẑ = (0, sin φ,
/// cos φ)` and a pitch θ about +y at `(−sin θ, 0, cos θ)`, so `roll = β`
/// and `pitch = −α` (exact for a pure roll or a pure pitch, first order
/// for both).
pub fn roll_pitch_from_nadir(nadir_body: &Vector3<f64>) -> Vector2<f64> {
    let [a, b] = tangent_angles(nadir_body);
    Vector2::new(b, -a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::UnitQuaternion;

    fn mount() -> TwoAxisSensor {
        // Boresight toward body (1, 1, 1)/√3, rotated about it by 20°.
        let z = Vector3::new(1.0, 1.0, 1.0).normalize();
        let base = Rotation3::rotation_between(&Vector3::z(), &z).unwrap();
        TwoAxisSensor {
            dcm_body_from_sensor: base * Rotation3::from_axis_angle(&Vector3::z_axis(), 0.35),
            fov: FieldOfView::Cone {
                half_angle_rad: 60f64.to_radians(),
            },
        }
    }

    #[test]
    fn val_sensitivity_equals_the_finite_difference_through_the_error_quaternion() {
        // Build the true attitude as q_est ⊗ δq(φ) with quaternions (the
        // convention itself, not its linearisation), see the ECI direction
        // in the true body frame and difference the measured angles.
        let s = mount();
        let q_est = UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1);
        let v_eci = Vector3::new(0.2, 0.9, 0.4).normalize();
        let v_body_est = q_est.inverse() * v_eci;
        let y0 = s.measure(&v_body_est).expect("in view");
        let h = s.sensitivity(&v_body_est);
        let eps = 1e-7;
        for k in 0..3 {
            let mut phi = Vector3::zeros();
            phi[k] = eps;
            let q_true = q_est * UnitQuaternion::from_scaled_axis(phi);
            let y = s.measure(&(q_true.inverse() * v_eci)).unwrap();
            for i in 0..2 {
                let fd = (y[i] - y0[i]) / eps;
                assert!(
                    (fd - h[(i, k)]).abs() < 1e-6,
                    "H[{i},{k}] = {} vs {fd}",
                    h[(i, k)]
                );
            }
        }
        // No information about the rotation about the direction itself.
        assert!((h * v_body_est).norm() < 1e-14);
    }

    #[test]
    fn val_roll_and_pitch_of_the_nadir_are_exact_for_pure_rotations() {
        // In the LVLH hold nadir is body +z. Rolling the body by φ about x
        // (true = LVLH ⊗ R_x(φ)) puts nadir at R_x(φ)ᵀ ẑ.
        for ang in [-0.3f64, -1e-3, 0.0, 2e-4, 0.25] {
            let roll = Rotation3::from_axis_angle(&Vector3::x_axis(), ang);
            let n = roll.inverse() * Vector3::z();
            let rp = roll_pitch_from_nadir(&n);
            assert!((rp.x - ang).abs() < 1e-15 && rp.y.abs() < 1e-15, "{rp}");
            let pitch = Rotation3::from_axis_angle(&Vector3::y_axis(), ang);
            let n = pitch.inverse() * Vector3::z();
            let rp = roll_pitch_from_nadir(&n);
            assert!((rp.y - ang).abs() < 1e-15 && rp.x.abs() < 1e-15, "{rp}");
        }
        // An Earth sensor in body axes then has H = J [ẑ×] = [[0, −1, 0],
        // [1, 0, 0]]: α = −pitch responds to −φ_y, β = roll to φ_x, yaw is
        // unseen.
        let es = TwoAxisSensor {
            dcm_body_from_sensor: Rotation3::identity(),
            fov: FieldOfView::Cone {
                half_angle_rad: 0.5,
            },
        };
        let h = es.sensitivity(&Vector3::z());
        let want = Matrix2x3::new(0.0, -1.0, 0.0, 1.0, 0.0, 0.0);
        assert!((h - want).norm() < 1e-15, "{h}");
    }

    #[test]
    fn field_of_view_edges() {
        let cone = FieldOfView::Cone {
            half_angle_rad: 0.5,
        };
        let at = |a: f64| Vector3::new(a.sin(), 0.0, a.cos());
        assert!(cone.contains(&at(0.499_999)));
        assert!(!cone.contains(&at(0.500_001)));
        assert!(!cone.contains(&-Vector3::z()));
        let sq = FieldOfView::Square {
            half_width_rad: 0.5,
        };
        // The square's corner is outside the inscribed cone but inside.
        let corner = Vector3::new(0.49f64.tan(), 0.49f64.tan(), 1.0).normalize();
        assert!(sq.contains(&corner) && !cone.contains(&corner));
        assert!(!sq.contains(&Vector3::new(0.51f64.tan(), 0.0, 1.0).normalize()));
    }
}
