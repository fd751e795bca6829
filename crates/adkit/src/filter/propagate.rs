//! Propagation: the exact quaternion step for a constant rate (the
//! covariance step is [`super::Mekf`]'s).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// `exp(½ ω Δt)`: the rotation by the angle `|ω|Δt` about `ω`, as a unit
/// quaternion `[cos h, ω̂ sin h]` with `h = |ω|Δt/2` (conventions point 8).
///
/// For `h < 10⁻²` the Taylor series of `cos h` and `sin h / |ω|` to `h⁸`
/// are used; their truncation error (`h¹⁰/10!`) is below 3·10⁻²⁷, so the
/// result is the closed form to rounding, with no square root or
/// trigonometry and no division by a small `|ω|`.
#[inline]
pub fn rotation_step(omega: &Vector3<f64>, dt: f64) -> UnitQuaternion<f64> {
    let h2 = 0.25 * omega.norm_squared() * dt * dt;
    let (c, s) = if h2 < 1e-4 {
        // cos h and (sin h)/h, Horner form, multiplying by reciprocal
        // constants (a division is a long-latency instruction).
        const C: [f64; 4] = [1.0 / 2.0, 1.0 / 12.0, 1.0 / 30.0, 1.0 / 56.0];
        const S: [f64; 4] = [1.0 / 6.0, 1.0 / 20.0, 1.0 / 42.0, 1.0 / 72.0];
        let c = 1.0 - h2 * C[0] * (1.0 - h2 * C[1] * (1.0 - h2 * C[2] * (1.0 - h2 * C[3])));
        let sinc = 1.0 - h2 * S[0] * (1.0 - h2 * S[1] * (1.0 - h2 * S[2] * (1.0 - h2 * S[3])));
        (c, 0.5 * dt * sinc)
    } else {
        let w = omega.norm();
        let h = 0.5 * w * dt;
        (h.cos(), h.sin() / w)
    };
    UnitQuaternion::new_unchecked(Quaternion::new(c, omega.x * s, omega.y * s, omega.z * s))
}

/// `q ⊗ exp(½ ω Δt)`, renormalised.
#[inline(always)]
pub fn propagate_attitude(
    q: &UnitQuaternion<f64>,
    omega: &Vector3<f64>,
    dt: f64,
) -> UnitQuaternion<f64> {
    let r = q.quaternion() * rotation_step(omega, dt).quaternion();
    renormalise_product(r)
}

/// `q/|q|` (one square root and one division).
#[inline]
pub fn normalise(q: Quaternion<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(q * (1.0 / q.coords.norm_squared().sqrt()))
}

/// `q/|q|` for a product of unit quaternions, whose norm is 1 to rounding:
/// with `|q|² = 1 + e`, `1/|q| = 1 − e/2` to `O(e²)` (≈ 10⁻³¹), without the
/// square root and division.
#[inline]
pub fn renormalise_product(q: Quaternion<f64>) -> UnitQuaternion<f64> {
    let e = q.coords.norm_squared() - 1.0;
    // (NaN passes: the caller reports a non-finite state where it arose.)
    debug_assert!(
        e.is_nan() || e.abs() < 1e-9,
        "not a product of unit quaternions: |q|² − 1 = {e}"
    );
    UnitQuaternion::new_unchecked(q * (1.0 - 0.5 * e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_step_branches_agree_with_axis_angle() {
        for (w, dt) in [
            (Vector3::new(0.0, -1.07e-3, 0.0), 0.25),
            (Vector3::new(0.01, -0.02, 0.03), 0.25),
            (Vector3::new(0.3, 0.5, -0.2), 0.1),
            (Vector3::new(1.0, 2.0, -3.0), 1.0),
            (Vector3::zeros(), 0.25),
        ] {
            let q = rotation_step(&w, dt);
            let exact = UnitQuaternion::from_scaled_axis(w * dt);
            assert!(
                (q.quaternion() - exact.quaternion()).norm() < 1e-15,
                "{w} {dt}"
            );
            assert!((q.norm() - 1.0).abs() < 1e-15);
        }
    }
}
