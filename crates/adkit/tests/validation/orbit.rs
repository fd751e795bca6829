//! TLE/SGP4 against Vallado's verification results, and the J2 Keplerian
//! model against SGP4.
//!
//! Reference: `tests/data/sgp4_verification.toml`, a subset of SGP4-VER.TLE
//! with the TEME states of tcppver.out (Vallado, Crawford, Hujsak & Kelso,
//! "Revisiting Spacetrack Report #3", AIAA 2006-6753); the file says where
//! each number comes from.
//!
//! Tolerance: 1e-5 km (1 cm) in position and 1e-8 km/s (0.01 mm/s) in
//! velocity, near Earth and deep space alike. tcppver.out prints 1e-8 km and
//! 1e-9 km/s; the sgp4 crate reproduces it to better than 1e-6 km in its own
//! tests, and the differences are floating-point evaluation order, far below
//! SGP4's km-level accuracy. Measured here (all 51 states, 10 cases):
//! max 7.3e-9 km and 7.7e-10 km/s, i.e. the printed rounding. The
//! resonant deep-space cases (08195, 24208) integrate in 720-min steps and
//! the 4632 case is backwards through a Lyddane switch, so a looser
//! platform-dependent tolerance could be justified for them; none is needed.
//!
//! Wrong-mode check: the sgp4 crate's default mode (WGS-84 and IAU
//! sidereal/epoch expressions instead of AFSPC's WGS-72) misses tcppver.out
//! by up to 82 m on 00005, 06251, 08195 and 04632 (`default_mode_would_fail`),
//! so the agreement above really pins the AFSPC-compatibility mode.

use adkit::orbit::kepler::KeplerianElements;
use adkit::orbit::tle::{tle_checksum, Sgp4Failure, TleOrbit, WGS72_EARTH_RADIUS_KM};
use adkit::orbit::{OrbitError, Trajectory};
use nalgebra::Vector3;
use serde::Deserialize;

const DATA: &str = include_str!("../data/sgp4_verification.toml");

const POS_TOL_KM: f64 = 1e-5;
const VEL_TOL_KM_S: f64 = 1e-8;

#[derive(Deserialize)]
struct Data {
    case: Vec<Case>,
}

#[derive(Deserialize)]
struct Case {
    norad: u64,
    description: String,
    line1: String,
    line2: String,
    vallado_line1: Option<String>,
    vallado_line2: Option<String>,
    states: Vec<[f64; 7]>,
    error_at_min: Option<f64>,
    error: Option<String>,
}

fn cases() -> Vec<Case> {
    let d: Data = toml::from_str(DATA).expect("sgp4_verification.toml parses");
    assert_eq!(d.case.len(), 10);
    d.case
}

fn split(s: &[f64; 7]) -> (f64, Vector3<f64>, Vector3<f64>) {
    (
        s[0],
        Vector3::new(s[1], s[2], s[3]),
        Vector3::new(s[4], s[5], s[6]),
    )
}

#[test]
fn val_sgp4_matches_vallado_tcppver() {
    let (mut worst_r, mut worst_v, mut n) = (0.0f64, 0.0f64, 0);
    for c in cases() {
        let tle = TleOrbit::from_lines(&c.line1, &c.line2)
            .unwrap_or_else(|e| panic!("{} ({}): {e}", c.norad, c.description));
        assert_eq!(tle.norad_id(), c.norad);
        for s in &c.states {
            let (t_min, r_ref, v_ref) = split(s);
            let (r, v) = tle
                .propagate_minutes(t_min)
                .unwrap_or_else(|e| panic!("{} t={t_min}: {e}", c.norad));
            let (dr, dv) = ((r - r_ref).norm(), (v - v_ref).norm());
            assert!(dr < POS_TOL_KM, "{} t={t_min}: |Δr| = {dr} km", c.norad);
            assert!(dv < VEL_TOL_KM_S, "{} t={t_min}: |Δv| = {dv} km/s", c.norad);
            worst_r = worst_r.max(dr);
            worst_v = worst_v.max(dv);
            n += 1;
            // The Trajectory interface in seconds gives the same state (no
            // leap second falls inside any of these spans).
            let (r2, v2) = tle.state_eci(t_min * 60.0).unwrap();
            assert!((r2 - r).norm() < 1e-9 && (v2 - v).norm() < 1e-12);
        }
        if let (Some(t_err), Some(kind)) = (c.error_at_min, c.error.as_deref()) {
            let err = tle.propagate_minutes(t_err).unwrap_err();
            let OrbitError::Sgp4Propagation {
                norad_id,
                t_min,
                ref failure,
            } = err
            else {
                panic!("{}: {err:?}", c.norad)
            };
            assert_eq!((norad_id, t_min), (c.norad, t_err));
            let ok = match (kind, failure) {
                ("eccentricity", Sgp4Failure::EccentricityOutOfRange { .. }) => true,
                ("perturbed_eccentricity", Sgp4Failure::PerturbedEccentricityOutOfRange { .. }) => {
                    true
                }
                ("semi_latus_rectum", Sgp4Failure::NegativeSemiLatusRectum) => true,
                ("decayed", Sgp4Failure::Decayed { radius_km }) => {
                    *radius_km < WGS72_EARTH_RADIUS_KM
                }
                _ => false,
            };
            assert!(ok, "{}: expected {kind}, got {failure:?}", c.norad);
            // The message says when and what.
            let msg = err.to_string();
            assert!(msg.contains(&format!("NORAD {}", c.norad)), "{msg}");
            assert!(msg.contains("SGP4 error"), "{msg}");
        }
    }
    assert_eq!(n, 51);
    eprintln!("tcppver.out agreement over {n} states: max |Δr| = {worst_r:.1e} km, max |Δv| = {worst_v:.1e} km/s");
}

/// The values python-sgp4's test suite records for these failures.
#[test]
fn val_failure_values_match_the_reference_implementation() {
    let by_id = |id: u64| {
        let c = cases().into_iter().find(|c| c.norad == id).unwrap();
        let tle = TleOrbit::from_lines(&c.line1, &c.line2).unwrap();
        match tle.propagate_minutes(c.error_at_min.unwrap()).unwrap_err() {
            OrbitError::Sgp4Propagation { failure, .. } => failure,
            e => panic!("{e:?}"),
        }
    };
    match by_id(22312) {
        Sgp4Failure::EccentricityOutOfRange { eccentricity } => {
            assert!((eccentricity + 0.001329).abs() < 5e-7, "{eccentricity}")
        }
        f => panic!("{f:?}"),
    }
    match by_id(28872) {
        // mrt = r / R⊕(WGS-72) = 0.996159.
        Sgp4Failure::Decayed { radius_km } => {
            assert!((radius_km / WGS72_EARTH_RADIUS_KM - 0.996159).abs() < 5e-7)
        }
        f => panic!("{f:?}"),
    }
    match by_id(33334) {
        Sgp4Failure::PerturbedEccentricityOutOfRange { eccentricity } => {
            assert!((eccentricity + 122.217193).abs() < 5e-7, "{eccentricity}")
        }
        f => panic!("{f:?}"),
    }
}

#[test]
fn val_vallado_lines_with_stale_checksums_are_rejected() {
    let mut checked = 0;
    for c in cases() {
        for (line, verbatim, fixed) in [
            (1u8, &c.vallado_line1, &c.line1),
            (2u8, &c.vallado_line2, &c.line2),
        ] {
            let Some(verbatim) = verbatim else { continue };
            let found = verbatim.chars().last().unwrap();
            let expected = tle_checksum(verbatim);
            assert_eq!(expected.to_string(), fixed[68..]);
            let (l1, l2) = if line == 1 {
                (verbatim.as_str(), c.line2.as_str())
            } else {
                (c.line1.as_str(), verbatim.as_str())
            };
            let err = TleOrbit::from_lines(l1, l2);
            if found.to_digit(10) == Some(u32::from(expected)) {
                assert!(err.is_ok(), "{}", c.norad);
            } else {
                assert_eq!(
                    err.unwrap_err(),
                    OrbitError::TleChecksum {
                        line,
                        expected,
                        found
                    },
                    "{} line {line}",
                    c.norad
                );
                checked += 1;
            }
        }
    }
    // 33333 lines 1 and 2, 33334 line 1.
    assert_eq!(checked, 3);
}

#[test]
fn default_mode_would_fail() {
    // The sgp4 crate's non-AFSPC mode on the same lines misses by up to
    // 82 m (measured), 10⁴ times the tolerance above.
    let mut worst: f64 = 0.0;
    for c in cases()
        .iter()
        .filter(|c| [5, 6251, 8195, 4632].contains(&c.norad))
    {
        let el = sgp4::Elements::from_tle(None, c.line1.as_bytes(), c.line2.as_bytes()).unwrap();
        let k = sgp4::Constants::from_elements(&el).unwrap();
        for s in &c.states {
            let (t_min, r_ref, _) = split(s);
            let p = k.propagate(sgp4::MinutesSinceEpoch(t_min)).unwrap();
            worst = worst.max((Vector3::from(p.position) - r_ref).norm());
        }
    }
    assert!(worst > 0.05, "{worst}");
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let c = &cases()[0];
    let (l1, l2) = (c.line1.as_str(), c.line2.as_str());
    // Bad checksum.
    let bad = format!("{}0", &l1[..68]);
    assert!(matches!(
        TleOrbit::from_lines(&bad, l2),
        Err(OrbitError::TleChecksum {
            line: 1,
            expected: 3,
            found: '0'
        })
    ));
    // Short line.
    assert!(matches!(
        TleOrbit::from_lines(l1, &l2[..50]),
        Err(OrbitError::TleLineLength {
            line: 2,
            length: 50
        })
    ));
    // Non-numeric field: RAAN "348.7242" → "348X7242" (column 21), with
    // the checksum recomputed so that the field check is reached.
    let mut nonnum = l2.to_string();
    nonnum.replace_range(20..21, "X");
    let fixed = format!("{}{}", &nonnum[..68], tle_checksum(&nonnum));
    let err = TleOrbit::from_lines(l1, &fixed).unwrap_err();
    assert!(
        matches!(
            err,
            OrbitError::TleField {
                line: 2,
                first: 18,
                last: 25,
                ..
            }
        ),
        "{err:?}"
    );
    // Decayed orbit: propagation errors whenever the radius is below the
    // WGS-72 surface (55–60 and 145–150 min for 28872); SGP4 itself goes on
    // "orbiting" through the Earth (120 min gives a state), which
    // check_span catches over a span.
    let decayed = cases().into_iter().find(|c| c.norad == 28872).unwrap();
    let tle = TleOrbit::from_lines(&decayed.line1, &decayed.line2).unwrap();
    for t_min in [55.0, 60.0, 145.0, 150.0] {
        assert!(
            matches!(
                tle.propagate_minutes(t_min),
                Err(OrbitError::Sgp4Propagation {
                    failure: Sgp4Failure::Decayed { .. },
                    ..
                })
            ),
            "t = {t_min}"
        );
    }
    assert!(tle.propagate_minutes(120.0).is_ok());
    match tle.check_span(0.0, 86_400.0, 60.0) {
        Err(OrbitError::Sgp4Propagation {
            t_min,
            failure: Sgp4Failure::Decayed { .. },
            ..
        }) => {
            assert!((50.0..55.0).contains(&t_min), "{t_min}")
        }
        other => panic!("{other:?}"),
    }
    assert!(tle.check_span(0.0, 50.0 * 60.0, 60.0).is_ok());
    assert!(tle.state_eci(f64::NAN).is_err());
    assert!(matches!(
        tle.check_span(0.0, 100.0, 0.0),
        Err(OrbitError::InvalidTimeStep { .. })
    ));
}

/// The secular J2 node rate (Vallado eq. 9-41) of the Keplerian model
/// against SGP4 for CBERS 2 (28057, sun-synchronous, e ≈ 10⁻⁴): the
/// osculating node of SGP4's states, averaged over one orbit to remove the
/// short-period J2 terms, at the start and two days later.
#[test]
fn j2_node_rate_agrees_with_sgp4() {
    let c = cases().into_iter().find(|c| c.norad == 28057).unwrap();
    let tle = TleOrbit::from_lines(&c.line1, &c.line2).unwrap();
    let n_rev_day = tle.elements().mean_motion;
    let period_min = 1440.0 / n_rev_day;
    let mean_node = |t0_min: f64| -> f64 {
        let k = 200;
        let (mut s, mut co) = (0.0, 0.0);
        for j in 0..k {
            let t = t0_min + period_min * j as f64 / k as f64;
            let (r, v) = tle.propagate_minutes(t).unwrap();
            let el = KeplerianElements::from_state_eci(tle.epoch(), r, v).unwrap();
            s += el.raan_rad.sin();
            co += el.raan_rad.cos();
        }
        s.atan2(co)
    };
    let days = 2.0;
    let sgp4_rate = (mean_node(days * 1440.0) - mean_node(0.0)).to_degrees() / days;
    // Keplerian model from the TLE's mean elements (a from the mean motion).
    let mu = adkit::constants::MU_EARTH_KM3_PER_S2;
    let n = n_rev_day * 2.0 * std::f64::consts::PI / 86_400.0;
    let e = tle.elements();
    let kep = KeplerianElements::new(
        tle.epoch(),
        (mu / (n * n)).cbrt(),
        e.eccentricity,
        e.inclination.to_radians(),
        e.right_ascension.to_radians(),
        e.argument_of_perigee.to_radians(),
        e.mean_anomaly.to_radians(),
    )
    .unwrap();
    let kep_rate = kep.j2_secular_rates().raan_rad_per_s.to_degrees() * 86_400.0;
    eprintln!("28057 node rate: SGP4 {sgp4_rate:.6}°/day, Keplerian J2 {kep_rate:.6}°/day");
    // Measured 1.5·10⁻³ (0.976 847 vs 0.978 359 °/day): SGP4's secular node
    // rate adds J2² and J4 terms (≈ 10⁻³ of the J2 term) and uses the
    // Brouwer mean motion and WGS-72; the bound is 3·10⁻³.
    assert!(
        (sgp4_rate / kep_rate - 1.0).abs() < 3e-3,
        "{sgp4_rate} vs {kep_rate}"
    );
}
