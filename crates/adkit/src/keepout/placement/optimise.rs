//! The whole-set optimiser: a coarse global search on a Fibonacci sphere,
//! then Nelder-Mead refinement of all heads together in tangent-plane
//! coordinates, restarted about the best point with a smaller simplex.
//! Deterministic: no random numbers, and parallel work is reduced in a
//! fixed order.
//!
//! 1. **Coarse.** A quasi-uniform Fibonacci sphere of about `4π / spacing²`
//!    points. Every point is scored for every head alone (obstruction
//!    violation, then its Sun/Earth-limb margin over every
//!    `global_sample_factor`-th sample time; heads with the same keep-outs
//!    share the ranking). Each head keeps its best `m` points, at least
//!    `3 × spacing` (and at least 10°) apart, so that the lists cover
//!    distinct regions, with `m^n ≤ max_combinations`; every combination is scored with
//!    the whole-set objective on every sample.
//! 2. **Refine.** The best few combinations start Nelder-Mead on the 2n
//!    tangent-plane coordinates (head `i` at `exp(x_i e1_i + y_i e2_i)` about
//!    its start) over every `global_sample_factor`-th sample time, initial
//!    simplex one coarse spacing, stopped when the simplex is smaller than
//!    `tolerance_rad`; then restarted about the best point with half the
//!    simplex until a restart gains nothing (at most four runs).
//! 3. **Polish.** One more Nelder-Mead run on every sample, from the
//!    better of the start and the refined point, with the small simplex
//!    `polish_size_rad`. Every score reported is over every sample.
//!
//!    Nelder-Mead only compares scores, so the lexicographic
//!    [`SetScore`] order (constraints first) is used as it is.
//!
//! [`grid_set`] is today's grid search ([`super::search`]) turned into a set
//! for comparison: its ranked single boresights combined the same way.

use nalgebra::{Unit, Vector3};
use rayon::prelude::*;

use super::objective::{separation_rad, SetObjective, SetScore, MAX_HEADS};
use super::{search, PlacementCandidate};
use crate::keepout::{StudySetup, TrackerGeometry};

/// Optimiser settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimiseSettings {
    /// Spacing of the coarse Fibonacci sphere, rad.
    pub coarse_spacing_rad: f64,
    /// Number of the best coarse combinations refined.
    pub starts: usize,
    /// Refinement stops when the simplex is smaller than this, rad.
    pub tolerance_rad: f64,
    /// At most this many objective evaluations per start.
    pub max_evaluations_per_start: usize,
    /// The restarted Nelder-Mead runs use every this-many-th sample time
    /// (1: every sample); the polish run uses them all.
    pub global_sample_factor: usize,
    /// Initial simplex of the polish run on every sample, rad.
    pub polish_size_rad: f64,
    /// At most this many coarse combinations (`m^n`, `m` points per head).
    pub max_combinations: usize,
}

impl OptimiseSettings {
    /// Default settings at a coarse spacing.
    pub fn with_spacing(coarse_spacing_rad: f64) -> Self {
        Self {
            coarse_spacing_rad,
            starts: 1,
            tolerance_rad: 5e-4,
            max_evaluations_per_start: 2000,
            global_sample_factor: 3,
            polish_size_rad: coarse_spacing_rad / 8.0,
            max_combinations: MAX_COMBINATIONS / 2,
        }
    }
}

/// How a candidate set was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// A combination of the coarse search (or of the grid).
    Coarse,
    /// After local refinement.
    Refined,
}

impl Stage {
    /// Lower-case name for files: `coarse`, `refined`.
    pub fn as_str(self) -> &'static str {
        match self {
            Stage::Coarse => "coarse",
            Stage::Refined => "refined",
        }
    }
}

/// One candidate set.
#[derive(Debug, Clone, PartialEq)]
pub struct SetCandidate {
    /// Boresights, one per head, body frame.
    pub boresights_body: Vec<Unit<Vector3<f64>>>,
    /// Its score.
    pub score: SetScore,
    /// How it was found.
    pub stage: Stage,
}

/// The optimiser's result.
#[derive(Debug, Clone, PartialEq)]
pub struct SetSearch {
    /// Candidates, best first: the refined sets, then the coarse ones.
    pub candidates: Vec<SetCandidate>,
    /// Objective evaluations of whole sets.
    pub set_evaluations: usize,
    /// Single-head evaluations of the coarse stage.
    pub head_evaluations: usize,
}

impl SetSearch {
    /// The best set.
    pub fn best(&self) -> &SetCandidate {
        &self.candidates[0]
    }
}

/// `n` quasi-uniform unit vectors (the Fibonacci sphere).
pub fn fibonacci_sphere(n: usize) -> Vec<Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2 * i + 1) as f64 / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f64;
            Vector3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

/// Number of Fibonacci points for a spacing: the sphere's area over
/// `spacing²`, at least 12.
pub fn fibonacci_count(spacing_rad: f64) -> usize {
    ((4.0 * std::f64::consts::PI / (spacing_rad * spacing_rad)).round() as usize).clamp(12, 200_000)
}

/// The grid's combinations (the optimiser's default is half).
const MAX_COMBINATIONS: usize = 512;

fn per_head_count(n_heads: usize, n_points: usize, max_combinations: usize) -> usize {
    let mut m = 1usize;
    while (m + 1)
        .checked_pow(n_heads as u32)
        .is_some_and(|c| c <= max_combinations)
    {
        m += 1;
    }
    m.clamp(1, n_points)
}

/// The best `m` of `ranked` (best first), at least `min_sep_rad` apart.
fn diverse(ranked: &[Vector3<f64>], m: usize, min_sep_rad: f64) -> Vec<Vector3<f64>> {
    let mut out: Vec<Vector3<f64>> = Vec::with_capacity(m);
    for p in ranked {
        if out.len() == m {
            break;
        }
        if out.iter().all(|q| separation_rad(p, q) >= min_sep_rad) {
            out.push(*p);
        }
    }
    out
}

/// Every combination of one point per list, scored, best first.
fn combinations(obj: &SetObjective, lists: &[Vec<Vector3<f64>>]) -> Vec<SetCandidate> {
    let n = lists.len();
    let total: usize = lists.iter().map(Vec::len).product();
    let mut all: Vec<SetCandidate> = (0..total)
        .into_par_iter()
        .map(|mut c| {
            let mut b = [Vector3::zeros(); MAX_HEADS];
            for (i, l) in lists.iter().enumerate() {
                b[i] = l[c % l.len()];
                c /= l.len();
            }
            SetCandidate {
                boresights_body: b[..n].iter().map(|v| Unit::new_normalize(*v)).collect(),
                score: obj.score(&b[..n]),
                stage: Stage::Coarse,
            }
        })
        .collect();
    all.sort_by(|a, b| b.score.cmp_key(&a.score));
    all
}

/// Tangent basis at `b`.
fn tangent_basis(b: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if b.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let e1 = b.cross(&helper).normalize();
    let e2 = b.cross(&e1);
    (e1, e2)
}

struct Chart {
    base: Vec<(Vector3<f64>, Vector3<f64>, Vector3<f64>)>,
}

impl Chart {
    fn new(b: &[Vector3<f64>]) -> Self {
        Self {
            base: b
                .iter()
                .map(|v| {
                    let (e1, e2) = tangent_basis(v);
                    (*v, e1, e2)
                })
                .collect(),
        }
    }

    fn point(&self, x: &[f64], out: &mut [Vector3<f64>]) {
        for (i, (b0, e1, e2)) in self.base.iter().enumerate() {
            let u = e1 * x[2 * i] + e2 * x[2 * i + 1];
            let th = u.norm();
            out[i] = if th > 0.0 {
                (b0 * th.cos() + u * (th.sin() / th)).normalize()
            } else {
                *b0
            };
        }
    }
}

const DIM_MAX: usize = 2 * MAX_HEADS;

/// Nelder-Mead in the chart about `start`, simplex size `size_rad`.
/// Returns the best set, its score and the evaluations used.
fn nelder_mead(
    obj: &SetObjective,
    start: &[Vector3<f64>],
    size_rad: f64,
    tol_rad: f64,
    max_evals: usize,
) -> (Vec<Vector3<f64>>, SetScore, usize) {
    let n = start.len();
    let d = 2 * n;
    let chart = Chart::new(start);
    let mut buf = [Vector3::zeros(); MAX_HEADS];
    let mut evals = 0usize;
    // A trial point is scored exactly unless it is certainly worse than
    // `cut`; Nelder-Mead only needs to know that much of it.
    let mut eval_cut = |x: &[f64], evals: &mut usize, cut: Option<&SetScore>| -> SetScore {
        *evals += 1;
        chart.point(x, &mut buf[..n]);
        obj.score_unless_worse(&buf[..n], cut)
    };
    // Simplex vertices (d + 1) of dimension d, on the stack.
    let mut xs = [[0.0f64; DIM_MAX]; DIM_MAX + 1];
    let mut fs = [SetScore {
        violation_rad: 0.0,
        margin_rad: 0.0,
        margin_without_moon_rad: 0.0,
    }; DIM_MAX + 1];
    for (j, x) in xs.iter_mut().enumerate().take(d + 1).skip(1) {
        x[j - 1] = size_rad;
    }
    for j in 0..=d {
        fs[j] = eval_cut(&xs[j][..d], &mut evals, None);
    }
    let mut order = [0usize; DIM_MAX + 1];
    loop {
        for (j, o) in order.iter_mut().enumerate().take(d + 1) {
            *o = j;
        }
        // Best first.
        order[..=d].sort_by(|&a, &b| fs[b].cmp_key(&fs[a]));
        let best = order[0];
        let worst = order[d];
        let second_worst = order[d - 1];
        let size = (0..=d)
            .map(|j| {
                (0..d)
                    .map(|c| (xs[j][c] - xs[best][c]).abs())
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        if size < tol_rad || evals >= max_evals {
            break;
        }
        let mut centroid = [0.0f64; DIM_MAX];
        for &j in &order[..d] {
            for c in 0..d {
                centroid[c] += xs[j][c] / d as f64;
            }
        }
        let along = |t: f64| -> [f64; DIM_MAX] {
            let mut p = [0.0; DIM_MAX];
            for c in 0..d {
                p[c] = centroid[c] + t * (xs[worst][c] - centroid[c]);
            }
            p
        };
        let xr = along(-1.0);
        let fr = eval_cut(&xr[..d], &mut evals, Some(&fs[worst]));
        if fr.better_than(&fs[best]) {
            let xe = along(-2.0);
            let fe = eval_cut(&xe[..d], &mut evals, Some(&fr));
            if fe.better_than(&fr) {
                (xs[worst], fs[worst]) = (xe, fe);
            } else {
                (xs[worst], fs[worst]) = (xr, fr);
            }
        } else if fr.better_than(&fs[second_worst]) {
            (xs[worst], fs[worst]) = (xr, fr);
        } else {
            let outside = fr.better_than(&fs[worst]);
            let xc = along(if outside { -0.5 } else { 0.5 });
            let fc = eval_cut(
                &xc[..d],
                &mut evals,
                Some(if outside { &fr } else { &fs[worst] }),
            );
            let accept = if outside {
                !fr.better_than(&fc)
            } else {
                fc.better_than(&fs[worst])
            };
            if accept {
                (xs[worst], fs[worst]) = (xc, fc);
            } else {
                // Shrink toward the best.
                let xb = xs[best];
                for j in 0..=d {
                    if j != best {
                        for (x, b) in xs[j].iter_mut().zip(&xb).take(d) {
                            *x = b + 0.5 * (*x - b);
                        }
                        fs[j] = eval_cut(&xs[j][..d], &mut evals, None);
                    }
                }
            }
        }
    }
    let best = (0..=d)
        .reduce(|a, b| if fs[b].better_than(&fs[a]) { b } else { a })
        .expect("d >= 2");
    let mut out = vec![Vector3::zeros(); n];
    chart.point(&xs[best][..d], &mut out);
    (out, fs[best], evals)
}

/// Nelder-Mead runs from `start` (at most this many).
const MAX_RESTARTS: usize = 4;

/// Nelder-Mead from `start` on `global` (a subsampled copy of `obj`, or
/// `obj` itself), restarted about the best point with half the simplex
/// until a restart gains nothing or the simplex reaches the tolerance (at
/// most four runs); then one polish run on `obj` itself from the best
/// point, with the simplex `polish_size_rad`. The score returned is `obj`'s,
/// and never worse than the start's.
pub fn refine(
    obj: &SetObjective,
    global: &SetObjective,
    start: &[Vector3<f64>],
    s: &OptimiseSettings,
) -> (SetCandidate, usize) {
    let mut best = start.to_vec();
    let mut best_score = global.score(&best);
    let mut evals = 1;
    let mut size = s.coarse_spacing_rad;
    for _ in 0..MAX_RESTARTS {
        if size < s.tolerance_rad || evals >= s.max_evaluations_per_start {
            break;
        }
        let (b, f, e) = nelder_mead(
            global,
            &best,
            size,
            s.tolerance_rad,
            s.max_evaluations_per_start - evals,
        );
        evals += e;
        let gained = f.better_than(&best_score);
        if gained {
            best = b;
            best_score = f;
        }
        if !gained && size < s.coarse_spacing_rad {
            break;
        }
        size *= 0.5;
    }
    // The polish on every sample, from the better (on every sample) of the
    // start and the global runs' best.
    let start_score = obj.score(start);
    let mut score = obj.score(&best);
    evals += 2;
    if start_score.better_than(&score) {
        best = start.to_vec();
        score = start_score;
    }
    if s.polish_size_rad >= s.tolerance_rad && evals < s.max_evaluations_per_start {
        let (b, f, e) = nelder_mead(
            obj,
            &best,
            s.polish_size_rad,
            s.tolerance_rad,
            s.max_evaluations_per_start - evals,
        );
        evals += e;
        if f.better_than(&score) {
            best = b;
            score = f;
        }
    }
    (
        SetCandidate {
            boresights_body: best.iter().map(|v| Unit::new_normalize(*v)).collect(),
            score,
            stage: Stage::Refined,
        },
        evals,
    )
}

/// Per-head ranked lists of points (best first): obstruction violation,
/// then the head's own Sun/Earth-limb margin over `obj`'s samples. Heads
/// with the same Sun and limb keep-outs share one ranking.
fn ranked_lists(obj: &SetObjective, points: &[Vector3<f64>]) -> Vec<Vec<Vector3<f64>>> {
    let heads = &obj.problem().heads;
    let mut lists: Vec<Vec<Vector3<f64>>> = Vec::with_capacity(heads.len());
    for (h, head) in heads.iter().enumerate() {
        let same = heads[..h].iter().position(|o| {
            (o.sun_keepout_rad, o.earth_limb_keepout_rad)
                == (head.sun_keepout_rad, head.earth_limb_keepout_rad)
        });
        if let Some(j) = same {
            let l = lists[j].clone();
            lists.push(l);
            continue;
        }
        let mut scored: Vec<(f64, f64, usize)> = points
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                (
                    obj.head_violation_rad(p),
                    obj.head_margin_without_moon(h, p),
                    i,
                )
            })
            .collect();
        scored.sort_by(|a, b| {
            a.0.total_cmp(&b.0)
                .then(b.1.total_cmp(&a.1))
                .then(a.2.cmp(&b.2))
        });
        lists.push(scored.into_iter().map(|(_, _, i)| points[i]).collect());
    }
    lists
}

/// Combines per-head ranked lists: each head's best `m` diverse points.
fn combine_ranked(
    obj: &SetObjective,
    ranked: &[Vec<Vector3<f64>>],
    spacing_rad: f64,
    max_combinations: usize,
) -> Vec<SetCandidate> {
    let n = ranked.len();
    let m = per_head_count(n, ranked[0].len(), max_combinations);
    let min_sep = (3.0 * spacing_rad).max(10f64.to_radians());
    let lists: Vec<Vec<Vector3<f64>>> = ranked.iter().map(|r| diverse(r, m, min_sep)).collect();
    combinations(obj, &lists)
}

/// The whole-set optimiser (see the module docs). Candidates are returned
/// best first: the refined sets, then the coarse combinations.
pub fn optimise(obj: &SetObjective, s: &OptimiseSettings) -> SetSearch {
    let n = obj.problem().heads.len();
    let points = fibonacci_sphere(fibonacci_count(s.coarse_spacing_rad));
    let global = obj.subsampled(s.global_sample_factor.max(1));
    let ranked = ranked_lists(&global, &points);
    let coarse = combine_ranked(obj, &ranked, s.coarse_spacing_rad, s.max_combinations);
    let mut set_evaluations = coarse.len();
    let refined: Vec<(SetCandidate, usize)> = coarse
        .iter()
        .take(s.starts.max(1))
        .collect::<Vec<_>>()
        .par_iter()
        .map(|c| {
            let start: Vec<Vector3<f64>> =
                c.boresights_body.iter().map(|b| b.into_inner()).collect();
            refine(obj, &global, &start, s)
        })
        .collect();
    let mut candidates: Vec<SetCandidate> = Vec::with_capacity(refined.len() + coarse.len());
    for (c, e) in refined {
        set_evaluations += e;
        candidates.push(c);
    }
    // Stable: equal refined sets keep their start order.
    candidates.sort_by(|a, b| b.score.cmp_key(&a.score));
    candidates.extend(coarse);
    SetSearch {
        candidates,
        set_evaluations,
        head_evaluations: n * points.len(),
    }
}

/// Today's grid search as a set: [`search`] ranks every boresight of the
/// `grid_deg` azimuth/elevation grid with the keep-outs of `template` (by
/// its scan, one orbit at 30 s with refined minima); every head takes the
/// best `m` diverse grid points of that ranking and every combination is
/// scored with the whole-set objective. No refinement.
pub fn grid_set(
    obj: &SetObjective,
    setup: &StudySetup,
    template: &TrackerGeometry,
    grid_deg: f64,
) -> (SetSearch, Vec<PlacementCandidate>) {
    let n = obj.problem().heads.len();
    let all = search(setup, template, grid_deg, usize::MAX);
    // Obstructions first, as the optimiser's ranking does.
    let mut ranked: Vec<(f64, usize)> = all
        .iter()
        .enumerate()
        .map(|(i, c)| (obj.head_violation_rad(&c.boresight_body.into_inner()), i))
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let ranked: Vec<Vector3<f64>> = ranked
        .into_iter()
        .map(|(_, i)| all[i].boresight_body.into_inner())
        .collect();
    let lists = vec![ranked; n];
    let candidates = combine_ranked(obj, &lists, grid_deg.to_radians(), MAX_COMBINATIONS);
    let set_evaluations = candidates.len();
    (
        SetSearch {
            candidates,
            set_evaluations,
            head_evaluations: all.len(),
        },
        all,
    )
}
