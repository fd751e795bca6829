//! Time intervals and sets of them: keep-out violations, tracker outages,
//! the times all trackers are blind at once.
//!
//! # The rule: half-open `[start, end)`
//!
//! An [`Interval`] holds the times `start_s <= t < end_s`. Every user agrees:
//!
//! - [`Interval::contains`] is half-open;
//! - the covariance engine drops a tracker sample at `t` when an outage
//!   contains `t` (a sample at the outage's end is valid again), and so does
//!   the Monte Carlo truth simulation;
//! - [`union`] merges intervals that touch (`[0, 2) ∪ [2, 3) = [0, 3)`), and
//!   [`intersection`] keeps no empty piece (`[0, 2) ∩ [2, 3) = ∅`), which is
//!   exact under this rule;
//! - keep-out violations are where a margin is negative; their edges are
//!   bisection estimates to a tolerance, so the rule decides nothing there
//!   beyond what the tolerance already does.
//!
//! An interval with `end_s == start_s` is empty. Sets are `Vec<Interval>`;
//! the set functions return them sorted by start, merged, with no two
//! touching.

/// A half-open time interval `[start_s, end_s)` (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Start, s (inside the interval).
    pub start_s: f64,
    /// End, s (the first time after the interval).
    pub end_s: f64,
}

/// Why [`Interval::try_new`] refused its bounds.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum IntervalError {
    /// A bound is NaN.
    #[error("interval [{start_s}, {end_s}) has a NaN bound")]
    NotANumber {
        /// The start given, s.
        start_s: f64,
        /// The end given, s.
        end_s: f64,
    },
    /// The end comes before the start.
    #[error("interval [{start_s}, {end_s}) ends before it starts")]
    EndBeforeStart {
        /// The start given, s.
        start_s: f64,
        /// The end given, s.
        end_s: f64,
    },
}

impl Interval {
    /// The interval `[start_s, end_s)`, refusing a NaN bound and
    /// `end_s < start_s` (`end_s == start_s` is the empty interval). Use it
    /// for bounds that are not ordered by construction.
    pub fn try_new(start_s: f64, end_s: f64) -> Result<Self, IntervalError> {
        if start_s.is_nan() || end_s.is_nan() {
            Err(IntervalError::NotANumber { start_s, end_s })
        } else if end_s < start_s {
            Err(IntervalError::EndBeforeStart { start_s, end_s })
        } else {
            Ok(Self { start_s, end_s })
        }
    }

    /// The interval `[start_s, end_s)` for bounds ordered by construction
    /// (event edges, clipped outages, already-checked scenario values);
    /// `end_s` is clamped to be at least `start_s`, so a bad pair gives an
    /// empty interval rather than a negative duration.
    ///
    /// It stays because its many callers (the engines, the scenario
    /// expansion and the tests) build bounds that are ordered already, and
    /// a panic or an error path there would add nothing; the clamp is kept,
    /// not turned into an assertion, so every output stays as it was.
    /// Untrusted bounds go through [`Interval::try_new`].
    pub fn new(start_s: f64, end_s: f64) -> Self {
        Self {
            start_s,
            end_s: end_s.max(start_s),
        }
    }

    /// Length, s.
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }

    /// The summed length of `intervals`, s: `+0.0` when there are none (an
    /// `f64` sum of nothing is `-0.0`, which JSON and CSV would print).
    pub fn total_duration_s<'a>(intervals: impl IntoIterator<Item = &'a Interval>) -> f64 {
        intervals
            .into_iter()
            .fold(0.0, |total, iv| total + iv.duration_s())
    }

    /// True when `t_s` lies inside: `start_s <= t_s < end_s`.
    pub fn contains(&self, t_s: f64) -> bool {
        self.start_s <= t_s && t_s < self.end_s
    }
}

/// The union of a set of intervals, sorted by start and merged (touching
/// intervals merge).
pub fn union(mut v: Vec<Interval>) -> Vec<Interval> {
    v.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
    let mut out: Vec<Interval> = Vec::with_capacity(v.len());
    for i in v {
        match out.last_mut() {
            Some(last) if i.start_s <= last.end_s => last.end_s = last.end_s.max(i.end_s),
            _ => out.push(i),
        }
    }
    out
}

/// The intersection of two sets of intervals (each is merged first); no
/// empty piece is kept.
pub fn intersection(a: Vec<Interval>, b: Vec<Interval>) -> Vec<Interval> {
    let (a, b) = (union(a), union(b));
    let (mut i, mut j, mut out) = (0, 0, Vec::new());
    while i < a.len() && j < b.len() {
        let s = a[i].start_s.max(b[j].start_s);
        let e = a[i].end_s.min(b[j].end_s);
        if s < e {
            out.push(Interval::new(s, e));
        }
        if a[i].end_s < b[j].end_s {
            i += 1;
        } else {
            j += 1;
        }
    }
    out
}

/// The times in `a` and not in `b` (each is merged first); no empty piece
/// is kept.
pub fn difference(a: Vec<Interval>, b: Vec<Interval>) -> Vec<Interval> {
    let (a, b) = (union(a), union(b));
    let mut out = Vec::new();
    let mut j = 0;
    for iv in a {
        let mut s = iv.start_s;
        while j < b.len() && b[j].end_s <= s {
            j += 1;
        }
        let mut k = j;
        while k < b.len() && b[k].start_s < iv.end_s {
            if b[k].start_s > s {
                out.push(Interval::new(s, b[k].start_s));
            }
            s = s.max(b[k].end_s);
            k += 1;
        }
        if s < iv.end_s {
            out.push(Interval::new(s, iv.end_s));
        }
    }
    out
}

/// The times in every one of `sets` (e.g. all trackers blind at once),
/// sorted and merged. Two or more sets give no empty piece; one set is
/// returned as its [`union`]. No sets give no interval: with no trackers,
/// no time is "all trackers blind".
pub fn intersect_all<S: AsRef<[Interval]>>(sets: &[S]) -> Vec<Interval> {
    let Some((first, rest)) = sets.split_first() else {
        return Vec::new();
    };
    let first = union(first.as_ref().to_vec());
    rest.iter()
        .fold(first, |acc, s| intersection(acc, s.as_ref().to_vec()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn union_and_intersection() {
        let u = union(vec![
            Interval::new(5.0, 7.0),
            Interval::new(0.0, 2.0),
            Interval::new(1.0, 3.0),
        ]);
        assert_eq!(u, vec![Interval::new(0.0, 3.0), Interval::new(5.0, 7.0)]);
        let x = intersection(u, vec![Interval::new(2.0, 6.0)]);
        assert_eq!(x, vec![Interval::new(2.0, 3.0), Interval::new(5.0, 6.0)]);
        // Measure of a ∪ b = |a| + |b| − |a ∩ b|.
        let a = vec![Interval::new(0.0, 4.0), Interval::new(10.0, 12.0)];
        let b = vec![Interval::new(3.0, 11.0)];
        let m = |v: &[Interval]| v.iter().map(Interval::duration_s).sum::<f64>();
        let mut ab = a.clone();
        ab.extend(b.clone());
        assert_eq!(m(&union(ab)), m(&a) + m(&b) - m(&intersection(a, b)));
    }

    #[test]
    fn half_open_rule() {
        let i = Interval::new(1.0, 2.0);
        assert!(i.contains(1.0));
        assert!(i.contains(1.5));
        assert!(!i.contains(2.0));
        assert!(!i.contains(0.999));
        assert!(!i.contains(f64::NAN));
        // Empty: contains nothing, not even its start.
        assert!(!Interval::new(3.0, 3.0).contains(3.0));
        // Touching intervals merge into one with no gap ...
        assert_eq!(
            union(vec![Interval::new(2.0, 3.0), Interval::new(0.0, 2.0)]),
            vec![Interval::new(0.0, 3.0)]
        );
        // ... and share no time.
        assert!(
            intersection(vec![Interval::new(0.0, 2.0)], vec![Interval::new(2.0, 3.0)]).is_empty()
        );
    }

    #[test]
    fn checked_constructor() {
        assert_eq!(
            Interval::try_new(1.0, 2.0),
            Ok(Interval {
                start_s: 1.0,
                end_s: 2.0
            })
        );
        assert_eq!(Interval::try_new(2.0, 2.0), Ok(Interval::new(2.0, 2.0)));
        assert!(matches!(
            Interval::try_new(2.0, 1.0),
            Err(IntervalError::EndBeforeStart { .. })
        ));
        for (s, e) in [(f64::NAN, 1.0), (0.0, f64::NAN), (f64::NAN, f64::NAN)] {
            assert!(matches!(
                Interval::try_new(s, e),
                Err(IntervalError::NotANumber { .. })
            ));
        }
        let msg = Interval::try_new(5.0, 4.0).unwrap_err().to_string();
        assert_eq!(msg, "interval [5, 4) ends before it starts");
        // The clamping constructor turns a reversed pair into an empty interval.
        assert_eq!(Interval::new(2.0, 1.0), Interval::new(2.0, 2.0));
    }

    #[test]
    fn intersect_all_edge_cases() {
        let none: [Vec<Interval>; 0] = [];
        assert!(intersect_all(&none).is_empty());
        // One set: merged.
        assert_eq!(
            intersect_all(&[vec![Interval::new(1.0, 2.0), Interval::new(0.0, 1.0)]]),
            vec![Interval::new(0.0, 2.0)]
        );
        assert_eq!(
            intersect_all(&[
                vec![Interval::new(0.0, 10.0)],
                vec![Interval::new(2.0, 5.0), Interval::new(7.0, 12.0)],
                vec![Interval::new(4.0, 8.0)],
            ]),
            vec![Interval::new(4.0, 5.0), Interval::new(7.0, 8.0)]
        );
    }

    /// A random set: up to 6 intervals with endpoints on a 0.5 s grid in [0, 20].
    fn set() -> impl Strategy<Value = Vec<Interval>> {
        prop::collection::vec((0u32..40, 0u32..8), 0..6).prop_map(|v| {
            v.into_iter()
                .map(|(s, len)| {
                    let s = f64::from(s) * 0.5;
                    Interval::try_new(s, s + f64::from(len) * 0.5).unwrap()
                })
                .collect()
        })
    }

    proptest! {
        #[test]
        fn intersect_all_is_pointwise_all(sets in prop::collection::vec(set(), 1..5)) {
            let all = intersect_all(&sets);
            // Sorted, non-empty pieces, neither overlapping nor touching.
            for w in all.windows(2) {
                prop_assert!(w[0].end_s < w[1].start_s, "{all:?}");
            }
            for i in all.iter().filter(|_| sets.len() > 1) {
                prop_assert!(i.start_s < i.end_s, "{all:?}");
            }
            // Pointwise: on the grid, between grid points and just outside.
            for k in -2..=90 {
                let t = f64::from(k) * 0.25;
                let in_all = sets.iter().all(|s| s.iter().any(|i| i.contains(t)));
                let in_result = all.iter().any(|i| i.contains(t));
                prop_assert_eq!(in_all, in_result, "t = {} sets {:?} -> {:?}", t, sets, all);
            }
        }

        #[test]
        fn difference_is_pointwise_and_not(a in set(), b in set()) {
            let d = difference(a.clone(), b.clone());
            for w in d.windows(2) {
                prop_assert!(w[0].end_s <= w[1].start_s, "{d:?}");
            }
            for i in &d {
                prop_assert!(i.start_s < i.end_s, "{d:?}");
            }
            for k in -2..=90 {
                let t = f64::from(k) * 0.25;
                let want = a.iter().any(|i| i.contains(t)) && !b.iter().any(|i| i.contains(t));
                let got = d.iter().any(|i| i.contains(t));
                prop_assert_eq!(want, got, "t = {} a {:?} b {:?} -> {:?}", t, a, b, d);
            }
        }
    }
}
