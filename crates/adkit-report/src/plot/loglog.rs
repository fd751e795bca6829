//! The log-log plot kind ([`LogLogPlot`]): lines, points with vertical
//! error bars and labelled markers on logarithmic axes (the Allan-deviation
//! figure). Drawn through the same SVG/PNG documents, font and palette as
//! [`LinePlot`](super::LinePlot).

use plotters::coord::Shift;
use plotters::prelude::*;

use super::model::{LineStyle, Series};
use super::render::{err, png_image, px, scale_for, svg_document, PlotError, FONT, PALETTE};

/// Points with vertical error bars (e.g. an estimate and its confidence
/// interval). Its colour is `PALETTE[colour]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ErrorBars {
    /// Legend label.
    pub name: String,
    /// X values.
    pub xs: Vec<f64>,
    /// Estimates.
    pub ys: Vec<f64>,
    /// Lower ends.
    pub lo: Vec<f64>,
    /// Upper ends.
    pub hi: Vec<f64>,
    /// Palette index.
    pub colour: usize,
}

/// A marked and labelled point (e.g. a datasheet value).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LabelledPoint {
    /// X value.
    pub x: f64,
    /// Y value.
    pub y: f64,
    /// Label drawn beside the mark.
    pub label: String,
}

/// A log-log plot. Series colours are `PALETTE[i]` by position, as in
/// [`LinePlot`](super::LinePlot); non-positive or non-finite values are
/// skipped.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LogLogPlot {
    /// Title.
    pub title: String,
    /// X axis label, with units.
    pub x_label: String,
    /// Y axis label, with units.
    pub y_label: String,
    /// Lines (`Solid`, `Dashed` or `Dotted`; others are drawn solid).
    pub series: Vec<Series>,
    /// Points with error bars, drawn above the lines.
    pub error_bars: Vec<ErrorBars>,
    /// Labelled marks, drawn on top.
    pub points: Vec<LabelledPoint>,
}

fn ok(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// The positive data range of the plot, a decade-rounded `(x, y)` pair.
fn ranges(p: &LogLogPlot) -> ((f64, f64), (f64, f64)) {
    let mut xs: Vec<f64> = Vec::new();
    let mut ys: Vec<f64> = Vec::new();
    for s in &p.series {
        for (x, y) in s.xs.iter().zip(&s.ys) {
            if ok(*x) && ok(*y) {
                xs.push(*x);
                ys.push(*y);
            }
        }
    }
    for e in &p.error_bars {
        for i in 0..e.xs.len().min(e.ys.len()) {
            if ok(e.xs[i]) {
                xs.push(e.xs[i]);
                for v in [Some(e.ys[i]), e.lo.get(i).copied(), e.hi.get(i).copied()]
                    .into_iter()
                    .flatten()
                    .filter(|v| ok(*v))
                {
                    ys.push(v);
                }
            }
        }
    }
    for m in &p.points {
        if ok(m.x) && ok(m.y) {
            xs.push(m.x);
            ys.push(m.y);
        }
    }
    let span = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !(lo.is_finite() && hi.is_finite()) {
            return (1.0, 10.0);
        }
        let lo = 10f64.powf(lo.log10().floor());
        let mut hi = 10f64.powf(hi.log10().ceil());
        if hi <= lo {
            hi = lo * 10.0;
        }
        (lo, hi)
    };
    (span(&xs), span(&ys))
}

/// Renders `plot` as an SVG document.
pub fn render_loglog_svg(plot: &LogLogPlot, width: u32, height: u32) -> Result<String, PlotError> {
    svg_document(width, height, |root| {
        draw(root, plot, scale_for(width, height))
    })
}

/// Renders `plot` as PNG bytes.
pub fn render_loglog_png(plot: &LogLogPlot, width: u32, height: u32) -> Result<Vec<u8>, PlotError> {
    png_image(width, height, |root| {
        draw(root, plot, scale_for(width, height))
    })
}

/// `1e-3`-style tick labels for a log axis.
fn log_tick(v: &f64) -> String {
    let e = v.log10();
    if (e - e.round()).abs() < 1e-9 {
        format!("1e{}", e.round() as i32)
    } else {
        format!("{v:.1e}")
    }
}

fn draw<DB>(root: &DrawingArea<DB, Shift>, plot: &LogLogPlot, s: f64) -> Result<(), PlotError>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
{
    use crate::escape::svg_text;
    root.fill(&WHITE).map_err(err)?;
    let ((x0, x1), (y0, y1)) = ranges(plot);
    let title_font = (FONT, f64::from(px(22.0, s))).into_font().color(&BLACK);
    let label_font = (FONT, f64::from(px(18.0, s))).into_font().color(&BLACK);
    let tick_font = (FONT, f64::from(px(14.0, s))).into_font().color(&BLACK);
    let title = svg_text(&plot.title);
    let area = if title.is_empty() {
        root.clone()
    } else {
        root.margin(px(6.0, s), 0, 0, 0)
            .titled(&title, title_font)
            .map_err(err)?
    };
    let mut chart = ChartBuilder::on(&area)
        .margin(px(12.0, s))
        .margin_right(px(24.0, s))
        .x_label_area_size(px(56.0, s))
        .y_label_area_size(px(86.0, s))
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(err)?;
    let (x_label, y_label) = (svg_text(&plot.x_label), svg_text(&plot.y_label));
    chart
        .configure_mesh()
        .bold_line_style(RGBColor(0xD8, 0xD8, 0xD8).stroke_width(1))
        .light_line_style(RGBColor(0xF0, 0xF0, 0xF0).stroke_width(1))
        .axis_style(BLACK.stroke_width(1))
        .x_label_formatter(&log_tick)
        .y_label_formatter(&log_tick)
        .x_desc(x_label.as_str())
        .y_desc(y_label.as_str())
        .axis_desc_style(label_font)
        .label_style(tick_font.clone())
        .draw()
        .map_err(err)?;
    let lw = px(2.0, s) as u32;
    let icon = px(30.0, s);
    let in_range = |x: f64, y: f64| ok(x) && ok(y) && x >= x0 && x <= x1 && y >= y0 && y <= y1;
    for (i, se) in plot.series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let style = color.stroke_width(lw);
        let pts: Vec<(f64, f64)> = se
            .xs
            .iter()
            .zip(&se.ys)
            .map(|(x, y)| (*x, *y))
            .filter(|(x, y)| in_range(*x, *y))
            .collect();
        let anno = match se.style {
            LineStyle::Dashed => chart
                .draw_series(DashedLineSeries::new(pts, px(10.0, s), px(6.0, s), style))
                .map_err(err)?,
            LineStyle::Dotted => chart
                .draw_series(DashedLineSeries::new(pts, px(2.0, s), px(5.0, s), style))
                .map_err(err)?,
            _ => chart
                .draw_series(LineSeries::new(pts, style))
                .map_err(err)?,
        };
        if !se.name.is_empty() {
            anno.label(svg_text(&se.name))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + icon, y)], style));
        }
    }
    for e in &plot.error_bars {
        let color = PALETTE[e.colour % PALETTE.len()];
        let style = color.stroke_width(lw);
        let r = px(3.0, s);
        let n = e.xs.len().min(e.ys.len()).min(e.lo.len()).min(e.hi.len());
        let bars: Vec<_> = (0..n)
            .filter(|&i| in_range(e.xs[i], e.lo[i]) && in_range(e.xs[i], e.hi[i]))
            .map(|i| PathElement::new(vec![(e.xs[i], e.lo[i]), (e.xs[i], e.hi[i])], style))
            .collect();
        chart.draw_series(bars).map_err(err)?;
        let anno = chart
            .draw_series(
                (0..n)
                    .filter(|&i| in_range(e.xs[i], e.ys[i]))
                    .map(|i| Circle::new((e.xs[i], e.ys[i]), r, color.filled())),
            )
            .map_err(err)?;
        if !e.name.is_empty() {
            let fill = color.filled();
            anno.label(svg_text(&e.name)).legend(move |(x, y)| {
                EmptyElement::at((x + icon / 2, y))
                    + Circle::new((0, 0), r, fill)
                    + PathElement::new(vec![(0, -2 * r), (0, 2 * r)], style)
            });
        }
    }
    let mark = RGBColor(0xD0, 0x00, 0x00);
    let size = px(7.0, s);
    let dx = px(8.0, s);
    for p in &plot.points {
        if !in_range(p.x, p.y) {
            continue;
        }
        let label = svg_text(&p.label);
        let font = tick_font.clone();
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((p.x, p.y))
                    + Cross::new((0, 0), size, mark.stroke_width(lw))
                    + Text::new(label, (dx, -dx - px(6.0, s)), font),
            ))
            .map_err(err)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE)
        .border_style(BLACK)
        .label_font(tick_font)
        .legend_area_size(icon + px(10.0, s))
        .margin(px(8.0, s))
        .draw()
        .map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_with_odd_data() {
        let p = LogLogPlot {
            title: "t\u{7}".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series::new("a", vec![1.0, 10.0, -1.0], vec![1.0, 0.1, 5.0])],
            error_bars: vec![ErrorBars {
                name: "e".into(),
                xs: vec![2.0, f64::NAN],
                ys: vec![0.5, 1.0],
                lo: vec![0.4, 1.0],
                hi: vec![0.6, 1.0],
                colour: 1,
            }],
            points: vec![LabelledPoint {
                x: 3.0,
                y: 0.3,
                label: "<p>".into(),
            }],
        };
        let svg = render_loglog_svg(&p, 800, 500).unwrap();
        assert!(svg.starts_with("<svg") && !svg.contains('\u{7}') && !svg.contains("<p>"));
        assert!(render_loglog_png(&p, 800, 500)
            .unwrap()
            .starts_with(b"\x89PNG"));
        assert!(render_loglog_svg(&LogLogPlot::default(), 400, 300).is_ok());
    }
}
