//! Dated keep-out timelines: event finding against dense sampling, Moon
//! geometry, and the all-blind logic.

use adkit::ephem::almanac::AlmanacSunMoon;
use adkit::ephem::SunMoonSource;
use adkit::keepout::timeline::timeline;
use adkit::keepout::{Angles, Body};
use adkit::scenario::{load_scenario, Scenario, DEFAULT_SCENARIO_TOML};

fn scenario(days: f64) -> Scenario {
    load_scenario(
        "t",
        DEFAULT_SCENARIO_TOML,
        &[
            format!("mission.duration_days={days}"),
            "mission.start=2026-04-10T00:00:00 UTC".into(),
        ],
    )
    .unwrap()
    .scenario
}

#[test]
fn val_timeline_edges_agree_with_dense_sampling() {
    // Four days around the worst Moon episode of 2026 for ST2. The event
    // finder with steps of up to 600 s (bounded by the rates) must find the
    // same intervals as with steps of at most 0.5 s, with edges within 0.1 s
    // of a 1 ms brute-force scan around each edge.
    let sc = scenario(4.0);
    let m = sc.mission.as_ref().unwrap();
    adkit::study::mission::with_scene(&sc, |scene| {
        let coarse = timeline(scene, &sc.trackers, m.duration_s, 600.0, 0.0, 1e-3).unwrap();
        let fine = timeline(scene, &sc.trackers, m.duration_s, 0.5, 0.0, 1e-3).unwrap();
        let moon = |tl: &adkit::keepout::timeline::Timeline, k: usize| {
            tl.trackers[k]
                .by_body
                .iter()
                .find(|(b, _)| *b == Body::Moon)
                .unwrap()
                .1
                .clone()
        };
        let mut checked = 0;
        for k in 0..2 {
            let (c, f) = (moon(&coarse, k), moon(&fine, k));
            assert_eq!(c.len(), f.len(), "tracker {k}");
            for (a, b) in c.iter().zip(&f) {
                assert!((a.start_s - b.start_s).abs() < 0.01 && (a.end_s - b.end_s).abs() < 0.01);
            }
            // Brute force around a few edges.
            for iv in c.iter().take(3) {
                for edge in [iv.start_s, iv.end_s] {
                    let tr = &sc.trackers[k];
                    let sign = |t: f64| {
                        Angles::at(tr, &scene.snapshot(t).unwrap(), 0.0)
                            .margin(tr, Body::Moon)
                            .unwrap()
                            < 0.0
                    };
                    let mut t = edge - 0.2;
                    let s0 = sign(t);
                    while t < edge + 0.2 && sign(t) == s0 {
                        t += 1e-3;
                    }
                    assert!((t - edge).abs() < 0.1, "edge {edge} vs brute {t}");
                    checked += 1;
                }
            }
        }
        assert!(checked >= 6, "the episode has Moon outages to check");
    })
    .unwrap();
}

#[test]
fn val_paper_trackers_are_never_moon_blind_together() {
    // ST1 and ST2 are acos(1/3) = 70.5° apart; the Moon would have to be
    // within 15° + 0.27° (its radius) of both, which needs ≤ 30.6°. So no
    // simultaneous Moon outage exists: the paper's "two sensors blocked
    // simultaneously" is a worst case the geometry rules out.
    let sc = scenario(30.0);
    let sep = sc.trackers[0]
        .boresight_body
        .angle(&sc.trackers[1].boresight_body)
        .to_degrees();
    assert!((sep - (1.0f64 / 3.0).acos().to_degrees()).abs() < 1e-9);
    let tl = adkit::study::mission::timeline(&sc, None).unwrap();
    let moon_all = &tl
        .all_blind_by_body
        .iter()
        .find(|(b, _)| *b == Body::Moon)
        .unwrap()
        .1;
    assert!(moon_all.is_empty());
    // Yet each tracker is Moon-blind sometimes in a month.
    for t in &tl.trackers {
        assert!(!t
            .by_body
            .iter()
            .find(|(b, _)| *b == Body::Moon)
            .unwrap()
            .1
            .is_empty());
    }
}

#[test]
fn val_moon_parallax_from_leo() {
    // From 7063 km the Moon's direction differs from the geocentric one by
    // up to asin(7063/363 000) ≈ 1.1°; the scene must use the spacecraft's.
    let sc = scenario(1.0);
    let m = sc.mission.as_ref().unwrap();
    let ephem = AlmanacSunMoon { epoch: m.start };
    adkit::study::mission::with_scene(&sc, |scene| {
        let mut max_deg: f64 = 0.0;
        for k in 0..100 {
            let t = k as f64 * 60.0;
            let topo = scene.snapshot(t).unwrap().moon.unwrap().dir_eci;
            let geo = ephem.moon(t).unwrap().dir_eci;
            max_deg = max_deg.max(topo.angle(&geo).to_degrees());
        }
        let moon_km = ephem.moon_position_eci_km(0.0).unwrap().norm();
        let bound = (sc.orbit.radius_km() / moon_km).asin().to_degrees();
        assert!(
            max_deg > 0.5 * bound && max_deg <= bound * 1.001,
            "{max_deg} vs {bound}"
        );
    })
    .unwrap();
}

#[test]
fn val_dated_verdicts_match_the_timeline() {
    use adkit::requirements::{dated_verdicts, RequirementKind};
    let sc = scenario(4.0);
    let tl = adkit::study::mission::timeline(&sc, None).unwrap();
    let v = dated_verdicts(&sc.trackers, &tl);
    let avail = v
        .iter()
        .find(|v| v.kind == RequirementKind::TrackersAvailable)
        .unwrap();
    // k = n: fewer than k whenever any head is blind.
    let any = adkit::interval::union(tl.trackers.iter().flat_map(|t| t.blind.clone()).collect());
    assert_eq!(tl.availability.short, any);
    assert_eq!(avail.passed, any.is_empty());
    for (tr, t) in sc.trackers.iter().zip(&tl.trackers) {
        let moon = &t.by_body.iter().find(|(b, _)| *b == Body::Moon).unwrap().1;
        let m = v
            .iter()
            .find(|v| v.kind == RequirementKind::MoonOutage && v.subject == tr.name)
            .unwrap();
        let longest = moon.iter().map(|i| i.duration_s()).fold(0.0, f64::max);
        assert_eq!(m.achieved, longest);
        assert_eq!(m.passed, moon.is_empty());
        assert_eq!(m.cases_failing, moon.len());
    }
}

#[test]
fn val_dated_sun_and_moon_outages_are_never_hidden() {
    // Over two days with wide keep-outs, every Sun and Moon violation of
    // the dated timeline has the body visible (its disk not wholly behind
    // the Earth) at sampled times inside it, and every hidden-but-inside
    // time is left out.
    use adkit::keepout::visibility::{moon_visibility_rad, sun_visibility_rad};
    let mut sc = scenario(2.0);
    for t in &mut sc.trackers {
        t.sun_keepout_rad = 100f64.to_radians();
        t.moon_keepout_rad = Some(80f64.to_radians());
    }
    let tl = adkit::study::mission::timeline(&sc, None).unwrap();
    adkit::study::mission::with_scene(&sc, |scene| {
        let (mut hidden_inside, mut counted) = (0, 0);
        for (tr, t) in sc.trackers.iter().zip(&tl.trackers) {
            for body in [Body::Sun, Body::Moon] {
                let set = &t.by_body.iter().find(|(b, _)| *b == body).unwrap().1;
                for k in 0..17_280 {
                    let time = (f64::from(k) + 0.5) * 10.0;
                    let snap = scene.snapshot(time).unwrap();
                    let m = Angles::at(tr, &snap, 0.0).margin(tr, body).unwrap();
                    let vis = if body == Body::Sun {
                        sun_visibility_rad(&snap, 0.0)
                    } else {
                        moon_visibility_rad(&snap, 0.0).unwrap()
                    };
                    if m.abs() < 1e-6 || vis.abs() < 1e-6 {
                        continue;
                    }
                    let inside = set.iter().any(|i| i.contains(time));
                    assert_eq!(
                        inside,
                        m < 0.0 && vis >= 0.0,
                        "{} {body:?} at {time}",
                        tr.name
                    );
                    hidden_inside += usize::from(m < 0.0 && vis < 0.0);
                    counted += usize::from(inside);
                }
            }
        }
        assert!(
            hidden_inside > 100 && counted > 100,
            "{hidden_inside} {counted}"
        );
    })
    .unwrap();
}
