//! The attitude schedule through the scenario and the study layer: the law
//! the mission flies, and the input errors found only along the trajectory.

use adkit::attitude::pointing::EarthRotation;
use adkit::mission::MissionError;
use adkit::orbit::Trajectory;
use adkit::scenario::{load_scenario, MissionOrbit, Scenario, DEFAULT_SCENARIO_TOML};
use nalgebra::Vector3;

const ORIGIN: &str = "plans/day.toml";

fn scenario(extra: &str) -> Scenario {
    let text = format!("{DEFAULT_SCENARIO_TOML}\n{extra}");
    load_scenario(ORIGIN, &text, &["mission.duration_days=1".to_string()])
        .unwrap()
        .scenario
}

/// The mission's state at `t` (time 0 = mission start; the default flies
/// the circle, no offset).
fn state(sc: &Scenario, t: f64) -> (Vector3<f64>, Vector3<f64>) {
    let m = sc.mission.as_ref().unwrap();
    let MissionOrbit::Circular(el) = &m.orbit else {
        panic!("the default mission flies the circle")
    };
    el.state_eci(t + m.orbit_offset_s).unwrap()
}

/// Geocentric latitude and longitude (deg) of the sub-satellite point at `t`.
fn under_track(sc: &Scenario, t: f64) -> (f64, f64) {
    let m = sc.mission.as_ref().unwrap();
    let (r, _) = state(sc, t);
    let e = EarthRotation::at_epoch(m.start)
        .dcm_eci_from_ecef(t)
        .inverse()
        * r;
    (
        (e.z / e.norm()).asin().to_degrees(),
        e.y.atan2(e.x).to_degrees(),
    )
}

fn target(name: &str, start: f64, lat: f64, lon: f64) -> String {
    format!(
        "[[mission.attitude_schedule]]\nname = \"{name}\"\nstart_offset_s = {start}\nduration_s = 120.0\nmode = \"target\"\nlat_deg = {lat}\nlon_deg = {lon}\n"
    )
}

#[test]
fn val_the_flown_law_points_the_imager_at_the_site() {
    let base = scenario("");
    let (lat, lon) = under_track(&base, 3060.0);
    let sc = scenario(&target("site", 3000.0, lat + 1.0, lon));
    let law = adkit::study::mission::attitude_law(&sc).unwrap();
    assert!(law.fixed_in_lvlh().is_none());
    assert!(law.breakpoints_s().contains(&3000.0) && law.breakpoints_s().contains(&3120.0));
    let m = sc.mission.as_ref().unwrap();
    let earth = EarthRotation::at_epoch(m.start);
    let site = adkit::attitude::pointing::GroundSite {
        lat_rad: (lat + 1.0).to_radians(),
        lon_rad: lon.to_radians(),
        alt_km: 0.0,
    };
    let sun = adkit::ephem::almanac::AlmanacSunMoon { epoch: m.start };
    for t in [3000.0, 3033.3, 3060.0, 3119.9] {
        let (r, v) = state(&sc, t);
        let s = law.sample(t, &r, &v, &adkit::ephem::SunMoonSource::sun_eci(&sun, t));
        let los = earth.dcm_eci_from_ecef(t) * site.position_ecef_km() - r;
        let bore = s.dcm_eci_from_body * Vector3::z();
        let err = bore.cross(&los).norm().atan2(bore.dot(&los));
        assert!(err < 1e-9, "t {t}: {err:e}");
    }
    // Far from the segment the mission's attitude case flies (its rate
    // relative to LVLH bound is 0).
    assert_eq!(law.rate_from_lvlh_bound_rad_per_s(40_000.0, 50_000.0), 0.0);
    assert!(law.rate_from_lvlh_bound_rad_per_s(3000.0, 3120.0) > 1e-3);
}

fn input_error(sc: &Scenario) -> String {
    match adkit::study::mission::attitude_law(sc) {
        Err(e @ MissionError::Input(_)) => {
            assert!(e.is_input_error());
            e.to_string()
        }
        Err(e) => panic!("not an input error: {e}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn a_slew_that_does_not_fit_names_both_segments_and_the_key() {
    let seg = |name: &str, start: f64, roll: f64| {
        format!("[[mission.attitude_schedule]]\nname = \"{name}\"\nstart_offset_s = {start}\nduration_s = 100.0\nmode = \"lvlh\"\nroll_deg = {roll}\n")
    };
    // 60° at the default limits (1°/s, 0.1°/s²) takes 60 + 10 = 70 s.
    let msg = input_error(&scenario(&format!(
        "{}{}",
        seg("east", 1000.0, 30.0),
        seg("west", 1110.0, -30.0)
    )));
    for w in [
        ORIGIN,
        "`mission.attitude_schedule[1]`",
        "\"west\"",
        "`east`",
        "`west`",
        "70.000 s",
        "10.000 s",
    ] {
        assert!(msg.contains(w), "{msg:?} lacks {w:?}");
    }
    // With a 70 s gap it fits.
    let ok = scenario(&format!(
        "{}{}",
        seg("east", 1000.0, 30.0),
        seg("west", 1170.0, -30.0)
    ));
    assert!(adkit::study::mission::attitude_law(&ok).is_ok());
}

#[test]
fn a_target_below_the_horizon_is_an_input_error_naming_the_segment() {
    let base = scenario("");
    let (lat, lon) = under_track(&base, 3060.0);
    let msg = input_error(&scenario(&target("antipode", 3000.0, -lat, lon + 180.0)));
    for w in [
        "`mission.attitude_schedule[0]`",
        "\"antipode\"",
        "below the horizon",
    ] {
        assert!(msg.contains(w), "{msg:?} lacks {w:?}");
    }
}

#[test]
fn an_aem_segment_that_cannot_be_read_is_an_input_error() {
    let sc = scenario("[[mission.attitude_schedule]]\nname = \"plan\"\nstart_offset_s = 0\nduration_s = 60\nmode = \"aem\"\nfile = \"plan.aem\"\n");
    let msg = input_error(&sc);
    assert!(
        msg.contains("mission.attitude_schedule[0].file") && msg.contains("plans/plan.aem"),
        "{msg}"
    );
    assert!(msg.contains("cannot read AEM file"), "{msg}");
    // A loader gets the resolved path and the segment's span.
    let seen = std::sync::Mutex::new(None);
    let _ = adkit::study::mission::attitude_law_with(&sc, &|p, t0, t1| {
        *seen.lock().unwrap() = Some((p.to_path_buf(), t0, t1));
        Err("stop".into())
    });
    assert_eq!(
        seen.into_inner().unwrap(),
        Some((std::path::PathBuf::from("plans/plan.aem"), 0.0, 60.0))
    );
}

/// `examples/imaging-day`: a dozen target passes, two downlinks and a Sun
/// calibration. The law builds (every slew fits, every target rises), and
/// by an independent construction (WGS-84 site, Earth turned by GMST) each
/// target is at least 45° above the site's horizon at the middle of its
/// segment and 10° at both edges, imaged in daylight (Sun above 10° at the
/// site), with the imager through the site to 1e-9 rad; the Sun
/// calibration is flown in sunlight.
#[test]
fn val_the_imaging_day_example_flies() {
    use adkit::constants::{EARTH_RADIUS_KM, WGS84_FLATTENING};
    use adkit::ephem::SunMoonSource;
    use adkit::scenario::ScheduleMode;
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/imaging-day/scenario.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let sc = load_scenario(path, &text, &[]).unwrap().scenario;
    let law = adkit::study::mission::attitude_law(&sc).unwrap();
    let m = sc.mission.as_ref().unwrap();
    let segs = &m.schedule.as_ref().unwrap().segments;
    let earth = EarthRotation::at_epoch(m.start);
    let sun = adkit::ephem::almanac::AlmanacSunMoon { epoch: m.start };
    let (mut images, mut downlinks, mut sun_cals) = (0, 0, 0);
    for g in segs {
        match &g.mode {
            ScheduleMode::Target { site, .. } => {
                if g.name.starts_with("img-") {
                    images += 1;
                } else {
                    downlinks += 1;
                }
                let (phi, lam) = (site.lat_rad, site.lon_rad);
                let e2 = WGS84_FLATTENING * (2.0 - WGS84_FLATTENING);
                let n = EARTH_RADIUS_KM / (1.0 - e2 * phi.sin().powi(2)).sqrt();
                let site_ecef = Vector3::new(
                    (n + site.alt_km) * phi.cos() * lam.cos(),
                    (n + site.alt_km) * phi.cos() * lam.sin(),
                    (n * (1.0 - e2) + site.alt_km) * phi.sin(),
                );
                let up_ecef = Vector3::new(phi.cos() * lam.cos(), phi.cos() * lam.sin(), phi.sin());
                let mid = 0.5 * (g.start_s + g.end_s);
                for (t, min_el_deg) in [(g.start_s, 10.0), (mid, 45.0), (g.end_s - 1e-6, 10.0)] {
                    let (r, v) = state(&sc, t);
                    let to_eci = earth.dcm_eci_from_ecef(t);
                    let site_eci = to_eci * site_ecef;
                    let los = (site_eci - r).normalize();
                    let up = to_eci * up_ecef;
                    let el = (-los).dot(&up).asin().to_degrees();
                    assert!(el > min_el_deg, "{} at {t}: elevation {el}°", g.name);
                    let s = sun.sun_eci(t);
                    if g.name.starts_with("img-") && t == mid {
                        let sun_el = s.dot(&up).asin().to_degrees();
                        assert!(sun_el > 10.0, "{}: Sun at {sun_el}°", g.name);
                    }
                    let a = law.sample(t, &r, &v, &s);
                    let z = a.dcm_eci_from_body * Vector3::z();
                    let miss = z.cross(&los).norm().asin();
                    assert!(z.dot(&los) > 0.0 && miss < 1e-9, "{}: {miss} rad", g.name);
                }
            }
            ScheduleMode::NadirYawSteering => downlinks += 1,
            ScheduleMode::Sun { .. } => {
                sun_cals += 1;
                for t in [g.start_s, g.end_s] {
                    let (r, _) = state(&sc, t);
                    let s = sun.sun_eci(t).into_inner();
                    // Sunlit: not in the Earth's cylindrical shadow.
                    assert!(r.dot(&s) > 0.0 || r.cross(&s).norm() > EARTH_RADIUS_KM);
                }
            }
            other => panic!("unexpected mode {other:?}"),
        }
    }
    assert_eq!((images, downlinks, sun_cals), (12, 2, 1));
    assert!(law.breakpoints_s().len() >= 2 * segs.len());
}

/// A spin about the mean-of-date z axis, for AEM files.
struct Spin;

impl adkit::attitude::AttitudeProfile for Spin {
    fn dcm_eci_from_body(&self, t_s: f64) -> nalgebra::Rotation3<f64> {
        nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 0.01 * t_s)
    }
    fn body_rate_body(&self, _t_s: f64) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, 0.01)
    }
}

/// Two `aem` segments naming one file and a third naming another: each
/// file is read once (not once per segment), and the records of all files
/// count against one limit, refused naming the segment's key.
#[test]
fn aem_files_are_read_once_per_path_and_their_records_bounded_together() {
    let d = tempfile::tempdir().unwrap();
    let epoch = adkit::time::parse_epoch("2026-01-01T00:00:00 UTC").unwrap();
    let times: Vec<f64> = (0..=40).map(|k| 2950.0 + 50.0 * k as f64).collect();
    let opts = adkit::io::aem::AemWriteOptions::new("SAT", "2026-001A", "ADKIT-TEST", epoch);
    let text = adkit::io::aem::write_aem(
        &Spin,
        adkit::frame::InertialFrame::MeanOfDate,
        epoch,
        &times,
        &opts,
    )
    .unwrap();
    std::fs::write(d.path().join("a.aem"), &text).unwrap();
    std::fs::write(d.path().join("b.aem"), &text).unwrap();
    let seg = |name: &str, start: f64, file: &str| {
        format!("[[mission.attitude_schedule]]\nname = \"{name}\"\nstart_offset_s = {start}\nduration_s = 200.0\nmode = \"aem\"\nfile = \"{file}\"\n")
    };
    let extra = format!(
        "[mission.slew]\nrate_max_deg_per_s = 5.0\n\n{}{}{}",
        seg("one", 3000.0, "a.aem"),
        seg("two", 3600.0, "a.aem"),
        seg("three", 4200.0, "b.aem")
    );
    let origin = d.path().join("s.toml");
    let text = format!("{DEFAULT_SCENARIO_TOML}\n{extra}");
    let sc = load_scenario(
        origin.to_str().unwrap(),
        &text,
        &["mission.duration_days=1".to_string()],
    )
    .unwrap()
    .scenario;
    let files = adkit::study::mission::AemFiles::new(epoch);
    let schedule =
        adkit::study::mission::attitude_schedule_with(&sc, &|p, t0, t1| files.load(p, t0, t1))
            .unwrap()
            .unwrap();
    assert_eq!(schedule.segment_names().len(), 3);
    assert_eq!(files.files_read(), 2);
    // The public entry points share the files the same way and fly them.
    assert!(adkit::study::mission::attitude_schedule(&sc)
        .unwrap()
        .is_some());
    // 41 records a file: two files pass a limit of 100 only when the
    // shared one is counted once.
    let files = adkit::study::mission::AemFiles::with_record_limit(epoch, 100);
    assert!(
        adkit::study::mission::attitude_schedule_with(&sc, &|p, t0, t1| files.load(p, t0, t1))
            .is_ok()
    );
    let files = adkit::study::mission::AemFiles::with_record_limit(epoch, 60);
    let e = adkit::study::mission::attitude_schedule_with(&sc, &|p, t0, t1| files.load(p, t0, t1))
        .unwrap_err();
    assert!(matches!(e, MissionError::Input(_)), "{e}");
    let msg = e.to_string();
    for w in [
        "mission.attitude_schedule[2].file",
        "b.aem",
        "82 attitude records",
        "more than the 60 allowed",
    ] {
        assert!(msg.contains(w), "{msg:?} lacks {w:?}");
    }
}
