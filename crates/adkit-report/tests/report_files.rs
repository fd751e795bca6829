//! The report rendered in memory: hostile names stay inert in every output
//! context, the paper comparison appears only for the paper's setup, JSON
//! verdicts are numbers and CSV files start with their header.

use adkit::scenario::Scenario;
use adkit_report::plot::{LinePlot, Series};
use adkit_report::report::{report_files, McSection, ReportInputs};
use adkit_report::table::Table;
use adkit_report::OutputFile;

const IMG: &str = "x\"><img src=x onerror=alert(1)>";
const SCRIPT: &str = "</script><script>alert(1)</script>";

fn text(files: &[OutputFile], name: &str) -> String {
    let f = files
        .iter()
        .find(|f| f.name == name)
        .unwrap_or_else(|| panic!("no {name}"));
    String::from_utf8(f.bytes.clone()).unwrap()
}

/// The paper's scenario with every name replaced by a hostile one, as a
/// library user could build it (the scenario check would refuse these).
fn hostile() -> Scenario {
    let mut sc = Scenario::paper_default();
    sc.name = format!("{IMG} {SCRIPT} & 'q' | `b` # *e*\n\0 [l](javascript:x)");
    sc.keepout.step_s = 20.0;
    sc.covariance.duration_s = 2.0 * sc.orbit.period_s();
    sc.attitude_cases[1].name = format!("a{IMG}");
    sc.attitude_cases[2].name = "../../etc/passwd".into();
    sc.seasons[2].name = format!("w{SCRIPT}\0\n");
    sc.trackers[0].name = "=HYPERLINK(\"http://x\",\"y\")".into();
    sc.trackers[1].name = format!("-{IMG}|`");
    sc.covariance.cases[0].name = IMG.into();
    sc.covariance.cases[1].name = format!("{SCRIPT}|#");
    if let Some(m) = sc.mission.as_mut() {
        m.duration_s = 2.0 * 86_400.0;
    }
    sc
}

fn mc_section() -> McSection {
    let mut t = Table::new(format!("MC {IMG}"), &["state", "value"]);
    t.row(vec![SCRIPT.into(), IMG.into()]);
    t.notes.push(format!("# {IMG}"));
    McSection {
        json: serde_json::json!({"name": IMG}),
        tables: vec![t],
        figures: vec![(
            format!("mc_{IMG}"),
            LinePlot::new(IMG, SCRIPT, "y\0").with_series(Series::new(
                IMG,
                vec![0.0, 1.0],
                vec![0.0, 1.0],
            )),
        )],
        verdict: format!("- {IMG} {SCRIPT}"),
        csv: vec![],
    }
}

/// The tags of an HTML or SVG document, each with its quoted attribute
/// values removed (what is left is the tag name and attribute names).
fn tags_outside_quotes(doc: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = doc;
    while let Some(i) = rest.find('<') {
        let after = &rest[i + 1..];
        let end = after.find('>').expect("every tag is closed");
        let tag = &after[..end];
        let mut bare = String::new();
        let mut quoted = false;
        for c in tag.chars() {
            if c == '"' {
                quoted = !quoted;
            } else if !quoted {
                bare.push(c);
            }
        }
        assert!(!quoted, "unbalanced quotes in <{tag}>");
        out.push(bare);
        rest = &after[end + 1..];
    }
    out
}

fn tag_name(bare: &str) -> String {
    bare.trim_start_matches(['/', '!', '?'])
        .split(|c: char| c.is_whitespace() || c == '/')
        .next()
        .unwrap_or("")
        .to_ascii_lowercase()
}

fn assert_markup_inert(what: &str, doc: &str) {
    assert!(!doc.contains('\0'), "{what}: NUL");
    for bare in tags_outside_quotes(doc) {
        let name = tag_name(&bare);
        assert!(
            !["img", "script", "iframe", "a", "object"].contains(&name.as_str()),
            "{what}: <{bare}>"
        );
        let low = bare.to_ascii_lowercase();
        assert!(
            !low.contains("onerror") && !low.contains("src=") && !low.contains("alert"),
            "{what}: injected attribute in <{bare}>"
        );
    }
}

/// Fields of one CSV line (RFC 4180 quoting).
fn csv_fields(line: &str) -> Vec<String> {
    let mut out = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                chars.next();
                out.last_mut().unwrap().push('"');
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(String::new()),
            c => out.last_mut().unwrap().push(c),
        }
    }
    assert!(!quoted, "unterminated quote: {line}");
    out
}

#[test]
fn hostile_names_are_inert_in_every_output() {
    let sc = hostile();
    let keepout = adkit::study::keepout::analyse(&sc);
    let covariance = adkit::study::covariance::analyse(&sc).unwrap();
    let mission = adkit::study::mission::analyse(&sc).unwrap();
    let mc = mc_section();
    let document = format!("name = \"{IMG}\"\n# {SCRIPT}\n");
    // The placement with its sky maps (a coarse search keeps it quick).
    let placement =
        adkit::study::placement::place(&sc, adkit::study::placement::Method::Optimise, 30.0, true);
    // The side-by-side section too, under the hostile season's Sun.
    let mut asked = sc.clone();
    asked.report_baseline = adkit::scenario::ReportBaseline::Kompsat;
    asked.two_axis.season = 2;
    let baseline = adkit::study::baseline::compare(&asked, &covariance)
        .unwrap()
        .unwrap();
    assert!(baseline.season.contains(SCRIPT));
    let inputs = ReportInputs {
        sc: &sc,
        document: &document,
        keepout: &keepout,
        covariance: &covariance,
        placement: Some(&placement),
        montecarlo: Some(&mc),
        mission: Some((
            &mission,
            adkit::study::covariance::assumed_outage_case(&sc).map(|i| &covariance[i]),
        )),
        sweep: None,
        baseline: Some(&baseline),
    };
    let files = report_files(&inputs).unwrap();

    // File names: the safe set, nothing hidden, no folders.
    for f in &files {
        assert!(
            f.name.starts_with(|c: char| c.is_ascii_alphanumeric())
                && f.name.len() <= 200
                && f.name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "._+-".contains(c)),
            "unsafe file name {:?}",
            f.name
        );
    }

    // HTML: text, attributes, ids and the inline SVG.
    let html = text(&files, "index.html");
    assert_markup_inert("index.html", &html);
    assert!(!html.contains("<img") && !html.contains("<script") && !html.contains("</script"));
    assert!(
        html.contains("x&quot;&gt;&lt;img src=x onerror=alert(1)&gt;"),
        "the name is shown, escaped"
    );
    // Every id is one token (no quote or space could have ended it).
    for part in html.split(" id=\"").skip(1) {
        let id = &part[..part.find('"').unwrap()];
        assert!(!id.contains([' ', '<', '>', '\'']), "id {id:?}");
    }

    // SVG files from plotters.
    for f in files.iter().filter(|f| f.name.ends_with(".svg")) {
        let svg = String::from_utf8(f.bytes.clone()).unwrap();
        assert_markup_inert(&f.name, &svg);
        assert!(
            !svg.chars().any(|c| c.is_control() && c != '\n'),
            "{}",
            f.name
        );
    }

    // Markdown: no raw HTML, no link, tables keep their shape.
    let full_md = text(&files, "report.md");
    assert!(!full_md.contains('\0'));
    // Fenced code blocks (the mission summary) are verbatim: set them
    // aside after checking that nothing inside can close the fence.
    let mut md = String::new();
    let mut fence: Option<&str> = None;
    for l in full_md.lines() {
        match fence {
            None if l.starts_with("```") => fence = Some(l),
            None => {
                md.push_str(l);
                md.push('\n');
            }
            Some(f) if l == f => fence = None,
            Some(f) => assert!(!l.starts_with(f), "closes the fence early: {l}"),
        }
    }
    assert!(fence.is_none(), "unclosed code block");
    assert!(!md.contains("<img") && !md.contains("<script") && !md.contains("</script"));
    assert!(
        md.contains("\\](javascript") && !md.replace("\\]", "").contains("](javascript"),
        "no link forms"
    );
    assert!(md.starts_with("# adkit design report: ") && md.lines().next().unwrap().len() > 40);
    assert!(!md
        .lines()
        .any(|l| l.starts_with("# ") && !l.starts_with("# adkit")));
    assert!(
        !md.lines().any(|l| l.starts_with("- ")),
        "no list was injected"
    );
    let mut in_table = None;
    for l in md.lines() {
        if l.starts_with('|') {
            let cells = l.replace("\\|", "").matches('|').count();
            let want = *in_table.get_or_insert(cells);
            assert_eq!(cells, want, "table row shape: {l}");
        } else {
            in_table = None;
        }
    }

    // CSV: the header first, one field per column, formulas neutralised.
    let mut csvs = 0;
    for f in files.iter().filter(|f| f.name.ends_with(".csv")) {
        csvs += 1;
        let csv = String::from_utf8(f.bytes.clone()).unwrap();
        let mut lines = csv.lines();
        let header = csv_fields(lines.next().unwrap());
        // Time series; the placement's candidate sets are ranked.
        let first = if f.name == "placement_candidates.csv" {
            "rank"
        } else {
            "time_s"
        };
        assert_eq!(header[0], first, "{}", f.name);
        let row = csv_fields(lines.next().unwrap());
        assert_eq!(header.len(), row.len(), "{}", f.name);
        for h in &header {
            assert!(!h.starts_with(['=', '+', '-', '@']), "{}: {h}", f.name);
        }
        let meta = text(&files, &format!("{}.json", f.name));
        let m: serde_json::Value = serde_json::from_str(&meta).unwrap();
        assert_eq!(m["columns"].as_array().unwrap().len(), header.len());
    }
    assert!(csvs > 3);
    let ko = files
        .iter()
        .find(|f| f.name.starts_with("keepout_"))
        .unwrap();
    let first = String::from_utf8(ko.bytes.clone()).unwrap();
    assert!(
        first.lines().next().unwrap().contains(",\"'=HYPERLINK("),
        "{}",
        first.lines().next().unwrap()
    );

    // JSON keeps the names exactly (serde escapes them).
    let v: serde_json::Value = serde_json::from_str(&text(&files, "results.json")).unwrap();
    assert_eq!(v["scenario"], sc.name);
    assert_eq!(v["covariance"]["cases"][0]["name"], IMG);

    // Not the paper's setup: no paper comparison anywhere.
    assert!(v["reference_comparison"].is_null());
    for f in ["index.html", "report.md", "results.json"] {
        assert!(
            !text(&files, f).to_lowercase().contains("paper"),
            "{f} mentions the paper"
        );
    }
}

#[test]
fn the_paper_setup_has_the_comparison_and_numeric_verdicts() {
    let sc = Scenario::paper_default();
    assert!(adkit::study::is_paper_study(&sc));
    let keepout = adkit::study::keepout::analyse(&sc);
    let covariance = adkit::study::covariance::analyse(&sc).unwrap();
    let baseline = adkit::study::baseline::compare(&sc, &covariance)
        .unwrap()
        .expect("the paper's scenario asks for the KOMPSAT baseline");
    let inputs = ReportInputs {
        sc: &sc,
        document: adkit::scenario::DEFAULT_SCENARIO_TOML,
        keepout: &keepout,
        covariance: &covariance,
        placement: None,
        montecarlo: None,
        mission: None,
        sweep: None,
        baseline: Some(&baseline),
    };
    let files = report_files(&inputs).unwrap();
    let html = text(&files, "index.html");
    check_baseline_section(&files, &baseline);
    assert!(html.contains("<h2 id=\"paper\">Comparison with the paper</h2>"));
    assert!(text(&files, "report.md").contains("## Comparison with the paper"));
    let v: serde_json::Value = serde_json::from_str(&text(&files, "results.json")).unwrap();
    assert_eq!(
        v["reference_comparison"],
        adkit_report::report::PAPER_REFERENCE
    );

    let verdicts = v["verdicts"].as_array().unwrap();
    assert!(verdicts.len() >= 10);
    for x in verdicts {
        let o = x.as_object().unwrap();
        let unit = ["deg", "arcsec_3sigma", "deg_per_hr_3sigma", "heads", "s"]
            .into_iter()
            .find(|u| o.contains_key(&format!("required_{u}")))
            .unwrap_or_else(|| panic!("no required_<unit>: {x}"));
        let num = |k: &str| o[&format!("{k}_{unit}")].as_f64().unwrap();
        let (req, ach, margin) = (num("required"), num("achieved"), num("margin"));
        let at_least = match o["limit"].as_str().unwrap() {
            "at_least" => true,
            "at_most" => false,
            l => panic!("limit {l}"),
        };
        let want = if at_least { ach - req } else { req - ach };
        assert!((margin - want).abs() < 1e-9, "{x}");
        assert_eq!(o["pass"].as_bool().unwrap(), margin >= 0.0, "{x}");
        // No number hides in a string any more.
        for (k, val) in o {
            if let Some(s) = val.as_str() {
                assert!(
                    !s.contains(" deg") && !s.contains("arcsec") && !s.contains('≥'),
                    "{k} = {s}"
                );
            }
        }
    }
    // The headline: the k-of-n availability (here every head) fails.
    assert_eq!(verdicts[0]["requirement"], "Trackers available, 2 of 2");
    assert_eq!(verdicts[0]["pass"], false);
    // The Sun keep-out of ST1 fails by 5.4 deg in roll+30 / winter.
    let st1 = &verdicts[1];
    assert_eq!(st1["requirement"], "ST1 Sun keep-out");
    assert!(
        (st1["margin_deg"].as_f64().unwrap() + 5.366).abs() < 0.01,
        "{st1}"
    );
    assert_eq!(st1["worst_case"], "roll+30 / winter");

    // A study that differs from the paper's is not compared with it.
    let mut other = sc.clone();
    other.covariance.duration_s *= 0.5;
    assert!(!adkit::study::is_paper_study(&other));
    let mut renamed = sc.clone();
    renamed.name = "my title".into();
    renamed.montecarlo.runs = 7;
    assert!(adkit::study::is_paper_study(&renamed));
}

/// The rows of the HTML table with id `id`, as cell texts.
fn html_rows(html: &str, id: &str) -> Vec<Vec<String>> {
    let start = html
        .find(&format!("id=\"{id}\""))
        .unwrap_or_else(|| panic!("no table {id}"));
    let body = &html[start..];
    let body = &body[body.find("<tbody>").unwrap() + 7..body.find("</tbody>").unwrap()];
    body.split("<tr>")
        .filter(|r| !r.is_empty())
        .map(|r| {
            r.split("<td>")
                .skip(1)
                .map(|c| c.split("</td>").next().unwrap().to_string())
                .collect()
        })
        .collect()
}

/// The side-by-side section parses back to the comparison's numbers, and
/// its JSON ratios are its JSON figures' quotients.
fn check_baseline_section(
    files: &[adkit_report::OutputFile],
    b: &adkit::study::baseline::BaselineComparison,
) {
    use adkit::units::{rad_per_s_to_deg_per_hr, rad_to_arcsec, rad_to_deg};
    let html = text(files, "index.html");
    assert!(html.contains("<h2 id=\"baseline\">"));
    assert!(text(files, "report.md").contains("## Star trackers against the conventional baseline"));
    let rows = html_rows(&html, "baseline-table");
    let per_axis = 1 + b.designs.len();
    assert_eq!(rows.len(), 3 * per_axis);
    let close = |cell: &str, want: f64, digits: i32| {
        let got: f64 = cell
            .parse()
            .unwrap_or_else(|_| panic!("not a number: {cell}"));
        assert!(
            (got - want).abs() <= 0.5 * 10f64.powi(-digits) * 1.000001,
            "{cell} against {want}"
        );
    };
    for (axis, chunk) in rows.chunks(per_axis).enumerate() {
        let sigmas = std::iter::once((&b.baseline_sigma, None))
            .chain(b.designs.iter().map(|d| (&d.sigma, Some(d))));
        for (row, (s, d)) in chunk.iter().zip(sigmas) {
            assert_eq!(row.len(), 7, "{row:?}");
            assert_eq!(row[0], ["roll", "pitch", "yaw"][axis]);
            close(&row[2], rad_to_arcsec(3.0 * s.attitude_rad[axis]), 2);
            close(&row[3], rad_to_deg(3.0 * s.attitude_rad[axis]), 4);
            close(
                &row[4],
                rad_per_s_to_deg_per_hr(3.0 * s.bias_rad_per_s[axis]),
                4,
            );
            if let Some(d) = d {
                // The ratio as printed, from the printed figures' sources.
                let want = b.baseline_sigma.attitude_rad[axis] / s.attitude_rad[axis];
                close(&row[5], want, 1);
                let want = b.baseline_sigma.bias_rad_per_s[axis] / s.bias_rad_per_s[axis];
                close(&row[6], want, 1);
                assert!(row[1].contains(&d.case));
            } else {
                // The baseline's own row: no ratio against itself.
                assert_eq!((row[5].as_str(), row[6].as_str()), ("", ""), "{row:?}");
            }
        }
    }
    // The Markdown table too: each baseline row ends in two empty cells,
    // each design row in two numbers.
    let md = text(files, "report.md");
    let section = &md[md
        .find("## Star trackers against the conventional baseline")
        .unwrap()..];
    let section = &section[..section[3..].find("\n## ").map_or(section.len(), |k| k + 3)];
    let is_design = |cell: &str| cell.starts_with("star trackers, case");
    let md_rows: Vec<Vec<&str>> = section
        .lines()
        .filter(|l| l.starts_with("| roll") || l.starts_with("| pitch") || l.starts_with("| yaw"))
        .map(|l| l.trim_matches('|').split('|').map(str::trim).collect())
        .collect();
    assert_eq!(md_rows.len(), 3 * per_axis, "{section}");
    for r in &md_rows {
        assert_eq!(r.len(), 7, "{r:?}");
        if !is_design(r[1]) {
            assert_eq!((r[5], r[6]), ("", ""), "{r:?}");
        } else {
            assert!(
                r[5].parse::<f64>().is_ok() && r[6].parse::<f64>().is_ok(),
                "{r:?}"
            );
        }
    }
    assert_eq!(
        md_rows.iter().filter(|r| !is_design(r[1])).count(),
        3,
        "one baseline row per axis"
    );
    let v: serde_json::Value = serde_json::from_str(&text(files, "results.json")).unwrap();
    let j = &v["baseline_comparison"];
    assert_eq!(j["baseline"], "kompsat");
    // No ratio of the baseline against itself in the JSON either.
    let keys: Vec<&String> = j["baseline_figures"].as_object().unwrap().keys().collect();
    assert!(keys.iter().all(|k| !k.contains("ratio")), "{keys:?}");
    let base = |k: &str, i: usize| j["baseline_figures"][k][i].as_f64().unwrap();
    for d in j["designs"].as_array().unwrap() {
        for i in 0..3 {
            let a = base("attitude_knowledge_arcsec_3sigma", i)
                / d["attitude_knowledge_arcsec_3sigma"][i].as_f64().unwrap();
            let r = d["attitude_ratio_baseline_over_design"][i]
                .as_f64()
                .unwrap();
            assert!((a / r - 1.0).abs() < 1e-12, "{a} {r}");
            let a = base("drift_deg_per_hr_3sigma", i)
                / d["drift_deg_per_hr_3sigma"][i].as_f64().unwrap();
            let r = d["drift_ratio_baseline_over_design"][i].as_f64().unwrap();
            assert!((a / r - 1.0).abs() < 1e-12, "{a} {r}");
        }
    }
}

#[test]
fn the_report_lists_carried_states_and_only_then() {
    use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
    let sets: Vec<String> = [
        "covariance.orbits=1",
        "keepout.step_s=30",
        "gyro.scale_factor_ppm_3sigma=300",
        "filter.estimate.gyro_scale_factor=\"estimate\"",
    ]
    .map(String::from)
    .into();
    let sc = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets)
        .unwrap()
        .scenario;
    let keepout = adkit::study::keepout::analyse(&sc);
    let covariance = adkit::study::covariance::analyse(&sc).unwrap();
    let files = |cov: &[adkit::covariance::CaseResult]| {
        report_files(&ReportInputs {
            sc: &sc,
            document: "",
            keepout: &keepout,
            covariance: cov,
            placement: None,
            montecarlo: None,
            mission: None,
            sweep: None,
            baseline: None,
        })
        .unwrap()
    };
    let html = text(&files(&covariance), "index.html");
    for c in &covariance {
        assert_eq!(c.result.estimated.len(), 3);
        let rows = html_rows(&html, &format!("estimated-{}", c.name));
        assert_eq!(rows.len(), 3);
        for (row, s) in rows.iter().zip(&c.result.estimated) {
            assert_eq!(row[0], s.name);
            assert_eq!(row[2], "ppm");
            // Prior 3σ is the truth's 300 ppm, as printed.
            assert_eq!(row[3], "300.000");
            let filter: f64 = row[4].parse().unwrap();
            assert!((filter - 3e6 * s.filter_sigma).abs() <= 5e-4, "{row:?}");
        }
    }
    // The same cases with nothing carried: no table.
    let mut plain = covariance.clone();
    for c in &mut plain {
        c.result.estimated.clear();
    }
    assert!(!text(&files(&plain), "index.html").contains("id=\"estimated-"));
}
