//! Sensor error models: the `[gyro]`, and tracker noise (in
//! `[fused_measurement]` and in each `[[trackers]]`), with datasheet units
//! converted to SI, 1σ.

use super::Check;
use crate::scenario::raw::{RawGyro, RawTracker, RawTrackerNoise};
use crate::scenario::ScenarioError;
use crate::sensors::{GyroModel, TrackerNoise};
use crate::units::*;

impl Check<'_> {
    /// Checks `[gyro]`.
    pub(super) fn gyro(&self, g: &RawGyro) -> Result<GyroModel, ScenarioError> {
        let gyro_period = self.range("gyro.sample_period_s", g.sample_period_s, 1e-3, 10.0, "s")?;
        let arw = match (g.arw_deg_per_sqrt_s_3sigma, g.arw_deg_per_sqrt_hr_3sigma) {
            (Some(v), None) => deg_per_sqrt_s_to_rad_per_sqrt_s(
                self.nonneg("gyro.arw_deg_per_sqrt_s_3sigma", v, "deg/sqrt(s)")? / 3.0,
            ),
            (None, Some(v)) => deg_per_sqrt_hr_to_rad_per_sqrt_s(
                self.nonneg("gyro.arw_deg_per_sqrt_hr_3sigma", v, "deg/sqrt(h)")? / 3.0,
            ),
            (None, None) => {
                return Err(self.missing(
                    "gyro.arw_deg_per_sqrt_s_3sigma",
                    "give arw_deg_per_sqrt_s_3sigma or arw_deg_per_sqrt_hr_3sigma",
                ))
            }
            (Some(_), Some(_)) => {
                return Err(self.invalid(
                    "gyro.arw_deg_per_sqrt_hr_3sigma",
                    "(both given)",
                    "give one angle-random-walk key",
                ))
            }
        };
        let rrw = match (g.rrw_deg_per_sqrt_s3_3sigma, g.rrw_deg_per_hr_per_sqrt_hr_3sigma, g.bias_stability_deg_per_hr_3sigma) {
            (Some(v), None, None) => deg_per_sqrt_s3_to_rad_per_sqrt_s3(self.nonneg("gyro.rrw_deg_per_sqrt_s3_3sigma", v, "deg/sqrt(s^3)")? / 3.0),
            (None, Some(v), None) => deg_per_hr_per_sqrt_hr_to_rad_per_sqrt_s3(self.nonneg("gyro.rrw_deg_per_hr_per_sqrt_hr_3sigma", v, "deg/h/sqrt(h)")? / 3.0),
            (None, None, Some(v)) => {
                let sb = deg_per_hr_to_rad_per_s(self.nonneg("gyro.bias_stability_deg_per_hr_3sigma", v, "deg/h")? / 3.0);
                let tau = self.required("gyro.bias_stability_tau_s", g.bias_stability_tau_s, "required with gyro.bias_stability_deg_per_hr_3sigma")?;
                let tau = self.positive("gyro.bias_stability_tau_s", tau, "s")?;
                GyroModel::rrw_from_bias_stability(sb, tau)
            }
            (None, None, None) => return Err(self.missing("gyro.rrw_deg_per_sqrt_s3_3sigma", "give rrw_deg_per_sqrt_s3_3sigma, rrw_deg_per_hr_per_sqrt_hr_3sigma or bias_stability_deg_per_hr_3sigma")),
            _ => return Err(self.invalid("gyro.rrw_deg_per_sqrt_s3_3sigma", "(more than one given)", "give one rate-random-walk key")),
        };
        Ok(GyroModel {
            arw_rad_per_sqrt_s: arw,
            rrw_rad_per_sqrt_s3: rrw,
            initial_bias_sigma_rad_per_s: deg_per_hr_to_rad_per_s(
                self.nonneg(
                    "gyro.initial_bias_deg_per_hr_3sigma",
                    g.initial_bias_deg_per_hr_3sigma,
                    "deg/h",
                )? / 3.0,
            ),
            sample_period_s: gyro_period,
            scale_factor_sigma: self.nonneg(
                "gyro.scale_factor_ppm_3sigma",
                g.scale_factor_ppm_3sigma,
                "ppm",
            )? * 1e-6
                / 3.0,
            misalignment_sigma_rad: arcsec_to_rad(
                self.nonneg(
                    "gyro.misalignment_arcsec_3sigma",
                    g.misalignment_arcsec_3sigma,
                    "arcsec",
                )? / 3.0,
            ),
            // The Gauss-Markov bias keys come with the scenario-keys work;
            // until then there is none.
            bias_gm_sigma_rad_per_s: 0.0,
            bias_gm_correlation_time_s: 0.0,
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
        let cross = self.nonneg(&k("nea_arcsec_3sigma"), n.nea_arcsec_3sigma, "arcsec")?;
        let about = match n.nea_about_boresight_arcsec_3sigma {
            Some(a) => self.nonneg(&k("nea_about_boresight_arcsec_3sigma"), a, "arcsec")?,
            None => cross,
        };
        if cross == 0.0 || about == 0.0 {
            return Err(self.invalid(
                k("nea_arcsec_3sigma"),
                cross.min(about),
                "a tracker needs some noise: must be greater than 0 arcsec",
            ));
        }
        Ok(TrackerNoise {
            sample_period_s: self.positive(&k("sample_period_s"), n.sample_period_s, "s")?,
            nea_cross_rad: arcsec_to_rad(cross / 3.0),
            nea_about_boresight_rad: arcsec_to_rad(about / 3.0),
            bias_rad: arcsec_to_rad(
                self.nonneg(&k("bias_arcsec_3sigma"), n.bias_arcsec_3sigma, "arcsec")? / 3.0,
            ),
        })
    }
}
