//! k-of-n tracker availability (conventions point 14).
//!
//! A head is available when none of its keep-outs is violated. The set is
//! available when at least `k` heads are, and, with a minimum separation,
//! when the available heads include `k` whose boresights are pairwise at
//! least that far apart. Between consecutive edges of the heads' blind
//! intervals the available set is constant, so a sweep over those edges
//! gives every interval with fewer than `k`, exactly.

use nalgebra::{Unit, Vector3};

use super::angle_between;
use crate::interval::{self, Interval};

/// The availability requirement: `k` of the `n` heads, optionally `k`
/// pairwise at least `separation_min_rad` apart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AvailabilityRule {
    /// Heads that must be available.
    pub k: usize,
    /// Minimum angle between the boresights of the `k`, rad.
    pub separation_min_rad: Option<f64>,
}

impl AvailabilityRule {
    /// Every one of `n` heads.
    pub fn all(n: usize) -> Self {
        Self {
            k: n,
            separation_min_rad: None,
        }
    }
}

/// The k-of-n availability over a span.
#[derive(Debug, Clone, PartialEq)]
pub struct KOfN {
    /// The rule.
    pub rule: AvailabilityRule,
    /// Heads.
    pub n: usize,
    /// The span, s.
    pub span: Interval,
    /// Fraction of the span with at least `k` (separated) heads available.
    pub fraction: f64,
    /// Every interval with fewer than `k`, sorted.
    pub short: Vec<Interval>,
    /// The fewest usable heads at any time: the largest set of available
    /// heads pairwise at least the separation apart (without a separation:
    /// the available count).
    pub min_usable: usize,
}

impl KOfN {
    /// True when there is no interval with fewer than `k`.
    pub fn passed(&self) -> bool {
        self.short.is_empty()
    }

    /// The longest interval with fewer than `k` (the first of equals).
    pub fn longest(&self) -> Option<Interval> {
        self.short.iter().copied().reduce(|a, b| {
            if b.duration_s() > a.duration_s() {
                b
            } else {
                a
            }
        })
    }

    /// Total time with fewer than `k`, s.
    pub fn short_s(&self) -> f64 {
        Interval::total_duration_s(&self.short)
    }
}

/// The largest subset of `mask` pairwise at least `sep` apart (`ok[i][j]`).
fn largest_separated(mask: u32, ok: &[Vec<bool>]) -> usize {
    // n ≤ 16 (scenario::resources::MAX_TRACKERS): a search over subsets of
    // the available heads, largest first, stopping at the first that fits.
    let heads: Vec<usize> = (0..ok.len()).filter(|i| mask & (1 << i) != 0).collect();
    let m = heads.len();
    let mut best = 0;
    for sub in 1u32..(1u32 << m) {
        let size = sub.count_ones() as usize;
        if size <= best {
            continue;
        }
        let members: Vec<usize> = (0..m).filter(|b| sub & (1 << b) != 0).collect();
        let fits = members
            .iter()
            .enumerate()
            .all(|(x, &a)| members[x + 1..].iter().all(|&b| ok[heads[a]][heads[b]]));
        if fits {
            best = size;
        }
    }
    best
}

/// The k-of-n availability of heads with boresights `boresights_body`
/// (fixed in the body, so their separations are constant) and blind
/// intervals `blind` (one set per head), over `span`.
pub fn k_of_n(
    blind: &[Vec<Interval>],
    boresights_body: &[Unit<Vector3<f64>>],
    rule: AvailabilityRule,
    span: Interval,
) -> KOfN {
    let n = blind.len();
    let ok: Vec<Vec<bool>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    rule.separation_min_rad.is_none_or(|s| {
                        angle_between(&boresights_body[i], &boresights_body[j]) >= s
                    })
                })
                .collect()
        })
        .collect();
    let mut cache: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
    let mut usable = |mask: u32| -> usize {
        if rule.separation_min_rad.is_none() {
            return mask.count_ones() as usize;
        }
        *cache
            .entry(mask)
            .or_insert_with(|| largest_separated(mask, &ok))
    };
    // Sweep the edges: +1 blind at a start, −1 at an end, per head.
    let merged: Vec<Vec<Interval>> = blind
        .iter()
        .map(|b| interval::intersection(b.clone(), vec![span]))
        .collect();
    let mut edges: Vec<f64> = vec![span.start_s, span.end_s];
    for b in &merged {
        for i in b {
            edges.push(i.start_s);
            edges.push(i.end_s);
        }
    }
    edges.sort_by(f64::total_cmp);
    edges.dedup();
    let mut short = Vec::new();
    let mut min_usable = n;
    let mut cursor = vec![0usize; n];
    for w in edges.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b <= a {
            continue;
        }
        let mid = 0.5 * (a + b);
        let mut mask = 0u32;
        for (h, set) in merged.iter().enumerate() {
            while cursor[h] < set.len() && set[cursor[h]].end_s <= mid {
                cursor[h] += 1;
            }
            let blind_now = cursor[h] < set.len() && set[cursor[h]].contains(mid);
            if !blind_now {
                mask |= 1 << h;
            }
        }
        let u = usable(mask);
        min_usable = min_usable.min(u);
        if u < rule.k {
            short.push(Interval::new(a, b));
        }
    }
    let short = interval::union(short);
    let d = span.duration_s();
    let short_s = Interval::total_duration_s(&short);
    KOfN {
        rule,
        n,
        span,
        fraction: if d > 0.0 { 1.0 - short_s / d } else { 1.0 },
        short,
        min_usable,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn iv(a: f64, b: f64) -> Interval {
        Interval::new(a, b)
    }

    #[test]
    fn two_of_three_by_pointwise_counting() {
        let blind = vec![
            vec![iv(1.0, 4.0), iv(8.0, 9.0)],
            vec![iv(3.0, 6.0)],
            vec![iv(3.5, 3.75), iv(8.5, 10.0)],
        ];
        let b = [Vector3::x_axis(), Vector3::y_axis(), Vector3::z_axis()];
        let span = iv(0.0, 10.0);
        for k in 0..=3 {
            let r = k_of_n(
                &blind,
                &b,
                AvailabilityRule {
                    k,
                    separation_min_rad: None,
                },
                span,
            );
            // Independent: count available heads on a fine grid.
            for step in 0..1000 {
                let t = f64::from(step) * 0.01 + 0.005;
                let avail = blind
                    .iter()
                    .filter(|s| !s.iter().any(|i| i.contains(t)))
                    .count();
                let short = r.short.iter().any(|i| i.contains(t));
                assert_eq!(short, avail < k, "k {k} t {t}: {:?}", r.short);
            }
        }
        let r2 = k_of_n(
            &blind,
            &b,
            AvailabilityRule {
                k: 2,
                separation_min_rad: None,
            },
            span,
        );
        // Fewer than 2: [3, 4) (heads 1, 2 blind; 3 blind in [3.5, 3.75)) and [8.5, 9).
        assert_eq!(r2.short, vec![iv(3.0, 4.0), iv(8.5, 9.0)]);
        assert!((r2.fraction - 0.85).abs() < 1e-12);
        assert_eq!(r2.min_usable, 0);
        assert_eq!(r2.longest(), Some(iv(3.0, 4.0)));
    }

    #[test]
    fn separation_removes_parallel_pairs() {
        // Heads 0 and 1 are 10° apart, head 2 is 90° from both.
        let d = 10f64.to_radians();
        let b = [
            Vector3::x_axis(),
            Unit::new_normalize(Vector3::new(d.cos(), d.sin(), 0.0)),
            Vector3::z_axis(),
        ];
        let blind = vec![vec![], vec![], vec![iv(2.0, 5.0)]];
        let span = iv(0.0, 10.0);
        let free = k_of_n(
            &blind,
            &b,
            AvailabilityRule {
                k: 2,
                separation_min_rad: None,
            },
            span,
        );
        assert!(free.passed());
        let sep = AvailabilityRule {
            k: 2,
            separation_min_rad: Some(20f64.to_radians()),
        };
        let r = k_of_n(&blind, &b, sep, span);
        // With head 2 blind only the 10°-apart pair is left: not enough.
        assert_eq!(r.short, vec![iv(2.0, 5.0)]);
        assert_eq!(r.min_usable, 1);
    }
}
