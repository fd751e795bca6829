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
        m.map_or(String::new(), |m| attitude_label(sc, m)),
        timeline_table(sc, tl).to_text()
    )
}

/// What the mission flies, for headers: the attitude case, or the schedule
/// of segments (with the case flown outside them).
fn attitude_label(sc: &Scenario, m: &adkit::scenario::Mission) -> String {
    let case = &sc.attitude_cases[m.attitude].name;
    match &m.schedule {
        Some(s) => format!(
            "schedule of {} segment(s) ({} outside them)",
            s.segments.len(),
            case
        ),
        None => case.clone(),
    }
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
    if !st.outage_selection.candidates.is_empty() {
        s.push('\n');
        s.push_str(&candidates_table(sc, &st.timeline, &st.outage_selection).to_text());
    }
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
    let sel = &st.outage_selection;
    match sel.worst.map(|w| &sel.candidates[w]) {
        Some(c) => s.push_str(&format!(
            "Worst real outage by its effect on knowledge: {} lost for {:.1} min from {} (argument of latitude {:.1} deg), of {} candidates run from {} outages reaching the filter ({} groups).\n",
            heads_text(&st.timeline, &c.pattern.heads),
            c.pattern.interval.duration_s() / S_PER_MIN,
            epoch_at(sc, c.pattern.interval.start_s),
            rad_to_deg(c.pattern.phase_rad),
            sel.candidates.len(),
            sel.patterns,
            sel.groups
        )),
        None => s.push_str("No outage reaches the filter: the covariance runs through the worst single-tracker Moon outage.\n"),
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
        "outage_selection": selection_json(sc, &st.timeline, &st.outage_selection),
        "dated": dated_json(sc, &st.timeline, &st.dated),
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

// ---------------------------------------------------------------------------
// Dated outputs: the time-series CSV and the figures.

use adkit::attitude::{AttitudeSchedule, ScheduleSpan, SpanKind};
use adkit::interval::Interval;
use adkit::keepout::Body;
use adkit::mission::{effect::OutageSelection, series::DatedSeries, DatedOutputs};
use adkit::units::{rad_to_deg, S_PER_HOUR};

use crate::plot::{GanttPlot, HLine, LinePlot, LineStyle, PlotError, Series, Shade};

/// The column names of `dated_series.csv` (units in the names).
pub fn series_header(tl: &Timeline) -> Vec<String> {
    let mut h = vec!["time_s".to_string(), "time_utc".to_string()];
    for t in &tl.trackers {
        for q in [
            "sun_angle_deg",
            "sun_margin_deg",
            "moon_angle_deg",
            "moon_margin_deg",
            "earth_limb_angle_deg",
            "earth_limb_margin_deg",
        ] {
            h.push(crate::escape::csv_field(&format!("{}_{q}", t.tracker)));
        }
    }
    h.push("sun_beta_deg".into());
    h.push("heads_available".into());
    h
}

/// The dated time series as a CSV, `name`, with its `.csv.json` sidecar:
/// one row per sample, angles and margins in deg (empty when not
/// modelled), the Sun's beta angle and the heads available.
pub fn series_csv(sc: &Scenario, tl: &Timeline, s: &DatedSeries, name: &str) -> [OutputFile; 2] {
    use std::fmt::Write;
    let header = series_header(tl);
    let mut out = header.join(",") + "\n";
    let deg = |out: &mut String, x: f64| {
        if x.is_finite() {
            let _ = write!(out, ",{:.4}", rad_to_deg(x));
        } else {
            out.push(',');
        }
    };
    for (i, &t) in s.t_s.iter().enumerate() {
        let _ = write!(out, "{t},{}", epoch_at(sc, t));
        for h in &s.heads {
            for v in [
                &h.sun_rad,
                &h.sun_margin_rad,
                &h.moon_rad,
                &h.moon_margin_rad,
                &h.earth_limb_rad,
                &h.earth_limb_margin_rad,
            ] {
                deg(&mut out, v[i]);
            }
        }
        deg(&mut out, s.beta_rad[i]);
        let _ = writeln!(out, ",{}", s.heads_available[i]);
    }
    [
        OutputFile::text(name, out),
        crate::table::csv_metadata(
            name,
            &header,
            s.t_s.len(),
            "Dated keep-out time series: per tracker the angle from its boresight to the Sun and Moon centres and to the Earth limb, and the signed margins against its keep-outs (Moon from its limb; negative: violated; empty: not modelled), the Sun's beta angle (elevation above the orbit plane) and the number of trackers with no outage; time in s from the mission start and as UTC",
        ),
    ]
}

/// The head names of an outage pattern, joined by `+`.
fn heads_text(tl: &Timeline, heads: &[usize]) -> String {
    heads
        .iter()
        .filter_map(|&h| tl.trackers.get(h).map(|t| t.tracker.as_str()))
        .collect::<Vec<_>>()
        .join("+")
}

/// Every outage row of the Gantt figures: each head's outages (any body),
/// every head blind at once, and, when the scenario states
/// `requirements.trackers_available_min`, fewer than k available. Times in
/// s from the mission start.
pub fn gantt_rows(sc: &Scenario, tl: &Timeline, d: &DatedOutputs) -> Vec<(String, Vec<Interval>)> {
    let mut rows: Vec<(String, Vec<Interval>)> = tl
        .trackers
        .iter()
        .map(|t| (t.tracker.clone(), t.blind.clone()))
        .collect();
    rows.push(("all blind".into(), tl.all_blind.clone()));
    if sc.requirements.trackers_available_min_given {
        rows.push((
            format!("fewer than {} available", d.heads_required),
            d.fewer_than_required.clone(),
        ));
    }
    rows
}

/// The outage Gantt figure over the span (x in days), or around the worst
/// outage (`zoom`: x in min from its start).
pub fn gantt_figure(sc: &Scenario, tl: &Timeline, d: &DatedOutputs, zoom: bool) -> GanttPlot {
    let rows = gantt_rows(sc, tl, d);
    let (origin, scale, range, title, label) = match (zoom, d.worst_outage) {
        (true, Some(w)) => {
            let (a, b) = d
                .zoom
                .t_s
                .first()
                .zip(d.zoom.t_s.last())
                .map_or((w.start_s, w.end_s), |(a, b)| (*a, *b));
            (
                w.start_s,
                S_PER_MIN,
                (a, b),
                format!(
                    "Outages around the worst outage ({})",
                    epoch_at(sc, w.start_s)
                ),
                format!("time from {} [min]", epoch_at(sc, w.start_s)),
            )
        }
        _ => (
            0.0,
            S_PER_DAY,
            (0.0, tl.duration_s),
            "Star-tracker outages over the mission".to_string(),
            format!("time from {} [days]", epoch_at(sc, 0.0)),
        ),
    };
    let x = |t: f64| (t - origin) / scale;
    let mut p = GanttPlot::new(title, label);
    p.x_range = Some((x(range.0), x(range.1)));
    p.highlight = d.worst_outage.map(|w| (x(w.start_s), x(w.end_s)));
    for (name, iv) in rows {
        let spans = iv
            .iter()
            .filter(|i| i.end_s > range.0 && i.start_s < range.1)
            .map(|i| (x(i.start_s), x(i.end_s)))
            .collect();
        p = p.with_row(name, spans);
    }
    p
}

/// Up to this many segments, the schedule figure draws one row per
/// segment; beyond it, one row per mode kind.
pub const SCHEDULE_ROWS_PER_SEGMENT_MAX: usize = 40;

/// The attitude schedule as a Gantt figure (x in hours from the mission
/// start, over the mission span): one row per segment labelled `NAME
/// (mode)` when there are at most [`SCHEDULE_ROWS_PER_SEGMENT_MAX`], else one
/// row per mode kind; and a last row `slews` with every slew. The spans are
/// those of [`AttitudeSchedule::timeline`]; names are made safe for SVG by
/// the Gantt renderer.
pub fn schedule_figure(sc: &Scenario, sched: &AttitudeSchedule) -> GanttPlot {
    schedule_figure_from_spans(sc, &sched.timeline())
}

/// [`schedule_figure`] from a timeline's spans.
pub fn schedule_figure_from_spans(sc: &Scenario, spans: &[ScheduleSpan]) -> GanttPlot {
    let x = |t: f64| t / S_PER_HOUR;
    let hours = |s: &ScheduleSpan| (x(s.start_s), x(s.end_s));
    let mut p = GanttPlot::new(
        "Attitude schedule: segments and slews",
        format!("time from {} [h]", epoch_at(sc, 0.0)),
    );
    if let Some(m) = &sc.mission {
        p.x_range = Some((0.0, x(m.duration_s)));
    }
    let (segments, slews): (Vec<&ScheduleSpan>, Vec<&ScheduleSpan>) =
        spans.iter().partition(|s| s.kind != SpanKind::Slew);
    if segments.len() <= SCHEDULE_ROWS_PER_SEGMENT_MAX {
        for s in &segments {
            p = p.with_row(format!("{} ({})", s.name, s.kind.label()), vec![hours(s)]);
        }
    } else {
        let mut kinds: Vec<SpanKind> = Vec::new();
        for s in &segments {
            if !kinds.contains(&s.kind) {
                kinds.push(s.kind);
            }
        }
        for k in kinds {
            let row = segments
                .iter()
                .filter(|s| s.kind == k)
                .map(|s| hours(s))
                .collect();
            p = p.with_row(k.label(), row);
        }
    }
    p.with_row("slews", slews.iter().map(|s| hours(s)).collect())
}

/// Points a span figure draws of a sampled series (every k-th sample).
const FIGURE_POINTS: usize = 2000;

/// The Sun's beta angle over the span (at most [`FIGURE_POINTS`] of the
/// series' samples).
pub fn beta_figure(sc: &Scenario, d: &DatedOutputs) -> LinePlot {
    let every = d.series.t_s.len().div_ceil(FIGURE_POINTS).max(1);
    let (days, beta): (Vec<f64>, Vec<f64>) = d
        .series
        .t_s
        .iter()
        .zip(&d.series.beta_rad)
        .step_by(every)
        .map(|(t, b)| (t / S_PER_DAY, rad_to_deg(*b)))
        .unzip();
    LinePlot::new(
        "Sun beta angle (Sun elevation above the orbit plane)",
        format!("time from {} [days]", epoch_at(sc, 0.0)),
        "beta angle [deg]",
    )
    .with_series(Series::new("", days, beta))
}

/// The number of heads available over the span (exact, from the
/// timeline's intervals), with k as a line.
pub fn heads_available_figure(sc: &Scenario, tl: &Timeline, d: &DatedOutputs) -> LinePlot {
    let blind: Vec<&[Interval]> = tl.trackers.iter().map(|t| &t.blind[..]).collect();
    let steps = adkit::mission::series::heads_available_steps(&blind);
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for (i, &(t, n)) in steps.iter().enumerate() {
        if i > 0 {
            xs.push(t / S_PER_DAY);
            ys.push(steps[i - 1].1 as f64);
        }
        xs.push(t / S_PER_DAY);
        ys.push(n as f64);
    }
    xs.push(tl.duration_s / S_PER_DAY);
    ys.push(steps.last().map_or(0.0, |s| s.1 as f64));
    LinePlot::new(
        "Star trackers available",
        format!("time from {} [days]", epoch_at(sc, 0.0)),
        "trackers with no outage",
    )
    .with_series(Series::new("", xs, ys))
    .with_hline(HLine::new(
        d.heads_required as f64,
        format!("required: {}", d.heads_required),
    ))
    .with_y_range(-0.2, sc.trackers.len() as f64 + 0.4)
}

/// The body that blinds head `h` longest during `w`, if any.
pub fn offending_body(tl: &Timeline, h: usize, w: Interval) -> Option<Body> {
    let overlap = |v: &[Interval]| -> f64 {
        v.iter()
            .map(|i| (i.end_s.min(w.end_s) - i.start_s.max(w.start_s)).max(0.0))
            .sum()
    };
    tl.trackers[h]
        .by_body
        .iter()
        .map(|(b, v)| (*b, overlap(v)))
        .filter(|(_, o)| *o > 0.0)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(b, _)| b)
}

/// Each head blind in the worst outage: its angle to the body that blinds
/// it there, and that keep-out's boundary (angle − margin) dashed, around
/// the outage (x in min from its start).
pub fn worst_outage_angles_figure(sc: &Scenario, tl: &Timeline, d: &DatedOutputs) -> LinePlot {
    let mut p = LinePlot::new(
        "Boresight angles to the blinding body around the worst outage",
        "",
        "angle from boresight [deg]",
    );
    let Some(w) = d.worst_outage else {
        return p;
    };
    p.x_label = format!("time from {} [min]", epoch_at(sc, w.start_s));
    let mins: Vec<f64> = d
        .zoom
        .t_s
        .iter()
        .map(|t| (t - w.start_s) / S_PER_MIN)
        .collect();
    for (h, t) in tl.trackers.iter().enumerate() {
        let Some(body) = offending_body(tl, h, w) else {
            continue;
        };
        let Some(hs) = d.zoom.heads.get(h) else {
            continue;
        };
        let (angle, margin) = hs.of(body);
        let name = match body {
            Body::Sun => "Sun",
            Body::Moon => "Moon centre",
            Body::EarthLimb => "Earth limb",
        };
        p.push_series(Series::new(
            format!("{} to {name}", t.tracker),
            mins.clone(),
            angle.iter().map(|a| rad_to_deg(*a)).collect(),
        ));
        p.push_series(
            Series::new(
                format!("{} {} keep-out", t.tracker, body.as_str()),
                mins.clone(),
                angle
                    .iter()
                    .zip(margin)
                    .map(|(a, m)| rad_to_deg(a - m))
                    .collect(),
            )
            .with_style(LineStyle::Dashed),
        );
    }
    p.push_shade(Shade::new(0.0, w.duration_s() / S_PER_MIN));
    p
}

/// A figure rendered to SVG and PNG.
#[derive(Debug, Clone)]
pub struct RenderedFigure {
    /// File stem.
    pub stem: String,
    /// Caption.
    pub title: String,
    /// SVG document.
    pub svg: String,
    /// PNG bytes.
    pub png: Vec<u8>,
}

/// The dated figures: the outage Gantt over the span and around the worst
/// outage, the beta angle, the heads available, and the angles around the
/// worst outage (the zoom figures only when there is an outage).
pub fn dated_figures(
    sc: &Scenario,
    tl: &Timeline,
    d: &DatedOutputs,
) -> Result<Vec<RenderedFigure>, PlotError> {
    use crate::plot::{render_gantt_png, render_gantt_svg, render_png, render_svg};
    let (w, h) = (1000, 560);
    let gantt = |stem: &str, p: GanttPlot| -> Result<RenderedFigure, PlotError> {
        let gh = (160 + 50 * p.rows.len() as u32).clamp(260, 1200);
        Ok(RenderedFigure {
            stem: stem.into(),
            title: p.title.clone(),
            svg: render_gantt_svg(&p, w, gh)?,
            png: render_gantt_png(&p, w, gh)?,
        })
    };
    let line = |stem: &str, p: LinePlot| -> Result<RenderedFigure, PlotError> {
        Ok(RenderedFigure {
            stem: stem.into(),
            title: p.title.clone(),
            svg: render_svg(&p, w, h)?,
            png: render_png(&p, w, h)?,
        })
    };
    let mut out = Vec::new();
    if !d.schedule.is_empty() {
        // Above the outage Gantt chart.
        out.push(gantt(
            "dated_attitude_schedule",
            schedule_figure_from_spans(sc, &d.schedule),
        )?);
    }
    out.extend([
        gantt("dated_outage_gantt", gantt_figure(sc, tl, d, false))?,
        line("dated_beta_angle", beta_figure(sc, d))?,
        line("dated_heads_available", heads_available_figure(sc, tl, d))?,
    ]);
    if d.worst_outage.is_some() {
        out.push(gantt(
            "dated_outage_gantt_zoom",
            gantt_figure(sc, tl, d, true),
        )?);
        out.push(line(
            "dated_worst_outage_angles",
            worst_outage_angles_figure(sc, tl, d),
        )?);
    }
    Ok(out)
}

/// The dated files of a timeline: `dated_series.csv` (+ sidecar) and every
/// dated figure as SVG and PNG.
pub fn dated_files(
    sc: &Scenario,
    tl: &Timeline,
    d: &DatedOutputs,
) -> Result<Vec<OutputFile>, PlotError> {
    let mut files: Vec<OutputFile> = series_csv(sc, tl, &d.series, "dated_series.csv").into();
    for f in dated_figures(sc, tl, d)? {
        files.push(OutputFile::binary(format!("{}.png", f.stem), f.png));
        files.push(OutputFile::text(format!("{}.svg", f.stem), f.svg));
    }
    Ok(files)
}

/// The outage candidates of the worst-by-effect search: heads, start,
/// duration, phase, group, and their peak true 3σ per axis; the last
/// column names the axes each one drives.
pub fn candidates_table(sc: &Scenario, tl: &Timeline, sel: &OutageSelection) -> Table {
    let mut t = Table::new(
        "Outages run through the covariance (worst by effect)",
        &[
            "#",
            "trackers lost",
            "start (UTC)",
            "duration [min]",
            "arg. of latitude [deg]",
            "group",
            "peak 3σ roll/pitch/yaw [arcsec]",
            "peak 3σ drift x/y/z [deg/h]",
            "worst for",
        ],
    );
    const STATES: [&str; 6] = ["roll", "pitch", "yaw", "drift x", "drift y", "drift z"];
    for (i, c) in sel.candidates.iter().enumerate() {
        let (att, drift) = att_drift_3sigma(&c.peak_true_sigma);
        let mut drives: Vec<&str> = sel
            .drivers
            .map(|d| (0..6).filter(|&k| d[k] == i).map(|k| STATES[k]).collect())
            .unwrap_or_default();
        if sel.worst == Some(i) {
            drives.insert(0, "WORST");
        }
        t.row(vec![
            (i + 1).to_string(),
            heads_text(tl, &c.pattern.heads),
            epoch_at(sc, c.pattern.interval.start_s),
            format!("{:.2}", c.pattern.interval.duration_s() / S_PER_MIN),
            format!("{:.1}", rad_to_deg(c.pattern.phase_rad)),
            (c.group + 1).to_string(),
            three(att, 2),
            three(drift, 4),
            if drives.is_empty() {
                "-".into()
            } else {
                drives.join(", ")
            },
        ]);
    }
    let tol = adkit::mission::effect::PATTERN_TOLERANCES;
    t.notes.push(format!(
        "{} outages reach the filter, in {} groups of near-equal ones (same trackers lost, duration within {:.0} % or {:.0} s, argument of latitude within {:.0} deg); the longest {} of each group are run, at most {} in all (mission.outage_candidates_max). The worst is the largest peak attitude 3σ on any axis.",
        sel.patterns,
        sel.groups,
        tol.duration_rel * 100.0,
        tol.duration_abs_s,
        rad_to_deg(tol.phase_rad),
        adkit::mission::effect::CANDIDATES_PER_GROUP,
        sc.mission.as_ref().map_or(0, |m| m.outage_candidates_max),
    ));
    t
}

/// JSON of the worst-by-effect search.
pub fn selection_json(sc: &Scenario, tl: &Timeline, sel: &OutageSelection) -> Value {
    let tol = adkit::mission::effect::PATTERN_TOLERANCES;
    let by_axis = |offset: usize, names: [&str; 3]| -> Value {
        let mut m = serde_json::Map::new();
        for (k, n) in names.iter().enumerate() {
            m.insert(
                n.to_string(),
                sel.drivers.map_or(Value::Null, |d| json!(d[k + offset])),
            );
        }
        Value::Object(m)
    };
    json!({
        "patterns": sel.patterns,
        "groups": sel.groups,
        "tolerances": {
            "duration_rel": tol.duration_rel,
            "duration_abs_s": tol.duration_abs_s,
            "phase_deg": rad_to_deg(tol.phase_rad),
        },
        "candidates_per_group": adkit::mission::effect::CANDIDATES_PER_GROUP,
        "candidates_max": sc.mission.as_ref().map(|m| m.outage_candidates_max),
        "candidates": sel.candidates.iter().map(|c| {
            let i = &c.pattern.interval;
            let (att, drift) = att_drift_3sigma(&c.peak_true_sigma);
            json!({
                "trackers": c.pattern.heads.iter().filter_map(|&h| tl.trackers.get(h).map(|t| t.tracker.clone())).collect::<Vec<_>>(),
                "start_s": i.start_s,
                "end_s": i.end_s,
                "duration_s": i.duration_s(),
                "start_utc": epoch_at(sc, i.start_s),
                "argument_of_latitude_deg": rad_to_deg(c.pattern.phase_rad),
                "group": c.group,
                "window": {"start_s": c.window.start_s, "end_s": c.window.end_s},
                "peak_attitude_3sigma_arcsec": att,
                "peak_drift_3sigma_deg_per_hr": drift,
            })
        }).collect::<Vec<_>>(),
        // Indices into candidates.
        "worst": sel.worst,
        "worst_by_axis": {
            "attitude": by_axis(0, ["roll", "pitch", "yaw"]),
            "drift": by_axis(3, ["x", "y", "z"]),
        },
    })
}

/// JSON of the dated outputs' findings: the series step, fewer than k
/// available, and each head's smallest Moon margin.
pub fn dated_json(sc: &Scenario, tl: &Timeline, d: &DatedOutputs) -> Value {
    let s = OutageStats::of(&d.fewer_than_required, tl.duration_s, sc.orbit.period_s());
    json!({
        "series_step_s": d.series_step_s,
        "series_rows": d.series.t_s.len(),
        "worst_outage": d.worst_outage.map(|w| json!({"start_s": w.start_s, "end_s": w.end_s, "duration_s": w.duration_s(), "start_utc": epoch_at(sc, w.start_s)})),
        "trackers_available_min": d.heads_required,
        "fewer_than_required": {
            "count": s.count,
            "longest_s": s.longest_s,
            "availability": s.availability,
        },
        "moon_minimum": tl.trackers.iter().zip(&d.moon_minimum).map(|(t, m)| json!({
            "tracker": t.tracker,
            "t_s": m.map(|x| x.0),
            "utc": m.map(|x| epoch_at(sc, x.0)),
            "margin_deg": m.map(|x| rad_to_deg(x.1)),
        })).collect::<Vec<_>>(),
    })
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

    fn dated(days: f64, extra: &[&str]) -> (Scenario, Timeline, DatedOutputs) {
        let mut sets = vec![
            format!("mission.duration_days={days}"),
            "mission.start=2026-04-10T00:00:00 UTC".to_string(),
        ];
        sets.extend(extra.iter().map(|s| s.to_string()));
        let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
            .unwrap()
            .scenario;
        let tl = adkit::study::mission::timeline(&sc, None).unwrap();
        let d = adkit::study::mission::dated_outputs(&sc, &tl, None).unwrap();
        (sc, tl, d)
    }

    /// Splits one CSV line (fields here hold no quotes).
    fn fields(line: &str) -> Vec<&str> {
        line.split(',').collect()
    }

    /// The series CSV: the header with units in every column name, one
    /// row per sample at the documented step, margins equal to the angle
    /// less the keep-out, heads available an integer, empty Moon cells only
    /// where the Moon is not modelled, and the sidecar's row count.
    #[test]
    fn series_csv_columns_and_units() {
        let (sc, tl, d) = dated(1.0, &[]);
        let [csv, meta] = series_csv(&sc, &tl, &d.series, "dated_series.csv");
        let text = String::from_utf8(csv.bytes).unwrap();
        let mut lines = text.lines();
        let header = fields(lines.next().unwrap());
        let mut expect = vec!["time_s".to_string(), "time_utc".to_string()];
        for t in ["ST1", "ST2"] {
            for q in ["sun", "moon", "earth_limb"] {
                expect.push(format!("{t}_{q}_angle_deg"));
                expect.push(format!("{t}_{q}_margin_deg"));
            }
        }
        expect.extend(["sun_beta_deg".to_string(), "heads_available".to_string()]);
        assert_eq!(header, expect);
        for h in &header {
            assert!(
                h.ends_with("_deg")
                    || h.ends_with("_s")
                    || *h == "time_utc"
                    || *h == "heads_available",
                "{h} has no unit"
            );
        }
        let rows: Vec<Vec<&str>> = lines.map(fields).collect();
        assert_eq!(rows.len(), 1441, "a day at 60 s");
        let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
        let keep = adkit::units::rad_to_deg(sc.trackers[0].sun_keepout_rad);
        let limb = adkit::units::rad_to_deg(sc.trackers[1].earth_limb_keepout_rad);
        for (k, r) in rows.iter().enumerate() {
            assert_eq!(r.len(), header.len());
            let num = |n: &str| r[col(n)].parse::<f64>().unwrap();
            assert_eq!(
                num("time_s"),
                k as f64 * adkit::mission::series::SERIES_STEP_MIN_S
            );
            assert!(
                r[col("time_utc")].starts_with("2026-04-1") && r[col("time_utc")].ends_with("UTC")
            );
            assert!((num("ST1_sun_angle_deg") - num("ST1_sun_margin_deg") - keep).abs() < 2e-4);
            assert!(
                (num("ST2_earth_limb_angle_deg") - num("ST2_earth_limb_margin_deg") - limb).abs()
                    < 2e-4
            );
            assert!((0.0..=180.0).contains(&num("ST1_moon_angle_deg")));
            assert!(num("sun_beta_deg").abs() <= 90.0);
            let n: usize = r[col("heads_available")].parse().unwrap();
            assert!(n <= 2);
        }
        let m: serde_json::Value = serde_json::from_slice(&meta.bytes).unwrap();
        assert_eq!(m["rows"], 1441);
        assert_eq!(m["columns"].as_array().unwrap().len(), header.len());
    }

    /// Every Gantt row is the outages.csv rows of that tracker (body any),
    /// the all-blind row is tracker = all, and with k = 1 the fewer-than-k
    /// row is the all-blind intervals too.
    #[test]
    fn gantt_data_matches_outages_csv() {
        let (sc, tl, d) = dated(20.0, &["requirements.trackers_available_min=1"]);
        let [csv, _] = outages_csv(&sc, &tl);
        let text = String::from_utf8(csv.bytes).unwrap();
        let rows: Vec<Vec<&str>> = text.lines().skip(1).map(fields).collect();
        let of = |tracker: &str| -> Vec<(f64, f64)> {
            rows.iter()
                .filter(|r| r[0] == tracker && r[1] == "any")
                .map(|r| (r[2].parse().unwrap(), r[3].parse().unwrap()))
                .collect()
        };
        let g = gantt_figure(&sc, &tl, &d, false);
        let names: Vec<&str> = g.rows.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names, ["ST1", "ST2", "all blind", "fewer than 1 available"]);
        let expect = [of("ST1"), of("ST2"), of("all"), of("all")];
        assert!(!expect[0].is_empty() && !expect[1].is_empty());
        for (row, want) in g.rows.iter().zip(expect) {
            assert_eq!(row.spans.len(), want.len(), "{}", row.name);
            for ((a, b), (s, e)) in row.spans.iter().zip(want) {
                assert!((a * S_PER_DAY - s).abs() < 1e-6 && (b * S_PER_DAY - e).abs() < 1e-6);
            }
        }
        // The zoom holds the worst outage, in minutes from its start.
        let w = d.worst_outage.unwrap();
        let z = gantt_figure(&sc, &tl, &d, true);
        assert_eq!(z.highlight, Some((0.0, w.duration_s() / S_PER_MIN)));
        assert!(z
            .rows
            .iter()
            .any(|r| r.spans.iter().any(|s| s.0 <= 1e-9 && s.1 > 0.0)));
    }

    /// Hostile tracker names are escaped in the series header (CSV) and in
    /// every figure (SVG), and the figures still render.
    #[test]
    fn hostile_names_are_escaped_in_dated_outputs() {
        let (sc, mut tl, d) = dated(2.0, &[]);
        let evil = "=cmd,\"x\" <script>alert(1)</script>\u{7}";
        tl.trackers[0].tracker = evil.into();
        let header = series_header(&tl);
        assert!(header[2].starts_with("\"'=cmd,\"\"x\"\""), "{}", header[2]);
        for f in dated_figures(&sc, &tl, &d).unwrap() {
            assert!(!f.svg.contains("<script>"), "{}", f.stem);
            assert!(!f.svg.contains('\u{7}'), "{}", f.stem);
            assert_eq!(&f.png[1..4], b"PNG");
        }
        let g = dated_figures(&sc, &tl, &d).unwrap();
        assert!(g[0].svg.contains("&lt;script&gt;"));
    }

    /// A schedule of LVLH and inertial holds (no trajectory checks) on the
    /// default mission's circle, with the given names.
    fn holds(names: &[&str]) -> (Scenario, AttitudeSchedule, Vec<adkit::attitude::Segment>) {
        use adkit::attitude::{PointingMode, Segment, SlewLimits};
        use nalgebra::Rotation3;
        let sets = ["mission.duration_days=1".to_string()];
        let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
            .unwrap()
            .scenario;
        let m = sc.mission.as_ref().unwrap();
        let adkit::scenario::MissionOrbit::Circular(el) = &m.orbit else {
            unreachable!()
        };
        let sun = adkit::ephem::almanac::AlmanacSunMoon { epoch: m.start };
        let segs: Vec<Segment> = names
            .iter()
            .enumerate()
            .map(|(i, n)| Segment {
                name: (*n).to_string(),
                start_s: 600.0 + 900.0 * i as f64,
                end_s: 600.0 + 900.0 * i as f64 + 120.0 + i as f64,
                mode: if i % 3 == 1 {
                    PointingMode::Inertial {
                        dcm_eci_from_body: Rotation3::from_euler_angles(0.1, 0.2, 0.3),
                    }
                } else {
                    PointingMode::Lvlh {
                        dcm_lvlh_from_body: Rotation3::from_euler_angles(
                            if i % 2 == 0 { 0.3 } else { -0.2 },
                            0.1,
                            0.0,
                        ),
                    }
                },
            })
            .collect();
        let limits = SlewLimits {
            rate_max_rad_per_s: 0.02,
            accel_max_rad_per_s2: 0.002,
        };
        let sched = AttitudeSchedule::new(
            segs.clone(),
            Rotation3::identity(),
            limits,
            m.start,
            el,
            &sun,
        )
        .unwrap();
        (sc, sched, segs)
    }

    /// One row per segment with exactly its span (from the segments given,
    /// not the timeline), a last row with every slew, and hostile names
    /// escaped in the SVG.
    #[test]
    fn schedule_figure_draws_each_segment_and_slew_with_escaped_names() {
        use crate::plot::render_gantt_svg;
        let names = ["<script>alert(1)</script>", "a&b \"q\" \u{7}bell", "plain"];
        let (sc, sched, segs) = holds(&names);
        let fig = schedule_figure(&sc, &sched);
        assert_eq!(fig.rows.len(), segs.len() + 1);
        for (row, g) in fig.rows.iter().zip(&segs) {
            let kind = match g.mode {
                adkit::attitude::PointingMode::Inertial { .. } => "inertial",
                _ => "lvlh",
            };
            assert_eq!(row.name, format!("{} ({kind})", g.name));
            assert_eq!(
                row.spans,
                vec![(g.start_s / S_PER_HOUR, g.end_s / S_PER_HOUR)]
            );
        }
        let slews: Vec<(f64, f64)> = sched
            .slews()
            .map(|(a, b, _)| (a / S_PER_HOUR, b / S_PER_HOUR))
            .collect();
        assert!(slews.len() >= segs.len(), "{}", slews.len());
        let last = fig.rows.last().unwrap();
        assert_eq!(last.name, "slews");
        assert_eq!(last.spans, slews);
        assert_eq!(fig.x_range, Some((0.0, S_PER_DAY / S_PER_HOUR)));
        let svg = render_gantt_svg(&fig, 1000, 400).unwrap();
        assert!(!svg.contains("<script>"), "raw markup in the SVG");
        assert!(svg.contains("&lt;script&gt;"));
        assert!(svg.contains("a&amp;b"));
        assert!(!svg.contains('\u{7}'));
    }

    /// Beyond the per-segment limit, one row per mode kind holding every
    /// segment of that kind.
    #[test]
    fn schedule_figure_groups_many_segments_by_mode() {
        let names: Vec<String> = (0..SCHEDULE_ROWS_PER_SEGMENT_MAX + 5)
            .map(|i| format!("s{i}"))
            .collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let (sc, sched, segs) = holds(&refs);
        let fig = schedule_figure(&sc, &sched);
        let names: Vec<&str> = fig.rows.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names, ["lvlh", "inertial", "slews"]);
        let inertial: Vec<(f64, f64)> = segs
            .iter()
            .filter(|g| matches!(g.mode, adkit::attitude::PointingMode::Inertial { .. }))
            .map(|g| (g.start_s / S_PER_HOUR, g.end_s / S_PER_HOUR))
            .collect();
        assert_eq!(fig.rows[1].spans, inertial);
        assert_eq!(fig.rows[0].spans.len() + inertial.len(), segs.len());
    }
}
