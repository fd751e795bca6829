//! Each `[[trackers]]` head's errors beyond its white noise (issue 12): the
//! constant bias across and about the boresight apart, the head
//! misalignment and the field-of-view Gauss-Markov error, 3σ in the file,
//! 1σ SI in the checked scenario. Used only with `filter.measurement =
//! "per-tracker"` (the fused trap in `covariance.rs` names a key given
//! with "fused").

use super::Check;
use crate::scenario::raw::{HarmonicAxis, RawHarmonic, RawTracker};
use crate::scenario::ScenarioError;
use crate::sensors::{FovError, Harmonic, TrackerErrors, TrackerNoise, MAX_HARMONICS};
use crate::units::*;

/// The largest 3σ value of any of these keys, arcsec (the error model is
/// small-angle; the same bound as the tracker noise's).
const MAX_ARCSEC_3SIGMA: f64 = 36_000.0;

impl Check<'_> {
    /// A 3σ arcsec key: finite, 0 or more, at most [`MAX_ARCSEC_3SIGMA`];
    /// returned as 1σ rad.
    fn arcsec_3sigma(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        self.nonneg(key, v, "arcsec")?;
        let v = self.range(key, v, 0.0, MAX_ARCSEC_3SIGMA, "arcsec (small-angle model)")?;
        Ok(arcsec_to_rad(v / 3.0))
    }

    /// A cross/about pair: the about key defaults to the cross one; both
    /// absent give `None`.
    fn cross_about(
        &self,
        prefix: &str,
        (cross_key, cross): (&str, Option<f64>),
        (about_key, about): (&str, Option<f64>),
    ) -> Result<Option<(f64, f64)>, ScenarioError> {
        let k = |f: &str| format!("{prefix}{f}");
        let c = cross
            .map(|v| self.arcsec_3sigma(&k(cross_key), v))
            .transpose()?;
        let a = about
            .map(|v| self.arcsec_3sigma(&k(about_key), v))
            .transpose()?;
        Ok(match (c, a) {
            (None, None) => None,
            (Some(c), None) => Some((c, c)),
            (c, Some(a)) => Some((c.unwrap_or(0.0), a)),
        })
    }

    /// Each tracker's errors, parallel to `raw`; the anisotropic bias keys
    /// are written into `noise` (the bias lives with the noise).
    /// `orbit_rate_rad_per_s` is the orbit's mean motion (the harmonics'
    /// fundamental).
    pub(super) fn trackers_errors(
        &self,
        raw: &[RawTracker],
        noise: &mut [TrackerNoise],
        orbit_rate_rad_per_s: f64,
    ) -> Result<Vec<TrackerErrors>, ScenarioError> {
        raw.iter()
            .zip(noise.iter_mut())
            .map(|(t, n)| self.tracker_errors(t, n, orbit_rate_rad_per_s))
            .collect()
    }

    /// A head's harmonic terms, summed per multiple (terms at one frequency
    /// on one axis add).
    fn harmonics(
        &self,
        prefix: &str,
        raw: &[RawHarmonic],
        orbit_rate_rad_per_s: f64,
    ) -> Result<[Option<Harmonic>; MAX_HARMONICS], ScenarioError> {
        // (Their count is bounded in `resources.rs`.)
        let key = format!("{prefix}harmonics");
        let mut out: [Option<Harmonic>; MAX_HARMONICS] = [None; MAX_HARMONICS];
        for (i, h) in raw.iter().enumerate() {
            let k = |f: &str| format!("{key}[{i}].{f}");
            self.finite(&k("multiple"), h.multiple)?;
            let slot = match h.multiple {
                1.0 => 0,
                2.0 => 1,
                m => {
                    return Err(self.invalid(
                        k("multiple"),
                        m,
                        "allowed 1 or 2 (times the orbit frequency; a harmonic needs a \
                         positive frequency)",
                    ))
                }
            };
            let amp = arcsec_to_rad(self.range(
                &k("amplitude_arcsec"),
                self.nonneg(&k("amplitude_arcsec"), h.amplitude_arcsec, "arcsec")?,
                0.0,
                MAX_ARCSEC_3SIGMA,
                "arcsec (small-angle model)",
            )?);
            let phase = deg_to_rad(self.finite(&k("phase_deg"), h.phase_deg)?);
            let axes = match h.axis {
                HarmonicAxis::Cross => [1.0, 1.0, 0.0],
                HarmonicAxis::About | HarmonicAxis::Z => [0.0, 0.0, 1.0],
                HarmonicAxis::X => [1.0, 0.0, 0.0],
                HarmonicAxis::Y => [0.0, 1.0, 0.0],
            };
            let omega = h.multiple * orbit_rate_rad_per_s;
            let term = Harmonic::from_amplitude_phase(omega, axes.map(|a| a * amp), [phase; 3]);
            let sum = out[slot].get_or_insert(Harmonic {
                omega_rad_per_s: omega,
                cos_rad: [0.0; 3],
                sin_rad: [0.0; 3],
            });
            for j in 0..3 {
                sum.cos_rad[j] += term.cos_rad[j];
                sum.sin_rad[j] += term.sin_rad[j];
            }
        }
        Ok(out)
    }

    fn tracker_errors(
        &self,
        t: &RawTracker,
        noise: &mut TrackerNoise,
        orbit_rate_rad_per_s: f64,
    ) -> Result<TrackerErrors, ScenarioError> {
        let prefix = format!("trackers.{}.", t.name);
        let k = |f: &str| format!("{prefix}{f}");
        let bias_key = if t.bias_arcsec_1sigma.is_some() {
            "bias_arcsec_1sigma"
        } else {
            "bias_arcsec_3sigma"
        };
        if let (Some(_), Some(v)) = (
            t.bias_arcsec_3sigma.or(t.bias_arcsec_1sigma),
            t.bias_cross_arcsec_3sigma,
        ) {
            return Err(self.invalid(
                k("bias_cross_arcsec_3sigma"),
                v,
                format!(
                    "give one of {} and {} ({bias_key} is the bias of every axis)",
                    k(bias_key),
                    k("bias_cross_arcsec_3sigma")
                ),
            ));
        }
        let cross_given = t.bias_cross_arcsec_3sigma;
        if let Some((c, a)) = self.cross_about(
            &prefix,
            ("bias_cross_arcsec_3sigma", cross_given),
            (
                "bias_about_boresight_arcsec_3sigma",
                t.bias_about_boresight_arcsec_3sigma,
            ),
        )? {
            // An about key alone keeps the cross bias of bias_arcsec_3sigma.
            if cross_given.is_some() {
                noise.bias_rad = c;
            }
            noise.bias_about_boresight_rad = if t.bias_about_boresight_arcsec_3sigma.is_some() {
                a
            } else {
                noise.bias_rad
            };
        }
        let (mis_c, mis_a) = self
            .cross_about(
                &prefix,
                (
                    "misalignment_cross_arcsec_3sigma",
                    t.misalignment_cross_arcsec_3sigma,
                ),
                (
                    "misalignment_about_boresight_arcsec_3sigma",
                    t.misalignment_about_boresight_arcsec_3sigma,
                ),
            )?
            .unwrap_or((0.0, 0.0));
        let fov_sigmas = self.cross_about(
            &prefix,
            (
                "fov_error_cross_arcsec_3sigma",
                t.fov_error_cross_arcsec_3sigma,
            ),
            (
                "fov_error_about_boresight_arcsec_3sigma",
                t.fov_error_about_boresight_arcsec_3sigma,
            ),
        )?;
        let fov = match (fov_sigmas, t.fov_error_correlation_time_s) {
            (None, None) => None,
            (None, Some(tau)) => {
                return Err(self.invalid(
                    k("fov_error_correlation_time_s"),
                    tau,
                    format!(
                        "is used only with {}: give it or remove the correlation time",
                        k("fov_error_cross_arcsec_3sigma")
                    ),
                ))
            }
            (Some(_), None) => {
                return Err(self.missing(
                    k("fov_error_correlation_time_s"),
                    "required with a field-of-view error (a correlation time > 0 s)",
                ))
            }
            (Some((c, a)), Some(tau)) => Some(FovError {
                sigma_cross_rad: c,
                sigma_about_boresight_rad: a,
                correlation_time_s: self.positive(&k("fov_error_correlation_time_s"), tau, "s")?,
            }),
        };
        Ok(TrackerErrors {
            misalignment_cross_rad: mis_c,
            misalignment_about_boresight_rad: mis_a,
            fov,
            harmonics: self.harmonics(&prefix, &t.harmonics, orbit_rate_rad_per_s)?,
        })
    }
}
