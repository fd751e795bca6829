//! Keplerian elements with J2 secular drift of Ω, ω and M.
//!
//! # Model
//!
//! The elements are *mean* elements in the sense of first-order secular J2
//! theory: a, e and i are constant, and the node, the argument of perigee and
//! the mean anomaly drift linearly (Vallado, *Fundamentals of Astrodynamics
//! and Applications*, 4th ed., 2013, eqs. 9-41, 9-42 and 9-43, with
//! `p = a(1 − e²)` and the unperturbed mean motion `n = √(μ/a³)`):
//!
//! ```text
//! Ω̇ = −(3/2) · n · J2 · (R⊕/p)² · cos i                         (9-41)
//! ω̇ =  (3/4) · n · J2 · (R⊕/p)² · (4 − 5 sin² i)                (9-42)
//! Ṁ = n + (3/4) · n · J2 · (R⊕/p)² · √(1 − e²) · (2 − 3 sin² i)  (9-43)
//! ```
//!
//! At time t the position and velocity are the **two-body** (osculating)
//! state of the drifted elements: Kepler's equation `M = E − e sin E` is
//! solved by Newton iteration ([`solve_kepler_equation`]) and the state is
//! rotated out of the perifocal frame by `R3(−Ω)·R1(−i)·R3(−ω)`. The velocity
//! is therefore the two-body velocity, not the time derivative of the
//! drifting position: the two differ by
//! `(Ṁ − n)/n · v + ω̇ ĥ×r + Ω̇ ẑ×r`, a relative 10⁻³ in LEO, which is the
//! accuracy of the secular-J2 model itself (short-period J2 terms, ignored
//! here, move a LEO satellite by ~10 km). With this choice a circular orbit
//! keeps |r| = a and |v| = √(μ/a) exactly, and the energy is exactly
//! −μ/(2a), as for [`CircularOrbit`].
//!
//! # Frame
//!
//! The elements are referred to whatever inertial frame the user gives them
//! in; the state comes out in that frame. [`sun_synchronous_at_epoch`]
//! builds elements in the **mean equator and mean equinox of date** of its
//! epoch (MOD), the frame of [`crate::ephem::almanac::AlmanacSunMoon`].
//! Precession of that frame (≈ 50″ per year) is not modelled.
//!
//! # Time
//!
//! `t_s` is seconds (SI) after [`KeplerianElements::epoch`].

use hifitime::Epoch;
use nalgebra::{Rotation3, Vector3};

use super::{CircularOrbit, OrbitError, Trajectory};
use crate::constants::{EARTH_RADIUS_KM, J2_EARTH, MU_EARTH_KM3_PER_S2};
use crate::time::julian_centuries_ut1_approx;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// Classical (Keplerian) mean elements at an epoch. Distances in km, angles
/// in radians.
///
/// The struct literal does no checking; [`KeplerianElements::new`] and every
/// propagation call run [`KeplerianElements::validate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeplerianElements {
    /// Epoch of the elements (`t_s = 0`).
    pub epoch: Epoch,
    /// Semi-major axis, km. Must exceed the Earth's equatorial radius.
    pub a_km: f64,
    /// Eccentricity, in [0, 1).
    pub e: f64,
    /// Inclination, rad, in [0, π].
    pub i_rad: f64,
    /// Right ascension of the ascending node Ω, rad.
    pub raan_rad: f64,
    /// Argument of perigee ω, rad.
    pub argp_rad: f64,
    /// Mean anomaly M at epoch, rad.
    pub mean_anomaly_rad: f64,
    /// The inertial frame the angles are measured in ([`new`](Self::new)
    /// takes mean equator and equinox of date; see [`with_frame`](Self::with_frame)).
    pub frame: crate::frame::InertialFrame,
}

/// Secular J2 rates of a set of elements (Vallado eqs. 9-41..9-43), rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct J2SecularRates {
    /// Ω̇ (eq. 9-41).
    pub raan_rad_per_s: f64,
    /// ω̇ (eq. 9-42).
    pub argp_rad_per_s: f64,
    /// Ṁ, including the Keplerian mean motion n (eq. 9-43).
    pub mean_anomaly_rad_per_s: f64,
}

/// Tolerance of the Newton iteration on the eccentric anomaly, rad.
const KEPLER_TOLERANCE_RAD: f64 = 1e-14;
/// Newton iterations allowed. From Vallado's starting guess the iteration
/// converges for every e < 1; 30 steps are never reached in practice
/// (e = 0.999 needs ≈ 10).
const KEPLER_MAX_ITERATIONS: usize = 30;

/// Solves Kepler's equation `M = E − e sin E` for the eccentric anomaly E
/// (rad) by Newton iteration (Vallado, 4th ed., Algorithm 2, KepEqtnE):
/// `E ← E − (E − e sin E − M)/(1 − e cos E)`, starting from `M + e` (or
/// `M − e` when M, reduced to (−π, π], is negative). The result is in the
/// same revolution as `mean_anomaly_rad`. `e` must be in [0, 1).
pub fn solve_kepler_equation(mean_anomaly_rad: f64, e: f64) -> f64 {
    // Reduce M to (−π, π] and keep the whole revolutions aside.
    let turns = (mean_anomaly_rad / TWO_PI).round();
    let m = mean_anomaly_rad - turns * TWO_PI;
    let mut ecc_anomaly = if m < 0.0 { m - e } else { m + e };
    for _ in 0..KEPLER_MAX_ITERATIONS {
        let (s, c) = ecc_anomaly.sin_cos();
        let step = (ecc_anomaly - e * s - m) / (1.0 - e * c);
        ecc_anomaly -= step;
        if step.abs() < KEPLER_TOLERANCE_RAD {
            break;
        }
    }
    ecc_anomaly + turns * TWO_PI
}

/// Right ascension of the fictitious mean Sun at `epoch`, rad in [0, 2π).
///
/// The mean Sun moves uniformly along the equator with right ascension equal
/// to the Sun's mean longitude, Vallado Algorithm 29's
/// `λ_M☉ = 280.460° + 36 000.771° T_UT1` (T_UT1 in Julian centuries from
/// J2000.0; UT1 ≈ UTC here, |UT1 − UTC| < 0.9 s is 10⁻⁵°). Its rate,
/// 0.985 647 4°/day, is the sun-synchronous node rate. This is the Sun that
/// *mean* local solar time, hence LTAN, refers to; the apparent (almanac)
/// Sun differs from it by the equation of time, up to ±16.5 min (±4.1°).
pub fn mean_sun_right_ascension_rad(epoch: Epoch) -> f64 {
    let t = julian_centuries_ut1_approx(epoch);
    (280.460 + 36_000.771 * t).rem_euclid(360.0).to_radians()
}

/// Circular sun-synchronous elements at `epoch`, in the mean equator and
/// equinox of date (MOD) of `epoch`, with the ascending node at `t_s = 0`.
///
/// * a = R⊕ + `altitude_km`, e = 0, ω = 0, M = 0 (so `t = 0` is the ascending
///   node, as conventions point 4);
/// * i from the J2 sun-synchronous condition
///   ([`CircularOrbit::sun_synchronous_inclination_rad`]), so Ω̇ (eq. 9-41)
///   equals the mean Sun's rate, 360° per tropical year;
/// * Ω = α_mean☉(epoch) + (LTAN − 12 h)·15°/h, with α_mean☉ the **mean Sun**
///   ([`mean_sun_right_ascension_rad`]), not the almanac's apparent Sun: LTAN
///   is a mean local time, and with the mean Sun the node keeps that LTAN
///   for ever (both drift at 360°/tropical year), whereas against the
///   apparent Sun it swings by the equation of time (±16.5 min) over a year.
///
/// Errors when no sun-synchronous inclination exists at that altitude or the
/// altitude is not above the surface.
pub fn sun_synchronous_at_epoch(
    epoch: Epoch,
    altitude_km: f64,
    ltan_hours: f64,
) -> Result<KeplerianElements, OrbitError> {
    if !ltan_hours.is_finite() {
        return Err(OrbitError::NonFiniteElement {
            name: "ltan_hours",
            value: ltan_hours,
        });
    }
    let a_km = EARTH_RADIUS_KM + altitude_km;
    // Validate a before asking for the inclination (a clearer error).
    KeplerianElements::new(epoch, a_km, 0.0, 0.0, 0.0, 0.0, 0.0)?;
    let i_rad = CircularOrbit::sun_synchronous_inclination_rad(altitude_km)?;
    let raan_rad = (mean_sun_right_ascension_rad(epoch)
        + (ltan_hours - 12.0) * crate::units::DEG_PER_HOUR_ANGLE.to_radians())
    .rem_euclid(TWO_PI);
    KeplerianElements::new(epoch, a_km, 0.0, i_rad, raan_rad, 0.0, 0.0)
}

impl KeplerianElements {
    /// Elements after [`validate`](Self::validate).
    pub fn new(
        epoch: Epoch,
        a_km: f64,
        e: f64,
        i_rad: f64,
        raan_rad: f64,
        argp_rad: f64,
        mean_anomaly_rad: f64,
    ) -> Result<Self, OrbitError> {
        let el = Self {
            epoch,
            a_km,
            e,
            i_rad,
            raan_rad,
            argp_rad,
            mean_anomaly_rad,
            frame: crate::frame::InertialFrame::MeanOfDate,
        };
        el.validate()?;
        Ok(el)
    }

    /// The same elements, stated in `frame`.
    pub fn with_frame(self, frame: crate::frame::InertialFrame) -> Self {
        Self { frame, ..self }
    }

    /// Checks that every element is finite, `a` exceeds the Earth's
    /// equatorial radius, `0 ≤ e < 1` and `0 ≤ i ≤ π`. The perigee is *not*
    /// required to clear the Earth (Vallado's Example 2-6 orbit does not);
    /// see [`perigee_altitude_km`](Self::perigee_altitude_km).
    pub fn validate(&self) -> Result<(), OrbitError> {
        for (name, value) in [
            ("a_km", self.a_km),
            ("e", self.e),
            ("i_rad", self.i_rad),
            ("raan_rad", self.raan_rad),
            ("argp_rad", self.argp_rad),
            ("mean_anomaly_rad", self.mean_anomaly_rad),
        ] {
            if !value.is_finite() {
                return Err(OrbitError::NonFiniteElement { name, value });
            }
        }
        if self.a_km <= EARTH_RADIUS_KM {
            return Err(OrbitError::SemiMajorAxisTooSmall {
                a_km: self.a_km,
                earth_radius_km: EARTH_RADIUS_KM,
            });
        }
        if !(0.0..1.0).contains(&self.e) {
            return Err(OrbitError::EccentricityOutOfRange { e: self.e });
        }
        if !(0.0..=std::f64::consts::PI).contains(&self.i_rad) {
            return Err(OrbitError::InclinationOutOfRange {
                i_deg: self.i_rad.to_degrees(),
            });
        }
        Ok(())
    }

    /// Elements from an inertial position (km) and velocity (km/s), the
    /// osculating two-body conversion RV2COE (Vallado, 4th ed., Algorithm 9).
    /// For a circular orbit (e < 10⁻¹¹) ω is set to 0 and M is the argument
    /// of latitude; for an equatorial one (sin i < 10⁻¹¹) Ω is set to 0 and
    /// ω is measured from +x. Errors for open orbits (e ≥ 1) and anything
    /// [`validate`](Self::validate) refuses.
    pub fn from_state_eci(
        epoch: Epoch,
        r_km: Vector3<f64>,
        v_km_s: Vector3<f64>,
    ) -> Result<Self, OrbitError> {
        let mu = MU_EARTH_KM3_PER_S2;
        for (name, value) in r_km.iter().chain(v_km_s.iter()).map(|&x| ("state", x)) {
            if !value.is_finite() {
                return Err(OrbitError::NonFiniteElement { name, value });
            }
        }
        let r = r_km.norm();
        let h = r_km.cross(&v_km_s);
        let h_norm = h.norm();
        if r == 0.0 || h_norm == 0.0 {
            // Rectilinear or degenerate: e = 1.
            return Err(OrbitError::EccentricityOutOfRange { e: 1.0 });
        }
        let energy = v_km_s.norm_squared() / 2.0 - mu / r;
        let e_vec = ((v_km_s.norm_squared() - mu / r) * r_km - r_km.dot(&v_km_s) * v_km_s) / mu;
        let e = e_vec.norm();
        if energy >= 0.0 || e >= 1.0 {
            return Err(OrbitError::EccentricityOutOfRange { e });
        }
        let a_km = -mu / (2.0 * energy);
        let h_hat = h / h_norm;
        let i_rad = h_hat.z.clamp(-1.0, 1.0).acos();
        // Node vector ẑ × h; along +x for an equatorial orbit.
        let n_vec = Vector3::new(-h.y, h.x, 0.0);
        let (raan_rad, node) = if n_vec.norm() < 1e-11 * h_norm {
            (0.0, Vector3::x())
        } else {
            let node = n_vec.normalize();
            (node.y.atan2(node.x), node)
        };
        // In-plane direction 90° ahead of the node.
        let ahead = h_hat.cross(&node);
        let (argp_rad, mean_anomaly_rad) = if e < 1e-11 {
            // Circular: M = E = ν = argument of latitude.
            (0.0, r_km.dot(&ahead).atan2(r_km.dot(&node)))
        } else {
            let argp = e_vec.dot(&ahead).atan2(e_vec.dot(&node));
            let e_hat = e_vec / e;
            let nu = h_hat.cross(&e_hat).dot(&r_km).atan2(e_hat.dot(&r_km));
            let ecc_anomaly = ((1.0 - e * e).sqrt() * nu.sin()).atan2(e + nu.cos());
            (argp, ecc_anomaly - e * ecc_anomaly.sin())
        };
        Self::new(
            epoch,
            a_km,
            e,
            i_rad,
            raan_rad.rem_euclid(TWO_PI),
            argp_rad.rem_euclid(TWO_PI),
            mean_anomaly_rad.rem_euclid(TWO_PI),
        )
    }

    /// Keplerian mean motion n = √(μ/a³), rad/s.
    pub fn mean_motion_rad_per_s(&self) -> f64 {
        (MU_EARTH_KM3_PER_S2 / self.a_km.powi(3)).sqrt()
    }

    /// Keplerian period 2π/n, s.
    pub fn period_s(&self) -> f64 {
        TWO_PI / self.mean_motion_rad_per_s()
    }

    /// Nodal (draconitic) period, node to node, 2π/(ω̇ + Ṁ), s.
    pub fn nodal_period_s(&self) -> f64 {
        let r = self.j2_secular_rates();
        TWO_PI / (r.argp_rad_per_s + r.mean_anomaly_rad_per_s)
    }

    /// Semi-latus rectum p = a(1 − e²), km.
    pub fn semi_latus_rectum_km(&self) -> f64 {
        self.a_km * (1.0 - self.e * self.e)
    }

    /// Perigee altitude a(1 − e) − R⊕, km (negative: the orbit meets the
    /// Earth).
    pub fn perigee_altitude_km(&self) -> f64 {
        self.a_km * (1.0 - self.e) - EARTH_RADIUS_KM
    }

    /// Secular J2 rates of Ω, ω and M (Vallado eqs. 9-41, 9-42, 9-43).
    pub fn j2_secular_rates(&self) -> J2SecularRates {
        let n = self.mean_motion_rad_per_s();
        let k = n * J2_EARTH * (EARTH_RADIUS_KM / self.semi_latus_rectum_km()).powi(2);
        let (si, ci) = self.i_rad.sin_cos();
        let s2 = si * si;
        J2SecularRates {
            raan_rad_per_s: -1.5 * k * ci,
            argp_rad_per_s: 0.75 * k * (4.0 - 5.0 * s2),
            mean_anomaly_rad_per_s: n + 0.75
                * k
                * (1.0 - self.e * self.e).sqrt()
                * (2.0 - 3.0 * s2),
        }
    }

    /// The elements `t_s` seconds after the epoch under the secular J2
    /// drift, with the epoch moved by `t_s` and the angles reduced to
    /// [0, 2π).
    pub fn elements_at(&self, t_s: f64) -> Result<Self, OrbitError> {
        self.validate()?;
        check_time(t_s)?;
        let rates = self.j2_secular_rates();
        Ok(Self {
            epoch: self.epoch + hifitime::Duration::from_seconds(t_s),
            raan_rad: (self.raan_rad + rates.raan_rad_per_s * t_s).rem_euclid(TWO_PI),
            argp_rad: (self.argp_rad + rates.argp_rad_per_s * t_s).rem_euclid(TWO_PI),
            mean_anomaly_rad: (self.mean_anomaly_rad + rates.mean_anomaly_rad_per_s * t_s)
                .rem_euclid(TWO_PI),
            ..*self
        })
    }

    /// Two-body state `t_s` seconds after the epoch with **no** J2 drift
    /// (M advances at n, Ω and ω fixed): position km, velocity km/s.
    pub fn two_body_state_eci(&self, t_s: f64) -> Result<(Vector3<f64>, Vector3<f64>), OrbitError> {
        self.validate()?;
        check_time(t_s)?;
        let m = self.mean_anomaly_rad + self.mean_motion_rad_per_s() * t_s;
        Ok(self.osculating_state(self.raan_rad, self.argp_rad, m))
    }

    /// Two-body position and velocity for the given Ω, ω and M (the other
    /// elements from `self`).
    fn osculating_state(
        &self,
        raan_rad: f64,
        argp_rad: f64,
        mean_anomaly_rad: f64,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let (a, e) = (self.a_km, self.e);
        let ecc_anomaly = solve_kepler_equation(mean_anomaly_rad, e);
        let (se, ce) = ecc_anomaly.sin_cos();
        let b_over_a = (1.0 - e * e).sqrt();
        let r = a * (1.0 - e * ce);
        // Perifocal frame: x to perigee, z along the angular momentum.
        let r_pf = Vector3::new(a * (ce - e), a * b_over_a * se, 0.0);
        let v_pf = ((MU_EARTH_KM3_PER_S2 * a).sqrt() / r) * Vector3::new(-se, b_over_a * ce, 0.0);
        let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), raan_rad)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), self.i_rad)
            * Rotation3::from_axis_angle(&Vector3::z_axis(), argp_rad);
        (rot * r_pf, rot * v_pf)
    }
}

/// Refuses non-finite times.
fn check_time(t_s: f64) -> Result<(), OrbitError> {
    if t_s.is_finite() {
        Ok(())
    } else {
        Err(OrbitError::NonFiniteTime { t_s })
    }
}

impl Trajectory for KeplerianElements {
    /// Two-body state of the J2-drifted elements `t_s` seconds after the
    /// epoch (see the module docs), in the elements' frame.
    fn state_eci(&self, t_s: f64) -> Result<(Vector3<f64>, Vector3<f64>), OrbitError> {
        let el = self.elements_at(t_s)?;
        Ok(el.osculating_state(el.raan_rad, el.argp_rad, el.mean_anomaly_rad))
    }
    fn frame(&self) -> crate::frame::InertialFrame {
        self.frame
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constants::S_PER_DAY;
    use crate::ephem::almanac::sun_direction_mod;
    use crate::time::{julian_centuries_tt, parse_epoch};

    fn epoch() -> Epoch {
        parse_epoch("2026-03-20T12:00:00 UTC").unwrap()
    }

    fn deg(x: f64) -> f64 {
        x.to_radians()
    }

    fn days_to_s(days: f64) -> f64 {
        days * S_PER_DAY
    }

    /// Five-point central difference, h = 1 s: truncation error ~ h⁴ n⁵ a / 30
    /// < 10⁻¹¹ km/s in LEO, round-off ~ 10⁻⁸ km/s.
    fn derivative(f: impl Fn(f64) -> Vector3<f64>, t: f64) -> Vector3<f64> {
        let h = 1.0;
        (f(t - 2.0 * h) - 8.0 * f(t - h) + 8.0 * f(t + h) - f(t + 2.0 * h)) / (12.0 * h)
    }

    /// Wraps an angle difference to (−π, π].
    fn wrap(x: f64) -> f64 {
        (x + std::f64::consts::PI).rem_euclid(TWO_PI) - std::f64::consts::PI
    }

    #[test]
    fn kepler_equation_solutions_satisfy_the_equation() {
        for &e in &[0.0, 1e-4, 0.1, 0.5, 0.9, 0.99, 0.999_999] {
            for k in -40..=40 {
                let m = k as f64 * 0.173;
                let ecc = solve_kepler_equation(m, e);
                assert!((ecc - e * ecc.sin() - m).abs() < 1e-12, "e={e} M={m}");
            }
        }
        // Vallado Example 2-1: M = 235.4°, e = 0.4 → E = 220.512 074 767 522°
        // (as quoted by several independent public test suites of the book's
        // examples). E comes out in the revolution of M reduced to (−π, π],
        // i.e. 220.512° − 360°.
        let ecc = solve_kepler_equation(deg(235.4), 0.4).to_degrees();
        assert!(
            (ecc.rem_euclid(360.0) - 220.512_074_767_522).abs() < 1e-8,
            "{ecc}"
        );
    }

    #[test]
    fn validation_rejects_bad_elements_with_clear_errors() {
        let ep = epoch();
        let good = KeplerianElements::new(ep, 7000.0, 0.01, 1.0, 0.0, 0.0, 0.0).unwrap();
        let err = |a, e, i| KeplerianElements::new(ep, a, e, i, 0.0, 0.0, 0.0).unwrap_err();
        let msg = err(6000.0, 0.0, 1.0).to_string();
        assert!(msg.contains("6000 km") && msg.contains("6378.137"), "{msg}");
        assert!(matches!(
            err(6378.137, 0.0, 1.0),
            OrbitError::SemiMajorAxisTooSmall { .. }
        ));
        for e in [1.0, 1.5, -0.1] {
            let msg = err(7000.0, e, 1.0).to_string();
            assert!(
                msg.contains("eccentricity") && msg.contains("[0, 1)"),
                "{msg}"
            );
        }
        let msg = err(7000.0, 0.0, 4.0).to_string();
        assert!(
            msg.contains("inclination") && msg.contains("229.18"),
            "{msg}"
        );
        let msg = err(f64::NAN, 0.0, 1.0).to_string();
        assert!(msg.contains("a_km") && msg.contains("NaN"), "{msg}");
        // The struct literal skips validation, propagation does not.
        let bad = KeplerianElements { e: 1.2, ..good };
        assert!(bad.state_eci(10.0).is_err());
        assert!(bad.two_body_state_eci(10.0).is_err());
        // Non-finite times are refused.
        assert!(matches!(
            good.state_eci(f64::INFINITY),
            Err(OrbitError::NonFiniteTime { .. })
        ));
        assert!(good.state_eci(f64::NAN).is_err());
        // Huge but finite times do not panic.
        for t in [1e300, -1e300, 1e18] {
            let _ = good.state_eci(t);
            let _ = good.elements_at(t);
        }
        // SSO: too high for any sun-synchronous inclination, or underground.
        assert!(matches!(
            sun_synchronous_at_epoch(ep, 8000.0, 10.5),
            Err(OrbitError::NoSunSynchronousSolution { .. })
        ));
        assert!(matches!(
            sun_synchronous_at_epoch(ep, -10.0, 10.5),
            Err(OrbitError::SemiMajorAxisTooSmall { .. })
        ));
        assert!(sun_synchronous_at_epoch(ep, 700.0, f64::NAN).is_err());
    }

    #[test]
    fn circular_orbit_keeps_radius_speed_and_energy() {
        let el = sun_synchronous_at_epoch(epoch(), 685.0, 10.5).unwrap();
        let a = el.a_km;
        let speed = (MU_EARTH_KM3_PER_S2 / a).sqrt();
        let energy = -MU_EARTH_KM3_PER_S2 / (2.0 * a);
        for k in 0..200 {
            let t = k as f64 * 431.7;
            let (r, v) = el.state_eci(t).unwrap();
            assert!((r.norm() - a).abs() < 1e-8, "{}", r.norm() - a);
            assert!((v.norm() - speed).abs() < 1e-12);
            assert!(r.dot(&v).abs() < 1e-7);
            let en = v.norm_squared() / 2.0 - MU_EARTH_KM3_PER_S2 / r.norm();
            assert!((en / energy - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn eccentric_orbit_conserves_energy_and_angular_momentum() {
        let el = KeplerianElements::new(epoch(), 9000.0, 0.2, deg(63.4), 1.0, 2.0, 3.0).unwrap();
        let energy = -MU_EARTH_KM3_PER_S2 / (2.0 * el.a_km);
        let h = (MU_EARTH_KM3_PER_S2 * el.semi_latus_rectum_km()).sqrt();
        for k in 0..100 {
            let (r, v) = el.state_eci(k as f64 * 613.0).unwrap();
            let en = v.norm_squared() / 2.0 - MU_EARTH_KM3_PER_S2 / r.norm();
            assert!((en / energy - 1.0).abs() < 1e-12);
            assert!((r.cross(&v).norm() / h - 1.0).abs() < 1e-12);
            // Radius within the perigee/apogee bounds.
            let rn = r.norm();
            assert!(rn > el.a_km * 0.8 - 1e-6 && rn < el.a_km * 1.2 + 1e-6);
        }
    }

    #[test]
    fn period_is_two_pi_root_a_cubed_over_mu() {
        // 685 km: T = 5907.5 s, the by-hand value checked for CircularOrbit.
        let el = sun_synchronous_at_epoch(epoch(), 685.0, 13.0).unwrap();
        let circ = CircularOrbit::from_ltan(685.0, el.i_rad, 13.0);
        assert!((el.period_s() - circ.period_s()).abs() < 1e-9);
        assert!((el.period_s() - 5907.5).abs() < 0.5);
        // Two-body: after one period the state repeats.
        let el = KeplerianElements::new(epoch(), 26_600.0, 0.74, deg(63.4), 1.0, 4.7, 0.3).unwrap();
        let (r0, v0) = el.two_body_state_eci(0.0).unwrap();
        let (r1, v1) = el.two_body_state_eci(el.period_s()).unwrap();
        assert!((r1 - r0).norm() < 1e-6, "{}", (r1 - r0).norm());
        assert!((v1 - v0).norm() < 1e-9);
        // With J2: one nodal period after an ascending node, the satellite
        // is back on the equator, moving north.
        let el = sun_synchronous_at_epoch(epoch(), 700.0, 10.5).unwrap();
        let (r, v) = el.state_eci(el.nodal_period_s()).unwrap();
        assert!(r.z.abs() < 1e-7 && v.z > 0.0, "{r:?}");
        // For an SSO both ω̇ and Ṁ − n are negative (4 − 5 sin² i < 0 and
        // 2 − 3 sin² i < 0 at i ≈ 98°): ≈ −1.2·10⁻³ n together, so the nodal
        // period is ≈ 7 s longer than the Keplerian one.
        let dt = el.nodal_period_s() - el.period_s();
        assert!(dt > 0.0 && dt < 10.0, "{dt}");
    }

    #[test]
    fn sso_node_drifts_with_the_mean_sun() {
        let el = sun_synchronous_at_epoch(epoch(), 685.0, 10.5).unwrap();
        let rates = el.j2_secular_rates();
        let deg_per_day = rates.raan_rad_per_s.to_degrees() * S_PER_DAY;
        // 360° per tropical year.
        assert!((deg_per_day - 0.985_647).abs() < 1e-6, "{deg_per_day}");
        // Same node rate as the CircularOrbit of the paper.
        let circ = CircularOrbit::from_ltan(685.0, el.i_rad, 10.5);
        assert!((rates.raan_rad_per_s / circ.node_rate_rad_per_s() - 1.0).abs() < 1e-14);
        // After a day, the node has moved by 0.9856°.
        let later = el.elements_at(days_to_s(1.0)).unwrap();
        let moved = wrap(later.raan_rad - el.raan_rad).to_degrees();
        assert!((moved - 0.985_647).abs() < 1e-6, "{moved}");
        // LTAN against the mean Sun stays 10.5 h over a year (both drift at
        // 360°/tropical year; the mean-Sun formula's 36 000.771°/century
        // differs from 360°/365.242 189 7 d by 2·10⁻⁸°/day).
        for day in [0.0, 30.0, 91.0, 200.0, 365.0] {
            let e = el.elements_at(days_to_s(day)).unwrap();
            let ltan = 12.0
                + wrap(e.raan_rad - mean_sun_right_ascension_rad(e.epoch)).to_degrees()
                    / crate::units::DEG_PER_HOUR_ANGLE;
            assert!((ltan - 10.5).abs() < 1e-5, "day {day}: {ltan}");
        }
    }

    #[test]
    fn sso_ascending_node_at_epoch_and_raan_from_ltan() {
        let ep = epoch();
        let el = sun_synchronous_at_epoch(ep, 700.0, 13.5).unwrap();
        let expected =
            mean_sun_right_ascension_rad(ep) + deg(1.5 * crate::units::DEG_PER_HOUR_ANGLE);
        assert!(wrap(el.raan_rad - expected).abs() < 1e-12);
        let (r, v) = el.state_eci(0.0).unwrap();
        // On the equator, moving north, at right ascension Ω.
        assert!(r.z.abs() < 1e-9 && v.z > 0.0);
        assert!(wrap(r.y.atan2(r.x) - el.raan_rad).abs() < 1e-12);
        // Equals the paper's CircularOrbit at its t = 0, rotated from the
        // sun-fixed frame (conventions point 3, x to the Sun's RA) by the
        // mean Sun's right ascension.
        let circ = CircularOrbit::from_ltan(700.0, el.i_rad, 13.5);
        let (rc, vc) = circ.state_eci(0.0);
        let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), mean_sun_right_ascension_rad(ep));
        assert!((rot * rc - r).norm() < 1e-8);
        assert!((rot * vc - v).norm() < 1e-12);
    }

    #[test]
    fn circular_state_at_known_argument_of_latitude() {
        // e = 0, argument of latitude u = 90°: r = a [−sin Ω cos i, cos Ω cos i, sin i],
        // v = −√(μ/a) [cos Ω, sin Ω, 0].
        let (a, i, raan) = (7000.0, deg(51.6), deg(30.0));
        let el = KeplerianElements::new(epoch(), a, 0.0, i, raan, deg(60.0), deg(30.0)).unwrap();
        let (r, v) = el.two_body_state_eci(0.0).unwrap();
        let r_exp = a * Vector3::new(-raan.sin() * i.cos(), raan.cos() * i.cos(), i.sin());
        let v_exp = -(MU_EARTH_KM3_PER_S2 / a).sqrt() * Vector3::new(raan.cos(), raan.sin(), 0.0);
        assert!((r - r_exp).norm() < 1e-9, "{r:?} vs {r_exp:?}");
        assert!((v - v_exp).norm() < 1e-12);
        // The J2 model at t = 0 is the same state.
        let (rj, vj) = el.state_eci(0.0).unwrap();
        assert!((rj - r).norm() < 1e-9 && (vj - v).norm() < 1e-12);
    }

    #[test]
    fn two_body_velocity_is_the_derivative_of_position() {
        let el = KeplerianElements::new(epoch(), 8000.0, 0.15, deg(40.0), 0.3, 1.1, 0.2).unwrap();
        for k in 0..60 {
            let t = k as f64 * 317.0;
            let (_, v) = el.two_body_state_eci(t).unwrap();
            let num = derivative(|t| el.two_body_state_eci(t).unwrap().0, t);
            assert!((num - v).norm() < 1e-8, "t={t}: {}", (num - v).norm());
        }
    }

    #[test]
    fn j2_velocity_differs_from_derivative_only_by_the_secular_terms() {
        // dr/dt = v·Ṁ/n + ω̇ ĥ×r + Ω̇ ẑ×r exactly for the drifting two-body
        // position, with v the two-body velocity (module docs). Checks r and v
        // against each other, and bounds the v − dr/dt inconsistency.
        for el in [
            sun_synchronous_at_epoch(epoch(), 700.0, 10.5).unwrap(),
            KeplerianElements::new(epoch(), 7500.0, 0.05, deg(28.5), 0.3, 1.1, 0.2).unwrap(),
            KeplerianElements::new(epoch(), 26_560.0, 0.7, deg(63.4), 4.0, 4.7, 0.2).unwrap(),
        ] {
            let rates = el.j2_secular_rates();
            let n = el.mean_motion_rad_per_s();
            let mut worst_rel: f64 = 0.0;
            for k in 0..50 {
                let t = k as f64 * 271.0;
                let (r, v) = el.state_eci(t).unwrap();
                let num = derivative(|t| el.state_eci(t).unwrap().0, t);
                let h_hat = r.cross(&v).normalize();
                let predicted = v * (rates.mean_anomaly_rad_per_s / n)
                    + rates.argp_rad_per_s * h_hat.cross(&r)
                    + rates.raan_rad_per_s * Vector3::z().cross(&r);
                assert!(
                    (num - predicted).norm() < 1e-8,
                    "{}",
                    (num - predicted).norm()
                );
                worst_rel = worst_rel.max((num - v).norm() / v.norm());
            }
            // The inconsistency is of order J2 (R⊕/p)²: a few 10⁻³ at most.
            assert!(worst_rel < 3.0 * J2_EARTH, "{worst_rel}");
            assert!(worst_rel > 0.0);
        }
    }

    /// Vallado Example 2-6 (COE2RV): p = 11 067.790 km, e = 0.832 85,
    /// i = 87.87°, Ω = 227.89°, ω = 53.38°, ν = 92.335° →
    /// r = [6525.368, 6861.532, 6449.119] km, v = [4.902279, 5.533140,
    /// −1.975710] km/s (4th ed. with its errata). The digits are as quoted
    /// by several independent public test suites of the book's examples
    /// (the CelesTrak companion code's tests give r = [6525.368 120 986,
    /// 6861.531 834 896, 6449.118 614 160] km and v = [4.902 278 644 574,
    /// 5.533 139 566 279, −1.975 710 098 792] km/s with μ = 398 600.4418); we
    /// match those to < 1 mm and < 0.01 mm/s (round-off of ν → M → E).
    #[test]
    fn val_vallado_example_2_6_coe2rv() {
        let (p, e): (f64, f64) = (11_067.790, 0.832_85);
        let nu = deg(92.335);
        let ecc_anomaly = ((1.0 - e * e).sqrt() * nu.sin()).atan2(e + nu.cos());
        let m = ecc_anomaly - e * ecc_anomaly.sin();
        let el = KeplerianElements::new(
            epoch(),
            p / (1.0 - e * e),
            e,
            deg(87.87),
            deg(227.89),
            deg(53.38),
            m,
        )
        .unwrap();
        let (r, v) = el.two_body_state_eci(0.0).unwrap();
        let r_book = Vector3::new(6525.368120986, 6861.531834896, 6449.118614160);
        let v_book = Vector3::new(4.902_278_644_574, 5.533_139_566_279, -1.975_710_098_792);
        assert!((r - r_book).norm() < 1e-6, "{r:?}");
        assert!((v - v_book).norm() < 1e-8, "{v:?}");
        // And back (RV2COE).
        let back = KeplerianElements::from_state_eci(epoch(), r, v).unwrap();
        assert!((back.a_km - el.a_km).abs() < 1e-6);
        assert!((back.e - e).abs() < 1e-12);
        for (x, y) in [
            (back.i_rad, el.i_rad),
            (back.raan_rad, el.raan_rad),
            (back.argp_rad, el.argp_rad),
            (back.mean_anomaly_rad, el.mean_anomaly_rad),
        ] {
            assert!(wrap(x - y).abs() < 1e-10, "{x} vs {y}");
        }
        // This orbit's perigee is inside the Earth: allowed, but visible.
        assert!(el.perigee_altitude_km() < 0.0);
    }

    /// Vallado Example 2-4 (KEPLER): r0 = [1131.340, −2282.343, 6672.423] km,
    /// v0 = [−5.64305, 4.30333, 2.42879] km/s, 40 min later
    /// r = [−4219.7527, 4363.0292, −3958.7666] km,
    /// v = [3.689866, −1.916735, −6.112511] km/s, as quoted by several
    /// independent public test suites (poliastro's among them). Two-body,
    /// via RV2COE, Kepler's equation and COE2RV; we agree to 0.05 m and
    /// 0.25 mm/s, within the book's printed digits (0.1 m, 1 mm/s).
    #[test]
    fn val_vallado_example_2_4_kepler() {
        let r0 = Vector3::new(1131.340, -2282.343, 6672.423);
        let v0 = Vector3::new(-5.64305, 4.30333, 2.42879);
        let el = KeplerianElements::from_state_eci(epoch(), r0, v0).unwrap();
        let (r, v) = el.two_body_state_eci(0.0).unwrap();
        assert!((r - r0).norm() < 1e-8 && (v - v0).norm() < 1e-11);
        let (r, v) = el
            .two_body_state_eci(40.0 * crate::units::S_PER_MIN)
            .unwrap();
        let r_book = Vector3::new(-4219.7527, 4363.0292, -3958.7666);
        let v_book = Vector3::new(3.689866, -1.916735, -6.112511);
        assert!((r - r_book).norm() < 1e-4, "{r:?} {}", (r - r_book).norm());
        assert!((v - v_book).norm() < 1e-6, "{v:?} {}", (v - v_book).norm());
    }

    #[test]
    fn rv2coe_round_trips_including_special_cases() {
        let cases = [
            (7000.0, 0.1, 0.9, 1.0, 2.0, 3.0),
            (7000.0, 0.0, 0.9, 1.0, 0.0, 3.0), // circular inclined
            (42_164.0, 0.2, 0.0, 0.0, 2.0, 3.0), // equatorial: ω from +x
            (42_164.0, 0.0, 0.0, 0.0, 0.0, 5.0), // circular equatorial
            (7000.0, 0.3, std::f64::consts::PI, 0.0, 1.0, 0.5),
        ];
        for (a, e, i, raan, argp, m) in cases {
            let el = KeplerianElements::new(epoch(), a, e, i, raan, argp, m).unwrap();
            let (r, v) = el.two_body_state_eci(0.0).unwrap();
            let back = KeplerianElements::from_state_eci(epoch(), r, v).unwrap();
            let (r2, v2) = back.two_body_state_eci(0.0).unwrap();
            assert!((r2 - r).norm() < 1e-7, "{:?}", (a, e, i));
            assert!((v2 - v).norm() < 1e-10);
            assert!((back.a_km - a).abs() < 1e-6 && (back.e - e).abs() < 1e-10);
        }
        // Open and degenerate orbits are refused.
        let r = Vector3::new(7000.0, 0.0, 0.0);
        let escape = (2.0 * MU_EARTH_KM3_PER_S2 / 7000.0).sqrt();
        for v in [
            Vector3::new(0.0, escape * 1.01, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
        ] {
            assert!(matches!(
                KeplerianElements::from_state_eci(epoch(), r, v),
                Err(OrbitError::EccentricityOutOfRange { .. })
            ));
        }
        assert!(
            KeplerianElements::from_state_eci(epoch(), r, Vector3::new(0.0, f64::NAN, 0.0))
                .is_err()
        );
    }

    /// The mean Sun against the almanac's apparent Sun is the equation of
    /// time EoT = α_mean − α_apparent. Published extremes (e.g. the
    /// Astronomical Almanac, or any EoT table): about −14.2 min around
    /// 11–12 February and +16.4 min around 3 November. Both are flat
    /// extrema, so the date matters little; tolerance 0.3 min covers the
    /// almanac Sun (0.01° = 2.4 s), nutation omitted (≤ 1.1 s) and rounding.
    #[test]
    fn mean_sun_minus_apparent_sun_is_the_equation_of_time() {
        let eot_min = |s: &str| {
            let ep = parse_epoch(s).unwrap();
            let sun = sun_direction_mod(julian_centuries_tt(ep));
            let apparent = sun.y.atan2(sun.x);
            wrap(mean_sun_right_ascension_rad(ep) - apparent).to_degrees() * 4.0
        };
        let feb = eot_min("2026-02-11T12:00:00Z");
        assert!((feb + 14.2).abs() < 0.3, "{feb}");
        let nov = eot_min("2026-11-03T12:00:00Z");
        assert!((nov - 16.4).abs() < 0.3, "{nov}");
        // Over a year, never beyond ±16.6 min.
        let start = parse_epoch("2026-01-01T00:00:00Z").unwrap();
        for d in 0..365 {
            let ep = start + hifitime::Unit::Day * d;
            let sun = sun_direction_mod(julian_centuries_tt(ep));
            let e = wrap(mean_sun_right_ascension_rad(ep) - sun.y.atan2(sun.x)).to_degrees() * 4.0;
            assert!(e.abs() < 16.6, "day {d}: {e}");
        }
    }
}
