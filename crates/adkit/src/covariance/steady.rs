//! Direct steady-state solvers for the window-averaged filter: the discrete
//! Riccati equation by a structure-preserving doubling algorithm, and the
//! discrete Lyapunov (Stein) equation by Smith doubling.
//!
//! # The windowed Riccati equation
//!
//! One update window maps the filter's posterior covariance `P` to the
//! augmented prior `Y = B P Bᵀ + Q` of `[x, s]` (state and residual sum,
//! see [`super`]). With `B = [A; H]` and `Q = [[Qxx, S], [Sᵀ, R]]` the
//! update gives
//!
//! ```text
//! P⁺ = A P Aᵀ + Qxx − (A P Hᵀ + S)(H P Hᵀ + R)⁻¹(A P Hᵀ + S)ᵀ
//! ```
//!
//! a Riccati recursion with correlated process and measurement noise (the
//! residual sum saw the process noise of its own window). With
//! `Ā = A − S R⁻¹ H` and `Q̄ = Qxx − S R⁻¹ Sᵀ` it is the standard form
//! `P⁺ = Ā P Āᵀ + Q̄ − Ā P Hᵀ (H P Hᵀ + R)⁻¹ H P Āᵀ`, whose fixed point is
//! found by the doubling algorithm of Chu, Fan, Lin and Wang (2004):
//! `A' = A(I+GH)⁻¹A, G' = G + A(I+GH)⁻¹GAᵀ, H' = H + AᵀH(I+GH)⁻¹A` with
//! `A₀ = Āᵀ, G₀ = Hᵀ R⁻¹ H, H₀ = Q̄`; `H_k` converges quadratically to `P`.
//!
//! # The Stein equation
//!
//! `X = M X Mᵀ + F` for a stable `M` (spectral radius below one) is
//! `Σ Mᵏ F Mᵏᵀ`, summed by doubling: `X ← X + Mₖ X Mₖᵀ`, `Mₖ₊₁ = Mₖ²`. The
//! number of squarings also tells how fast the closed loop forgets: after
//! `2ʲ` windows `‖Mʲ‖` is below the tolerance ([`Stein::memory_windows`]).

use nalgebra::{DMatrix, Matrix6};

/// Iteration limit of both doublings (each step doubles the horizon: 2⁶⁰
/// windows is far past any run).
const MAX_DOUBLINGS: usize = 60;

/// Posterior steady state of the windowed Riccati recursion (module docs).
///
/// `a` and `qxx` are 6×6, `h` is m×6, `s` 6×m and `r` m×m (positive
/// definite). Returns `None` when `r` is singular or the doubling does not
/// converge (no stabilising solution, e.g. without process noise).
pub fn dare_windowed(
    a: &Matrix6<f64>,
    qxx: &Matrix6<f64>,
    h: &DMatrix<f64>,
    s: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<Matrix6<f64>> {
    let r_chol = r.clone().cholesky()?;
    // S R⁻¹ (6×m) and Hᵀ R⁻¹ H (6×6).
    let s_rinv = r_chol.solve(&s.transpose()).transpose();
    let rinv_h = r_chol.solve(h);
    let to6 = |m: DMatrix<f64>| Matrix6::from_fn(|i, j| m[(i, j)]);
    let a_bar = a - to6(&s_rinv * h);
    let q_bar = qxx - to6(&s_rinv * s.transpose());
    let mut ak = a_bar.transpose();
    let mut gk = to6(h.transpose() * rinv_h);
    let mut hk = q_bar;
    for _ in 0..MAX_DOUBLINGS {
        let w = (Matrix6::identity() + gk * hk).try_inverse()?;
        let a_w = ak * w;
        let h_next = hk + ak.transpose() * hk * w * ak;
        let g_next = gk + a_w * gk * ak.transpose();
        ak = a_w * ak;
        let change = (h_next - hk).abs().max();
        hk = 0.5 * (h_next + h_next.transpose());
        gk = 0.5 * (g_next + g_next.transpose());
        if !hk.iter().all(|v| v.is_finite()) {
            return None;
        }
        if change <= 1e-15 * hk.abs().max() && ak.abs().max() < 1e-12 {
            return Some(hk);
        }
    }
    None
}

/// The windowed Riccati map itself: `P ↦ P⁺` (module docs), for residual
/// checks and fixed-point iteration. Returns `None` when `H P Hᵀ + R` is
/// not positive definite.
pub fn riccati_step(
    p: &Matrix6<f64>,
    a: &Matrix6<f64>,
    qxx: &Matrix6<f64>,
    h: &DMatrix<f64>,
    s: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<Matrix6<f64>> {
    let pd = DMatrix::from_fn(6, 6, |i, j| p[(i, j)]);
    let ad = DMatrix::from_fn(6, 6, |i, j| a[(i, j)]);
    let yxs = &ad * &pd * h.transpose() + s;
    let yss = h * &pd * h.transpose() + r;
    let k = yss.cholesky()?.solve(&yxs.transpose()).transpose();
    let corr = &k * yxs.transpose();
    let out = a * p * a.transpose() + qxx - Matrix6::from_fn(|i, j| corr[(i, j)]);
    Some(0.5 * (out + out.transpose()))
}

/// The solution of a Stein equation `X = M X Mᵀ + F` (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stein {
    /// The solution.
    pub x: Matrix6<f64>,
    /// A number of windows after which `‖Mⁿ‖` (max entry) is below
    /// `memory_tol`.
    pub memory_windows: usize,
}

/// Solves `X = M X Mᵀ + F` by Smith doubling; `None` when `M` is not stable
/// (the doubling does not converge). `memory_tol` sets
/// [`Stein::memory_windows`].
pub fn stein(m: &Matrix6<f64>, f: &Matrix6<f64>, memory_tol: f64) -> Option<Stein> {
    let mut x = *f;
    // powers[i] = M^(2^i).
    let mut powers = vec![*m];
    let mut memory = None;
    for _ in 0..MAX_DOUBLINGS {
        let mk = powers[powers.len() - 1];
        let size = mk.abs().max();
        if !size.is_finite() {
            return None;
        }
        if memory.is_none() && size < memory_tol {
            memory = Some(memory_length(&powers, memory_tol));
        }
        // The rest of the series is below 36‖Mⁿ‖² of the sum so far.
        if let (Some(memory_windows), true) = (memory, 36.0 * size * size < 1e-17) {
            return Some(Stein { x, memory_windows });
        }
        x += mk * x * mk.transpose();
        x = 0.5 * (x + x.transpose());
        powers.push(mk * mk);
    }
    None
}

/// The smallest `n` (to within the greedy binary search) with `‖Mⁿ‖ <
/// tol`, given `powers[i] = M^(2^i)` whose last entry is below `tol`.
fn memory_length(powers: &[Matrix6<f64>], tol: f64) -> usize {
    let j = powers.len() - 1;
    if j == 0 {
        return 1;
    }
    // Largest product at or above tol, built from high powers down.
    let mut x = powers[j - 1];
    let mut n = 1usize << (j - 1);
    for i in (0..j - 1).rev() {
        let cand = x * powers[i];
        if cand.abs().max() >= tol {
            x = cand;
            n += 1 << i;
        }
    }
    n + 1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::covariance::discrete::{process_noise, transition};
    use nalgebra::Vector3;

    /// `(A, Qxx, H, S, R)` of one window.
    type System = (
        Matrix6<f64>,
        Matrix6<f64>,
        DMatrix<f64>,
        DMatrix<f64>,
        DMatrix<f64>,
    );

    /// A windowed system like the paper's: 10 s windows of 20 averaged
    /// attitude samples (built by hand, independently of the engine's map).
    fn system() -> System {
        let omega = Vector3::new(0.0, -1.07e-3, 0.0);
        let (n_s, dt) = (20usize, 0.5);
        let (arw, rrw, nea) = (1.0e-8, 1.5e-10, 3.6e-5);
        // Augmented state [x (6), s (3)], stepped sample by sample.
        let mut b = DMatrix::<f64>::zeros(9, 6);
        b.view_mut((0, 0), (6, 6)).fill_with_identity();
        let mut q = DMatrix::<f64>::zeros(9, 9);
        for _ in 0..n_s {
            let phi = transition(&omega, dt);
            let qd = process_noise(&omega, dt, arw, rrw);
            let mut pa = DMatrix::<f64>::identity(9, 9);
            pa.view_mut((0, 0), (6, 6))
                .copy_from(&DMatrix::from_fn(6, 6, |i, j| phi[(i, j)]));
            // s += φ (after the propagation to the sample).
            let mut sa = DMatrix::<f64>::identity(9, 9);
            for i in 0..3 {
                sa[(6 + i, i)] = 1.0;
            }
            let step = &sa * &pa;
            b = &step * &b;
            let mut qn = DMatrix::<f64>::zeros(9, 9);
            qn.view_mut((0, 0), (6, 6))
                .copy_from(&DMatrix::from_fn(6, 6, |i, j| qd[(i, j)]));
            q = &step * &q * step.transpose() + &sa * qn * sa.transpose();
            for i in 6..9 {
                q[(i, i)] += nea * nea;
            }
        }
        let a = Matrix6::from_fn(|i, j| b[(i, j)]);
        let qxx = Matrix6::from_fn(|i, j| q[(i, j)]);
        let h = b.rows(6, 3).into_owned();
        let s = q.view((0, 6), (6, 3)).into_owned();
        let r = q.view((6, 6), (3, 3)).into_owned();
        (a, qxx, h, s, r)
    }

    fn rel(a: &Matrix6<f64>, b: &Matrix6<f64>) -> f64 {
        (0..6)
            .map(|i| ((a[(i, i)] - b[(i, i)]) / b[(i, i)]).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn dare_matches_fixed_point_iteration_and_its_equation() {
        let (a, qxx, h, s, r) = system();
        let p = dare_windowed(&a, &qxx, &h, &s, &r).unwrap();
        // Residual of the equation itself, relative per diagonal entry.
        let res = riccati_step(&p, &a, &qxx, &h, &s, &r).unwrap();
        assert!(rel(&res, &p) < 1e-10, "residual {}", rel(&res, &p));
        // A second algorithm: the recursion iterated to convergence.
        let mut x = Matrix6::from_diagonal(&nalgebra::Vector6::new(
            1e-8, 1e-8, 1e-8, 1e-12, 1e-12, 1e-12,
        ));
        for _ in 0..200_000 {
            x = riccati_step(&x, &a, &qxx, &h, &s, &r).unwrap();
        }
        assert!(rel(&x, &p) < 1e-9, "fixed point {}", rel(&x, &p));
        // Without the cross term S the answer differs: the term matters here.
        let zero = DMatrix::zeros(6, 3);
        let p0 = dare_windowed(&a, &qxx, &h, &zero, &r).unwrap();
        assert!(rel(&p0, &p) > 1e-4);
    }

    #[test]
    fn stein_solves_its_equation_and_matches_the_series() {
        let (a, qxx, h, s, r) = system();
        let p = dare_windowed(&a, &qxx, &h, &s, &r).unwrap();
        let pd = DMatrix::from_fn(6, 6, |i, j| p[(i, j)]);
        let ad = DMatrix::from_fn(6, 6, |i, j| a[(i, j)]);
        let yxs = &ad * &pd * h.transpose() + &s;
        let yss = &h * &pd * h.transpose() + &r;
        let k = yss.cholesky().unwrap().solve(&yxs.transpose()).transpose();
        let m = a - Matrix6::from_fn(|i, j| (&k * &h)[(i, j)]);
        let f = Matrix6::from_diagonal(&nalgebra::Vector6::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0));
        let sol = stein(&m, &f, 1e-12).unwrap();
        let res = m * sol.x * m.transpose() + f;
        assert!(rel(&res, &sol.x) < 1e-12);
        // The plain series, summed window by window.
        let (mut x, mut mk) = (Matrix6::zeros(), Matrix6::identity());
        for _ in 0..sol.memory_windows * 4 {
            x += mk * f * mk.transpose();
            mk = m * mk;
        }
        assert!(rel(&x, &sol.x) < 1e-12);
        // Memory: after that many windows the closed loop has forgotten.
        let mut mn = Matrix6::identity();
        for _ in 0..sol.memory_windows {
            mn = m * mn;
        }
        assert!(mn.abs().max() < 1e-12);
        // An unstable map has no solution.
        assert!(stein(&(a * 1.01), &f, 1e-12).is_none());
    }
}
