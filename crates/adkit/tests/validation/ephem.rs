//! Low-precision Sun and Moon against an independent ephemeris.
//!
//! The reference, `tests/data/ephem_reference_2000_2050.csv`, is written by
//! `tools/gen_ephem_reference.py`: astropy's built-in ERFA ephemeris (epv00
//! for the Sun, moon98 for the Moon) in GCRS, transformed to
//! `PrecessedGeocentric(equinox=t, obstime=t)`, i.e. the mean equator and
//! mean equinox of date, at 200 UTC epochs evenly spaced over 2000–2050.
//!
//! Measured maxima over those 200 epochs (computed when the file was made):
//! Sun 0.00955° (mean 0.0029°), Moon 0.284° (mean 0.095°). The thresholds are
//! the algorithms' stated accuracies, 0.01° and 0.3°; the margins are thin by
//! nature, and a denser sampling (20 000 epochs, same period) peaks at
//! 0.0105° and 0.368° (0.3° in longitude plus 0.2° in latitude can reach
//! 0.36°), so these bounds hold for this fixed set, not for every instant.
//! The mean bounds below are regression guards set ≈ 1.3× the measured means.
//!
//! Wrong-frame check: the same comparison against astropy's GCRS (i.e.
//! forgetting that the series are mean-of-date) gives 0.70° (Sun) and 0.81°
//! (Moon); against true-of-date (TETE) the Sun gives 0.013°. Both would
//! fail. `wrong_frame_is_caught` re-creates the J2000 case in Rust.

use adkit::ephem::almanac::{moon_direction_mod, sun_direction_mod, AlmanacSunMoon};
use adkit::ephem::SunMoonSource;
use adkit::time::{julian_centuries_tt, parse_epoch};
use nalgebra::{Rotation3, Unit, Vector3};

const CSV: &str = include_str!("../data/ephem_reference_2000_2050.csv");

struct Row {
    epoch: hifitime::Epoch,
    sun: Vector3<f64>,
    moon: Vector3<f64>,
}

fn reference() -> Vec<Row> {
    let mut lines = CSV.lines().filter(|l| !l.starts_with('#'));
    assert_eq!(
        lines.next(),
        Some("epoch_utc,sun_x,sun_y,sun_z,moon_x,moon_y,moon_z")
    );
    let rows: Vec<Row> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 7, "{l}");
            let v = |i: usize| -> f64 { f[i].parse().unwrap() };
            Row {
                epoch: parse_epoch(f[0]).unwrap(),
                sun: Vector3::new(v(1), v(2), v(3)),
                moon: Vector3::new(v(4), v(5), v(6)),
            }
        })
        .collect();
    assert_eq!(rows.len(), 200);
    rows
}

fn angle_deg(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b)).to_degrees()
}

/// (max, mean) of the angle between each computed and reference direction.
fn stats(errs: impl Iterator<Item = f64>) -> (f64, f64) {
    let v: Vec<f64> = errs.collect();
    let max = v.iter().cloned().fold(0.0, f64::max);
    (max, v.iter().sum::<f64>() / v.len() as f64)
}

#[test]
fn val_sun_and_moon_against_astropy_2000_2050() {
    let rows = reference();
    let (sun_max, sun_mean) = stats(rows.iter().map(|r| {
        let t = julian_centuries_tt(r.epoch);
        angle_deg(&sun_direction_mod(t), &r.sun)
    }));
    let (moon_max, moon_mean) = stats(rows.iter().map(|r| {
        let t = julian_centuries_tt(r.epoch);
        angle_deg(&moon_direction_mod(t), &r.moon)
    }));
    assert!(sun_max < 0.01, "Sun max error {sun_max}°");
    assert!(moon_max < 0.3, "Moon max error {moon_max}°");
    assert!(sun_mean < 0.004, "Sun mean error {sun_mean}°");
    assert!(moon_mean < 0.125, "Moon mean error {moon_mean}°");
}

#[test]
fn val_almanac_source_matches_the_free_functions() {
    // The trait implementation, from one epoch with t_s offsets, sees the
    // same reference within the same bounds.
    let rows = reference();
    let src = AlmanacSunMoon::new(rows[0].epoch).unwrap();
    for r in &rows {
        let t_s = (r.epoch - src.epoch).to_seconds();
        assert!(angle_deg(&src.sun_eci(t_s), &r.sun) < 0.01);
        let m = src.moon(t_s).unwrap();
        assert!(angle_deg(&m.dir_eci, &r.moon) < 0.3);
    }
}

#[test]
fn wrong_frame_is_caught() {
    // Undo precession (≈ 50.29″/yr about the ecliptic pole), turning our
    // mean-of-date vectors into ≈ J2000 ones, and compare with the MOD
    // reference: the Sun test must fail.
    let rows = reference();
    let eps = 23.439_291f64.to_radians();
    let pole = Unit::new_normalize(Vector3::new(0.0, -eps.sin(), eps.cos()));
    let (sun_max, _) = stats(rows.iter().map(|r| {
        let t = julian_centuries_tt(r.epoch);
        let p = (50.29 * 100.0 * t / 3600.0f64).to_radians();
        let j2000ish = Rotation3::from_axis_angle(&pole, -p) * sun_direction_mod(t).into_inner();
        angle_deg(&j2000ish, &r.sun)
    }));
    assert!(sun_max > 0.5, "{sun_max}");
}
