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

// ---------------------------------------------------------------------------
// Earth shadow and the sunlit/dark limb, against independent constructions.

/// A small deterministic generator (xorshift) for random geometry.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn unit(&mut self) -> Vector3<f64> {
        loop {
            let v = Vector3::new(
                2.0 * self.next() - 1.0,
                2.0 * self.next() - 1.0,
                2.0 * self.next() - 1.0,
            );
            if v.norm() > 0.1 && v.norm() < 1.0 {
                return v.normalize();
            }
        }
    }
}

/// Does the ray from `p` along `d` meet the sphere of radius `radius` at the
/// origin ahead of `p`? (The quadratic |p + λd|² = R² with a root λ > 0.)
fn ray_hits_sphere(p: &Vector3<f64>, d: &Vector3<f64>, radius: f64) -> bool {
    let b = p.dot(d);
    let c = p.norm_squared() - radius * radius;
    let disc = b * b - c;
    disc >= 0.0 && (-b + disc.sqrt()) > 0.0
}

/// Hidden by the independent construction: every ray to the rim of the
/// body's disk (256 points) and to its centre meets the Earth.
fn hidden_by_rays(p: &Vector3<f64>, dir: &Vector3<f64>, body_radius_rad: f64, radius: f64) -> bool {
    let e1 = dir.cross(&Vector3::new(0.3, -0.5, 0.8)).normalize();
    let e2 = dir.cross(&e1);
    ray_hits_sphere(p, dir, radius)
        && (0..256).all(|k| {
            let phi = f64::from(k) * std::f64::consts::TAU / 256.0;
            let d = dir * body_radius_rad.cos()
                + (e1 * phi.cos() + e2 * phi.sin()) * body_radius_rad.sin();
            ray_hits_sphere(p, &d, radius)
        })
}

fn snapshot(r: Vector3<f64>, sun: Vector3<f64>) -> adkit::keepout::Snapshot {
    adkit::keepout::Snapshot {
        r_eci_km: r,
        dcm_eci_from_body: nalgebra::Rotation3::identity(),
        sun_eci: nalgebra::Unit::new_normalize(sun),
        moon: Some(adkit::ephem::BodyDirection {
            dir_eci: nalgebra::Unit::new_normalize(sun),
            angular_radius_rad: 0.0045,
        }),
    }
}

#[test]
fn val_earth_shadow_against_ray_sphere_intersection() {
    use adkit::keepout::visibility::{
        moon_visibility_rad, sun_angular_radius_rad, sun_visibility_rad,
    };
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let (mut hidden, mut visible) = (0, 0);
    for i in 0..4000 {
        let atm = if i % 2 == 0 { 0.0 } else { 100.0 };
        let radius = adkit::constants::EARTH_RADIUS_KM + atm;
        let r = rng.unit() * (6800.0 + 30_000.0 * rng.next() * rng.next());
        // Sun directions near the Earth's disk edge, where it matters.
        let nadir = -r.normalize();
        let rho = (radius / r.norm()).asin();
        let off = rho * (0.8 + 0.4 * rng.next());
        let side = nadir.cross(&rng.unit()).normalize();
        let s = nadir * off.cos() + side * off.sin();
        let snap = snapshot(r, s);
        let v = sun_visibility_rad(&snap, atm);
        let vm = moon_visibility_rad(&snap, atm).unwrap();
        // The rim is sampled at 256 points: skip a band of 1e-5 rad.
        if v.abs() > 1e-5 {
            let by_rays = hidden_by_rays(&r, &s, sun_angular_radius_rad(), radius);
            assert_eq!(v < 0.0, by_rays, "sun: v {v} r {r:?}");
            if by_rays {
                hidden += 1;
            } else {
                visible += 1;
            }
        }
        if vm.abs() > 1e-5 {
            assert_eq!(
                vm < 0.0,
                hidden_by_rays(&r, &s, 0.0045, radius),
                "moon: v {vm}"
            );
        }
    }
    assert!(hidden > 500 && visible > 500, "{hidden} {visible}");
}

#[test]
fn val_nearest_limb_point_and_its_side_by_brute_force() {
    use adkit::keepout::visibility::{nearest_limb_point_km, LimbSide};
    use adkit::keepout::TrackerGeometry;
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let (mut dark, mut sunlit) = (0, 0);
    for _ in 0..300 {
        let atm = 50.0 * rng.next();
        let radius = adkit::constants::EARTH_RADIUS_KM + atm;
        let r = rng.unit() * (6700.0 + 2000.0 * rng.next());
        let b = rng.unit();
        let sun = rng.unit();
        let tr = TrackerGeometry::new(
            "T".into(),
            TrackerGeometry::mounting_from_boresight(&nalgebra::Unit::new_normalize(b)),
            0.5,
            0.3,
            None,
        );
        let snap = snapshot(r, sun);
        // Independent: the limb is the circle of tangent points P·r = R² on
        // the sphere; scan it for the point whose direction from the
        // spacecraft is nearest the boresight.
        let rn = r.norm();
        let c = r * (radius * radius / (rn * rn));
        let rad = (radius * radius - radius.powi(4) / (rn * rn)).sqrt();
        let e1 = r.cross(&Vector3::new(0.2, 0.7, -0.4)).normalize();
        let e2 = r.normalize().cross(&e1);
        let point = |phi: f64| c + (e1 * phi.cos() + e2 * phi.sin()) * rad;
        let cos_to_b = |phi: f64| (point(phi) - r).normalize().dot(&b);
        let mut best = (0.0, f64::NEG_INFINITY);
        for k in 0..36_000 {
            let phi = f64::from(k) * std::f64::consts::TAU / 36_000.0;
            let v = cos_to_b(phi);
            if v > best.1 {
                best = (phi, v);
            }
        }
        let brute = point(best.0);
        let ours = nearest_limb_point_km(&tr, &snap, atm);
        // The scan's resolution is 2π/36000 of a circle of radius ≤ R.
        assert!((brute - ours).norm() < 2.0, "{brute:?} vs {ours:?}");
        let tau = brute.normalize().dot(&sun);
        if tau.abs() > 1e-3 {
            let side = LimbSide::at(&tr, &snap, atm);
            assert_eq!(side == LimbSide::Sunlit, tau > 0.0);
            if tau > 0.0 {
                sunlit += 1;
            } else {
                dark += 1;
            }
        }
    }
    assert!(dark > 50 && sunlit > 50);
}

/// A scan's violations hold exactly where the rules say, pointwise: the Sun
/// where its margin is negative and it is visible, the limb where the
/// margin under the side's keep-out is negative.
#[test]
fn val_scan_violations_follow_shadow_and_limb_side_pointwise() {
    use adkit::keepout::visibility::{limb_margin_rad, sun_visibility_rad};
    use adkit::keepout::{Angles, Scene, TrackerGeometry};
    let sc = Scenario::paper_default();
    // Summer (the orbit passes through eclipse) and a tracker near the
    // anti-Sun side of the orbit plane, tilted toward the limb.
    let hold = LvlhHold::new(sc.orbit, EulerOffsets::from_deg(0.0, 0.0, 0.0));
    let season = sc.season_index("summer").unwrap();
    let scene = LvlhScene::seasonal(hold, &sc.seasons[season].sun);
    // In LVLH hold the limb angle is constant: ~15° from the limb, between
    // a 20° sunlit keep-out (violated) and a 10° dark one (not).
    let rho = adkit::keepout::earth_angular_radius_rad(sc.orbit.radius_km(), 0.0);
    let off_nadir = rho + 15f64.to_radians();
    let b = nalgebra::Unit::new_normalize(Vector3::new(off_nadir.sin(), 0.0, off_nadir.cos()));
    let tr = TrackerGeometry::new(
        "T".into(),
        TrackerGeometry::mounting_from_boresight(&b),
        100f64.to_radians(),
        20f64.to_radians(),
        None,
    )
    .with_dark_limb_keepout(10f64.to_radians());
    let settings = ScanSettings {
        duration_s: sc.orbit.period_s(),
        step_s: 5.0,
        atmosphere_height_km: 0.0,
        tolerance_s: 1e-3,
    };
    let out = scan(&scene, std::slice::from_ref(&tr), &settings);
    let v = &out.trackers[0].violations;
    let inside = |body: Body, t: f64| v.iter().any(|x| x.body == body && x.interval.contains(t));
    let (mut sun_hidden_violated, mut sun_seen, mut limb_seen, mut limb_clear) = (0, 0, 0, 0);
    for k in 0..20_000 {
        let t = (f64::from(k) + 0.37) * settings.duration_s / 20_000.0;
        let snap = scene.snapshot(t);
        let a = Angles::at(&tr, &snap, 0.0);
        let vis = sun_visibility_rad(&snap, 0.0);
        let m = a.sun_rad - tr.sun_keepout_rad;
        if m.abs() > 1e-6 && vis.abs() > 1e-6 {
            assert_eq!(inside(Body::Sun, t), m < 0.0 && vis >= 0.0, "sun at {t}");
            sun_hidden_violated += usize::from(m < 0.0 && vis < 0.0);
            sun_seen += usize::from(m < 0.0 && vis >= 0.0);
        }
        let (lm, _) = limb_margin_rad(&tr, &snap, 0.0);
        if lm.abs() > 1e-6 {
            assert_eq!(inside(Body::EarthLimb, t), lm < 0.0, "limb at {t}");
            limb_seen += usize::from(lm < 0.0);
            limb_clear += usize::from(lm >= 0.0);
        }
    }
    // Every case occurs: the Sun inside its keep-out both hidden and seen,
    // the limb keep-out violated (sunlit) and clear (dark).
    assert!(
        sun_hidden_violated > 100 && sun_seen > 100,
        "{sun_hidden_violated} {sun_seen}"
    );
    assert!(
        limb_seen > 100 && limb_clear > 100,
        "{limb_seen} {limb_clear}"
    );
    // The limb violations are labelled sunlit; the worst margin is on the
    // sunlit side, 15° − 20°.
    assert!(v
        .iter()
        .filter(|x| x.body == Body::EarthLimb)
        .all(|x| x.limb_side == Some(adkit::keepout::visibility::LimbSide::Sunlit)));
    let w = out.trackers[0].earth_limb_margin_rad.to_degrees();
    assert!((w + 5.0).abs() < 1e-6, "{w}");
}

#[test]
fn val_paper_roll30_sun_violations_are_in_sunlight() {
    // The paper's placement violates its 30° Sun keep-out at roll+30: check
    // with the ray construction that the Sun is visible over every
    // violation, so the shadow rule leaves the verdicts as they were.
    let sc = Scenario::paper_default();
    let study = analyse_scenario(&sc);
    let mut failing = 0;
    for c in &study.cases {
        if c.sun_margin_rad < 0.0 {
            failing += 1;
            assert_eq!(c.attitude, "roll+30", "{} {}", c.tracker, c.season);
            assert!(!c.sun_keepout_ok());
            // Geometric and visible minima agree.
            assert_eq!(c.sun_visible_margin_rad, Some(c.sun_margin_rad));
            let ai = sc.attitude_index(&c.attitude).unwrap();
            let si = sc.season_index(&c.season).unwrap();
            let scene = LvlhScene::seasonal(
                LvlhHold::new(sc.orbit, sc.attitude_cases[ai].offsets),
                &sc.seasons[si].sun,
            );
            let sun: Vec<_> = c
                .violations
                .iter()
                .filter(|v| v.body == Body::Sun)
                .collect();
            assert!(!sun.is_empty());
            for v in sun {
                for f in [0.0, 0.25, 0.5, 0.75, 1.0] {
                    let t = v.interval.start_s + f * v.interval.duration_s();
                    let snap = adkit::keepout::Scene::snapshot(&scene, t);
                    assert!(!hidden_by_rays(
                        &snap.r_eci_km,
                        &snap.sun_eci,
                        adkit::keepout::visibility::sun_angular_radius_rad(),
                        adkit::constants::EARTH_RADIUS_KM
                    ));
                }
            }
        }
    }
    assert_eq!(failing, 4, "ST1 and ST2 at roll+30 in two seasons");
}

#[test]
fn val_k_of_n_verdict_follows_the_heads() {
    use adkit::interval::{intersect_all, union, Interval};
    use adkit::requirements::{availability_verdict, keepout_verdicts, RequirementKind};
    use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML};
    for k in [1usize, 2] {
        let sc = load_scenario(
            "t",
            DEFAULT_SCENARIO_TOML,
            &[format!("requirements.trackers_available_min={k}")],
        )
        .unwrap()
        .scenario;
        let study = analyse_scenario(&sc);
        let v = availability_verdict(&study).unwrap();
        assert_eq!(v.kind, RequirementKind::TrackersAvailable);
        assert_eq!(v.cases_total, sc.attitude_cases.len() * sc.seasons.len());
        // Independently: per scene, the times with fewer than k of the two
        // heads are the union (k = 2) or the intersection (k = 1) of their
        // violation sets.
        let mut failing = 0;
        for s in &study.scenes {
            let sets: Vec<Vec<Interval>> = sc
                .trackers
                .iter()
                .map(|t| {
                    let c = study.case(&t.name, &s.attitude, &s.season).unwrap();
                    union(c.violations.iter().map(|v| v.interval).collect())
                })
                .collect();
            let expect = if k == 2 {
                union(sets.concat())
            } else {
                intersect_all(&sets)
            };
            assert_eq!(s.k_of_n.short, expect, "{} {}", s.attitude, s.season);
            failing += usize::from(!expect.is_empty());
        }
        assert_eq!(v.cases_failing, failing);
        if k == 2 {
            // Every head must be available: the headline fails exactly when
            // some per-head verdict fails.
            let heads = keepout_verdicts(&sc.trackers, &study);
            assert_eq!(v.passed, heads.iter().all(|h| h.passed));
            assert!(!v.passed);
        }
    }
}
