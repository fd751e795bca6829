//! Time intervals: union and intersection of sorted interval sets.

/// A closed time interval `[start_s, end_s]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Start, s.
    pub start_s: f64,
    /// End, s.
    pub end_s: f64,
}

impl Interval {
    /// A new interval; `end_s` is clamped to be at least `start_s`.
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
    /// True when `t_s` lies inside.
    pub fn contains(&self, t_s: f64) -> bool {
        (self.start_s..=self.end_s).contains(&t_s)
    }
}

/// The union of a set of intervals, sorted and merged.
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

/// The intersection of two sets of intervals (each is merged first).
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
