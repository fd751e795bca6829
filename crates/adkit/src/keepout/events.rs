//! Event finding, shared by the keep-out scan and the dated timeline: the
//! intervals where a sampled margin is negative, each edge refined by
//! bisection of the exact margin between the two samples that bracket the
//! sign change.
//!
//! Samples arrive one at a time ([`NegativeIntervals::push`]), so a
//! year-long timeline needs no stored margins. A sample is negative when
//! `m < 0`, not negative when `m >= 0`; a NaN sample is neither, and the
//! next sample starts afresh from it.

use crate::interval::Interval;

/// Bisection for the sign change of `f` in `[a, b]` (`f(a)` and `f(b)` of
/// opposite sign), to a bracket no wider than `tol`; returns its midpoint.
pub(crate) fn bisect(f: &impl Fn(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> f64 {
    let fa_neg = f(a) < 0.0;
    while b - a > tol {
        let m = 0.5 * (a + b);
        if (f(m) < 0.0) == fa_neg {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The negative intervals of one margin, found from its samples in time
/// order. An interval already open at the first sample starts there; one
/// still open at the end is closed by [`NegativeIntervals::finish`].
#[derive(Debug, Clone)]
pub struct NegativeIntervals {
    tolerance_s: f64,
    /// The first sample time, s.
    first_t: Option<f64>,
    /// The previous sample (time, margin).
    prev: Option<(f64, f64)>,
    /// Start of the interval now open.
    open: Option<f64>,
    done: Vec<Interval>,
}

impl NegativeIntervals {
    /// A finder refining edges to `tolerance_s`.
    pub fn new(tolerance_s: f64) -> Self {
        Self {
            tolerance_s,
            first_t: None,
            prev: None,
            open: None,
            done: Vec::new(),
        }
    }

    /// The sample `m` at `t` (later than the previous one). On a sign change
    /// the edge is bisected on `margin(t)` between the previous sample time
    /// and `t`.
    pub fn push(&mut self, t: f64, m: f64, margin: &impl Fn(f64) -> f64) {
        match self.prev {
            None => {
                self.first_t = Some(t);
                if m < 0.0 {
                    self.open = Some(t);
                }
            }
            Some((t0, m0)) if m0 >= 0.0 && m < 0.0 => {
                self.open = Some(bisect(margin, t0, t, self.tolerance_s));
            }
            Some((t0, m0)) if m0 < 0.0 && m >= 0.0 => {
                let end = bisect(margin, t0, t, self.tolerance_s);
                let start = self.open.take().or(self.first_t).unwrap_or(t0);
                self.done.push(Interval::new(start, end));
            }
            _ => {}
        }
        self.prev = Some((t, m));
    }

    /// The intervals found, sorted; one still open is closed at `end_s` (the
    /// end of the span).
    pub fn finish(mut self, end_s: f64) -> Vec<Interval> {
        if let Some(s) = self.open {
            self.done.push(Interval::new(s, end_s));
        }
        self.done
    }
}

/// The intervals where the sampled `margins` (at `times`) are negative,
/// with edges refined on the exact `margin(t)` by bisection. Intervals open
/// at either end of the samples are clipped to them.
pub fn sign_intervals(
    margins: &[f64],
    times: &[f64],
    margin: impl Fn(f64) -> f64,
    tol_s: f64,
) -> Vec<Interval> {
    if margins.is_empty() {
        return Vec::new();
    }
    let mut finder = NegativeIntervals::new(tol_s);
    for (&t, &m) in times.iter().zip(margins) {
        finder.push(t, m, &margin);
    }
    finder.finish(times[margins.len() - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_of_a_sine() {
        // sin(t) < 0 on (π, 2π) and (3π, 4π); the scan covers [0, 13].
        let times: Vec<f64> = (0..=130).map(|k| f64::from(k) * 0.1).collect();
        let margins: Vec<f64> = times.iter().map(|t| t.sin()).collect();
        let iv = sign_intervals(&margins, &times, f64::sin, 1e-9);
        let pi = std::f64::consts::PI;
        assert_eq!(iv.len(), 2);
        for (i, k) in iv.iter().zip([1.0, 3.0]) {
            assert!((i.start_s - k * pi).abs() < 1e-9, "{iv:?}");
            assert!((i.end_s - (k + 1.0) * pi).abs() < 1e-9, "{iv:?}");
        }
    }

    #[test]
    fn open_at_either_end_is_clipped() {
        let f = |t: f64| (t - 1.0) * (t - 3.0); // negative on (1, 3)
        let times = [1.5, 2.0, 2.5];
        let margins = times.map(f);
        assert_eq!(
            sign_intervals(&margins, &times, f, 1e-6),
            vec![Interval::new(1.5, 2.5)]
        );
        // The streaming finder closes an open interval at the given span end.
        let mut finder = NegativeIntervals::new(1e-6);
        for t in times {
            finder.push(t, f(t), &f);
        }
        assert_eq!(finder.finish(2.75), vec![Interval::new(1.5, 2.75)]);
        assert!(sign_intervals(&[], &[], f, 1e-6).is_empty());
    }
}
