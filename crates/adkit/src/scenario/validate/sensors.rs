//! Sensor error models: the `[gyro]`, and tracker noise (in
//! `[fused_measurement]` and in each `[[trackers]]`), with datasheet units
//! converted to SI, 1σ.

use super::Check;
use crate::scenario::raw::{
    RawGyro, RawTracker, RawTrackerNoise, SigmaPair, DEFAULT_INITIAL_BIAS_DEG_PER_HR_3SIGMA,
    DEFAULT_TRACKER_NOISE,
};
use crate::scenario::ScenarioError;
use crate::sensors::{GyroModel, TrackerNoise};
use crate::units::*;

impl Check<'_> {
    /// Checks `[gyro]`. Every noise key goes through [`Check::sigma`] (one
    /// of its `_1sigma`/`_3sigma` forms) and, where a quantity has several
    /// unit forms, [`Check::sigma_one_of`].
    pub(super) fn gyro(&self, g: &RawGyro) -> Result<GyroModel, ScenarioError> {
        let gyro_period = self.range("gyro.sample_period_s", g.sample_period_s, 1e-3, 10.0, "s")?;
        let p = SigmaPair::of;
        let arw = match self.sigma_one_of(
            "gyro.",
            &[
                (
                    p("arw_deg_per_sqrt_s", g.arw_deg_per_sqrt_s_1sigma, g.arw_deg_per_sqrt_s_3sigma),
                    "deg/sqrt(s)",
                ),
                (
                    p("arw_deg_per_sqrt_hr", g.arw_deg_per_sqrt_hr_1sigma, g.arw_deg_per_sqrt_hr_3sigma),
                    "deg/sqrt(h)",
                ),
            ],
            true,
        )? {
            Some((0, v)) => deg_per_sqrt_s_to_rad_per_sqrt_s(v),
            Some((_, v)) => deg_per_sqrt_hr_to_rad_per_sqrt_s(v),
            None => unreachable!("required"),
        };
        let rrw_forms = [
            (
                p("rrw_deg_per_sqrt_s3", g.rrw_deg_per_sqrt_s3_1sigma, g.rrw_deg_per_sqrt_s3_3sigma),
                "deg/sqrt(s^3)",
            ),
            (
                p(
                    "rrw_deg_per_hr_per_sqrt_hr",
                    g.rrw_deg_per_hr_per_sqrt_hr_1sigma,
                    g.rrw_deg_per_hr_per_sqrt_hr_3sigma,
                ),
                "deg/h/sqrt(h)",
            ),
            (
                p(
                    "bias_stability_deg_per_hr",
                    g.bias_stability_deg_per_hr_1sigma,
                    g.bias_stability_deg_per_hr_3sigma,
                ),
                "deg/h",
            ),
        ];
        let rrw = match self.sigma_one_of("gyro.", &rrw_forms, true)? {
            Some((0, v)) => deg_per_sqrt_s3_to_rad_per_sqrt_s3(v),
            Some((1, v)) => deg_per_hr_per_sqrt_hr_to_rad_per_sqrt_s3(v),
            Some((_, v)) => {
                let sb = deg_per_hr_to_rad_per_s(v);
                let tau = self.required(
                    "gyro.bias_stability_tau_s",
                    g.bias_stability_tau_s,
                    "required with gyro.bias_stability_deg_per_hr_1sigma or _3sigma",
                )?;
                let tau = self.positive("gyro.bias_stability_tau_s", tau, "s")?;
                GyroModel::rrw_from_bias_stability(sb, tau)
            }
            None => unreachable!("required"),
        };
        if g.bias_stability_tau_s.is_some() && !rrw_forms[2].0.given() {
            return Err(self.invalid(
                "gyro.bias_stability_tau_s",
                g.bias_stability_tau_s.unwrap_or_default(),
                "only with gyro.bias_stability_deg_per_hr_1sigma or _3sigma",
            ));
        }
        // Bias instability: the Allan-deviation floor, a Gauss-Markov bias.
        let instability = p(
            "bias_instability_deg_per_hr",
            g.bias_instability_deg_per_hr_1sigma,
            g.bias_instability_deg_per_hr_3sigma,
        );
        let (gm_sigma, gm_tau) = match self.sigma("gyro.", instability, "deg/h")? {
            Some(floor) => {
                let tau = self.required(
                    "gyro.bias_instability_correlation_time_s",
                    g.bias_instability_correlation_time_s,
                    "required with gyro.bias_instability_deg_per_hr_1sigma or _3sigma",
                )?;
                let tau = self.positive("gyro.bias_instability_correlation_time_s", tau, "s")?;
                let sigma =
                    GyroModel::gauss_markov_sigma_from_allan_floor(deg_per_hr_to_rad_per_s(floor));
                if sigma > 0.0 {
                    (sigma, tau)
                } else {
                    (0.0, 0.0)
                }
            }
            None => {
                if let Some(t) = g.bias_instability_correlation_time_s {
                    return Err(self.invalid(
                        "gyro.bias_instability_correlation_time_s",
                        t,
                        "only with gyro.bias_instability_deg_per_hr_1sigma or _3sigma",
                    ));
                }
                (0.0, 0.0)
            }
        };
        Ok(GyroModel {
            arw_rad_per_sqrt_s: arw,
            rrw_rad_per_sqrt_s3: rrw,
            initial_bias_sigma_rad_per_s: deg_per_hr_to_rad_per_s(self.sigma_or(
                "gyro.",
                p(
                    "initial_bias_deg_per_hr",
                    g.initial_bias_deg_per_hr_1sigma,
                    g.initial_bias_deg_per_hr_3sigma,
                ),
                DEFAULT_INITIAL_BIAS_DEG_PER_HR_3SIGMA,
                "deg/h",
            )?),
            sample_period_s: gyro_period,
            scale_factor_sigma: self.sigma_or(
                "gyro.",
                p("scale_factor_ppm", g.scale_factor_ppm_1sigma, g.scale_factor_ppm_3sigma),
                0.0,
                "ppm",
            )? * 1e-6,
            misalignment_sigma_rad: arcsec_to_rad(self.sigma_or(
                "gyro.",
                p(
                    "misalignment_arcsec",
                    g.misalignment_arcsec_1sigma,
                    g.misalignment_arcsec_3sigma,
                ),
                0.0,
                "arcsec",
            )?),
            bias_gm_sigma_rad_per_s: gm_sigma,
            bias_gm_correlation_time_s: gm_tau,
            assumed_arw_rad_per_sqrt_s: None,
            assumed_rrw_rad_per_sqrt_s3: None,
        })
    }

    /// Each tracker's noise, with absent keys at their defaults.
    pub(super) fn trackers_noise(
        &self,
        raw: &[RawTracker],
    ) -> Result<Vec<TrackerNoise>, ScenarioError> {
        let c = self;
        let mut tracker_noise = Vec::new();
        for t in raw {
            let k = |f: &str| format!("trackers.{}.{f}", t.name);
            tracker_noise.push(c.tracker_noise(&k(""), &t.noise())?);
        }
        Ok(tracker_noise)
    }

    /// `prefix` ends with a dot (or is empty).
    pub(super) fn tracker_noise(
        &self,
        prefix: &str,
        n: &RawTrackerNoise,
    ) -> Result<TrackerNoise, ScenarioError> {
        let k = |f: &str| format!("{prefix}{f}");
        let p = SigmaPair::of;
        let d = DEFAULT_TRACKER_NOISE;
        let cross = self.sigma_or(
            prefix,
            p("nea_arcsec", n.nea_arcsec_1sigma, n.nea_arcsec_3sigma),
            d.nea_arcsec_3sigma,
            "arcsec",
        )?;
        let about = self
            .sigma(
                prefix,
                p(
                    "nea_about_boresight_arcsec",
                    n.nea_about_boresight_arcsec_1sigma,
                    n.nea_about_boresight_arcsec_3sigma,
                ),
                "arcsec",
            )?
            .unwrap_or(cross);
        if cross == 0.0 || about == 0.0 {
            let key = if n.nea_arcsec_1sigma.is_some() {
                "nea_arcsec_1sigma"
            } else {
                "nea_arcsec_3sigma"
            };
            return Err(self.invalid(
                k(key),
                cross.min(about),
                "a tracker needs some noise: must be greater than 0 arcsec",
            ));
        }
        let bias = self.sigma_or(
            prefix,
            p("bias_arcsec", n.bias_arcsec_1sigma, n.bias_arcsec_3sigma),
            d.bias_arcsec_3sigma,
            "arcsec",
        )?;
        Ok(TrackerNoise {
            sample_period_s: self.positive(&k("sample_period_s"), n.sample_period_s, "s")?,
            nea_cross_rad: arcsec_to_rad(cross),
            nea_about_boresight_rad: arcsec_to_rad(about),
            bias_rad: arcsec_to_rad(bias),
        })
    }
}
