//! The worst outage by its effect on knowledge, not by its duration.
//!
//! The outages that reach the filter (the union of its measurement
//! channels' outages: for a fused measurement the times every head is
//! blind, per tracker any head's outage) are cut into *patterns*: one per
//! connected outage, with the set of heads blind during it, its duration
//! and its orbital phase (argument of latitude at its start). Near-equal
//! patterns form a *group* ([`PATTERN_TOLERANCES`]); the covariance is run
//! through the longest [`CANDIDATES_PER_GROUP`] of each group, at most a
//! set number in all ([`candidates`]), and [`select`] reports the worst
//! per axis (peak true 1σ attitude roll, pitch, yaw and bias x, y, z) and
//! the worst overall (the largest attitude peak on any axis).
//!
//! ```
//! use adkit::interval::Interval;
//! use adkit::mission::effect::{candidates, group, OutagePattern, PATTERN_TOLERANCES};
//! let p = |heads: Vec<usize>, a: f64, b: f64, phase: f64| OutagePattern {
//!     heads,
//!     interval: Interval::new(a, b),
//!     phase_rad: phase,
//! };
//! // Two near-equal outages of head 0, and a shorter one of head 1.
//! let pats = vec![p(vec![0], 0.0, 600.0, 1.0), p(vec![0], 9000.0, 9595.0, 1.01), p(vec![1], 20000.0, 20300.0, 1.0)];
//! let groups = group(&pats, &PATTERN_TOLERANCES);
//! assert_eq!(groups, vec![vec![0, 1], vec![2]]);
//! // With room for two runs, each head's group gets one.
//! assert_eq!(candidates(&pats, &groups, 2), vec![(0, 0), (2, 1)]);
//! ```

use crate::covariance::StateSigma;
use crate::interval::Interval;

/// One connected outage reaching the filter.
#[derive(Debug, Clone, PartialEq)]
pub struct OutagePattern {
    /// The heads (indices into the timeline's trackers) blind at some time
    /// during it, ascending.
    pub heads: Vec<usize>,
    /// When, s from the timeline start.
    pub interval: Interval,
    /// Argument of latitude at its start, rad in [0, 2π).
    pub phase_rad: f64,
}

/// When two patterns count as near-equal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatternTolerances {
    /// Durations may differ by this fraction of the longer one ...
    pub duration_rel: f64,
    /// ... or by this much, s, whichever is larger.
    pub duration_abs_s: f64,
    /// Orbital phases may differ by this much (wrapped), rad.
    pub phase_rad: f64,
}

/// The tolerances `mission` groups patterns with: the same heads, duration
/// within 5 % or 10 s, phase within 10° of argument of latitude.
pub const PATTERN_TOLERANCES: PatternTolerances = PatternTolerances {
    duration_rel: 0.05,
    duration_abs_s: 10.0,
    phase_rad: std::f64::consts::PI / 18.0,
};

/// Candidates run per group: its longest members.
pub const CANDIDATES_PER_GROUP: usize = 2;

/// The patterns of the outages `effective` (disjoint, ascending): each with
/// the heads whose `blind` intervals overlap it and `phase_at` its start.
pub fn patterns(
    blind: &[&[Interval]],
    effective: &[Interval],
    phase_at: impl Fn(f64) -> f64,
) -> Vec<OutagePattern> {
    // One cursor per head: both lists are ascending.
    let mut cursor = vec![0usize; blind.len()];
    effective
        .iter()
        .map(|e| {
            let heads = blind
                .iter()
                .zip(cursor.iter_mut())
                .enumerate()
                .filter_map(|(h, (iv, c))| {
                    while *c < iv.len() && iv[*c].end_s <= e.start_s {
                        *c += 1;
                    }
                    (*c < iv.len() && iv[*c].start_s < e.end_s).then_some(h)
                })
                .collect();
            OutagePattern {
                heads,
                interval: *e,
                phase_rad: phase_at(e.start_s).rem_euclid(std::f64::consts::TAU),
            }
        })
        .collect()
}

/// Wrapped difference of two angles, rad in [0, π].
fn phase_difference(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(std::f64::consts::TAU);
    d.min(std::f64::consts::TAU - d)
}

/// Groups near-equal patterns: patterns in order of decreasing duration
/// (ties: earlier first) each join the first group whose first (longest)
/// member has the same heads and is within `tol`, or start a new one.
/// Returns the groups as pattern indices, longest first; groups in order
/// of their longest member.
pub fn group(patterns: &[OutagePattern], tol: &PatternTolerances) -> Vec<Vec<usize>> {
    let mut order: Vec<usize> = (0..patterns.len()).collect();
    order.sort_by(|&a, &b| {
        patterns[b]
            .interval
            .duration_s()
            .total_cmp(&patterns[a].interval.duration_s())
            .then(a.cmp(&b))
    });
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for i in order {
        let p = &patterns[i];
        let d = p.interval.duration_s();
        let found = groups.iter_mut().find(|g| {
            let r = &patterns[g[0]];
            let dr = r.interval.duration_s();
            r.heads == p.heads
                && (dr - d).abs() <= tol.duration_abs_s.max(tol.duration_rel * dr)
                && phase_difference(r.phase_rad, p.phase_rad) <= tol.phase_rad
        });
        match found {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups
}

/// The (pattern, group) pairs to run, at most `max_total`: first the
/// longest member of every group, then the second longest, and so on up to
/// [`CANDIDATES_PER_GROUP`]. Within one rank, groups are taken in turn
/// across head sets (each head set's longest group, then each one's second
/// longest, ...) so that a cap never leaves out the outages of a head set
/// while it runs a second group of another.
pub fn candidates(
    patterns: &[OutagePattern],
    groups: &[Vec<usize>],
    max_total: usize,
) -> Vec<(usize, usize)> {
    // Rank of each group within its head set (groups are longest first).
    let mut seen: Vec<(&[usize], usize)> = Vec::new();
    let mut ranked: Vec<(usize, usize)> = groups
        .iter()
        .enumerate()
        .map(|(g, members)| {
            let heads = &patterns[members[0]].heads[..];
            let rank = match seen.iter_mut().find(|(h, _)| *h == heads) {
                Some((_, n)) => {
                    *n += 1;
                    *n - 1
                }
                None => {
                    seen.push((heads, 1));
                    0
                }
            };
            (rank, g)
        })
        .collect();
    ranked.sort();
    let mut out = Vec::new();
    for member in 0..CANDIDATES_PER_GROUP {
        for &(_, g) in &ranked {
            if out.len() >= max_total {
                return out;
            }
            if let Some(&p) = groups[g].get(member) {
                out.push((p, g));
            }
        }
    }
    out
}

/// One candidate outage and its effect.
#[derive(Debug, Clone, PartialEq)]
pub struct CandidateEffect {
    /// The pattern.
    pub pattern: OutagePattern,
    /// Its group (index into the groups of [`group`]).
    pub group: usize,
    /// The covariance window run through it, s from the timeline start.
    pub window: Interval,
    /// Peak true a-priori 1σ from the outage's start to the window's end.
    pub peak_true_sigma: StateSigma,
}

/// The candidates run and which drives each axis.
#[derive(Debug, Clone, PartialEq)]
pub struct OutageSelection {
    /// Distinct outages reaching the filter (patterns).
    pub patterns: usize,
    /// Groups of near-equal patterns.
    pub groups: usize,
    /// The candidates run, in run order.
    pub candidates: Vec<CandidateEffect>,
    /// The worst overall: the largest peak attitude 1σ on any axis, ties
    /// within [`TIE_REL`] to the earlier (none when there are no
    /// candidates).
    pub worst: Option<usize>,
    /// Per state (roll, pitch, yaw attitude, then x, y, z bias): the
    /// candidate with the largest peak, ties as for `worst` (none when there
    /// are no candidates).
    pub drivers: Option<[usize; 6]>,
}

/// Peaks within this fraction of each other are ties, won by the earlier
/// candidate (the longer outage, or the first in run order): differences
/// that small are below the analysis's precision and would make the choice
/// arbitrary.
pub const TIE_REL: f64 = 1e-3;

/// The first index of the largest `key`, ties within [`TIE_REL`] to the
/// earlier (NaN never wins).
fn argmax(n: usize, key: impl Fn(usize) -> f64) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for i in 0..n {
        let v = key(i);
        if v.is_nan() {
            continue;
        }
        if best.is_none_or(|(_, b)| v > b + TIE_REL * b.abs()) {
            best = Some((i, v));
        }
    }
    best.map(|(i, _)| i)
}

/// The worst candidate overall and per state.
pub fn select(patterns: usize, groups: usize, candidates: Vec<CandidateEffect>) -> OutageSelection {
    let n = candidates.len();
    let c = &candidates;
    let worst = argmax(n, |i| {
        c[i].peak_true_sigma
            .attitude_rad
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    });
    let drivers =
        worst.map(|w| std::array::from_fn(|k| argmax(n, |i| c[i].peak_true_sigma[k]).unwrap_or(w)));
    OutageSelection {
        patterns,
        groups,
        candidates,
        worst,
        drivers,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(heads: Vec<usize>, a: f64, b: f64, phase: f64) -> OutagePattern {
        OutagePattern {
            heads,
            interval: Interval::new(a, b),
            phase_rad: phase,
        }
    }

    /// The heads of a pattern are those blind during it; phases wrap.
    #[test]
    fn patterns_name_the_heads_blind_during_each_outage() {
        let a = [Interval::new(0.0, 10.0), Interval::new(50.0, 61.0)];
        let b = [Interval::new(5.0, 20.0), Interval::new(100.0, 110.0)];
        let eff = crate::interval::union(a.iter().chain(&b).copied().collect());
        let pats = patterns(&[&a, &b], &eff, |t| t - 7.0);
        let heads: Vec<Vec<usize>> = pats.iter().map(|p| p.heads.clone()).collect();
        assert_eq!(heads, vec![vec![0, 1], vec![0], vec![1]]);
        assert_eq!(pats[0].interval, Interval::new(0.0, 20.0));
        assert!((pats[0].phase_rad - (2.0 * std::f64::consts::TAU - 7.0)).abs() < 1e-12);
    }

    /// Phase and duration tolerances both bound a group; head sets never mix.
    #[test]
    fn groups_respect_every_tolerance() {
        let t = PATTERN_TOLERANCES;
        let pats = vec![
            p(vec![0], 0.0, 1000.0, 0.05),
            // Within 5 % and across 2π in phase: same group.
            p(vec![0], 5000.0, 5960.0, std::f64::consts::TAU - 0.05),
            // 6 % shorter: a new group.
            p(vec![0], 9000.0, 9940.0, 0.05),
            // Phase 11° away: a new group.
            p(vec![0], 12000.0, 13000.0, 0.05 + 11f64.to_radians()),
            // Other head: a new group.
            p(vec![1], 15000.0, 16000.0, 0.05),
        ];
        let g = group(&pats, &t);
        assert_eq!(g, vec![vec![0, 1], vec![3], vec![4], vec![2]]);
        // Short outages: the 10 s floor.
        let short = vec![p(vec![0], 0.0, 20.0, 0.0), p(vec![0], 100.0, 111.0, 0.0)];
        assert_eq!(group(&short, &t), vec![vec![0, 1]]);
    }

    /// The cap keeps every head set before a second group of any.
    #[test]
    fn candidates_cover_head_sets_first() {
        let pats = vec![
            p(vec![0], 0.0, 1000.0, 0.0),
            p(vec![0], 2000.0, 2900.0, 0.0),
            p(vec![0], 4000.0, 4800.0, 0.0),
            p(vec![1], 6000.0, 6100.0, 0.0),
        ];
        let g = group(&pats, &PATTERN_TOLERANCES);
        assert_eq!(g.len(), 4);
        assert_eq!(candidates(&pats, &g, 2), vec![(0, 0), (3, 3)]);
        assert_eq!(candidates(&pats, &g, 100).len(), 4);
    }

    /// Per-axis drivers and the worst overall.
    #[test]
    fn select_finds_each_axis_driver() {
        let c = |att: [f64; 3], bias: [f64; 3]| CandidateEffect {
            pattern: p(vec![0], 0.0, 1.0, 0.0),
            group: 0,
            window: Interval::new(0.0, 1.0),
            peak_true_sigma: StateSigma {
                attitude_rad: att,
                bias_rad_per_s: bias,
            },
        };
        let s = select(
            2,
            2,
            vec![
                c([1.0, 5.0, 1.0], [1.0, 0.0, 3.0]),
                c([4.0, 2.0, 2.0], [2.0, 0.0, 1.0]),
            ],
        );
        assert_eq!(s.worst, Some(0));
        assert_eq!(s.drivers, Some([1, 0, 1, 1, 0, 0]));
        // Within 0.1 %: the earlier wins; beyond it, the larger.
        let t = select(
            1,
            1,
            vec![c([1.0; 3], [1.0; 3]), c([1.0009; 3], [1.0011; 3])],
        );
        assert_eq!(t.worst, Some(0));
        assert_eq!(t.drivers, Some([0, 0, 0, 1, 1, 1]));
        assert_eq!(select(0, 0, vec![]).worst, None);
    }
}
