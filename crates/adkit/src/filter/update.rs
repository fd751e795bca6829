//! The window update: `K = P_xs P_ss⁻¹`, `δx = K s`,
//! `P ← [I −K] Y [I −K]ᵀ`, on fixed-size matrices.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::MAX_FILTER_CHANNELS as S;

/// The window's augmented covariance and residual sums, per channel.
/// `N` is the number of error states.
pub(crate) struct WindowBlocks<'a, const N: usize> {
    pub pxx: &'a SMatrix<f64, N, N>,
    pub pxs: &'a [SMatrix<f64, N, 3>; S],
    pub pss: &'a [[Matrix3<f64>; S]; S],
    pub s: &'a [Vector3<f64>; S],
    pub active: &'a [bool; S],
    /// Channels whose third row is empty (a direction's two rows): it gets
    /// a unit diagonal, so it is decoupled and its gain column is zero.
    pub pad: &'a [bool; S],
    /// States whose gain rows are set to zero (Schmidt consider states).
    pub zero_rows: &'a [bool; N],
}

/// The gain step over `n_channels` configured channels (of which the active
/// ones are used). Returns the a-posteriori covariance (symmetrised) and the
/// correction, or `None` when `P_ss` of the active channels is not positive
/// definite.
pub(crate) fn gain_update<const N: usize>(
    w: &WindowBlocks<'_, N>,
    n_channels: usize,
) -> Option<(SMatrix<f64, N, N>, SVector<f64, N>)> {
    match n_channels {
        1 => gain_update_m::<N, 3>(w),
        2 => gain_update_m::<N, 6>(w),
        3 => gain_update_m::<N, 9>(w),
        4 => gain_update_m::<N, 12>(w),
        5 => gain_update_m::<N, 15>(w),
        6 => gain_update_m::<N, 18>(w),
        7 => gain_update_m::<N, 21>(w),
        _ => gain_update_m::<N, 24>(w),
    }
}

/// `M = 3 × configured channels`. Inactive channels get an identity block in
/// `P_ss`, no coupling and a zero `P_xs` block, so their gain is exactly zero
/// and the result equals the update over the active channels alone; so does
/// a padded third row.
fn gain_update_m<const N: usize, const M: usize>(
    w: &WindowBlocks<'_, N>,
) -> Option<(SMatrix<f64, N, N>, SVector<f64, N>)> {
    let n = M / 3;
    let mut xs = SMatrix::<f64, N, M>::zeros();
    let mut ss = SMatrix::<f64, M, M>::zeros();
    let mut sv = SVector::<f64, M>::zeros();
    for a in 0..n {
        if w.active[a] {
            xs.fixed_view_mut::<N, 3>(0, 3 * a).copy_from(&w.pxs[a]);
            sv.fixed_rows_mut::<3>(3 * a).copy_from(&w.s[a]);
            for b in 0..n {
                if w.active[b] {
                    ss.fixed_view_mut::<3, 3>(3 * a, 3 * b)
                        .copy_from(&w.pss[a][b]);
                }
            }
            if w.pad[a] {
                ss[(3 * a + 2, 3 * a + 2)] = 1.0;
            }
        } else {
            ss.fixed_view_mut::<3, 3>(3 * a, 3 * a).fill_with_identity();
        }
    }
    let chol = ss.cholesky()?;
    // K = P_xs P_ss⁻¹ = (P_ss⁻¹ P_sx)ᵀ (P_ss symmetric).
    let mut k: SMatrix<f64, N, M> = chol.solve(&xs.transpose()).transpose();
    for (i, _) in w.zero_rows.iter().enumerate().filter(|(_, z)| **z) {
        k.row_mut(i).fill(0.0);
    }
    let dx = k * sv;
    // [I −K] Y [I −K]ᵀ = P_xx − K P_sx − P_xs Kᵀ + K P_ss Kᵀ (Joseph-equivalent:
    // valid for any K, so rounding in K, or the zeroed rows of considered
    // states, do not break the covariance). A padded row's unit diagonal
    // has a zero gain column, so it adds nothing.
    let kx = k * xs.transpose();
    let mut p = w.pxx - kx - kx.transpose() + (k * ss) * k.transpose();
    p = 0.5 * (p + p.transpose());
    Some((p, dx))
}
