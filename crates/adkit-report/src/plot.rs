//! Small generic line-plot renderer (SVG and PNG) built on `plotters`.
//!
//! A [`LinePlot`] holds line [`Series`], shaded envelopes ([`Band`]),
//! horizontal threshold lines ([`HLine`]) and vertical shaded spans
//! ([`Shade`]). [`render_svg`] and [`render_png`] turn it into an SVG
//! document or PNG bytes in memory. Text is rendered with an embedded
//! DejaVu Sans font, so no system fonts are needed.
//!
//! Rendering never panics on odd data: non-finite values are skipped (lines
//! are broken at them), empty series are allowed, and degenerate ranges are
//! padded.

use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::{DashedPathElement, DottedPathElement};
use plotters::prelude::*;
use plotters::style::FontStyle;

/// Font family name used for every piece of text.
const FONT: &str = "sans-serif";

/// DejaVu Sans, embedded so PNG text renders without system fonts.
static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// Colour-blind-safe Okabe-Ito palette; series `i` uses `PALETTE[i % 7]`.
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0x00, 0x72, 0xB2), // blue
    RGBColor(0xD5, 0x5E, 0x00), // vermillion
    RGBColor(0x00, 0x9E, 0x73), // bluish green
    RGBColor(0xCC, 0x79, 0xA7), // reddish purple
    RGBColor(0xE6, 0x9F, 0x00), // orange
    RGBColor(0x56, 0xB4, 0xE9), // sky blue
    RGBColor(0x00, 0x00, 0x00), // black
];

/// Colour of [`HLine`] threshold lines.
const HLINE_COLOR: RGBColor = RGBColor(0xD0, 0x00, 0x00);
/// Colour of [`Shade`] spans.
const SHADE_COLOR: RGBColor = RGBColor(0xB0, 0xB0, 0xB0);
/// Mesh line colours.
const MESH_BOLD: RGBColor = RGBColor(0xD8, 0xD8, 0xD8);
const MESH_LIGHT: RGBColor = RGBColor(0xF0, 0xF0, 0xF0);

/// Error returned by the renderers.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Rendering or encoding failed; the message says why.
    #[error("plot rendering failed: {0}")]
    Render(String),
}

fn err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Render(e.to_string())
}

/// How a [`Series`] is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LineStyle {
    /// Continuous line.
    #[default]
    Solid,
    /// Dashed line.
    Dashed,
    /// Alternating dashes and dots.
    DashDot,
    /// Dotted line.
    Dotted,
    /// Markers only, no connecting line.
    Points,
}

/// One line of data. Its colour is chosen by its position in
/// [`LinePlot::series`] from [`PALETTE`].
///
/// `xs` and `ys` are paired element-wise (extra elements of the longer one
/// are ignored); points with a non-finite coordinate are skipped and break
/// the line.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend label (an empty name gives no legend entry).
    pub name: String,
    /// X values.
    pub xs: Vec<f64>,
    /// Y values.
    pub ys: Vec<f64>,
    /// Stroke style.
    pub style: LineStyle,
}

impl Series {
    /// A solid series.
    pub fn new(name: impl Into<String>, xs: Vec<f64>, ys: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            xs,
            ys,
            style: LineStyle::Solid,
        }
    }

    /// Same series with another stroke style.
    pub fn with_style(mut self, style: LineStyle) -> Self {
        self.style = style;
        self
    }
}

/// A shaded envelope between `lo` and `hi` (e.g. a ±3σ band), drawn with a
/// light fill. Band `k` uses the colour of series `k`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Band {
    /// Legend label (an empty name gives no legend entry).
    pub name: String,
    /// X values.
    pub xs: Vec<f64>,
    /// Lower edge.
    pub lo: Vec<f64>,
    /// Upper edge.
    pub hi: Vec<f64>,
}

impl Band {
    /// A band from its edges.
    pub fn new(name: impl Into<String>, xs: Vec<f64>, lo: Vec<f64>, hi: Vec<f64>) -> Self {
        Self {
            name: name.into(),
            xs,
            lo,
            hi,
        }
    }
}

/// A horizontal threshold line (e.g. a keep-out limit), drawn red dashed
/// with its label in the legend.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HLine {
    /// Y value of the line.
    pub y: f64,
    /// Legend label (an empty label gives no legend entry).
    pub label: String,
}

impl HLine {
    /// A threshold line at `y`.
    pub fn new(y: f64, label: impl Into<String>) -> Self {
        Self {
            y,
            label: label.into(),
        }
    }
}

/// A vertical shaded span from `x0` to `x1` (e.g. an outage), light grey.
/// All shades share one legend entry, "outage".
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Shade {
    /// Start of the span.
    pub x0: f64,
    /// End of the span.
    pub x1: f64,
}

impl Shade {
    /// A span between `x0` and `x1` (either order).
    pub fn new(x0: f64, x1: f64) -> Self {
        Self { x0, x1 }
    }
}

/// A complete line plot description.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LinePlot {
    /// Title drawn above the chart.
    pub title: String,
    /// X axis label, including units.
    pub x_label: String,
    /// Y axis label, including units.
    pub y_label: String,
    /// Lines, drawn in order (later on top).
    pub series: Vec<Series>,
    /// Shaded envelopes, drawn below the lines.
    pub bands: Vec<Band>,
    /// Horizontal threshold lines, drawn above the lines.
    pub hlines: Vec<HLine>,
    /// Vertical shaded spans, drawn below everything else.
    pub shades: Vec<Shade>,
    /// Fixed y range; `None` fits all finite data (padded 5 %).
    pub y_range: Option<(f64, f64)>,
    /// Fixed x range; `None` fits all finite data.
    pub x_range: Option<(f64, f64)>,
}

impl LinePlot {
    /// An empty plot with a title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Self::default()
        }
    }

    /// Adds a series.
    pub fn push_series(&mut self, series: Series) -> &mut Self {
        self.series.push(series);
        self
    }

    /// Adds a band.
    pub fn push_band(&mut self, band: Band) -> &mut Self {
        self.bands.push(band);
        self
    }

    /// Adds a horizontal threshold line.
    pub fn push_hline(&mut self, hline: HLine) -> &mut Self {
        self.hlines.push(hline);
        self
    }

    /// Adds a vertical shaded span.
    pub fn push_shade(&mut self, shade: Shade) -> &mut Self {
        self.shades.push(shade);
        self
    }

    /// Builder form of [`LinePlot::push_series`].
    pub fn with_series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// Builder form of [`LinePlot::push_band`].
    pub fn with_band(mut self, band: Band) -> Self {
        self.bands.push(band);
        self
    }

    /// Builder form of [`LinePlot::push_hline`].
    pub fn with_hline(mut self, hline: HLine) -> Self {
        self.hlines.push(hline);
        self
    }

    /// Builder form of [`LinePlot::push_shade`].
    pub fn with_shade(mut self, shade: Shade) -> Self {
        self.shades.push(shade);
        self
    }

    /// Sets a fixed y range.
    pub fn with_y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Sets a fixed x range.
    pub fn with_x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }
}

/// `plot` with every piece of text through [`crate::escape::svg_text`]
/// (no control characters, which are invalid in SVG); borrowed when no
/// text needs it. Plotters escapes markup characters itself.
fn clean_text(plot: &LinePlot) -> std::borrow::Cow<'_, LinePlot> {
    use crate::escape::svg_text;
    let dirty = |s: &String| s.chars().any(char::is_control);
    let texts = [&plot.title, &plot.x_label, &plot.y_label]
        .into_iter()
        .chain(plot.series.iter().map(|s| &s.name))
        .chain(plot.bands.iter().map(|b| &b.name))
        .chain(plot.hlines.iter().map(|h| &h.label));
    if !texts.into_iter().any(dirty) {
        return std::borrow::Cow::Borrowed(plot);
    }
    let mut p = plot.clone();
    for t in [&mut p.title, &mut p.x_label, &mut p.y_label]
        .into_iter()
        .chain(p.series.iter_mut().map(|s| &mut s.name))
        .chain(p.bands.iter_mut().map(|b| &mut b.name))
        .chain(p.hlines.iter_mut().map(|h| &mut h.label))
    {
        *t = svg_text(t);
    }
    std::borrow::Cow::Owned(p)
}

/// Renders `plot` as an SVG document of `width` x `height` pixels.
pub fn render_svg(plot: &LinePlot, width: u32, height: u32) -> Result<String, PlotError> {
    check_size(width, height)?;
    ensure_font()?;
    let plot = &*clean_text(plot);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        draw_plot(&root, plot, scale_for(width, height))?;
        root.present().map_err(err)?;
    }
    Ok(out)
}

/// Renders `plot` as a PNG image of `width` x `height` pixels and returns
/// the encoded PNG bytes.
pub fn render_png(plot: &LinePlot, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
    use image::ImageEncoder;

    check_size(width, height)?;
    ensure_font()?;
    let plot = &*clean_text(plot);
    let len = (width as usize) * (height as usize) * 3;
    let mut buf = vec![0u8; len];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
        draw_plot(&root, plot, scale_for(width, height))?;
        root.present().map_err(err)?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&buf, width, height, image::ColorType::Rgb8)
        .map_err(err)?;
    Ok(png)
}

/// Smallest accepted image side, in pixels.
const MIN_SIDE: u32 = 120;
/// Largest accepted image side, in pixels.
const MAX_SIDE: u32 = 16_384;

fn check_size(width: u32, height: u32) -> Result<(), PlotError> {
    if !(MIN_SIDE..=MAX_SIDE).contains(&width) || !(MIN_SIDE..=MAX_SIDE).contains(&height) {
        return Err(PlotError::Render(format!(
            "image size {width}x{height} outside {MIN_SIDE}..={MAX_SIDE} pixels per side"
        )));
    }
    Ok(())
}

/// Registers the embedded font once; later calls return the cached outcome.
fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES)
                .map_err(|_| "embedded DejaVuSans.ttf could not be parsed".to_string())
        })
        .clone()
        .map_err(PlotError::Render)
}

/// Size scale relative to the 1000x560 reference layout.
fn scale_for(width: u32, height: u32) -> f64 {
    (f64::from(width) / 1000.0)
        .min(f64::from(height) / 560.0)
        .clamp(0.5, 4.0)
}

/// Pixel size `v` at reference scale, scaled.
fn px(v: f64, s: f64) -> i32 {
    ((v * s).round() as i32).max(1)
}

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
fn ranges(plot: &LinePlot) -> ((f64, f64), (f64, f64)) {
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
type Path = Vec<(f64, f64)>;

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

fn inside(p: (f64, f64), xr: (f64, f64), yr: (f64, f64)) -> bool {
    p.0 >= xr.0 && p.0 <= xr.1 && p.1 >= yr.0 && p.1 <= yr.1
}

/// Splits a series into visible polylines (broken at non-finite points and
/// clipped to the ranges) plus isolated visible points that have no finite
/// neighbour.
fn polylines(s: &Series, xr: (f64, f64), yr: (f64, f64)) -> (Vec<Path>, Path) {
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
fn band_polygons(b: &Band, xr: (f64, f64), yr: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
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

/// Legend labels in the order the entries are added by [`draw_plot`].
fn legend_labels(plot: &LinePlot) -> Vec<String> {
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
            let pts = se
                .xs
                .iter()
                .zip(&se.ys)
                .map(|(&x, &y)| (x, y))
                .filter(|&p| p.0.is_finite() && p.1.is_finite() && inside(p, xr, yr))
                .collect();
            (Vec::new(), pts)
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
fn place_legend(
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

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws the whole plot onto `root`.
fn draw_plot<DB>(root: &DrawingArea<DB, Shift>, plot: &LinePlot, s: f64) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let (xr, mut yr) = ranges(plot);

    let title_font = (FONT, f64::from(px(22.0, s))).into_font().color(&BLACK);
    let label_font = (FONT, f64::from(px(18.0, s))).into_font().color(&BLACK);
    let tick_font = (FONT, f64::from(px(14.0, s))).into_font().color(&BLACK);

    // The title is drawn here rather than as a chart caption so that
    // building the chart has no side effects and can be redone after the
    // legend placement has adjusted the y range.
    let area = if plot.title.is_empty() {
        root.clone()
    } else {
        root.margin(px(6.0, s), 0, 0, 0)
            .titled(&plot.title, title_font)
            .map_err(err)?
    };
    let build = |yr: (f64, f64)| {
        ChartBuilder::on(&area)
            .margin(px(12.0, s))
            .margin_right(px(24.0, s))
            .x_label_area_size(px(56.0, s))
            .y_label_area_size(px(86.0, s))
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(err)
    };
    let mut chart = build(yr)?;

    let legend_icon = px(30.0, s);
    let legend_margin = px(8.0, s);
    let legend_area = legend_icon + px(10.0, s);
    let labels = legend_labels(plot);
    let mut legend_pos = SeriesLabelPosition::UpperRight;
    if !labels.is_empty() {
        let mut text = MultiLineText::<(i32, i32), &str>::new((0, 0), &tick_font);
        for l in &labels {
            text.push_line(l.as_str());
        }
        let (tw, th) = text.estimate_dimension().map_err(err)?;
        let size = (tw + legend_area + 2 * legend_margin, th + 2 * legend_margin);
        let dims = chart.plotting_area().dim_in_pixel();
        let (pos, top) = place_legend(plot, xr, yr, dims, size, px(6.0, s));
        legend_pos = pos;
        if let Some(top) = top {
            yr.1 = top;
            chart = build(yr)?;
        }
    }

    chart
        .configure_mesh()
        .bold_line_style(MESH_BOLD.stroke_width(1))
        .light_line_style(MESH_LIGHT.stroke_width(1))
        .axis_style(BLACK.stroke_width(1))
        .x_labels(10)
        .y_labels(8)
        .x_desc(plot.x_label.as_str())
        .y_desc(plot.y_label.as_str())
        .axis_desc_style(label_font)
        .label_style(tick_font.clone())
        .draw()
        .map_err(err)?;

    let lw = px(2.0, s) as u32;
    let icon = legend_icon;
    let half = px(6.0, s);

    // Shades (bottom layer).
    let shade_style = SHADE_COLOR.mix(0.35).filled();
    let mut any_shade = false;
    for sh in &plot.shades {
        if !(sh.x0.is_finite() && sh.x1.is_finite()) {
            continue;
        }
        let a = sh.x0.min(sh.x1).clamp(xr.0, xr.1);
        let b = sh.x0.max(sh.x1).clamp(xr.0, xr.1);
        any_shade = true;
        if b > a {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, yr.0), (b, yr.1)],
                    shade_style,
                )))
                .map_err(err)?;
        }
    }

    // Bands.
    for (k, b) in plot.bands.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        let polys = band_polygons(b, xr, yr);
        chart
            .draw_series(
                polys
                    .into_iter()
                    .map(|p| Polygon::new(p, color.mix(0.18).filled())),
            )
            .map_err(err)?;
    }

    // Series.
    for (i, se) in plot.series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        draw_series_data(&mut chart, se, color, xr, yr, s)?;
    }

    // Threshold lines (top layer).
    let hstyle = HLINE_COLOR.stroke_width(lw);
    for h in &plot.hlines {
        if h.y.is_finite() && h.y >= yr.0 && h.y <= yr.1 {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(xr.0, h.y), (xr.1, h.y)],
                    px(10.0, s),
                    px(6.0, s),
                    hstyle,
                ))
                .map_err(err)?;
        }
    }

    // Legend entries, in reading order: series, bands, thresholds, outage.
    let mut entries = 0usize;
    for (i, se) in plot.series.iter().enumerate() {
        if se.name.is_empty() {
            continue;
        }
        entries += 1;
        let color = PALETTE[i % PALETTE.len()];
        add_series_legend(&mut chart, se, color, lw, icon, s)?;
    }
    for (k, b) in plot.bands.iter().enumerate() {
        if b.name.is_empty() {
            continue;
        }
        entries += 1;
        let fill = PALETTE[k % PALETTE.len()].mix(0.25).filled();
        chart
            .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
            .map_err(err)?
            .label(b.name.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - half), (x + icon, y + half)], fill));
    }
    for h in &plot.hlines {
        if h.label.is_empty() {
            continue;
        }
        entries += 1;
        let (dash, gap) = (px(8.0, s), px(4.0, s));
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(err)?
            .label(h.label.as_str())
            .legend(move |(x, y)| {
                DashedPathElement::new(vec![(x, y), (x + icon, y)], dash, gap, hstyle)
            });
    }
    if any_shade {
        entries += 1;
        let fill = SHADE_COLOR.mix(0.6).filled();
        chart
            .draw_series(std::iter::empty::<Rectangle<(f64, f64)>>())
            .map_err(err)?
            .label("outage")
            .legend(move |(x, y)| Rectangle::new([(x, y - half), (x + icon, y + half)], fill));
    }
    if entries > 0 {
        chart
            .configure_series_labels()
            .position(legend_pos)
            .background_style(WHITE)
            .border_style(BLACK)
            .label_font(tick_font)
            .legend_area_size(legend_area)
            .margin(legend_margin)
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

/// Draws the data of one series (no legend entry).
fn draw_series_data<DB>(
    chart: &mut Chart<'_, DB>,
    se: &Series,
    color: RGBColor,
    xr: (f64, f64),
    yr: (f64, f64),
    s: f64,
) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    let lw = px(2.0, s) as u32;
    let style = color.stroke_width(lw);
    let dot_r = px(2.0, s);
    if se.style == LineStyle::Points {
        let r = px(3.0, s);
        let pts: Vec<(f64, f64)> = se
            .xs
            .iter()
            .zip(&se.ys)
            .map(|(&x, &y)| (x, y))
            .filter(|&p| p.0.is_finite() && p.1.is_finite() && inside(p, xr, yr))
            .collect();
        chart
            .draw_series(pts.into_iter().map(|p| Circle::new(p, r, color.filled())))
            .map_err(err)?;
        return Ok(());
    }
    let (lines, singles) = polylines(se, xr, yr);
    for line in lines {
        match se.style {
            LineStyle::Solid | LineStyle::Points => {
                chart
                    .draw_series(LineSeries::new(line, style))
                    .map_err(err)?;
            }
            LineStyle::Dashed => {
                chart
                    .draw_series(DashedLineSeries::new(line, px(10.0, s), px(6.0, s), style))
                    .map_err(err)?;
            }
            LineStyle::DashDot => {
                // Dash 10, gap 10 with a dot centred in each gap.
                let (dash, period) = (px(10.0, s), px(20.0, s));
                chart
                    .draw_series(DashedLineSeries::new(
                        line.clone(),
                        dash,
                        period - dash,
                        style,
                    ))
                    .map_err(err)?;
                let fill = color.filled();
                chart
                    .draw_series(DottedLineSeries::new(
                        line,
                        dash + (period - dash) / 2,
                        period,
                        move |c| Circle::new(c, dot_r, fill),
                    ))
                    .map_err(err)?;
            }
            LineStyle::Dotted => {
                let fill = color.filled();
                chart
                    .draw_series(DottedLineSeries::new(line, 0, px(7.0, s), move |c| {
                        Circle::new(c, dot_r, fill)
                    }))
                    .map_err(err)?;
            }
        }
    }
    chart
        .draw_series(
            singles
                .into_iter()
                .map(|p| Circle::new(p, px(3.0, s), color.filled())),
        )
        .map_err(err)?;
    Ok(())
}

/// Adds the legend entry of one series.
fn add_series_legend<'a, DB>(
    chart: &mut Chart<'a, DB>,
    se: &Series,
    color: RGBColor,
    lw: u32,
    icon: i32,
    s: f64,
) -> Result<(), PlotError>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
{
    let style = color.stroke_width(lw);
    let fill = color.filled();
    let dot_r = px(2.0, s);
    let anno = chart
        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
        .map_err(err)?;
    anno.label(se.name.as_str());
    match se.style {
        LineStyle::Solid => {
            anno.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + icon, y)], style));
        }
        LineStyle::Dashed => {
            let (dash, gap) = (px(8.0, s), px(5.0, s));
            anno.legend(move |(x, y)| {
                DashedPathElement::new(vec![(x, y), (x + icon, y)], dash, gap, style)
            });
        }
        LineStyle::DashDot => {
            let d = icon / 3;
            anno.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (d, 0)], style)
                    + Circle::new((icon / 2, 0), dot_r, fill)
                    + PathElement::new(vec![(icon - d, 0), (icon, 0)], style)
            });
        }
        LineStyle::Dotted => {
            let step = (icon / 4).max(1);
            anno.legend(move |(x, y)| {
                DottedPathElement::new(vec![(x, y), (x + icon, y)], 0, step, move |c| {
                    Circle::new(c, dot_r, fill)
                })
            });
        }
        LineStyle::Points => {
            let r = px(3.0, s);
            anno.legend(move |(x, y)| Circle::new((x + icon / 2, y), r, fill));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_plot() -> LinePlot {
        let xs: Vec<f64> = (0..60).map(|i| f64::from(i) * 0.5).collect();
        let a: Vec<f64> = xs.iter().map(|x| (x * 0.4).sin() * 3.0).collect();
        let b: Vec<f64> = xs.iter().map(|x| (x * 0.25).cos() * 2.0 + 0.5).collect();
        let lo: Vec<f64> = a.iter().map(|v| v - 1.0).collect();
        let hi: Vec<f64> = a.iter().map(|v| v + 1.0).collect();
        LinePlot::new("Miss distance", "time [s]", "distance [km]")
            .with_series(Series::new("estimate", xs.clone(), a))
            .with_series(Series::new("truth", xs.clone(), b).with_style(LineStyle::Dashed))
            .with_band(Band::new("3 sigma", xs, lo, hi))
            .with_hline(HLine::new(3.5, "keep-out"))
            .with_shade(Shade::new(10.0, 14.0))
    }

    #[test]
    fn svg_contains_text() {
        let svg = render_svg(&sample_plot(), 1000, 560).unwrap();
        assert!(svg.contains("<svg"));
        for text in [
            "Miss distance",
            "estimate",
            "truth",
            "keep-out",
            "3 sigma",
            "outage",
        ] {
            assert!(svg.contains(text), "missing {text}");
        }
    }

    #[test]
    fn svg_text_is_escaped() {
        let h = "x\"><img src=x onerror=alert(1)></script>&\0\n";
        let p = LinePlot::new(h, h, h)
            .with_series(Series::new(h, vec![0.0, 1.0], vec![0.0, 1.0]))
            .with_hline(HLine::new(0.5, h));
        let svg = render_svg(&p, 400, 300).unwrap();
        assert!(!svg.contains("<img") && !svg.contains("</script"), "{svg}");
        assert!(!svg.contains('\0'));
        assert!(svg.contains("x&quot;&gt;&lt;img src=x onerror=alert(1)&gt;&lt;/script&gt;&amp;"));
        render_png(&p, 400, 300).unwrap();
    }

    #[test]
    fn png_is_valid_and_not_blank() {
        let png = render_png(&sample_plot(), 400, 240).unwrap();
        assert!(png.starts_with(b"\x89PNG\r\n\x1a\n"));
        let img = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (400, 240));
        let colours: std::collections::HashSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        assert!(colours.len() > 10, "only {} colours", colours.len());
    }

    #[test]
    fn odd_data_renders() {
        let nan = f64::NAN;
        let mut p = LinePlot::new("odd", "x", "y");
        p.push_series(Series::new("empty", vec![], vec![]))
            .push_series(Series::new(
                "nans",
                vec![0.0, 1.0, nan, 3.0, 4.0, f64::INFINITY],
                vec![1.0, nan, 2.0, 2.0, 2.0, 5.0],
            ))
            .push_band(Band::new(
                "b",
                vec![nan, 1.0],
                vec![nan, 0.0],
                vec![1.0, nan],
            ))
            .push_hline(HLine::new(nan, "nan line"))
            .push_shade(Shade::new(nan, 2.0));
        render_svg(&p, 300, 200).unwrap();
        render_png(&p, 300, 200).unwrap();

        // Nothing at all, all-equal values, every style, tiny fixed range.
        render_png(&LinePlot::new("", "", ""), 200, 150).unwrap();
        let mut flat = LinePlot::new("flat", "x", "y");
        for style in [
            LineStyle::Solid,
            LineStyle::Dashed,
            LineStyle::DashDot,
            LineStyle::Dotted,
            LineStyle::Points,
        ] {
            flat.push_series(Series::new("c", vec![5.0; 4], vec![7.0; 4]).with_style(style));
        }
        render_png(&flat, 200, 150).unwrap();
        flat.y_range = Some((1.0, -1.0));
        flat.x_range = Some((nan, 1.0));
        render_svg(&flat, 200, 150).unwrap();
        assert!(render_png(&flat, 0, 10).is_err());
        render_png(&flat, 120, 120).unwrap();

        // Extreme magnitudes and a nearly-zero span.
        let mut big = LinePlot::new("big", "x", "y");
        big.push_series(Series::new("b", vec![-1e308, 1e308], vec![1e308, -1e308]))
            .push_series(Series::new(
                "t",
                vec![1.0, 1.0 + 1e-15],
                vec![1e-300, 2e-300],
            ));
        render_svg(&big, 300, 200).unwrap();
        let mut tiny = LinePlot::new("tiny", "x", "y");
        tiny.push_series(Series::new(
            "t",
            vec![1.0, 1.0 + 1e-15],
            vec![1e-300, 2e-300],
        ));
        render_svg(&tiny, 300, 200).unwrap();
    }

    #[test]
    fn clipping_and_ranges() {
        let s = Series::new("s", vec![0.0, 1.0, 2.0], vec![0.0, 10.0, 0.0]);
        let (lines, singles) = polylines(&s, (0.0, 2.0), (0.0, 5.0));
        assert!(singles.is_empty());
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0], vec![(0.0, 0.0), (0.5, 5.0)]);
        assert_eq!(lines[1], vec![(1.5, 5.0), (2.0, 0.0)]);
        let (xr, yr) = ranges(&LinePlot::new("", "", "").with_hline(HLine::new(2.0, "")));
        assert_eq!(xr, (0.0, 1.0));
        assert!(yr.0 < 2.0 && yr.1 > 2.0);
    }
}
