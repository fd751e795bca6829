//! `[orbit]`: the circular sun-synchronous orbit.

use super::Check;
use crate::orbit::CircularOrbit;
use crate::scenario::raw::RawOrbit;
use crate::scenario::ScenarioError;

/// The checked `[orbit]`, with the node's local time as given (the dated
/// mission places its orbit with it).
pub(super) struct CheckedOrbit {
    /// The orbit.
    pub(super) orbit: CircularOrbit,
    /// True when the inclination came from the J2 sun-synchronous condition.
    pub(super) inclination_from_j2: bool,
    /// Local time of the ascending node, h, as given (or from the LTDN).
    pub(super) ltan_hours: f64,
}

impl Check<'_> {
    /// Checks `[orbit]`.
    pub(super) fn orbit(&self, o: &RawOrbit) -> Result<CheckedOrbit, ScenarioError> {
        let c = self;
        let altitude_km = c.range("orbit.altitude_km", o.altitude_km, 150.0, 50_000.0, "km")?;
        let ltan = match (o.ltan_hours, o.ltdn_hours) {
            (Some(ltan), None) => c.range("orbit.ltan_hours", ltan, 0.0, 24.0, "h")?,
            (None, Some(ltdn)) => {
                (c.range("orbit.ltdn_hours", ltdn, 0.0, 24.0, "h")? + 12.0).rem_euclid(24.0)
            }
            (Some(ltan), Some(ltdn)) => {
                return Err(c.invalid(
                    "orbit.ltdn_hours",
                    format!(
                        "{} (with orbit.ltan_hours = {})",
                        crate::scenario::format_number(ltdn),
                        crate::scenario::format_number(ltan)
                    ),
                    "give orbit.ltan_hours or orbit.ltdn_hours (= LTAN ± 12 h), not both",
                ))
            }
            (None, None) => {
                return Err(c.missing(
                    "orbit.ltan_hours",
                    "give orbit.ltan_hours or orbit.ltdn_hours (= LTAN ± 12 h)",
                ))
            }
        };
        let (inclination_rad, inclination_from_j2) = match o.inclination_deg {
            Some(i) => (
                c.range("orbit.inclination_deg", i, 0.0, 180.0, "deg")?
                    .to_radians(),
                false,
            ),
            None => (
                CircularOrbit::sun_synchronous_inclination_rad(altitude_km).map_err(|e| {
                    c.invalid(
                        "orbit.inclination_deg",
                        "(absent: from J2)",
                        format!("{e}; give inclination_deg explicitly"),
                    )
                })?,
                true,
            ),
        };
        let orbit = CircularOrbit::from_ltan(altitude_km, inclination_rad, ltan);
        Ok(CheckedOrbit {
            orbit,
            inclination_from_j2,
            ltan_hours: ltan,
        })
    }
}
