//! The reset: fold the estimated error state into the reference attitude and
//! bias (multiplicative for the attitude, conventions point 9).

use nalgebra::{Quaternion, UnitQuaternion, Vector3, Vector6};

use super::propagate::{normalise, renormalise_product};

/// `δq(v) = [1, v/2]` normalised: the small rotation by the rotation vector
/// `v` (equal to `exp(v/2)` to third order in `|v|`).
#[inline]
pub fn small_rotation(v: &Vector3<f64>) -> UnitQuaternion<f64> {
    normalise(Quaternion::new(1.0, 0.5 * v.x, 0.5 * v.y, 0.5 * v.z))
}

/// `q ← q ⊗ δq(δφ)` (renormalised), `b ← b + δb`, for `δx = [δφ, δb]`.
pub(crate) fn fold(q: &mut UnitQuaternion<f64>, b: &mut Vector3<f64>, dx: &Vector6<f64>) {
    let dphi = dx.fixed_rows::<3>(0).into_owned();
    *q = renormalise_product(q.quaternion() * small_rotation(&dphi).quaternion());
    *b += dx.fixed_rows::<3>(3);
}

/// `2·vec(q)` with the sign of the scalar part made non-negative: the
/// small-angle rotation vector of `q` (the shorter of the two rotations).
#[inline]
pub fn small_angle_vector(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let s = if q.w < 0.0 { -2.0 } else { 2.0 };
    Vector3::new(q.i * s, q.j * s, q.k * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fold_keeps_unit_norm() {
        let mut q = UnitQuaternion::from_euler_angles(0.3, -1.2, 2.0);
        let mut b = Vector3::zeros();
        // 10⁵ resets of up to ~1e-3 rad, of mixed signs.
        let mut x = 0.123_f64;
        for i in 0..100_000 {
            x = (x * 3.7 + 0.31).fract();
            let v = Vector6::new(
                1e-3 * (x - 0.5),
                -7e-4 * (x - 0.2),
                3e-4 * (0.5 - x),
                1e-7,
                0.0,
                -1e-7,
            );
            fold(&mut q, &mut b, &v);
            assert!((q.quaternion().norm() - 1.0).abs() < 1e-15, "step {i}");
        }
        assert!((b.x - 1e-2).abs() < 1e-12);
    }

    #[test]
    fn fold_applies_body_frame_correction() {
        let q0 = UnitQuaternion::from_euler_angles(0.1, 0.2, 0.3);
        let v = Vector3::new(1e-4, -2e-4, 3e-4);
        let mut q = q0;
        let mut b = Vector3::zeros();
        fold(&mut q, &mut b, &Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0));
        let d = small_angle_vector(&(q0.inverse() * q));
        // 2·vec(δq(v)) = v/√(1 + |v|²/4): equal to v to third order.
        assert!((d - v).norm() < v.norm().powi(3));
    }
}
