//! The whole-set placement: text, JSON, the candidates CSV and the sky-map
//! figures.

use adkit::keepout::placement::objective::{body_to_az_el, SkyMap, WorstAt};
use adkit::scenario::Scenario;
use adkit::study::placement::{Method, SetPlacement};
use adkit::units::rad_to_deg;
use nalgebra::Vector3;
use serde_json::{json, Value};

use crate::escape::{csv_field, file_part};
use crate::plot::{render_skymap_png, render_skymap_svg, Marker, Outline, PlotError, SkyMapPlot};
use crate::table::Table;
use crate::OutputFile;

/// Sky-map image size, pixels.
const MAP_SIZE: (u32, u32) = (1100, 600);

fn method_line(p: &SetPlacement) -> String {
    match p.method {
        Method::Optimise => format!(
            "optimiser: coarse Fibonacci sphere every {:.1} deg, then Nelder-Mead of all heads together",
            rad_to_deg(p.spacing_rad)
        ),
        Method::Grid => format!(
            "grid: today's single-boresight grid every {:.1} deg, its ranking combined into sets",
            rad_to_deg(p.spacing_rad)
        ),
    }
}

fn moon_line(p: &SetPlacement) -> String {
    use adkit::study::placement::MoonSource;
    match p.moon {
        (Some(b), src) => format!(
            "Moon: anywhere within |declination| <= {:.2} deg ({}), radius {:.3} deg, for heads with a Moon keep-out; one Moon at a time",
            rad_to_deg(b.declination_max_rad),
            if src == MoonSource::Mission {
                "the [mission]'s real Moon over its span, plus parallax"
            } else {
                "no dates: obliquity + the Moon's inclination, plus parallax"
            },
            rad_to_deg(b.angular_radius_rad)
        ),
        (None, _) => "Moon: no tracker has a Moon keep-out".into(),
    }
}

fn at_text(w: &WorstAt) -> String {
    format!("{} / {}, t = {:.0} s", w.attitude, w.season, w.t_s)
}

fn at_json(w: &WorstAt) -> Value {
    json!({"attitude": w.attitude, "season": w.season, "t_s": w.t_s})
}

fn az_el_deg(b: &Vector3<f64>) -> (f64, f64) {
    let (a, e) = body_to_az_el(b);
    (rad_to_deg(a), rad_to_deg(e))
}

/// The text of `adkit placement`.
pub fn set_placement_text(sc: &Scenario, p: &SetPlacement, top: usize) -> String {
    let c = &p.chosen;
    let n = c.heads.len();
    let mut s = format!(
        "Whole-set star-tracker placement: {} heads, at least {} available, over {} attitude cases x {} seasons, one orbit sampled every {:.0} s\n{}\n{}\n{}\n",
        n,
        c.k,
        sc.attitude_cases.len(),
        sc.seasons.len(),
        p.step_s,
        crate::orbit_line(sc),
        method_line(p),
        moon_line(p),
    );
    match sc.requirements.available_separation_min_rad {
        Some(m) => s.push_str(&format!(
            "Separation: every pair of heads at least {:.1} deg apart\n",
            rad_to_deg(m)
        )),
        None if n > 1 => s.push_str("Separation: none required (requirements.available_separation_min_deg absent), so heads with the same keep-outs may coincide; nearly parallel heads give poor knowledge about their common boresight\n"),
        None => {}
    }
    s.push_str(&format!(
        "\nSet worst {k}-of-{n} margin: {:+.2} deg at {}{}\n  without the Moon: {:+.2} deg at {}\n  constraints: {}\n\n",
        rad_to_deg(c.set_worst.value_rad),
        at_text(&c.set_worst),
        if p.moon.0.is_some() { " (Moon band included)" } else { "" },
        rad_to_deg(c.set_worst_without_moon.value_rad),
        at_text(&c.set_worst_without_moon),
        if c.score.feasible() {
            "all met".to_string()
        } else {
            format!(
                "violated by {:.2} deg in total",
                rad_to_deg(c.score.violation_rad)
            )
        },
        k = c.k,
    ));
    let mut t = Table::new(
        "Chosen boresights and each head's worst margin (its own keep-outs)",
        &[
            "head",
            "boresight_body",
            "azimuth [deg]",
            "elevation [deg]",
            "Sun [deg]",
            "where",
            "Earth limb [deg]",
            "where",
            "Moon band [deg]",
            "where",
        ],
    );
    for h in &c.heads {
        let b = h.boresight_body;
        let (az, el) = az_el_deg(&b);
        let (mv, mw) = match &h.moon {
            Some(m) => (format!("{:+.2}", rad_to_deg(m.value_rad)), at_text(m)),
            None => ("-".into(), "-".into()),
        };
        t.row(vec![
            h.name.clone(),
            format!("[{:.4}, {:.4}, {:.4}]", b.x, b.y, b.z),
            format!("{az:.2}"),
            format!("{el:.2}"),
            format!("{:+.2}", rad_to_deg(h.sun.value_rad)),
            at_text(&h.sun),
            format!("{:+.2}", rad_to_deg(h.earth_limb.value_rad)),
            at_text(&h.earth_limb),
            mv,
            mw,
        ]);
    }
    t.notes.push("Azimuth in the body x-y plane from +x toward +y; elevation toward +z. Times from the ascending node. The Moon-band margin is a head's worst alone; the set margin counts one Moon at a time.".into());
    s.push_str(&t.to_text());
    let mut sep = Table::new("Pairwise separations", &["heads", "separation [deg]"]);
    for (i, j, a) in &c.separations_rad {
        sep.row(vec![
            format!("{}-{}", c.heads[*i].name, c.heads[*j].name),
            format!("{:.2}", rad_to_deg(*a)),
        ]);
    }
    if !sep.rows.is_empty() {
        s.push('\n');
        s.push_str(&sep.to_text());
    }
    if !p.obstructions.is_empty() {
        let mut headers = vec!["head".to_string()];
        headers.extend(
            p.obstructions
                .iter()
                .map(|o| format!("{} clearance [deg]", o.name)),
        );
        let mut ob = Table {
            title: "Obstruction clearances (angle outside each cone)".into(),
            headers,
            ..Table::default()
        };
        for h in &c.heads {
            let mut row = vec![h.name.clone()];
            row.extend(
                h.obstruction_clearances_rad
                    .iter()
                    .map(|v| format!("{:+.2}", rad_to_deg(*v))),
            );
            ob.row(row);
        }
        s.push('\n');
        s.push_str(&ob.to_text());
    }
    let mut cand = Table::new(
        format!(
            "Best candidate sets ({} whole-set and {} single-head evaluations)",
            p.search.set_evaluations, p.search.head_evaluations
        ),
        &[
            "rank",
            "stage",
            "set margin [deg]",
            "without Moon [deg]",
            "violation [deg]",
            "boresights az/el [deg]",
        ],
    );
    for (r, cd) in p.search.candidates.iter().take(top).enumerate() {
        cand.row(vec![
            (r + 1).to_string(),
            cd.stage.as_str().into(),
            format!("{:+.2}", rad_to_deg(cd.score.margin_rad)),
            format!("{:+.2}", rad_to_deg(cd.score.margin_without_moon_rad)),
            format!("{:.2}", rad_to_deg(cd.score.violation_rad)),
            cd.boresights_body
                .iter()
                .map(|b| {
                    let (a, e) = az_el_deg(b);
                    format!("{a:.1}/{e:.1}")
                })
                .collect::<Vec<_>>()
                .join(" "),
        ]);
    }
    cand.notes.push("Ranked by constraint violation, then the set margin, then the margin without the Moon (with every head required, the Moon band gives every set the same first margin).".into());
    s.push('\n');
    s.push_str(&cand.to_text());
    s
}

/// The JSON of `adkit placement --json` (and `placement.json`).
pub fn set_placement_json(sc: &Scenario, p: &SetPlacement, top: usize) -> Value {
    let c = &p.chosen;
    let heads: Vec<Value> = c
        .heads
        .iter()
        .map(|h| {
            let b = h.boresight_body;
            let (az, el) = az_el_deg(&b);
            let clear: serde_json::Map<String, Value> = p
                .obstructions
                .iter()
                .zip(&h.obstruction_clearances_rad)
                .map(|(o, v)| (o.name.clone(), json!(rad_to_deg(*v))))
                .collect();
            json!({
                "name": h.name,
                "boresight_body": [b.x, b.y, b.z],
                "azimuth_deg": az,
                "elevation_deg": el,
                "worst_sun_margin_deg": rad_to_deg(h.sun.value_rad),
                "worst_sun": at_json(&h.sun),
                "worst_earth_limb_margin_deg": rad_to_deg(h.earth_limb.value_rad),
                "worst_earth_limb": at_json(&h.earth_limb),
                "worst_moon_band_margin_deg": h.moon.as_ref().map(|m| rad_to_deg(m.value_rad)),
                "worst_moon_band": h.moon.as_ref().map(at_json),
                "obstruction_clearances_deg": clear,
            })
        })
        .collect();
    let candidates: Vec<Value> = p
        .search
        .candidates
        .iter()
        .take(top)
        .map(|cd| {
            json!({
                "stage": cd.stage.as_str(),
                "set_margin_deg": rad_to_deg(cd.score.margin_rad),
                "set_margin_without_moon_deg": rad_to_deg(cd.score.margin_without_moon_rad),
                "constraint_violation_deg": rad_to_deg(cd.score.violation_rad),
                "boresights_body": cd.boresights_body.iter().map(|b| json!([b.x, b.y, b.z])).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "method": p.method.as_str(),
        "spacing_deg": rad_to_deg(p.spacing_rad),
        "step_s": p.step_s,
        "attitude_cases": sc.attitude_cases.len(),
        "seasons": sc.seasons.len(),
        "trackers_available_min": c.k,
        "separation_min_deg": sc.requirements.available_separation_min_rad.map(rad_to_deg),
        "moon": p.moon.0.map(|b| json!({
            "source": p.moon.1.as_str(),
            "declination_max_deg": rad_to_deg(b.declination_max_rad),
            "angular_radius_deg": rad_to_deg(b.angular_radius_rad),
        })),
        "set": {
            "margin_deg": rad_to_deg(c.set_worst.value_rad),
            "worst": at_json(&c.set_worst),
            "margin_without_moon_deg": rad_to_deg(c.set_worst_without_moon.value_rad),
            "worst_without_moon": at_json(&c.set_worst_without_moon),
            "feasible": c.score.feasible(),
            "constraint_violation_deg": rad_to_deg(c.score.violation_rad),
        },
        "heads": heads,
        "separations": c.separations_rad.iter().map(|(i, j, a)| json!({
            "heads": [c.heads[*i].name, c.heads[*j].name],
            "separation_deg": rad_to_deg(*a),
        })).collect::<Vec<_>>(),
        "set_evaluations": p.search.set_evaluations,
        "head_evaluations": p.search.head_evaluations,
        "candidates": candidates,
    })
}

/// `placement_candidates.csv` (every candidate set, one row per head) and
/// its metadata sidecar.
pub fn candidates_csv(sc: &Scenario, p: &SetPlacement) -> Vec<OutputFile> {
    const HEADER: &str = "rank,stage,set_margin_deg,set_margin_without_moon_deg,constraint_violation_deg,head,x_body,y_body,z_body,azimuth_deg,elevation_deg";
    let mut s = format!("{HEADER}\n");
    let mut rows = 0;
    for (r, cd) in p.search.candidates.iter().enumerate() {
        for (tr, b) in sc.trackers.iter().zip(&cd.boresights_body) {
            let (az, el) = az_el_deg(b);
            s.push_str(&format!(
                "{},{},{:?},{:?},{:?},{},{:?},{:?},{:?},{:?},{:?}\n",
                r + 1,
                cd.stage.as_str(),
                rad_to_deg(cd.score.margin_rad),
                rad_to_deg(cd.score.margin_without_moon_rad),
                rad_to_deg(cd.score.violation_rad),
                csv_field(&tr.name),
                b.x,
                b.y,
                b.z,
                az,
                el
            ));
            rows += 1;
        }
    }
    let header: Vec<String> = HEADER.split(',').map(String::from).collect();
    vec![
        crate::table::csv_metadata(
            "placement_candidates.csv",
            &header,
            rows,
            "adkit whole-set placement: every candidate set (rank 1 is the chosen one), one row per head; boresights in the body frame; margins are the worst over every attitude case and season",
        ),
        OutputFile::text("placement_candidates.csv", s),
    ]
}

/// The boundary of a cone of `half_rad` about `axis`, as azimuth/elevation
/// points in degrees, broken (NaN) where it wraps in azimuth.
fn cone_outline(axis: &Vector3<f64>, half_rad: f64) -> Vec<(f64, f64)> {
    let a = axis.normalize();
    let helper = if a.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = a.cross(&helper).normalize();
    let e2 = a.cross(&e1);
    let mut pts: Vec<(f64, f64)> = Vec::new();
    let steps = 240;
    for k in 0..=steps {
        let phi = std::f64::consts::TAU * k as f64 / steps as f64;
        let v = a * half_rad.cos() + (e1 * phi.cos() + e2 * phi.sin()) * half_rad.sin();
        let p = az_el_deg(&v);
        if let Some(last) = pts.last() {
            if (p.0 - last.0).abs() > 180.0 {
                pts.push((f64::NAN, f64::NAN));
            }
        }
        pts.push(p);
    }
    pts
}

/// One head's sky map as a heat map: the map's worst margin in degrees,
/// the chosen boresights marked, the obstruction cones outlined, the zero
/// contour drawn.
pub fn sky_map_figure(sc: &Scenario, p: &SetPlacement, map: &SkyMap) -> SkyMapPlot {
    SkyMapPlot {
        title: format!(
            "Sky map: worst Sun/Earth-limb margin of one head with {}'s keep-outs, {} attitude cases x {} seasons",
            map.head,
            sc.attitude_cases.len(),
            sc.seasons.len()
        ),
        x_label: "body azimuth from +x toward +y [deg]".into(),
        y_label: "body elevation toward +z [deg]".into(),
        value_label: "worst margin [deg]".into(),
        xs: map.azimuth_rad.iter().map(|v| rad_to_deg(*v)).collect(),
        ys: map.elevation_rad.iter().map(|v| rad_to_deg(*v)).collect(),
        values: map.margin_rad.iter().map(|v| rad_to_deg(*v)).collect(),
        zero_contour: true,
        markers: p
            .chosen
            .heads
            .iter()
            .map(|h| {
                let (x, y) = az_el_deg(&h.boresight_body);
                Marker {
                    x,
                    y,
                    label: h.name.clone(),
                }
            })
            .collect(),
        outlines: p
            .obstructions
            .iter()
            .map(|o| Outline {
                label: o.name.clone(),
                points: cone_outline(&o.direction_body, o.half_angle_rad),
            })
            .collect(),
    }
}

/// The sky-map file stem of a head.
pub fn sky_map_stem(head: &str) -> String {
    format!("skymap_{}", file_part(head))
}

/// Every file of `adkit placement --out`: `placement.json`, the candidates
/// CSV and each head's sky map (SVG and PNG).
pub fn placement_files(
    sc: &Scenario,
    p: &SetPlacement,
    top: usize,
) -> Result<Vec<OutputFile>, PlotError> {
    let mut files = vec![OutputFile::text(
        "placement.json",
        serde_json::to_string_pretty(&set_placement_json(sc, p, top)).expect("JSON") + "\n",
    )];
    files.extend(candidates_csv(sc, p));
    files.extend(sky_map_files(sc, p)?);
    Ok(files)
}

/// Each head's sky map, SVG and PNG.
pub fn sky_map_files(sc: &Scenario, p: &SetPlacement) -> Result<Vec<OutputFile>, PlotError> {
    let mut files = Vec::new();
    for m in &p.sky_maps {
        let fig = sky_map_figure(sc, p, m);
        let stem = sky_map_stem(&m.head);
        files.push(OutputFile::text(
            format!("{stem}.svg"),
            render_skymap_svg(&fig, MAP_SIZE.0, MAP_SIZE.1)?,
        ));
        files.push(OutputFile::binary(
            format!("{stem}.png"),
            render_skymap_png(&fig, MAP_SIZE.0, MAP_SIZE.1)?,
        ));
    }
    Ok(files)
}

/// The report's placement tables: the chosen set and the head table.
pub fn placement_tables(p: &SetPlacement) -> Vec<Table> {
    let c = &p.chosen;
    let mut set = Table::new(
        format!(
            "Whole-set placement ({}): worst {}-of-{} margin",
            p.method.as_str(),
            c.k,
            c.heads.len()
        ),
        &["quantity", "value [deg]", "where"],
    );
    set.row(vec![
        "set margin, Moon band included".into(),
        format!("{:+.2}", rad_to_deg(c.set_worst.value_rad)),
        at_text(&c.set_worst),
    ]);
    set.row(vec![
        "set margin without the Moon".into(),
        format!("{:+.2}", rad_to_deg(c.set_worst_without_moon.value_rad)),
        at_text(&c.set_worst_without_moon),
    ]);
    for (i, j, a) in &c.separations_rad {
        set.row(vec![
            format!("separation {}-{}", c.heads[*i].name, c.heads[*j].name),
            format!("{:.2}", rad_to_deg(*a)),
            String::new(),
        ]);
    }
    for h in &c.heads {
        for (o, v) in p.obstructions.iter().zip(&h.obstruction_clearances_rad) {
            set.row(vec![
                format!("{} clearance of {}", h.name, o.name),
                format!("{:+.2}", rad_to_deg(*v)),
                String::new(),
            ]);
        }
    }
    set.notes.push(moon_line(p));
    let mut heads = Table::new(
        "Chosen boresights (body frame) and each head's worst margins",
        &[
            "head",
            "boresight_body",
            "azimuth [deg]",
            "elevation [deg]",
            "Sun [deg]",
            "Earth limb [deg]",
            "Moon band [deg]",
        ],
    );
    for h in &c.heads {
        let b = h.boresight_body;
        let (az, el) = az_el_deg(&b);
        heads.row(vec![
            h.name.clone(),
            format!("[{:.4}, {:.4}, {:.4}]", b.x, b.y, b.z),
            format!("{az:.2}"),
            format!("{el:.2}"),
            format!("{:+.2}", rad_to_deg(h.sun.value_rad)),
            format!("{:+.2}", rad_to_deg(h.earth_limb.value_rad)),
            h.moon
                .as_ref()
                .map_or("-".into(), |m| format!("{:+.2}", rad_to_deg(m.value_rad))),
        ]);
    }
    vec![set, heads]
}
