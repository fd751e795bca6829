//! `[[attitude]]` cases and `[[seasons]]`.

use super::Check;
use crate::attitude::EulerOffsets;
use crate::ephem::SeasonalSun;
use crate::scenario::raw::{RawAttitudeCase, RawSeason};
use crate::scenario::{AttitudeCase, ScenarioError, Season};

impl Check<'_> {
    /// Checks the `[[attitude]]` cases.
    pub(super) fn attitude_cases(
        &self,
        raw: &[RawAttitudeCase],
    ) -> Result<Vec<AttitudeCase>, ScenarioError> {
        let c = self;
        let names: Vec<&str> = raw.iter().map(|a| a.name.as_str()).collect();
        c.names("attitude", "case", &names)?;
        let mut attitude_cases = Vec::new();
        for a in raw {
            let k = |f: &str| format!("attitude.{}.{f}", a.name);
            attitude_cases.push(AttitudeCase {
                name: a.name.clone(),
                offsets: EulerOffsets::from_deg(
                    c.range(&k("roll_deg"), a.roll_deg, -180.0, 180.0, "deg")?,
                    c.range(&k("pitch_deg"), a.pitch_deg, -90.0, 90.0, "deg")?,
                    c.range(&k("yaw_deg"), a.yaw_deg, -180.0, 180.0, "deg")?,
                ),
            });
        }
        Ok(attitude_cases)
    }

    /// Checks the `[[seasons]]`.
    pub(super) fn seasons(&self, raw: &[RawSeason]) -> Result<Vec<Season>, ScenarioError> {
        let c = self;
        let names: Vec<&str> = raw.iter().map(|s| s.name.as_str()).collect();
        c.names("seasons", "entry", &names)?;
        let mut seasons = Vec::new();
        for s in raw {
            let k = |f: &str| format!("seasons.{}.{f}", s.name);
            let d = c.range(
                &k("sun_declination_deg"),
                s.sun_declination_deg,
                -23.5,
                23.5,
                "deg (the Sun's declination)",
            )?;
            let moon_eci = s
                .moon_eci
                .map(|m| c.unit_vector(&k("moon_eci"), m))
                .transpose()?;
            seasons.push(Season {
                name: s.name.clone(),
                sun: SeasonalSun {
                    declination_rad: d.to_radians(),
                    moon_eci,
                },
            });
        }
        Ok(seasons)
    }
}
