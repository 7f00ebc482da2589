//! PNG plots: line plots (one line per series), heat maps, Pareto scatter
//! matrices.
//!
//! Every axis gets its own ticks: steps of 1, 2 or 5 × 10^k chosen from the
//! data's range, labels with as many digits as the step needs, scientific
//! where the values are below 1e-3 or at least 1e5, whole numbers on
//! integer axes (generations). Legends sit in a strip of their own beside
//! the plot, so they never hide data. Text is drawn with the DejaVu Sans
//! font bundled in `assets/` (its licence beside it), so plots need no
//! system fonts.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

mod lines;
mod scatter;
pub(crate) use lines::*;
pub(crate) use scatter::*;

static FONT: Once = Once::new();

fn ensure_font() {
    FONT.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../../assets/DejaVuSans.ttf");
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, bytes);
    });
}

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// The whole picture of a plot.
type Canvas<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// Draws a `size` picture in memory (`draw` paints it) and writes it to
/// `path` as a PNG: a write that fails (a full disk) is named by the
/// operating system's error, "No space left on device (os error 28)".
fn png_file(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(Canvas) -> Result<(), String>,
) -> Result<(), String> {
    let mut pixels = vec![255u8; size.0 as usize * size.1 as usize * 3];
    draw(BitMapBackend::with_buffer(&mut pixels, size).into_drawing_area())?;
    write_png(path, size, &pixels)
}

/// Writes RGB pixels, row by row, to `path` as an 8-bit PNG.
fn write_png(path: &Path, (w, h): (u32, u32), pixels: &[u8]) -> Result<(), String> {
    use std::io::Write;
    let io = |e: std::io::Error| e.to_string();
    let encoding = |e: png::EncodingError| e.to_string();
    let mut file = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    let mut encoder = png::Encoder::new(&mut file, w, h);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(encoding)?;
    writer.write_image_data(pixels).map_err(encoding)?;
    writer.finish().map_err(encoding)?;
    file.flush().map_err(io)
}

/// The range of the finite values, padded by 5 % (a unit around a single
/// value; 0 … 1 when there is none).
pub(crate) fn range_of(v: impl Iterator<Item = f64>) -> (f64, f64) {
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

/// An axis: its range, tick positions and label format.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct AxisTicks {
    pub lo: f64,
    pub hi: f64,
    pub ticks: Vec<f64>,
    /// Digits after the point (of the mantissa, when scientific).
    pub decimals: usize,
    pub scientific: bool,
    /// A decade axis: positions are log10 of the values, labels the values.
    pub log: bool,
}

impl AxisTicks {
    /// Ticks for the range lo … hi (about six), 1-2-5 steps; whole steps on
    /// an integer axis.
    pub fn new(lo: f64, hi: f64, integer: bool) -> AxisTicks {
        let span = (hi - lo).abs().max(f64::MIN_POSITIVE);
        let raw = span / 6.0;
        let mag = 10f64.powf(raw.log10().floor());
        let mut step = [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|m| m * mag)
            .find(|s| *s >= raw)
            .unwrap_or(10.0 * mag);
        if integer {
            step = step.max(1.0).round();
        }
        let first = (lo / step).ceil() as i64;
        let last = (hi / step).floor() as i64;
        let ticks: Vec<f64> = (first..=last).map(|k| k as f64 * step).collect();
        let big = lo.abs().max(hi.abs());
        let scientific = !integer && !(1e-3..1e5).contains(&big) && big > 0.0;
        let decimals = if integer {
            0
        } else if scientific {
            // Enough mantissa digits to tell neighbouring ticks apart.
            ((big.log10().floor() - step.log10().floor()).max(0.0) as usize).min(6)
        } else {
            ((-step.log10().floor()).max(0.0) as usize).min(9)
        };
        AxisTicks {
            lo,
            hi,
            ticks,
            decimals,
            scientific,
            log: false,
        }
    }

    /// A decade axis over log10 positions `lo` … `hi`: ticks at 1 × 10^k,
    /// and at 2 and 5 × 10^k where the range spans less than three
    /// decades.
    pub(crate) fn log(lo: f64, hi: f64) -> AxisTicks {
        let (a, b) = (lo.floor() as i64, hi.ceil() as i64);
        let fine = hi - lo < 3.0;
        let mut ticks = Vec::new();
        for k in a..=b {
            for m in [1.0f64, 2.0, 5.0] {
                if m > 1.0 && !fine {
                    continue;
                }
                let t = k as f64 + m.log10();
                if t >= lo - 1e-9 && t <= hi + 1e-9 {
                    ticks.push(t);
                }
            }
        }
        AxisTicks {
            lo,
            hi,
            ticks,
            decimals: 0,
            scientific: false,
            log: true,
        }
    }

    /// The label of a value (of a position, on a decade axis).
    pub(crate) fn label(&self, v: f64) -> String {
        if self.log {
            let value = 10f64.powf(v);
            let k = (v + 1e-9).floor();
            let mantissa = (value / 10f64.powf(k)).round();
            return if (-3.0..5.0).contains(&k) {
                format!("{:.*}", (-k).max(0.0) as usize, mantissa * 10f64.powf(k))
            } else {
                format!("{mantissa}e{k}")
            };
        }
        let v = if v.abs() < 1e-12 * (self.hi - self.lo).abs() {
            0.0
        } else {
            v
        };
        if v == 0.0 {
            "0".into()
        } else if self.scientific {
            format!("{:.*e}", self.decimals, v)
        } else {
            format!("{:.*}", self.decimals, v)
        }
    }
}

/// A linear f64 axis with exactly the ticks of an [`AxisTicks`].
#[derive(Clone, Debug)]
struct Coord {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl Ranged for Coord {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        if self.hi == self.lo {
            return (limit.0 + limit.1) / 2;
        }
        let t = ((v - self.lo) / (self.hi - self.lo)).clamp(-10.0, 10.0);
        limit.0 + ((limit.1 - limit.0) as f64 * t).round() as i32
    }

    fn key_points<Hint: plotters::coord::ranged1d::KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

fn coord(a: &AxisTicks) -> Coord {
    Coord {
        lo: a.lo,
        hi: a.hi,
        ticks: a.ticks.clone(),
    }
}

/// Series colours, distinguishable and printable.
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Which grid lines a chart draws.
#[derive(Clone, Copy, PartialEq)]
enum Grid {
    /// At the ticks only.
    Ticks,
    /// At the ticks and between them.
    Fine,
    /// None.
    Off,
}

/// A chart on `area` with the axes of `xa` and `ya`: their ticks and
/// labels, the axis descriptions and the grid.
#[allow(clippy::too_many_arguments)]
fn ticked_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    caption: Option<(&str, u32)>,
    margin: u32,
    y_label_area: u32,
    xa: &AxisTicks,
    ya: &AxisTicks,
    x_desc: &str,
    y_desc: &str,
    grid: Grid,
) -> Result<ChartContext<'a, DB, plotters::coord::cartesian::Cartesian2d<Coord, Coord>>, String>
where
    DB::ErrorType: 'static,
{
    let mut builder = ChartBuilder::on(area);
    if let Some((text, size)) = caption {
        builder.caption(text, ("sans-serif", size));
    }
    let mut chart = builder
        .margin(margin)
        .x_label_area_size(46)
        .y_label_area_size(y_label_area)
        .build_cartesian_2d(coord(xa), coord(ya))
        .map_err(err)?;
    let xf = |v: &f64| xa.label(*v);
    let yf = |v: &f64| ya.label(*v);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .x_label_formatter(&xf)
        .y_label_formatter(&yf)
        .axis_desc_style(("sans-serif", 16))
        .label_style(("sans-serif", 14));
    match grid {
        Grid::Ticks => {
            mesh.light_line_style(WHITE.mix(0.0));
        }
        Grid::Fine => {}
        Grid::Off => {
            mesh.disable_mesh();
        }
    }
    mesh.draw().map_err(err)?;
    Ok(chart)
}

/// A colour of the viridis map, t in [0, 1].
pub(crate) fn viridis(t: f64) -> RGBColor {
    const ANCHORS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (ANCHORS.len() - 1) as f64;
    let i = (x.floor() as usize).min(ANCHORS.len() - 2);
    let f = x - i as f64;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A heat map of values on a grid of cells (`xs` × `ys` cell centres,
/// `values[j * xs.len() + i]` at (`xs[i]`, `ys[j]`); NaN cells grey), with a
/// colour bar. With a reference (the passive value), cells below it are
/// marked with a white dot and the reference is drawn on the colour bar.
#[allow(clippy::too_many_arguments)]
pub(crate) fn heat_map(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    value_desc: &str,
    xs: &[f64],
    ys: &[f64],
    values: &[f64],
    reference: Option<(&str, f64)>,
) -> Result<(), String> {
    ensure_font();
    png_file(path, (980, 790), |root| {
        root.fill(&WHITE).map_err(err)?;
        let (main, note_area) = root.split_vertically(760);
        let (plot_area, bar_area) = main.split_horizontally(780);
        let cells = Cells::new(xs, ys);
        let (xa, ya) = (
            AxisTicks::new(cells.x0, cells.x1, false),
            AxisTicks::new(cells.y0, cells.y1, false),
        );
        let range = value_range(values, reference);
        let mut chart = ticked_chart(
            &plot_area,
            Some((title, 20)),
            14,
            86,
            &xa,
            &ya,
            x_desc,
            y_desc,
            Grid::Off,
        )?;
        chart
            .draw_series(cells.rectangles(values, range))
            .map_err(err)?;
        chart
            .draw_series(cells.dots_below(values, reference))
            .map_err(err)?;
        colour_bar(&bar_area, range, value_desc, reference)?;
        if let Some((name, r)) = reference {
            let note = format!(
                "white dots: below {name} ({}); red line on the colour bar: {name}",
                crate::report::format::num(r)
            );
            note_area
                .draw(&Text::new(note, (90, 6), ("sans-serif", 14).into_font()))
                .map_err(err)?;
        }
        root.present().map_err(err)
    })
}

/// The cells of a heat map: centres, half-widths and the extent of the
/// whole.
struct Cells<'a> {
    xs: &'a [f64],
    ys: &'a [f64],
    hx: f64,
    hy: f64,
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl<'a> Cells<'a> {
    fn new(xs: &'a [f64], ys: &'a [f64]) -> Cells<'a> {
        let half = |v: &[f64]| {
            if v.len() > 1 {
                (v[1] - v[0]).abs() / 2.0
            } else {
                0.5 * v.first().map(|x| x.abs()).unwrap_or(1.0).max(1.0)
            }
        };
        let (hx, hy) = (half(xs), half(ys));
        Cells {
            xs,
            ys,
            hx,
            hy,
            x0: xs.iter().copied().fold(f64::INFINITY, f64::min) - hx,
            x1: xs.iter().copied().fold(f64::NEG_INFINITY, f64::max) + hx,
            y0: ys.iter().copied().fold(f64::INFINITY, f64::min) - hy,
            y1: ys.iter().copied().fold(f64::NEG_INFINITY, f64::max) + hy,
        }
    }

    /// One filled rectangle per cell, coloured by its value on `range`
    /// (grey where not finite).
    fn rectangles(&self, values: &[f64], range: (f64, f64)) -> Vec<Rectangle<(f64, f64)>> {
        let mut out = Vec::with_capacity(values.len());
        for (j, &y) in self.ys.iter().enumerate() {
            for (i, &x) in self.xs.iter().enumerate() {
                let v = values[j * self.xs.len() + i];
                let color = if v.is_finite() {
                    viridis(unit(range, v))
                } else {
                    RGBColor(190, 190, 190)
                };
                out.push(Rectangle::new(
                    [(x - self.hx, y - self.hy), (x + self.hx, y + self.hy)],
                    color.filled(),
                ));
            }
        }
        out
    }

    /// A white dot on the cells below the reference: at most about 40 × 40,
    /// so the map stays readable.
    fn dots_below(
        &self,
        values: &[f64],
        reference: Option<(&str, f64)>,
    ) -> Vec<Circle<(f64, f64), i32>> {
        let Some((_, r)) = reference else {
            return Vec::new();
        };
        let stride_x = self.xs.len().div_ceil(40).max(1);
        let stride_y = self.ys.len().div_ceil(40).max(1);
        let mut out = Vec::new();
        for (j, &y) in self.ys.iter().enumerate() {
            for (i, &x) in self.xs.iter().enumerate() {
                let v = values[j * self.xs.len() + i];
                // The first cell of its centre value on each axis (as
                // the grid's own positions number them).
                let i = self.xs.iter().position(|c| *c == x).unwrap_or(i);
                let j = self.ys.iter().position(|c| *c == y).unwrap_or(j);
                if v.is_finite() && v < r && i % stride_x == 0 && j % stride_y == 0 {
                    out.push(Circle::new((x, y), 2, WHITE.filled()));
                }
            }
        }
        out
    }
}

/// The colour scale: the finite values' range, widened to the reference
/// (always on the colour bar), never empty.
fn value_range(values: &[f64], reference: Option<(&str, f64)>) -> (f64, f64) {
    let mut vlo = f64::INFINITY;
    let mut vhi = f64::NEG_INFINITY;
    for v in values.iter().copied().filter(|v| v.is_finite()) {
        vlo = vlo.min(v);
        vhi = vhi.max(v);
    }
    if !vlo.is_finite() {
        (vlo, vhi) = (0.0, 1.0);
    }
    if let Some((_, r)) = reference.filter(|(_, r)| r.is_finite()) {
        vlo = vlo.min(r);
        vhi = vhi.max(r);
    }
    if vhi <= vlo {
        vhi = vlo + vlo.abs().max(1e-12);
    }
    (vlo, vhi)
}

/// `v` on the colour scale, 0 at its low end and 1 at its high end.
fn unit((vlo, vhi): (f64, f64), v: f64) -> f64 {
    (v - vlo) / (vhi - vlo)
}

/// The colour bar: ticks on its left, its description beside it on the
/// right, the reference as a red line.
fn colour_bar(
    bar_area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    range: (f64, f64),
    value_desc: &str,
    reference: Option<(&str, f64)>,
) -> Result<(), String> {
    let (vlo, vhi) = range;
    let bar_ticks = AxisTicks::new(vlo, vhi, false);
    let mut bar = ChartBuilder::on(bar_area)
        .margin_top(60)
        .margin_bottom(60)
        .margin_right(60)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..1.0, coord(&bar_ticks))
        .map_err(err)?;
    let bf = |v: &f64| bar_ticks.label(*v);
    bar.configure_mesh()
        .disable_x_axis()
        .disable_mesh()
        .y_label_formatter(&bf)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    let steps = 200;
    bar.draw_series((0..steps).map(|k| {
        let a = vlo + (vhi - vlo) * k as f64 / steps as f64;
        let b = vlo + (vhi - vlo) * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], viridis(unit(range, a)).filled())
    }))
    .map_err(err)?;
    let (bw, bh) = bar_area.dim_in_pixel();
    let desc_font = ("sans-serif", 16)
        .into_font()
        .transform(FontTransform::Rotate90);
    let desc_width = bar_area
        .estimate_text_size(value_desc, &("sans-serif", 16).into_text_style(bar_area))
        .map(|(w, _)| w as i32)
        .unwrap_or(0);
    bar_area
        .draw(&Text::new(
            value_desc.to_string(),
            (bw as i32 - 40, (bh as i32 - desc_width) / 2),
            desc_font,
        ))
        .map_err(err)?;
    if let Some((_, r)) = reference {
        if r.is_finite() && r >= vlo && r <= vhi {
            bar.draw_series(std::iter::once(PathElement::new(
                vec![(0.0, r), (1.0, r)],
                RED.stroke_width(3),
            )))
            .map_err(err)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_follow_the_scale_of_the_data() {
        let hv = AxisTicks::new(1.02e-7, 1.31e-7, false);
        assert!(hv.scientific);
        let labels: Vec<String> = hv.ticks.iter().map(|v| hv.label(*v)).collect();
        assert!(labels.len() >= 3, "{labels:?}");
        let mut distinct = labels.clone();
        distinct.dedup();
        assert_eq!(
            distinct.len(),
            labels.len(),
            "every tick differs: {labels:?}"
        );
        assert!(labels.iter().all(|l| l.contains('e')), "{labels:?}");
        let gens = AxisTicks::new(0.5, 10.5, true);
        assert!(
            gens.ticks.iter().all(|t| t.fract() == 0.0),
            "{:?}",
            gens.ticks
        );
        assert!(gens.ticks.iter().all(|t| !gens.label(*t).contains('.')));
        let small = AxisTicks::new(1.5, 2.5, true);
        assert_eq!(small.ticks, vec![2.0]);
        let metres = AxisTicks::new(0.0112, 0.0131, false);
        assert!(!metres.scientific);
        let l: Vec<String> = metres.ticks.iter().map(|v| metres.label(*v)).collect();
        let mut d = l.clone();
        d.dedup();
        assert_eq!(d.len(), l.len(), "{l:?}");
        let kg = AxisTicks::new(-250.0, 5250.0, false);
        assert_eq!(kg.label(1000.0), "1000");
    }

    #[test]
    fn viridis_runs_from_purple_to_yellow() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
    }
}
