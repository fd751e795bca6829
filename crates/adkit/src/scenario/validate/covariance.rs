//! `[filter]`, `[covariance]` and its cases: the covariance-analysis
//! settings, with the gyro and tracker noise from the sensor checks.

use super::Check;
use crate::covariance::{PartialWindowPolicy, SummaryMethod};
use crate::interval::Interval;
use crate::keepout::TrackerGeometry;
use crate::orbit::CircularOrbit;
use crate::scenario::raw::{
    CovarianceMethod, Measurement, OutageKind, PartialWindows, RawScenario, SigmaPair,
    DEFAULT_INITIAL_ATTITUDE_ARCSEC_3SIGMA,
};
use crate::scenario::{
    format_number, AttitudeCase, CovarianceCase, CovarianceSettings, MeasurementMode, OutageSpec,
    ScenarioError,
};
use crate::sensors::TrackerNoise;
use crate::units::*;

impl Check<'_> {
    /// Checks `[filter]`, `[covariance]` and the small-angle bounds of every
    /// sensor error.
    pub(super) fn covariance(
        &self,
        raw: &RawScenario,
        orbit: &CircularOrbit,
        attitude_cases: &[AttitudeCase],
        trackers: &[TrackerGeometry],
        tracker_noise: &[TrackerNoise],
    ) -> Result<CovarianceSettings, ScenarioError> {
        let mut gyro = self.gyro(&raw.gyro)?;
        let gyro_period = gyro.sample_period_s;
        let f = &raw.filter;
        // The filter's own tuning (absent: the truth's noises).
        gyro.assumed_arw_rad_per_sqrt_s = self
            .sigma(
                "filter.",
                SigmaPair::of(
                    "assumed_arw_deg_per_sqrt_hr",
                    f.assumed_arw_deg_per_sqrt_hr_1sigma,
                    f.assumed_arw_deg_per_sqrt_hr_3sigma,
                ),
                "deg/sqrt(h)",
            )?
            .map(deg_per_sqrt_hr_to_rad_per_sqrt_s);
        gyro.assumed_rrw_rad_per_sqrt_s3 = self
            .sigma(
                "filter.",
                SigmaPair::of(
                    "assumed_rrw_deg_per_hr_per_sqrt_hr",
                    f.assumed_rrw_deg_per_hr_per_sqrt_hr_1sigma,
                    f.assumed_rrw_deg_per_hr_per_sqrt_hr_3sigma,
                ),
                "deg/h/sqrt(h)",
            )?
            .map(deg_per_hr_per_sqrt_hr_to_rad_per_sqrt_s3);
        let update = self.positive("filter.update_interval_s", f.update_interval_s, "s")?;
        let measurement = match f.measurement {
            Measurement::Fused => MeasurementMode::Fused,
            Measurement::PerTracker => MeasurementMode::PerTracker,
        };
        let partial_windows = match f.partial_windows {
            PartialWindows::Skip => PartialWindowPolicy::Skip,
            PartialWindows::UseValidSamples => PartialWindowPolicy::UseValidSamples,
        };
        if measurement == MeasurementMode::Fused {
            // The trap: noise keys on a tracker that the fused filter never reads.
            for t in &raw.trackers {
                if !t.harmonics.is_empty() {
                    return Err(self.invalid(
                        format!("trackers.{}.harmonics", t.name),
                        format!("({} terms)", t.harmonics.len()),
                        "is not used with filter.measurement = \"fused\": set \
                         filter.measurement = \"per-tracker\" or remove the key",
                    ));
                }
                let given = t.given_noise_keys().into_iter();
                if let Some((key, v)) = given.chain(t.given_error_keys()).next() {
                    return Err(self.invalid(
                        format!("trackers.{}.{key}", t.name),
                        v,
                        "is not used with filter.measurement = \"fused\" (the filter uses \
                         [fused_measurement]): set filter.measurement = \"per-tracker\" or \
                         remove the key",
                    ));
                }
            }
        }
        let fused = self.tracker_noise("fused_measurement.", &raw.fused_measurement)?;
        let periods: Vec<(String, f64)> = match measurement {
            MeasurementMode::Fused => vec![(
                "fused_measurement.sample_period_s".into(),
                fused.sample_period_s,
            )],
            MeasurementMode::PerTracker => trackers
                .iter()
                .zip(tracker_noise)
                .map(|(t, n)| {
                    (
                        format!("trackers.{}.sample_period_s", t.name),
                        n.sample_period_s,
                    )
                })
                .collect(),
        };
        for (key, p) in &periods {
            self.multiple(key, *p, gyro_period, "gyro.sample_period_s")?;
            self.multiple("filter.update_interval_s", update, *p, key)?;
        }
        let initial_attitude = SigmaPair::of(
            "initial_attitude_arcsec",
            f.initial_attitude_arcsec_1sigma,
            f.initial_attitude_arcsec_3sigma,
        );
        for (key, v) in [
            (
                "filter.initial_attitude_arcsec_1sigma",
                initial_attitude.one,
            ),
            (
                "filter.initial_attitude_arcsec_3sigma",
                initial_attitude.three,
            ),
        ] {
            if let Some(v) = v {
                self.positive(key, v, "arcsec")?;
            }
        }
        let initial_attitude_sigma_rad = arcsec_to_rad(self.sigma_or(
            "filter.",
            initial_attitude,
            DEFAULT_INITIAL_ATTITUDE_ARCSEC_3SIGMA,
            "arcsec",
        )?);
        let max_rate_rad_per_s = deg_to_rad(self.range(
            "filter.max_rate_deg_per_s",
            f.max_rate_deg_per_s,
            1e-6,
            3600.0,
            "deg/s",
        )?);
        let innovation_gate_sigma = f.innovation_gate_sigma;
        if innovation_gate_sigma.is_nan() || innovation_gate_sigma < 3.0 {
            return Err(self.invalid(
                "filter.innovation_gate_sigma",
                innovation_gate_sigma,
                "allowed 3 or more sigma, or inf (no gate)",
            ));
        }

        let cv = &raw.covariance;
        let orbits = self.positive("covariance.orbits", cv.orbits, "orbits")?;
        let period = orbit.period_s();
        let duration_s = orbits * period;
        if duration_s < update {
            return Err(self.invalid(
                "covariance.orbits",
                orbits,
                format!("the run ({duration_s:.1} s) is shorter than one update ({update} s)"),
            ));
        }
        if orbits > 20_000.0 {
            return Err(self.invalid("covariance.orbits", orbits, "allowed up to 20000 orbits"));
        }
        let attitude = self.lookup_or_default(
            "covariance.attitude",
            cv.attitude.as_deref(),
            "nominal",
            attitude_cases.iter().map(|x| x.name.as_str()),
            "attitude case",
        )?;
        let names: Vec<&str> = cv.cases.iter().map(|c| c.name.as_str()).collect();
        self.names("covariance.cases", "entry", &names)?;
        let mut cases = Vec::new();
        for case in &cv.cases {
            let mut outages = Vec::new();
            let mut intervals_by_tracker: Vec<Vec<Interval>> = vec![Vec::new(); trackers.len()];
            for (oi, o) in case.outages.iter().enumerate() {
                let k = |f: &str| format!("covariance.cases.{}.outages[{oi}].{f}", case.name);
                let tr: Vec<usize> = match &o.trackers {
                    None => (0..trackers.len()).collect(),
                    Some(names) => names
                        .iter()
                        .map(|n| {
                            self.lookup(
                                &k("trackers"),
                                n,
                                trackers.iter().map(|t| t.name.as_str()),
                                "tracker",
                            )
                        })
                        .collect::<Result<_, _>>()?,
                };
                match o.kind {
                    OutageKind::PerOrbit => {
                        let per_orbit = "required with kind = \"per-orbit\"";
                        let count = self.required(&k("count"), o.count, per_orbit)?;
                        if count == 0 {
                            return Err(self.invalid(k("count"), 0, "must be at least 1"));
                        }
                        let dur = self.required(&k("duration_min"), o.duration_min, per_orbit)?;
                        let dur = self.positive(&k("duration_min"), dur, "min")? * S_PER_MIN;
                        let first = self.nonneg(
                            &k("first_start_min"),
                            o.first_start_min.unwrap_or(0.0),
                            "min",
                        )? * S_PER_MIN;
                        if f64::from(count) * dur >= period {
                            return Err(self.invalid(k("duration_min"), dur / S_PER_MIN, format!("{count} gap(s) of this length fill the whole orbit ({:.2} min)", period / S_PER_MIN)));
                        }
                        if first >= period {
                            return Err(self.invalid(
                                k("first_start_min"),
                                first / S_PER_MIN,
                                format!(
                                    "must be less than one orbit ({:.2} min)",
                                    period / S_PER_MIN
                                ),
                            ));
                        }
                        for j in 0..count {
                            let s0 = first + f64::from(j) * period / f64::from(count);
                            for &t in &tr {
                                intervals_by_tracker[t].push(Interval::new(s0, s0 + dur));
                                intervals_by_tracker[t]
                                    .push(Interval::new(s0 - period, s0 + dur - period));
                            }
                        }
                        outages.push(OutageSpec::PerOrbit {
                            trackers: tr,
                            count,
                            duration_s: dur,
                            first_start_s: first,
                        });
                    }
                    OutageKind::Interval => {
                        let interval = "required with kind = \"interval\"";
                        let s0 = self.required(&k("start_s"), o.start_s, interval)?;
                        let s0 = self.nonneg(&k("start_s"), s0, "s")?;
                        let e0 = self.required(&k("end_s"), o.end_s, interval)?;
                        let e0 = self.finite(&k("end_s"), e0)?;
                        if e0 <= s0 {
                            return Err(self.invalid(
                                k("end_s"),
                                e0,
                                format!("must be after start_s ({} s)", format_number(s0)),
                            ));
                        }
                        for &t in &tr {
                            intervals_by_tracker[t].push(Interval::new(s0, e0));
                        }
                        outages.push(OutageSpec::Interval {
                            trackers: tr,
                            interval: Interval::new(s0, e0),
                        });
                    }
                }
            }
            for (t, iv) in intervals_by_tracker.iter_mut().enumerate() {
                iv.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
                if let Some(w) = iv.windows(2).find(|w| w[1].start_s < w[0].end_s) {
                    return Err(self.invalid(
                        format!("covariance.cases.{}.outages", case.name),
                        format!(
                            "[{}, {}] s and [{}, {}] s",
                            format_number(w[0].start_s),
                            format_number(w[0].end_s),
                            format_number(w[1].start_s),
                            format_number(w[1].end_s)
                        ),
                        format!(
                            "outages of tracker {} overlap; give them as one outage",
                            trackers[t].name
                        ),
                    ));
                }
            }
            cases.push(CovarianceCase {
                name: case.name.clone(),
                outages,
            });
        }
        // Bounds past which the small-angle error model (and the numbers) stop
        // meaning anything; each is far beyond any real sensor.
        let limits: [(&str, f64, f64, &str); 9] = [
            (
                "gyro.bias_instability_deg_per_hr_3sigma",
                gyro.bias_gm_sigma_rad_per_s,
                deg_per_hr_to_rad_per_s(36_000.0) / 3.0,
                "at most 36000 deg/h",
            ),
            (
                "filter.assumed_arw_deg_per_sqrt_hr_3sigma",
                gyro.filter_arw(),
                deg_to_rad(1.0) / 3.0,
                "at most 60 deg/sqrt(h) (3-sigma)",
            ),
            (
                "filter.assumed_rrw_deg_per_hr_per_sqrt_hr_3sigma",
                gyro.filter_rrw(),
                deg_to_rad(0.1) / 3.0,
                "at most 21600 deg/h/sqrt(h)",
            ),
            (
                "gyro.arw_deg_per_sqrt_s_3sigma",
                gyro.arw_rad_per_sqrt_s,
                deg_to_rad(1.0) / 3.0,
                "at most 1 deg/sqrt(s) (3-sigma)",
            ),
            (
                "gyro.rrw_deg_per_sqrt_s3_3sigma",
                gyro.rrw_rad_per_sqrt_s3,
                deg_to_rad(0.1) / 3.0,
                "at most 0.1 deg/sqrt(s^3)",
            ),
            (
                "gyro.initial_bias_deg_per_hr_3sigma",
                gyro.initial_bias_sigma_rad_per_s,
                deg_per_hr_to_rad_per_s(36_000.0) / 3.0,
                "at most 36000 deg/h",
            ),
            (
                "gyro.scale_factor_ppm_3sigma",
                gyro.scale_factor_sigma,
                0.1 / 3.0,
                "at most 100000 ppm",
            ),
            (
                "gyro.misalignment_arcsec_3sigma",
                gyro.misalignment_sigma_rad,
                deg_to_rad(5.0) / 3.0,
                "at most 18000 arcsec (the error model is small-angle)",
            ),
            (
                "filter.initial_attitude_arcsec_3sigma",
                initial_attitude_sigma_rad,
                deg_to_rad(30.0) / 3.0,
                "at most 108000 arcsec (30 deg; the filter is small-angle)",
            ),
        ];
        for (key, v, max, why) in limits {
            if v > max {
                return Err(self.invalid(key, format!("{:.6e} (1-sigma, SI)", v), why));
            }
        }
        let noises: Vec<(String, &TrackerNoise)> =
            std::iter::once(("fused_measurement".to_string(), &fused))
                .chain(
                    trackers
                        .iter()
                        .map(|t| format!("trackers.{}", t.name))
                        .zip(tracker_noise.iter()),
                )
                .collect();
        for (key, n) in noises {
            if n.nea_cross_rad.max(n.nea_about_boresight_rad) > deg_to_rad(10.0) / 3.0
                || n.bias_rad > deg_to_rad(10.0) / 3.0
            {
                return Err(self.invalid(
                    format!("{key}.nea_arcsec_3sigma"),
                    "(noise or bias above 36000 arcsec)",
                    "at most 36000 arcsec (the error model is small-angle)",
                ));
            }
        }
        // (At least the peak window, the last orbit: the series' stepped
        // tail holds it.)
        let series_orbits = self.range(
            "covariance.series_orbits",
            cv.series_orbits,
            1.0,
            20_000.0,
            "orbits",
        )?;
        let method = match cv.method {
            CovarianceMethod::Auto => SummaryMethod::Auto,
            CovarianceMethod::Steady => SummaryMethod::Steady,
            CovarianceMethod::Transient => SummaryMethod::Transient,
        };
        Ok(CovarianceSettings {
            gyro,
            measurement,
            fused,
            update_interval_s: update,
            partial_windows,
            initial_attitude_sigma_rad,
            max_rate_rad_per_s,
            innovation_gate_sigma,
            duration_s,
            attitude,
            cases,
            method,
            series_orbits,
            // (Checked after the tracker errors: `Check::estimate`.)
            estimate: Default::default(),
        })
    }
}
