//! `[keepout]`: the scan settings.

use super::Check;
use crate::orbit::CircularOrbit;
use crate::scenario::raw::RawKeepoutSettings;
use crate::scenario::{AttitudeCase, KeepoutSettings, ScenarioError, Season};

impl Check<'_> {
    /// Checks `[keepout]` against the orbit, attitude cases and seasons.
    pub(super) fn keepout(
        &self,
        ks: &RawKeepoutSettings,
        orbit: &CircularOrbit,
        attitude_cases: &[AttitudeCase],
        seasons: &[Season],
    ) -> Result<KeepoutSettings, ScenarioError> {
        let c = self;
        let orbits = c.range("keepout.orbits", ks.orbits, 1e-3, 10_000.0, "orbits")?;
        let duration_s = orbits * orbit.period_s();
        let step_s = c.positive("keepout.step_s", ks.step_s, "s")?;
        if duration_s / step_s > 2.0e7 {
            return Err(c.invalid(
                "keepout.orbits, keepout.step_s",
                format!(
                    "{} orbits at {} s",
                    crate::scenario::format_number(orbits),
                    crate::scenario::format_number(step_s)
                ),
                format!("the scan would take {:.3e} samples (at most 2e7): use a larger step or fewer orbits", duration_s / step_s),
            ));
        }
        if step_s > duration_s / 8.0 {
            return Err(c.invalid(
                "keepout.step_s",
                step_s,
                format!(
                    "must be at most 1/8 of the scan ({:.1} s)",
                    duration_s / 8.0
                ),
            ));
        }
        let atmosphere_height_km = c.range(
            "keepout.atmosphere_height_km",
            ks.atmosphere_height_km,
            0.0,
            1000.0,
            "km",
        )?;
        let figure_attitude = c.lookup_or_default(
            "keepout.figure_attitude",
            ks.figure_attitude.as_deref(),
            "roll+30",
            attitude_cases.iter().map(|x| x.name.as_str()),
            "attitude case",
        )?;
        let figure_season = c.lookup_or_default(
            "keepout.figure_season",
            ks.figure_season.as_deref(),
            "winter",
            seasons.iter().map(|x| x.name.as_str()),
            "season",
        )?;
        Ok(KeepoutSettings {
            duration_s,
            step_s,
            atmosphere_height_km,
            figure_attitude,
            figure_season,
        })
    }
}
