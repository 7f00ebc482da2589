//! Scatter and bar charts: pairwise objective scatters of point groups
//! (the Pareto plots of optimize and the combined front of a network
//! search) and ranked horizontal bars.

use std::path::Path;

use plotters::prelude::*;

use super::{coord, ensure_font, err, png_file, range_of, ticked_chart, AxisTicks, Grid};

/// Pairwise objective scatter: every pair (i < j) in its own panel; the
/// population in grey, the Pareto set in red (with 95 % error bars where
/// `pareto_errors` gives their half-widths, one per point), the reference
/// (passive) point as a black cross, the knee (`knee`) ringed; `names`
/// carry their units. The legend has a strip of its own below the title.
#[allow(clippy::too_many_arguments)]
pub(crate) fn pareto_scatter(
    path: &Path,
    title: &str,
    names: &[String],
    population: &[Vec<f64>],
    pareto: &[Vec<f64>],
    pareto_errors: &[Vec<f64>],
    reference: Option<&[f64]>,
    knee: Option<&[f64]>,
) -> Result<(), String> {
    let groups = [
        PointGroup {
            label: "population (feasible)".into(),
            color: RGBColor(160, 160, 160),
            points: population.to_vec(),
            errors: Vec::new(),
        },
        PointGroup {
            label: if pareto_errors.is_empty() {
                "feasible non-dominated".into()
            } else {
                "feasible non-dominated (bars: 95 % CI of each mean; the points share their roads)"
                    .into()
            },
            color: RED,
            points: pareto.to_vec(),
            errors: pareto_errors.to_vec(),
        },
    ];
    // A group with no point has no legend entry: nothing of it is drawn.
    let groups: Vec<PointGroup> = groups
        .into_iter()
        .filter(|g| !g.points.is_empty())
        .collect();
    grouped_scatter(path, title, names, &groups, reference, knee)
}

/// The legend's name of the ringed point.
pub(crate) const KNEE_LABEL: &str = "knee (the recommended compromise)";

/// Points of one colour in a [`grouped_scatter`].
pub(crate) struct PointGroup {
    pub label: String,
    pub color: RGBColor,
    pub points: Vec<Vec<f64>>,
    /// Per point, the 95 % half-width of each coordinate (drawn as error
    /// bars); empty for none.
    pub errors: Vec<Vec<f64>>,
}

/// Pairwise scatter of point groups: every pair of coordinates (i < j) in
/// its own panel, the groups drawn in order (later ones on top), the
/// reference point as a black cross, the knee ringed in black on top, the
/// legend in strips of its own below the title (as many rows as the labels
/// need).
pub(crate) fn grouped_scatter(
    path: &Path,
    title: &str,
    names: &[String],
    groups: &[PointGroup],
    reference: Option<&[f64]>,
    knee: Option<&[f64]>,
) -> Result<(), String> {
    ensure_font();
    let m = names.len();
    let pairs: Vec<(usize, usize)> = (0..m)
        .flat_map(|i| ((i + 1)..m).map(move |j| (i, j)))
        .collect();
    let panels = pairs.len().max(1);
    let width = 540 * panels as u32;
    let mut entries: Vec<(String, RGBColor, bool)> = groups
        .iter()
        .map(|g| (g.label.clone(), g.color, false))
        .collect();
    if reference.is_some() {
        entries.push(("passive".into(), BLACK, true));
    }
    if knee.is_some() {
        entries.push((KNEE_LABEL.into(), BLACK, false));
    }
    let rows = legend_rows(&entries, width);
    let strip = 12 + 22 * rows.len() as u32;
    png_file(path, (width, 546 + strip), |root| {
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(title, ("sans-serif", 22)).map_err(err)?;
        let (legend, body) = root.split_vertically(strip);
        draw_legend_rows(&legend, &rows)?;
        let areas = body.split_evenly((1, panels));
        for (area, &pair) in areas.iter().zip(&pairs) {
            scatter_panel(area, names, groups, reference, knee, pair)?;
        }
        root.present().map_err(err)
    })
}

/// A legend entry placed at its x: label, colour, a cross (the reference)
/// or a dot (a ring for the knee).
type Placed = (i32, (String, RGBColor, bool));

/// Legend rows: entries side by side until the width is used.
fn legend_rows(entries: &[(String, RGBColor, bool)], width: u32) -> Vec<Vec<Placed>> {
    let entry_width = |label: &str| 30 + 9 * label.chars().count() as i32;
    let mut rows = vec![Vec::new()];
    let mut x = 20;
    for e in entries {
        if x + entry_width(&e.0) > width as i32 - 20 && !rows.last().is_some_and(Vec::is_empty) {
            rows.push(Vec::new());
            x = 20;
        }
        rows.last_mut().expect("a row").push((x, e.clone()));
        x += entry_width(&e.0);
    }
    rows
}

fn draw_legend_rows(
    legend: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    rows: &[Vec<Placed>],
) -> Result<(), String> {
    let font = ("sans-serif", 15).into_font();
    for (r, row) in rows.iter().enumerate() {
        let y = 14 + 22 * r as i32;
        for (x, (label, color, cross)) in row {
            if *cross {
                legend
                    .draw(&Cross::new((x + 5, y), 6, color.stroke_width(2)))
                    .map_err(err)?;
            } else if label == KNEE_LABEL {
                legend
                    .draw(&Circle::new((x + 5, y), 7, color.stroke_width(2)))
                    .map_err(err)?;
            } else {
                legend
                    .draw(&Circle::new((x + 5, y), 4, color.filled()))
                    .map_err(err)?;
            }
            // The knee's ring is wider than a dot.
            let gap = if label == KNEE_LABEL { 20 } else { 16 };
            legend
                .draw(&Text::new(label.clone(), (x + gap, y - 8), font.clone()))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// The panel of coordinates (i, j): every group's points with their error
/// bars, then the reference's cross and the knee's ring.
fn scatter_panel(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    names: &[String],
    groups: &[PointGroup],
    reference: Option<&[f64]>,
    knee: Option<&[f64]>,
    (i, j): (usize, usize),
) -> Result<(), String> {
    let all = || {
        groups
            .iter()
            .flat_map(|g| g.points.iter())
            .map(|p| p.as_slice())
            .chain(reference)
            .chain(knee)
    };
    // The error bars' ends too.
    let ends = |c: usize| {
        groups.iter().flat_map(move |g| {
            g.points
                .iter()
                .zip(&g.errors)
                .flat_map(move |(p, e)| [p[c] - e[c], p[c] + e[c]])
        })
    };
    let (x0, x1) = range_of(all().map(|p| p[i]).chain(ends(i)));
    let (y0, y1) = range_of(all().map(|p| p[j]).chain(ends(j)));
    let (xa, ya) = (AxisTicks::new(x0, x1, false), AxisTicks::new(y0, y1, false));
    let mut chart = ticked_chart(
        area,
        None,
        12,
        80,
        &xa,
        &ya,
        &names[i],
        &names[j],
        Grid::Fine,
    )?;
    for g in groups {
        let bar = g.color.mix(0.3).stroke_width(1);
        chart
            .draw_series(g.points.iter().zip(&g.errors).flat_map(|(p, e)| {
                [
                    PathElement::new(vec![(p[i] - e[i], p[j]), (p[i] + e[i], p[j])], bar),
                    PathElement::new(vec![(p[i], p[j] - e[j]), (p[i], p[j] + e[j])], bar),
                ]
            }))
            .map_err(err)?;
        chart
            .draw_series(
                g.points
                    .iter()
                    .map(|p| Circle::new((p[i], p[j]), 3, g.color.filled())),
            )
            .map_err(err)?;
    }
    if let Some(r) = reference {
        chart
            .draw_series(std::iter::once(Cross::new(
                (r[i], r[j]),
                7,
                BLACK.stroke_width(2),
            )))
            .map_err(err)?;
    }
    if let Some(k) = knee {
        chart
            .draw_series([
                Circle::new((k[i], k[j]), 9, BLACK.stroke_width(2)),
                Circle::new((k[i], k[j]), 4, BLACK.filled()),
            ])
            .map_err(err)?;
    }
    Ok(())
}

/// A ranked horizontal bar chart: one bar per (label, value), the first at
/// the top, labels left of the bars; `highlight` bars in red, the rest in
/// blue.
pub(crate) fn ranked_bars(
    path: &Path,
    title: &str,
    value_name: &str,
    bars: &[(String, f64, bool)],
) -> Result<(), String> {
    ensure_font();
    let n = bars.len().max(1);
    let label_width = bars
        .iter()
        .map(|b| b.0.chars().count())
        .max()
        .unwrap_or(4)
        .clamp(4, 48) as u32
        * 8
        + 20;
    let height = 120 + 22 * n as u32;
    png_file(path, (label_width + 760, height), |full| {
        full.fill(&WHITE).map_err(err)?;
        let root = full.titled(title, ("sans-serif", 22)).map_err(err)?;
        let (x0, x1) = range_of(bars.iter().map(|b| b.1).chain(std::iter::once(0.0)));
        let xa = AxisTicks::new(x0.min(0.0), x1, false);
        let xf = |v: &f64| xa.label(*v);
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .x_label_area_size(46)
            .y_label_area_size(label_width)
            .build_cartesian_2d(coord(&xa), 0f64..n as f64)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(value_name)
            .x_label_formatter(&xf)
            .y_label_formatter(&|_| String::new())
            .disable_y_mesh()
            .axis_desc_style(("sans-serif", 16))
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(err)?;
        // The labels beside their bars, in the label area (pixel positions of
        // the bars' centres).
        let font = ("sans-serif", 13).into_font();
        for (k, (label, _, _)) in bars.iter().enumerate() {
            let (_, py) = chart.backend_coord(&(xa.lo, n as f64 - k as f64 - 0.5));
            let text: String = label.chars().take(48).collect();
            full.draw(&Text::new(text, (14, py - 7), font.clone()))
                .map_err(err)?;
        }
        let blue = RGBColor(70, 110, 180);
        chart
            .draw_series(bars.iter().enumerate().map(|(k, (_, v, hi))| {
                let top = n as f64 - k as f64 - 0.15;
                let color = if *hi { RED } else { blue };
                Rectangle::new([(0.0, top - 0.7), (v.max(0.0), top)], color.filled())
            }))
            .map_err(err)?;
        root.present().map_err(err)
    })
}
