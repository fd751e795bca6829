//! Tests of the renderer and its layout.

use super::layout::{polylines, ranges};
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
