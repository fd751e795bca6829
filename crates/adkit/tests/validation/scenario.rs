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
