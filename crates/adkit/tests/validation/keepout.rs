//! Keep-out geometry against closed forms, symmetry and the paper.

use adkit::attitude::{EulerOffsets, LvlhHold};
use adkit::keepout::{scan, Body, LvlhScene, ScanSettings};
use adkit::scenario::Scenario;
use adkit::study::keepout::analyse as analyse_scenario;
use nalgebra::Vector3;

/// Closed form for LVLH hold with the Sun fixed over the orbit: with B the
/// Sun's elevation above the orbit plane (toward +ĥ) and the boresight's LVLH
/// components split into an in-plane magnitude r and a component b_n along
/// +ĥ (= −y_lvlh), the boresight·Sun product is `r cos B cos(nt − φ) + b_n
/// sin B`, so the minimum angle is `acos(r cos B + b_n sin B)`.
fn closed_form_min_sun_deg(sc: &Scenario, tracker: usize, attitude: usize, season: usize) -> f64 {
    let b = sc.attitude_cases[attitude].offsets.dcm_lvlh_from_body()
        * sc.trackers[tracker].boresight_body.into_inner();
    let s = adkit::ephem::SunMoonSource::sun_eci(&sc.seasons[season].sun, 0.0);
    let beta = s.dot(&sc.orbit.normal_eci()).asin();
    let r = (b.x * b.x + b.z * b.z).sqrt();
    let bn = -b.y;
    (r * beta.cos() + bn * beta.sin())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

#[test]
fn val_min_sun_angle_closed_form() {
    let sc = Scenario::paper_default();
    let study = analyse_scenario(&sc);
    for (ti, tr) in sc.trackers.iter().enumerate() {
        for (ai, a) in sc.attitude_cases.iter().enumerate() {
            for (si, s) in sc.seasons.iter().enumerate() {
                let c = study.case(&tr.name, &a.name, &s.name).unwrap();
                let expect = closed_form_min_sun_deg(&sc, ti, ai, si);
                let got = c.min_sun.angle_rad.to_degrees();
                assert!(
                    (got - expect).abs() < 1e-6,
                    "{} {} {}: {got} vs {expect}",
                    tr.name,
                    a.name,
                    s.name
                );
            }
        }
    }
}

#[test]
fn val_closed_form_over_node_times() {
    // The same closed form for other node times and altitudes.
    for (ltan, h) in [(6.0, 500.0), (9.0, 685.0), (13.5, 800.0), (18.0, 1200.0)] {
        let sc = Scenario::from_raw("t", &{
            let mut raw: adkit::scenario::raw::RawScenario =
                toml::from_str(adkit::scenario::DEFAULT_SCENARIO_TOML).unwrap();
            raw.orbit.ltan_hours = Some(ltan);
            raw.orbit.altitude_km = h;
            raw.keepout.step_s = 5.0;
            raw
        })
        .unwrap();
        let study = analyse_scenario(&sc);
        for (ti, tr) in sc.trackers.iter().enumerate() {
            for (ai, a) in sc.attitude_cases.iter().enumerate() {
                for (si, s) in sc.seasons.iter().enumerate() {
                    let c = study.case(&tr.name, &a.name, &s.name).unwrap();
                    let expect = closed_form_min_sun_deg(&sc, ti, ai, si);
                    assert!((c.min_sun.angle_rad.to_degrees() - expect).abs() < 1e-6);
                }
            }
        }
    }
}

#[test]
fn val_mirror_symmetry_and_pitch_invariance() {
    // ST2 is ST1 mirrored x → −x. Over a full orbit the in-plane Sun phase
    // covers the circle, so the mirror cannot change a minimum; a roll about
    // x commutes with the mirror. A pitch offset is about the orbit normal,
    // the axis the LVLH frame already turns about: it only shifts the phase,
    // so every pitch case has the nominal minimum.
    let sc = Scenario::paper_default();
    let study = analyse_scenario(&sc);
    for a in &sc.attitude_cases {
        for s in &sc.seasons {
            let st1 = study
                .case("ST1", &a.name, &s.name)
                .unwrap()
                .min_sun
                .angle_rad;
            let st2 = study
                .case("ST2", &a.name, &s.name)
                .unwrap()
                .min_sun
                .angle_rad;
            assert!((st1 - st2).abs() < 1e-8, "{} {}", a.name, s.name);
            if a.name.starts_with("pitch") {
                let nominal = study
                    .case("ST1", "nominal", &s.name)
                    .unwrap()
                    .min_sun
                    .angle_rad;
                assert!((st1 - nominal).abs() < 1e-8);
            }
        }
    }
}

/// The paper's Tables 1-2 (min sun angle, deg), rows roll+30, roll−30,
/// pitch+30, pitch−30; columns equinox, summer, winter.
const PAPER_TABLE_1: [[f64; 3]; 4] = [
    [40.0, 41.0, 38.0],
    [72.0, 72.0, 68.0],
    [58.0, 60.0, 53.0],
    [58.0, 60.0, 53.0],
];
const PAPER_TABLE_2: [[f64; 3]; 4] = [
    [41.0, 42.0, 38.0],
    [72.0, 73.0, 68.0],
    [58.0, 60.0, 55.0],
    [45.0, 60.0, 55.0],
];

#[test]
fn val_paper_tables_come_from_unnormalised_boresights() {
    // The paper evaluated eq. 4 with its printed vectors [±0.5, −0.5, −0.5],
    // whose norm is √0.75: since acos is monotonic, its minimum is
    // acos(√0.75 · cos(true minimum)). Every published cell but one is then
    // reproduced to 2°; Table 2 pitch−30 equinox (45) breaks the pitch
    // invariance and the mirror symmetry at once, so it is a misprint.
    let sc = Scenario::paper_default();
    let study = analyse_scenario(&sc);
    let rows = ["roll+30", "roll-30", "pitch+30", "pitch-30"];
    let cols = ["equinox", "summer", "winter"];
    let mut worst: f64 = 0.0;
    for (tracker, table) in [("ST1", PAPER_TABLE_1), ("ST2", PAPER_TABLE_2)] {
        for (r, row) in rows.iter().enumerate() {
            for (c, col) in cols.iter().enumerate() {
                let true_min = study.case(tracker, row, col).unwrap().min_sun.angle_rad;
                let paper_method = (0.75f64.sqrt() * true_min.cos()).acos().to_degrees();
                let d = (paper_method - table[r][c]).abs();
                if tracker == "ST2" && *row == "pitch-30" && *col == "equinox" {
                    assert!(d > 10.0, "the misprinted cell");
                    continue;
                }
                worst = worst.max(d);
                assert!(
                    d < 2.0,
                    "{tracker} {row} {col}: paper {} vs {paper_method}",
                    table[r][c]
                );
                // And the physically right value is smaller by 3-12°.
                assert!(true_min.to_degrees() < paper_method - 2.5);
            }
        }
    }
    assert!(worst > 0.5, "the comparison is not trivially exact");
}

#[test]
fn val_paper_figure_3() {
    // ST2, winter, roll +30: the paper's minimum is 38° "over the latitude of
    // about 10 degree North". The latitude of the minimum does not depend on
    // the normalisation; the paper-method value is acos(√0.75·cos(min)).
    let sc = Scenario::paper_default();
    let study = analyse_scenario(&sc);
    let c = study.case("ST2", "roll+30", "winter").unwrap();
    let lat = c.min_sun.latitude_rad.to_degrees();
    assert!((5.0..15.0).contains(&lat), "latitude of the minimum {lat}");
    let paper_method = (0.75f64.sqrt() * c.min_sun.angle_rad.cos())
        .acos()
        .to_degrees();
    assert!((paper_method - 38.0).abs() < 0.6, "{paper_method}");
    // Ascending-node side of the orbit: within the first quarter.
    assert!(c.min_sun.t_s < sc.orbit.period_s() / 4.0);
    // The physically right minimum violates the 30° keep-out.
    assert!(!c.sun_keepout_ok());
}

#[test]
fn val_violation_duration_closed_form() {
    // For ST2 winter roll+30 the Sun is inside 30° while
    // A cos(nt − φ) + C > cos 30°, A = r cos B, C = b_n sin B, so the
    // violation lasts 2·acos((cos 30° − C)/A)/n.
    let sc = Scenario::paper_default();
    let (ti, ai, si) = (
        1,
        sc.attitude_index("roll+30").unwrap(),
        sc.season_index("winter").unwrap(),
    );
    let b = sc.attitude_cases[ai].offsets.dcm_lvlh_from_body()
        * sc.trackers[ti].boresight_body.into_inner();
    let s = adkit::ephem::SunMoonSource::sun_eci(&sc.seasons[si].sun, 0.0);
    let beta = s.dot(&sc.orbit.normal_eci()).asin();
    let (a, c0) = (
        (b.x * b.x + b.z * b.z).sqrt() * beta.cos(),
        -b.y * beta.sin(),
    );
    let expect =
        2.0 * ((30f64.to_radians().cos() - c0) / a).acos() / sc.orbit.mean_motion_rad_per_s();
    let study = analyse_scenario(&sc);
    let case = study.case("ST2", "roll+30", "winter").unwrap();
    // The minimum is 10° after the node, so the violation straddles t = 0 and
    // the one-orbit scan holds it as two pieces: [0, e] and [s, T].
    let sun: Vec<_> = case
        .violations
        .iter()
        .filter(|v| v.body == Body::Sun)
        .collect();
    assert_eq!(sun.len(), 2);
    assert_eq!(sun[0].interval.start_s, 0.0);
    assert!((sun[1].interval.end_s - sc.keepout.duration_s).abs() < 1e-9);
    let total: f64 = sun.iter().map(|v| v.interval.duration_s()).sum();
    assert!((total - expect).abs() < 0.01, "{total} vs {expect}");
    let blocked: f64 = case
        .violations
        .iter()
        .map(|v| v.interval.duration_s())
        .sum();
    assert!((case.availability - (1.0 - blocked / sc.keepout.duration_s)).abs() < 1e-12);
}

#[test]
fn val_intervals_agree_with_dense_sampling() {
    // Coarse 20 s sampling plus bisection against 0.01 s brute-force sampling.
    let sc = Scenario::paper_default();
    let hold = LvlhHold::new(sc.orbit, EulerOffsets::from_deg(30.0, 0.0, 0.0));
    let scene = LvlhScene::seasonal(hold, &sc.seasons[2].sun);
    let mut settings = ScanSettings {
        duration_s: sc.orbit.period_s(),
        step_s: 20.0,
        atmosphere_height_km: 0.0,
        tolerance_s: 1e-3,
    };
    let coarse = scan(&scene, &sc.trackers, &settings);
    settings.step_s = 0.01;
    let dense = scan(
        &scene,
        &sc.trackers[1..2],
        &ScanSettings {
            tolerance_s: 1e-9,
            ..settings
        },
    );
    let dense_edges: Vec<f64> = {
        let t = &dense.times_s;
        let m: Vec<f64> = dense.trackers[0]
            .sun_rad
            .iter()
            .map(|a| a - 30f64.to_radians())
            .collect();
        (1..m.len())
            .filter(|&i| (m[i - 1] < 0.0) != (m[i] < 0.0))
            .map(|i| t[i])
            .collect()
    };
    let v = &coarse.trackers[1].violations;
    assert_eq!(v.len(), 2);
    assert_eq!(dense_edges.len(), 2);
    // Interior edges: the end of the first piece and the start of the second.
    assert!(
        (v[0].interval.end_s - dense_edges[0]).abs() < 0.1,
        "{} vs {}",
        v[0].interval.end_s,
        dense_edges[0]
    );
    assert!((v[1].interval.start_s - dense_edges[1]).abs() < 0.1);
}

#[test]
fn val_earth_limb_by_hand() {
    // Nominal ST1 boresight [1, −1, −1]/√3 in LVLH: angle to nadir (+z) is
    // acos(−1/√3) = 125.264°; the Earth's angular radius at 685 km is
    // asin(6378.137/7063.137) = 64.558°; the limb angle is 60.706°.
    let sc = Scenario::paper_default();
    let study = analyse_scenario(&sc);
    let nominal = study.case("ST1", "nominal", "equinox").unwrap();
    let expect =
        (-1.0 / 3f64.sqrt()).acos().to_degrees() - (6378.137f64 / 7063.137).asin().to_degrees();
    assert!((nominal.min_earth_limb.angle_rad.to_degrees() - expect).abs() < 1e-6);
    assert!((expect - 60.706).abs() < 1e-3);
    // A roll of −30° tips the boresight toward nadir by up to 30°.
    for c in &study.cases {
        assert!(
            c.earth_keepout_ok(),
            "{} {} {}",
            c.tracker,
            c.attitude,
            c.season
        );
    }
    // With an atmosphere the limb angle shrinks by the extra angular radius.
    let mut sc2 = sc.clone();
    sc2.keepout.atmosphere_height_km = 100.0;
    let s2 = analyse_scenario(&sc2);
    let d = nominal.min_earth_limb.angle_rad
        - s2.case("ST1", "nominal", "equinox")
            .unwrap()
            .min_earth_limb
            .angle_rad;
    let expect_d = (6478.137f64 / 7063.137).asin() - (6378.137f64 / 7063.137).asin();
    assert!((d - expect_d).abs() < 1e-9);
}

#[test]
fn val_moon_angle_fixed_direction() {
    // A fixed Moon along the Sun direction gives the Sun's angles exactly,
    // and its margin is offset by the Moon's angular radius.
    let mut sc = Scenario::paper_default();
    for s in &mut sc.seasons {
        let sun = adkit::ephem::SunMoonSource::sun_eci(&s.sun, 0.0);
        s.sun.moon_eci = Some(sun);
    }
    for t in &mut sc.trackers {
        t.moon_keepout_rad = Some(10f64.to_radians());
    }
    let study = analyse_scenario(&sc);
    for c in &study.cases {
        let m = c.min_moon.unwrap();
        assert!((m.angle_rad - c.min_sun.angle_rad).abs() < 1e-9);
        let r = (1737.4f64 / 384_400.0).asin();
        assert!((c.moon_margin_rad.unwrap() - (m.angle_rad - r - 10f64.to_radians())).abs() < 1e-9);
    }
    let _ = Vector3::<f64>::zeros();
}

#[test]
fn val_placement_search() {
    // The search evaluates each boresight with the same engine as the study:
    // the paper's ST1 evaluated alone reproduces the study's worst margins.
    let sc = Scenario::paper_default();
    let study = analyse_scenario(&sc);
    let paper =
        adkit::study::placement::evaluate(&sc, &sc.trackers[0], sc.trackers[0].boresight_body, 1.0);
    let worst_sun = study
        .cases
        .iter()
        .filter(|c| c.tracker == "ST1")
        .map(|c| c.sun_margin_rad)
        .fold(f64::INFINITY, f64::min);
    assert!((paper.worst_sun_margin_rad - worst_sun).abs() < 1e-9);
    assert_eq!(paper.worst_case.attitude, "roll+30");
    assert_eq!(paper.worst_case.season, "winter");
    // A 10° grid finds placements that meet both keep-outs, and the best is
    // better than the paper's by more than the grid can err (a margin moves
    // by at most the boresight's displacement, ≤ 10°/√2·√2 = 10° here).
    let best = adkit::study::placement::search(&sc, 10.0, 5);
    assert_eq!(best.len(), 5);
    assert!(best.windows(2).all(|w| w[0].score() >= w[1].score()));
    assert!(best[0].score() > 0.0);
    assert!(best[0].score() > paper.score());
    // Refining around the best on a 1° grid cannot gain more than 10°.
    let b = best[0].boresight_body.into_inner();
    let mut refined = best[0].score();
    for dx in -5..=5 {
        for dy in -5..=5 {
            let d = Vector3::new(b.x + dx as f64 * 0.0175, b.y + dy as f64 * 0.0175, b.z);
            let c = adkit::study::placement::evaluate(
                &sc,
                &sc.trackers[0],
                nalgebra::Unit::new_normalize(d),
                30.0,
            );
            refined = refined.max(c.score());
        }
    }
    assert!(refined - best[0].score() < 10f64.to_radians());
}
