//! `[[trackers]]`: mounting and keep-out angles (their noise is checked
//! with the sensors).

use nalgebra::UnitQuaternion;

use super::Check;
use crate::keepout::TrackerGeometry;
use crate::scenario::raw::RawTracker;
use crate::scenario::{format_number, ScenarioError};

impl Check<'_> {
    /// Checks each tracker's mounting and keep-outs.
    pub(super) fn trackers(
        &self,
        raw: &[RawTracker],
    ) -> Result<Vec<TrackerGeometry>, ScenarioError> {
        let c = self;
        let names: Vec<&str> = raw.iter().map(|t| t.name.as_str()).collect();
        c.names("trackers", "entry", &names)?;
        let mut trackers = Vec::new();
        for t in raw {
            let k = |f: &str| format!("trackers.{}.{f}", t.name);
            let q_body_from_tracker = match (t.boresight_body, t.q_body_from_tracker) {
                (Some(_), Some(_)) => {
                    return Err(c.invalid(
                        k("q_body_from_tracker"),
                        "(both given)",
                        "give boresight_body or q_body_from_tracker, not both",
                    ))
                }
                (None, None) => {
                    return Err(c.missing(
                        k("boresight_body"),
                        "give boresight_body = [x, y, z] or q_body_from_tracker = [w, x, y, z]",
                    ))
                }
                (Some(b), None) => TrackerGeometry::mounting_from_boresight(
                    &c.unit_vector(&k("boresight_body"), b)?,
                ),
                (None, Some(q)) => {
                    let show = format!("[{}]", q.map(format_number).join(", "));
                    if q.iter().any(|x| !x.is_finite()) {
                        return Err(c.invalid(
                            k("q_body_from_tracker"),
                            show,
                            "components must be finite numbers",
                        ));
                    }
                    let qq = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
                    if qq.norm() < 1e-9 {
                        return Err(c.invalid(
                            k("q_body_from_tracker"),
                            show,
                            "must be a non-zero quaternion [w, x, y, z]",
                        ));
                    }
                    UnitQuaternion::from_quaternion(qq)
                }
            };
            let sun = c.range(&k("sun_keepout_deg"), t.sun_keepout_deg, 0.0, 180.0, "deg")?;
            let limb = c.range(
                &k("earth_limb_keepout_deg"),
                t.earth_limb_keepout_deg,
                0.0,
                180.0,
                "deg",
            )?;
            let dark = t
                .dark_limb_keepout_deg
                .map(|d| c.range(&k("dark_limb_keepout_deg"), d, 0.0, 180.0, "deg"))
                .transpose()?;
            let moon = t
                .moon_keepout_deg
                .map(|m| c.range(&k("moon_keepout_deg"), m, 0.0, 180.0, "deg"))
                .transpose()?;
            let tracker = TrackerGeometry::new(
                t.name.clone(),
                q_body_from_tracker,
                sun.to_radians(),
                limb.to_radians(),
                moon.map(f64::to_radians),
            );
            trackers.push(match dark {
                Some(d) => tracker.with_dark_limb_keepout(d.to_radians()),
                None => tracker,
            });
        }
        Ok(trackers)
    }
}
