//! Frames, quaternion convention, units and signs, stated once.
//!
//! Every other module refers to the numbered points here.
//!
//! 1. **Units inside the library** are SI radians and seconds, and kilometres
//!    for orbital distances. Degrees, arcseconds, deg/h, deg/√s, minutes and
//!    hours appear only at the input/output edge (scenario keys, reports), and
//!    the unit is always part of the name (`altitude_km`, `nea_arcsec_3sigma`,
//!    `sun_keepout_deg`). Conversions live in [`crate::units`].
//! 2. **Sigma levels.** Scenario keys give the sigma level in their name
//!    (`_3sigma`). Inside the library every noise parameter is 1σ.
//! 3. **Inertial frame (ECI).** In the paper's seasonal mode (its eq. 1) the
//!    inertial frame is *sun-fixed in right ascension*: +x points to the
//!    Sun's right ascension, +z to the celestial north pole, +y completes the
//!    right-handed triad, so the Sun is `sun_eci = [cos δ, 0, sin δ]` with δ
//!    the solar declination (−23.5° ≤ δ ≤ +23.5°). Over one orbit the Sun is
//!    fixed in this frame. Dated studies use the mean equator and equinox of
//!    date (SGP4's TEME is taken as that frame). Every trajectory and
//!    ephemeris states its frame ([`crate::frame::InertialFrame`]) and the
//!    scene constructors refuse a mix.
//! 4. **Orbit.** Circular, with the ascending node at right ascension
//!    `Ω = (LTAN − 12 h)·15°/h` in the frame of point 3 (LTAN = local time of
//!    the ascending node). Position at argument of latitude `u`:
//!    `r = R3(−Ω)·R1(−i)·[cos u, sin u, 0]ᵀ·r`. Time `t = 0` is the ascending
//!    node and `u = n·t`.
//! 5. **LVLH (orbit) frame**, the paper's "orbital frame": `z` = nadir
//!    (−r̂), `y` = −orbit normal (−ĥ, ĥ = r×v/|r×v|), `x = y × z`, which is
//!    the velocity direction for a circular orbit. Its rate with respect to
//!    inertial space, in LVLH axes, is `[0, −n, 0]` (n = mean motion).
//! 6. **Body frame.** x = roll, y = pitch, z = yaw axis. Attitude offsets from
//!    LVLH are a 3-2-1 (yaw, then pitch, then roll) Euler sequence:
//!    `dcm_lvlh_from_body = Rz(ψ)·Ry(θ)·Rx(φ)`, where `Rx(φ)` is the *active*
//!    right-handed rotation by φ about x. A positive roll turns the body's
//!    +y axis toward LVLH +z (nadir); a positive pitch turns the body's +z axis
//!    toward LVLH +x (velocity); a positive yaw turns +x toward +y.
//! 7. **Names carry frames, destination first.** `dcm_eci_from_lvlh`,
//!    `q_eci_from_body`, `sun_eci`, `boresight_body`. Composition reads as a
//!    product: `q_eci_from_body = q_eci_from_lvlh * q_lvlh_from_body`, and
//!    `v_eci = q_eci_from_body * v_body`.
//! 8. **Quaternions** are Hamilton (`i² = j² = k² = ijk = −1`), nalgebra's
//!    `UnitQuaternion`, *active*: `q_a_from_b` rotates a vector's
//!    coordinates from frame b to frame a by `v_a = q v_b q*`. At every file
//!    edge (CSV, TOML, JSON) they are written scalar first: `[w, x, y, z]`.
//!    A rotation by angle α about unit axis e is `[cos α/2, e sin α/2]`.
//! 9. **Attitude error.** As the paper's eq. 9, the true attitude is the
//!    estimate times a small error, `q_true = q_est ⊗ δq` with both
//!    `q = q_eci_from_body`; so `δq = q_est* ⊗ q_true` rotates from the true
//!    body frame to the estimated body frame, it is expressed in body axes,
//!    and `δθ ≈ 2·vec(δq)`. Reported attitude errors are *estimate minus
//!    truth* (the paper's eq. 21), per body axis (roll, pitch, yaw).
//! 10. **Star trackers.** A boresight is a unit vector in the body frame
//!     (`boresight_body`); any vector a user gives is normalised on load. A
//!     full mounting `q_body_from_tracker` puts the tracker's +z on the
//!     boresight; its x and y are the transverse (cross-boresight) axes.
//! 11. **Keep-out margins** are signed: `margin = angle − keep-out`, so a
//!     margin above zero is allowed and below zero is a violation. The
//!     Earth-limb angle is the angle from the boresight to the nearest point
//!     of the (atmosphere-inflated) Earth disk: `∠(boresight, nadir) − ρ`,
//!     `sin ρ = (R⊕ + h_atm)/|r|`; it is negative when the boresight is on
//!     the Earth disk.
//! 12. **Time** in the library is seconds since the scenario's reference
//!     (the ascending node in seasonal mode).
//! 13. **Earth shadow and the limb's side** ([`crate::keepout::visibility`]).
//!     A Sun or Moon keep-out is violated only when the body is not hidden
//!     by the Earth (radius + `keepout.atmosphere_height_km`) seen from the
//!     spacecraft. Hidden means the *whole disk* is behind the Earth:
//!     `∠(body, nadir) < ρ − ρ_body` (ρ the Earth's angular radius, ρ_body
//!     the body's: 0.267° for the Sun at 1 AU, the Moon's from its distance),
//!     because a partly visible Sun still blinds a tracker. The Earth-limb
//!     keep-out is `earth_limb_keepout_deg` when the limb point nearest the
//!     boresight is sunlit and `dark_limb_keepout_deg` (default: the same)
//!     when it is dark. That point is `P = r + √(r² − R²) u`, `u` the unit
//!     vector at ρ from nadir toward the boresight; it is sunlit when
//!     `P̂ · ŝ ≥ 0` (Sun at infinity, no refraction, a plane terminator).
//! 14. **Availability and events.** A tracker is available when none of its
//!     keep-outs is violated; the set meets `requirements.trackers_available_min
//!     = k` (default: every tracker) when at least k are available, and with
//!     `available_separation_min_deg` when k of them are pairwise at least
//!     that far apart. Violation intervals are half-open `[start, end)`
//!     (point of [`crate::interval`]), found by the bounded-step finder
//!     ([`crate::keepout::events`]): no interval or gap of 0.5 s or more is
//!     missed, and edges are refined to 1 ms.

#[cfg(test)]
mod tests {
    //! Worked examples of the quaternion convention (points 7-9).
    use nalgebra::{Quaternion, UnitQuaternion, Vector3};

    #[test]
    fn val_hamilton_active_worked_example() {
        // Hamilton: i·j = k (Shuster's convention would give i·j = −k).
        let i = Quaternion::new(0.0, 1.0, 0.0, 0.0);
        let j = Quaternion::new(0.0, 0.0, 1.0, 0.0);
        assert_eq!(i * j, Quaternion::new(0.0, 0.0, 0.0, 1.0));
        // Active: a +90° turn about z, [w, x, y, z] = [cos 45°, 0, 0, sin 45°],
        // takes the x axis to the y axis.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let q_a_from_b = UnitQuaternion::from_quaternion(Quaternion::new(h, 0.0, 0.0, h));
        assert!((q_a_from_b * Vector3::x() - Vector3::y()).norm() < 1e-15);
        // Destination-first composition reads as a product.
        let q_b_from_c = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.3);
        let v_c = Vector3::new(0.2, -0.4, 0.9);
        assert!(((q_a_from_b * q_b_from_c) * v_c - q_a_from_b * (q_b_from_c * v_c)).norm() < 1e-15);
    }

    #[test]
    fn val_error_quaternion_worked_example() {
        // q_true = q_est ⊗ δq with δq a 10″ turn about body x: the error is in
        // body axes, recovered as 2·vec(q_est* ⊗ q_true), and the reported
        // estimate-minus-truth error is its negative.
        let q_est = UnitQuaternion::from_euler_angles(0.4, -1.1, 2.0);
        let dtheta = Vector3::new(crate::units::arcsec_to_rad(10.0), 0.0, 0.0);
        let q_true = q_est * UnitQuaternion::from_scaled_axis(dtheta);
        let d = q_est.inverse() * q_true;
        // (2 sin(θ/2) differs from θ by θ³/24 ≈ 5e-15 rad here.)
        assert!((2.0 * d.imag() - dtheta).norm() < 1e-13);
        let e = crate::montecarlo::estimate_errors(
            &q_est,
            &Vector3::zeros(),
            &q_true,
            &Vector3::zeros(),
        );
        assert!((Vector3::new(e[0], e[1], e[2]) + dtheta).norm() < 1e-13);
        // The same error seen in ECI is the body error rotated by the attitude.
        let v_body = Vector3::new(0.0, 1.0, 0.0);
        let seen = q_true * v_body - q_est * v_body;
        // First order in δθ: the second-order term is |δθ|²/2.
        assert!((seen - q_est * dtheta.cross(&v_body)).norm() < dtheta.norm().powi(2));
    }
}
