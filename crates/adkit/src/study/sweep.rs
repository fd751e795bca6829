//! Trade studies: a sweep of scenario keys ([`SweepSpec`], from a
//! scenario's `[sweep]` or a separate file) expanded into designs, each
//! made with the same `--set` machinery as the command line and checked
//! the same way, and evaluated in parallel to one row of headline numbers.
//!
//! Keep-out results depend only on the geometry (orbit, keep-out scan,
//! attitude cases, seasons, trackers), so the keep-out study runs once per
//! distinct geometry, not once per design. A scenario without star
//! trackers (gyros with Earth horizon and fine sun sensors, as
//! `examples/kompsat`) has no keep-outs: its designs run the covariance
//! engine's two-axis path only ([`crate::covariance::two_axis::run`],
//! through [`covariance_headline`]), and their metrics hold no keep-out
//! margins (`DesignMetrics::keepout` is `None`) and only the knowledge
//! verdicts. A design that fails validation
//! or analysis becomes a row holding its error message; it does not stop
//! the sweep. Rows come out in design order whatever the thread count.
//!
//! ```
//! use adkit::scenario::{ScenarioSource, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};
//! use adkit::study::sweep;
//! let source = ScenarioSource::parse(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML).unwrap();
//! let spec = adkit::scenario::load_sweep_spec("spec.toml", r#"
//!     [sweep]
//!     mode = "grid"
//!     [sweep.keys]
//!     "gyro.arw_deg_per_sqrt_s_3sigma" = [2.9e-6, 5.9e-6]
//! "#).unwrap();
//! let base = ["covariance.orbits=1".to_string()];
//! let result = sweep::run(&source, &base, &spec, &|| {}).unwrap();
//! assert_eq!(result.rows.len(), 2);
//! let peak = |r: &sweep::SweepRow| r.outcome.as_ref().unwrap().cases[0].peak_true_prior_sigma[0];
//! // More angle random walk, more attitude error.
//! assert!(peak(&result.rows[1]) > peak(&result.rows[0]));
//! ```

use std::collections::HashMap;
use std::sync::Mutex;

use rayon::prelude::*;

pub mod shards;

use crate::covariance::{CovarianceError, StateSigma};
use crate::requirements::{
    availability_verdict, keepout_verdicts, knowledge_verdicts_from_peaks, KnowledgePeak,
    RequirementVerdict,
};
use crate::scenario::{
    sweep_key_path, Scenario, ScenarioError, ScenarioSource, SweepSpec, SweepValue,
};

/// The headline numbers of one covariance case (1σ, SI): what
/// `adkit covariance --json` reports per case, without the budget.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseHeadline {
    /// Case name.
    pub name: String,
    /// True error at the end of the run.
    pub final_true_sigma: StateSigma,
    /// The filter's own sigma at the end of the run.
    pub final_filter_sigma: StateSigma,
    /// Largest a-priori true error over the last orbit.
    pub peak_true_prior_sigma: StateSigma,
    /// Largest a-priori filter sigma over the last orbit.
    pub peak_filter_prior_sigma: StateSigma,
    /// Largest a-priori |mean| of the error over the last orbit, when the
    /// trackers have orbit harmonics (state order, rad and rad/s).
    pub mean_error_peak_abs: Option<[f64; 6]>,
    /// The carried calibration states (`[filter.estimate]`) at the end of
    /// the run: prior, filter and true 1σ; empty when every source is
    /// ignored.
    pub estimated: Vec<crate::covariance::EstimatedState>,
}

/// The headline numbers of covariance case `case`: the one place the
/// sweep and the inverse design get them from.
///
/// Computed by [`crate::study::covariance::summarise_case_without_budget`],
/// which honours `covariance.method`: by default (`auto`) the steady-state
/// and periodic solvers, equal to the transient run's end values and
/// last-orbit peaks to about 1e-13 relative (validated in
/// `validation/covariance_fast.rs`).
pub fn covariance_headline(sc: &Scenario, case: usize) -> Result<CaseHeadline, CovarianceError> {
    let r = super::covariance::summarise_case_without_budget(sc, case)?;
    Ok(CaseHeadline {
        name: sc.covariance.cases[case].name.clone(),
        final_true_sigma: r.final_true_sigma,
        final_filter_sigma: r.final_filter_sigma,
        peak_true_prior_sigma: r.peak_true_prior_sigma,
        peak_filter_prior_sigma: r.peak_filter_prior_sigma,
        mean_error_peak_abs: r.mean_error_peak_abs,
        estimated: r.estimated,
    })
}

/// The worst keep-out margin per body over every tracker, attitude case
/// and season, rad (negative: violated).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeepoutMargins {
    /// Sun.
    pub sun_rad: f64,
    /// Earth limb.
    pub earth_limb_rad: f64,
    /// Moon (`None` when no tracker has a Moon keep-out).
    pub moon_rad: Option<f64>,
}

/// Everything a sweep reports of one design.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignMetrics {
    /// Every covariance case, in scenario order.
    pub cases: Vec<CaseHeadline>,
    /// Worst keep-out margins; `None` when the scenario has no star
    /// trackers (Earth and sun sensors only: no keep-out study).
    pub keepout: Option<KeepoutMargins>,
    /// Every requirement verdict (keep-outs per tracker, then knowledge per axis).
    pub verdicts: Vec<RequirementVerdict>,
}

/// One design of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// Design number, from 0.
    pub index: usize,
    /// The value of each swept key, in the spec's key order.
    pub values: Vec<SweepValue>,
    /// Its metrics, or the message of its validation or analysis error.
    pub outcome: Result<DesignMetrics, String>,
}

/// A whole sweep: the spec and one row per design, in design order.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepResult {
    /// The spec.
    pub spec: SweepSpec,
    /// The rows.
    pub rows: Vec<SweepRow>,
}

/// Checks that every swept key is a key of the scenario (applied with its
/// first value after `base` overrides). An unknown key or a path that
/// cannot be set is an error naming the sweep key; a value out of range is
/// not (it makes an error row).
pub fn check_keys(
    source: &ScenarioSource,
    base: &[String],
    spec: &SweepSpec,
) -> Result<(), ScenarioError> {
    let mut canonical: Vec<(String, &str)> = Vec::with_capacity(spec.keys.len());
    for k in &spec.keys {
        let first = k.values[0].toml_text();
        let invalid = |allowed: String| ScenarioError::Invalid {
            origin: spec.origin.clone(),
            key_path: sweep_key_path(&k.path),
            value: crate::scenario::show_text(&k.path),
            allowed,
        };
        source
            .check_key_path(base, &k.path, &first)
            .map_err(|message| invalid(format!("not a scenario key path: {message}")))?;
        // Two spellings of one value (`trackers.ST1.x` and `trackers.0.x`,
        // `_1sigma` and `_3sigma`): every row would show both values but
        // the design flies only one.
        let c = source.canonical_key_path(base, &k.path);
        if let Some((_, other)) = canonical
            .iter()
            .find(|(o, _)| crate::scenario::same_value(o, &c))
        {
            return Err(invalid(format!(
                "sets the same scenario value as the sweep key {}: each value may be swept by one key only",
                crate::scenario::show_text(other)
            )));
        }
        canonical.push((c, &k.path));
    }
    Ok(())
}

/// The keep-out part of a design's results, computed once per geometry.
struct GeometryResult {
    margins: KeepoutMargins,
    verdicts: Vec<RequirementVerdict>,
}

/// The geometry the keep-out study depends on, as a key: the keep-out
/// engine's whole setup (orbit, scan, attitudes, seasons, trackers with
/// their keep-outs), written out exactly (`{:?}` of a float round-trips).
fn geometry_key(sc: &Scenario) -> String {
    format!("{:?}", super::keepout::setup(sc))
}

fn keepout_part(sc: &Scenario) -> GeometryResult {
    let study = super::keepout::analyse(sc);
    let min = |f: &dyn Fn(&crate::keepout::KeepoutCase) -> f64| {
        study.cases.iter().map(f).fold(f64::INFINITY, f64::min)
    };
    let moon = study
        .cases
        .iter()
        .filter_map(|c| c.moon_margin_rad)
        .reduce(f64::min);
    GeometryResult {
        margins: KeepoutMargins {
            sun_rad: min(&|c| c.sun_margin_rad),
            earth_limb_rad: min(&|c| c.earth_limb_margin_rad),
            moon_rad: moon,
        },
        verdicts: availability_verdict(&study)
            .into_iter()
            .chain(keepout_verdicts(&sc.trackers, &study))
            .collect(),
    }
}

/// The covariance part of a design's results, with its knowledge verdicts.
fn covariance_part(sc: &Scenario) -> Result<(Vec<CaseHeadline>, Vec<RequirementVerdict>), String> {
    let cases = (0..sc.covariance.cases.len())
        .map(|i| covariance_headline(sc, i))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    let peaks: Vec<KnowledgePeak> = cases
        .iter()
        .map(|c| KnowledgePeak {
            case: c.name.as_str(),
            sigma: c.peak_true_prior_sigma,
            mean_abs: c.mean_error_peak_abs,
        })
        .collect();
    let verdicts = knowledge_verdicts_from_peaks(&sc.requirements, &peaks);
    Ok((cases, verdicts))
}

/// Runs the sweep `spec` over the scenario `source` with `base` overrides
/// (the command line's `--set`s, applied before each design's), designs in
/// parallel on the current rayon pool. `done` is called once per finished
/// design (for a progress bar). Errors only when a swept key is not a key
/// of the scenario ([`check_keys`]).
pub fn run(
    source: &ScenarioSource,
    base: &[String],
    spec: &SweepSpec,
    done: &(dyn Fn() + Sync),
) -> Result<SweepResult, ScenarioError> {
    let all: Vec<usize> = (0..spec.design_count()).collect();
    let rows = run_designs(source, base, spec, &all, done)?;
    Ok(SweepResult {
        spec: spec.clone(),
        rows,
    })
}

/// The rows of the designs `designs` (design numbers below
/// `spec.design_count()`, in the order given) of the sweep [`run`] runs:
/// each row is the one [`run`] makes of that design, whichever other
/// designs are run with it (a shard of a sweep: [`shards`]). Errors only
/// when a swept key is not a key of the scenario ([`check_keys`]).
///
/// # Panics
///
/// When a design number is not below `spec.design_count()`.
pub fn run_designs(
    source: &ScenarioSource,
    base: &[String],
    spec: &SweepSpec,
    designs: &[usize],
    done: &(dyn Fn() + Sync),
) -> Result<Vec<SweepRow>, ScenarioError> {
    check_keys(source, base, spec)?;
    let n = spec.design_count();
    assert!(
        designs.iter().all(|&i| i < n),
        "design numbers below the design count {n}"
    );
    let sets = |i: usize| {
        let mut s = base.to_vec();
        s.extend(spec.overrides(i));
        s
    };
    // 1. Load every design once, note its geometry (an id per distinct
    //    geometry, with the design that first showed it; the keys are held
    //    once per geometry, not per design) and run its covariance cases.
    let seen: Mutex<(HashMap<String, usize>, Vec<usize>)> =
        Mutex::new((HashMap::new(), Vec::new()));
    type Covariance = Result<(Vec<CaseHeadline>, Vec<RequirementVerdict>), String>;
    let evaluated: Vec<Result<(Option<usize>, Covariance), String>> = designs
        .par_iter()
        .map(|&i| {
            let out = source
                .scenario(&sets(i))
                .map_err(|e| e.to_string())
                .map(|sc| {
                    // No trackers, no keep-out study (no geometry id).
                    let id = (!sc.trackers.is_empty()).then(|| {
                        let key = geometry_key(&sc);
                        let mut guard = seen.lock().unwrap_or_else(|p| p.into_inner());
                        let (ids, reps) = &mut *guard;
                        *ids.entry(key).or_insert_with(|| {
                            reps.push(i);
                            reps.len() - 1
                        })
                    });
                    (id, covariance_part(&sc))
                });
            done();
            out
        })
        .collect();
    let reps = seen.into_inner().unwrap_or_else(|p| p.into_inner()).1;
    // 2. One keep-out study per distinct geometry (any design of it gives
    //    the same study: the study is a function of the geometry key).
    let geometry: Vec<Option<GeometryResult>> = reps
        .par_iter()
        .map(|&i| source.scenario(&sets(i)).ok().map(|sc| keepout_part(&sc)))
        .collect();
    // 3. The rows, in the order of `designs`.
    let rows = evaluated
        .into_iter()
        .zip(designs)
        .map(|(e, &i)| {
            let outcome = e.and_then(|(id, cov)| {
                let g = match id {
                    Some(id) => Some(
                        geometry[id]
                            .as_ref()
                            .ok_or_else(|| "internal: keep-out study missing".to_string())?,
                    ),
                    None => None,
                };
                let (cases, knowledge) = cov?;
                let mut verdicts = g.map_or_else(Vec::new, |g| g.verdicts.clone());
                verdicts.extend(knowledge);
                Ok(DesignMetrics {
                    cases,
                    keepout: g.map(|g| g.margins),
                    verdicts,
                })
            });
            SweepRow {
                index: i,
                values: spec.design(i).into_iter().cloned().collect(),
                outcome,
            }
        })
        .collect();
    Ok(rows)
}

/// The metrics of one scenario, as a sweep row holds them: the covariance
/// headlines, the keep-out margins (none without star trackers) and every
/// verdict.
pub fn evaluate(sc: &Scenario) -> Result<DesignMetrics, String> {
    let g = (!sc.trackers.is_empty()).then(|| keepout_part(sc));
    let (cases, knowledge) = covariance_part(sc)?;
    let keepout = g.as_ref().map(|g| g.margins);
    let mut verdicts = g.map_or_else(Vec::new, |g| g.verdicts);
    verdicts.extend(knowledge);
    Ok(DesignMetrics {
        cases,
        keepout,
        verdicts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{load_sweep_spec, DEFAULT_SCENARIO_TOML, EMBEDDED_ORIGIN};

    fn spec(text: &str) -> SweepSpec {
        load_sweep_spec("spec.toml", text).unwrap()
    }

    #[test]
    fn grid_and_zip_expand_in_order() {
        let g = spec("[sweep]\nmode = \"grid\"\n[sweep.keys]\n\"b.x\" = [1, 2, 3]\n\"a.y\" = [\"p\", \"q\"]\n");
        assert_eq!(g.design_count(), 6);
        let sets: Vec<Vec<String>> = (0..6).map(|i| g.overrides(i)).collect();
        // Written order kept (b before a); the last key varies fastest.
        assert_eq!(sets[0], ["b.x=1", "a.y=\"p\""]);
        assert_eq!(sets[1], ["b.x=1", "a.y=\"q\""]);
        assert_eq!(sets[5], ["b.x=3", "a.y=\"q\""]);
        let z = spec("[sweep]\nmode = \"zip\"\n[sweep.keys]\n\"b.x\" = [1, 2]\n\"a.y\" = { from = 10, to = 20, count = 2 }\n");
        assert_eq!(z.design_count(), 2);
        assert_eq!(z.overrides(1), ["b.x=2", "a.y=20"]);
    }

    #[test]
    fn log_range_is_geometric_with_exact_ends() {
        let s = spec("[sweep]\n[sweep.keys]\n\"a.b\" = { log_from = 5.0, to = 40.0, count = 4 }\n");
        let v: Vec<f64> = s.keys[0]
            .values
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!((v[0], v[3]), (5.0, 40.0));
        // 5 · 2^k: equal ratios (rounded to 12 digits, so exactly 10 and 20).
        assert_eq!((v[1], v[2]), (10.0, 20.0), "{v:?}");
        let s =
            spec("[sweep]\n[sweep.keys]\n\"a.b\" = { log_from = 1e-6, to = 1e-3, count = 7 }\n");
        for (k, v) in s.keys[0].values.iter().enumerate() {
            let want = 10f64.powf(-6.0 + 0.5 * k as f64);
            assert!(
                (v.as_f64().unwrap() / want - 1.0).abs() < 1e-11,
                "{k}: {v:?}"
            );
        }
        // A linear range: equal steps; one value is the start.
        let s = spec("[sweep]\n[sweep.keys]\n\"a.b\" = { from = 25, to = 35, count = 5 }\n\"c.d\" = { from = 3.0, to = 9.0, count = 1 }\n");
        let v: Vec<f64> = s.keys[0]
            .values
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(v, [25.0, 27.5, 30.0, 32.5, 35.0]);
        assert_eq!(s.keys[1].values, [SweepValue::Float(3.0)]);
    }

    #[test]
    fn float_values_round_trip_through_set() {
        for x in [2.9e-6, 0.1, 1.0 / 3.0, 1e300, 123456.789, -7.25e-9] {
            let t = SweepValue::Float(x).toml_text();
            let back: toml_edit::Value = t.parse().unwrap();
            let y = back
                .as_float()
                .or(back.as_integer().map(|i| i as f64))
                .unwrap();
            assert_eq!(x, y, "{t}");
        }
    }

    #[test]
    fn one_and_two_threads_give_the_same_rows() {
        let source = ScenarioSource::parse(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML).unwrap();
        let s = spec("[sweep]\n[sweep.keys]\n\"trackers.ST1.sun_keepout_deg\" = [25.0, 35.0]\n\"gyro.arw_deg_per_sqrt_s_3sigma\" = [5.9e-6, -1.0, 1.2e-5]\n");
        let base = [
            "covariance.orbits=1".to_string(),
            "keepout.step_s=30".to_string(),
        ];
        let on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let count = std::sync::atomic::AtomicUsize::new(0);
            let r = pool
                .install(|| {
                    run(&source, &base, &s, &|| {
                        count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    })
                })
                .unwrap();
            assert_eq!(count.into_inner(), 6);
            r
        };
        let (a, b) = (on(1), on(2));
        assert_eq!(a, b);
        // The negative ARW rows are error rows with the --set message.
        for r in &a.rows {
            let bad = r.values[1] == SweepValue::Float(-1.0);
            assert_eq!(r.outcome.is_err(), bad, "{r:?}");
            if let Err(e) = &r.outcome {
                let direct = crate::scenario::load_scenario(
                    EMBEDDED_ORIGIN,
                    DEFAULT_SCENARIO_TOML,
                    &[base.to_vec(), s.overrides(r.index)].concat(),
                )
                .unwrap_err();
                assert_eq!(e, &direct.to_string());
            }
        }
        // ST1's Sun margin moves one for one with its keep-out angle (the
        // minimum angle is the same), and the ARW does not move it.
        let sun = |i: usize| {
            let m = a.rows[i].outcome.as_ref().unwrap();
            let v = m
                .verdicts
                .iter()
                .find(|v| {
                    v.subject == "ST1" && v.kind == crate::requirements::RequirementKind::SunKeepout
                })
                .unwrap();
            (v.margin, v.achieved, m.keepout.unwrap().sun_rad)
        };
        assert_eq!(sun(0), sun(2));
        let d = sun(0).0 - sun(3).0;
        assert!((d - 10f64.to_radians()).abs() < 1e-12, "{d}");
        assert_eq!(sun(0).1, sun(3).1);
        // The worst margin over trackers is never above ST1's.
        assert!(sun(0).2 <= sun(0).0 && sun(3).2 <= sun(3).0);
    }

    #[test]
    fn an_unknown_key_is_named() {
        let source = ScenarioSource::parse(EMBEDDED_ORIGIN, DEFAULT_SCENARIO_TOML).unwrap();
        let s = spec("[sweep]\n[sweep.keys]\n\"gyro.arw_deg_per_sqrt_s_3sgima\" = [1e-6]\n");
        let e = check_keys(&source, &[], &s).unwrap_err().to_string();
        assert!(
            e.contains("sweep.keys.\"gyro.arw_deg_per_sqrt_s_3sgima\""),
            "{e}"
        );
        assert!(e.contains("did you mean"), "{e}");
        let s = spec("[sweep]\n[sweep.keys]\n\"trackers.ST9.sun_keepout_deg\" = [1.0]\n");
        let e = check_keys(&source, &[], &s).unwrap_err().to_string();
        assert!(e.contains("ST9"), "{e}");
    }
}
