//! The truth's window map for the fast solvers, built with the structure
//! of the model instead of dense products: the same map as
//! [`super::super::build_window`] (to rounding).
//!
//! The augmented state is `[x, c, s]`: the six filter states, the constant
//! truth-only states and the residual sums. The constants neither move nor
//! carry noise, so every noise covariance lives on `[x, s]`; a propagation
//! changes only the rows of `x` (`x ← Φ x + Φ_xc c`) and a sample of
//! channel `a` only its residual rows (`s_a ← s_a + φ + C_a β_a`). The
//! transition and process noise are computed once per distinct step
//! length.

use nalgebra::{DMatrix, Matrix6};

use super::super::{discrete, Channel, LinearModel, WindowMap};

/// The window map of `model` (the truth's) for sample times `samples`
/// (per channel, absolute) in the window `(t_start, t_start + window]`.
pub(in crate::covariance) fn build_window_structured(
    model: &LinearModel,
    channels: &[Channel],
    samples: &[Vec<f64>],
    t_start: f64,
    window: f64,
) -> WindowMap {
    // The fast solvers run only at a constant rate (`summary::fast`); any
    // other rate takes the general builder.
    let Some(omega) = model.rate.constant() else {
        return super::super::build_window(model, channels, samples, t_start, window);
    };
    // (A constant rate has no piece edges: the events are the samples and
    // the window end.)
    let (active, events) = super::super::window_events(model, samples, t_start, window);
    let nx = model.nx;
    let m = 3 * active.len();
    let n = nx + m;

    // b: n×nx, starts as [I; 0].
    let mut b = DMatrix::<f64>::zeros(n, nx);
    for i in 0..nx {
        b[(i, i)] = 1.0;
    }
    // Noise covariances on [x (6), s (m)]: ARW, RRW (x and s), tracker
    // noise (s only).
    let k = 6 + m;
    let mut q: [DMatrix<f64>; 3] = std::array::from_fn(|_| DMatrix::zeros(k, k));
    // The residual rows of each active channel in `b` and in `q`, and each
    // active channel's bias columns and measurement noise (body frame).
    let chan: Vec<(usize, Option<usize>, nalgebra::Matrix3<f64>)> = active
        .iter()
        .map(|&(c, _)| {
            let ch = &channels[c];
            let r = ch.dcm_body_from_sensor
                * ch.noise.noise_covariance_tracker()
                * ch.dcm_body_from_sensor.transpose();
            (c, model.bias_cols[c], r)
        })
        .collect();
    let coupling = model.gyro_cols.map(|g| (g, LinearModel::coupling(&omega)));
    // Next sample of each active channel.
    let mut next = vec![0usize; active.len()];
    let mut t = t_start;
    let mut cached: Option<(f64, Matrix6<f64>, [Matrix6<f64>; 2])> = None;
    let mut top = DMatrix::<f64>::zeros(6, nx);
    for &te in &events {
        let dt = te - t;
        if dt > 1e-12 {
            let (phi, qd) = match cached {
                Some((d, phi, qd)) if (d - dt).abs() <= 1e-12 * dt => (phi, qd),
                _ => {
                    let phi = discrete::transition(&omega, dt);
                    let qd = [
                        discrete::process_noise(&omega, dt, model.arw, 0.0),
                        discrete::process_noise(&omega, dt, 0.0, model.rrw),
                    ];
                    cached = Some((dt, phi, qd));
                    (phi, qd)
                }
            };
            // x rows of b: Φ₆ b_x + Φ_xc (on the gyro columns, whose c rows
            // are the identity).
            for j in 0..nx {
                for i in 0..6 {
                    let mut v = 0.0;
                    for l in 0..6 {
                        v += phi[(i, l)] * b[(l, j)];
                    }
                    top[(i, j)] = v;
                }
            }
            if let Some((g, d)) = &coupling {
                let phi12 = phi.fixed_view::<3, 3>(0, 3);
                for j in 0..9 {
                    for i in 0..3 {
                        let mut v = 0.0;
                        for l in 0..3 {
                            v += phi12[(i, l)] * d[(l, j)];
                        }
                        top[(i, g + j)] += v;
                    }
                }
            }
            b.rows_mut(0, 6).copy_from(&top);
            for (src, qsrc) in q.iter_mut().take(2).zip(&qd) {
                let qxx = Matrix6::from_fn(|i, j| src[(i, j)]);
                let new_xx = phi * qxx * phi.transpose() + qsrc;
                for j in 0..6 {
                    for i in 0..6 {
                        src[(i, j)] = new_xx[(i, j)];
                    }
                }
                for j in 6..k {
                    let col = phi * nalgebra::Vector6::from_fn(|i, _| src[(i, j)]);
                    for i in 0..6 {
                        src[(i, j)] = col[i];
                        src[(j, i)] = col[i];
                    }
                }
            }
            t = te;
        }
        for (ai, (c, bias, r)) in chan.iter().enumerate() {
            let s = &samples[*c];
            if next[ai] < s.len() && (s[next[ai]] - te).abs() < 1e-9 {
                next[ai] += 1;
                let row = nx + 3 * ai;
                // s_a += φ + C β_a.
                for j in 0..nx {
                    for i in 0..3 {
                        let mut v = b[(row + i, j)] + b[(i, j)];
                        if let Some(bc) = bias {
                            let dcm = &channels[*c].dcm_body_from_sensor;
                            for l in 0..3 {
                                v += dcm[(i, l)] * b[(bc + l, j)];
                            }
                        }
                        b[(row + i, j)] = v;
                    }
                }
                let qrow = 6 + 3 * ai;
                for qk in q.iter_mut() {
                    for j in 0..k {
                        for i in 0..3 {
                            qk[(qrow + i, j)] += qk[(i, j)];
                        }
                    }
                    for j in 0..3 {
                        for i in 0..k {
                            qk[(i, qrow + j)] += qk[(i, j)];
                        }
                    }
                }
                for j in 0..3 {
                    for i in 0..3 {
                        q[2][(qrow + i, qrow + j)] += r[(i, j)];
                    }
                }
            }
        }
    }
    // Back to the layout [x, c, s] of the dense builder.
    let place = |i: usize| if i < 6 { i } else { nx + i - 6 };
    let q: [DMatrix<f64>; 3] = q.map(|qs| {
        let mut full = DMatrix::zeros(n, n);
        for j in 0..k {
            for i in 0..k {
                full[(place(i), place(j))] = qs[(i, j)];
            }
        }
        full
    });
    let q_total = &q[0] + &q[1] + &q[2];
    WindowMap {
        active,
        bt: b.transpose(),
        b,
        q,
        q_fov: None,
        q_gm: None,
        q_total,
    }
}
