//! `[[obstructions]]`: body-fixed keep-out cones.

use super::Check;
use crate::scenario::raw::RawObstruction;
use crate::scenario::{Obstruction, ScenarioError};
use crate::units::deg_to_rad;

impl Check<'_> {
    /// Checks `[[obstructions]]` (none is allowed).
    pub(super) fn obstructions(
        &self,
        raw: &[RawObstruction],
    ) -> Result<Vec<Obstruction>, ScenarioError> {
        let c = self;
        if !raw.is_empty() {
            let names: Vec<&str> = raw.iter().map(|o| o.name.as_str()).collect();
            c.names("obstructions", "entry", &names)?;
        }
        raw.iter()
            .map(|o| {
                let k = |f: &str| format!("obstructions.{}.{f}", o.name);
                let dir = c.required(
                    &k("direction_body"),
                    o.direction_body,
                    "every obstruction needs its cone axis in the body frame",
                )?;
                let half = c.range(&k("half_angle_deg"), o.half_angle_deg, 0.0, 180.0, "deg")?;
                if half <= 0.0 || half >= 180.0 {
                    return Err(c.invalid(
                        k("half_angle_deg"),
                        half,
                        "must be greater than 0 and less than 180 deg",
                    ));
                }
                Ok(Obstruction {
                    name: o.name.clone(),
                    direction_body: c.unit_vector(&k("direction_body"), dir)?,
                    half_angle_rad: deg_to_rad(half),
                })
            })
            .collect()
    }
}
