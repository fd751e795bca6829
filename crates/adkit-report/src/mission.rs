//! Dated keep-out timelines and the mission study (real outages feeding the
//! covariance analysis).

use adkit::constants::S_PER_DAY;
use adkit::covariance::CaseResult;
use adkit::keepout::timeline::{OutageStats, Timeline};
use adkit::mission::MissionStudy;
use adkit::scenario::Scenario;
use adkit::units::S_PER_MIN;
use serde_json::{json, Value};

use crate::covariance::att_drift_3sigma;
use crate::table::Table;
use crate::OutputFile;

fn epoch_at(sc: &Scenario, t_s: f64) -> String {
    sc.mission.as_ref().map_or_else(String::new, |m| {
        (m.start + hifitime::Duration::from_seconds(t_s))
            .round(hifitime::Duration::from_seconds(1.0))
            .to_gregorian_str(hifitime::TimeScale::UTC)
    })
}

/// Outage statistics per tracker and body, and for all trackers at once.
pub fn timeline_table(sc: &Scenario, tl: &Timeline) -> Table {
    let period = sc.orbit.period_s();
    let mut t = Table::new(
        "Keep-out outages over the mission",
        &[
            "tracker",
            "body",
            "outages",
            "per orbit",
            "longest [s]",
            "longest starts (UTC)",
            "availability",
        ],
    );
    let mut row = |who: &str, body: &str, iv: &[adkit::keepout::Interval]| {
        let s = OutageStats::of(iv, tl.duration_s, period);
        t.row(vec![
            who.into(),
            body.into(),
            s.count.to_string(),
            format!("{:.3}", s.per_orbit),
            format!("{:.1}", s.longest_s),
            if s.count > 0 {
                epoch_at(sc, s.longest_start_s)
            } else {
                "-".into()
            },
            format!("{:.5}", s.availability),
        ]);
    };
    for tr in &tl.trackers {
        for (b, iv) in &tr.by_body {
            row(&tr.tracker, b.as_str(), iv);
        }
        row(&tr.tracker, "any", &tr.blind);
    }
    for (b, iv) in &tl.all_blind_by_body {
        row("all at once", b.as_str(), iv);
    }
    row("all at once", "any", &tl.all_blind);
    // The k-of-n requirement: outages are the intervals with fewer than k.
    let a = &tl.availability;
    row(
        &format!("fewer than {} of {}", a.rule.k, a.n),
        "any",
        &a.short,
    );
    t
}

/// Text of `adkit keepout --start .. --end ..`.
pub fn timeline_text(sc: &Scenario, tl: &Timeline) -> String {
    let m = sc.mission.as_ref();
    let orbit = match m.map(|m| &m.orbit) {
        Some(adkit::scenario::MissionOrbit::Tle(t)) => {
            format!("orbit: the TLE of NORAD {} through SGP4", t.norad_id())
        }
        _ => crate::orbit_line(sc),
    };
    format!(
        "Keep-out timeline: {} + {:.2} days, event search in rate-bounded steps of at most {} s (edges to 1 ms), attitude {}\n{orbit}\n\n{}",
        m.map_or(String::new(), |m| m.start.to_gregorian_str(hifitime::TimeScale::UTC)),
        tl.duration_s / S_PER_DAY,
        tl.step_s,
        m.map_or("", |m| sc.attitude_cases[m.attitude].name.as_str()),
        timeline_table(sc, tl).to_text()
    )
}

/// JSON of a timeline: every interval per tracker and body, and all-blind ones.
pub fn timeline_json(sc: &Scenario, tl: &Timeline) -> Value {
    let iv = |v: &[adkit::keepout::Interval]| -> Vec<Value> {
        v.iter().map(|i| json!({"start_s": i.start_s, "end_s": i.end_s, "duration_s": i.duration_s(), "start_utc": epoch_at(sc, i.start_s)})).collect()
    };
    let period = sc.orbit.period_s();
    let stats = |v: &[adkit::keepout::Interval]| {
        let s = OutageStats::of(v, tl.duration_s, period);
        json!({"count": s.count, "per_orbit": s.per_orbit, "longest_s": s.longest_s, "availability": s.availability})
    };
    let dark: Vec<Value> = tl
        .trackers
        .iter()
        .zip(&sc.trackers)
        .filter(|(_, g)| g.has_dark_limb_keepout())
        .map(|(t, _)| json!({"tracker": t.tracker, "intervals": iv(&t.limb_dark)}))
        .collect();
    let mut out = json!({
        "start": sc.mission.as_ref().map(|m| m.start.to_gregorian_str(hifitime::TimeScale::UTC)),
        "duration_s": tl.duration_s,
        "step_s": tl.step_s,
        "trackers": tl.trackers.iter().map(|t| json!({
            "tracker": t.tracker,
            "bodies": t.by_body.iter().map(|(b, v)| json!({"body": b.as_str(), "stats": stats(v), "intervals": iv(v)})).collect::<Vec<_>>(),
            "blind": {"stats": stats(&t.blind), "intervals": iv(&t.blind)},
        })).collect::<Vec<_>>(),
        "all_blind": {"stats": stats(&tl.all_blind), "intervals": iv(&tl.all_blind)},
        "all_blind_by_body": tl.all_blind_by_body.iter().map(|(b, v)| json!({"body": b.as_str(), "stats": stats(v), "intervals": iv(v)})).collect::<Vec<_>>(),
        "availability": crate::keepout::k_of_n_json(&tl.availability),
    });
    // Only trackers with a distinct dark-limb keep-out: their dark-limb outages.
    if !dark.is_empty() {
        out["dark_limb"] = json!(dark);
    }
    out
}

fn three(v: [f64; 3], d: usize) -> String {
    v.iter()
        .map(|x| format!("{x:.d$}"))
        .collect::<Vec<_>>()
        .join(" / ")
}

/// The mission study beside the scenario's assumed outage case.
pub fn mission_text(sc: &Scenario, st: &MissionStudy, assumed_case: Option<&CaseResult>) -> String {
    let mut s = timeline_text(sc, &st.timeline);
    s.push('\n');
    s.push_str(&mission_summary(sc, st, assumed_case));
    s
}

/// The study's findings in sentences: worst outages, recurrence, and the
/// covariance through the worst one beside the scenario's assumed outage
/// case (`adkit::study::covariance::assumed_outage_case`).
pub fn mission_summary(
    sc: &Scenario,
    st: &MissionStudy,
    assumed_case: Option<&CaseResult>,
) -> String {
    let mut s = String::new();
    match &st.worst_tracker_moon {
        Some(w) => s.push_str(&format!(
            "Worst single-tracker Moon outage: {}, {:.1} min from {}; that tracker has {} Moon episodes (mean spacing {:.1} days), at most {} outages per episode, {} outages within 10% of the worst.\n",
            w.tracker,
            w.interval.duration_s() / S_PER_MIN,
            epoch_at(sc, w.interval.start_s),
            st.tracker_moon_recurrence.episodes,
            st.tracker_moon_recurrence.mean_episode_spacing_days.unwrap_or(0.0),
            st.tracker_moon_recurrence.max_per_episode,
            st.tracker_moon_recurrence.near_worst
        )),
        None => s.push_str("The Moon never blinds a tracker.\n"),
    }
    if st.all_blind.count > 0 {
        s.push_str(&format!(
            "All trackers blind at once: {} outages ({:.3} per orbit), worst {:.1} min from {}; {} episodes, {} outages within 10% of the worst. Blind by the Moon at once: {} outages, worst {:.1} min.\n",
            st.all_blind.count,
            st.all_blind.per_orbit,
            st.all_blind.longest_s / S_PER_MIN,
            epoch_at(sc, st.all_blind.longest_start_s),
            st.all_blind_recurrence.episodes,
            st.all_blind_recurrence.near_worst,
            st.all_blind_moon.count,
            st.all_blind_moon.longest_s / S_PER_MIN
        ));
    } else {
        s.push_str("All trackers are never blind at once: the fused measurement is never lost.\n");
    }
    let (att, drift) = att_drift_3sigma(&st.covariance_real.result.peak_true_prior_sigma());
    s.push_str(&format!(
        "\nCovariance through the worst real outage ({} to {}, {} measurement):\n  peak 3-sigma attitude {} arcsec, drift {} deg/h\n",
        epoch_at(sc, st.covariance_window.start_s),
        epoch_at(sc, st.covariance_window.end_s),
        match sc.covariance.measurement {
            adkit::scenario::MeasurementMode::Fused => "fused",
            adkit::scenario::MeasurementMode::PerTracker => "per-tracker",
        },
        three(att, 2),
        three(drift, 4)
    ));
    if let Some(p) = assumed_case {
        let (pa, pd) = att_drift_3sigma(&p.result.peak_true_prior_sigma());
        s.push_str(&format!(
            "Covariance with the scenario's assumed outage case ({}):\n  peak 3-sigma attitude {} arcsec, drift {} deg/h\n",
            p.name,
            three(pa, 2),
            three(pd, 4)
        ));
    }
    s
}

/// JSON of the mission study.
/// `assumed_gap_case` is the covariance case it is set beside
/// (`adkit::study::covariance::assumed_outage_case`), or null.
pub fn mission_json(sc: &Scenario, st: &MissionStudy, assumed_case: Option<&CaseResult>) -> Value {
    let (att, drift) = att_drift_3sigma(&st.covariance_real.result.peak_true_prior_sigma());
    let assumed = assumed_case.map(|p| {
        let (a, d) = att_drift_3sigma(&p.result.peak_true_prior_sigma());
        json!({"name": p.name, "peak_attitude_3sigma_arcsec": a, "peak_drift_3sigma_deg_per_hr": d})
    });
    json!({
        "timeline": timeline_json(sc, &st.timeline),
        "worst_tracker_moon_outage": st.worst_tracker_moon.as_ref().map(|w| { let i = &w.interval; json!({"tracker": w.tracker, "start_s": i.start_s, "end_s": i.end_s, "duration_s": i.duration_s(), "start_utc": epoch_at(sc, i.start_s)}) }),
        "tracker_moon_recurrence": {
            "episodes": st.tracker_moon_recurrence.episodes,
            "mean_episode_spacing_days": st.tracker_moon_recurrence.mean_episode_spacing_days,
            "max_per_episode": st.tracker_moon_recurrence.max_per_episode,
            "near_worst": st.tracker_moon_recurrence.near_worst,
        },
        "all_blind": {"count": st.all_blind.count, "longest_s": st.all_blind.longest_s, "per_orbit": st.all_blind.per_orbit},
        "all_blind_moon": {"count": st.all_blind_moon.count, "longest_s": st.all_blind_moon.longest_s},
        "covariance_window": {"start_s": st.covariance_window.start_s, "end_s": st.covariance_window.end_s},
        "real_outages": {"peak_attitude_3sigma_arcsec": att, "peak_drift_3sigma_deg_per_hr": drift},
        "assumed_gap_case": assumed,
    })
}

/// The dated outages as a CSV (one row per outage: each tracker per body and
/// blind by any body, then every tracker blind at once, `tracker = all`),
/// with its `.csv.json` sidecar.
pub fn outages_csv(sc: &Scenario, tl: &Timeline) -> [OutputFile; 2] {
    let header: Vec<String> = [
        "tracker",
        "body",
        "start_s",
        "end_s",
        "duration_s",
        "start_utc",
    ]
    .map(String::from)
    .to_vec();
    let mut s = header.join(",") + "\n";
    let mut rows = 0;
    let mut row = |tracker: &str, body: &str, i: &adkit::interval::Interval| {
        s.push_str(&format!(
            "{},{},{},{},{},{}\n",
            crate::escape::csv_field(tracker),
            body,
            i.start_s,
            i.end_s,
            i.duration_s(),
            epoch_at(sc, i.start_s)
        ));
        rows += 1;
    };
    for t in &tl.trackers {
        for (b, v) in &t.by_body {
            v.iter().for_each(|i| row(&t.tracker, b.as_str(), i));
        }
        t.blind.iter().for_each(|i| row(&t.tracker, "any", i));
    }
    for (b, v) in &tl.all_blind_by_body {
        v.iter().for_each(|i| row("all", b.as_str(), i));
    }
    tl.all_blind.iter().for_each(|i| row("all", "any", i));
    let name = "outages.csv";
    [
        OutputFile::text(name, s),
        crate::table::csv_metadata(
            name,
            &header,
            rows,
            "Dated keep-out outages: per tracker and body (body = any: blind by any body), and every tracker blind at once (tracker = all); times in s from the mission start and as UTC",
        ),
    ]
}

/// The files of a dated keep-out scan: `timeline.json` and `outages.csv`.
pub fn timeline_files(sc: &Scenario, tl: &Timeline) -> Vec<OutputFile> {
    let j = serde_json::to_string_pretty(&timeline_json(sc, tl)).expect("JSON values serialise");
    let mut files = vec![OutputFile::text("timeline.json", j + "\n")];
    files.extend(outages_csv(sc, tl));
    files
}

#[cfg(test)]
mod tests {
    use super::*;
    use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};

    /// One CSV row per interval of the timeline, header first, durations
    /// equal to end − start, and the sidecar's row count agrees.
    #[test]
    fn outages_csv_lists_every_interval() {
        let sets = ["mission.duration_days=20".to_string()];
        let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
            .unwrap()
            .scenario;
        let tl = adkit::study::mission::timeline(&sc, None).unwrap();
        let expected: usize = tl
            .trackers
            .iter()
            .map(|t| t.blind.len() + t.by_body.iter().map(|(_, v)| v.len()).sum::<usize>())
            .sum::<usize>()
            + tl.all_blind.len()
            + tl.all_blind_by_body
                .iter()
                .map(|(_, v)| v.len())
                .sum::<usize>();
        assert!(expected > 0, "20 days of the default see the Moon");
        let [csv, meta] = outages_csv(&sc, &tl);
        let text = String::from_utf8(csv.bytes).unwrap();
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some("tracker,body,start_s,end_s,duration_s,start_utc")
        );
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), expected);
        for r in &rows {
            assert_eq!(r.len(), 6, "{r:?}");
            let (s, e, d): (f64, f64, f64) = (
                r[2].parse().unwrap(),
                r[3].parse().unwrap(),
                r[4].parse().unwrap(),
            );
            assert!((e - s - d).abs() < 1e-9 && d > 0.0, "{r:?}");
            assert!(r[5].starts_with("2026-"), "{r:?}");
        }
        let m: serde_json::Value = serde_json::from_slice(&meta.bytes).unwrap();
        assert_eq!(m["rows"], expected);
    }
}
