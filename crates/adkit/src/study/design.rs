//! Inverse design: for each knowledge requirement, the largest value of a
//! chosen scenario key (gyro ARW, tracker NEA, an outage's length, ...)
//! that still meets it, the other keys fixed.
//!
//! The metric (the requirement's worst case over the covariance cases, as
//! its verdict takes it) is assumed to grow with the key. The search
//! brackets the limit from the current value by doubling or halving
//! (stopping at the key's validated range), then bisects in the logarithm
//! to a relative tolerance ([`TOLERANCE`]); a key whose valid values are a
//! lattice (the update interval, a whole multiple of the sample period; a
//! count) is bisected on round values of the lattice. Every point it evaluates, and
//! [`MONOTONICITY_SAMPLES`] more spread over the explored span, are checked
//! for monotonicity, and a failure is reported with the points.
//!
//! ```
//! use adkit::study::design::{largest_meeting, Limit, Metric};
//! // margin(x) = 4 - x² meets up to x = 2.
//! let metric = Metric { valid: &|_| true, margin: &|x| Ok(4.0 - x * x) };
//! let s = largest_meeting(1.0, 1e-3, &metric);
//! let Limit::Found { meets, fails } = s.limit else { panic!() };
//! assert!(meets <= 2.0 && fails > 2.0 && fails / meets <= 1.001 + 1e-12);
//! assert!(s.monotone.is_ok());
//! ```

use std::collections::HashMap;
use std::sync::Mutex;

use rayon::prelude::*;

use crate::requirements::{RequirementKind, RequirementVerdict};
use crate::scenario::{format_number, ScenarioError, ScenarioSource};

/// Relative tolerance of the bisection: the limit found meets the
/// requirement and the value `1 + TOLERANCE` times larger fails.
pub const TOLERANCE: f64 = 1e-3;
/// Extra points, spread in the logarithm over the explored span, at which
/// the metric's monotonicity is checked.
pub const MONOTONICITY_SAMPLES: usize = 8;
/// A rise of the margin smaller than this, relative to the margin, is
/// numerical noise of a flat metric, not a failure of monotonicity.
pub const MONOTONICITY_SLACK: f64 = 1e-6;
/// At most this many doublings (or halvings) from the current value.
pub const MAX_DOUBLINGS: u32 = 40;

/// The answer of the search for one requirement.
#[derive(Debug, Clone, PartialEq)]
pub enum Limit {
    /// The requirement is met at `meets` and fails at `fails`
    /// (`fails / meets ≤ 1 + tolerance`, or the next valid value when the
    /// key's valid values are a lattice coarser than that).
    Found {
        /// Largest value found that meets it.
        meets: f64,
        /// Smallest value found that fails it.
        fails: f64,
    },
    /// Met at every value tried, up to `up_to` (the end of the key's range
    /// or of the doublings).
    MetEverywhere {
        /// Largest value tried.
        up_to: f64,
    },
    /// Failed at every value tried, down to `down_to` (the start of the
    /// key's range or of the halvings).
    FailsEverywhere {
        /// Smallest value tried.
        down_to: f64,
    },
    /// The search could not go on: the message says why.
    Error(String),
}

/// A point where the metric is not monotone: the margin grew from `x0` to `x1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NotMonotone {
    /// Smaller value.
    pub x0: f64,
    /// Margin there.
    pub margin0: f64,
    /// Larger value.
    pub x1: f64,
    /// Margin there (larger than `margin0`).
    pub margin1: f64,
}

/// One search: its answer and its monotonicity check.
#[derive(Debug, Clone, PartialEq)]
pub struct Search {
    /// The answer.
    pub limit: Limit,
    /// `Err` with the first pair of points (in increasing value) at which
    /// the margin increased.
    pub monotone: Result<(), NotMonotone>,
    /// Every point evaluated, sorted by value: `(value, margin)`.
    pub points: Vec<(f64, f64)>,
}

/// What a search evaluates: whether a value is valid for the key (cheap:
/// a load), and the requirement's margin there (an analysis; `Err` stops
/// the search).
pub struct Metric<'a> {
    /// Whether the key may take the value.
    pub valid: &'a (dyn Fn(f64) -> bool + Sync),
    /// The margin (positive: met) at a valid value.
    pub margin: &'a (dyn Fn(f64) -> Result<f64, String> + Sync),
}

impl Metric<'_> {
    fn at(&self, x: f64) -> Result<Option<f64>, String> {
        if !(self.valid)(x) {
            return Ok(None);
        }
        (self.margin)(x).map(Some)
    }
}

/// The largest `x` (from `x0 > 0`) with a margin `≥ 0`, for a margin that
/// decreases with `x`.
pub fn largest_meeting(x0: f64, tolerance: f64, metric: &Metric) -> Search {
    let margin = &|x: f64| metric.at(x);
    let mut points = Vec::new();
    let limit = search(x0, tolerance, margin, metric.valid, &mut points);
    // Monotonicity over the explored span.
    let (lo, hi) = points
        .iter()
        .fold((x0, x0), |(a, b), &(x, _)| (a.min(x), b.max(x)));
    if hi > lo {
        for k in 0..MONOTONICITY_SAMPLES {
            let f = (k as f64 + 0.5) / MONOTONICITY_SAMPLES as f64;
            let x = (lo.ln() + (hi.ln() - lo.ln()) * f).exp();
            if let Ok(Some(m)) = margin(x) {
                points.push((x, m));
            }
        }
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let monotone = points
        .windows(2)
        .find(|w| w[1].1 > w[0].1 + MONOTONICITY_SLACK * w[0].1.abs().max(w[1].1.abs()))
        .map_or(Ok(()), |w| {
            Err(NotMonotone {
                x0: w[0].0,
                margin0: w[0].1,
                x1: w[1].0,
                margin1: w[1].1,
            })
        });
    Search {
        limit,
        monotone,
        points,
    }
}

fn search(
    x0: f64,
    tol: f64,
    margin: &dyn Fn(f64) -> Result<Option<f64>, String>,
    valid: &(dyn Fn(f64) -> bool + Sync),
    points: &mut Vec<(f64, f64)>,
) -> Limit {
    if !(x0.is_finite() && x0 > 0.0) {
        return Limit::Error(format!(
            "the current value {} is not greater than 0: the search brackets by doubling from it",
            format_number(x0)
        ));
    }
    let mut eval = |x: f64| -> Result<Option<f64>, String> {
        let m = margin(x)?;
        if let Some(m) = m {
            points.push((x, m));
        }
        Ok(m)
    };
    let m0 = match eval(x0) {
        Ok(Some(m)) => m,
        Ok(None) => return Limit::Error("the current value is not valid".into()),
        Err(e) => return Limit::Error(e),
    };
    // Bracket: `lo` meets, `hi` fails.
    let (mut lo, mut hi);
    if m0 >= 0.0 {
        lo = x0;
        let mut x = x0;
        loop {
            let next = x * 2.0;
            match eval(next) {
                Err(e) => return Limit::Error(e),
                Ok(Some(m)) if m >= 0.0 => {
                    lo = next;
                    x = next;
                    if next >= x0 * 2f64.powi(MAX_DOUBLINGS as i32) {
                        return Limit::MetEverywhere { up_to: next };
                    }
                }
                Ok(Some(_)) => {
                    hi = next;
                    break;
                }
                Ok(None) => {
                    // The range ends between x and 2x: find its edge.
                    let edge = edge(x, next, valid);
                    match eval(edge) {
                        Err(e) => return Limit::Error(e),
                        Ok(Some(m)) if m >= 0.0 => return Limit::MetEverywhere { up_to: edge },
                        Ok(Some(_)) => {
                            hi = edge;
                            break;
                        }
                        Ok(None) => return Limit::MetEverywhere { up_to: x },
                    }
                }
            }
        }
    } else {
        hi = x0;
        let mut x = x0;
        loop {
            let next = x / 2.0;
            match eval(next) {
                Err(e) => return Limit::Error(e),
                Ok(Some(m)) if m < 0.0 => {
                    hi = next;
                    x = next;
                    if next <= x0 / 2f64.powi(MAX_DOUBLINGS as i32) {
                        return Limit::FailsEverywhere { down_to: next };
                    }
                }
                Ok(Some(_)) => {
                    lo = next;
                    break;
                }
                Ok(None) => {
                    let edge = edge(x, next, valid);
                    match eval(edge) {
                        Err(e) => return Limit::Error(e),
                        Ok(Some(m)) if m < 0.0 => return Limit::FailsEverywhere { down_to: edge },
                        Ok(Some(_)) => {
                            lo = edge;
                            break;
                        }
                        Ok(None) => return Limit::FailsEverywhere { down_to: x },
                    }
                }
            }
        }
    }
    // Bisect in the logarithm. A key whose valid values are a lattice (a
    // whole multiple of a period, a whole number) gets the nearest valid
    // round value instead of the midpoint; the bisection stops when there
    // is none strictly inside the bracket (the lattice's resolution).
    while hi / lo > 1.0 + tol {
        let mid = (lo * hi).sqrt();
        let Some(x) = valid_near(mid, lo, hi, f64::INFINITY, valid) else {
            break;
        };
        match eval(x) {
            Err(e) => return Limit::Error(e),
            Ok(Some(m)) if m >= 0.0 => lo = x,
            Ok(Some(_)) => hi = x,
            Ok(None) => break,
        }
    }
    Limit::Found {
        meets: lo,
        fails: hi,
    }
}

/// `mid` when it is valid, else the valid value nearest to it among its
/// roundings (to 6 down to 1 significant digits, and to a whole number)
/// strictly between `lo` and `hi` and within `window` (relative) of `mid`.
fn valid_near(
    mid: f64,
    lo: f64,
    hi: f64,
    window: f64,
    valid: &(dyn Fn(f64) -> bool + Sync),
) -> Option<f64> {
    if valid(mid) {
        return Some(mid);
    }
    let mut candidates: Vec<f64> = (0..6usize)
        .rev()
        .filter_map(|d| format!("{mid:.d$e}").parse().ok())
        .chain(std::iter::once(mid.round()))
        .filter(|&c: &f64| {
            c > lo.min(hi) && c < hi.max(lo) && c != mid && (c - mid).abs() <= window * mid.abs()
        })
        .collect();
    candidates.sort_by(|a, b| (a - mid).abs().total_cmp(&(b - mid).abs()));
    candidates.dedup();
    candidates.into_iter().find(|&c| valid(c))
}

/// The valid end of the range between `valid_x` and `invalid_x` (either
/// order), to 1e-9 relative: validity is only a load, no analysis. On a
/// lattice of valid values a midpoint counts as inside the range when a
/// round value within 1 % of it is valid (and that value is kept).
fn edge(valid_x: f64, invalid_x: f64, valid: &(dyn Fn(f64) -> bool + Sync)) -> f64 {
    let (mut ok, mut bad) = (valid_x, invalid_x);
    for _ in 0..200 {
        if (bad / ok - 1.0).abs() <= 1e-9 {
            break;
        }
        let mid = (ok * bad).sqrt();
        match valid_near(mid, ok, bad, 0.01, valid) {
            Some(x) => ok = x,
            None => bad = mid,
        }
    }
    ok
}

/// One requirement's answer for one key.
#[derive(Debug, Clone, PartialEq)]
pub struct RequirementLimit {
    /// The requirement's verdict at the current design.
    pub verdict: RequirementVerdict,
    /// The search.
    pub search: Search,
}

/// The answers for one key.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterStudy {
    /// The key path, as `--set` takes it.
    pub key: String,
    /// Its current value, in the key's own units.
    pub current: f64,
    /// One answer per knowledge requirement.
    pub requirements: Vec<RequirementLimit>,
}

/// The current value of `key` in the scenario (with `base` overrides), as
/// a number in the key's own units.
pub fn current_value(
    source: &ScenarioSource,
    base: &[String],
    key: &str,
) -> Result<f64, ScenarioError> {
    source.number_at(base, key)
}

/// For each key of `keys` and each knowledge requirement of the scenario
/// (attitude and drift per axis), the largest value that still meets it.
/// Requirements are searched in parallel; the evaluations of one key are
/// shared between them.
pub fn run(
    source: &ScenarioSource,
    base: &[String],
    keys: &[String],
) -> Result<Vec<ParameterStudy>, ScenarioError> {
    let sc = source.scenario(base)?;
    let now = super::sweep::evaluate(&sc).map_err(|e| ScenarioError::Override {
        spec: base.join(" "),
        message: e,
    })?;
    let knowledge: Vec<RequirementVerdict> = now
        .verdicts
        .iter()
        .filter(|v| {
            matches!(
                v.kind,
                RequirementKind::AttitudeKnowledge | RequirementKind::DriftKnowledge
            )
        })
        .cloned()
        .collect();
    let mut out = Vec::new();
    // A key given twice (or under two spellings of one value,
    // `trackers.ST1.x` and `trackers.0.x`) is searched once, at its first
    // place.
    let mut searched: Vec<String> = Vec::with_capacity(keys.len());
    for key in keys {
        let canonical = source.canonical_key_path(base, key);
        if searched.contains(&canonical) {
            continue;
        }
        searched.push(canonical);
        let current = current_value(source, base, key)?;
        // Margins of every knowledge requirement at a value, memoised.
        type Margins = Result<Option<Vec<f64>>, String>;
        let memo: Mutex<HashMap<u64, Margins>> = Mutex::new(HashMap::new());
        let at = |x: f64| -> Margins {
            if let Some(m) = memo
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .get(&x.to_bits())
            {
                return m.clone();
            }
            let mut sets = base.to_vec();
            sets.push(format!(
                "{key}={}",
                crate::scenario::SweepValue::Float(x).toml_text()
            ));
            let m = match source.scenario(&sets) {
                Err(_) => Ok(None),
                Ok(sc) => super::sweep::evaluate(&sc).map(|d| {
                    Some(
                        knowledge
                            .iter()
                            .map(|k| {
                                d.verdicts
                                    .iter()
                                    .find(|v| v.kind == k.kind && v.subject == k.subject)
                                    .map_or(f64::NAN, |v| v.margin)
                            })
                            .collect(),
                    )
                }),
            };
            memo.lock()
                .unwrap_or_else(|p| p.into_inner())
                .insert(x.to_bits(), m.clone());
            m
        };
        // Validity alone needs no analysis.
        let valid = |x: f64| -> bool {
            let mut sets = base.to_vec();
            sets.push(format!(
                "{key}={}",
                crate::scenario::SweepValue::Float(x).toml_text()
            ));
            source.scenario(&sets).is_ok()
        };
        let requirements = knowledge
            .par_iter()
            .enumerate()
            .map(|(j, v)| {
                let margin =
                    |x: f64| -> Result<f64, String> { Ok(at(x)?.map_or(f64::NAN, |m| m[j])) };
                let metric = Metric {
                    valid: &valid,
                    margin: &margin,
                };
                RequirementLimit {
                    verdict: v.clone(),
                    search: largest_meeting(current, TOLERANCE, &metric),
                }
            })
            .collect();
        out.push(ParameterStudy {
            key: key.clone(),
            current,
            requirements,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn everywhere<'a>(f: &'a (dyn Fn(f64) -> f64 + Sync)) -> Metric<'a> {
        Metric {
            valid: &|_| true,
            margin: Box::leak(Box::new(move |x| Ok(f(x)))),
        }
    }

    #[test]
    fn brackets_up_and_down() {
        // Limit at 10 from 1 (up) and from 100 (down).
        for x0 in [1.0, 100.0] {
            let s = largest_meeting(x0, 1e-3, &everywhere(&|x| 10.0 - x));
            let Limit::Found { meets, fails } = s.limit else {
                panic!("{s:?}")
            };
            assert!(
                meets <= 10.0 && fails > 10.0 && fails / meets <= 1.001,
                "{meets} {fails}"
            );
            assert!(s.monotone.is_ok());
        }
    }

    #[test]
    fn a_range_end_stops_the_bracket() {
        // Valid up to 50; met everywhere there.
        let m = Metric {
            valid: &|x| x <= 50.0,
            margin: &|x| Ok(1.0 - x / 1000.0),
        };
        let s = largest_meeting(1.0, 1e-3, &m);
        let Limit::MetEverywhere { up_to } = s.limit else {
            panic!("{s:?}")
        };
        assert!((up_to - 50.0).abs() < 1e-6, "{up_to}");
        // Valid from 0.5; failed everywhere there.
        let m = Metric {
            valid: &|x| x >= 0.5,
            margin: &|x| Ok(-x),
        };
        let Limit::FailsEverywhere { down_to } = largest_meeting(3.0, 1e-3, &m).limit else {
            panic!()
        };
        assert!((down_to - 0.5).abs() < 1e-6, "{down_to}");
    }

    #[test]
    fn a_lattice_of_valid_values_is_bisected_on_the_lattice() {
        // Valid: whole multiples of 0.5 up to 1000; met up to 100.
        let m = Metric {
            valid: &|x| (x * 2.0).fract() == 0.0 && x <= 1000.0,
            margin: &|x| Ok(100.0 - x),
        };
        let s = largest_meeting(10.0, 1e-3, &m);
        assert_eq!(
            s.limit,
            Limit::Found {
                meets: 100.0,
                fails: 100.5
            },
            "{s:?}"
        );
        // Met everywhere: the range's end is found on the lattice.
        let m = Metric {
            valid: &|x| (x * 2.0).fract() == 0.0 && x <= 1000.0,
            margin: &|_| Ok(1.0),
        };
        let Limit::MetEverywhere { up_to } = largest_meeting(10.0, 1e-3, &m).limit else {
            panic!()
        };
        assert_eq!(up_to, 1000.0);
    }

    #[test]
    fn a_non_monotone_metric_is_reported() {
        // The margin jumps up at 2: from 1 the search meets at 1 and 2,
        // fails at 4 and finds 3; the rise from 1 to 2 is reported.
        let f = |x: f64| if x < 2.0 { 1.5 - x } else { 3.0 - x };
        let s = largest_meeting(1.0, 1e-3, &everywhere(&f));
        let e = s.monotone.unwrap_err();
        assert!(e.x0 < 2.0 && e.x1 >= 2.0 && e.margin1 > e.margin0, "{e:?}");
        let Limit::Found { meets, .. } = s.limit else {
            panic!()
        };
        assert!((meets - 3.0).abs() < 3e-3, "{meets}");
        // A monotone one is not.
        assert!(largest_meeting(1.5, 1e-3, &everywhere(&|x| 3.0 - x))
            .monotone
            .is_ok());
    }
}
