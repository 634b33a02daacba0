//! The evaluation's curves, as SVG and PNG (plotters; text in DejaVu Sans,
//! embedded, so a machine without fonts draws the same picture).

use std::path::{Path, PathBuf};

use plotters::prelude::*;

/// One line: a name and its points (x, mean, lowest seed, highest seed).
pub struct Series {
    /// Legend.
    pub name: String,
    /// Points, x increasing.
    pub points: Vec<(f64, f64, f64, f64)>,
}

fn fonts() {
    lhvp_io::render::register_fonts();
}

fn draw<DB: DrawingBackend>(
    area: DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_desc: &str,
    series: &[Series],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    area.fill(&WHITE).map_err(e)?;
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let (lo, hi) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let pad = ((hi - lo) * 0.08).max(0.05);
    let mut chart = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..100.0)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("exact coverage, mean over targets (%)")
        .draw()
        .map_err(e)?;
    for (k, s) in series.iter().enumerate() {
        let c = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(
                s.points.iter().map(|p| (p.0, 100.0 * p.1)),
                c.stroke_width(2),
            ))
            .map_err(e)?
            .label(s.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        // The seeds' range at every point.
        chart
            .draw_series(s.points.iter().map(|p| {
                ErrorBar::new_vertical(p.0, 100.0 * p.2, 100.0 * p.1, 100.0 * p.3, c.filled(), 8)
            }))
            .map_err(e)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    area.present().map_err(e)
}

/// Write `stem.svg` and `stem.png` of `series`; returns both paths.
pub fn line_chart(
    stem: &Path,
    title: &str,
    x_desc: &str,
    series: &[Series],
) -> Result<Vec<PathBuf>, String> {
    fonts();
    let svg = stem.with_extension("svg");
    let png = stem.with_extension("png");
    draw(
        SVGBackend::new(&svg, (720, 440)).into_drawing_area(),
        title,
        x_desc,
        series,
    )
    .map_err(|e| format!("{}: {e}", svg.display()))?;
    draw(
        BitMapBackend::new(&png, (720, 440)).into_drawing_area(),
        title,
        x_desc,
        series,
    )
    .map_err(|e| format!("{}: {e}", png.display()))?;
    Ok(vec![svg, png])
}
