//! Propagation: the exact quaternion step for a constant rate, and the
//! block-structured covariance step `P ← ΦPΦᵀ + Qd`, `P_xs ← ΦP_xs`.

use nalgebra::{Matrix3, Matrix6, Matrix6x3, Quaternion, UnitQuaternion, Vector3};

use crate::covariance::discrete::{process_noise, transition};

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
#[inline]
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

/// One covariance step over `dt` with the mean estimated rate `omega_hat`:
/// `P ← ΦPΦᵀ + Qd` and `P_xs,k ← ΦP_xs,k` for the first `n` blocks of
/// `pxs`. Φ and Qd are [`transition`] and [`process_noise`]; their
/// structure (`Φ21 = 0`, `Φ22 = I`) is used so only the attitude rows are
/// multiplied.
pub(crate) fn propagate_covariance(
    p: &mut Matrix6<f64>,
    pxs: &mut [Matrix6x3<f64>],
    omega_hat: &Vector3<f64>,
    dt: f64,
    arw: f64,
    rrw: f64,
) {
    let (f11, f12) = propagate_state_covariance(p, omega_hat, dt, arw, rrw);
    for x in pxs.iter_mut() {
        let top = f11 * x.fixed_view::<3, 3>(0, 0) + f12 * x.fixed_view::<3, 3>(3, 0);
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&top);
    }
}

/// The `P ← ΦPΦᵀ + Qd` part of [`propagate_covariance`]; returns Φ's
/// attitude rows `(F11, F12)` for the caller's `P_xs` blocks (their
/// attitude rows become `F11 X_top + F12 X_bottom`, the others stay).
pub(crate) fn propagate_state_covariance(
    p: &mut Matrix6<f64>,
    omega_hat: &Vector3<f64>,
    dt: f64,
    arw: f64,
    rrw: f64,
) -> (Matrix3<f64>, Matrix3<f64>) {
    let phi = transition(omega_hat, dt);
    let qd = process_noise(omega_hat, dt, arw, rrw);
    let f11: Matrix3<f64> = phi.fixed_view::<3, 3>(0, 0).into_owned();
    let f12: Matrix3<f64> = phi.fixed_view::<3, 3>(0, 3).into_owned();
    let a: Matrix3<f64> = p.fixed_view::<3, 3>(0, 0).into_owned();
    let b: Matrix3<f64> = p.fixed_view::<3, 3>(0, 3).into_owned();
    let c: Matrix3<f64> = p.fixed_view::<3, 3>(3, 3).into_owned();
    // ΦPΦᵀ with Φ = [[F11, F12], [0, I]]:
    //   top-left  = (F11 A + F12 Bᵀ) F11ᵀ + (F11 B + F12 C) F12ᵀ
    //   top-right = F11 B + F12 C,   bottom-right = C.
    let m = f11 * a + f12 * b.transpose();
    let n = f11 * b + f12 * c;
    let mut tl = m * f11.transpose() + n * f12.transpose() + qd.fixed_view::<3, 3>(0, 0);
    tl = 0.5 * (tl + tl.transpose());
    let tr = n + qd.fixed_view::<3, 3>(0, 3);
    let br = c + qd.fixed_view::<3, 3>(3, 3);
    p.fixed_view_mut::<3, 3>(0, 0).copy_from(&tl);
    p.fixed_view_mut::<3, 3>(0, 3).copy_from(&tr);
    p.fixed_view_mut::<3, 3>(3, 0).copy_from(&tr.transpose());
    p.fixed_view_mut::<3, 3>(3, 3).copy_from(&br);
    (f11, f12)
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

    #[test]
    fn block_propagation_equals_full_product() {
        let w = Vector3::new(0.01, -0.03, 0.02);
        let dt = 0.5;
        let mut p = Matrix6::from_fn(|i, j| 1e-8 * ((i * 7 + j * 3) % 5) as f64);
        p = p * p.transpose() + Matrix6::identity() * 1e-9;
        let mut x = [Matrix6x3::from_fn(|i, j| (i as f64 - j as f64) * 1e-7)];
        let phi = transition(&w, dt);
        let qd = process_noise(&w, dt, 1e-6, 1e-8);
        let p_ref = phi * p * phi.transpose() + qd;
        let x_ref = phi * x[0];
        propagate_covariance(&mut p, &mut x, &w, dt, 1e-6, 1e-8);
        assert!((p - p_ref).abs().max() < 1e-22);
        assert!((x[0] - x_ref).abs().max() < 1e-21);
    }
}
