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
//!    fixed in this frame.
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
