//! `adkit filter` output: the estimate at every update epoch as CSV, and a
//! one-line summary of the last one and of the samples the innovation gate
//! rejected.

use adkit::units::{rad_per_s_to_deg_per_hr, rad_to_arcsec};

use crate::OutputFile;

/// Header of `estimate.csv`.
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

/// The `channels_used` cell: names joined by `+`, or `none`.
pub fn channels_cell(r: &EstimateRow) -> String {
    if r.channels_used.is_empty() {
        "none".into()
    } else {
        r.channels_used.join("+")
    }
}

/// `estimate.csv`: the header and one row per update epoch. Quaternions
/// carry 12 decimals; angles are in arcsec and rates in deg/h, 3σ.
pub fn estimate_csv(rows: &[EstimateRow]) -> String {
    let mut s = String::with_capacity(64 + rows.len() * 200);
    s.push_str(ESTIMATE_HEADER);
    s.push('\n');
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
        s.push_str(&format!(",{}\n", r.rejected_samples));
    }
    s
}

/// The files of `adkit filter --out DIR`.
pub fn estimate_files(rows: &[EstimateRow]) -> Vec<OutputFile> {
    vec![OutputFile::text(ESTIMATE_FILE, estimate_csv(rows))]
}

/// One line: how many epochs and updates, the last estimate with its 3σ,
/// and the rejected tracker samples.
pub fn estimate_summary(rows: &[EstimateRow], rejected: &Rejected) -> String {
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
         attitude 3-sigma [{:.2}, {:.2}, {:.2}] arcsec (roll, pitch, yaw); {}\n",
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
        rejected_text(rejected),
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
        };
        let none = EstimateRow {
            channels_used: vec![],
            ..r.clone()
        };
        let c = estimate_csv(&[r, none]);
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
    }
}
