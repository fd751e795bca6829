//! The Earth's shadow: the fraction of the Sun's disc a spacecraft sees,
//! for sun sensors, which give no output in eclipse.
//!
//! Two models, chosen by [`ShadowModel`]:
//!
//! - **Cylindrical.** The shadow is the cylinder of radius R⊕ behind the
//!   Earth, along the Sun line: the spacecraft at `r` is dark when
//!   `r·ŝ < 0` and `|r − (r·ŝ)ŝ| < R⊕`. There is no penumbra. This is the
//!   usual model of eclipse duration in design (Wertz, *Spacecraft
//!   Attitude Determination and Control*, 1978, §3.5; Vallado,
//!   *Fundamentals of Astrodynamics and Applications*, 4th ed., §5.3,
//!   algorithm 34 "SHADOW").
//! - **Conical** (the default for sun sensors). The Sun is a uniformly
//!   bright disc of apparent radius `a = asin(R☉/|r☉ − r|)`, the Earth a
//!   disc of apparent radius `b = asin(R⊕/|r|)`, their centres `c` apart as
//!   seen from the spacecraft; the visible fraction is one minus the
//!   overlap area of the two discs over the Sun's (Montenbruck & Gill,
//!   *Satellite Orbits*, 2000, §3.4.2, eqs. 3.85-3.87). It has the umbra,
//!   the penumbra (about 8 s each side in LEO) and, beyond the umbra's
//!   vertex near 1.38·10⁶ km, the annular eclipse. Limb darkening and the
//!   atmosphere are not modelled (the atmosphere's refraction and
//!   absorption widen the penumbra by a few seconds in LEO).
//!
//! Both take the Sun's geocentric position in km; a caller with only the
//! Sun's direction places it at 1 AU, which moves the conical penumbra's
//! edges by at most 1.7 % of its width (the Earth's orbital eccentricity).

use nalgebra::Vector3;

use crate::constants::{EARTH_RADIUS_KM, SUN_RADIUS_KM};

/// Which shadow model (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShadowModel {
    /// The cylinder of radius R⊕ along the Sun line; no penumbra.
    Cylindrical,
    /// The Sun's and the Earth's discs as seen from the spacecraft:
    /// umbra, penumbra and annular eclipse.
    #[default]
    Conical,
}

impl ShadowModel {
    /// Name used in scenario files and outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            ShadowModel::Cylindrical => "cylindrical",
            ShadowModel::Conical => "conical",
        }
    }
}

/// The fraction of the Sun's disc visible from `r_eci_km` (geocentric
/// spacecraft position), the Sun at `sun_eci_km` (geocentric): 1 in full
/// Sun, 0 in umbra, in between in the penumbra (conical model only).
pub fn sunlit_fraction(
    r_eci_km: &Vector3<f64>,
    sun_eci_km: &Vector3<f64>,
    model: ShadowModel,
) -> f64 {
    match model {
        ShadowModel::Cylindrical => {
            let s = sun_eci_km.normalize();
            let along = r_eci_km.dot(&s);
            if along < 0.0 && (r_eci_km - along * s).norm() < EARTH_RADIUS_KM {
                0.0
            } else {
                1.0
            }
        }
        ShadowModel::Conical => {
            let to_sun = sun_eci_km - r_eci_km;
            let (d_sun, d_earth) = (to_sun.norm(), r_eci_km.norm());
            if d_earth <= EARTH_RADIUS_KM {
                // Inside the Earth: no meaningful answer; call it dark.
                return 0.0;
            }
            let a = (SUN_RADIUS_KM / d_sun).asin();
            let b = (EARTH_RADIUS_KM / d_earth).asin();
            // Angle between the Sun's centre and the Earth's centre (−r).
            let cos_c = (-r_eci_km.dot(&to_sun) / (d_earth * d_sun)).clamp(-1.0, 1.0);
            let c = cos_c.acos();
            disc_visible_fraction(a, b, c)
        }
    }
}

/// The visible fraction of a uniformly bright disc of angular radius `a`
/// behind an opaque disc of angular radius `b`, centres `c` apart (small
/// angles treated as planar, as Montenbruck & Gill eq. 3.87; the error is
/// of order a², below 10⁻⁴ of the penumbra for the Sun).
pub fn disc_visible_fraction(a: f64, b: f64, c: f64) -> f64 {
    if c >= a + b {
        return 1.0;
    }
    if c <= b - a {
        // The Sun's disc wholly behind the Earth's.
        return 0.0;
    }
    if c <= a - b {
        // Annular: the Earth's disc wholly inside the Sun's.
        return 1.0 - (b * b) / (a * a);
    }
    // Partial overlap: the lens area of two circles.
    let x = (c * c + a * a - b * b) / (2.0 * c);
    let y = (a * a - x * x).max(0.0).sqrt();
    let area = a * a * (x / a).clamp(-1.0, 1.0).acos()
        + b * b * ((c - x) / b).clamp(-1.0, 1.0).acos()
        - c * y;
    (1.0 - area / (std::f64::consts::PI * a * a)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ephem::almanac::AU_KM;
    use std::f64::consts::PI;

    /// The visible fraction by brute force: a fine grid over the Sun's
    /// disc, each point hidden when it lies inside the Earth's disc — a
    /// second algorithm for the lens formula.
    fn grid_fraction(a: f64, b: f64, c: f64) -> f64 {
        let n = 800;
        let (mut seen, mut all) = (0u64, 0u64);
        for i in 0..n {
            for j in 0..n {
                let x = a * (2.0 * (i as f64 + 0.5) / n as f64 - 1.0);
                let y = a * (2.0 * (j as f64 + 0.5) / n as f64 - 1.0);
                if x * x + y * y > a * a {
                    continue;
                }
                all += 1;
                if (x - c).powi(2) + y * y > b * b {
                    seen += 1;
                }
            }
        }
        seen as f64 / all as f64
    }

    #[test]
    fn val_lens_formula_equals_the_grid_count() {
        // The Sun's and the Earth's apparent radii from 685 km, and a few
        // made-up pairs, through partial, total and annular cases.
        let a_sun = (SUN_RADIUS_KM / AU_KM).asin();
        let b_leo = (EARTH_RADIUS_KM / (EARTH_RADIUS_KM + 685.0)).asin();
        let cases = [
            (a_sun, b_leo, b_leo + 0.5 * a_sun),
            (a_sun, b_leo, b_leo - 0.5 * a_sun),
            (a_sun, b_leo, b_leo),
            (1.0, 0.5, 0.2),
            (1.0, 0.5, 1.2),
            (1.0, 1.3, 1.0),
            (1.0, 1.3, 0.2),
            (1.0, 0.7, 0.31),
        ];
        for (a, b, c) in cases {
            let f = disc_visible_fraction(a, b, c);
            let g = grid_fraction(a, b, c);
            // Grid: ≈ 5·10⁵ points, boundary error ~ perimeter/n ≈ 2·10⁻³.
            assert!((f - g).abs() < 3e-3, "a={a} b={b} c={c}: {f} vs {g}");
        }
    }

    #[test]
    fn val_cylindrical_eclipse_fraction_matches_the_closed_form() {
        // A circular orbit of radius r whose plane makes β with the Sun
        // line is in the cylinder's shadow for the fraction
        // (1/π)·acos(√(r² − R²)/(r cos β)) of its period (Wertz §3.5,
        // eq. 3-31 in its notation).
        let re = EARTH_RADIUS_KM;
        for (h, beta_deg) in [
            (685.0, 0.0f64),
            (685.0, 30.0),
            (550.0, 55.0),
            (2000.0, 20.0),
        ] {
            let r = re + h;
            let beta: f64 = beta_deg.to_radians();
            let sun = Vector3::new(beta.cos(), 0.0, beta.sin()) * AU_KM;
            let n = 360_000;
            let dark = (0..n)
                .filter(|&k| {
                    let th = 2.0 * PI * (k as f64 + 0.5) / n as f64;
                    let pos = Vector3::new(th.cos(), th.sin(), 0.0) * r;
                    sunlit_fraction(&pos, &sun, ShadowModel::Cylindrical) == 0.0
                })
                .count() as f64
                / n as f64;
            let want = ((r * r - re * re).sqrt() / (r * beta.cos()))
                .min(1.0)
                .acos()
                / PI;
            assert!(
                (dark - want).abs() < 2e-5,
                "h={h} beta={beta_deg}: {dark} vs {want}"
            );
        }
    }

    #[test]
    fn val_conical_shadow_regions_and_the_umbra_vertex() {
        let sun = Vector3::new(AU_KM, 0.0, 0.0);
        // On the anti-Sun axis in LEO: umbra. Sunward: full Sun.
        let leo = EARTH_RADIUS_KM + 685.0;
        assert_eq!(
            sunlit_fraction(&Vector3::new(-leo, 0.0, 0.0), &sun, ShadowModel::Conical),
            0.0
        );
        assert_eq!(
            sunlit_fraction(&Vector3::new(leo, 0.0, 0.0), &sun, ShadowModel::Conical),
            1.0
        );
        // The umbra's vertex on the axis, by similar triangles:
        // L = R⊕·D/(R☉ − R⊕) behind the Earth (D the Sun's distance).
        let l = EARTH_RADIUS_KM * AU_KM / (SUN_RADIUS_KM - EARTH_RADIUS_KM);
        let before = sunlit_fraction(
            &Vector3::new(-0.999 * l, 0.0, 0.0),
            &sun,
            ShadowModel::Conical,
        );
        let after = sunlit_fraction(
            &Vector3::new(-1.001 * l, 0.0, 0.0),
            &sun,
            ShadowModel::Conical,
        );
        assert_eq!(before, 0.0);
        assert!(after > 0.0 && after < 1e-2, "{after}");
        // Far beyond it the Earth covers (b/a)² of the Sun.
        let far = Vector3::new(-3.0 * l, 0.0, 0.0);
        let a = (SUN_RADIUS_KM / (sun - far).norm()).asin();
        let b = (EARTH_RADIUS_KM / far.norm()).asin();
        let f = sunlit_fraction(&far, &sun, ShadowModel::Conical);
        assert!((f - (1.0 - (b / a).powi(2))).abs() < 1e-12);
    }

    #[test]
    fn val_conical_penumbra_is_the_suns_diameter_wide_around_the_cylinder_edge() {
        // On a 685 km orbit in the plane of the Sun (β = 0), at argument θ
        // from the Sun line, the Earth's centre is c = π − θ from the Sun's
        // (the Sun far away) and b = asin(R⊕/r) is constant, so the
        // penumbra b − a < c < b + a spans Δθ = 2a, about 8.6 s at 685 km;
        // its middle c = b is the cylinder's edge (to the Sun's parallax,
        // below). The fraction falls monotonically across it.
        let re = EARTH_RADIUS_KM;
        let r = re + 685.0;
        let sun = Vector3::new(AU_KM, 0.0, 0.0);
        let edge_cyl = PI - (re / r).asin(); // entering the cylinder
        let pos = |th: f64| Vector3::new(th.cos(), th.sin(), 0.0) * r;
        let f = |th: f64| sunlit_fraction(&pos(th), &sun, ShadowModel::Conical);
        assert!(f(edge_cyl) > 0.0 && f(edge_cyl) < 1.0, "{}", f(edge_cyl));
        // Walk through the penumbra: monotone.
        let (mut th, mut last, mut start, mut end) = (edge_cyl - 0.02, 1.0, f64::NAN, f64::NAN);
        while th < edge_cyl + 0.02 {
            let v = f(th);
            assert!(v <= last + 1e-12, "not monotone at {th}");
            if v < 1.0 && start.is_nan() {
                start = th;
            }
            if v == 0.0 && end.is_nan() {
                end = th;
            }
            last = v;
            th += 1e-6;
        }
        // The Sun's apparent radius from the spacecraft differs from the
        // geocentric one by r/D ≈ 5·10⁻⁵ relative; the walk resolves 1e-6
        // rad of the ≈ 9.3e-3 rad width.
        let a = (SUN_RADIUS_KM / AU_KM).asin();
        let want = 2.0 * a;
        let got = end - start;
        assert!(
            (got - want).abs() < 3e-6,
            "penumbra {got} rad vs {want} rad"
        );
        // Its middle precedes the cylinder's edge by the Sun's parallax:
        // from the spacecraft at r, the Sun's direction tilts by
        // r sin θ / D toward the Earth's, and r sin θ = R⊕ at the edge, so
        // c = b at θ = edge − R⊕/D (4.3e-5 rad, 0.4 s).
        let mid = 0.5 * (start + end) - edge_cyl;
        assert!((mid + re / AU_KM).abs() < 2e-6, "{mid:e}");
        assert!((f(edge_cyl) - 0.5).abs() < 0.02, "{}", f(edge_cyl));
    }
}
