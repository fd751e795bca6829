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
    // Names that differ only by case collide as file names on macOS and
    // Windows: refused too.
    let e = err(
        d,
        &["seasons.winter.name=Winter", "seasons.summer.name=winter"],
    );
    assert!(
        e.contains("duplicate name") && e.contains("ignoring case"),
        "{e}"
    );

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

#[test]
fn over_long_and_short_fixed_arrays_are_refused_with_their_length() {
    let d = DEFAULT_SCENARIO_TOML;
    // Every fixed-length array of the schema, too long and too short.
    let cases: [(&str, &str, &str); 12] = [
        (
            "trackers.ST1.boresight_body=[0.5,-0.5,-0.5,99,99]",
            "boresight_body",
            "length 3",
        ),
        (
            "trackers.ST1.boresight_body=[0.5,-0.5]",
            "boresight_body",
            "length 3",
        ),
        (
            "trackers.ST1.q_body_from_tracker=[1,0,0,0,0]",
            "q_body_from_tracker",
            "length 4",
        ),
        (
            "trackers.ST1.q_body_from_tracker=[1,0,0]",
            "q_body_from_tracker",
            "length 4",
        ),
        ("seasons.winter.moon_eci=[1,0,0,5]", "moon_eci", "length 3"),
        ("seasons.winter.moon_eci=[1,0]", "moon_eci", "length 3"),
        (
            "requirements.attitude_knowledge_arcsec_3sigma=[12,12,12,1,1]",
            "attitude_knowledge",
            "length 3",
        ),
        (
            "requirements.attitude_knowledge_arcsec_3sigma=[12]",
            "attitude_knowledge",
            "length 3",
        ),
        (
            "requirements.drift_deg_per_hr_3sigma=[1,1,1,1]",
            "drift_deg_per_hr",
            "length 3",
        ),
        (
            "requirements.drift_deg_per_hr_3sigma=[1,1]",
            "drift_deg_per_hr",
            "length 3",
        ),
        (
            "mission.tle=[\"a\",\"b\",\"c\",\"d\"]",
            "mission.tle",
            "length 2",
        ),
        ("mission.tle=[\"a\"]", "mission.tle", "length 2"),
    ];
    for (set, key, want) in cases {
        // Both through --set and written in the file.
        let e = err(d, &[set]);
        assert!(e.contains(key) && e.contains(want), "{set}: {e}");
        let (path, value) = set.split_once('=').unwrap();
        let mut doc: toml_edit::DocumentMut = d.parse().unwrap();
        let v: toml_edit::Value = value.parse().unwrap();
        let segs: Vec<&str> = path.split('.').collect();
        let table = match segs[0] {
            "trackers" => &mut doc["trackers"]
                .as_array_of_tables_mut()
                .unwrap()
                .get_mut(0)
                .unwrap()[segs[2]],
            "seasons" => &mut doc["seasons"]
                .as_array_of_tables_mut()
                .unwrap()
                .get_mut(2)
                .unwrap()[segs[2]],
            t => &mut doc[t][segs[1]],
        };
        *table = toml_edit::Item::Value(v);
        if path.ends_with("q_body_from_tracker") {
            doc["trackers"]
                .as_array_of_tables_mut()
                .unwrap()
                .get_mut(0)
                .unwrap()
                .remove("boresight_body");
        }
        let e = err(&doc.to_string(), &[]);
        assert!(
            e.starts_with("s.toml:") && e.contains(key) && e.contains(want),
            "{set} in the file: {e}"
        );
    }
    // The right lengths still load.
    load(
        d,
        &[
            "trackers.ST1.boresight_body=[0.5,-0.5,-0.6]",
            "seasons.winter.moon_eci=[1,0,0]",
        ],
    )
    .unwrap();
}

/// A scenario that leaves almost everything to its defaults, in
/// per-tracker mode, with an inline orbit table and the node by LTDN.
const SPARSE: &str = r#"name = "sparse"
orbit = { altitude_km = 700, ltdn_hours = 22.5 }

[[attitude]]
name = "nominal"

[[seasons]]
name = "equinox"
sun_declination_deg = 0

[[trackers]]
name = "A"
boresight_body = [0, 0, -1]
sun_keepout_deg = 30
earth_limb_keepout_deg = 20

[gyro]
arw_deg_per_sqrt_hr_3sigma = 0.01
bias_stability_deg_per_hr_3sigma = 0.01
bias_stability_tau_s = 100

[filter]
measurement = "per-tracker"

[keepout]
figure_attitude = "nominal"
figure_season = "equinox"

[montecarlo]
case = "no-gap"
"#;

fn examples() -> Vec<(String, String)> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples");
    let mut out = vec![
        ("default".to_string(), DEFAULT_SCENARIO_TOML.to_string()),
        ("sparse".to_string(), SPARSE.to_string()),
    ];
    for e in std::fs::read_dir(&root).unwrap() {
        let p = e.unwrap().path().join("scenario.toml");
        if p.is_file() {
            out.push((
                p.display().to_string(),
                std::fs::read_to_string(&p).unwrap(),
            ));
        }
    }
    assert!(
        out.len() >= 6,
        "the default, the sparse one and four examples"
    );
    out
}

#[test]
fn the_resolved_document_loads_back_to_the_same_scenario() {
    for (name, text) in examples() {
        for sets in [
            &[][..],
            &["filter.measurement=per-tracker", "orbit.altitude_km=700"][..],
        ] {
            let first = load(&text, sets).unwrap_or_else(|e| panic!("{name}: {e}"));
            let again = load(&first.document, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(again.scenario, first.scenario, "{name} {sets:?}");
            // Nothing is left to add the second time.
            assert_eq!(again.document, first.document, "{name} {sets:?}");
            // Comments survive.
            if text.contains("# Circular sun-synchronous orbit.") {
                assert!(first.document.contains("# Circular sun-synchronous orbit."));
            }
        }
    }
}

#[test]
fn the_resolved_document_shows_the_defaults() {
    // The embedded default spells out every key: it is its own resolution.
    let d = load(DEFAULT_SCENARIO_TOML, &[]).unwrap();
    assert_eq!(d.document, DEFAULT_SCENARIO_TOML);
    let l = load(SPARSE, &[]).unwrap();
    let doc: toml_edit::DocumentMut = l.document.parse().unwrap();
    // Defaults written from the schema's own values, checked here by hand.
    assert_eq!(doc["attitude"][0]["yaw_deg"].as_float(), Some(0.0));
    assert_eq!(doc["trackers"][0]["sample_period_s"].as_float(), Some(0.5));
    assert_eq!(
        doc["trackers"][0]["nea_arcsec_3sigma"].as_float(),
        Some(15.0)
    );
    assert_eq!(
        doc["trackers"][0]["bias_arcsec_3sigma"].as_float(),
        Some(10.0)
    );
    assert!(doc["trackers"][0]
        .get("nea_about_boresight_arcsec_3sigma")
        .is_none());
    assert_eq!(doc["gyro"]["sample_period_s"].as_float(), Some(0.25));
    assert_eq!(doc["filter"]["update_interval_s"].as_float(), Some(10.0));
    assert_eq!(doc["keepout"]["step_s"].as_float(), Some(1.0));
    assert_eq!(doc["montecarlo"]["runs"].as_integer(), Some(50));
    assert_eq!(doc["covariance"]["orbits"].as_float(), Some(30.0));
    assert_eq!(
        doc["covariance"]["cases"][0]["name"].as_str(),
        Some("no-gap")
    );
    assert!(
        l.document.contains("roll_deg = 0.0 # default"),
        "{}",
        l.document
    );
    // Absence that means something stays absent.
    assert!(doc["orbit"].get("inclination_deg").is_none());
    assert!(doc["orbit"].get("ltan_hours").is_none());
    assert!(doc.get("mission").is_none());
    assert!(doc.get("requirements").is_none());
    // Fused mode: tracker noise keys are not added (they would be an error).
    let f = load(SPARSE, &["filter.measurement=fused"]).unwrap();
    let doc: toml_edit::DocumentMut = f.document.parse().unwrap();
    assert!(doc["trackers"][0].get("nea_arcsec_3sigma").is_none());
}

#[test]
fn errors_name_the_input_at_fault() {
    let d = DEFAULT_SCENARIO_TOML;
    // A --set that adds an unknown table blames the --set, not a line past
    // the end of the file.
    let e = err(d, &["foo.bar=1"]);
    assert!(
        e.starts_with("--set foo.bar=1: the scenario has no key `foo`"),
        "{e}"
    );
    // Unknown keys inside entries are named as --set addresses them, with
    // the allowed keys of that table.
    let e = err(d, &["gyro.foo=1"]);
    assert!(
        e.starts_with("--set gyro.foo=1: the scenario has no key `gyro.foo`"),
        "{e}"
    );
    assert!(e.contains("arw_deg_per_sqrt_s_3sigma"), "{e}");
    let e = err(d, &["trackers.ST2.foo=1"]);
    assert!(
        e.contains("no key `trackers.ST2.foo`") && e.contains("sun_keepout_deg"),
        "{e}"
    );
    // A bad value through --set names the --set, not the file.
    let e = err(d, &["orbit.altitude_km=100"]);
    assert_eq!(
        e,
        "--set orbit.altitude_km=100: `orbit.altitude_km` = 100: allowed 150 to 50000 km"
    );
    let e = err(d, &["mission.tle=[1, 2]"]);
    assert!(
        e.starts_with("--set mission.tle=[1, 2]: `mission.tle"),
        "{e}"
    );
    let e = err(d, &["mission.tle.0=x"]);
    assert!(e.contains("`mission.tle` is not in the scenario"), "{e}");
    // Several --set: the one at fault.
    let e = err(
        d,
        &[
            "orbit.altitude_km=700",
            "trackers.ST1.sun_keepout_deg=200",
            "keepout.step_s=2",
        ],
    );
    assert!(
        e.starts_with("--set trackers.ST1.sun_keepout_deg=200: "),
        "{e}"
    );
    // A fault already in the file names the file and its own line, even
    // with a --set that adds lines.
    let bad = d.replace("altitude_km = 685.0", "altitude_km = \"high\"");
    let line = bad.lines().position(|l| l.contains("\"high\"")).unwrap() + 1;
    let e = err(&bad, &["foo_extra.x=1", "keepout.step_s=2"]);
    assert!(e.starts_with(&format!("s.toml:{line}:")), "{e}");
    let e = err(&bad, &["keepout.step_s=2"]);
    assert!(e.starts_with(&format!("s.toml:{line}:")), "{e}");
    let e = err(
        &d.replace("altitude_km = 685.0", "altitude_km = 60000.0"),
        &["keepout.step_s=2"],
    );
    assert!(e.starts_with("s.toml: `orbit.altitude_km` = 60000"), "{e}");
    // Index addressing: the allowed indices, also for unnamed entries.
    let e = err(d, &["covariance.cases.lunar-gap.outages.5.count=1"]);
    assert!(
        e.contains("no [[covariance.cases.lunar-gap.outages]] entry at index 5")
            && e.contains("allowed: an index 0 to 0"),
        "{e}"
    );
    assert!(!e.contains("(have: )"), "{e}");
    let e = err(d, &["trackers.7.sun_keepout_deg=3"]);
    assert!(
        e.contains("entry at index 7") && e.contains("ST1, ST2; or an index 0 to 1"),
        "{e}"
    );
    let e = err(d, &["covariance.cases.no-gap.outages.0.count=1"]);
    assert!(e.contains("no entry at index 0"), "{e}");
}

#[test]
fn missing_keys_say_missing_and_what_needs_them() {
    let d = DEFAULT_SCENARIO_TOML;
    let e = err(d, &["covariance.cases.lunar-gap.outages.0.kind=interval"]);
    assert!(
        e.contains("`covariance.cases.lunar-gap.outages[0].start_s` is missing: required with kind = \"interval\""),
        "{e}"
    );
    assert!(!e.contains("NaN"), "{e}");
    let per_orbit = d.replace("duration_min = 12.5\n", "");
    let e = err(&per_orbit, &[]);
    assert!(
        e.contains("`covariance.cases.lunar-gap.outages[0].duration_min` is missing: required with kind = \"per-orbit\""),
        "{e}"
    );
    let e = err(&d.replace("count = 2\n", ""), &[]);
    assert!(
        e.contains("outages[0].count` is missing: required with kind = \"per-orbit\""),
        "{e}"
    );
    let stab = d.replace(
        "rrw_deg_per_sqrt_s3_3sigma = 2.5305e-8",
        "bias_stability_deg_per_hr_3sigma = 0.01",
    );
    let e = err(&stab, &[]);
    assert!(
        e.contains("`gyro.bias_stability_tau_s` is missing: required with gyro.bias_stability_deg_per_hr_3sigma"),
        "{e}"
    );
    // Keys serde requires: the table they are required in.
    let e = err(&d.replacen("sun_keepout_deg = 30.0\n", "", 1), &[]);
    assert!(
        e.contains(
            "`trackers.ST1.sun_keepout_deg` is missing: required in every [[trackers]] entry"
        ),
        "{e}"
    );
    let e = err(&d.replace("duration_days = 365.0\n", ""), &[]);
    assert!(
        e.contains("`mission.duration_days` is missing: required in [mission]"),
        "{e}"
    );
    let e = err("", &[]);
    assert!(e.contains("`name` is missing: required"), "{e}");
    let e = err(&d.replace("boresight_body = [0.5, -0.5, -0.5]\n", ""), &[]);
    assert!(
        e.contains("`trackers.ST1.boresight_body` is missing: give boresight_body"),
        "{e}"
    );
}

#[test]
fn syntax_errors_always_have_a_message() {
    for text in ["a = ", "a =\n", "name = \"x\"\n[orbit]\naltitude_km =\n"] {
        let e = err(text, &[]);
        let (_, msg) = e.split_once("TOML syntax error:").expect("a syntax error");
        assert!(!msg.trim().is_empty(), "{text:?}: {e}");
    }
}

#[test]
fn numbers_in_messages_are_short() {
    let e = err(DEFAULT_SCENARIO_TOML, &["orbit.altitude_km=1e308"]);
    assert!(
        e.contains("`orbit.altitude_km` = 1e308: allowed 150 to 50000 km"),
        "{e}"
    );
    let e = err(
        DEFAULT_SCENARIO_TOML,
        &["trackers.ST1.boresight_body=[1e300, 0, inf]"],
    );
    assert!(e.contains("[1e300, 0, inf]"), "{e}");
    assert_eq!(adkit::scenario::format_number(-2.5e-7), "-2.5e-7");
    assert_eq!(adkit::scenario::format_number(685.0), "685");
    assert_eq!(adkit::scenario::format_number(0.001), "0.001");
    assert_eq!(adkit::scenario::format_number(f64::NAN), "NaN");
    assert!(e.len() < 200, "{e}");
}

#[test]
fn tracker_noise_keys_need_per_tracker_measurement() {
    let d = DEFAULT_SCENARIO_TOML;
    for key in [
        "nea_arcsec_3sigma",
        "nea_about_boresight_arcsec_3sigma",
        "bias_arcsec_3sigma",
        "sample_period_s",
    ] {
        let set = format!("trackers.ST2.{key}=5");
        let e = err(d, &[&set]);
        assert!(
            e.contains(&format!("trackers.ST2.{key}"))
                && e.contains("filter.measurement = \"fused\"")
                && e.contains("filter.measurement = \"per-tracker\"")
                && e.contains("remove the key"),
            "{e}"
        );
        // In per-tracker mode the key is used.
        let l = load(
            d,
            &[
                &set,
                "filter.measurement=per-tracker",
                "trackers.ST2.sample_period_s=0.5",
            ],
        );
        if key != "sample_period_s" {
            let s = l.unwrap().scenario;
            assert_ne!(s.tracker_noise[1], s.tracker_noise[0], "{key}");
        }
    }
    // Absent keys take the documented defaults in per-tracker mode.
    let s = load(d, &["filter.measurement=per-tracker"])
        .unwrap()
        .scenario;
    let n = s.tracker_noise[0];
    assert_eq!(n.sample_period_s, 0.5);
    assert!((n.nea_cross_rad - (15.0 / 3.0 / 206_264.806_247_096_36)).abs() < 1e-18);
    assert_eq!(n.nea_about_boresight_rad, n.nea_cross_rad);
    assert!((n.bias_rad - (10.0 / 3.0 / 206_264.806_247_096_36)).abs() < 1e-18);
}

#[test]
fn the_node_by_ltan_or_ltdn() {
    let d = DEFAULT_SCENARIO_TOML;
    let by_ltan = load(d, &["orbit.ltan_hours=10.5"]).unwrap().scenario;
    let without = d.replace("ltan_hours = 10.833333333333334\n", "");
    for (ltdn, ltan) in [(22.5, 10.5), (6.0, 18.0), (18.0, 6.0), (12.0, 0.0)] {
        let s = load(&without, &[&format!("orbit.ltdn_hours={ltdn}")])
            .unwrap()
            .scenario;
        assert!(
            (s.ltan_hours() - ltan).abs() < 1e-12,
            "{ltdn}: {}",
            s.ltan_hours()
        );
        if ltan == 10.5 {
            assert_eq!(s, by_ltan);
        }
    }
    let e = err(d, &["orbit.ltdn_hours=22.5"]);
    assert!(
        e.contains("orbit.ltdn_hours") && e.contains("orbit.ltan_hours") && e.contains("not both"),
        "{e}"
    );
    let e = err(&without, &[]);
    assert!(
        e.contains("`orbit.ltan_hours` is missing") && e.contains("orbit.ltdn_hours"),
        "{e}"
    );
    let e = err(&without, &["orbit.ltdn_hours=25"]);
    assert!(
        e.contains("`orbit.ltdn_hours` = 25: allowed 0 to 24 h"),
        "{e}"
    );
}

#[test]
fn far_from_sun_synchronous_inclinations_warn() {
    let d = DEFAULT_SCENARIO_TOML;
    // 98.3 deg at 685 km is 0.17 deg from the J2 value: no warning.
    assert!(load(d, &[]).unwrap().warnings.is_empty());
    // The J2 value itself (absent inclination): no warning.
    let j2 = d.replace("inclination_deg = 98.3\n", "");
    assert!(load(&j2, &[]).unwrap().warnings.is_empty());
    let sso = load(&j2, &[])
        .unwrap()
        .scenario
        .orbit
        .inclination_rad
        .to_degrees();
    for (inc, warn) in [
        (sso + 0.49, false),
        (sso - 0.49, false),
        (sso + 0.51, true),
        (sso - 0.6, true),
        (45.0, true),
    ] {
        let w = load(d, &[&format!("orbit.inclination_deg={inc}")])
            .unwrap()
            .warnings;
        assert_eq!(w.len(), usize::from(warn), "{inc}: {w:?}");
        if warn {
            assert!(w[0].starts_with("orbit.inclination_deg = "), "{w:?}");
            assert!(
                w[0].contains("sun-synchronous") && w[0].contains("deg/day"),
                "{w:?}"
            );
        }
    }
    // The value is echoed as written, not as it comes back from radians.
    let w = load(d, &["orbit.inclination_deg=60"]).unwrap().warnings;
    assert!(w[0].starts_with("orbit.inclination_deg = 60 is "), "{w:?}");
}

#[test]
fn covariance_method_is_a_choice_defaulting_to_auto() {
    use adkit::covariance::SummaryMethod;
    let d = DEFAULT_SCENARIO_TOML;
    assert_eq!(
        err(d, &["covariance.method=fast"]),
        "--set covariance.method=fast: `covariance.method` = \"fast\": allowed: \"auto\", \"steady\", \"transient\""
    );
    assert_eq!(
        err(d, &["covariance.method=1"]),
        "--set covariance.method=1: `covariance.method`: invalid type: integer `1`, expected a string"
    );
    let l = load(d, &[]).unwrap();
    assert_eq!(l.scenario.covariance.method, SummaryMethod::Auto);
    // The default file spells it out; a file without it resolves to it.
    assert!(l.document.contains("\nmethod = \"auto\"\n"));
    let sparse = d.replacen("\nmethod = \"auto\"\n", "\n", 1);
    assert_ne!(sparse, d);
    let s = load(&sparse, &[]).unwrap();
    assert!(
        s.document.contains("method = \"auto\" # default"),
        "{}",
        s.document
    );
    assert_eq!(load(&s.document, &[]).unwrap().scenario, l.scenario);
    for (v, m) in [
        ("auto", SummaryMethod::Auto),
        ("steady", SummaryMethod::Steady),
        ("transient", SummaryMethod::Transient),
    ] {
        let l = load(d, &[format!("covariance.method={v}").as_str()]).unwrap();
        assert_eq!(l.scenario.covariance.method, m);
        assert!(l.document.contains(&format!("method = \"{v}\"")));
    }
}

#[test]
fn string_choices_are_enums_with_the_allowed_values_in_the_message() {
    let d = DEFAULT_SCENARIO_TOML;
    for (set, expect) in [
        (
            "filter.measurement=both",
            "--set filter.measurement=both: `filter.measurement` = \"both\": allowed: \"fused\", \"per-tracker\"",
        ),
        (
            "filter.partial_windows=all",
            "--set filter.partial_windows=all: `filter.partial_windows` = \"all\": allowed: \"skip\", \"use-valid-samples\"",
        ),
        (
            "covariance.cases.lunar-gap.outages.0.kind=daily",
            "--set covariance.cases.lunar-gap.outages.0.kind=daily: `covariance.cases.lunar-gap.outages[0].kind` = \"daily\": allowed: \"per-orbit\", \"interval\"",
        ),
        (
            "filter.measurement=3",
            "--set filter.measurement=3: `filter.measurement`: invalid type: integer `3`, expected a string",
        ),
    ] {
        assert_eq!(err(d, &[set]), expect);
    }
    // In the file itself, the file is named.
    let bad = d.replacen("kind = \"per-orbit\"", "kind = \"per_orbit\"", 1);
    assert_ne!(bad, d);
    assert_eq!(
        err(&bad, &[]),
        "s.toml: `covariance.cases.lunar-gap.outages[0].kind` = \"per_orbit\": allowed: \"per-orbit\", \"interval\""
    );
    // Every choice loads, and the resolved document writes it back as given.
    let l = load(
        d,
        &[
            "filter.measurement=per-tracker",
            "filter.partial_windows=use-valid-samples",
        ],
    )
    .unwrap();
    assert!(l.document.contains("measurement = \"per-tracker\""));
    assert!(l
        .document
        .contains("partial_windows = \"use-valid-samples\""));
    assert_eq!(
        l.scenario.covariance.partial_windows,
        adkit::covariance::PartialWindowPolicy::UseValidSamples
    );
}

/// Messages name every key at fault and echo the values given.
#[test]
fn messages_name_both_keys_and_their_values() {
    let d = DEFAULT_SCENARIO_TOML;
    let e = err(d, &["orbit.ltdn_hours=25"]);
    assert!(
        e.contains("`orbit.ltdn_hours` = 25 (with orbit.ltan_hours = 10.83"),
        "{e}"
    );
    let e = err(d, &["keepout.orbits=10000"]);
    assert!(
        e.contains("`keepout.orbits, keepout.step_s` = 10000 orbits at 1 s"),
        "{e}"
    );
}

#[test]
fn availability_requirement_and_obstructions_are_checked() {
    // Absent: every tracker must be available (k = n).
    let s = load(DEFAULT_SCENARIO_TOML, &[]).unwrap().scenario;
    assert_eq!(s.requirements.trackers_available_min, 2);
    assert!(!s.requirements.trackers_available_min_given);
    assert!(s.requirements.available_separation_min_rad.is_none());
    assert!(s.obstructions.is_empty());

    let s = load(
        DEFAULT_SCENARIO_TOML,
        &[
            "requirements.trackers_available_min=1",
            "requirements.available_separation_min_deg=45",
        ],
    )
    .unwrap()
    .scenario;
    assert_eq!(s.requirements.trackers_available_min, 1);
    assert!(s.requirements.trackers_available_min_given);
    assert!(
        (s.requirements.available_separation_min_rad.unwrap() - 45f64.to_radians()).abs() < 1e-15
    );

    let e = err(
        DEFAULT_SCENARIO_TOML,
        &["requirements.trackers_available_min=3"],
    );
    assert!(
        e.contains("requirements.trackers_available_min") && e.contains("allowed 1 to 2"),
        "{e}"
    );
    let e = err(
        DEFAULT_SCENARIO_TOML,
        &["requirements.trackers_available_min=0"],
    );
    assert!(e.contains("allowed 1 to 2"), "{e}");
    let e = err(
        DEFAULT_SCENARIO_TOML,
        &["requirements.available_separation_min_deg=181"],
    );
    assert!(
        e.contains("requirements.available_separation_min_deg"),
        "{e}"
    );

    let with = |body: &str| format!("{DEFAULT_SCENARIO_TOML}\n[[obstructions]]\n{body}\n");
    let s = load(
        &with("name = \"array\"\ndirection_body = [0, 2, 0]\nhalf_angle_deg = 40"),
        &[],
    )
    .unwrap()
    .scenario;
    assert_eq!(s.obstructions.len(), 1);
    assert_eq!(s.obstructions[0].direction_body.y, 1.0);
    assert!((s.obstructions[0].half_angle_rad - 40f64.to_radians()).abs() < 1e-15);
    let e = err(&with("name = \"array\"\nhalf_angle_deg = 40"), &[]);
    assert!(e.contains("obstructions.array.direction_body"), "{e}");
    let e = err(
        &with("name = \"array\"\ndirection_body = [0, 0, 0]\nhalf_angle_deg = 40"),
        &[],
    );
    assert!(
        e.contains("obstructions.array.direction_body") && e.contains("non-zero"),
        "{e}"
    );
    for bad in ["0", "180", "-5"] {
        let e = err(
            &with(&format!(
                "name = \"array\"\ndirection_body = [0, 1, 0]\nhalf_angle_deg = {bad}"
            )),
            &[],
        );
        assert!(
            e.contains("obstructions.array.half_angle_deg"),
            "{bad}: {e}"
        );
    }
    let e = err(
        &with("name = \"a\"\ndirection_body = [0, 1, 0, 1]\nhalf_angle_deg = 4"),
        &[],
    );
    assert!(e.contains("length 3"), "{e}");
}
