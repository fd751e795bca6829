//! The whole-set placement objective: the worst k-of-n keep-out margin of a
//! set of boresights over every attitude case and season.
//!
//! Construction (see `docs/placement.md`):
//!
//! - Every (attitude, season) scene is sampled once over one orbit, through
//!   [`Scene::snapshot`], and stored in the body frame: the Sun direction,
//!   the nadir direction with the Earth's angular radius (plus atmosphere)
//!   and the inertial pole (for the Moon band). A candidate set is then
//!   evaluated with dot products only, with no allocation.
//! - A head's margin at a sample is the smallest of its own Sun margin
//!   (`angle − sun keep-out`) and Earth-limb margin (`angle to the limb −
//!   limb keep-out`), the definitions of [`super::super::Angles::margin`].
//! - **The Moon band.** Without dates the Moon may be anywhere within
//!   `|declination| ≤ δ_max` (the [`MoonBand`]). For one head alone the
//!   worst Moon margin is `max(0, |dec(boresight)| − δ_max) − r − moon
//!   keep-out`, `r` the Moon's angular radius. For a set, the Moon is one
//!   body: if head `j` is the head nearest to it, every other head `i` is at
//!   least half their separation `s_ij` from it. So the set margin with the
//!   Moon is bounded below by the smallest over `j` of the k-th largest of
//!   `min(a_j, ℓ_j)` and `min(a_i, max(ℓ_i, s_ij/2 − r − moon keep-out_i))`
//!   (`a` the Sun/limb margin, `ℓ` the band margin). The bound is exact for
//!   k = n, and whenever the Moon can reach only one head at a time.
//! - The set's margin at a sample is the k-th largest head margin; the
//!   objective is its minimum over every sample of every scene.
//! - Hard constraints (pairwise separation, obstruction cones) are
//!   penalised lexicographically: [`SetScore`] orders by the total
//!   constraint violation first, so an infeasible set ranks below every
//!   feasible one.

use nalgebra::{Unit, Vector3};
use rayon::prelude::*;

use super::super::{earth_angular_radius_rad, LvlhScene, Scene, StudySetup, TrackerGeometry};
use crate::attitude::LvlhHold;

const PI_2: f64 = std::f64::consts::FRAC_PI_2;

/// At most this many heads in one set (the scenario allows as many trackers).
pub const MAX_HEADS: usize = 16;

/// Where the Moon may be when the study has no dates: anywhere with
/// `|declination| ≤ declination_max_rad` (ECI, the seasonal frame's equator).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoonBand {
    /// Half-width of the band in declination, rad (parallax included).
    pub declination_max_rad: f64,
    /// The Moon's angular radius, rad.
    pub angular_radius_rad: f64,
}

/// A body-fixed cone every boresight must stay outside.
#[derive(Debug, Clone, PartialEq)]
pub struct Cone {
    /// Name.
    pub name: String,
    /// Cone axis, body frame.
    pub axis_body: Unit<Vector3<f64>>,
    /// Half-angle, rad.
    pub half_angle_rad: f64,
}

/// What a set must satisfy and how it is scored.
#[derive(Debug, Clone, PartialEq)]
pub struct SetProblem {
    /// The heads with their own keep-outs (their boresights are not used).
    pub heads: Vec<TrackerGeometry>,
    /// How many heads must be available (1 ≤ k ≤ n).
    pub k: usize,
    /// Minimum angle between any two heads, rad.
    pub separation_min_rad: Option<f64>,
    /// Obstruction cones.
    pub cones: Vec<Cone>,
    /// The Moon band, applied to heads with a Moon keep-out; `None`: no Moon.
    pub moon: Option<MoonBand>,
}

/// One stored sample, body frame.
#[derive(Debug, Clone, Copy)]
struct Sample {
    sun_body: Vector3<f64>,
    nadir_body: Vector3<f64>,
    pole_body: Vector3<f64>,
    earth_radius_rad: f64,
}

/// The scene names and sample times of the objective.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneInfo {
    /// Attitude case name.
    pub attitude: String,
    /// Season name.
    pub season: String,
}

/// A set's score: higher is better, ordered by [`SetScore::better_than`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetScore {
    /// Total constraint violation (separation and obstruction), rad; 0 when feasible.
    pub violation_rad: f64,
    /// Worst k-of-n margin over every sample, Moon band included, rad.
    pub margin_rad: f64,
    /// The same without the Moon, rad (the tie-break: with k = n the Moon
    /// band makes the first margin the same for every set).
    pub margin_without_moon_rad: f64,
}

impl SetScore {
    /// The lexicographic order: less violation, then the larger margin, then
    /// the larger margin without the Moon.
    pub fn better_than(&self, other: &SetScore) -> bool {
        self.cmp_key(other) == std::cmp::Ordering::Greater
    }

    /// Total order (greater is better).
    pub fn cmp_key(&self, other: &SetScore) -> std::cmp::Ordering {
        other
            .violation_rad
            .total_cmp(&self.violation_rad)
            .then(self.margin_rad.total_cmp(&other.margin_rad))
            .then(
                self.margin_without_moon_rad
                    .total_cmp(&other.margin_without_moon_rad),
            )
    }

    /// True when every hard constraint holds.
    pub fn feasible(&self) -> bool {
        self.violation_rad <= 0.0
    }
}

/// The precomputed objective of a [`SetProblem`] over a [`StudySetup`]'s
/// attitude cases and seasons.
#[derive(Debug, Clone)]
pub struct SetObjective {
    problem: SetProblem,
    scenes: Vec<SceneInfo>,
    /// Sample times of every scene, s (the same for all).
    times_s: Vec<f64>,
    /// `scenes.len() × times_s.len()` samples, scene-major.
    samples: Vec<Sample>,
    /// `sin` of the Moon band's half-width (0 without a band).
    sin_band: f64,
    /// Per scene, a bound on how fast any margin changes, rad/s (the
    /// largest sampled rate of the Sun, nadir and pole directions and of
    /// the Earth's radius, with 25 % to spare).
    rate_bound_rad_per_s: Vec<f64>,
    /// Sampling step, s.
    step_s: f64,
    /// The deepest Moon-band margin of any head, `−r − moon keep-out`, rad
    /// (`+∞` without a band).
    moon_floor_rad: f64,
}

/// Samples per block of the block-skipping minimum.
const BLOCK: usize = 5;

fn clamped_acos(x: f64) -> f64 {
    x.clamp(-1.0, 1.0).acos()
}

/// The k-th largest of `v` (1-based), reordering `v` (insertion sort,
/// descending: the sets are small).
fn kth_largest(v: &mut [f64], k: usize) -> f64 {
    if k == 1 {
        return v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    }
    if k == v.len() {
        return v.iter().copied().fold(f64::INFINITY, f64::min);
    }
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && v[j - 1] < x {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
    v[k - 1]
}

/// Angle between two unit vectors, rad.
pub fn separation_rad(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.cross(b).norm().atan2(a.dot(b))
}

/// The per-head margins at one sample.
#[derive(Debug, Clone, Copy)]
struct HeadMargins {
    sun: f64,
    limb: f64,
    /// The Moon band's margin for this head alone (`+∞` without a Moon rule).
    moon: f64,
}

impl SetObjective {
    /// Samples every (attitude, season) scene of `setup` over one orbit
    /// every `step_s` (the last sample at one period), for `problem`.
    /// `setup.trackers` and its scan settings other than the atmosphere are
    /// not used.
    pub fn new(setup: &StudySetup, problem: SetProblem, step_s: f64) -> Self {
        assert!(
            !problem.heads.is_empty() && problem.heads.len() <= MAX_HEADS,
            "1 to {MAX_HEADS} heads"
        );
        assert!(
            (1..=problem.heads.len()).contains(&problem.k),
            "1 <= k <= n"
        );
        let period = setup.orbit.period_s();
        let n = (period / step_s).ceil() as usize + 1;
        let times_s: Vec<f64> = (0..n).map(|k| (k as f64 * step_s).min(period)).collect();
        let atm = setup.settings.atmosphere_height_km;
        let pairs: Vec<(usize, usize)> = (0..setup.attitudes.len())
            .flat_map(|a| (0..setup.seasons.len()).map(move |s| (a, s)))
            .collect();
        let per_scene: Vec<Vec<Sample>> = pairs
            .par_iter()
            .map(|&(a, s)| {
                let scene = LvlhScene::seasonal(
                    LvlhHold::new(setup.orbit, setup.attitudes[a].1),
                    &setup.seasons[s].1,
                );
                times_s
                    .iter()
                    .map(|&t| {
                        let snap = scene.snapshot(t);
                        let body_from_eci = snap.dcm_eci_from_body.inverse();
                        let r = snap.r_eci_km.norm();
                        Sample {
                            sun_body: body_from_eci * snap.sun_eci.into_inner(),
                            nadir_body: body_from_eci * (-snap.r_eci_km / r),
                            pole_body: body_from_eci * Vector3::z(),
                            earth_radius_rad: earth_angular_radius_rad(r, atm),
                        }
                    })
                    .collect()
            })
            .collect();
        let scenes = pairs
            .iter()
            .map(|&(a, s)| SceneInfo {
                attitude: setup.attitudes[a].0.clone(),
                season: setup.seasons[s].0.clone(),
            })
            .collect();
        let rate_bound_rad_per_s = per_scene
            .iter()
            .map(|v| {
                let r = v
                    .windows(2)
                    .map(|w| {
                        let (a, b) = (&w[0], &w[1]);
                        separation_rad(&a.sun_body, &b.sun_body)
                            .max(separation_rad(&a.nadir_body, &b.nadir_body))
                            .max(separation_rad(&a.pole_body, &b.pole_body))
                            + (a.earth_radius_rad - b.earth_radius_rad).abs()
                    })
                    .fold(0.0, f64::max);
                1.25 * r / step_s
            })
            .collect();
        let moon_floor_rad = match problem.moon {
            Some(band) => problem
                .heads
                .iter()
                .filter_map(|h| h.moon_keepout_rad)
                .map(|ko| -band.angular_radius_rad - ko)
                .fold(f64::INFINITY, f64::min),
            None => f64::INFINITY,
        };
        Self {
            sin_band: problem
                .moon
                .map_or(0.0, |m| m.declination_max_rad.min(PI_2).sin()),
            problem,
            scenes,
            times_s,
            samples: per_scene.into_iter().flatten().collect(),
            rate_bound_rad_per_s,
            step_s,
            moon_floor_rad,
        }
    }

    /// The problem.
    pub fn problem(&self) -> &SetProblem {
        &self.problem
    }

    /// The scenes, scene-major order of the samples.
    pub fn scenes(&self) -> &[SceneInfo] {
        &self.scenes
    }

    /// The sample times of every scene, s.
    pub fn times_s(&self) -> &[f64] {
        &self.times_s
    }

    /// Number of samples per evaluation.
    pub fn sample_count(&self) -> usize {
        self.samples.len()
    }

    /// A copy with another k (1 ≤ k ≤ n).
    pub fn with_k(&self, k: usize) -> Self {
        assert!((1..=self.problem.heads.len()).contains(&k), "1 <= k <= n");
        let mut o = self.clone();
        o.problem.k = k;
        o
    }

    /// A copy that keeps every `factor`-th sample time of each scene, and
    /// the last (`factor` ≥ 1): a cheaper objective for a global search.
    /// Its minima are taken over fewer samples, so its margins are never
    /// below this objective's. The rate bounds are kept, and the block
    /// skipping stays exact over the kept samples (the last gap may be
    /// shorter than `factor` steps, which only makes the bound looser).
    pub fn subsampled(&self, factor: usize) -> Self {
        assert!(factor >= 1, "factor >= 1");
        let nt = self.times_s.len();
        let mut keep: Vec<usize> = (0..nt).step_by(factor).collect();
        if keep.last() != Some(&(nt - 1)) {
            keep.push(nt - 1);
        }
        let samples = (0..self.scenes.len())
            .flat_map(|sc| keep.iter().map(move |&i| sc * nt + i))
            .map(|i| self.samples[i])
            .collect();
        Self {
            problem: self.problem.clone(),
            scenes: self.scenes.clone(),
            times_s: keep.iter().map(|&i| self.times_s[i]).collect(),
            samples,
            sin_band: self.sin_band,
            rate_bound_rad_per_s: self.rate_bound_rad_per_s.clone(),
            step_s: self.step_s * factor as f64,
            moon_floor_rad: self.moon_floor_rad,
        }
    }

    fn head_margins(&self, i: usize, b: &Vector3<f64>, s: &Sample) -> HeadMargins {
        let h = &self.problem.heads[i];
        let moon = match (self.problem.moon, h.moon_keepout_rad) {
            (Some(band), Some(ko)) => {
                let z = b.dot(&s.pole_body).abs();
                // Inside the band (the common case) needs no asin.
                let outside = if z <= self.sin_band {
                    0.0
                } else {
                    (z.min(1.0).asin() - band.declination_max_rad).max(0.0)
                };
                outside - band.angular_radius_rad - ko
            }
            _ => f64::INFINITY,
        };
        HeadMargins {
            sun: clamped_acos(b.dot(&s.sun_body)) - h.sun_keepout_rad,
            limb: clamped_acos(b.dot(&s.nadir_body))
                - s.earth_radius_rad
                - h.earth_limb_keepout_rad,
            moon,
        }
    }

    /// Total constraint violation of a set, rad (0 when feasible).
    pub fn violation_rad(&self, b: &[Vector3<f64>]) -> f64 {
        let p = &self.problem;
        let mut v = 0.0;
        for (i, bi) in b.iter().enumerate() {
            for c in &p.cones {
                v += (c.half_angle_rad - separation_rad(bi, &c.axis_body)).max(0.0);
            }
            if let Some(smin) = p.separation_min_rad {
                for bj in &b[i + 1..] {
                    v += (smin - separation_rad(bi, bj)).max(0.0);
                }
            }
        }
        v
    }

    /// The pair bound of the single-Moon construction: the Moon margin head
    /// `i` keeps when the Moon is nearest head `j`, `s_ij/2 − r − ko_i`.
    fn pair_bounds(&self, b: &[Vector3<f64>]) -> [[f64; MAX_HEADS]; MAX_HEADS] {
        let mut q = [[f64::INFINITY; MAX_HEADS]; MAX_HEADS];
        if let Some(band) = self.problem.moon {
            for i in 0..b.len() {
                if let Some(ko) = self.problem.heads[i].moon_keepout_rad {
                    for j in 0..b.len() {
                        if i != j {
                            q[j][i] =
                                0.5 * separation_rad(&b[i], &b[j]) - band.angular_radius_rad - ko;
                        }
                    }
                }
            }
        }
        q
    }

    /// The set margin at one sample: (with the Moon, without).
    fn sample_margin(
        &self,
        b: &[Vector3<f64>],
        s: &Sample,
        q: &[[f64; MAX_HEADS]; MAX_HEADS],
    ) -> (f64, f64) {
        let n = b.len();
        let k = self.problem.k;
        let mut a = [0.0; MAX_HEADS];
        let mut moon = [f64::INFINITY; MAX_HEADS];
        for i in 0..n {
            let m = self.head_margins(i, &b[i], s);
            a[i] = m.sun.min(m.limb);
            moon[i] = m.moon;
        }
        let mut buf = a;
        let without = kth_largest(&mut buf[..n], k);
        if self.problem.moon.is_none() {
            return (without, without);
        }
        let mut with = f64::INFINITY;
        for (j, qj) in q.iter().enumerate().take(n) {
            for i in 0..n {
                buf[i] = if i == j {
                    a[i].min(moon[i])
                } else {
                    a[i].min(moon[i].max(qj[i]))
                };
            }
            with = with.min(kth_largest(&mut buf[..n], k));
        }
        (with, without)
    }

    /// The score of a set of boresights (unit vectors, one per head, body
    /// frame). Dot products only; no allocation.
    ///
    /// The minimum over the samples is exact but skips work: each scene's
    /// samples are taken in blocks of five; one sample per block is
    /// evaluated first, and a block is evaluated whole only when that
    /// sample, less the scene's rate bound times its distance to the
    /// block's ends, could be below the minimum so far. (Every margin is
    /// Lipschitz in time with that bound, and so is the k-th largest of
    /// them; with the Moon, a sample's value is also never below the
    /// smaller of its value without the Moon and the deepest band margin.)
    pub fn score(&self, b: &[Vector3<f64>]) -> SetScore {
        self.score_unless_worse(b, None)
    }

    /// [`SetObjective::score`], stopping early once the set is certainly
    /// worse than `cutoff`: the score returned then compares worse than
    /// `cutoff` (its margins are the minima so far, upper bounds of the
    /// true ones), and is exact otherwise.
    pub fn score_unless_worse(&self, b: &[Vector3<f64>], cutoff: Option<&SetScore>) -> SetScore {
        assert_eq!(b.len(), self.problem.heads.len(), "one boresight per head");
        let violation_rad = self.violation_rad(b);
        // Worse for certain: more violation, or (as much) a smaller margin.
        let cut = cutoff.filter(|c| violation_rad <= c.violation_rad);
        if let Some(c) = cutoff {
            if violation_rad > c.violation_rad {
                return SetScore {
                    violation_rad,
                    margin_rad: f64::NEG_INFINITY,
                    margin_without_moon_rad: f64::NEG_INFINITY,
                };
            }
        }
        let cut = cut.filter(|c| violation_rad == c.violation_rad);
        let worse = |with: f64, without: f64| {
            cut.is_some_and(|c| {
                with < c.margin_rad || (with <= c.margin_rad && without < c.margin_without_moon_rad)
            })
        };
        let q = self.pair_bounds(b);
        let nt = self.times_s.len();
        let (mut with, mut without) = (f64::INFINITY, f64::INFINITY);
        let done = |with: f64, without: f64| SetScore {
            violation_rad,
            margin_rad: with,
            margin_without_moon_rad: without,
        };
        // Pass 1: one sample per block.
        for sc in 0..self.scenes.len() {
            let base = sc * nt;
            let mut start = 0;
            while start < nt {
                let end = (start + BLOCK).min(nt);
                let rep = start + (end - start) / 2;
                let (w, wo) = self.sample_margin(b, &self.samples[base + rep], &q);
                with = with.min(w);
                without = without.min(wo);
                start = end;
            }
            if worse(with, without) {
                return done(with, without);
            }
        }
        // Pass 2: the blocks that may hold a smaller value.
        for sc in 0..self.scenes.len() {
            let base = sc * nt;
            let rate = self.rate_bound_rad_per_s[sc];
            let mut start = 0;
            while start < nt {
                let end = (start + BLOCK).min(nt);
                let rep = start + (end - start) / 2;
                let reach = rate * self.step_s * (rep - start).max(end - 1 - rep) as f64;
                let (w, wo) = self.sample_margin(b, &self.samples[base + rep], &q);
                // With the Moon a sample is never below the smaller of its
                // value without the Moon and the deepest Moon-band margin.
                let lower_with = (w - reach).max((wo - reach).min(self.moon_floor_rad));
                if lower_with < with || wo - reach < without {
                    for i in start..end {
                        if i != rep {
                            let (w, wo) = self.sample_margin(b, &self.samples[base + i], &q);
                            with = with.min(w);
                            without = without.min(wo);
                        }
                    }
                }
                start = end;
            }
            if worse(with, without) {
                return done(with, without);
            }
        }
        done(with, without)
    }

    /// The score with every sample evaluated (no block skipping): the
    /// reference for [`SetObjective::score`].
    pub fn score_every_sample(&self, b: &[Vector3<f64>]) -> SetScore {
        let q = self.pair_bounds(b);
        let (mut with, mut without) = (f64::INFINITY, f64::INFINITY);
        for s in &self.samples {
            let (w, wo) = self.sample_margin(b, s, &q);
            with = with.min(w);
            without = without.min(wo);
        }
        SetScore {
            violation_rad: self.violation_rad(b),
            margin_rad: with,
            margin_without_moon_rad: without,
        }
    }

    /// One head's worst Sun/Earth-limb margin over every sample, with its
    /// own keep-outs (no Moon), rad.
    pub fn head_margin_without_moon(&self, head: usize, b: &Vector3<f64>) -> f64 {
        self.samples
            .iter()
            .map(|s| {
                let m = self.head_margins(head, b, s);
                m.sun.min(m.limb)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// One head's obstruction violation, rad.
    pub fn head_violation_rad(&self, b: &Vector3<f64>) -> f64 {
        self.problem
            .cones
            .iter()
            .map(|c| (c.half_angle_rad - separation_rad(b, &c.axis_body)).max(0.0))
            .sum()
    }

    /// Where and how much: every head's worst margin per body, the set's
    /// worst margins, the separations and the obstruction clearances.
    pub fn describe(&self, b: &[Vector3<f64>]) -> SetDetails {
        let n = b.len();
        let nt = self.times_s.len();
        let at = |idx: usize, value_rad: f64| WorstAt {
            value_rad,
            attitude: self.scenes[idx / nt].attitude.clone(),
            season: self.scenes[idx / nt].season.clone(),
            t_s: self.times_s[idx % nt],
        };
        let q = self.pair_bounds(b);
        let mut worst_set = (f64::INFINITY, 0usize);
        let mut worst_set_wo = (f64::INFINITY, 0usize);
        let mut worst = vec![[(f64::INFINITY, 0usize); 3]; n];
        for (idx, s) in self.samples.iter().enumerate() {
            let (w, wo) = self.sample_margin(b, s, &q);
            if w < worst_set.0 {
                worst_set = (w, idx);
            }
            if wo < worst_set_wo.0 {
                worst_set_wo = (wo, idx);
            }
            for (i, bi) in b.iter().enumerate() {
                let m = self.head_margins(i, bi, s);
                for (slot, v) in worst[i].iter_mut().zip([m.sun, m.limb, m.moon]) {
                    if v < slot.0 {
                        *slot = (v, idx);
                    }
                }
            }
        }
        let heads = (0..n)
            .map(|i| {
                let h = &self.problem.heads[i];
                let [sun, limb, moon] = worst[i];
                HeadDetails {
                    name: h.name.clone(),
                    boresight_body: Unit::new_normalize(b[i]),
                    sun: at(sun.1, sun.0),
                    earth_limb: at(limb.1, limb.0),
                    moon: moon.0.is_finite().then(|| at(moon.1, moon.0)),
                    obstruction_clearances_rad: self
                        .problem
                        .cones
                        .iter()
                        .map(|c| separation_rad(&b[i], &c.axis_body) - c.half_angle_rad)
                        .collect(),
                }
            })
            .collect();
        let mut separations = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                separations.push((i, j, separation_rad(&b[i], &b[j])));
            }
        }
        SetDetails {
            k: self.problem.k,
            score: self.score(b),
            set_worst: at(worst_set.1, worst_set.0),
            set_worst_without_moon: at(worst_set_wo.1, worst_set_wo.0),
            heads,
            separations_rad: separations,
        }
    }

    /// The worst Sun/Earth-limb margin of one head with the keep-outs of
    /// head `head` (no Moon: over an orbit every LVLH-held boresight
    /// crosses the Moon band, so its single-head Moon margin is the same
    /// everywhere), over every scene, on an equirectangular grid of
    /// `n_az × n_el` cell centres (azimuth −180..180°, elevation −90..90°).
    pub fn sky_map(&self, head: usize, n_az: usize, n_el: usize) -> SkyMap {
        use std::f64::consts::PI;
        let az: Vec<f64> = (0..n_az)
            .map(|i| -PI + (i as f64 + 0.5) * 2.0 * PI / n_az as f64)
            .collect();
        let el: Vec<f64> = (0..n_el)
            .map(|j| -PI / 2.0 + (j as f64 + 0.5) * PI / n_el as f64)
            .collect();
        let values: Vec<f64> = el
            .par_iter()
            .flat_map_iter(|&e| {
                az.iter()
                    .map(move |&a| self.head_margin_without_moon(head, &az_el_to_body(a, e)))
                    .collect::<Vec<_>>()
            })
            .collect();
        SkyMap {
            head: self.problem.heads[head].name.clone(),
            azimuth_rad: az,
            elevation_rad: el,
            margin_rad: values,
        }
    }
}

/// A body-frame unit vector from azimuth (in x-y from +x toward +y) and
/// elevation (toward +z), rad.
pub fn az_el_to_body(azimuth_rad: f64, elevation_rad: f64) -> Vector3<f64> {
    let (se, ce) = elevation_rad.sin_cos();
    let (sa, ca) = azimuth_rad.sin_cos();
    Vector3::new(ce * ca, ce * sa, se)
}

/// Azimuth and elevation of a body-frame direction, rad.
pub fn body_to_az_el(b: &Vector3<f64>) -> (f64, f64) {
    let u = b.normalize();
    (u.y.atan2(u.x), u.z.clamp(-1.0, 1.0).asin())
}

/// A worst value and where it occurs.
#[derive(Debug, Clone, PartialEq)]
pub struct WorstAt {
    /// The value, rad.
    pub value_rad: f64,
    /// Attitude case.
    pub attitude: String,
    /// Season.
    pub season: String,
    /// Time from the ascending node, s.
    pub t_s: f64,
}

/// One head of a described set.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadDetails {
    /// Head name.
    pub name: String,
    /// Boresight, body frame.
    pub boresight_body: Unit<Vector3<f64>>,
    /// Worst Sun margin.
    pub sun: WorstAt,
    /// Worst Earth-limb margin.
    pub earth_limb: WorstAt,
    /// Worst Moon-band margin for this head alone (`None`: no Moon rule or no band).
    pub moon: Option<WorstAt>,
    /// Angle outside each obstruction cone, rad (negative: inside), in the
    /// order of [`SetProblem::cones`].
    pub obstruction_clearances_rad: Vec<f64>,
}

/// A set of boresights described.
#[derive(Debug, Clone, PartialEq)]
pub struct SetDetails {
    /// Heads that must be available.
    pub k: usize,
    /// The score.
    pub score: SetScore,
    /// The worst k-of-n margin (Moon band included) and where.
    pub set_worst: WorstAt,
    /// The worst k-of-n margin without the Moon and where.
    pub set_worst_without_moon: WorstAt,
    /// Per head.
    pub heads: Vec<HeadDetails>,
    /// Pairwise separations (i, j, rad), i < j.
    pub separations_rad: Vec<(usize, usize, f64)>,
}

/// A sky map: one head's worst margin over the body-frame sphere.
#[derive(Debug, Clone, PartialEq)]
pub struct SkyMap {
    /// The head whose keep-outs are used.
    pub head: String,
    /// Cell-centre azimuths, rad, ascending.
    pub azimuth_rad: Vec<f64>,
    /// Cell-centre elevations, rad, ascending.
    pub elevation_rad: Vec<f64>,
    /// Worst margin per cell, rad, elevation-major (`[j * n_az + i]`).
    pub margin_rad: Vec<f64>,
}
