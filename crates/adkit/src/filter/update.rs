//! The window update: `K = P_xs P_ss⁻¹`, `δx = K s`,
//! `P ← [I −K] Y [I −K]ᵀ`, on fixed-size matrices.

use nalgebra::{Matrix3, Matrix6, Matrix6x3, SMatrix, SVector, Vector3, Vector6};

use super::MAX_CHANNELS;

/// The window's augmented covariance and residual sums, per channel.
pub(crate) struct WindowBlocks<'a> {
    pub pxx: &'a Matrix6<f64>,
    pub pxs: &'a [Matrix6x3<f64>; MAX_CHANNELS],
    pub pss: &'a [[Matrix3<f64>; MAX_CHANNELS]; MAX_CHANNELS],
    pub s: &'a [Vector3<f64>; MAX_CHANNELS],
    pub active: &'a [bool; MAX_CHANNELS],
}

/// The gain step over `n_channels` configured channels (of which the active
/// ones are used). Returns the a-posteriori covariance (symmetrised) and the
/// correction, or `None` when `P_ss` of the active channels is not positive
/// definite.
pub(crate) fn gain_update(
    w: &WindowBlocks<'_>,
    n_channels: usize,
) -> Option<(Matrix6<f64>, Vector6<f64>)> {
    match n_channels {
        1 => gain_update_m::<3>(w),
        2 => gain_update_m::<6>(w),
        3 => gain_update_m::<9>(w),
        _ => gain_update_m::<12>(w),
    }
}

/// `M = 3 × configured channels`. Inactive channels get an identity block in
/// `P_ss`, no coupling and a zero `P_xs` block, so their gain is exactly zero
/// and the result equals the update over the active channels alone.
fn gain_update_m<const M: usize>(w: &WindowBlocks<'_>) -> Option<(Matrix6<f64>, Vector6<f64>)> {
    let n = M / 3;
    let mut xs = SMatrix::<f64, 6, M>::zeros();
    let mut ss = SMatrix::<f64, M, M>::zeros();
    let mut sv = SVector::<f64, M>::zeros();
    for a in 0..n {
        if w.active[a] {
            xs.fixed_view_mut::<6, 3>(0, 3 * a).copy_from(&w.pxs[a]);
            sv.fixed_rows_mut::<3>(3 * a).copy_from(&w.s[a]);
            for b in 0..n {
                if w.active[b] {
                    ss.fixed_view_mut::<3, 3>(3 * a, 3 * b)
                        .copy_from(&w.pss[a][b]);
                }
            }
        } else {
            ss.fixed_view_mut::<3, 3>(3 * a, 3 * a).fill_with_identity();
        }
    }
    let chol = ss.cholesky()?;
    // K = P_xs P_ss⁻¹ = (P_ss⁻¹ P_sx)ᵀ (P_ss symmetric).
    let k: SMatrix<f64, 6, M> = chol.solve(&xs.transpose()).transpose();
    let dx = k * sv;
    // [I −K] Y [I −K]ᵀ = P_xx − K P_sx − P_xs Kᵀ + K P_ss Kᵀ (Joseph-equivalent:
    // valid for any K, so rounding in K does not break the covariance).
    let kx = k * xs.transpose();
    let mut p = w.pxx - kx - kx.transpose() + (k * ss) * k.transpose();
    p = 0.5 * (p + p.transpose());
    Some((p, dx))
}
