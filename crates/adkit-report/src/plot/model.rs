//! The plot data types: a [`LinePlot`] of [`Series`], [`Band`]s,
//! [`HLine`]s and [`Shade`]s, built with `with_*`/`push_*` methods.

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
/// [`LinePlot::series`] from [`PALETTE`](super::PALETTE).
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
