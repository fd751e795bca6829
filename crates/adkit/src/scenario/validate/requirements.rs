//! `[requirements]`: knowledge requirements per axis.

use super::Check;
use crate::scenario::raw::RawRequirements;
use crate::scenario::{Requirements, ScenarioError};
use crate::units::{arcsec_to_rad, deg_per_hr_to_rad_per_s, deg_to_rad};

impl Check<'_> {
    /// Checks `[requirements]`.
    pub(super) fn requirements(
        &self,
        req: &RawRequirements,
        n_trackers: usize,
    ) -> Result<Requirements, ScenarioError> {
        let c = self;
        let per_axis = |key: &str,
                        v: Option<[f64; 3]>,
                        to_si: fn(f64) -> f64,
                        unit: &str|
         -> Result<Option<[f64; 3]>, ScenarioError> {
            v.map(|a| {
                let mut out = [0.0; 3];
                for (i, x) in a.iter().enumerate() {
                    out[i] = to_si(c.positive(&format!("{key}[{i}]"), *x, unit)?);
                }
                Ok(out)
            })
            .transpose()
        };
        Ok(Requirements {
            attitude_knowledge_rad_3sigma: per_axis(
                "requirements.attitude_knowledge_arcsec_3sigma",
                req.attitude_knowledge_arcsec_3sigma,
                arcsec_to_rad,
                "arcsec",
            )?,
            drift_rad_per_s_3sigma: per_axis(
                "requirements.drift_deg_per_hr_3sigma",
                req.drift_deg_per_hr_3sigma,
                deg_per_hr_to_rad_per_s,
                "deg/h",
            )?,
            trackers_available_min: match req.trackers_available_min {
                None => n_trackers,
                Some(k) if k >= 1 && (k as usize) <= n_trackers => k as usize,
                Some(k) => {
                    return Err(c.invalid(
                        "requirements.trackers_available_min",
                        k,
                        format!("allowed 1 to {n_trackers} (the number of [[trackers]])"),
                    ))
                }
            },
            trackers_available_min_given: req.trackers_available_min.is_some(),
            available_separation_min_rad: req
                .available_separation_min_deg
                .map(|d| {
                    c.range(
                        "requirements.available_separation_min_deg",
                        d,
                        0.0,
                        180.0,
                        "deg",
                    )
                    .map(deg_to_rad)
                })
                .transpose()?,
        })
    }
}
