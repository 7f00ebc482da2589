//! `isdlab scan`: parameter grids and lists over one or more topologies,
//! on one or many realisations, streamed in batches with bounded memory,
//! checkpointed after every batch, and split into deterministic shards.
//!
//! The points of a scan are numbered 0 … P−1, topology-major: point p is
//! topology p / G at grid point p mod G (the last axis varies fastest).
//! Shard I of N is the contiguous range [⌊(I−1)P/N⌋, ⌊IP/N⌋), so N shards
//! concatenated in order are the whole scan, row for row.
//!
//! Files in the output directory:
//! * `scan.csv`: one row per point (topology, every varied parameter, the
//!   metrics, `diverged`); with Monte Carlo, each metric's mean, standard
//!   deviation and 95 % confidence interval over the realisations that did
//!   not diverge, `realisations` (how many) and `diverged` (how many not);
//! * `samples.csv` (Monte Carlo only): one row per point and realisation;
//! * `scan.json` (written by [`crate::report::scan`]): settings, versions,
//!   backend, wall time, fingerprint;
//! * while running, `scan.csv.partial`, `samples.csv.partial` and
//!   `scan.progress.json`, from which `--resume` continues.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use thiserror::Error;

use crate::config::{Config, ConfigError, SUSPENSION_PARAM_NAMES};
use crate::engine::batch::{BatchEvaluator, LaneResult, RoadCache};
use crate::engine::lane::Lane;
use crate::engine::metrics::{Metrics, METRIC_NAMES};
use crate::engine::EngineError;
use crate::files::write_atomic;
use crate::model::network::{preset, Topology};
use crate::model::suspension::{suspension_param, SuspensionParam};
use crate::studies::montecarlo::{MonteCarlo, Summary};

mod merge;
mod run;
pub use merge::*;
pub use run::*;

/// What can go wrong in a scan.
#[derive(Debug, Error)]
pub enum ScanError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Engine(#[from] EngineError),
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Resume { path: String, message: String },
    #[error("merge: {0}")]
    Merge(String),
    #[error("interrupted after {done} of {total} points; the checkpoint is written")]
    Interrupted { done: u64, total: u64 },
}

impl ScanError {
    /// True for bad input (exit status 2), false for a failure of the
    /// machine or backend (exit status 1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            ScanError::Config(_) | ScanError::Resume { .. } | ScanError::Merge(_) => true,
            ScanError::Engine(e) => matches!(
                e,
                EngineError::Config(_)
                    | EngineError::Network { .. }
                    | EngineError::NetworkNotFinite { .. }
                    | EngineError::NetworkOrder { .. }
                    | EngineError::Road(_)
            ),
            ScanError::Io { .. } | ScanError::Interrupted { .. } => false,
        }
    }
}

impl From<crate::files::WriteError> for ScanError {
    fn from(e: crate::files::WriteError) -> ScanError {
        ScanError::Io {
            path: e.path,
            source: e.source,
        }
    }
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> ScanError + '_ {
    move |source| ScanError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn bad(field: &str, message: impl Into<String>) -> ScanError {
    ScanError::Config(ConfigError::Invalid {
        field: field.into(),
        message: message.into(),
    })
}

/// Most points of one scan (all shards together).
pub const MAX_POINTS: u64 = 1_000_000_000_000;
/// Most values on one grid axis.
pub const MAX_AXIS_POINTS: usize = 10_000_000;

/// One axis of a grid: the parameters it sets (several for the inertance
/// sweep, b_f = b_r) and its values.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Axis {
    /// The axis's name in plots: a parameter name, or "inertance".
    pub label: String,
    pub params: Vec<String>,
    /// Linear from `start` to `end`, both included, `count` values.
    pub start: f64,
    pub end: f64,
    pub count: usize,
}

impl Axis {
    /// Parses `START:END:COUNT` (COUNT ≥ 1; one value is START).
    pub fn parse(label: &str, params: &[&str], text: &str, flag: &str) -> Result<Axis, ScanError> {
        let parts: Vec<&str> = text.split(':').map(str::trim).collect();
        if parts.len() != 3 {
            return Err(bad(
                flag,
                format!("'{text}' is not START:END:COUNT (e.g. 0:5000:51)"),
            ));
        }
        let max = crate::model::suspension::ELEMENT_VALUE_MAX;
        let num = |s: &str| {
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && (0.0..=max).contains(v))
                .ok_or_else(|| {
                    bad(
                        flag,
                        format!("'{s}' in '{text}' is out of range: allowed 0 to {max}"),
                    )
                })
        };
        let (start, end) = (num(parts[0])?, num(parts[1])?);
        let count: usize = parts[2]
            .parse()
            .ok()
            .filter(|&n| (1..=MAX_AXIS_POINTS).contains(&n))
            .ok_or_else(|| {
                bad(
                    flag,
                    format!(
                        "count '{}' in '{text}' is out of range: allowed 1 to {MAX_AXIS_POINTS}",
                        parts[2]
                    ),
                )
            })?;
        for p in params {
            if suspension_param(p).is_none() {
                return Err(bad(
                    flag,
                    format!(
                        "unknown parameter '{p}'; allowed: {}",
                        SUSPENSION_PARAM_NAMES.join(", ")
                    ),
                ));
            }
        }
        Ok(Axis {
            label: label.into(),
            params: params.iter().map(|p| p.to_string()).collect(),
            start,
            end,
            count,
        })
    }

    /// Value `i` (0 ≤ i < count).
    pub fn value(&self, i: usize) -> f64 {
        if self.count == 1 {
            self.start
        } else {
            self.start + (self.end - self.start) * (i as f64) / ((self.count - 1) as f64)
        }
    }
}

/// The parameter sets of a scan (per topology).
#[derive(Clone, Debug, PartialEq)]
pub enum Points {
    /// The cartesian product of the axes.
    Grid(Vec<Axis>),
    /// Rows of values for the named parameters (`--points FILE.csv`).
    List {
        file: String,
        params: Vec<String>,
        rows: Vec<Vec<f64>>,
    },
}

impl Points {
    /// The inertance sweep: b_f = b_r on one axis.
    pub fn inertance(text: &str) -> Result<Points, ScanError> {
        Ok(Points::Grid(vec![Axis::parse(
            "inertance",
            &["bf", "br"],
            text,
            "--inertance",
        )?]))
    }

    /// `--grid bf=0:5000:101,br=0:5000:101`.
    pub fn grid(text: &str) -> Result<Points, ScanError> {
        let mut axes = Vec::new();
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (name, range) = part
                .split_once('=')
                .ok_or_else(|| bad("--grid", format!("'{part}' is not NAME=START:END:COUNT")))?;
            let name = name.trim();
            if axes
                .iter()
                .any(|a: &Axis| a.params.iter().any(|p| p == name))
            {
                return Err(bad("--grid", format!("'{name}' is given twice")));
            }
            axes.push(Axis::parse(name, &[name], range, "--grid")?);
        }
        if axes.is_empty() {
            return Err(bad("--grid", "no axis given"));
        }
        Ok(Points::Grid(axes))
    }

    /// `--points FILE.csv`: a header of parameter names, then one row of
    /// values per parameter set.
    pub fn from_csv(path: &Path) -> Result<Points, ScanError> {
        let file = path.display().to_string();
        let f = File::open(path).map_err(|e| {
            ScanError::Config(ConfigError::Io {
                path: format!("--points {file}"),
                message: e.to_string(),
            })
        })?;
        let mut lines = BufReader::new(f).lines();
        let header = lines
            .next()
            .transpose()
            .map_err(io(path))?
            .ok_or_else(|| bad("--points", format!("{file} is empty")))?;
        let params: Vec<String> = header
            .trim_start_matches('\u{feff}')
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        for (i, p) in params.iter().enumerate() {
            if suspension_param(p).is_none() {
                return Err(bad(
                    "--points",
                    format!(
                        "{file}: column {} '{p}' is not a parameter; allowed: {}",
                        i + 1,
                        SUSPENSION_PARAM_NAMES.join(", ")
                    ),
                ));
            }
            if params[..i].contains(p) {
                return Err(bad(
                    "--points",
                    format!("{file}: column '{p}' is given twice"),
                ));
            }
        }
        let mut rows = Vec::new();
        for (n, line) in lines.enumerate() {
            let line = line.map_err(io(path))?;
            if line.trim().is_empty() {
                continue;
            }
            let values: Vec<f64> = line
                .split(',')
                .map(|s| s.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| {
                    bad(
                        "--points",
                        format!("{file} line {}: '{line}' is not a row of numbers", n + 2),
                    )
                })?;
            if values.len() != params.len() {
                return Err(bad(
                    "--points",
                    format!(
                        "{file} line {}: {} values for {} columns",
                        n + 2,
                        values.len(),
                        params.len()
                    ),
                ));
            }
            for (p, v) in params.iter().zip(&values) {
                crate::validate::check_range(&format!("{file} line {} {p}", n + 2), *v, 0.0, 1e7)?;
            }
            rows.push(values);
        }
        if rows.is_empty() {
            return Err(bad("--points", format!("{file} has no rows")));
        }
        Ok(Points::List { file, params, rows })
    }

    /// Parameter sets per topology.
    pub fn len(&self) -> u64 {
        match self {
            Points::Grid(axes) => axes
                .iter()
                .try_fold(1u64, |n, a| n.checked_mul(a.count as u64))
                .unwrap_or(u64::MAX),
            Points::List { rows, .. } => rows.len() as u64,
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The varied parameters, in column order.
    pub fn columns(&self) -> Vec<String> {
        match self {
            Points::Grid(axes) => axes.iter().flat_map(|a| a.params.clone()).collect(),
            Points::List { params, .. } => params.clone(),
        }
    }

    /// The values of parameter set `g`, in column order.
    pub fn values(&self, g: u64) -> Vec<f64> {
        match self {
            Points::Grid(axes) => {
                let mut idx = vec![0usize; axes.len()];
                let mut rest = g;
                for (k, a) in axes.iter().enumerate().rev() {
                    idx[k] = (rest % a.count as u64) as usize;
                    rest /= a.count as u64;
                }
                axes.iter()
                    .zip(idx)
                    .flat_map(|(a, i)| std::iter::repeat_n(a.value(i), a.params.len()))
                    .collect()
            }
            Points::List { rows, .. } => rows[g as usize].clone(),
        }
    }

    /// A description for scan.json.
    pub fn to_json(&self) -> Value {
        match self {
            Points::Grid(axes) => json!({"kind": "grid", "axes": axes}),
            Points::List { file, params, rows } => {
                json!({"kind": "points", "file": file, "params": params, "count": rows.len()})
            }
        }
    }
}

/// Which part of the scan this run evaluates (1-based, as on the command
/// line and in `$SLURM_ARRAY_TASK_ID`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// Parses `I/N`, 1 ≤ I ≤ N ≤ 1 000 000.
    pub fn parse(text: &str) -> Result<Shard, ScanError> {
        let err = || {
            bad(
                "--shard",
                format!("'{text}' is out of range: allowed I/N with 1 ≤ I ≤ N ≤ 1000000"),
            )
        };
        let (i, n) = text.split_once('/').ok_or_else(err)?;
        let index: u64 = i.trim().parse().map_err(|_| err())?;
        let count: u64 = n.trim().parse().map_err(|_| err())?;
        if index == 0 || index > count || count > 1_000_000 {
            return Err(err());
        }
        Ok(Shard { index, count })
    }

    /// This shard's points of `total`: [start, end).
    pub fn range(&self, total: u64) -> (u64, u64) {
        let at = |k: u64| ((total as u128 * k as u128) / self.count as u128) as u64;
        (at(self.index - 1), at(self.index))
    }
}

/// A whole scan's definition.
#[derive(Clone, Debug)]
pub struct ScanSpec {
    /// The base configuration (validated).
    pub config: Config,
    pub topologies: Vec<Arc<Topology>>,
    pub points: Points,
    pub mc: MonteCarlo,
    pub shard: Shard,
}

/// The metric columns of scan.csv.
fn metric_columns(statistical: bool) -> Vec<String> {
    let mut cols = Vec::new();
    for (name, _) in METRIC_NAMES {
        if statistical {
            for s in ["mean", "sd", "ci95_low", "ci95_high"] {
                cols.push(format!("{name}_{s}"));
            }
        } else {
            cols.push(name.to_string());
        }
    }
    cols
}

/// A number as CSV text: Rust's shortest round-trip form, empty where not
/// finite.
pub fn csv_number(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// A text field as CSV: quoted when it holds a comma, a quote or a line
/// break.
pub fn csv_text(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

impl ScanSpec {
    /// Checks the spec's sizes.
    pub fn validate(&self) -> Result<(), ScanError> {
        self.config.validate()?;
        self.mc.validate()?;
        if self.topologies.is_empty() {
            return Err(bad("--topology", "no topology given"));
        }
        let total = self.total_points();
        if total == 0 || total > MAX_POINTS {
            return Err(bad(
                "--grid",
                format!("{total} points (topologies × parameter sets) are out of range: allowed 1 to {MAX_POINTS}"),
            ));
        }
        if self.shard.count > total {
            return Err(bad(
                "--shard",
                format!(
                    "{} shards for {total} points: allowed at most one shard per point",
                    self.shard.count
                ),
            ));
        }
        Ok(())
    }

    /// Points of the whole scan: topologies × parameter sets.
    pub fn total_points(&self) -> u64 {
        (self.topologies.len() as u64).saturating_mul(self.points.len())
    }

    /// This run's points.
    pub fn range(&self) -> (u64, u64) {
        self.shard.range(self.total_points())
    }

    /// Everything that fixes the scan's rows, as JSON (the shard left
    /// out, so that every shard of a scan and the unsharded run share it):
    /// the fingerprint's text.
    pub fn identity(&self, backend: &str) -> Value {
        let points = match &self.points {
            // A list is identified by its values, not its file name.
            Points::List { params, rows, .. } => {
                json!({"kind": "points", "params": params, "rows": rows})
            }
            grid => grid.to_json(),
        };
        json!({
            "config": self.config,
            "topologies": self.topologies.iter().map(|t| &t.expression).collect::<Vec<_>>(),
            "points": points,
            "monte_carlo": self.mc,
            "backend": backend,
            "version": env!("CARGO_PKG_VERSION"),
        })
    }

    /// The scan's fingerprint: 16 hex digits of the identity's hash.
    pub fn fingerprint(&self, backend: &str) -> String {
        format!(
            "{:016x}",
            crate::hash::fnv1a(&self.identity(backend).to_string())
        )
    }

    /// The header of scan.csv.
    pub fn header(&self) -> String {
        let mut cols = vec!["topology".to_string()];
        cols.extend(self.points.columns());
        cols.extend(metric_columns(self.mc.is_statistical()));
        if self.mc.is_statistical() {
            cols.push("realisations".into());
        }
        cols.push("diverged".into());
        cols.join(",")
    }

    /// The header of samples.csv (Monte Carlo only).
    pub fn samples_header(&self) -> Option<String> {
        if !self.mc.is_statistical() {
            return None;
        }
        let mut cols = vec!["topology".to_string()];
        cols.extend(self.points.columns());
        cols.push("realisation".into());
        cols.push("road_seed".into());
        cols.extend(self.mc.perturb.iter().map(|p| p.key.clone()));
        cols.extend(METRIC_NAMES.iter().map(|(n, _)| n.to_string()));
        cols.push("diverged".into());
        Some(cols.join(","))
    }
}

/// The results of a run of consecutive points: per point, per realisation.
pub struct ChunkResults {
    pub first: u64,
    /// `results[j][r]`: point first + j, realisation r.
    pub results: Vec<Vec<LaneResult>>,
    /// Per realisation, the values drawn for the perturbed keys.
    pub drawn: Vec<Vec<f64>>,
}

/// The lane of point `p` on a realisation (its road seed and its
/// configuration's suspension values, which a perturbation may change;
/// the point's own values go on top).
fn lane_of(
    spec: &ScanSpec,
    setters: &[&'static SuspensionParam],
    p: u64,
    road_seed: u64,
    base: &crate::model::suspension::SuspensionParams,
) -> Lane {
    let g = spec.points.len();
    let topology = spec.topologies[(p / g) as usize].clone();
    let mut params = *base;
    for (param, v) in setters.iter().zip(spec.points.values(p % g)) {
        param.assign(&mut params, v);
    }
    Lane {
        topology,
        params,
        road_seed,
    }
}

/// Evaluates points [first, end) on every realisation: one batch when
/// nothing is perturbed (the realisations differ only by road), else one
/// batch per realisation (each has its own configuration).
pub fn evaluate_points(
    spec: &ScanSpec,
    backend: &mut dyn BatchEvaluator,
    first: u64,
    end: u64,
) -> Result<ChunkResults, ScanError> {
    let setters: Vec<&'static SuspensionParam> = spec
        .points
        .columns()
        .iter()
        .map(|c| suspension_param(c).expect("checked when parsed"))
        .collect();
    let n = (end - first) as usize;
    let roads = spec.mc.roads;
    let mut results = vec![Vec::with_capacity(roads); n];
    let mut drawn = Vec::with_capacity(roads);
    if spec.mc.perturb.is_empty() {
        // Realisations in groups of at most the road cache's capacity, so
        // a batch never holds more roads than that.
        let group = RoadCache::CAPACITY;
        for r0 in (0..roads).step_by(group) {
            let r1 = (r0 + group).min(roads);
            let mut lanes = Vec::with_capacity(n * (r1 - r0));
            for p in first..end {
                for r in r0..r1 {
                    let seed = spec.mc.road_seed_base.wrapping_add(r as u64);
                    lanes.push(lane_of(spec, &setters, p, seed, &spec.config.suspension));
                }
            }
            let out = backend.evaluate(&spec.config, &lanes)?;
            for (k, res) in out.into_iter().enumerate() {
                results[k / (r1 - r0)].push(res);
            }
        }
        drawn.resize(roads, Vec::new());
    } else {
        for r in 0..roads {
            let real = spec.mc.realisation(&spec.config, r)?;
            let lanes: Vec<Lane> = (first..end)
                .map(|p| lane_of(spec, &setters, p, real.road_seed, &real.config.suspension))
                .collect();
            let out = backend.evaluate(&real.config, &lanes)?;
            for (j, res) in out.into_iter().enumerate() {
                results[j].push(res);
            }
            drawn.push(real.drawn);
        }
    }
    Ok(ChunkResults {
        first,
        results,
        drawn,
    })
}

/// Per-metric summaries of one point's realisations (diverged ones left
/// out).
pub fn summarise(results: &[LaneResult]) -> Vec<Summary> {
    (0..METRIC_NAMES.len())
        .map(|k| {
            Summary::of(
                results
                    .iter()
                    .filter(|r| !r.diverged)
                    .map(|r| r.metrics.to_array()[k]),
            )
        })
        .collect()
}

impl ChunkResults {
    /// The rows of scan.csv and samples.csv for this chunk.
    pub fn rows(&self, spec: &ScanSpec) -> (String, String) {
        let g = spec.points.len();
        let statistical = spec.mc.is_statistical();
        let mut scan = String::new();
        let mut samples = String::new();
        for (j, per_real) in self.results.iter().enumerate() {
            let p = self.first + j as u64;
            let mut lead = vec![csv_text(&spec.topologies[(p / g) as usize].name)];
            lead.extend(spec.points.values(p % g).into_iter().map(csv_number));
            let mut cols = lead.clone();
            if statistical {
                for s in summarise(per_real) {
                    cols.extend([s.mean, s.sd, s.ci95_low, s.ci95_high].map(csv_number));
                }
                let diverged = per_real.iter().filter(|r| r.diverged).count();
                cols.push((per_real.len() - diverged).to_string());
                cols.push(diverged.to_string());
                for (r, res) in per_real.iter().enumerate() {
                    let mut row = lead.clone();
                    row.push(r.to_string());
                    row.push(spec.mc.road_seed_base.wrapping_add(r as u64).to_string());
                    row.extend(self.drawn[r].iter().map(|v| csv_number(*v)));
                    row.extend(res.metrics.to_array().map(csv_number));
                    row.push((res.diverged as u8).to_string());
                    samples.push_str(&row.join(","));
                    samples.push('\n');
                }
            } else {
                let res = &per_real[0];
                cols.extend(res.metrics.to_array().map(csv_number));
                cols.push((res.diverged as u8).to_string());
            }
            scan.push_str(&cols.join(","));
            scan.push('\n');
        }
        (scan, samples)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_points_in_order() {
        for total in [1u64, 7, 100, 1_000_003] {
            for n in [1u64, 2, 3, 7] {
                if n > total {
                    continue;
                }
                let mut next = 0;
                for i in 1..=n {
                    let (a, b) = Shard { index: i, count: n }.range(total);
                    assert_eq!(a, next, "total {total}, shard {i}/{n}");
                    assert!(b >= a);
                    next = b;
                }
                assert_eq!(next, total);
            }
        }
        assert!(Shard::parse("0/3").is_err());
        assert!(Shard::parse("4/3").is_err());
        assert!(Shard::parse("x").is_err());
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
    }

    #[test]
    fn grid_points_run_over_the_last_axis_fastest() {
        let p = Points::grid("bf=0:100:3,cf=1000:2000:2").unwrap();
        assert_eq!(p.len(), 6);
        assert_eq!(p.columns(), ["bf", "cf"]);
        assert_eq!(p.values(0), [0.0, 1000.0]);
        assert_eq!(p.values(1), [0.0, 2000.0]);
        assert_eq!(p.values(5), [100.0, 2000.0]);
        let s = Points::inertance("0:5000:51").unwrap();
        assert_eq!(s.columns(), ["bf", "br"]);
        assert_eq!(s.values(50), [5000.0, 5000.0]);
        assert_eq!(s.values(1), [100.0, 100.0]);
    }

    #[test]
    fn bad_axes_name_the_flag_and_the_allowed_form() {
        for (text, needle) in [
            ("bf=0:1", "START:END:COUNT"),
            ("bf=0:1:0", "allowed 1 to"),
            ("zz=0:1:2", "unknown parameter 'zz'"),
            ("bf=0:1:2,bf=0:1:2", "given twice"),
            ("bf=-1:1:2", "allowed 0 to"),
            ("bf", "NAME=START:END:COUNT"),
        ] {
            let err = Points::grid(text).unwrap_err().to_string();
            assert!(
                err.contains("--grid") && err.contains(needle),
                "{text}: {err}"
            );
        }
    }

    #[test]
    fn csv_fields_are_quoted_only_when_needed() {
        assert_eq!(csv_text("L4"), "L4");
        assert_eq!(csv_text("K | (b, c)"), "\"K | (b, c)\"");
        assert_eq!(csv_number(f64::NAN), "");
        assert_eq!(csv_number(0.1), "0.1");
    }
}
