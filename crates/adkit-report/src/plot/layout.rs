//! Layout in data space: axis ranges, clipping of lines and bands to the
//! plotting area, and the legend corner that hides no data.

use plotters::prelude::SeriesLabelPosition;

use super::model::{Band, LinePlot, LineStyle, Series};

/// Widens `(lo, hi)` into a usable, finite, non-empty range.
fn fix_range(lo: f64, hi: f64, pad_frac: f64) -> (f64, f64) {
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    let scale = lo.abs().max(hi.abs());
    if hi - lo <= scale * 1e-9 {
        let c = 0.5 * (lo + hi);
        let pad = if c == 0.0 { 1.0 } else { c.abs() * 0.1 };
        return (c - pad, c + pad);
    }
    let pad = (hi - lo) * pad_frac;
    if pad.is_finite() && (lo - pad).is_finite() && (hi + pad).is_finite() {
        (lo - pad, hi + pad)
    } else if (hi - lo).is_finite() {
        (lo, hi)
    } else {
        (lo * 0.5, hi * 0.5)
    }
}

/// Min/max accumulator over finite values.
#[derive(Clone, Copy)]
struct Extent(Option<(f64, f64)>);

impl Extent {
    fn add(&mut self, v: f64) {
        if v.is_finite() {
            self.0 = Some(match self.0 {
                None => (v, v),
                Some((lo, hi)) => (lo.min(v), hi.max(v)),
            });
        }
    }
}

fn usable(r: Option<(f64, f64)>) -> Option<(f64, f64)> {
    r.filter(|(a, b)| a.is_finite() && b.is_finite())
}

/// Computes `(x_range, y_range)` for the plot.
pub(super) fn ranges(plot: &LinePlot) -> ((f64, f64), (f64, f64)) {
    let mut x = Extent(None);
    let mut y = Extent(None);
    for s in &plot.series {
        for (&a, &b) in s.xs.iter().zip(&s.ys) {
            if a.is_finite() && b.is_finite() {
                x.add(a);
                y.add(b);
            }
        }
    }
    for b in &plot.bands {
        for ((&a, &lo), &hi) in b.xs.iter().zip(&b.lo).zip(&b.hi) {
            if a.is_finite() && (lo.is_finite() || hi.is_finite()) {
                x.add(a);
                y.add(lo);
                y.add(hi);
            }
        }
    }
    for sh in &plot.shades {
        if sh.x0.is_finite() && sh.x1.is_finite() {
            x.add(sh.x0);
            x.add(sh.x1);
        }
    }
    for h in &plot.hlines {
        y.add(h.y);
    }
    let xr = match usable(plot.x_range) {
        Some((a, b)) => fix_range(a, b, 0.0),
        None => {
            let (a, b) = x.0.unwrap_or((0.0, 1.0));
            fix_range(a, b, 0.0)
        }
    };
    let yr = match usable(plot.y_range) {
        Some((a, b)) => fix_range(a, b, 0.0),
        None => {
            let (a, b) = y.0.unwrap_or((0.0, 1.0));
            fix_range(a, b, 0.05)
        }
    };
    (xr, yr)
}

/// A list of data-space points.
pub(super) type Path = Vec<(f64, f64)>;

/// Clips segment `p`-`q` to the rectangle (Liang-Barsky).
fn clip_segment(
    p: (f64, f64),
    q: (f64, f64),
    xr: (f64, f64),
    yr: (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (pk, qk) in [
        (-dx, p.0 - xr.0),
        (dx, xr.1 - p.0),
        (-dy, p.1 - yr.0),
        (dy, yr.1 - p.1),
    ] {
        if pk == 0.0 {
            if qk < 0.0 {
                return None;
            }
        } else {
            let r = qk / pk;
            if pk < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
            if t0 > t1 {
                return None;
            }
        }
    }
    let a = if t0 > 0.0 {
        (p.0 + t0 * dx, p.1 + t0 * dy)
    } else {
        p
    };
    let b = if t1 < 1.0 {
        (p.0 + t1 * dx, p.1 + t1 * dy)
    } else {
        q
    };
    Some((a, b))
}

/// The finite points of a series that fall inside the axis ranges.
pub(super) fn visible_points(se: &Series, xr: (f64, f64), yr: (f64, f64)) -> Vec<(f64, f64)> {
    se.xs
        .iter()
        .zip(&se.ys)
        .map(|(&x, &y)| (x, y))
        .filter(|&p| p.0.is_finite() && p.1.is_finite() && inside(p, xr, yr))
        .collect()
}

pub(super) fn inside(p: (f64, f64), xr: (f64, f64), yr: (f64, f64)) -> bool {
    p.0 >= xr.0 && p.0 <= xr.1 && p.1 >= yr.0 && p.1 <= yr.1
}

/// Splits a series into visible polylines (broken at non-finite points and
/// clipped to the ranges) plus isolated visible points that have no finite
/// neighbour.
pub(super) fn polylines(s: &Series, xr: (f64, f64), yr: (f64, f64)) -> (Vec<Path>, Path) {
    let pts: Vec<Option<(f64, f64)>> =
        s.xs.iter()
            .zip(&s.ys)
            .map(|(&x, &y)| (x.is_finite() && y.is_finite()).then_some((x, y)))
            .collect();
    let mut lines: Vec<Path> = Vec::new();
    let mut singles = Vec::new();
    let mut current: Path = Vec::new();
    for (i, p) in pts.iter().enumerate() {
        let Some(p) = *p else { continue };
        let prev = i.checked_sub(1).and_then(|j| pts[j]);
        let next = pts.get(i + 1).copied().flatten();
        if prev.is_none() && next.is_none() && inside(p, xr, yr) {
            singles.push(p);
        }
        let Some(q) = next else { continue };
        match clip_segment(p, q, xr, yr) {
            Some((a, b)) => {
                if current.last() != Some(&a) {
                    if current.len() > 1 {
                        lines.push(std::mem::take(&mut current));
                    }
                    current.clear();
                    current.push(a);
                }
                current.push(b);
            }
            None => {
                if current.len() > 1 {
                    lines.push(std::mem::take(&mut current));
                }
                current.clear();
            }
        }
    }
    if current.len() > 1 {
        lines.push(current);
    }
    (lines, singles)
}

/// Band polygons (one per run of finite samples), clamped to the ranges.
pub(super) fn band_polygons(b: &Band, xr: (f64, f64), yr: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let clamp = |v: f64, r: (f64, f64)| v.clamp(r.0, r.1);
    let mut out = Vec::new();
    let mut run: Vec<(f64, f64, f64)> = Vec::new();
    let flush = |run: &mut Vec<(f64, f64, f64)>, out: &mut Vec<Vec<(f64, f64)>>| {
        if run.len() > 1 {
            let mut poly: Vec<(f64, f64)> = run.iter().map(|&(x, _, hi)| (x, hi)).collect();
            poly.extend(run.iter().rev().map(|&(x, lo, _)| (x, lo)));
            out.push(poly);
        }
        run.clear();
    };
    for ((&x, &lo), &hi) in b.xs.iter().zip(&b.lo).zip(&b.hi) {
        if x.is_finite() && lo.is_finite() && hi.is_finite() {
            run.push((clamp(x, xr), clamp(lo, yr), clamp(hi, yr)));
        } else {
            flush(&mut run, &mut out);
        }
    }
    flush(&mut run, &mut out);
    out
}

/// Legend labels in the order the entries are added by `render::draw_plot`.
pub(super) fn legend_labels(plot: &LinePlot) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    out.extend(plot.series.iter().map(|s| s.name.clone()));
    out.extend(plot.bands.iter().map(|b| b.name.clone()));
    out.extend(plot.hlines.iter().map(|h| h.label.clone()));
    out.retain(|l| !l.is_empty());
    if plot
        .shades
        .iter()
        .any(|sh| sh.x0.is_finite() && sh.x1.is_finite())
    {
        out.push("outage".to_string());
    }
    out
}

/// Everything the legend could hide, as data-space paths: series lines
/// (points as zero-length segments), band edges and threshold lines.
/// Also returns the band polygons.
fn obstacles(plot: &LinePlot, xr: (f64, f64), yr: (f64, f64)) -> (Vec<Path>, Vec<Path>) {
    let mut paths = Vec::new();
    for se in &plot.series {
        let (lines, singles) = if se.style == LineStyle::Points {
            (Vec::new(), visible_points(se, xr, yr))
        } else {
            polylines(se, xr, yr)
        };
        paths.extend(lines);
        paths.extend(singles.into_iter().map(|p| vec![p, p]));
    }
    let polys: Vec<Path> = plot
        .bands
        .iter()
        .flat_map(|b| band_polygons(b, xr, yr))
        .collect();
    for poly in &polys {
        let n = poly.len() / 2;
        paths.push(poly[..n].to_vec());
        paths.push(poly[n..].to_vec());
    }
    for h in &plot.hlines {
        if h.y.is_finite() && h.y >= yr.0 && h.y <= yr.1 {
            paths.push(vec![(xr.0, h.y), (xr.1, h.y)]);
        }
    }
    (paths, polys)
}

fn point_in_polygon(p: (f64, f64), poly: &[(f64, f64)]) -> bool {
    let mut inside = false;
    let mut j = poly.len().wrapping_sub(1);
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a.1 > p.1) != (b.1 > p.1) && p.0 < (b.0 - a.0) * (p.1 - a.1) / (b.1 - a.1) + a.0 {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Highest y reached by `paths` for x in `[xa, xb]`.
fn max_y_in_span(paths: &[Path], xa: f64, xb: f64) -> Option<f64> {
    let mut top = Extent(None);
    for path in paths {
        for w in path.windows(2) {
            let (p, q) = (w[0], w[1]);
            if p.0.max(q.0) < xa || p.0.min(q.0) > xb {
                continue;
            }
            let at = |x: f64| {
                if q.0 == p.0 {
                    p.1.max(q.1)
                } else {
                    p.1 + (q.1 - p.1) * ((x - p.0) / (q.0 - p.0)).clamp(0.0, 1.0)
                }
            };
            top.add(at(xa.max(p.0.min(q.0))));
            top.add(at(xb.min(p.0.max(q.0))));
        }
    }
    top.0.map(|(_, hi)| hi)
}

/// Chooses the legend corner: the first of upper right, upper left, lower
/// right, lower left that hides no data. If none is free and the y range is
/// automatic, keeps the upper right and returns a raised y maximum that
/// clears the data below the legend; otherwise picks the least covered
/// corner. `dims` is the plotting area and `size` the legend box in pixels.
pub(super) fn place_legend(
    plot: &LinePlot,
    xr: (f64, f64),
    yr: (f64, f64),
    dims: (u32, u32),
    size: (i32, i32),
    gap: i32,
) -> (SeriesLabelPosition, Option<f64>) {
    use SeriesLabelPosition::{LowerLeft, LowerRight, UpperLeft, UpperRight};
    let (w, h) = (f64::from(dims.0.max(1)), f64::from(dims.1.max(1)));
    let (lw, lh) = (f64::from(size.0), f64::from(size.1));
    // Pixel rectangle -> data rectangle.
    let to_x = |px: f64| xr.0 + px / w * (xr.1 - xr.0);
    let to_y = |py: f64| yr.1 - py / h * (yr.1 - yr.0);
    let (left, right) = (5.0, w - lw - 5.0);
    let (upper, lower) = (5.0, h - lh - 5.0);
    let (paths, polys) = obstacles(plot, xr, yr);
    let covered = |x0: f64, y0: f64| -> usize {
        let bx = (to_x(x0), to_x(x0 + lw));
        let by = (to_y(y0 + lh), to_y(y0));
        let mut n = paths
            .iter()
            .flat_map(|p| p.windows(2))
            .filter(|seg| clip_segment(seg[0], seg[1], bx, by).is_some())
            .count();
        let centre = (0.5 * (bx.0 + bx.1), 0.5 * (by.0 + by.1));
        n += polys
            .iter()
            .filter(|poly| point_in_polygon(centre, poly))
            .count();
        n
    };
    let corners = [
        (UpperRight, right, upper),
        (UpperLeft, left, upper),
        (LowerRight, right, lower),
        (LowerLeft, left, lower),
    ];
    let scores: Vec<usize> = corners.iter().map(|&(_, x, y)| covered(x, y)).collect();
    if let Some(i) = scores.iter().position(|&n| n == 0) {
        return (corners[i].0.clone(), None);
    }
    // Raise the top so the data under the legend ends `gap` below it.
    let frac = (upper + lh + f64::from(gap)) / h;
    if plot.y_range.is_none() && frac < 0.5 {
        if let Some(top) = max_y_in_span(&paths, to_x(right), xr.1) {
            let new_top = (top - yr.0 * frac) / (1.0 - frac);
            if new_top.is_finite() && new_top > yr.1 {
                return (UpperRight, Some(new_top));
            }
        }
    }
    let best = (0..corners.len()).min_by_key(|&i| scores[i]).unwrap_or(0);
    (corners[best].0.clone(), None)
}
