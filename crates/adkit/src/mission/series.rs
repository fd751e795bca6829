//! Dated time series over a timeline: each head's angles and margins to
//! the Sun, Moon and Earth limb, the Sun's beta angle and the number of
//! heads available, sampled at a bounded step; the times fewer than k
//! heads are available; and the smallest Moon margin of each head.
//!
//! The step over a whole mission is [`series_step_s`]: at least
//! [`SERIES_STEP_MIN_S`], and coarse enough that a series has at most
//! [`SERIES_MAX_ROWS`] samples (a year: 631 s). Outage edges are not taken
//! from the series: the timeline's intervals are exact to 1 ms.

use nalgebra::Vector3;

use crate::interval::Interval;
use crate::keepout::timeline::DatedScene;
use crate::keepout::{Angles, Body, TrackerGeometry};
use crate::orbit::{OrbitError, Trajectory};

/// Smallest step of a whole-mission series, s (one minute).
pub const SERIES_STEP_MIN_S: f64 = crate::units::S_PER_MIN;
/// Most samples in a whole-mission series.
pub const SERIES_MAX_ROWS: usize = 50_000;
/// Samples of a zoom series around one outage.
pub const ZOOM_SAMPLES: usize = 2001;

/// The step of a whole-mission series over `duration_s`: whole seconds, at
/// least [`SERIES_STEP_MIN_S`], with at most [`SERIES_MAX_ROWS`] samples
/// from 0 to `duration_s`.
pub fn series_step_s(duration_s: f64) -> f64 {
    (duration_s / (SERIES_MAX_ROWS - 1) as f64)
        .max(SERIES_STEP_MIN_S)
        .ceil()
}

/// The sample times `0, step, 2 step, ...` up to `duration_s`.
pub fn sample_times(t0_s: f64, t1_s: f64, step_s: f64) -> Vec<f64> {
    let n = ((t1_s - t0_s) / step_s + 1e-9).floor().max(0.0) as usize + 1;
    (0..n).map(|k| t0_s + k as f64 * step_s).collect()
}

/// One head's angles and signed margins (rad; NaN when not modelled).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HeadSeries {
    /// Boresight to the Sun's centre.
    pub sun_rad: Vec<f64>,
    /// Sun margin (angle − keep-out).
    pub sun_margin_rad: Vec<f64>,
    /// Boresight to the Moon's centre.
    pub moon_rad: Vec<f64>,
    /// Moon margin from its limb (angle − radius − keep-out).
    pub moon_margin_rad: Vec<f64>,
    /// Boresight to the Earth limb (with atmosphere).
    pub earth_limb_rad: Vec<f64>,
    /// Earth-limb margin.
    pub earth_limb_margin_rad: Vec<f64>,
}

impl HeadSeries {
    /// The angle and margin series of `body`.
    pub fn of(&self, body: Body) -> (&[f64], &[f64]) {
        match body {
            Body::Sun => (&self.sun_rad, &self.sun_margin_rad),
            Body::Moon => (&self.moon_rad, &self.moon_margin_rad),
            Body::EarthLimb => (&self.earth_limb_rad, &self.earth_limb_margin_rad),
        }
    }
}

/// A sampled dated series.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DatedSeries {
    /// Sample times, s from the timeline start.
    pub t_s: Vec<f64>,
    /// Per head (timeline order).
    pub heads: Vec<HeadSeries>,
    /// The Sun's beta angle: its elevation above the orbit plane, rad.
    pub beta_rad: Vec<f64>,
    /// Heads with no outage at the sample.
    pub heads_available: Vec<usize>,
}

/// The Sun's beta angle, `asin(ŝ · ĥ)` with `ĥ` the orbit normal `r × v`.
pub fn beta_angle_rad(r_km: &Vector3<f64>, v_km_s: &Vector3<f64>, sun: &Vector3<f64>) -> f64 {
    let h = r_km.cross(v_km_s);
    (h.dot(sun) / (h.norm() * sun.norm()))
        .clamp(-1.0, 1.0)
        .asin()
}

/// Argument of latitude of a state: the angle from the ascending node to
/// `r` in the orbit plane, rad in [0, 2π).
pub fn argument_of_latitude_rad(r_km: &Vector3<f64>, v_km_s: &Vector3<f64>) -> f64 {
    let h = r_km.cross(v_km_s).normalize();
    let node = Vector3::z().cross(&h);
    // An equatorial orbit has no node: measure from x.
    let node = if node.norm() < 1e-12 {
        Vector3::x()
    } else {
        node.normalize()
    };
    let m = h.cross(&node);
    r_km.dot(&m)
        .atan2(r_km.dot(&node))
        .rem_euclid(std::f64::consts::TAU)
}

/// Heads with no outage at `t_s`: `blind[h]` ascending, disjoint, half-open.
pub fn heads_available_at(blind: &[&[Interval]], t_s: f64) -> usize {
    blind
        .iter()
        .filter(|iv| {
            let k = iv.partition_point(|i| i.end_s <= t_s);
            !(k < iv.len() && iv[k].contains(t_s))
        })
        .count()
}

/// The number of heads available as a step function: `(t, n)` at 0 and
/// at every time the count changes (ascending), from the interval lists.
pub fn heads_available_steps(blind: &[&[Interval]]) -> Vec<(f64, usize)> {
    let n = blind.len();
    let mut events: Vec<(f64, i64)> = blind
        .iter()
        .flat_map(|iv| iv.iter().flat_map(|i| [(i.start_s, -1), (i.end_s, 1)]))
        .collect();
    events.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = vec![(0.0, n)];
    let mut count = n as i64;
    let mut k = 0;
    while k < events.len() {
        let t = events[k].0;
        while k < events.len() && events[k].0 == t {
            count += events[k].1;
            k += 1;
        }
        let c = count.max(0) as usize;
        match out.last_mut() {
            Some(l) if l.0 == t => l.1 = c,
            Some(l) if l.1 == c => {}
            _ => out.push((t, c)),
        }
    }
    out
}

/// The intervals in `[0, duration_s)` with fewer than `k` of the heads
/// available (more than `n − k` blind at once).
pub fn fewer_than_available(blind: &[&[Interval]], k: usize) -> Vec<Interval> {
    let n = blind.len();
    if k == 0 {
        return Vec::new();
    }
    let limit = n.saturating_sub(k); // blind count must exceed this
    let mut events: Vec<(f64, i32)> = blind
        .iter()
        .flat_map(|iv| iv.iter().flat_map(|i| [(i.start_s, 1), (i.end_s, -1)]))
        .collect();
    // Ends before starts at equal times: half-open intervals.
    events.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut out: Vec<Interval> = Vec::new();
    let mut count = 0i32;
    let mut open: Option<f64> = None;
    for (t, d) in events {
        count += d;
        let over = count > limit as i32;
        match (open, over) {
            (None, true) => open = Some(t),
            (Some(s), false) => {
                if t > s {
                    out.push(Interval::new(s, t));
                }
                open = None;
            }
            _ => {}
        }
    }
    crate::interval::union(out)
}

/// Samples `trackers` at `times`.
pub fn sample(
    scene: &DatedScene,
    trajectory: &dyn Trajectory,
    trackers: &[TrackerGeometry],
    blind: &[&[Interval]],
    times: Vec<f64>,
    atmosphere_km: f64,
) -> Result<DatedSeries, OrbitError> {
    let n = times.len();
    let mut heads: Vec<HeadSeries> = trackers
        .iter()
        .map(|_| HeadSeries {
            sun_rad: Vec::with_capacity(n),
            sun_margin_rad: Vec::with_capacity(n),
            moon_rad: Vec::with_capacity(n),
            moon_margin_rad: Vec::with_capacity(n),
            earth_limb_rad: Vec::with_capacity(n),
            earth_limb_margin_rad: Vec::with_capacity(n),
        })
        .collect();
    let mut beta_rad = Vec::with_capacity(n);
    let mut heads_available = Vec::with_capacity(n);
    for &t in &times {
        let snap = scene.snapshot(t)?;
        let (r, v) = trajectory.state_eci(t)?;
        beta_rad.push(beta_angle_rad(&r, &v, &snap.sun_eci));
        heads_available.push(heads_available_at(blind, t));
        for (tr, hs) in trackers.iter().zip(heads.iter_mut()) {
            let a = Angles::at(tr, &snap, atmosphere_km);
            let m = |b| a.margin(tr, b).unwrap_or(f64::NAN);
            hs.sun_rad.push(a.sun_rad);
            hs.sun_margin_rad.push(m(Body::Sun));
            hs.moon_rad.push(a.moon_rad.unwrap_or(f64::NAN));
            hs.moon_margin_rad.push(m(Body::Moon));
            hs.earth_limb_rad.push(a.earth_limb_rad);
            hs.earth_limb_margin_rad.push(m(Body::EarthLimb));
        }
    }
    Ok(DatedSeries {
        t_s: times,
        heads,
        beta_rad,
        heads_available,
    })
}

/// The smallest value of `f`, from its samples `values` at `t_s` (step
/// `step_s`): every sampled local minimum refined by golden section within
/// one step either side, to 1 ms (a margin to a fixed direction has one
/// minimum per orbit, so the bracket of a few tenths of an orbit holds one).
/// None when no sample is finite.
pub fn refined_minimum(
    t_s: &[f64],
    values: &[f64],
    step_s: f64,
    f: impl Fn(f64) -> f64,
) -> Option<(f64, f64)> {
    let n = values.len().min(t_s.len());
    let v = |i: usize| values[i];
    let (t_end, t_start) = (t_s[n.checked_sub(1)?], t_s[0]);
    (0..n)
        .filter(|&i| {
            v(i).is_finite() && (i == 0 || v(i - 1) >= v(i)) && (i + 1 == n || v(i + 1) >= v(i))
        })
        .map(|i| {
            let a = (t_s[i] - step_s).max(t_start);
            let b = (t_s[i] + step_s).min(t_end);
            let (t, m) = crate::keepout::golden_min(&f, a, b, 1e-3);
            if m.is_finite() && m < v(i) {
                (t, m)
            } else {
                (t_s[i], v(i))
            }
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// The smallest value of `f` inside the intervals `iv` (each where a
/// margin is negative, so it holds one minimum), by golden section to
/// 1 ms. None when `iv` is empty.
pub fn interval_minimum(iv: &[Interval], f: impl Fn(f64) -> f64) -> Option<(f64, f64)> {
    iv.iter()
        .map(|i| crate::keepout::golden_min(&f, i.start_s, i.end_s, 1e-3))
        .filter(|(_, m)| m.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The step bounds the rows; short spans use the floor.
    #[test]
    fn series_step_bounds_rows() {
        for days in [0.2, 1.0, 30.0, 365.0, 3660.0] {
            let d = days * crate::constants::S_PER_DAY;
            let step = series_step_s(d);
            assert!(step >= SERIES_STEP_MIN_S);
            let rows = sample_times(0.0, d, step).len();
            assert!(rows <= SERIES_MAX_ROWS, "{days} d: {rows}");
        }
        assert_eq!(series_step_s(crate::units::S_PER_HOUR), SERIES_STEP_MIN_S);
        assert_eq!(sample_times(0.0, 100.0, 50.0), vec![0.0, 50.0, 100.0]);
    }

    /// Counting against a brute-force check on a fine grid.
    #[test]
    fn fewer_than_k_matches_counting() {
        let a = [Interval::new(0.0, 10.0), Interval::new(30.0, 50.0)];
        let b = [Interval::new(5.0, 35.0)];
        let c = [Interval::new(8.0, 9.0), Interval::new(40.0, 62.0)];
        let blind: [&[Interval]; 3] = [&a, &b, &c];
        for k in 1..=3 {
            let iv = fewer_than_available(&blind, k);
            for j in 0..700 {
                let t = j as f64 * 0.1 + 0.05;
                let inside = iv.iter().any(|i| i.contains(t));
                assert_eq!(inside, heads_available_at(&blind, t) < k, "k {k} t {t}");
            }
        }
        assert_eq!(
            fewer_than_available(&blind, 3),
            vec![Interval::new(0.0, 62.0)]
        );
        assert_eq!(
            fewer_than_available(&blind, 1),
            vec![Interval::new(8.0, 9.0)]
        );
    }

    /// The step function agrees with counting at every instant.
    #[test]
    fn heads_available_steps_match_counting() {
        let a = [Interval::new(0.0, 10.0), Interval::new(30.0, 50.0)];
        let b = [Interval::new(10.0, 35.0)];
        let blind: [&[Interval]; 2] = [&a, &b];
        let steps = heads_available_steps(&blind);
        assert_eq!(steps, vec![(0.0, 1), (30.0, 0), (35.0, 1), (50.0, 2)]);
        for j in 0..600 {
            let t = j as f64 * 0.1 + 0.05;
            let k = steps.partition_point(|s| s.0 <= t) - 1;
            assert_eq!(steps[k].1, heads_available_at(&blind, t), "t {t}");
        }
    }

    /// The refined minimum of a sampled, tilted cosine is its exact
    /// minimum (the first trough: the tilt raises the later ones).
    #[test]
    fn refined_minimum_of_a_cosine() {
        let f = |t: f64| (t * 0.01 + 0.3).cos() + 1e-4 * t;
        let t = sample_times(0.0, 2000.0, 50.0);
        let v: Vec<f64> = t.iter().map(|&x| f(x)).collect();
        let (tm, m) = refined_minimum(&t, &v, 50.0, f).unwrap();
        let exact = (std::f64::consts::PI - 0.01f64.asin() - 0.3) / 0.01;
        assert!((tm - exact).abs() < 0.05, "{tm} vs {exact}");
        assert!((m - f(exact)).abs() < 1e-9);
        // Inside an interval holding the trough.
        let (ti, _) = interval_minimum(&[Interval::new(200.0, 400.0)], f).unwrap();
        assert!((ti - exact).abs() < 0.05);
        assert_eq!(interval_minimum(&[], f), None);
    }
}
