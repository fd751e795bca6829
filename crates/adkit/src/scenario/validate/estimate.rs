//! `[filter.estimate]`: each carried source must exist in the truth model.

use super::Check;
use crate::covariance::StateChoice;
use crate::keepout::TrackerGeometry;
use crate::scenario::model::EstimateSettings;
use crate::scenario::raw::{EstimateChoice, RawEstimate, RawTracker};
use crate::scenario::{CovarianceSettings, MeasurementMode, ScenarioError};
use crate::sensors::{TrackerErrors, TrackerNoise};

fn state_choice(c: EstimateChoice) -> StateChoice {
    match c {
        EstimateChoice::Ignore => StateChoice::Ignore,
        EstimateChoice::Consider => StateChoice::Consider,
        EstimateChoice::Estimate => StateChoice::Estimate,
    }
}

impl Check<'_> {
    /// Checks `[filter.estimate]` against the truth model: estimating or
    /// considering a source that the truth lacks is an error naming the key
    /// and the source.
    pub(super) fn estimate(
        &self,
        raw: &RawEstimate,
        raw_trackers: &[RawTracker],
        cov: &CovarianceSettings,
        trackers: &[TrackerGeometry],
        tracker_noise: &[TrackerNoise],
        tracker_errors: &[TrackerErrors],
    ) -> Result<EstimateSettings, ScenarioError> {
        let out = EstimateSettings {
            gyro_scale_factor: state_choice(raw.gyro_scale_factor),
            gyro_misalignment: state_choice(raw.gyro_misalignment),
            tracker_bias: state_choice(raw.tracker_bias),
            tracker_bias_per_head: if raw_trackers.iter().any(|t| t.estimate_bias.is_some()) {
                raw_trackers
                    .iter()
                    .map(|t| t.estimate_bias.map(state_choice))
                    .collect()
            } else {
                Vec::new()
            },
        };
        if cov.measurement == MeasurementMode::Fused {
            if let Some(t) = raw_trackers.iter().find(|t| t.estimate_bias.is_some()) {
                let choice = t.estimate_bias.map(state_choice).unwrap_or_default();
                return Err(self.invalid(
                    format!("trackers.{}.estimate_bias", t.name),
                    choice.as_str(),
                    "a per-head choice needs filter.measurement = \"per-tracker\" (the fused \
                     measurement is one channel: use filter.estimate.tracker_bias)",
                ));
            }
        }
        let lacks = |key: &str, choice: StateChoice, source: &str, how: &str| {
            self.invalid(
                format!("filter.estimate.{key}"),
                choice.as_str(),
                format!(
                    "estimating or considering a source that the truth model lacks: \
                     {source} ({how}); give the truth that error or use \"ignore\""
                ),
            )
        };
        if out.gyro_scale_factor != StateChoice::Ignore && cov.gyro.scale_factor_sigma <= 0.0 {
            return Err(lacks(
                "gyro_scale_factor",
                out.gyro_scale_factor,
                "the gyro has no scale-factor error",
                "gyro.scale_factor_ppm_3sigma is 0",
            ));
        }
        if out.gyro_misalignment != StateChoice::Ignore && cov.gyro.misalignment_sigma_rad <= 0.0 {
            return Err(lacks(
                "gyro_misalignment",
                out.gyro_misalignment,
                "the gyro has no misalignment",
                "gyro.misalignment_arcsec_3sigma is 0",
            ));
        }
        if out.any_tracker_carried() {
            match cov.measurement {
                MeasurementMode::Fused => {
                    if !cov.fused.has_bias() {
                        return Err(lacks(
                            "tracker_bias",
                            out.tracker_bias,
                            "the fused measurement has no bias",
                            "fused_measurement.bias_arcsec_3sigma is 0",
                        ));
                    }
                }
                MeasurementMode::PerTracker => {
                    for (i, ((t, n), e)) in trackers
                        .iter()
                        .zip(tracker_noise)
                        .zip(tracker_errors)
                        .enumerate()
                    {
                        let choice = out.tracker(i);
                        if choice.carried() && !n.has_bias() && !e.has_misalignment() {
                            let own = out.tracker_bias_per_head.get(i).copied().flatten();
                            let source =
                                format!("tracker {} has neither a bias nor a misalignment", t.name);
                            if own.is_some() {
                                return Err(self.invalid(
                                    format!("trackers.{}.estimate_bias", t.name),
                                    choice.as_str(),
                                    format!(
                                        "estimating or considering a source that the truth model \
                                         lacks: {source} (its bias and misalignment keys are 0); \
                                         give the truth that error or use \"ignore\""
                                    ),
                                ));
                            }
                            return Err(lacks(
                                "tracker_bias",
                                choice,
                                &format!(
                                    "tracker {} has neither a bias nor a misalignment",
                                    t.name
                                ),
                                "its bias and misalignment keys are 0",
                            ));
                        }
                    }
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use crate::covariance::StateChoice;
    use crate::scenario::{load_scenario, Scenario, ScenarioError, DEFAULT_SCENARIO_TOML};

    fn load(extra: &[&str]) -> Result<Scenario, ScenarioError> {
        let sets: Vec<String> = extra.iter().map(|s| s.to_string()).collect();
        load_scenario("t.toml", DEFAULT_SCENARIO_TOML, &sets).map(|l| l.scenario)
    }

    #[test]
    fn the_default_ignores_every_source_and_shows_no_table() {
        let l = load_scenario("t.toml", DEFAULT_SCENARIO_TOML, &[]).unwrap();
        assert_eq!(l.scenario.covariance.estimate, Default::default());
        assert!(!l.document.contains("[filter.estimate]"));
        assert!(crate::study::covariance::setup(&l.scenario, 0)
            .estimate
            .all_ignored());
    }

    #[test]
    fn estimating_a_source_the_truth_lacks_names_the_key_and_the_source() {
        for (set, key, source) in [
            (
                "filter.estimate.gyro_scale_factor=\"estimate\"",
                "filter.estimate.gyro_scale_factor",
                "scale-factor",
            ),
            (
                "filter.estimate.gyro_misalignment=\"consider\"",
                "filter.estimate.gyro_misalignment",
                "misalignment",
            ),
            (
                "filter.estimate.tracker_bias=\"estimate\"",
                "filter.estimate.tracker_bias",
                "fused measurement has no bias",
            ),
        ] {
            let extra = [set, "fused_measurement.bias_arcsec_3sigma=0"];
            let e = load(&extra).unwrap_err().to_string();
            assert!(e.contains(key) && e.contains(source), "{e}");
            assert!(e.contains("truth model lacks"), "{e}");
        }
        // Per tracker: the head without bias or misalignment is named.
        let e = load(&[
            "filter.measurement=\"per-tracker\"",
            "trackers.ST2.bias_arcsec_3sigma=0",
            "filter.estimate.tracker_bias=\"consider\"",
        ])
        .unwrap_err()
        .to_string();
        assert!(e.contains("tracker ST2"), "{e}");
        // An unknown choice.
        let e = load(&["filter.estimate.gyro_scale_factor=\"guess\""])
            .unwrap_err()
            .to_string();
        assert!(e.contains("filter.estimate.gyro_scale_factor"), "{e}");
        assert!(e.contains("estimate") && e.contains("consider"), "{e}");
        // An unknown key.
        let e = load(&["filter.estimate.gyro_bias=\"estimate\""])
            .unwrap_err()
            .to_string();
        assert!(e.contains("gyro_bias"), "{e}");
    }

    #[test]
    fn show_prints_the_choices_and_loads_back() {
        let sets: Vec<String> = [
            "gyro.scale_factor_ppm_3sigma=300",
            "gyro.misalignment_arcsec_3sigma=60",
            "filter.estimate.gyro_scale_factor=\"estimate\"",
            "filter.estimate.gyro_misalignment=\"consider\"",
        ]
        .map(String::from)
        .into();
        let l = load_scenario("t.toml", DEFAULT_SCENARIO_TOML, &sets).unwrap();
        let e = l.scenario.covariance.estimate.clone();
        assert_eq!(e.gyro_scale_factor, StateChoice::Estimate);
        assert_eq!(e.gyro_misalignment, StateChoice::Consider);
        assert_eq!(e.tracker_bias, StateChoice::Ignore);
        assert!(l.document.contains("gyro_scale_factor = \"estimate\""));
        let back = load_scenario("back.toml", &l.document, &[]).unwrap();
        assert_eq!(back.scenario, l.scenario);
        assert_eq!(back.document, l.document);
        let setup = crate::study::covariance::setup(&l.scenario, 0);
        assert_eq!(setup.estimate.gyro_scale_factor, StateChoice::Estimate);
        assert!(setup.estimate.tracker_bias.is_empty());
        // The Monte Carlo flies the extended filter with these states.
        let stats = crate::study::montecarlo::run(&l.scenario, 2, 1, (0, 1), None).unwrap();
        assert_eq!(stats.calibration_states.len(), 9);
        assert!(stats.failures.is_empty());
        // The measurement replay flies the extended filter with them; its
        // sample-by-sample six-state configuration is refused.
        let replay = crate::study::filter::FilterReplay::new(&l.scenario).unwrap();
        assert!(replay.extended_config().is_some());
        assert_eq!(replay.carried_states().len(), 9);
        assert!(matches!(
            replay.six_state_config(),
            Err(crate::study::filter::ReplayError::CarriedStates)
        ));
    }
}
