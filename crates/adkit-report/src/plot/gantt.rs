//! Gantt (interval bar) plots: one row of spans per name, drawn as bars
//! against a shared x axis, with an optional highlighted span.
//!
//! Spans narrower than a pixel are drawn one pixel wide, and spans that
//! fall in the same pixel column are merged first, so a year of outages
//! stays a small file. Every text goes through
//! [`crate::escape::svg_text`].

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::render::{err, png_image, px, svg_document, PlotError, FONT, PALETTE};

/// Size scale relative to a 1000 px wide figure (the height follows the rows).
fn scale_for(width: u32) -> f64 {
    (f64::from(width) / 1000.0).clamp(0.5, 4.0)
}

/// One row of a [`GanttPlot`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GanttRow {
    /// Row label.
    pub name: String,
    /// Spans `(start, end)` in x units.
    pub spans: Vec<(f64, f64)>,
}

/// A Gantt plot: rows drawn top to bottom in order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GanttPlot {
    /// Title drawn above the chart.
    pub title: String,
    /// X axis label, including units.
    pub x_label: String,
    /// Rows, top first.
    pub rows: Vec<GanttRow>,
    /// Fixed x range; `None` fits every span.
    pub x_range: Option<(f64, f64)>,
    /// A span shaded across every row (e.g. the worst outage).
    pub highlight: Option<(f64, f64)>,
}

impl GanttPlot {
    /// An empty Gantt plot.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            ..Self::default()
        }
    }

    /// Adds a row.
    pub fn with_row(mut self, name: impl Into<String>, spans: Vec<(f64, f64)>) -> Self {
        self.rows.push(GanttRow {
            name: name.into(),
            spans,
        });
        self
    }
}

/// `plot` with its text made safe for SVG.
fn cleaned(plot: &GanttPlot) -> GanttPlot {
    use crate::escape::svg_text;
    let mut p = plot.clone();
    p.title = svg_text(&p.title);
    p.x_label = svg_text(&p.x_label);
    for r in &mut p.rows {
        r.name = svg_text(&r.name);
    }
    p
}

/// The x range: fixed, or every finite span, widened when degenerate.
fn x_range(plot: &GanttPlot) -> (f64, f64) {
    if let Some((a, b)) = plot
        .x_range
        .filter(|(a, b)| a.is_finite() && b.is_finite() && b > a)
    {
        return (a, b);
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &(a, b) in plot.rows.iter().flat_map(|r| &r.spans) {
        if a.is_finite() && b.is_finite() {
            lo = lo.min(a.min(b));
            hi = hi.max(a.max(b));
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    if hi - lo <= 1e-12 * lo.abs().max(1.0) {
        return (lo - 1.0, hi + 1.0);
    }
    (lo, hi)
}

/// The spans of a row as drawn: clipped to `xr`, merged when closer than
/// `min_w`, and at least `min_w` wide.
pub(crate) fn drawn_spans(spans: &[(f64, f64)], xr: (f64, f64), min_w: f64) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = spans
        .iter()
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|&(a, b)| (a.min(b).max(xr.0), a.max(b).min(xr.1)))
        .filter(|(a, b)| b >= a)
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (a, b) in v {
        let b = b.max(a + min_w);
        match out.last_mut() {
            Some(l) if a <= l.1 + min_w => l.1 = l.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

/// Renders a Gantt plot as an SVG document.
pub fn render_gantt_svg(plot: &GanttPlot, width: u32, height: u32) -> Result<String, PlotError> {
    let plot = cleaned(plot);
    svg_document(width, height, |root| draw(root, &plot, scale_for(width)))
}

/// Renders a Gantt plot as PNG bytes.
pub fn render_gantt_png(plot: &GanttPlot, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
    let plot = cleaned(plot);
    png_image(width, height, |root| draw(root, &plot, scale_for(width)))
}

fn draw<DB>(root: &DrawingArea<DB, Shift>, plot: &GanttPlot, s: f64) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let xr = x_range(plot);
    let n = plot.rows.len().max(1);
    let title_font = (FONT, f64::from(px(22.0, s))).into_font().color(&BLACK);
    let label_font = (FONT, f64::from(px(18.0, s))).into_font().color(&BLACK);
    let tick_font = (FONT, f64::from(px(14.0, s))).into_font().color(&BLACK);
    let area = if plot.title.is_empty() {
        root.clone()
    } else {
        root.margin(px(6.0, s), 0, 0, 0)
            .titled(&plot.title, title_font)
            .map_err(err)?
    };
    let mut chart = ChartBuilder::on(&area)
        .margin(px(12.0, s))
        .margin_right(px(24.0, s))
        .x_label_area_size(px(56.0, s))
        .y_label_area_size(px(170.0, s))
        .build_cartesian_2d(xr.0..xr.1, 0.0..n as f64)
        .map_err(err)?;
    chart
        .configure_mesh()
        .disable_y_mesh()
        .bold_line_style(RGBColor(0xD8, 0xD8, 0xD8).stroke_width(1))
        .light_line_style(RGBColor(0xF0, 0xF0, 0xF0).stroke_width(1))
        .axis_style(BLACK.stroke_width(1))
        .x_labels(10)
        .y_labels(0)
        .y_label_formatter(&|_| String::new())
        .x_desc(plot.x_label.as_str())
        .axis_desc_style(label_font)
        .label_style(tick_font.clone())
        .draw()
        .map_err(err)?;
    let width_px = f64::from(chart.plotting_area().dim_in_pixel().0.max(1));
    let min_w = (xr.1 - xr.0) / width_px;
    if let Some((a, b)) = plot.highlight {
        if a.is_finite() && b.is_finite() {
            let (a, b) = (a.min(b).max(xr.0), a.max(b).min(xr.1).max(a.min(b) + min_w));
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(a, 0.0), (b, n as f64)],
                    RGBColor(0xB0, 0xB0, 0xB0).mix(0.35).filled(),
                )))
                .map_err(err)?;
        }
    }
    let label_style = tick_font.pos(Pos::new(HPos::Right, VPos::Center));
    for (r, row) in plot.rows.iter().enumerate() {
        let y0 = (n - 1 - r) as f64;
        let color = PALETTE[r % PALETTE.len()];
        chart
            .draw_series(
                drawn_spans(&row.spans, xr, min_w)
                    .into_iter()
                    .map(|(a, b)| Rectangle::new([(a, y0 + 0.2), (b, y0 + 0.8)], color.filled())),
            )
            .map_err(err)?;
        // `backend_coord` is in the whole drawing's pixels: the label is
        // drawn on the root, not on the titled area below the title (which
        // put it a title's height, about half a row, below its bar).
        let (x, y) = chart.backend_coord(&(xr.0, y0 + 0.5));
        root.draw(&Text::new(
            row.name.clone(),
            (x - px(8.0, s), y),
            label_style.clone(),
        ))
        .map_err(err)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Close spans merge, tiny ones widen, the rest stay.
    #[test]
    fn drawn_spans_merge_and_widen() {
        let v = drawn_spans(
            &[(5.0, 5.0), (0.0, 1.0), (1.05, 2.0), (8.0, 20.0)],
            (0.0, 10.0),
            0.1,
        );
        assert_eq!(v, vec![(0.0, 2.0), (5.0, 5.1), (8.0, 10.0)]);
    }

    /// Each row's label is drawn at the middle of its bars (it sat a
    /// title's height, about half a row, below them): in the SVG, each
    /// label's y lies within a tenth of the row pitch of its bar's centre.
    #[test]
    fn labels_sit_on_their_rows() {
        let p = GanttPlot::new("A title above the chart", "hours")
            .with_row("first", vec![(0.0, 1.0)])
            .with_row("second", vec![(2.0, 3.0)])
            .with_row("third", vec![(4.0, 5.0)]);
        let svg = render_gantt_svg(&p, 1000, 400).unwrap();
        let attr = |el: &str, name: &str| -> f64 {
            let k = format!(" {name}=\"");
            let i = el.find(&k).unwrap_or_else(|| panic!("{name} in {el}")) + k.len();
            el[i..].split('"').next().unwrap().parse().unwrap()
        };
        // The bars, left to right (row r spans (2r, 2r + 1)): their centres.
        let mut bars: Vec<(f64, f64)> = svg
            .split("<rect")
            .skip(1)
            .filter(|r| {
                PALETTE[..3]
                    .iter()
                    .any(|c| r.contains(&format!("fill=\"#{:02X}{:02X}{:02X}\"", c.0, c.1, c.2)))
            })
            .map(|r| (attr(r, "x"), attr(r, "y") + attr(r, "height") / 2.0))
            .collect();
        bars.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert_eq!(bars.len(), 3, "{svg}");
        let pitch = (bars[2].1 - bars[0].1).abs() / 2.0;
        for (name, bar) in ["first", "second", "third"].iter().zip(&bars) {
            let text = svg
                .split("<text")
                .skip(1)
                .find(|t| t.contains(&format!(">\n{name}\n<")))
                .unwrap_or_else(|| panic!("no label {name}"));
            let y = attr(text, "y");
            assert!(
                (y - bar.1).abs() < 0.1 * pitch,
                "{name}: label at y {y}, its bar's centre at {} (pitch {pitch})",
                bar.1
            );
        }
    }

    /// Hostile names are escaped and both formats render.
    #[test]
    fn hostile_names_render_escaped() {
        let p = GanttPlot::new("t <b>&", "days")
            .with_row("ST<script>alert(1)</script>\u{7}", vec![(0.0, 1.0)])
            .with_row("all", vec![]);
        let svg = render_gantt_svg(&p, 800, 300).unwrap();
        assert!(!svg.contains("<script>"), "{svg}");
        assert!(!svg.contains('\u{7}'));
        assert!(svg.contains("&lt;script&gt;"));
        let png = render_gantt_png(&p, 800, 300).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }
}
