//! `[[mission.attitude_schedule]]` and `[mission.slew]`: the attitude
//! schedule's segments (see docs/attitude-schedule.md). Checks that need
//! the trajectory (a slew that does not fit in its gap, a target below the
//! horizon for a whole segment) are made where the study builds the
//! schedule (`study::mission::attitude_law`), with messages of the same form.

use std::path::{Path, PathBuf};

use nalgebra::{Quaternion, UnitQuaternion};

use super::Check;
use crate::attitude::pointing::{
    parse_body_axis, GroundSite, SunSecondary, YawRule, BODY_AXIS_NAMES,
};
use crate::attitude::{EulerOffsets, SlewLimits};
use crate::scenario::error::show_text;
use crate::scenario::raw::{RawMission, RawScheduleSegment, ScheduleModeName};
use crate::scenario::{ScenarioError, ScheduleMode, ScheduleSegment, ScheduleSpec};
use crate::units::deg_to_rad;

/// Largest departure of `q_eci_from_body` from unit norm.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-6;

/// The keys each mode takes (besides name, times and mode).
fn mode_keys(mode: ScheduleModeName) -> &'static [&'static str] {
    match mode {
        ScheduleModeName::Lvlh => &["roll_deg", "pitch_deg", "yaw_deg"],
        ScheduleModeName::Inertial => &["q_eci_from_body"],
        ScheduleModeName::Target => &["lat_deg", "lon_deg", "alt_km", "axis", "yaw"],
        ScheduleModeName::Sun => &["axis", "secondary_axis", "secondary"],
        ScheduleModeName::NadirYawSteering => &[],
        ScheduleModeName::Aem => &["file"],
    }
}

fn mode_name(mode: ScheduleModeName) -> &'static str {
    match mode {
        ScheduleModeName::Lvlh => "lvlh",
        ScheduleModeName::Inertial => "inertial",
        ScheduleModeName::Target => "target",
        ScheduleModeName::Sun => "sun",
        ScheduleModeName::NadirYawSteering => "nadir-yaw-steering",
        ScheduleModeName::Aem => "aem",
    }
}

/// The mode keys a segment gives.
fn given_keys(g: &RawScheduleSegment) -> Vec<&'static str> {
    let mut k = Vec::new();
    let mut add = |name: &'static str, present: bool| {
        if present {
            k.push(name);
        }
    };
    add("roll_deg", g.roll_deg.is_some());
    add("pitch_deg", g.pitch_deg.is_some());
    add("yaw_deg", g.yaw_deg.is_some());
    add("q_eci_from_body", g.q_eci_from_body.is_some());
    add("lat_deg", g.lat_deg.is_some());
    add("lon_deg", g.lon_deg.is_some());
    add("alt_km", g.alt_km.is_some());
    add("axis", g.axis.is_some());
    add("yaw", g.yaw.is_some());
    add("secondary_axis", g.secondary_axis.is_some());
    add("secondary", g.secondary.is_some());
    add("file", g.file.is_some());
    k
}

impl Check<'_> {
    /// Checks the schedule of `[mission]` (start epoch `start`, length
    /// `duration_s`); `None` without segments.
    pub(super) fn schedule(
        &self,
        m: &RawMission,
        start: hifitime::Epoch,
        duration_s: f64,
    ) -> Result<Option<ScheduleSpec>, ScenarioError> {
        let c = self;
        let raw_slew = m.slew.clone().unwrap_or_default();
        let rate = c.range(
            "mission.slew.rate_max_deg_per_s",
            raw_slew.rate_max_deg_per_s,
            0.01,
            30.0,
            "deg/s",
        )?;
        let accel = c.range(
            "mission.slew.accel_max_deg_per_s2",
            raw_slew.accel_max_deg_per_s2,
            0.001,
            10.0,
            "deg/s²",
        )?;
        let slew = SlewLimits {
            rate_max_rad_per_s: deg_to_rad(rate),
            accel_max_rad_per_s2: deg_to_rad(accel),
        };
        if m.attitude_schedule.is_empty() {
            return Ok(None);
        }
        let names: Vec<&str> = m
            .attitude_schedule
            .iter()
            .map(|g| g.name.as_str())
            .collect();
        c.names("mission.attitude_schedule", "segment", &names)?;
        let mut segments: Vec<ScheduleSegment> = Vec::with_capacity(names.len());
        for (i, g) in m.attitude_schedule.iter().enumerate() {
            let key = |k: &str| format!("mission.attitude_schedule[{i}].{k}");
            let time = |k: &str, s: &str| -> Result<f64, ScenarioError> {
                let e = crate::time::parse_epoch(s)
                    .map_err(|e| c.invalid(key(k), show_text(s), e.to_string()))?;
                Ok((e - start).to_seconds())
            };
            let start_s = match (&g.start, g.start_offset_s) {
                (Some(s), None) => time("start", s)?,
                (None, Some(o)) => c.finite(&key("start_offset_s"), o)?,
                (Some(_), Some(_)) => {
                    return Err(c.invalid(
                        key("start_offset_s"),
                        g.start_offset_s.unwrap_or(0.0),
                        "give either start (an epoch) or start_offset_s, not both",
                    ))
                }
                (None, None) => return Err(c.missing(
                    key("start"),
                    "each segment needs start (an epoch) or start_offset_s (s after mission.start)",
                )),
            };
            let end_s = match (&g.end, g.duration_s) {
                (Some(s), None) => time("end", s)?,
                (None, Some(d)) => start_s + c.positive(&key("duration_s"), d, "s")?,
                (Some(_), Some(_)) => {
                    return Err(c.invalid(
                        key("duration_s"),
                        g.duration_s.unwrap_or(0.0),
                        "give either end (an epoch) or duration_s, not both",
                    ))
                }
                (None, None) => {
                    return Err(c.missing(
                        key("end"),
                        "each segment needs end (an epoch) or duration_s",
                    ))
                }
            };
            let span = format!(
                "inside the mission span, 0 to {} s after mission.start",
                crate::scenario::format_number(duration_s)
            );
            // The start key the user gave and its value as written, for
            // the errors about the segment's start.
            let start_given = || {
                let k = if g.start.is_some() {
                    "start"
                } else {
                    "start_offset_s"
                };
                let v = g
                    .start
                    .clone()
                    .map(|s| show_text(&s))
                    .unwrap_or_else(|| crate::scenario::format_number(start_s));
                (key(k), v)
            };
            if start_s < 0.0 || start_s >= duration_s {
                let (k, v) = start_given();
                return Err(c.invalid(k, v, format!("the segment must start {span}")));
            }
            if end_s <= start_s || end_s > duration_s {
                let k = if g.end.is_some() { "end" } else { "duration_s" };
                let v = g
                    .end
                    .clone()
                    .map(|s| show_text(&s))
                    .unwrap_or_else(|| crate::scenario::format_number(end_s - start_s));
                return Err(c.invalid(
                    key(k),
                    v,
                    format!("the segment must end after its start and {span}"),
                ));
            }
            if let Some(prev) = segments.last() {
                if start_s < prev.end_s {
                    let (k, v) = start_given();
                    return Err(c.invalid(
                        k,
                        v,
                        format!(
                            "segments must not overlap and must be in time order: `{}` starts at {} s but `{}` (mission.attitude_schedule[{}]) ends at {} s",
                            g.name,
                            crate::scenario::format_number(start_s),
                            prev.name,
                            i - 1,
                            crate::scenario::format_number(prev.end_s)
                        ),
                    ));
                }
            }
            let allowed = mode_keys(g.mode);
            if let Some(extra) = given_keys(g).into_iter().find(|k| !allowed.contains(k)) {
                return Err(c.invalid(
                    key(extra),
                    "(given)",
                    format!(
                        "mode \"{}\" does not take `{extra}`; it takes: {}",
                        mode_name(g.mode),
                        if allowed.is_empty() {
                            "no parameters".to_string()
                        } else {
                            allowed.join(", ")
                        }
                    ),
                ));
            }
            let mode = self.segment_mode(i, g)?;
            segments.push(ScheduleSegment {
                name: g.name.clone(),
                start_s,
                end_s,
                mode,
            });
        }
        Ok(Some(ScheduleSpec {
            segments,
            slew,
            origin: c.origin.to_string(),
        }))
    }

    fn axis(
        &self,
        key: &str,
        v: Option<&str>,
        default: &str,
    ) -> Result<nalgebra::Unit<nalgebra::Vector3<f64>>, ScenarioError> {
        let s = v.unwrap_or(default);
        parse_body_axis(s).ok_or_else(|| {
            self.invalid(
                key,
                show_text(s),
                format!("a body axis: one of {BODY_AXIS_NAMES}"),
            )
        })
    }

    fn segment_mode(
        &self,
        i: usize,
        g: &RawScheduleSegment,
    ) -> Result<ScheduleMode, ScenarioError> {
        let c = self;
        let key = |k: &str| format!("mission.attitude_schedule[{i}].{k}");
        let why = |what: &str| format!("mode \"{}\" needs {what}", mode_name(g.mode));
        Ok(match g.mode {
            ScheduleModeName::Lvlh => {
                let a = |k: &str, v: Option<f64>| -> Result<f64, ScenarioError> {
                    c.range(&key(k), v.unwrap_or(0.0), -180.0, 180.0, "deg")
                };
                ScheduleMode::Lvlh(EulerOffsets::from_deg(
                    a("roll_deg", g.roll_deg)?,
                    a("pitch_deg", g.pitch_deg)?,
                    a("yaw_deg", g.yaw_deg)?,
                ))
            }
            ScheduleModeName::Inertial => {
                let q = c.required(&key("q_eci_from_body"), g.q_eci_from_body.as_ref(), &why("q_eci_from_body = [w, x, y, z] (scalar first, Hamilton, active: v_eci = q v_body q*)"))?;
                let show = format!(
                    "[{}]",
                    q.iter()
                        .map(|x| crate::scenario::format_number(*x))
                        .collect::<Vec<_>>()
                        .join(", ")
                );
                if q.len() != 4 || q.iter().any(|x| !x.is_finite()) {
                    return Err(c.invalid(
                        key("q_eci_from_body"),
                        show,
                        "four finite numbers [w, x, y, z] (scalar first)",
                    ));
                }
                let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
                if (quat.norm() - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
                    return Err(c.invalid(key("q_eci_from_body"), show, format!("a unit quaternion (norm {} differs from 1 by more than {QUATERNION_NORM_TOLERANCE:e})", crate::scenario::format_number(quat.norm()))));
                }
                ScheduleMode::Inertial(UnitQuaternion::from_quaternion(quat))
            }
            ScheduleModeName::Target => {
                let lat = c.range(
                    &key("lat_deg"),
                    c.required(
                        &key("lat_deg"),
                        g.lat_deg,
                        &why("lat_deg, lon_deg (geodetic, WGS-84) and optionally alt_km"),
                    )?,
                    -90.0,
                    90.0,
                    "deg",
                )?;
                let lon = c.range(
                    &key("lon_deg"),
                    c.required(
                        &key("lon_deg"),
                        g.lon_deg,
                        &why("lat_deg, lon_deg (geodetic, WGS-84) and optionally alt_km"),
                    )?,
                    -180.0,
                    360.0,
                    "deg",
                )?;
                let alt = c.range(&key("alt_km"), g.alt_km.unwrap_or(0.0), -1.0, 100.0, "km")?;
                let axis_body = c.axis(&key("axis"), g.axis.as_deref(), "+z")?;
                let yaw = match g.yaw.as_deref().unwrap_or("zero-yaw") {
                    "zero-yaw" => YawRule::ZeroYaw,
                    "sun-in-xz" => YawRule::SunInXz,
                    other => {
                        return Err(c.invalid(
                            key("yaw"),
                            show_text(other),
                            "\"zero-yaw\" or \"sun-in-xz\"",
                        ))
                    }
                };
                if yaw == YawRule::SunInXz && axis_body.y != 0.0 {
                    return Err(c.invalid(key("axis"), show_text(g.axis.as_deref().unwrap_or("+z")), "yaw = \"sun-in-xz\" keeps the Sun in the body x-z plane, so the pointed axis must lie in it: \"+x\", \"-x\", \"+z\" or \"-z\""));
                }
                ScheduleMode::Target {
                    site: GroundSite {
                        lat_rad: deg_to_rad(lat),
                        lon_rad: deg_to_rad(lon),
                        alt_km: alt,
                    },
                    axis_body,
                    yaw,
                }
            }
            ScheduleModeName::Sun => {
                let axis_body = c.axis(&key("axis"), g.axis.as_deref(), "+x")?;
                let default_secondary = if axis_body.z != 0.0 { "+x" } else { "+z" };
                let secondary_body = c.axis(
                    &key("secondary_axis"),
                    g.secondary_axis.as_deref(),
                    default_secondary,
                )?;
                if axis_body.cross(&secondary_body).norm() < 0.5 {
                    return Err(c.invalid(
                        key("secondary_axis"),
                        show_text(g.secondary_axis.as_deref().unwrap_or(default_secondary)),
                        "a body axis perpendicular to `axis`",
                    ));
                }
                let secondary = match g.secondary.as_deref().unwrap_or("nadir") {
                    "nadir" => SunSecondary::Nadir,
                    "orbit-normal" => SunSecondary::OrbitNormal,
                    "celestial-pole" => SunSecondary::CelestialPole,
                    other => {
                        return Err(c.invalid(
                            key("secondary"),
                            show_text(other),
                            "\"nadir\", \"orbit-normal\" or \"celestial-pole\"",
                        ))
                    }
                };
                ScheduleMode::Sun {
                    axis_body,
                    secondary_body,
                    secondary,
                }
            }
            ScheduleModeName::NadirYawSteering => ScheduleMode::NadirYawSteering,
            ScheduleModeName::Aem => {
                let file = c.required(
                    &key("file"),
                    g.file.clone(),
                    &why("file = \"PATH\" (a CCSDS AEM file, relative to the scenario file)"),
                )?;
                if file.trim().is_empty() || file.chars().any(char::is_control) {
                    return Err(c.invalid(
                        key("file"),
                        show_text(&file),
                        "a file path without control characters",
                    ));
                }
                let path = resolve_relative(c.origin, &file);
                ScheduleMode::Aem { file, path }
            }
        })
    }
}

/// `file` resolved against the folder of the scenario file `origin`
/// (unchanged when absolute, or for the embedded default).
pub fn resolve_relative(origin: &str, file: &str) -> PathBuf {
    let p = Path::new(file);
    if p.is_absolute() || origin == crate::scenario::EMBEDDED_ORIGIN {
        return p.to_path_buf();
    }
    match Path::new(origin).parent() {
        Some(dir) => dir.join(p),
        None => p.to_path_buf(),
    }
}

#[cfg(test)]
mod tests {
    use crate::scenario::{load_scenario, ScenarioError, ScheduleMode, DEFAULT_SCENARIO_TOML};

    const ORIGIN: &str = "/data/plans/day.toml";

    fn with(extra: &str) -> Result<crate::scenario::LoadedScenario, ScenarioError> {
        let text = format!("{DEFAULT_SCENARIO_TOML}\n{extra}");
        load_scenario(ORIGIN, &text, &["mission.duration_days=1".to_string()])
    }

    const SCHEDULE: &str = r#"
[mission.slew]
rate_max_deg_per_s = 1.5
accel_max_deg_per_s2 = 0.2

[[mission.attitude_schedule]]
name = "roll-left"
start_offset_s = 600.0
duration_s = 300.0
mode = "lvlh"
roll_deg = -20.0

[[mission.attitude_schedule]]
name = "inertial"
start = "2026-01-01T00:30:00 UTC"
end = "2026-01-01T00:40:00 UTC"
mode = "inertial"
q_eci_from_body = [0.5, 0.5, 0.5, 0.5]

[[mission.attitude_schedule]]
name = "seoul"
start_offset_s = 3000.0
duration_s = 120.0
mode = "target"
lat_deg = 37.5
lon_deg = 127.0
yaw = "sun-in-xz"

[[mission.attitude_schedule]]
name = "cal"
start_offset_s = 4000.0
duration_s = 600.0
mode = "sun"
axis = "-z"
secondary = "orbit-normal"

[[mission.attitude_schedule]]
name = "steer"
start_offset_s = 5000.0
duration_s = 600.0
mode = "nadir-yaw-steering"

[[mission.attitude_schedule]]
name = "planned"
start_offset_s = 6000.0
duration_s = 600.0
mode = "aem"
file = "att/plan.aem"
"#;

    #[test]
    fn a_schedule_loads_checked_and_round_trips_through_show() {
        let l = with(SCHEDULE).unwrap();
        let spec = l
            .scenario
            .mission
            .as_ref()
            .unwrap()
            .schedule
            .clone()
            .unwrap();
        assert_eq!(spec.segments.len(), 6);
        assert!((spec.slew.rate_max_rad_per_s - 1.5f64.to_radians()).abs() < 1e-15);
        // The epoch form and the offset form give the same clock.
        assert!((spec.segments[1].start_s - 1800.0).abs() < 1e-6);
        assert!((spec.segments[1].end_s - 2400.0).abs() < 1e-6);
        match &spec.segments[3].mode {
            ScheduleMode::Sun {
                axis_body,
                secondary_body,
                ..
            } => {
                assert_eq!(axis_body.into_inner(), -nalgebra::Vector3::z());
                assert_eq!(
                    secondary_body.into_inner(),
                    nalgebra::Vector3::x(),
                    "default secondary for a z Sun axis"
                );
            }
            m => panic!("{m:?}"),
        }
        match &spec.segments[5].mode {
            ScheduleMode::Aem { file, path } => {
                assert_eq!(file, "att/plan.aem");
                assert_eq!(path, &std::path::Path::new("/data/plans/att/plan.aem"));
            }
            m => panic!("{m:?}"),
        }
        // `scenario show` prints the resolved document: it loads back to the
        // same scenario.
        let again = load_scenario(ORIGIN, &l.document, &[]).unwrap();
        assert_eq!(again.scenario, l.scenario);
        assert!(l.document.contains("[[mission.attitude_schedule]]"));
    }

    #[test]
    fn the_default_has_no_schedule_and_shows_none() {
        let l = load_scenario(ORIGIN, DEFAULT_SCENARIO_TOML, &[]).unwrap();
        assert!(l.scenario.mission.unwrap().schedule.is_none());
        assert!(!l.document.contains("attitude_schedule") && !l.document.contains("slew"));
    }

    fn err(extra: &str) -> String {
        match with(extra) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("accepted: {extra}"),
        }
    }

    #[test]
    fn bad_schedules_are_refused_with_the_key_value_and_rule() {
        let seg = |body: &str| format!("[[mission.attitude_schedule]]\nname = \"a\"\n{body}\n");
        let cases = [
            (seg("start_offset_s = 0\nduration_s = 60\nmode = \"spin\""), vec!["mission.attitude_schedule", "spin", "lvlh", "nadir-yaw-steering"]),
            (seg("start_offset_s = 0\nduration_s = 60\nmode = \"target\"\nlat_deg = 10.0"), vec!["mission.attitude_schedule[0].lon_deg", "is missing", "needs lat_deg, lon_deg"]),
            (seg("start_offset_s = 0\nduration_s = 60\nmode = \"inertial\""), vec!["[0].q_eci_from_body", "is missing"]),
            (seg("start_offset_s = 0\nduration_s = 60\nmode = \"inertial\"\nq_eci_from_body = [1.0, 0.1, 0.0, 0.0]"), vec!["q_eci_from_body", "unit quaternion"]),
            (seg("start_offset_s = 0\nduration_s = 60\nmode = \"lvlh\"\nlat_deg = 3.0"), vec!["[0].lat_deg", "does not take", "roll_deg, pitch_deg, yaw_deg"]),
            (seg("start_offset_s = 86000\nduration_s = 600\nmode = \"lvlh\""), vec!["[0].duration_s", "inside the mission span"]),
            (seg("start = \"2025-12-31T23:00:00\"\nduration_s = 60\nmode = \"lvlh\""), vec!["[0].start", "2025-12-31", "inside the mission span"]),
            (seg("duration_s = 60\nmode = \"lvlh\""), vec!["[0].start", "is missing"]),
            (seg("start_offset_s = 0\nduration_s = 60\nmode = \"sun\"\naxis = \"+x\"\nsecondary_axis = \"-x\""), vec!["secondary_axis", "perpendicular"]),
            (seg("start_offset_s = 0\nduration_s = 60\nmode = \"target\"\nlat_deg = 1\nlon_deg = 2\naxis = \"+y\"\nyaw = \"sun-in-xz\""), vec!["[0].axis", "x-z plane"]),
            (seg("start_offset_s = 0\nduration_s = 60\nmode = \"target\"\nlat_deg = 1\nlon_deg = 2\naxis = \"up\""), vec!["[0].axis", "\"+x\""]),
            (seg("start_offset_s = 0\nduration_s = 60\nmode = \"aem\""), vec!["[0].file", "is missing"]),
            (format!("{}{}", seg("start_offset_s = 0\nduration_s = 600\nmode = \"lvlh\""), "[[mission.attitude_schedule]]\nname = \"b\"\nstart_offset_s = 500\nduration_s = 60\nmode = \"lvlh\"\n"), vec!["[1].start_offset_s", "overlap", "`b`", "`a`"]),
            (format!("{}{}", seg("start_offset_s = 0\nduration_s = 60\nmode = \"lvlh\""), "[mission.slew]\nrate_max_deg_per_s = 0.0\n"), vec!["mission.slew.rate_max_deg_per_s", "allowed 0.01 to 30"]),
            (seg("start_offset_s = 0\nduration_s = 60\nmode = \"lvlh\"\ncolour = 1"), vec!["unknown key", "colour"]),
        ];
        for (extra, want) in cases {
            let msg = err(&extra);
            for w in want {
                assert!(msg.contains(w), "{msg:?} lacks {w:?} (input {extra})");
            }
            // The file is named, or the --set that made it fail.
            assert!(
                msg.starts_with(ORIGIN) || msg.starts_with("--set mission.duration_days=1"),
                "{msg}"
            );
        }
    }
}
