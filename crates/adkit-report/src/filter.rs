//! `adkit filter` output: the estimate at every update epoch as CSV, and a
//! one-line summary of the last one and of the samples the innovation gate
//! rejected. With carried calibration states (`[filter.estimate]`) each
//! state adds two columns after the fixed ones, `STATE_UNIT` (the
//! estimate) and `STATE_3sigma_UNIT`, in ppm (scale factors) or arcsec
//! (misalignments, tracker-axis biases), as the covariance summary's
//! `CASE.STATE.filter_3sigma_{ppm|arcsec}`.

use adkit::covariance::estimate::{CarriedState, StateUnit};
use adkit::units::{rad_per_s_to_deg_per_hr, rad_to_arcsec, ratio_to_ppm};

use crate::OutputFile;

/// Header of `estimate.csv` without carried states (its first columns
/// with them).
pub const ESTIMATE_HEADER: &str = "time_s,qw,qx,qy,qz,\
bias_x_deg_per_hr,bias_y_deg_per_hr,bias_z_deg_per_hr,\
attitude_roll_3sigma_arcsec,attitude_pitch_3sigma_arcsec,attitude_yaw_3sigma_arcsec,\
bias_x_3sigma_deg_per_hr,bias_y_3sigma_deg_per_hr,bias_z_3sigma_deg_per_hr,\
channels_used,rejected_samples";

/// The file name written into `--out DIR`.
pub const ESTIMATE_FILE: &str = "estimate.csv";

pub use adkit::study::filter::{EstimateRow, Rejected};

/// E.g. `2 tracker samples rejected by the 8-sigma innovation gate
/// (tracker file lines 57, 90)`.
pub fn rejected_text(r: &Rejected) -> String {
    let n = r.total;
    let mut s = format!(
        "{n} tracker sample{} rejected by the {}-sigma innovation gate",
        if n == 1 { "" } else { "s" },
        r.gate_sigma
    );
    if !r.first_lines.is_empty() {
        let lines: Vec<String> = r.first_lines.iter().map(|l| l.to_string()).collect();
        let more = if (r.first_lines.len() as u64) < n {
            ", ..."
        } else {
            ""
        };
        s.push_str(&format!(
            " (tracker file line{} {}{more})",
            if n == 1 { "" } else { "s" },
            lines.join(", ")
        ));
    }
    let m = r.reinitialisations;
    if m > 0 {
        let lines: Vec<String> = r.reinit_lines.iter().map(|l| l.to_string()).collect();
        s.push_str(&format!(
            "; filter re-initialised from the tracker {m} time{} after {} update windows \
             with all samples rejected (tracker file line{} {}{})",
            if m == 1 { "" } else { "s" },
            adkit::filter::REINIT_AFTER_WINDOWS,
            if m == 1 { "" } else { "s" },
            lines.join(", "),
            if (r.reinit_lines.len() as u64) < m {
                ", ..."
            } else {
                ""
            }
        ));
    }
    s
}

/// A carried state's unit at the output edge, and the conversion to it.
pub fn carried_unit(s: &CarriedState) -> (&'static str, fn(f64) -> f64) {
    match s.unit {
        StateUnit::Ratio => ("ppm", ratio_to_ppm),
        StateUnit::Radian => ("arcsec", rad_to_arcsec),
    }
}

/// The header of `estimate.csv`: [`ESTIMATE_HEADER`], then per carried
/// state `STATE_UNIT,STATE_3sigma_UNIT` (names CSV-escaped: a tracker
/// name is part of its states' names).
pub fn estimate_header(states: &[CarriedState]) -> String {
    let mut h = ESTIMATE_HEADER.to_string();
    for st in states {
        let (unit, _) = carried_unit(st);
        for col in [
            format!("{}_{unit}", st.name),
            format!("{}_3sigma_{unit}", st.name),
        ] {
            h.push(',');
            h.push_str(&crate::escape::csv_field(&col));
        }
    }
    h
}

/// The `channels_used` cell: names joined by `+`, or `none`.
pub fn channels_cell(r: &EstimateRow) -> String {
    if r.channels_used.is_empty() {
        "none".into()
    } else {
        r.channels_used.join("+")
    }
}

/// `estimate.csv`: the header and one row per update epoch. Quaternions
/// carry 12 decimals; angles are in arcsec and rates in deg/h, 3σ; the
/// carried `states` (those of [`EstimateRow::carried`], in order; empty
/// for the six-state filter) in ppm or arcsec with 6 decimals.
pub fn estimate_csv(rows: &[EstimateRow], states: &[CarriedState]) -> String {
    let mut s = String::with_capacity(64 + rows.len() * (200 + 40 * states.len()));
    s.push_str(&estimate_header(states));
    s.push('\n');
    let units: Vec<fn(f64) -> f64> = states.iter().map(|st| carried_unit(st).1).collect();
    for r in rows {
        let q = r.q_eci_from_body;
        s.push_str(&format!(
            "{:.6},{:.12},{:.12},{:.12},{:.12}",
            r.t_s, q[0], q[1], q[2], q[3]
        ));
        for b in r.bias_rad_per_s {
            s.push_str(&format!(",{:.6}", rad_per_s_to_deg_per_hr(b)));
        }
        for a in r.attitude_sigma_rad {
            s.push_str(&format!(",{:.4}", rad_to_arcsec(3.0 * a)));
        }
        for b in r.bias_sigma_rad_per_s {
            s.push_str(&format!(",{:.6}", rad_per_s_to_deg_per_hr(3.0 * b)));
        }
        s.push(',');
        s.push_str(&crate::escape::csv_field(&channels_cell(r)));
        s.push_str(&format!(",{}", r.rejected_samples));
        for (c, f) in r.carried.iter().zip(&units) {
            s.push_str(&format!(",{:.6},{:.6}", f(c.estimate), f(3.0 * c.sigma)));
        }
        s.push('\n');
    }
    s
}

/// The files of `adkit filter --out DIR`.
pub fn estimate_files(rows: &[EstimateRow], states: &[CarriedState]) -> Vec<OutputFile> {
    vec![OutputFile::text(ESTIMATE_FILE, estimate_csv(rows, states))]
}

/// One line: how many epochs and updates, the last estimate with its 3σ,
/// the carried states (their count; the values are in the CSV) and the
/// rejected tracker samples.
pub fn estimate_summary(
    rows: &[EstimateRow],
    rejected: &Rejected,
    states: &[CarriedState],
) -> String {
    let Some(last) = rows.last() else {
        return "adkit filter: no update epochs\n".into();
    };
    let updated = rows.iter().filter(|r| !r.channels_used.is_empty()).count();
    let q = last.q_eci_from_body;
    let b = last.bias_rad_per_s.map(rad_per_s_to_deg_per_hr);
    let sb = last
        .bias_sigma_rad_per_s
        .map(|v| rad_per_s_to_deg_per_hr(3.0 * v));
    let sa = last.attitude_sigma_rad.map(|v| rad_to_arcsec(3.0 * v));
    format!(
        "{} update epochs ({} with tracker data); at t = {:.3} s: \
         q_eci_from_body = [{:.9}, {:.9}, {:.9}, {:.9}], \
         bias = [{:.4}, {:.4}, {:.4}] deg/h (3-sigma [{:.4}, {:.4}, {:.4}]), \
         attitude 3-sigma [{:.2}, {:.2}, {:.2}] arcsec (roll, pitch, yaw); {}{}\n",
        rows.len(),
        updated,
        last.t_s,
        q[0],
        q[1],
        q[2],
        q[3],
        b[0],
        b[1],
        b[2],
        sb[0],
        sb[1],
        sb[2],
        sa[0],
        sa[1],
        sa[2],
        carried_text(states),
        rejected_text(rejected),
    )
}

/// E.g. `12 calibration states in the extended filter (9 estimated, 3
/// considered; estimate.csv columns STATE_ppm|arcsec and
/// STATE_3sigma_…); ` (empty without).
fn carried_text(states: &[CarriedState]) -> String {
    if states.is_empty() {
        return String::new();
    }
    let est = states
        .iter()
        .filter(|s| s.choice == adkit::covariance::StateChoice::Estimate)
        .count();
    format!(
        "{} calibration state{} in the extended filter ({est} estimated, {} considered; \
         estimate.csv columns STATE_ppm|arcsec and STATE_3sigma_ppm|arcsec); ",
        states.len(),
        if states.len() == 1 { "" } else { "s" },
        states.len() - est
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_has_header_and_units() {
        let r = EstimateRow {
            t_s: 10.5,
            q_eci_from_body: [1.0, 0.0, 0.0, 0.0],
            bias_rad_per_s: [adkit::units::deg_per_hr_to_rad_per_s(2.0), 0.0, 0.0],
            attitude_sigma_rad: [adkit::units::arcsec_to_rad(1.0); 3],
            bias_sigma_rad_per_s: [adkit::units::deg_per_hr_to_rad_per_s(0.01); 3],
            channels_used: vec!["ST1".into(), "ST2".into()],
            rejected_samples: 2,
            carried: vec![],
        };
        let none = EstimateRow {
            channels_used: vec![],
            ..r.clone()
        };
        let c = estimate_csv(&[r.clone(), none], &[]);
        let lines: Vec<&str> = c.lines().collect();
        assert_eq!(lines[0], ESTIMATE_HEADER);
        assert_eq!(lines[0].split(',').count(), 16);
        assert_eq!(
            lines[1],
            "10.500000,1.000000000000,0.000000000000,0.000000000000,0.000000000000,\
             2.000000,0.000000,0.000000,3.0000,3.0000,3.0000,0.030000,0.030000,0.030000,ST1+ST2,2"
        );
        assert!(lines[2].ends_with(",none,2"));
        let mut rej = Rejected {
            total: 12,
            first_lines: (1..=10).collect(),
            gate_sigma: 8.0,
            reinitialisations: 0,
            reinit_lines: vec![],
        };
        assert_eq!(
            rejected_text(&rej),
            "12 tracker samples rejected by the 8-sigma innovation gate \
             (tracker file lines 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, ...)"
        );
        rej.reinitialisations = 1;
        rej.reinit_lines = vec![340];
        assert_eq!(
            rejected_text(&rej),
            "12 tracker samples rejected by the 8-sigma innovation gate \
             (tracker file lines 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, ...); \
             filter re-initialised from the tracker 1 time after 3 update windows \
             with all samples rejected (tracker file line 340)"
        );
        rej.reinitialisations = 0;
        rej.reinit_lines.clear();
        rej.total = 0;
        rej.first_lines.clear();
        assert_eq!(
            rejected_text(&rej),
            "0 tracker samples rejected by the 8-sigma innovation gate"
        );
        // Carried states: two columns each, in ppm or arcsec, 3σ; a hostile
        // tracker name stays one inert header cell.
        let states = [
            CarriedState {
                name: "gyro_scale_factor_x".into(),
                choice: adkit::covariance::StateChoice::Estimate,
                unit: StateUnit::Ratio,
                prior_variance: 1e-8,
            },
            CarriedState {
                name: "tracker_bias_=A,\"B_z".into(),
                choice: adkit::covariance::StateChoice::Consider,
                unit: StateUnit::Radian,
                prior_variance: 1e-10,
            },
        ];
        let with = EstimateRow {
            carried: vec![
                adkit::study::filter::CarriedEstimate {
                    estimate: 2.5e-5,
                    sigma: 1e-6,
                },
                adkit::study::filter::CarriedEstimate {
                    estimate: 0.0,
                    sigma: adkit::units::arcsec_to_rad(2.0),
                },
            ],
            ..r
        };
        let c = estimate_csv(&[with], &states);
        let lines: Vec<&str> = c.lines().collect();
        assert_eq!(
            lines[0],
            format!(
                "{ESTIMATE_HEADER},gyro_scale_factor_x_ppm,gyro_scale_factor_x_3sigma_ppm,\
                 \"tracker_bias_=A,\"\"B_z_arcsec\",\"tracker_bias_=A,\"\"B_z_3sigma_arcsec\""
            )
        );
        assert!(
            lines[1].ends_with(",ST1+ST2,2,25.000000,3.000000,0.000000,6.000000"),
            "{}",
            lines[1]
        );
    }
}
