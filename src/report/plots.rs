//! PNG plots: Pareto scatter matrices and convergence histories.
//!
//! Text is drawn with the DejaVu Sans font bundled in `assets/` (its
//! licence beside it), so plots need no system fonts.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

static FONT: Once = Once::new();

fn ensure_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/DejaVuSans.ttf");
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

fn range_of(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi <= lo {
        let pad = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
        return (lo - pad, hi + pad);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Pairwise objective scatter: every pair (i < j) in its own panel; the
/// population in grey, the Pareto set in red.
pub fn pareto_scatter(
    path: &Path,
    title: &str,
    names: &[String],
    population: &[Vec<f64>],
    pareto: &[Vec<f64>],
) -> Result<(), String> {
    ensure_font();
    let m = names.len();
    let pairs: Vec<(usize, usize)> = (0..m)
        .flat_map(|i| ((i + 1)..m).map(move |j| (i, j)))
        .collect();
    let panels = pairs.len().max(1);
    let width = 520 * panels as u32;
    let root = BitMapBackend::new(path, (width, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(err)?;
    let areas = root.split_evenly((1, panels));
    for (area, &(i, j)) in areas.iter().zip(&pairs) {
        let all = || population.iter().chain(pareto.iter());
        let (x0, x1) = range_of(all().map(|p| p[i]));
        let (y0, y1) = range_of(all().map(|p| p[j]));
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(names[i].as_str())
            .y_desc(names[j].as_str())
            .draw()
            .map_err(err)?;
        chart
            .draw_series(
                population
                    .iter()
                    .map(|p| Circle::new((p[i], p[j]), 3, RGBColor(160, 160, 160).filled())),
            )
            .map_err(err)?
            .label("population")
            .legend(|(x, y)| Circle::new((x, y), 3, RGBColor(160, 160, 160).filled()));
        chart
            .draw_series(
                pareto
                    .iter()
                    .map(|p| Circle::new((p[i], p[j]), 3, RED.filled())),
            )
            .map_err(err)?
            .label("feasible non-dominated")
            .legend(|(x, y)| Circle::new((x, y), 3, RED.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)
}

/// A line plot of y against x (e.g. hypervolume per generation).
pub fn line_plot(
    path: &Path,
    title: &str,
    x_name: &str,
    y_name: &str,
    points: &[(f64, f64)],
) -> Result<(), String> {
    ensure_font();
    let root = BitMapBackend::new(path, (800, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let (x0, x1) = range_of(points.iter().map(|p| p.0));
    let (y0, y1) = range_of(points.iter().map(|p| p.1));
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(42)
        .y_label_area_size(72)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_name)
        .y_desc(y_name)
        .draw()
        .map_err(err)?;
    chart
        .draw_series(LineSeries::new(
            points.iter().copied().filter(|p| p.1.is_finite()),
            BLUE.stroke_width(2),
        ))
        .map_err(err)?;
    root.present().map_err(err)
}
