//! The report of a scan, drawn from its `scan.csv` and the settings of its
//! `scan.json` alone, so that a single run and a merge of shards write the
//! same files:
//! * an inertance sweep or any one-axis grid: one PNG per metric with one
//!   line per topology against the axis (the study's figures 5–9), the
//!   passive suspension dashed when it is not among the topologies;
//! * a two-axis grid: a heat map per metric (and topology), the cells that
//!   improve on the passive value marked;
//! * a summary per topology and metric: the best point, its change against
//!   passive, and the axis range over which it improves on passive.
//!
//! Rows are read one at a time and binned (at most 2000 bins on one axis,
//! 200 × 200 on two), so memory stays bounded for any grid.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

use serde_json::{json, Value};

use crate::engine::metrics::{METRICS, METRIC_NAMES};
use crate::files::FileSet;
use crate::model::suspension::suspension_param;
use crate::report::plots::{heat_map, panels_plot, Panel, Series, YAxis};
use crate::studies::scan::{Axis, ScanError, ScanRecord, ScanSpec, Shard, SCAN_CSV, SCAN_JSON};

/// Splits one CSV line into fields (double-quoted fields may hold commas).
pub fn split_csv(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            (c, _) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// One axis of the grid as scan.json describes it.
#[derive(Clone, Debug)]
struct AxisInfo {
    label: String,
    first_param: String,
    start: f64,
    end: f64,
    count: usize,
}

fn axis_info(a: &Axis) -> AxisInfo {
    AxisInfo {
        label: a.label.clone(),
        first_param: a.params.first().cloned().unwrap_or_default(),
        start: a.start,
        end: a.end,
        count: a.count,
    }
}

fn axis_desc(a: &AxisInfo) -> String {
    if a.label == "inertance" {
        "inertance b_f = b_r (kg)".into()
    } else {
        let unit = suspension_param(&a.first_param)
            .map(|p| p.unit)
            .unwrap_or("");
        format!("{} ({unit})", a.label)
    }
}

fn metric_desc(k: usize, statistical: bool, roads: u64) -> String {
    let label = METRICS[k].label_with_unit();
    if statistical {
        format!("{label}, mean over {roads} roads")
    } else {
        label
    }
}

/// How far a change may go and stay on the change panel's scale, %.
const SENSIBLE_CHANGE_PCT: f64 = 50.0;

/// The change panel's range, %: the span of the changes within ±50 % of
/// the networks whose median change lies within ±50 % (at least ±5 %,
/// padded by a tenth). Everything beyond it is clipped to it and marked:
/// the networks that leave it, and the single points of the others that do
/// (a network that degenerates at one end of the axis).
fn change_range(changes: &[Vec<(f64, f64)>]) -> (f64, f64) {
    let (mut lo, mut hi) = (-5.0f64, 5.0f64);
    for c in changes {
        let mut values: Vec<f64> = c.iter().map(|p| p.1).filter(|v| v.is_finite()).collect();
        if values.is_empty() {
            continue;
        }
        values.sort_by(f64::total_cmp);
        if values[values.len() / 2].abs() > SENSIBLE_CHANGE_PCT {
            continue;
        }
        for v in values
            .into_iter()
            .filter(|v| v.abs() <= SENSIBLE_CHANGE_PCT)
        {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    let pad = 0.1 * (hi - lo);
    (lo - pad, hi + pad)
}

/// The panels of one metric of a sweep: its value against the axis (the
/// passive reference dashed black on top; with realisations, the mean and
/// its 95 % band) and, for a lower-is-better metric, its change against
/// passive in % (clipped to [`change_range`]).
#[allow(clippy::too_many_arguments)]
fn sweep_panels(
    order: &[String],
    bins: &BTreeMap<String, Bins>,
    xs: &[f64],
    k: usize,
    passive: f64,
    statistical: bool,
    roads: u64,
    a: &AxisInfo,
) -> Vec<Panel> {
    let present: Vec<(&String, &Bins)> = order
        .iter()
        .filter_map(|t| bins.get(t).map(|b| (t, b)))
        .collect();
    let line = |b: &Bins| -> Vec<(f64, f64)> {
        xs.iter()
            .enumerate()
            .map(|(i, x)| (*x, b.mean(i, k)))
            .collect()
    };
    let mut series: Vec<Series> = present
        .iter()
        .map(|(t, b)| Series {
            name: t.to_string(),
            points: line(b),
            dashed: t.as_str() == "passive",
            band: xs
                .iter()
                .enumerate()
                .filter_map(|(i, x)| b.interval(i, k).map(|(lo, hi)| (*x, lo, hi)))
                .collect(),
        })
        .collect();
    let ends = (xs[0], *xs.last().unwrap_or(&xs[0]));
    if !order.iter().any(|t| t == "passive") && passive.is_finite() {
        series.push(Series {
            name: "passive".into(),
            points: vec![(ends.0, passive), (ends.1, passive)],
            dashed: true,
            ..Series::default()
        });
    }
    let mut panels = vec![Panel {
        title: METRICS[k].label.to_string(),
        x_desc: axis_desc(a),
        y_desc: metric_desc(k, statistical, roads),
        series,
        ..Panel::default()
    }];
    if METRICS[k].lower_is_better && passive.is_finite() && passive != 0.0 {
        let mut changes: Vec<Series> = present
            .iter()
            .filter(|(t, _)| t.as_str() != "passive")
            .map(|(t, b)| Series {
                name: t.to_string(),
                points: line(b)
                    .into_iter()
                    .map(|(x, v)| (x, 100.0 * (v / passive - 1.0)))
                    .collect(),
                ..Series::default()
            })
            .collect();
        let range = change_range(&changes.iter().map(|s| s.points.clone()).collect::<Vec<_>>());
        // Passive in the legend's place of the first panel, at 0 %.
        let at = present
            .iter()
            .position(|(t, _)| t.as_str() == "passive")
            .unwrap_or(changes.len());
        changes.insert(
            at.min(changes.len()),
            Series {
                name: "passive".into(),
                points: vec![(ends.0, 0.0), (ends.1, 0.0)],
                dashed: true,
                ..Series::default()
            },
        );
        panels.push(Panel {
            title: format!("{} against passive", METRICS[k].label),
            x_desc: axis_desc(a),
            y_desc: if statistical {
                format!("change of the mean over {roads} roads (%)")
            } else {
                "change against passive (%)".into()
            },
            series: changes,
            y_axis: YAxis::Clip(range.0, range.1),
        });
    }
    panels
}

/// A file-name-safe form of a topology name.
fn safe(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

/// Per topology, per bin: sums and counts of every metric (of its mean
/// over the realisations, in a statistical scan) and of its 95 % interval's
/// bounds.
struct Bins {
    nx: usize,
    sums: Vec<[f64; METRIC_NAMES.len()]>,
    counts: Vec<[u32; METRIC_NAMES.len()]>,
    /// Sums of the interval's low and high bounds (statistical scans).
    ci: Vec<[(f64, f64); METRIC_NAMES.len()]>,
    ci_counts: Vec<[u32; METRIC_NAMES.len()]>,
}

impl Bins {
    fn new(nx: usize, ny: usize) -> Bins {
        Bins {
            nx,
            sums: vec![[0.0; METRIC_NAMES.len()]; nx * ny],
            counts: vec![[0; METRIC_NAMES.len()]; nx * ny],
            ci: vec![[(0.0, 0.0); METRIC_NAMES.len()]; nx * ny],
            ci_counts: vec![[0; METRIC_NAMES.len()]; nx * ny],
        }
    }

    fn mean(&self, cell: usize, k: usize) -> f64 {
        if self.counts[cell][k] == 0 {
            f64::NAN
        } else {
            self.sums[cell][k] / self.counts[cell][k] as f64
        }
    }

    /// The bin's mean 95 % interval, where the scan has one.
    fn interval(&self, cell: usize, k: usize) -> Option<(f64, f64)> {
        let n = self.ci_counts[cell][k];
        (n > 0).then(|| {
            let (lo, hi) = self.ci[cell][k];
            (lo / n as f64, hi / n as f64)
        })
    }
}

fn bin_of(a: &AxisInfo, bins: usize, v: f64) -> usize {
    if a.count <= 1 || a.end == a.start {
        return 0;
    }
    let i = ((v - a.start) / (a.end - a.start) * (a.count - 1) as f64).round();
    let i = (i.max(0.0) as usize).min(a.count - 1);
    i * bins / a.count
}

fn bin_centre(a: &AxisInfo, bins: usize, b: usize) -> f64 {
    // The mean grid index of the bin, mapped back to the axis.
    let lo = (b * a.count).div_ceil(bins);
    let hi = ((b + 1) * a.count).div_ceil(bins).max(lo + 1) - 1;
    let i = 0.5 * (lo + hi) as f64;
    if a.count <= 1 {
        a.start
    } else {
        a.start + (a.end - a.start) * i / (a.count - 1) as f64
    }
}

/// Where the set's scan.csv is until it is committed (a finished file of
/// `dir` where the set does not hold it).
fn rows_path(dir: &Path, set: &FileSet) -> std::path::PathBuf {
    set.staged_path(SCAN_CSV)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| dir.join(SCAN_CSV))
}

/// Reads scan.csv (at `path`) once into the bins of every topology.
fn read_bins(
    path: &Path,
    axes: &[AxisInfo],
    shape: (usize, usize),
    statistical: bool,
) -> Result<BTreeMap<String, Bins>, ScanError> {
    let f = File::open(path).map_err(|source| ScanError::Io {
        path: path.display().to_string(),
        source,
    })?;
    let mut lines = BufReader::new(f).lines();
    let header = match lines.next() {
        Some(h) => h.map_err(|source| ScanError::Io {
            path: path.display().to_string(),
            source,
        })?,
        None => return Ok(BTreeMap::new()),
    };
    let cols = split_csv(&header);
    let index = |name: &str| cols.iter().position(|c| c == name);
    let axis_cols: Vec<usize> = axes.iter().filter_map(|a| index(&a.first_param)).collect();
    let metric_cols: Vec<Option<usize>> = METRIC_NAMES
        .iter()
        .map(|(n, _)| {
            if statistical {
                index(&format!("{n}_mean"))
            } else {
                index(n)
            }
        })
        .collect();
    let ci_cols: Vec<Option<(usize, usize)>> = METRIC_NAMES
        .iter()
        .map(|(n, _)| {
            if statistical {
                index(&format!("{n}_ci95_low")).zip(index(&format!("{n}_ci95_high")))
            } else {
                None
            }
        })
        .collect();
    let mut out: BTreeMap<String, Bins> = BTreeMap::new();
    for line in lines {
        let line = line.map_err(|source| ScanError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let f = split_csv(&line);
        let topology = f.first().cloned().unwrap_or_default();
        let num = |c: usize| f.get(c).and_then(|s| s.parse::<f64>().ok());
        let bx = axis_cols
            .first()
            .and_then(|&c| num(c))
            .map(|v| bin_of(&axes[0], shape.0, v))
            .unwrap_or(0);
        let by = axis_cols
            .get(1)
            .and_then(|&c| num(c))
            .map(|v| bin_of(&axes[1], shape.1, v))
            .unwrap_or(0);
        let bins = out
            .entry(topology)
            .or_insert_with(|| Bins::new(shape.0, shape.1));
        let cell = by * bins.nx + bx;
        for (k, c) in metric_cols.iter().enumerate() {
            if let Some(v) = c.and_then(num).filter(|v| v.is_finite()) {
                bins.sums[cell][k] += v;
                bins.counts[cell][k] += 1;
            }
            if let Some((lo, hi)) = ci_cols[k]
                .and_then(|(a, b)| num(a).zip(num(b)))
                .filter(|(a, b)| a.is_finite() && b.is_finite())
            {
                bins.ci[cell][k].0 += lo;
                bins.ci[cell][k].1 += hi;
                bins.ci_counts[cell][k] += 1;
            }
        }
    }
    Ok(out)
}

/// What the plots and the summary of a scan take from its record.
struct View {
    statistical: bool,
    roads: u64,
    /// Per metric ([`METRIC_NAMES`] order).
    passive: Vec<f64>,
    /// The topologies in the record's order.
    order: Vec<String>,
    /// "manoeuvre, road class", for the titles.
    context: String,
}

impl View {
    fn parts(&self) -> (bool, u64, &[f64], &[String], &str) {
        (
            self.statistical,
            self.roads,
            &self.passive,
            &self.order,
            &self.context,
        )
    }
}

/// Draws the plots and the summary of a finished scan in `dir` into `set`
/// (which holds the scan's rows, read from where it stages them), adds its
/// scan.json (the record with its summary and plots) and commits the set.
/// The topologies keep the record's order.
pub(crate) fn write_report(
    dir: &Path,
    mut set: FileSet,
    mut record: ScanRecord,
) -> Result<ScanRecord, ScanError> {
    let axes: Vec<AxisInfo> = record.axes().iter().map(axis_info).collect();
    let view = View {
        statistical: record.monte_carlo.is_statistical(),
        roads: record.monte_carlo.roads as u64,
        passive: (0..METRIC_NAMES.len())
            .map(|k| record.passive_value(k))
            .collect(),
        order: record.topologies.iter().map(|t| t.name.clone()).collect(),
        context: format!("{}, road {}", record.maneuver, record.road_class),
    };
    // One set: the rows, the plots and scan.json appear together or not
    // at all.
    let (summary, plots) = match axes.as_slice() {
        [a] => sweep_report(dir, &mut set, &view, a)?,
        [ax, ay] => grid_report(dir, &mut set, &view, ax, ay)?,
        _ => (Value::Null, Vec::new()),
    };
    record.summary = Some(summary);
    record.plots = Some(plots);
    set.bytes(SCAN_JSON, record.to_json_text().as_bytes())?;
    set.commit()?;
    Ok(record)
}

/// A one-axis scan: a plot per metric (the value and its change against
/// passive) and the summary of where each topology improves on passive.
fn sweep_report(
    dir: &Path,
    set: &mut FileSet,
    view: &View,
    a: &AxisInfo,
) -> Result<(Value, Vec<String>), ScanError> {
    let (statistical, roads, passive, order, context) = view.parts();
    let axes = [a.clone()];
    let mut plots = Vec::new();
    let nx = a.count.min(2000);
    let bins = read_bins(&rows_path(dir, set), &axes, (nx, 1), statistical)?;
    let xs: Vec<f64> = (0..nx).map(|b| bin_centre(a, nx, b)).collect();
    let mut per_topology = serde_json::Map::new();
    for t in order.iter().filter(|t| bins.contains_key(*t)) {
        let b = &bins[t];
        let mut metrics = serde_json::Map::new();
        for (k, (name, _)) in METRIC_NAMES.iter().enumerate() {
            if !METRICS[k].lower_is_better {
                continue;
            }
            metrics.insert(
                name.to_string(),
                improvement(&xs, |i| b.mean(i, k), passive[k]),
            );
        }
        per_topology.insert(t.clone(), Value::Object(metrics));
    }
    let summary = json!({"axis": a.label, "against": "passive at the base parameters", "topologies": per_topology});
    for (k, (name, _)) in METRIC_NAMES.iter().enumerate() {
        let file = format!("{name}.png");
        let panels = sweep_panels(order, &bins, &xs, k, passive[k], statistical, roads, a);
        let title = format!("{} against {}, {context}", METRICS[k].label, a.label);
        set.drawn(&file, |p| panels_plot(p, &title, &panels, panels.len()))?;
        plots.push(file);
    }
    Ok((summary, plots))
}

/// A two-axis scan: a heat map per metric and topology.
fn grid_report(
    dir: &Path,
    set: &mut FileSet,
    view: &View,
    ax: &AxisInfo,
    ay: &AxisInfo,
) -> Result<(Value, Vec<String>), ScanError> {
    let (statistical, roads, passive, order, context) = view.parts();
    let axes = [ax.clone(), ay.clone()];
    let mut plots = Vec::new();
    let (nx, ny) = (ax.count.min(200), ay.count.min(200));
    let bins = read_bins(&rows_path(dir, set), &axes, (nx, ny), statistical)?;
    let xs: Vec<f64> = (0..nx).map(|b| bin_centre(ax, nx, b)).collect();
    let ys: Vec<f64> = (0..ny).map(|b| bin_centre(ay, ny, b)).collect();
    let several = bins.len() > 1;
    for (ti, t) in order
        .iter()
        .enumerate()
        .filter(|(_, t)| bins.contains_key(*t))
    {
        let b = &bins[t];
        for (k, (name, _)) in METRIC_NAMES.iter().enumerate() {
            let values: Vec<f64> = (0..nx * ny).map(|c| b.mean(c, k)).collect();
            let file = if several {
                // Preset names are safe as they are; an expression
                // gets its place in the list, which cannot collide.
                if safe(t) == *t {
                    format!("{name}_{t}.png")
                } else {
                    format!("{name}_topology{}.png", ti + 1)
                }
            } else {
                format!("{name}.png")
            };
            let title = format!("{t}: {}, {context}", METRICS[k].label);
            let reference = (passive[k].is_finite() && METRICS[k].lower_is_better)
                .then_some(("passive", passive[k]));
            set.drawn(&file, |p| {
                heat_map(
                    p,
                    &title,
                    &axis_desc(ax),
                    &axis_desc(ay),
                    &metric_desc(k, statistical, roads),
                    &xs,
                    &ys,
                    &values,
                    reference,
                )
            })?;
            plots.push(file);
        }
    }
    Ok((Value::Null, plots))
}

/// Where a metric along one axis beats the reference: the best point, its
/// change in %, the intervals of consecutive points that improve on the
/// reference (`improving_intervals`, [from, to] each), their outer ends
/// (`improves_from`, `improves_to`) and the number of improving points.
fn improvement(xs: &[f64], value: impl Fn(usize) -> f64, reference: f64) -> Value {
    let mut best: Option<(f64, f64)> = None;
    let mut intervals: Vec<[f64; 2]> = Vec::new();
    let mut open = false;
    let mut better = 0usize;
    for (i, &x) in xs.iter().enumerate() {
        let v = value(i);
        if v.is_finite() && best.is_none_or(|(_, b)| v < b) {
            best = Some((x, v));
        }
        let improves = v.is_finite() && reference.is_finite() && v < reference;
        if improves {
            better += 1;
            match intervals.last_mut() {
                Some(last) if open => last[1] = x,
                _ => intervals.push([x, x]),
            }
        }
        open = improves;
    }
    let pct = |v: f64| {
        if reference.is_finite() && reference != 0.0 {
            json!(100.0 * (v / reference - 1.0))
        } else {
            Value::Null
        }
    };
    json!({
        "best_at": best.map(|b| b.0),
        "best": best.map(|b| b.1),
        "best_change_pct": best.map(|b| pct(b.1)).unwrap_or(Value::Null),
        "improving_intervals": intervals,
        "improves_from": intervals.first().map(|i| i[0]),
        "improves_to": intervals.last().map(|i| i[1]),
        "improving_points": better,
        "points": xs.len(),
    })
}

/// The line a finished scan ends with: its points (and shard), the
/// realisations, the backend, the wall time `wall` s and its speed, and
/// the directory `out` it wrote.
pub fn run_line(spec: &ScanSpec, backend: &str, wall: f64, out: &Path) -> String {
    let (start, end) = spec.range();
    let points = end - start;
    let shard = if spec.shard == Shard::WHOLE {
        String::new()
    } else {
        format!(" (shard {}/{})", spec.shard.index, spec.shard.count)
    };
    format!(
        "isdlab scan: {points} points{shard} × {} realisation(s) on {backend} in {wall:.2} s ({:.1} points/s); wrote {}",
        spec.mc.roads,
        points as f64 / wall.max(1e-9),
        out.display()
    )
}

/// A readable table of a sweep's summary over the metrics of its
/// `[problem]` (BA, RA, PA, DTL, SWS by default): per topology and metric the best change against passive, where it lies,
/// and every interval of the axis that improves on passive.
pub fn summary_table(record: &ScanRecord) -> String {
    // The metrics the scan's problem judges points by (its objectives,
    // then its other constrained metrics; the seed study's BA, RA, PA,
    // DTL, SWS by default).
    let metrics = crate::studies::goals::Goals::of_config(&record.config)
        .map(|g| g.reported())
        .unwrap_or_default();
    record
        .summary
        .as_ref()
        .map(|s| sweep_summary_table(s, &metrics))
        .unwrap_or_default()
}

/// [`summary_table`] of a sweep's summary (as [`write_report`] makes it),
/// over `metrics`.
fn sweep_summary_table(summary: &Value, metrics: &[&str]) -> String {
    let Some(tops) = summary["topologies"].as_object() else {
        return String::new();
    };
    let axis = summary["axis"].as_str().unwrap_or("");
    // Axis values as the grid states them (500, 1.5).
    let number = |v: f64| format!("{v}");
    let mut s = format!(
        "{:<10} {:<14} {:>12} {:>10}  {axis} intervals that improve on passive\n",
        "topology", "metric", "best change", "at"
    );
    for (t, v) in tops {
        for m in metrics {
            let e = &v[*m];
            let (change, at) = match (e["best_change_pct"].as_f64(), e["best_at"].as_f64()) {
                (Some(p), Some(a)) => (format!("{p:+.1} %"), number(a)),
                _ => ("-".into(), "-".into()),
            };
            let intervals: Vec<String> = e["improving_intervals"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .map(|i| {
                            let (lo, hi) = (
                                i[0].as_f64().unwrap_or(f64::NAN),
                                i[1].as_f64().unwrap_or(f64::NAN),
                            );
                            if lo == hi {
                                number(lo)
                            } else {
                                format!("{}–{}", number(lo), number(hi))
                            }
                        })
                        .collect()
                })
                .unwrap_or_default();
            let improves = if intervals.is_empty() {
                "none".to_string()
            } else {
                intervals.join(", ")
            };
            s.push_str(&format!(
                "{t:<10} {m:<14} {change:>12} {at:>10}  {improves}\n"
            ));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_change_panel_spans_the_sensible_networks_and_clips_the_rest() {
        let line = |v: &[f64]| v.iter().enumerate().map(|(i, v)| (i as f64, *v)).collect();
        // A network within ±20 % but +260 % at one end, one near −3 %, one
        // far off (+1500 %): the range covers −5 … +20 (at least ±5 %),
        // padded by a tenth.
        let (lo, hi) = change_range(&[
            line(&[260.0, 20.0, 10.0, 5.0]),
            line(&[-3.0, -2.0, -1.0, -1.0]),
            line(&[1500.0, 2000.0, 1800.0, 1700.0]),
        ]);
        assert!(
            (lo - (-5.0 - 2.5)).abs() < 1e-9 && (hi - (20.0 + 2.5)).abs() < 1e-9,
            "{lo} {hi}"
        );
    }

    #[test]
    fn csv_lines_split_with_quotes() {
        assert_eq!(split_csv("a,\"b, c\",d"), ["a", "b, c", "d"]);
        assert_eq!(split_csv("\"x\"\"y\",,1"), ["x\"y", "", "1"]);
    }

    #[test]
    fn bins_cover_every_grid_index_once() {
        let a = AxisInfo {
            label: "bf".into(),
            first_param: "bf".into(),
            start: 0.0,
            end: 100.0,
            count: 11,
        };
        for bins in [1usize, 3, 11] {
            let mut seen = vec![0; bins];
            for i in 0..11 {
                seen[bin_of(&a, bins, 10.0 * i as f64)] += 1;
            }
            assert!(seen.iter().all(|&n| n > 0), "{bins}: {seen:?}");
        }
        assert_eq!(bin_centre(&a, 11, 3), 30.0);
    }

    #[test]
    fn the_improving_range_runs_from_the_first_to_the_last_point_below_the_reference() {
        let xs = [0.0, 1.0, 2.0, 3.0, 4.0];
        let v = [1.0, 0.9, 0.8, 0.95, 1.1];
        let e = improvement(&xs, |i| v[i], 1.0);
        assert_eq!(e["best_at"], 2.0);
        assert_eq!(e["improves_from"], 1.0);
        assert_eq!(e["improves_to"], 3.0);
        assert_eq!(e["improving_points"], 3);
        assert_eq!(e["improving_intervals"], json!([[1.0, 3.0]]));
        assert!((e["best_change_pct"].as_f64().unwrap() + 20.0).abs() < 1e-9);
    }

    #[test]
    fn a_gap_splits_the_improving_intervals() {
        // Improves at 1–2 and 4, not at 3 (nor where the value is NaN).
        let xs = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let v = [1.0, 0.9, 0.8, 1.2, 0.95, f64::NAN];
        let e = improvement(&xs, |i| v[i], 1.0);
        assert_eq!(e["improving_intervals"], json!([[1.0, 2.0], [4.0, 4.0]]));
        assert_eq!(
            (e["improves_from"].as_f64(), e["improves_to"].as_f64()),
            (Some(1.0), Some(4.0))
        );
        assert_eq!(e["improving_points"], 3);
        let table = sweep_summary_table(
            &json!({"axis": "inertance", "topologies": {"L1": {"sws_rms": e}}}),
            &["sws_rms"],
        );
        assert!(table.contains("1–2, 4"), "{table}");
    }
}
