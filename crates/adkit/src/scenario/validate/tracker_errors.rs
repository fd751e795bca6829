//! Each `[[trackers]]` head's errors beyond its white noise (issue 12): the
//! constant bias across and about the boresight apart, the head
//! misalignment and the field-of-view Gauss-Markov error, 1σ or 3σ in the
//! file (`_1sigma`/`_3sigma`, [`Check::sigma`]), 1σ SI in the checked
//! scenario. Used only with `filter.measurement =
//! "per-tracker"` (the fused trap in `covariance.rs` names a key given
//! with "fused").

use super::Check;
use crate::scenario::raw::{HarmonicAxis, RawHarmonic, RawTracker, SigmaPair};
use crate::scenario::ScenarioError;
use crate::sensors::{FovError, Harmonic, TrackerErrors, TrackerNoise, MAX_HARMONICS};
use crate::units::*;

/// The largest 3σ value of any of these keys, arcsec (the error model is
/// small-angle; the same bound as the tracker noise's).
const MAX_ARCSEC_3SIGMA: f64 = 36_000.0;

impl Check<'_> {
    /// A sigma pair in arcsec (either form, [`Check::sigma`]), at most
    /// [`MAX_ARCSEC_3SIGMA`] at 3σ (a third of it at 1σ); 1σ rad.
    fn arcsec_sigma(&self, prefix: &str, p: SigmaPair) -> Result<Option<f64>, ScenarioError> {
        let Some(sigma) = self.sigma(prefix, p, "arcsec")? else {
            return Ok(None);
        };
        let (suffix, given, max) = match (p.one, p.three) {
            (Some(v), _) => ("1sigma", v, MAX_ARCSEC_3SIGMA / SIGMA_PER_3SIGMA),
            (_, v) => ("3sigma", v.unwrap_or(0.0), MAX_ARCSEC_3SIGMA),
        };
        self.range(
            &format!("{prefix}{}_{suffix}", p.stem),
            given,
            0.0,
            max,
            "arcsec (small-angle model)",
        )?;
        Ok(Some(arcsec_to_rad(sigma)))
    }

    /// A cross/about pair: the about key defaults to the cross one; both
    /// absent give `None`.
    fn cross_about(
        &self,
        prefix: &str,
        cross: SigmaPair,
        about: SigmaPair,
    ) -> Result<Option<(f64, f64)>, ScenarioError> {
        let c = self.arcsec_sigma(prefix, cross)?;
        let a = self.arcsec_sigma(prefix, about)?;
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
        let p = SigmaPair::of;
        let bias_cross = p(
            "bias_cross_arcsec",
            t.bias_cross_arcsec_1sigma,
            t.bias_cross_arcsec_3sigma,
        );
        let bias_about = p(
            "bias_about_boresight_arcsec",
            t.bias_about_boresight_arcsec_1sigma,
            t.bias_about_boresight_arcsec_3sigma,
        );
        let given_key = |q: SigmaPair| {
            k(&format!(
                "{}_{}",
                q.stem,
                if q.one.is_some() { "1sigma" } else { "3sigma" }
            ))
        };
        let bias_all = p("bias_arcsec", t.bias_arcsec_1sigma, t.bias_arcsec_3sigma);
        if bias_all.given() && bias_cross.given() {
            return Err(self.invalid(
                given_key(bias_cross),
                bias_cross.one.or(bias_cross.three).unwrap_or(0.0),
                format!(
                    "give one of {} and {} ({} is the bias of every axis)",
                    given_key(bias_all),
                    given_key(bias_cross),
                    given_key(bias_all)
                ),
            ));
        }
        if let Some((c, a)) = self.cross_about(&prefix, bias_cross, bias_about)? {
            // An about key alone keeps the cross bias of bias_arcsec.
            if bias_cross.given() {
                noise.bias_rad = c;
            }
            noise.bias_about_boresight_rad = if bias_about.given() {
                a
            } else {
                noise.bias_rad
            };
        }
        let (mis_c, mis_a) = self
            .cross_about(
                &prefix,
                p(
                    "misalignment_cross_arcsec",
                    t.misalignment_cross_arcsec_1sigma,
                    t.misalignment_cross_arcsec_3sigma,
                ),
                p(
                    "misalignment_about_boresight_arcsec",
                    t.misalignment_about_boresight_arcsec_1sigma,
                    t.misalignment_about_boresight_arcsec_3sigma,
                ),
            )?
            .unwrap_or((0.0, 0.0));
        let fov_cross = p(
            "fov_error_cross_arcsec",
            t.fov_error_cross_arcsec_1sigma,
            t.fov_error_cross_arcsec_3sigma,
        );
        let fov_sigmas = self.cross_about(
            &prefix,
            fov_cross,
            p(
                "fov_error_about_boresight_arcsec",
                t.fov_error_about_boresight_arcsec_1sigma,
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
                        "is used only with {} (or its _1sigma form): give it or remove the correlation time",
                        given_key(fov_cross)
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
