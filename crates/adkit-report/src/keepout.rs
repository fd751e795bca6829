//! Keep-out tables (the paper's Tables 1-2), JSON, CSV and the sun-angle figure.

use adkit::keepout::{Body, KeepoutStudy};
use adkit::scenario::Scenario;
use adkit::units::{rad_to_deg, S_PER_MIN};
use serde_json::{json, Value};

use crate::escape::file_part;
use crate::table::{csv_files, Table};
use crate::OutputFile;

fn deg1(rad: f64) -> String {
    format!("{:.1}", rad_to_deg(rad))
}

/// Minimum-Sun-angle tables per tracker (rows attitude, columns season), as
/// the paper's Tables 1-2, with failing cells marked.
pub fn sun_tables(sc: &Scenario, study: &KeepoutStudy) -> Vec<Table> {
    let mut headers = vec!["attitude"];
    headers.extend(sc.seasons.iter().map(|s| s.name.as_str()));
    sc.trackers
        .iter()
        .map(|tr| {
            let mut t = Table::new(
                format!(
                    "Minimum Sun angle of {} (deg), keep-out {:.1} deg",
                    tr.name,
                    rad_to_deg(tr.sun_keepout_rad)
                ),
                &headers,
            );
            for a in &sc.attitude_cases {
                let mut row = vec![a.name.clone()];
                for s in &sc.seasons {
                    let c = study
                        .case(&tr.name, &a.name, &s.name)
                        .expect("every case is computed");
                    let mark = if c.sun_keepout_ok() { "" } else { " FAIL" };
                    row.push(format!("{}{mark}", deg1(c.min_sun.angle_rad)));
                }
                t.row(row);
            }
            t
        })
        .collect()
}

/// Minimum Earth-limb angle per tracker and attitude (the limb angle does not
/// depend on the season), with pass/fail.
pub fn limb_table(sc: &Scenario, study: &KeepoutStudy) -> Table {
    let mut headers = vec!["attitude".to_string()];
    headers.extend(sc.trackers.iter().map(|t| {
        if t.has_dark_limb_keepout() {
            format!(
                "{} (keep-out {:.0}, dark limb {:.0})",
                t.name,
                rad_to_deg(t.earth_limb_keepout_rad),
                rad_to_deg(t.dark_limb_keepout_rad)
            )
        } else {
            format!(
                "{} (keep-out {:.0})",
                t.name,
                rad_to_deg(t.earth_limb_keepout_rad)
            )
        }
    }));
    let hs: Vec<&str> = headers.iter().map(String::as_str).collect();
    let mut t = Table::new("Minimum Earth-limb angle (deg), worst season", &hs);
    for a in &sc.attitude_cases {
        let mut row = vec![a.name.clone()];
        for tr in &sc.trackers {
            let worst = sc
                .seasons
                .iter()
                .filter_map(|s| study.case(&tr.name, &a.name, &s.name))
                .min_by(|x, y| {
                    x.min_earth_limb
                        .angle_rad
                        .total_cmp(&y.min_earth_limb.angle_rad)
                })
                .expect("at least one season");
            let mark = if worst.earth_keepout_ok() {
                ""
            } else {
                " FAIL"
            };
            let side = match worst.earth_limb_worst_side {
                Some(adkit::keepout::visibility::LimbSide::Dark) => " (dark limb)",
                _ => "",
            };
            row.push(format!(
                "{}{side}{mark}",
                deg1(worst.min_earth_limb.angle_rad)
            ));
        }
        t.row(row);
    }
    t
}

/// One-line verdicts of the Sun and Earth-limb keep-outs per tracker
/// ([`adkit::requirements::keepout_verdicts`]).
pub fn verdicts(sc: &Scenario, study: &KeepoutStudy) -> Vec<String> {
    use adkit::requirements::{RequirementKind, WorstCase};
    let pass = |p: bool| if p { "PASS" } else { "FAIL" };
    let mut out = Vec::new();
    if let Some(v) = adkit::requirements::availability_verdict(study) {
        let sep = sc
            .requirements
            .available_separation_min_rad
            .map_or(String::new(), |s| {
                format!(", pairwise at least {:.1} deg apart", rad_to_deg(s))
            });
        let worst = study
            .scenes
            .iter()
            .min_by(|a, b| a.k_of_n.fraction.total_cmp(&b.k_of_n.fraction));
        if let (Some(w), WorstCase::Scan { attitude, season }) = (worst, &v.worst_case) {
            out.push(format!(
                "Trackers available: at least {}{sep}: {} (fewest usable {}; worst {} / {}: {:.2}% of the scan with fewer, longest {:.1} s; {} of {} cases fail)",
                v.subject,
                pass(v.passed),
                v.achieved,
                attitude,
                season,
                100.0 * (1.0 - w.k_of_n.fraction),
                w.k_of_n.longest().map_or(0.0, |i| i.duration_s()),
                v.cases_failing,
                v.cases_total
            ));
        }
    }
    for v in adkit::requirements::keepout_verdicts(&sc.trackers, study) {
        match (v.kind, &v.worst_case) {
            (RequirementKind::SunKeepout, WorstCase::Scan { attitude, season }) => {
                out.push(format!(
                    "{}: Sun keep-out {:.1} deg: {} (worst margin {:+.1} deg at {} / {}; {} of {} cases fail)",
                    v.subject,
                    rad_to_deg(v.required),
                    pass(v.cases_failing == 0),
                    rad_to_deg(v.margin),
                    attitude,
                    season,
                    v.cases_failing,
                    v.cases_total
                ))
            }
            (RequirementKind::EarthLimbKeepout, WorstCase::EverySeason { attitude }) => {
                out.push(format!(
                    "{}: Earth-limb keep-out {:.1} deg: {} (worst margin {:+.1} deg at {})",
                    v.subject,
                    rad_to_deg(v.required),
                    pass(v.passed),
                    rad_to_deg(v.margin),
                    attitude
                ))
            }
            _ => {}
        }
    }
    out
}

/// The whole text report of `adkit keepout`.
pub fn keepout_text(sc: &Scenario, study: &KeepoutStudy) -> String {
    let mut s = format!(
        "Keep-out analysis: {}\n{}; scan {:.2} orbit(s) at {} s steps\n\n",
        sc.name,
        crate::orbit_line(sc),
        sc.keepout.duration_s / sc.orbit.period_s(),
        sc.keepout.step_s
    );
    for t in sun_tables(sc, study) {
        s.push_str(&t.to_text());
        s.push('\n');
    }
    s.push_str(&limb_table(sc, study).to_text());
    s.push('\n');
    for v in verdicts(sc, study) {
        s.push_str(&v);
        s.push('\n');
    }
    s
}

/// The JSON object of `adkit keepout --json`: a `cases` array, one entry per
/// (tracker, attitude, season).
pub fn keepout_json(sc: &Scenario, study: &KeepoutStudy) -> Value {
    let cases: Vec<Value> = study
        .cases
        .iter()
        .map(|c| {
            let mut o = json!({
                "tracker": c.tracker,
                "attitude": c.attitude,
                "season": c.season,
                "min_sun_angle_deg": rad_to_deg(c.min_sun.angle_rad),
                "min_sun_time_s": c.min_sun.t_s,
                "min_sun_latitude_deg": rad_to_deg(c.min_sun.latitude_rad),
                "sun_keepout_deg": rad_to_deg(c.keepouts.sun_rad),
                "sun_margin_deg": rad_to_deg(c.sun_margin_rad),
                "sun_keepout_ok": c.sun_keepout_ok(),
                "min_sun_visible_angle_deg": c.min_sun_visible.map(|m| rad_to_deg(m.angle_rad)),
                "sun_visible_margin_deg": c.sun_visible_margin_rad.map(rad_to_deg),
                "min_earth_limb_angle_deg": rad_to_deg(c.min_earth_limb.angle_rad),
                "earth_limb_keepout_deg": rad_to_deg(c.keepouts.earth_limb_rad),
                "earth_limb_margin_deg": rad_to_deg(c.earth_limb_margin_rad),
                "earth_keepout_ok": c.earth_keepout_ok(),
                "min_moon_angle_deg": c.min_moon.map(|m| rad_to_deg(m.angle_rad)),
                "moon_margin_deg": c.moon_margin_rad.map(rad_to_deg),
                "moon_keepout_ok": c.moon_keepout_ok(),
                "availability": c.availability,
                "violations": c.violations.iter().map(|v| {
                    let mut o = json!({
                        "start_s": v.interval.start_s,
                        "end_s": v.interval.end_s,
                        "duration_s": v.interval.duration_s(),
                        "body": v.body.as_str(),
                    });
                    if let Some(side) = v.limb_side {
                        o["limb"] = json!(side.as_str());
                    }
                    o
                }).collect::<Vec<_>>(),
            });
            // Only a tracker with a distinct dark-limb keep-out shows it.
            if let Some(side) = c.earth_limb_worst_side {
                o["dark_limb_keepout_deg"] = json!(rad_to_deg(c.keepouts.dark_limb_rad));
                o["earth_limb_worst_side"] = json!(side.as_str());
            }
            o
        })
        .collect();
    let scenes: Vec<Value> = study
        .scenes
        .iter()
        .map(|s| {
            json!({
                "attitude": s.attitude,
                "season": s.season,
                "k_of_n": k_of_n_json(&s.k_of_n),
            })
        })
        .collect();
    json!({
        "scenario": sc.name,
        "orbit": {
            "altitude_km": sc.orbit.altitude_km,
            "inclination_deg": rad_to_deg(sc.orbit.inclination_rad),
            "period_min": sc.orbit.period_s() / S_PER_MIN,
        },
        "scan_duration_s": sc.keepout.duration_s,
        "step_s": sc.keepout.step_s,
        "cases": cases,
        "availability": scenes,
    })
}

/// JSON of a k-of-n availability: the rule, the fraction, the fewest usable
/// heads and every interval with fewer than k.
pub fn k_of_n_json(a: &adkit::keepout::availability::KOfN) -> Value {
    json!({
        "trackers_available_min": a.rule.k,
        "trackers": a.n,
        "available_separation_min_deg": a.rule.separation_min_rad.map(rad_to_deg),
        "fraction_available": a.fraction,
        "fewest_usable": a.min_usable,
        "pass": a.passed(),
        "time_with_fewer_s": a.short_s(),
        "worst": a.longest().map(|i| json!({"start_s": i.start_s, "end_s": i.end_s, "duration_s": i.duration_s()})),
        "fewer_than_k": a.short.iter().map(|i| json!({"start_s": i.start_s, "end_s": i.end_s, "duration_s": i.duration_s()})).collect::<Vec<_>>(),
    })
}

/// CSV time series: one file per (attitude, season), every tracker's angle
/// to every body, in degrees, each with its `.csv.json` metadata sidecar.
pub fn keepout_csv(sc: &Scenario, study: &KeepoutStudy) -> Vec<OutputFile> {
    let mut files = Vec::new();
    let lat: Vec<f64> = study
        .times_s
        .iter()
        .map(|&t| rad_to_deg(sc.orbit.latitude_rad(t)))
        .collect();
    for a in &sc.attitude_cases {
        for s in &sc.seasons {
            let mut header = vec!["time_s".to_string(), "latitude_deg".to_string()];
            let mut cols: Vec<Vec<f64>> = Vec::new();
            for tr in &sc.trackers {
                let c = study.case(&tr.name, &a.name, &s.name).expect("case");
                for (body, v) in [
                    (Body::Sun, &c.sun_rad),
                    (Body::EarthLimb, &c.earth_limb_rad),
                    (Body::Moon, &c.moon_rad),
                ] {
                    if !v.is_empty() {
                        header.push(format!("{}_{}_angle_deg", tr.name, body.as_str()));
                        cols.push(v.iter().map(|x| rad_to_deg(*x)).collect());
                    }
                }
            }
            let mut refs: Vec<&[f64]> = vec![&study.times_s, &lat];
            refs.extend(cols.iter().map(Vec::as_slice));
            let comment = format!(
                "adkit keep-out time series: attitude {}, season {}; time from the ascending node; angles from each boresight",
                a.name, s.name
            );
            files.extend(csv_files(
                &format!("keepout_{}_{}.csv", file_part(&a.name), file_part(&s.name)),
                &header,
                &refs,
                &comment,
            ));
        }
    }
    files
}

/// The sun-angle figure (the paper's Figure 3): every tracker's Sun angle
/// from the ascending node over the scan, for the scenario's figure case,
/// with each keep-out drawn.
pub fn sun_angle_figure(sc: &Scenario, study: &KeepoutStudy) -> crate::plot::LinePlot {
    use crate::plot::{HLine, LinePlot, LineStyle, Series};
    let a = &sc.attitude_cases[sc.keepout.figure_attitude];
    let s = &sc.seasons[sc.keepout.figure_season];
    let minutes: Vec<f64> = study.times_s.iter().map(|t| t / S_PER_MIN).collect();
    let mut plot = LinePlot::new(
        format!(
            "Sun angle from each star-tracker boresight ({}, {})",
            s.name, a.name
        ),
        "time from ascending node [min]",
        "angle from boresight to Sun [deg]",
    );
    let styles = [
        LineStyle::Solid,
        LineStyle::Dashed,
        LineStyle::DashDot,
        LineStyle::Dotted,
    ];
    for (i, tr) in sc.trackers.iter().enumerate() {
        let c = study.case(&tr.name, &a.name, &s.name).expect("case");
        plot.push_series(
            Series::new(
                format!(
                    "{} (min {:.1} deg at {:.1} deg lat)",
                    tr.name,
                    rad_to_deg(c.min_sun.angle_rad),
                    rad_to_deg(c.min_sun.latitude_rad)
                ),
                minutes.clone(),
                c.sun_rad.iter().map(|x| rad_to_deg(*x)).collect(),
            )
            .with_style(styles[i % styles.len()]),
        );
    }
    let mut keepouts: Vec<f64> = sc
        .trackers
        .iter()
        .map(|t| rad_to_deg(t.sun_keepout_rad))
        .collect();
    keepouts.sort_by(f64::total_cmp);
    keepouts.dedup();
    for k in keepouts {
        plot.push_hline(HLine::new(k, format!("Sun keep-out {k:.0} deg")));
    }
    plot.with_y_range(0.0, 180.0)
}

/// Every file `adkit keepout --out DIR` writes: CSV time series and the
/// sun-angle figure as SVG and PNG.
pub fn keepout_files(
    sc: &Scenario,
    study: &KeepoutStudy,
) -> Result<Vec<OutputFile>, crate::plot::PlotError> {
    let mut files = keepout_csv(sc, study);
    let fig = sun_angle_figure(sc, study);
    files.push(OutputFile::text(
        "sun_angle.svg",
        crate::plot::render_svg(&fig, 1000, 560)?,
    ));
    files.push(OutputFile::binary(
        "sun_angle.png",
        crate::plot::render_png(&fig, 1000, 560)?,
    ));
    files.push(OutputFile::text(
        "keepout.json",
        serde_json::to_string_pretty(&keepout_json(sc, study)).expect("JSON values serialise")
            + "\n",
    ));
    Ok(files)
}

/// The placement search's best candidates.
pub fn placement_table(
    sc: &Scenario,
    best: &[adkit::keepout::placement::PlacementCandidate],
    grid_deg: f64,
) -> Table {
    let mut t = Table::new(
        format!(
            "Best star-tracker boresights on a {grid_deg} deg grid over {} attitude cases x {} seasons (Sun keep-out {:.0} deg, limb {:.0} deg)",
            sc.attitude_cases.len(),
            sc.seasons.len(),
            rad_to_deg(sc.trackers[0].sun_keepout_rad),
            rad_to_deg(sc.trackers[0].earth_limb_keepout_rad)
        ),
        &["rank", "boresight_body", "azimuth [deg]", "elevation [deg]", "worst Sun margin [deg]", "worst limb margin [deg]", "worst case"],
    );
    for (i, c) in best.iter().enumerate() {
        let b = c.boresight_body;
        t.row(vec![
            (i + 1).to_string(),
            format!("[{:.3}, {:.3}, {:.3}]", b.x, b.y, b.z),
            format!("{:.1}", rad_to_deg(c.azimuth_rad)),
            format!("{:.1}", rad_to_deg(c.elevation_rad)),
            format!("{:+.1}", rad_to_deg(c.worst_sun_margin_rad)),
            format!("{:+.1}", rad_to_deg(c.worst_limb_margin_rad)),
            format!("{} / {}", c.worst_case.attitude, c.worst_case.season),
        ]);
    }
    t.notes.push("A mirror-image pair (x -> -x) of any listed boresight has the same margins over full orbits.".into());
    t
}

/// JSON of the placement search.
pub fn placement_json(best: &[adkit::keepout::placement::PlacementCandidate]) -> Value {
    json!({"candidates": best.iter().map(|c| json!({
        "boresight_body": [c.boresight_body.x, c.boresight_body.y, c.boresight_body.z],
        "azimuth_deg": rad_to_deg(c.azimuth_rad),
        "elevation_deg": rad_to_deg(c.elevation_rad),
        "worst_sun_margin_deg": rad_to_deg(c.worst_sun_margin_rad),
        "worst_limb_margin_deg": rad_to_deg(c.worst_limb_margin_rad),
        "worst_attitude": c.worst_case.attitude,
        "worst_season": c.worst_case.season,
    })).collect::<Vec<_>>()})
}
