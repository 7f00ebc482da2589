//! Line plots: one line per series, a shaded band per series (a
//! confidence interval), a decade axis for spectra, a clipped axis whose
//! out-of-range points are drawn at its edge and marked, and traces with
//! more samples than pixel columns drawn as a per-column min/max envelope
//! (solid lines, every peak kept). The reference series (dashed, black)
//! is drawn on top of the others.

use std::path::Path;

use plotters::prelude::*;

use super::{ensure_font, err, png_file, range_of, ticked_chart, AxisTicks, Coord, Grid, PALETTE};

/// One series of a line plot.
#[derive(Clone, Debug, Default)]
pub(crate) struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// Dashed black, drawn on top of the others: a reference such as the
    /// passive suspension.
    pub dashed: bool,
    /// (x, low, high): a band shaded in the series' colour beneath the
    /// lines, e.g. a 95 % confidence interval.
    pub band: Vec<(f64, f64, f64)>,
}

/// How a panel's y axis maps values.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) enum YAxis {
    /// Linear over the data.
    #[default]
    Linear,
    /// Decades (values ≤ 0 are left out): for power spectra.
    Log,
    /// Linear over `lo` … `hi`; points beyond are drawn at the edge and
    /// marked with a triangle, and the series is named "(clipped)".
    Clip(f64, f64),
}

/// One panel of [`panels_plot`].
#[derive(Clone, Debug, Default)]
pub(crate) struct Panel {
    pub title: String,
    pub x_desc: String,
    pub y_desc: String,
    pub series: Vec<Series>,
    pub y_axis: YAxis,
}

/// A legend entry: name, colour, dashed.
type Entry = (String, RGBColor, bool);

fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    entries: &[Entry],
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let font = ("sans-serif", 15).into_font();
    for (k, (name, color, dashed)) in entries.iter().enumerate() {
        let y = 70 + 24 * k as i32;
        if *dashed {
            for s in 0..3 {
                area.draw(&PathElement::new(
                    vec![(8 + 10 * s, y), (14 + 10 * s, y)],
                    color.stroke_width(2),
                ))
                .map_err(err)?;
            }
        } else {
            area.draw(&PathElement::new(
                vec![(8, y), (36, y)],
                color.stroke_width(3),
            ))
            .map_err(err)?;
        }
        area.draw(&Text::new(name.clone(), (44, y - 8), font.clone()))
            .map_err(err)?;
    }
    Ok(())
}

/// A trace sorted by x with more than two samples per pixel column, as
/// one vertical span per column over `x0` … `x1` (`columns` wide): (the
/// column's centre, its lowest and highest value), each span reaching to
/// the previous column's last sample so that the trace stays joined. None
/// for a sparser trace, or one whose x does not ascend: it is drawn as it
/// is.
pub(crate) fn envelope(
    points: &[(f64, f64)],
    x0: f64,
    x1: f64,
    columns: usize,
) -> Option<Vec<(f64, f64, f64)>> {
    let sorted = points.windows(2).all(|w| w[0].0 <= w[1].0);
    if points.len() <= 2 * columns || !sorted || columns == 0 || x1 <= x0 {
        return None;
    }
    let width = (x1 - x0) / columns as f64;
    let column = |x: f64| (((x - x0) / width).floor().max(0.0) as usize).min(columns - 1);
    let mut out: Vec<(f64, f64, f64)> = Vec::with_capacity(columns);
    let mut previous: Option<f64> = None;
    let mut k = 0;
    while k < points.len() {
        let c = column(points[k].0);
        let (mut lo, mut hi) = (points[k].1, points[k].1);
        if let Some(p) = previous {
            lo = lo.min(p);
            hi = hi.max(p);
        }
        let mut j = k;
        while j < points.len() && column(points[j].0) == c {
            lo = lo.min(points[j].1);
            hi = hi.max(points[j].1);
            j += 1;
        }
        previous = Some(points[j - 1].1);
        out.push((x0 + (c as f64 + 0.5) * width, lo, hi));
        k = j;
    }
    Some(out)
}

/// A series' points and band on the panel's axis: log10 values on a
/// decade axis (positive values only), clamped on a clipped one (the
/// clamped points returned apart).
struct Mapped {
    points: Vec<(f64, f64)>,
    band: Vec<(f64, f64, f64)>,
    clipped: Vec<(f64, f64, bool)>,
}

fn map_series(s: &Series, y_axis: YAxis) -> Mapped {
    let finite = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    match y_axis {
        YAxis::Linear => Mapped {
            points: s.points.iter().copied().filter(finite).collect(),
            band: s
                .band
                .iter()
                .copied()
                .filter(|b| b.1.is_finite() && b.2.is_finite())
                .collect(),
            clipped: Vec::new(),
        },
        YAxis::Log => Mapped {
            points: s
                .points
                .iter()
                .filter(|p| finite(p) && p.1 > 0.0)
                .map(|p| (p.0, p.1.log10()))
                .collect(),
            band: s
                .band
                .iter()
                .filter(|b| b.1 > 0.0 && b.2 > 0.0 && b.2.is_finite())
                .map(|b| (b.0, b.1.log10(), b.2.log10()))
                .collect(),
            clipped: Vec::new(),
        },
        YAxis::Clip(lo, hi) => {
            let mut clipped = Vec::new();
            let points = s
                .points
                .iter()
                .copied()
                .filter(finite)
                .map(|(x, y)| {
                    if y > hi || y < lo {
                        let edge = y.clamp(lo, hi);
                        clipped.push((x, edge, y > hi));
                        (x, edge)
                    } else {
                        (x, y)
                    }
                })
                .collect();
            Mapped {
                points,
                band: s
                    .band
                    .iter()
                    .filter(|b| b.1.is_finite() && b.2.is_finite())
                    .map(|b| (b.0, b.1.clamp(lo, hi), b.2.clamp(lo, hi)))
                    .collect(),
                clipped,
            }
        }
    }
}

/// Draws a panel on `area`; returns the legend entries (in series order).
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
    x_integer: bool,
) -> Result<Vec<Entry>, String>
where
    DB::ErrorType: 'static,
{
    let mapped: Vec<Mapped> = panel
        .series
        .iter()
        .map(|s| map_series(s, panel.y_axis))
        .collect();
    let (x_range, xa, ya) = panel_axes(&mapped, panel.y_axis, x_integer);
    let mut chart = ticked_chart(
        area,
        Some((&panel.title, 19)),
        14,
        86,
        &xa,
        &ya,
        &panel.x_desc,
        &panel.y_desc,
        Grid::Ticks,
    )?;
    let colors = series_colors(panel);
    // Bands first, beneath every line.
    for (m, color) in mapped.iter().zip(&colors) {
        if m.band.len() < 2 {
            continue;
        }
        let mut outline: Vec<(f64, f64)> = m.band.iter().map(|b| (b.0, b.1)).collect();
        outline.extend(m.band.iter().rev().map(|b| (b.0, b.2)));
        chart
            .draw_series(std::iter::once(Polygon::new(
                outline,
                color.mix(0.18).filled(),
            )))
            .map_err(err)?;
    }
    // Solid lines, then the dashed references on top.
    let order = (0..mapped.len())
        .filter(|&i| !panel.series[i].dashed)
        .chain((0..mapped.len()).filter(|&i| panel.series[i].dashed));
    for i in order {
        draw_line(
            &mut chart,
            &mapped[i],
            panel.series[i].dashed,
            colors[i],
            x_range,
            &ya,
        )?;
    }
    Ok(panel
        .series
        .iter()
        .zip(&mapped)
        .zip(&colors)
        .map(|((s, m), c)| {
            let name = if m.clipped.is_empty() {
                s.name.clone()
            } else {
                format!("{} (clipped)", s.name)
            };
            (name, *c, s.dashed)
        })
        .collect())
}

/// A panel's axes: the range of x over every series and its ticks, and y
/// over every line and band (a decade axis for [`YAxis::Log`], the clip
/// range for [`YAxis::Clip`]).
fn panel_axes(
    mapped: &[Mapped],
    y_axis: YAxis,
    x_integer: bool,
) -> ((f64, f64), AxisTicks, AxisTicks) {
    let xs = || mapped.iter().flat_map(|m| m.points.iter().map(|p| p.0));
    let ys = || {
        mapped.iter().flat_map(|m| {
            m.points
                .iter()
                .map(|p| p.1)
                .chain(m.band.iter().flat_map(|b| [b.1, b.2]))
        })
    };
    let (x0, x1) = range_of(xs());
    let ya = match y_axis {
        YAxis::Linear => {
            let (y0, y1) = range_of(ys());
            AxisTicks::new(y0, y1, false)
        }
        YAxis::Log => {
            let (y0, y1) = range_of(ys());
            AxisTicks::log(y0, y1)
        }
        YAxis::Clip(lo, hi) => {
            let pad = 0.04 * (hi - lo);
            AxisTicks::new(lo - pad, hi + pad, false)
        }
    };
    ((x0, x1), AxisTicks::new(x0, x1, x_integer), ya)
}

/// Each series' colour: the palette in turn for the solid ones, black for
/// the dashed references.
fn series_colors(panel: &Panel) -> Vec<RGBColor> {
    let mut solid = 0;
    panel
        .series
        .iter()
        .map(|s| {
            if s.dashed {
                BLACK
            } else {
                solid += 1;
                PALETTE[(solid - 1) % PALETTE.len()]
            }
        })
        .collect()
}

/// One series' line: a dense trace as its columns' envelope, a dashed
/// reference, or a line with its points (up to 60); then the triangles of
/// its clipped points.
fn draw_line<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, plotters::coord::cartesian::Cartesian2d<Coord, Coord>>,
    m: &Mapped,
    dashed: bool,
    color: RGBColor,
    (x0, x1): (f64, f64),
    ya: &AxisTicks,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let columns = chart.plotting_area().dim_in_pixel().0 as usize;
    let pts = m.points.clone();
    if let Some(spans) = envelope(&pts, x0, x1, columns).filter(|_| !dashed) {
        // One 2-pixel vertical stroke per column, at least two pixels
        // tall: solid however the trace turns within the column, and
        // visible where it is flat.
        let rows = chart.plotting_area().dim_in_pixel().1.max(1);
        let px = (ya.hi - ya.lo).abs() / f64::from(rows);
        chart
            .draw_series(spans.iter().map(|&(x, lo, hi)| {
                let pad = ((2.0 * px - (hi - lo)) / 2.0).max(0.0);
                PathElement::new(vec![(x, lo - pad), (x, hi + pad)], color.stroke_width(2))
            }))
            .map_err(err)?;
    } else if dashed {
        chart
            .draw_series(DashedLineSeries::new(
                pts.clone(),
                8,
                5,
                color.stroke_width(2),
            ))
            .map_err(err)?;
    } else {
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(err)?;
        if pts.len() <= 60 {
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled())))
                .map_err(err)?;
        }
    }
    chart
        .draw_series(m.clipped.iter().map(|&(x, y, above)| {
            let size = 7;
            let tip = if above { -size } else { size };
            EmptyElement::at((x, y))
                + Polygon::new(
                    vec![(-size, -tip / 2), (size, -tip / 2), (0, tip)],
                    color.filled(),
                )
        }))
        .map_err(err)?;
    Ok(())
}

/// Lines of y against x, one per series, legend beside the plot.
/// `x_integer`: whole-number ticks on x (generations).
pub(crate) fn lines_plot(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[Series],
    x_integer: bool,
) -> Result<(), String> {
    ensure_font();
    let legend_width = if series.len() > 1 { 200 } else { 0 };
    png_file(path, (900 + legend_width, 540), |root| {
        root.fill(&WHITE).map_err(err)?;
        let (plot_area, legend_area) = root.split_horizontally(900);
        let panel = Panel {
            title: title.to_string(),
            x_desc: x_desc.to_string(),
            y_desc: y_desc.to_string(),
            series: series.to_vec(),
            y_axis: YAxis::Linear,
        };
        let entries = draw_panel(&plot_area, &panel, x_integer)?;
        if series.len() > 1 {
            draw_legend(&legend_area, &entries)?;
        }
        root.present().map_err(err)
    })
}

/// Panels in a grid of `columns` columns (each 620 × 380), one legend
/// beside them (the first panel's series names, each with "(clipped)"
/// where any panel clips it).
pub(crate) fn panels_plot(
    path: &Path,
    title: &str,
    panels: &[Panel],
    columns: usize,
) -> Result<(), String> {
    ensure_font();
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns).max(1);
    let legend_width = 240;
    let (w, h) = (620 * columns as u32 + legend_width, 380 * rows as u32 + 40);
    png_file(path, (w, h), |root| {
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(title, ("sans-serif", 22)).map_err(err)?;
        let (grid, legend_area) = root.split_horizontally(620 * columns as u32);
        let areas = grid.split_evenly((rows, columns));
        let mut entries: Vec<Entry> = Vec::new();
        for (k, (area, p)) in areas.iter().zip(panels).enumerate() {
            let e = draw_panel(area, p, false)?;
            if k == 0 {
                entries = e;
            } else {
                for (mine, other) in entries.iter_mut().zip(e) {
                    if other.0.ends_with(" (clipped)") && !mine.0.ends_with(" (clipped)") {
                        mine.0.push_str(" (clipped)");
                    }
                }
            }
        }
        draw_legend(&legend_area, &entries)?;
        root.present().map_err(err)
    })
}

/// A line plot of y against x (e.g. hypervolume per generation).
pub(crate) fn line_plot(
    path: &Path,
    title: &str,
    x_name: &str,
    y_name: &str,
    points: &[(f64, f64)],
    x_integer: bool,
) -> Result<(), String> {
    lines_plot(
        path,
        title,
        x_name,
        y_name,
        &[Series {
            name: y_name.to_string(),
            points: points.to_vec(),
            ..Series::default()
        }],
        x_integer,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_envelope_keeps_every_column_s_extremes_joined() {
        // 10 000 samples of a sine with one spike, onto 100 columns.
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|k| {
                let x = k as f64 / 10_000.0;
                let y = if k == 4321 { 5.0 } else { (20.0 * x).sin() };
                (x, y)
            })
            .collect();
        let e = envelope(&pts, 0.0, 1.0, 100).expect("dense");
        assert_eq!(e.len(), 100);
        assert!(e.iter().any(|s| s.2 == 5.0), "the spike survives");
        let lo = e.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
        assert!((lo + 1.0).abs() < 1e-3, "the troughs survive: {lo}");
        // Each span reaches the previous column's last sample.
        for w in e.windows(2) {
            let (a, b) = (w[0], w[1]);
            assert!(b.1 <= a.2 && b.2 >= a.1, "{a:?} {b:?} are joined");
        }
        // A sparse trace is drawn as it is.
        assert!(envelope(&pts[..150], 0.0, 1.0, 100).is_none());
    }
}
