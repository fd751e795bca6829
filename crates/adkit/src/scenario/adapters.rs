//! Engine setups built from a checked scenario.

use nalgebra::Matrix3;

use crate::covariance::{Channel, CovarianceSetup};
use crate::interval::Interval;

use super::{MeasurementMode, OutageSpec, Scenario};

impl Scenario {
    /// Outage intervals of each tracker over the run for covariance case `case`.
    pub fn tracker_outages(&self, case: usize) -> Vec<Vec<Interval>> {
        let cs = &self.covariance;
        let period = self.orbit.period_s();
        let mut out = vec![Vec::new(); self.trackers.len()];
        for spec in &cs.cases[case].outages {
            match spec {
                OutageSpec::PerOrbit {
                    trackers,
                    count,
                    duration_s,
                    first_start_s,
                } => {
                    let n_orbits = (cs.duration_s / period).ceil() as usize + 1;
                    for k in 0..n_orbits {
                        for j in 0..*count {
                            let t0 = k as f64 * period
                                + first_start_s
                                + j as f64 * period / f64::from(*count);
                            if t0 < cs.duration_s {
                                for &t in trackers {
                                    out[t].push(Interval::new(
                                        t0,
                                        (t0 + duration_s).min(cs.duration_s),
                                    ));
                                }
                            }
                        }
                    }
                }
                OutageSpec::Interval { trackers, interval } => {
                    for &t in trackers {
                        out[t].push(*interval);
                    }
                }
            }
        }
        out.into_iter().map(crate::interval::union).collect()
    }

    /// The covariance engine's setup for case `case`.
    pub fn covariance_setup(&self, case: usize) -> CovarianceSetup {
        let cs = &self.covariance;
        let outages = self.tracker_outages(case);
        let channels = match cs.measurement {
            MeasurementMode::Fused => {
                // The assembly is blind only when every tracker is.
                let all = crate::interval::intersect_all(&outages);
                vec![Channel {
                    name: "fused".into(),
                    dcm_body_from_sensor: Matrix3::identity(),
                    noise: cs.fused,
                    outages: all,
                }]
            }
            MeasurementMode::PerTracker => self
                .trackers
                .iter()
                .zip(&self.tracker_noise)
                .zip(outages)
                .map(|((t, n), o)| Channel {
                    name: t.name.clone(),
                    dcm_body_from_sensor: *t.q_body_from_tracker.to_rotation_matrix().matrix(),
                    noise: *n,
                    outages: o,
                })
                .collect(),
        };
        let profile =
            crate::attitude::LvlhHold::new(self.orbit, self.attitude_cases[cs.attitude].offsets);
        let truth_has_tracker_bias = channels.iter().any(|c| c.noise.bias_rad > 0.0);
        CovarianceSetup {
            gyro: cs.gyro,
            channels,
            update_interval_s: cs.update_interval_s,
            partial_windows: cs.partial_windows,
            initial_attitude_sigma_rad: cs.initial_attitude_sigma_rad,
            duration_s: cs.duration_s,
            body_rate_body: crate::attitude::AttitudeProfile::body_rate_body(&profile, 0.0),
            peak_window_s: self.orbit.period_s(),
            truth_has_tracker_bias,
            compute_budget: true,
            max_stored_epochs: crate::covariance::MAX_STORED_EPOCHS,
        }
    }
}
