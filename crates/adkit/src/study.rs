//! The study layer: the only place that reads a checked [`Scenario`] and
//! builds each engine's own setup from it.
//!
//! ```text
//! Scenario ─► study::<name>::setup ─► engine (keepout, covariance, filter,
//!             montecarlo, mission) ─► records ─► requirements
//! ```
//!
//! One file per study: [`keepout`], [`placement`], [`covariance`],
//! [`montecarlo`], [`mission`] and [`filter`] (replay of recorded
//! measurements). The engines know nothing of [`Scenario`]; a test below
//! greps their sources to keep it so.
//!
//! [`Scenario`]: crate::scenario::Scenario

pub mod covariance;
pub mod filter;
pub mod keepout;
pub mod mission;
pub mod montecarlo;
pub mod placement;

use crate::scenario::Scenario;

/// True when the scenario sets up the paper's study, so that the paper's
/// published numbers can be set beside it: everything they depend on (the
/// orbit, the keep-out scan, the attitude cases, seasons and trackers, and
/// the covariance analysis) equals the embedded default's. The title,
/// requirements, figure case, Monte Carlo and mission settings may differ.
///
/// ```
/// use adkit::scenario::{load_scenario, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
/// let load = |sets: &[&str]| {
///     let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
///     load_scenario(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML, &sets).unwrap().scenario
/// };
/// assert!(adkit::study::is_paper_study(&load(&["name=\"renamed\""])));
/// assert!(!adkit::study::is_paper_study(&load(&["orbit.altitude_km=700"])));
/// ```
pub fn is_paper_study(sc: &Scenario) -> bool {
    let p = Scenario::paper_default();
    sc.orbit == p.orbit
        && sc.keepout.duration_s == p.keepout.duration_s
        && sc.keepout.step_s == p.keepout.step_s
        && sc.keepout.atmosphere_height_km == p.keepout.atmosphere_height_km
        && sc.attitude_cases == p.attitude_cases
        && sc.seasons == p.seasons
        && sc.trackers == p.trackers
        && sc.tracker_noise == p.tracker_noise
        && sc.covariance == p.covariance
}

#[cfg(test)]
mod tests {
    /// Every engine source file, by path under `src/`.
    const ENGINE_SOURCES: &[(&str, &str)] = &[
        ("attitude.rs", include_str!("attitude.rs")),
        ("constants.rs", include_str!("constants.rs")),
        ("covariance.rs", include_str!("covariance.rs")),
        (
            "covariance/discrete.rs",
            include_str!("covariance/discrete.rs"),
        ),
        ("ephem.rs", include_str!("ephem.rs")),
        ("ephem/almanac.rs", include_str!("ephem/almanac.rs")),
        ("filter.rs", include_str!("filter.rs")),
        ("filter/propagate.rs", include_str!("filter/propagate.rs")),
        ("filter/reset.rs", include_str!("filter/reset.rs")),
        ("filter/update.rs", include_str!("filter/update.rs")),
        ("keepout.rs", include_str!("keepout.rs")),
        ("keepout/intervals.rs", include_str!("keepout/intervals.rs")),
        ("keepout/placement.rs", include_str!("keepout/placement.rs")),
        ("keepout/timeline.rs", include_str!("keepout/timeline.rs")),
        ("mission.rs", include_str!("mission.rs")),
        ("montecarlo.rs", include_str!("montecarlo.rs")),
        ("montecarlo/rng.rs", include_str!("montecarlo/rng.rs")),
        ("montecarlo/stats.rs", include_str!("montecarlo/stats.rs")),
        ("montecarlo/truth.rs", include_str!("montecarlo/truth.rs")),
        ("orbit.rs", include_str!("orbit.rs")),
        ("orbit/kepler.rs", include_str!("orbit/kepler.rs")),
        ("orbit/tle.rs", include_str!("orbit/tle.rs")),
        ("sensors.rs", include_str!("sensors.rs")),
        ("time.rs", include_str!("time.rs")),
        ("units.rs", include_str!("units.rs")),
    ];

    /// The names an engine must not use: the scenario and the layers above it.
    const UPWARD: &[&str] = &["scenario::", "study::", "requirements::", "crate::io"];

    #[test]
    fn no_engine_imports_the_scenario_or_a_layer_above() {
        for (path, text) in ENGINE_SOURCES {
            for (n, line) in text.lines().enumerate() {
                let code = line.trim_start();
                // Doc comments may point the reader at the study layer.
                if code.starts_with("//") {
                    continue;
                }
                for word in UPWARD {
                    assert!(
                        !code.contains(word),
                        "src/{path}:{}: an engine uses `{word}`: {line}",
                        n + 1
                    );
                }
            }
        }
    }

    #[test]
    fn every_engine_file_is_checked() {
        // A new file under an engine folder must be added to ENGINE_SOURCES.
        let src = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let listed: Vec<&str> = ENGINE_SOURCES.iter().map(|(p, _)| *p).collect();
        let engine_dirs = [
            "covariance",
            "ephem",
            "filter",
            "keepout",
            "montecarlo",
            "orbit",
        ];
        for dir in engine_dirs {
            for entry in std::fs::read_dir(src.join(dir)).expect("engine folder") {
                let name = entry.expect("entry").file_name();
                let name = name.to_string_lossy();
                if name.ends_with(".rs") {
                    let path = format!("{dir}/{name}");
                    assert!(listed.contains(&path.as_str()), "src/{path} is not checked");
                }
            }
            assert!(
                listed.contains(&format!("{dir}.rs").as_str()),
                "src/{dir}.rs"
            );
        }
    }
}
