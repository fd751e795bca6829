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

/// The key path of the form of `p` that is given (the `_1sigma` one if both).
fn given_key(prefix: &str, p: &SigmaPair) -> String {
    let form = if p.one.is_some() { "1sigma" } else { "3sigma" };
    format!("{prefix}{}_{form}", p.stem)
}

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
                    p(
                        "arw_deg_per_sqrt_s",
                        g.arw_deg_per_sqrt_s_1sigma,
                        g.arw_deg_per_sqrt_s_3sigma,
                    ),
                    "deg/sqrt(s)",
                ),
                (
                    p(
                        "arw_deg_per_sqrt_hr",
                        g.arw_deg_per_sqrt_hr_1sigma,
                        g.arw_deg_per_sqrt_hr_3sigma,
                    ),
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
                p(
                    "rrw_deg_per_sqrt_s3",
                    g.rrw_deg_per_sqrt_s3_1sigma,
                    g.rrw_deg_per_sqrt_s3_3sigma,
                ),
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
                    &format!("required with {}", given_key("gyro.", &rrw_forms[2].0)),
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
                    &format!("required with {}", given_key("gyro.", &instability)),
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
            scale_factor_sigma: {
                let sf = p(
                    "scale_factor_ppm",
                    g.scale_factor_ppm_1sigma,
                    g.scale_factor_ppm_3sigma,
                );
                self.sigma("gyro.", sf, "ppm")?;
                // ppm to a ratio before the 3σ division, as always (the
                // same bits as before the 1σ forms existed).
                let ratio = |v: Option<f64>| v.map(|v| v * 1e-6);
                self.sigma_or(
                    "gyro.",
                    p(sf.stem, ratio(sf.one), ratio(sf.three)),
                    0.0,
                    "ppm",
                )?
            },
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
        let bias_rad = arcsec_to_rad(bias);
        Ok(TrackerNoise {
            sample_period_s: self.positive(&k("sample_period_s"), n.sample_period_s, "s")?,
            nea_cross_rad: arcsec_to_rad(cross),
            nea_about_boresight_rad: arcsec_to_rad(about),
            bias_rad,
            // (A head's own about-boresight bias key is applied in
            // `tracker_errors.rs`.)
            bias_about_boresight_rad: bias_rad,
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::{load_scenario, Scenario, ScenarioError, DEFAULT_SCENARIO_TOML};

    fn load(extra: &[String]) -> Result<Scenario, ScenarioError> {
        load_scenario("t.toml", DEFAULT_SCENARIO_TOML, extra).map(|l| l.scenario)
    }

    /// Every noise/bias key, as `(key stem, 3σ value)`, in the default's
    /// per-tracker form where needed.
    const KEYS: [(&str, f64); 21] = [
        ("gyro.arw_deg_per_sqrt_s", 6e-6),
        ("gyro.arw_deg_per_sqrt_hr", 4e-4),
        ("gyro.rrw_deg_per_sqrt_s3", 3e-8),
        ("gyro.rrw_deg_per_hr_per_sqrt_hr", 6e-3),
        ("gyro.initial_bias_deg_per_hr", 0.3),
        ("gyro.scale_factor_ppm", 30.0),
        ("gyro.misalignment_arcsec", 20.0),
        ("gyro.bias_instability_deg_per_hr", 0.009),
        ("filter.initial_attitude_arcsec", 45.0),
        ("filter.assumed_arw_deg_per_sqrt_hr", 5e-4),
        ("filter.assumed_rrw_deg_per_hr_per_sqrt_hr", 9e-3),
        ("fused_measurement.nea_arcsec", 12.0),
        ("fused_measurement.bias_arcsec", 6.0),
        ("fused_measurement.nea_about_boresight_arcsec", 30.0),
        ("trackers.ST1.nea_arcsec", 9.0),
        ("trackers.ST1.bias_about_boresight_arcsec", 25.0),
        ("trackers.ST1.misalignment_cross_arcsec", 12.0),
        ("trackers.ST1.misalignment_about_boresight_arcsec", 30.0),
        ("trackers.ST1.fov_error_cross_arcsec", 4.0),
        ("trackers.ST1.fov_error_about_boresight_arcsec", 9.0),
        ("trackers.ST1.bias_cross_arcsec", 7.0),
    ];

    /// The overrides that make `stem` valid on its own (an alternative unit
    /// form replaces the default's; a tracker key needs per-tracker mode).
    fn context(stem: &str) -> Vec<String> {
        let mut v = Vec::new();
        if stem.starts_with("gyro.arw_deg_per_sqrt_hr") {
            v.push("gyro.arw_deg_per_sqrt_s_3sigma=__remove".to_string());
        }
        if stem.starts_with("gyro.rrw_deg_per_hr") {
            v.push("gyro.rrw_deg_per_sqrt_s3_3sigma=__remove".to_string());
        }
        if stem.starts_with("gyro.bias_instability") {
            v.push("gyro.bias_instability_correlation_time_s=600".to_string());
        }
        if stem.starts_with("trackers.") {
            v.push("filter.measurement=per-tracker".to_string());
        }
        if stem.contains(".fov_error_") {
            v.push(format!(
                "{}.fov_error_correlation_time_s=120",
                &stem[..stem.rfind('.').unwrap()]
            ));
        }

        v
    }

    /// The default text with the `__remove` overrides applied as deletions.
    fn load_with(over: Vec<String>) -> Result<Scenario, ScenarioError> {
        load_text_with(DEFAULT_SCENARIO_TOML, over)
    }

    fn load_text_with(text: &str, over: Vec<String>) -> Result<Scenario, ScenarioError> {
        let mut text = text.to_string();
        let mut rest = Vec::new();
        for o in over {
            match o.strip_suffix("=__remove") {
                Some(key) => {
                    let name = key.rsplit('.').next().unwrap();
                    text = text
                        .lines()
                        .filter(|l| !l.starts_with(&format!("{name} =")))
                        .collect::<Vec<_>>()
                        .join("\n");
                }
                None => rest.push(o),
            }
        }
        load_scenario("t.toml", &text, &rest).map(|l| l.scenario)
    }

    #[test]
    fn one_and_three_sigma_forms_give_the_same_scenario() {
        for (stem, v3) in KEYS {
            let mut a = context(stem);
            a.push(format!("{stem}_3sigma={v3}"));
            let mut b = context(stem);
            b.push(format!("{stem}_1sigma={}", v3 / 3.0));
            let (sa, sb) = (load_with(a).unwrap(), load_with(b).unwrap());
            let g = |s: &Scenario| format!("{:?}", s);
            // The 1σ form is v/3 exactly in decimal only up to rounding: the
            // scenarios agree to 1e-15 relative in every number.
            let (ta, tb) = (g(&sa), g(&sb));
            assert!(numbers_close(&ta, &tb), "{stem}: 1σ and 3σ forms differ");
            // And the form changes something (the test can fail).
            assert_ne!(ta, g(&Scenario::paper_default()), "{stem}: no effect");
        }
    }

    /// Two Debug texts equal except for numbers within 1e-14 relative.
    fn numbers_close(a: &str, b: &str) -> bool {
        let split = |s: &str| {
            s.split(|c: char| !(c.is_ascii_digit() || ".-+eE".contains(c)))
                .map(str::to_string)
                .collect::<Vec<_>>()
        };
        let strip = |s: &str| s.replace(|c: char| c.is_ascii_digit() || ".-+eE".contains(c), "");
        if strip(a) != strip(b) {
            return false;
        }
        split(a).iter().zip(split(b).iter()).all(|(x, y)| {
            x == y
                || match (x.parse::<f64>(), y.parse::<f64>()) {
                    (Ok(p), Ok(q)) => (p - q).abs() <= 1e-14 * p.abs().max(q.abs()),
                    _ => false,
                }
        })
    }

    #[test]
    fn both_forms_or_neither_is_an_error_naming_both() {
        for (stem, v3) in KEYS {
            let (table, key) = stem.rsplit_once('.').unwrap();
            let mut text: String = DEFAULT_SCENARIO_TOML
                .lines()
                .filter(|l| !l.starts_with(&format!("{key}_3sigma =")))
                .collect::<Vec<_>>()
                .join("\n");
            let header = match table {
                "trackers.ST1" => "name = \"ST1\"".to_string(),
                t => format!("\n[{t}]"),
            };
            text = text.replacen(
                &header,
                &format!("{header}\n{key}_1sigma = {}\n{key}_3sigma = {v3}", v3 / 3.0),
                1,
            );
            let e = load_text_with(&text, context(stem))
                .err()
                .unwrap_or_else(|| panic!("{stem}: both forms accepted"))
                .to_string();
            assert!(
                e.contains(&format!("{stem}_1sigma")) && e.contains(&format!("{stem}_3sigma")),
                "{stem}: {e}"
            );
        }
        // Neither form of a required key.
        let e = load_with(vec!["gyro.arw_deg_per_sqrt_s_3sigma=__remove".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("gyro.arw_deg_per_sqrt_s_1sigma")
                && e.contains("gyro.arw_deg_per_sqrt_s_3sigma"),
            "{e}"
        );
    }

    #[test]
    fn bad_sigma_and_correlation_time_name_the_key() {
        for (set, key) in [
            (
                "gyro.arw_deg_per_sqrt_s_1sigma=-1",
                "gyro.arw_deg_per_sqrt_s_1sigma",
            ),
            (
                "gyro.bias_instability_deg_per_hr_1sigma=-0.01",
                "gyro.bias_instability_deg_per_hr_1sigma",
            ),
            (
                "gyro.bias_instability_deg_per_hr_1sigma=0.01",
                "gyro.bias_instability_correlation_time_s",
            ),
            (
                "gyro.bias_instability_correlation_time_s=100",
                "gyro.bias_instability_correlation_time_s",
            ),
        ] {
            let e = load(&[set.to_string()]).unwrap_err().to_string();
            assert!(e.contains(key), "{set}: {e}");
        }
        for tau in ["0", "-5"] {
            let e = load(&[
                "gyro.bias_instability_deg_per_hr_1sigma=0.01".into(),
                format!("gyro.bias_instability_correlation_time_s={tau}"),
            ])
            .unwrap_err()
            .to_string();
            assert!(
                e.contains("gyro.bias_instability_correlation_time_s"),
                "{e}"
            );
        }
        // A valid one: the Gauss-Markov σ is the floor over 0.61736.
        let s = load(&[
            "gyro.bias_instability_deg_per_hr_1sigma=0.01".into(),
            "gyro.bias_instability_correlation_time_s=100".into(),
        ])
        .unwrap();
        let g = s.covariance.gyro;
        let want =
            crate::units::deg_per_hr_to_rad_per_s(0.01) / crate::sensors::GM_ALLAN_PEAK_RATIO;
        assert!((g.bias_gm_sigma_rad_per_s / want - 1.0).abs() < 1e-15);
        assert_eq!(g.bias_gm_correlation_time_s, 100.0);
    }

    #[test]
    fn show_prints_the_given_form_and_loads_back() {
        let over = [
            "gyro.arw_deg_per_sqrt_s_1sigma=2e-6".to_string(),
            "filter.assumed_rrw_deg_per_hr_per_sqrt_hr_1sigma=0.002".to_string(),
        ];
        let l = load_scenario("t.toml", DEFAULT_SCENARIO_TOML, &over).unwrap();
        assert!(l.document.contains("arw_deg_per_sqrt_s_1sigma = 2e-6"));
        assert!(!l.document.contains("arw_deg_per_sqrt_s_3sigma ="));
        let back = load_scenario("back.toml", &l.document, &[]).unwrap();
        assert_eq!(back.scenario, l.scenario);
        assert_eq!(back.document, l.document);
    }
}
