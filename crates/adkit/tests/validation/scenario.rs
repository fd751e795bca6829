//! Scenario loading, overrides and validation errors.

use adkit::scenario::{load_scenario, ScenarioError, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};

fn load(text: &str, sets: &[&str]) -> Result<adkit::scenario::LoadedScenario, ScenarioError> {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    load_scenario("s.toml", text, &sets)
}

fn err(text: &str, sets: &[&str]) -> String {
    load(text, sets).expect_err("should fail").to_string()
}

#[test]
fn default_loads_and_has_the_papers_cases() {
    let l = load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap();
    let s = l.scenario;
    let names: Vec<_> = s.attitude_cases.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(
        names,
        ["nominal", "roll+30", "roll-30", "pitch+30", "pitch-30"]
    );
    let seasons: Vec<_> = s.seasons.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(seasons, ["equinox", "summer", "winter"]);
    assert_eq!(s.trackers.len(), 2);
    // Boresights are normalised on load.
    assert!((s.trackers[0].boresight_body.norm() - 1.0).abs() < 1e-15);
    assert_eq!(
        l.document, DEFAULT_SCENARIO_TOML,
        "no overrides: the document is the file"
    );
}

#[test]
fn overrides_apply_and_keep_comments() {
    let l = load(
        DEFAULT_SCENARIO_TOML,
        &[
            "orbit.altitude_km=700",
            "trackers.ST2.sun_keepout_deg=35",
            "keepout.figure_season=summer",
        ],
    )
    .unwrap();
    assert_eq!(l.scenario.orbit.altitude_km, 700.0);
    assert_eq!(l.scenario.trackers[1].sun_keepout_rad, 35f64.to_radians());
    assert_eq!(l.scenario.keepout.figure_season, 1);
    assert!(l.document.contains("# Circular sun-synchronous orbit."));
    // Index addressing and a vector value.
    let l = load(
        DEFAULT_SCENARIO_TOML,
        &["trackers.0.boresight_body=[0, 0, -2]"],
    )
    .unwrap();
    assert_eq!(l.scenario.trackers[0].boresight_body.z, -1.0);
}

#[test]
fn inclination_from_j2_when_absent() {
    let text = DEFAULT_SCENARIO_TOML.replace("inclination_deg = 98.3\n", "");
    let s = load(&text, &[]).unwrap().scenario;
    assert!(s.inclination_from_j2);
    assert!((s.orbit.inclination_rad.to_degrees() - 98.13).abs() < 0.02);
}

#[test]
fn bad_input_messages() {
    let d = DEFAULT_SCENARIO_TOML;
    let e = err("name = \"x\"\n[orbit\naltitude_km = 1", &[]);
    assert!(e.starts_with("s.toml:2:"), "{e}");
    assert!(e.contains("syntax"), "{e}");

    let e = err(&d.replace("altitude_km = 685.0", "altitde_km = 685.0"), &[]);
    assert!(
        e.contains("unknown key `orbit.altitde_km`") && e.contains("did you mean `altitude_km`"),
        "{e}"
    );
    assert!(e.starts_with("s.toml:"), "{e}");

    let e = err(
        &d.replace("altitude_km = 685.0", "altitude_km = \"high\""),
        &[],
    );
    assert!(
        e.contains("orbit.altitude_km") && e.contains("invalid type"),
        "{e}"
    );

    let e = err(&d.replace("altitude_km = 685.0", "altitude_km = nan"), &[]);
    assert!(
        e.contains("`orbit.altitude_km` = NaN") && e.contains("finite"),
        "{e}"
    );
    let e = err(&d.replace("altitude_km = 685.0", "altitude_km = inf"), &[]);
    assert!(e.contains("finite"), "{e}");

    let e = err(
        &d.replace("altitude_km = 685.0", "altitude_km = 60000.0"),
        &[],
    );
    assert!(
        e.contains("`orbit.altitude_km` = 60000") && e.contains("150 to 50000 km"),
        "{e}"
    );

    let e = err(
        &d.replace("inclination_deg = 98.3", "inclination_deg = 181.0"),
        &[],
    );
    assert!(
        e.contains("orbit.inclination_deg") && e.contains("0 to 180"),
        "{e}"
    );

    let e = err(
        &d.replace(
            "boresight_body = [0.5, -0.5, -0.5]",
            "boresight_body = [0.0, 0.0, 0.0]",
        ),
        &[],
    );
    assert!(
        e.contains("trackers.ST1.boresight_body") && e.contains("non-zero"),
        "{e}"
    );

    let e = err(
        &d.replacen("sun_keepout_deg = 30.0", "sun_keepout_deg = 190.0", 1),
        &[],
    );
    assert!(
        e.contains("trackers.ST1.sun_keepout_deg` = 190") && e.contains("0 to 180 deg"),
        "{e}"
    );

    let e = err(&d.replace("name = \"ST2\"", "name = \"ST1\""), &[]);
    assert!(e.contains("duplicate name"), "{e}");

    let no_trackers = &d[..d.find("[[trackers]]").unwrap()];
    let e = err(no_trackers, &[]);
    assert!(e.contains("trackers"), "{e}");

    let e = err(d, &["keepout.figure_attitude=roll+45"]);
    assert!(
        e.contains("keepout.figure_attitude") && e.contains("roll+30"),
        "{e}"
    );

    let e = err(d, &["orbit.altitud_km=700"]);
    assert!(
        e.starts_with("--set orbit.altitud_km=700") && e.contains("did you mean `altitude_km`"),
        "{e}"
    );
    let e = err(d, &["trackers.ST9.sun_keepout_deg=3"]);
    assert!(
        e.contains("no [[trackers]] entry named `ST9`") && e.contains("ST1, ST2"),
        "{e}"
    );
    let e = err(d, &["orbit.altitude_km"]);
    assert!(e.contains("expected key.path=value"), "{e}");
    let e = err(d, &["orbit.altitude_km=abc"]);
    assert!(
        e.starts_with("--set orbit.altitude_km=abc") && e.contains("invalid type"),
        "{e}"
    );
}

#[test]
fn keys_naming_cases_default_to_the_papers_name_or_the_first_entry() {
    let d = DEFAULT_SCENARIO_TOML;
    let without = [
        "figure_attitude = \"roll+30\"\n",
        "figure_season = \"winter\"\n",
        "attitude = \"nominal\"\n",
        "case = \"lunar-gap\"\n",
    ]
    .iter()
    .fold(d.to_string(), |t, k| t.replace(k, ""));
    assert!(!without.contains("figure_attitude") && !without.contains("case = "));
    // Absent keys, the paper's names present: the paper's choice, as before.
    let p = load(&without, &[]).unwrap().scenario;
    let s = load(d, &[]).unwrap().scenario;
    assert_eq!(p, s);
    assert_eq!(
        (
            p.keepout.figure_attitude,
            p.keepout.figure_season,
            p.montecarlo.case
        ),
        (1, 2, 1)
    );
    // Absent keys, other names: the first entry.
    let renamed = without
        .replace("name = \"nominal\"", "name = \"a\"")
        .replace("name = \"roll+30\"", "name = \"b\"")
        .replace("name = \"winter\"", "name = \"s3\"")
        .replace("name = \"lunar-gap\"", "name = \"c2\"");
    let r = load(&renamed, &[]).unwrap().scenario;
    assert_eq!(r.keepout.figure_attitude, 0);
    assert_eq!(r.keepout.figure_season, 0);
    assert_eq!(r.covariance.attitude, 0);
    assert_eq!(r.montecarlo.case, 0);
    assert_eq!(r.mission.as_ref().unwrap().attitude, 0);
    // A key that is given must name an entry.
    let e = err(&renamed, &["montecarlo.case=lunar-gap"]);
    assert!(
        e.contains("`montecarlo.case` = \"lunar-gap\"") && e.contains("have: no-gap, c2"),
        "{e}"
    );
}

#[test]
fn names_are_restricted_and_the_title_is_bounded() {
    let d = DEFAULT_SCENARIO_TOML;
    // TOML string values.
    let long = format!("\"{}\"", "x".repeat(65));
    for bad in [
        "\"a/b\"",
        "\"..\"",
        "\".hidden\"",
        "\"a b\"",
        "\"a\\u0000b\"",
        "\"é\"",
        &long,
    ] {
        let e = err(d, &[&format!("trackers.ST2.name={bad}")]);
        assert!(
            e.contains("`trackers[1].name`") && e.contains("A-Z a-z 0-9 . _ + -"),
            "{bad:?}: {e}"
        );
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(!e.contains('\0'));
    }
    for ok in ["roll+30", "lunar-gap", "ST.2_b", "9", &"x".repeat(64)] {
        load(d, &[&format!("trackers.ST2.name={ok:?}")]).unwrap();
    }
    let e = err(d, &[&format!("name={:?}", "t".repeat(201))]);
    assert!(
        e.contains("`name`") && e.contains("(201 characters)"),
        "{e}"
    );
    load(d, &[&format!("name={:?}", "<t> & \"q\" ".repeat(20))]).unwrap();
}
