//! Eclipse intervals along a trajectory: when a sun sensor has no output.
//!
//! The spacecraft is *in eclipse* when the visible fraction of the Sun's
//! disc ([`crate::ephem::eclipse::sunlit_fraction`]) is below
//! `min_sunlit_fraction`: 1 counts the whole penumbra as eclipse (the
//! conservative choice for a sun sensor, which needs the full disc), 0.5
//! its dimmer half, 0 only the umbra. The cylindrical model has no
//! penumbra, so the threshold does not matter there.
//!
//! The search is the keep-out finder's ([`super::events`]) on the angular
//! margin `m = c − c*`, with `c` the angle between the Sun and the Earth's
//! centre seen from the spacecraft and `c*` the separation at which the
//! visible fraction equals the threshold (`b` for the cylinder, between
//! `b − a` and `b + a` for the cone; `a`, `b` the Sun's and the Earth's
//! apparent radii). Its rate is at most `|v|/r·(1 + R⊕/√(r² − R⊕²)) + 2.2e-7
//! rad/s + |v|/D`: the spacecraft's angular rate about the geocentre turns
//! `c`, its radial speed changes `b`, and the Sun moves. The Sun is taken at
//! 1 AU (module docs of [`crate::ephem::eclipse`]).

use nalgebra::Vector3;

use super::events::{negative_intervals_of, Bounded, StepLimits};
use crate::constants::{EARTH_RADIUS_KM, SUN_APPARENT_RATE_MAX_RAD_PER_S, SUN_RADIUS_KM};
use crate::ephem::almanac::AU_KM;
use crate::ephem::eclipse::{disc_visible_fraction, ShadowModel};
use crate::ephem::SunMoonSource;
use crate::interval::Interval;
use crate::orbit::{OrbitError, Trajectory};

/// The separation `c*` at which the Sun (radius `a`) behind the Earth
/// (radius `b`) shows `fraction` of its disc (bisection; the fraction
/// rises monotonically with `c` from `b − a` to `b + a`).
fn threshold_separation(a: f64, b: f64, fraction: f64) -> f64 {
    if fraction >= 1.0 {
        return a + b;
    }
    if fraction <= 0.0 {
        return b - a;
    }
    let (mut lo, mut hi) = (b - a, b + a);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if disc_visible_fraction(a, b, mid) < fraction {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The eclipse margin at one state (rad; negative in eclipse) and the
/// bound on its rate (rad/s).
pub fn eclipse_margin(
    r_eci_km: &Vector3<f64>,
    v_eci_km_s: &Vector3<f64>,
    sun_dir_eci: &Vector3<f64>,
    model: ShadowModel,
    min_sunlit_fraction: f64,
) -> Bounded {
    let r = r_eci_km.norm();
    let re = EARTH_RADIUS_KM.min(r * (1.0 - 1e-12));
    let b = (re / r).asin();
    let (c, c_star) = match model {
        ShadowModel::Cylindrical => {
            // The geocentric Sun line: in the cylinder iff c < b.
            let c = (-r_eci_km.dot(sun_dir_eci) / r).clamp(-1.0, 1.0).acos();
            (c, b)
        }
        ShadowModel::Conical => {
            let to_sun = sun_dir_eci * AU_KM - r_eci_km;
            let d = to_sun.norm();
            let a = (SUN_RADIUS_KM / d).asin();
            let c = (-r_eci_km.dot(&to_sun) / (r * d)).clamp(-1.0, 1.0).acos();
            (c, threshold_separation(a, b, min_sunlit_fraction))
        }
    };
    let v = v_eci_km_s.norm();
    let rate =
        v / r * (1.0 + re / (r * r - re * re).sqrt()) + SUN_APPARENT_RATE_MAX_RAD_PER_S + v / AU_KM;
    Bounded {
        value: c - c_star,
        // Margin for the threshold's own slow change with b and a.
        rate_bound: 1.05 * rate,
    }
}

/// Why eclipse intervals could not be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EclipseError {
    /// The trajectory and the Sun are in different inertial frames.
    #[error(transparent)]
    Frame(#[from] crate::frame::FrameMismatch),
    /// The trajectory failed.
    #[error(transparent)]
    Orbit(#[from] OrbitError),
}

/// The eclipse intervals over `span` (edges to `limits.tolerance_s`).
pub fn eclipse_intervals(
    trajectory: &dyn Trajectory,
    sun: &dyn SunMoonSource,
    model: ShadowModel,
    min_sunlit_fraction: f64,
    span: Interval,
    limits: &StepLimits,
) -> Result<Vec<Interval>, EclipseError> {
    crate::frame::check_scene_frames(trajectory.frame(), sun.frame())?;
    negative_intervals_of(span, limits, |t| -> Result<Bounded, EclipseError> {
        let (r, v) = trajectory.state_eci(t)?;
        Ok(eclipse_margin(
            &r,
            &v,
            &sun.sun_eci(t),
            model,
            min_sunlit_fraction,
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::MU_EARTH_KM3_PER_S2;
    use crate::ephem::eclipse::sunlit_fraction;
    use crate::ephem::{BodyDirection, SunMoonSource};
    use nalgebra::Unit;
    use std::f64::consts::PI;

    /// A circle of radius `r` in the x-y plane, from +x.
    struct Circle {
        r: f64,
    }
    impl Circle {
        fn n(&self) -> f64 {
            (MU_EARTH_KM3_PER_S2 / self.r.powi(3)).sqrt()
        }
    }
    impl Trajectory for Circle {
        fn state_eci(&self, t: f64) -> Result<(Vector3<f64>, Vector3<f64>), OrbitError> {
            let (s, c) = (self.n() * t).sin_cos();
            Ok((
                Vector3::new(c, s, 0.0) * self.r,
                Vector3::new(-s, c, 0.0) * self.r * self.n(),
            ))
        }
        fn frame(&self) -> crate::frame::InertialFrame {
            crate::frame::InertialFrame::PaperSunFixed
        }
    }
    /// The Sun fixed in the x-z plane, β above the orbit plane.
    struct Beta(f64);
    impl SunMoonSource for Beta {
        fn sun_eci(&self, _t: f64) -> Unit<Vector3<f64>> {
            Unit::new_normalize(Vector3::new(-self.0.cos(), 0.0, self.0.sin()))
        }
        fn moon(&self, _t: f64) -> Option<BodyDirection> {
            None
        }
        fn frame(&self) -> crate::frame::InertialFrame {
            crate::frame::InertialFrame::PaperSunFixed
        }
    }

    fn limits() -> StepLimits {
        StepLimits::new(600.0, 1e-3)
    }

    #[test]
    fn val_cylindrical_eclipses_last_the_closed_form() {
        // Per orbit, (P/π)·acos(√(r² − R²)/(r cos β)) (Wertz §3.5), one
        // eclipse per orbit centred where the spacecraft is opposite the Sun.
        for (h, beta_deg) in [(685.0, 0.0f64), (550.0, 35.0), (685.0, 60.5)] {
            let orbit = Circle {
                r: EARTH_RADIUS_KM + h,
            };
            let beta = beta_deg.to_radians();
            let period = 2.0 * PI / orbit.n();
            let span = Interval::new(0.0, 5.0 * period);
            let iv = eclipse_intervals(
                &orbit,
                &Beta(beta),
                ShadowModel::Cylindrical,
                1.0,
                span,
                &limits(),
            )
            .unwrap();
            let r = orbit.r;
            let x = (r * r - EARTH_RADIUS_KM.powi(2)).sqrt() / (r * beta.cos());
            let want = if x >= 1.0 {
                0.0
            } else {
                period / PI * x.acos()
            };
            if want == 0.0 {
                assert!(iv.is_empty(), "{iv:?}");
                continue;
            }
            // The Sun at −x: eclipse centred on θ = 0, so the first is cut
            // by the span start; the rest are whole.
            assert_eq!(iv.len(), 6, "h={h} β={beta_deg}: {iv:?}");
            for i in &iv[1..5] {
                assert!(
                    (i.duration_s() - want).abs() < 3e-3,
                    "{} vs {want}",
                    i.duration_s()
                );
                let mid = 0.5 * (i.start_s + i.end_s);
                let k = (mid / period).round();
                assert!((mid - k * period).abs() < 3e-3);
            }
        }
    }

    #[test]
    fn val_conical_eclipse_edges_match_a_dense_sampling_of_the_shadow() {
        // A second algorithm: the sunlit fraction sampled every 5 ms over
        // one orbit's eclipse; the finder's edges for thresholds 1, 0.5 and
        // 0 lie within one sample of the sampled crossings; the umbra is
        // inside the cylinder's eclipse, which is inside the penumbra's.
        let orbit = Circle {
            r: EARTH_RADIUS_KM + 685.0,
        };
        let sun = Beta(20f64.to_radians());
        let period = 2.0 * PI / orbit.n();
        let span = Interval::new(0.3 * period, 0.7 * period + period);
        let mut found = Vec::new();
        for thr in [1.0, 0.5, 0.0] {
            let iv = eclipse_intervals(&orbit, &sun, ShadowModel::Conical, thr, span, &limits())
                .unwrap();
            assert_eq!(iv.len(), 1, "{iv:?}");
            let e = iv[0];
            let f = |t: f64| {
                let (r, _) = orbit.state_eci(t).unwrap();
                sunlit_fraction(
                    &r,
                    &(sun.sun_eci(t).into_inner() * AU_KM),
                    ShadowModel::Conical,
                )
            };
            let dark = |t: f64| if thr == 0.0 { f(t) == 0.0 } else { f(t) < thr };
            let dt = 5e-3;
            let mut t = e.start_s - 30.0;
            let mut crossings = Vec::new();
            let mut was = dark(t);
            while t < e.end_s + 30.0 {
                t += dt;
                let now = dark(t);
                if now != was {
                    crossings.push(t);
                }
                was = now;
            }
            assert_eq!(crossings.len(), 2, "thr={thr}: {crossings:?}");
            assert!(
                (crossings[0] - e.start_s).abs() < dt + 2e-3,
                "{} vs {}",
                crossings[0],
                e.start_s
            );
            assert!(
                (crossings[1] - e.end_s).abs() < dt + 2e-3,
                "{} vs {}",
                crossings[1],
                e.end_s
            );
            found.push(e);
        }
        let cyl = eclipse_intervals(&orbit, &sun, ShadowModel::Cylindrical, 1.0, span, &limits())
            .unwrap()[0];
        let (pen, half, umb) = (found[0], found[1], found[2]);
        assert!(pen.start_s < cyl.start_s && cyl.end_s < pen.end_s);
        assert!(cyl.start_s < umb.start_s && umb.end_s < cyl.end_s);
        // The half-light eclipse lasts the cylinder's to the Sun's
        // parallax (well under a second). The penumbra before the
        // cylinder's edge takes at least a/n (the β = 0 crossing, where c
        // falls at the orbit rate n: 4.3 s here), more when the orbit
        // crosses the shadow's edge obliquely.
        assert!((half.duration_s() - cyl.duration_s()).abs() < 1.0);
        let side = cyl.start_s - pen.start_s;
        let a_over_n = (SUN_RADIUS_KM / AU_KM).asin() / orbit.n();
        assert!(
            side > a_over_n && side < 2.0 * a_over_n,
            "{side} vs {a_over_n}"
        );
    }

    #[test]
    fn val_margin_rate_bound_holds_on_an_eccentric_orbit() {
        // The finder's safety rests on |dm/dt| ≤ the bound: check it by
        // central differences along an e = 0.2 orbit (radial speed up to
        // ≈ 1.5 km/s, perigee 700 km), both models and three thresholds,
        // the Sun's direction from the almanac.
        let epoch = crate::time::parse_epoch("2026-03-01T00:00:00").unwrap();
        let orbit = crate::orbit::kepler::KeplerianElements::new(
            epoch,
            (EARTH_RADIUS_KM + 700.0) / 0.8,
            0.2,
            1.2,
            0.4,
            2.0,
            0.0,
        )
        .unwrap();
        let sun = crate::ephem::almanac::AlmanacSunMoon { epoch };
        let h = 0.05;
        let mut worst: f64 = 0.0;
        for k in 0..20_000 {
            let t = k as f64 * 1.7;
            for (model, thr) in [
                (ShadowModel::Cylindrical, 1.0),
                (ShadowModel::Conical, 1.0),
                (ShadowModel::Conical, 0.5),
                (ShadowModel::Conical, 0.0),
            ] {
                let m = |t: f64| {
                    let (r, v) = orbit.state_eci(t).unwrap();
                    eclipse_margin(&r, &v, &sun.sun_eci(t), model, thr)
                };
                let rate = (m(t + h).value - m(t - h).value) / (2.0 * h);
                let bound = m(t).rate_bound;
                worst = worst.max(rate.abs() / bound);
            }
        }
        assert!(worst <= 1.0, "the rate reached {worst} of its bound");
        // And it is not loose by orders of magnitude (about 2×: the
        // angular and radial terms never peak together).
        assert!(worst > 0.3, "{worst}");
    }
}
