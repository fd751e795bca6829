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
//!
//! A [`HeatMap`] (a value on a grid of two swept keys, with a contour) is
//! rendered by [`render_heatmap_svg`] and [`render_heatmap_png`].
//! [`GanttPlot`] (rows of interval bars, `gantt.rs`) renders the same way
//! with [`render_gantt_svg`] and [`render_gantt_png`].
//!
//! `model.rs` holds the plot data types, `layout.rs` the data ranges,
//! clipping and legend placement, and `render.rs` the drawing with
//! plotters and the embedded font. `skymap.rs` is the raster kind
//! ([`SkyMapPlot`]: a value per grid cell as a diverging colour with a colour
//! bar, the zero contour, markers and outlines), used for the placement
//! sky map. `loglog.rs` is the log-log kind ([`LogLogPlot`]: lines, points
//! with error bars and labelled marks), drawn for the Allan-deviation figure.

mod gantt;
mod heatmap;
mod layout;
mod loglog;
mod model;
mod render;
mod skymap;

pub use gantt::{render_gantt_png, render_gantt_svg, GanttPlot, GanttRow};
pub use heatmap::{contour_segments, render_heatmap_png, render_heatmap_svg, HeatMap};
pub use loglog::{render_loglog_png, render_loglog_svg, ErrorBars, LabelledPoint, LogLogPlot};
pub use model::{Band, HLine, LinePlot, LineStyle, Series, Shade};
pub use render::{render_png, render_svg, PlotError, PALETTE};
pub use skymap::{render_skymap_png, render_skymap_svg, Marker, Outline, SkyMapPlot};

#[cfg(test)]
mod tests;
