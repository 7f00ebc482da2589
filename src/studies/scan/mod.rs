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
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use thiserror::Error;

use crate::config::{Config, ConfigError, SuspensionParams};
use crate::engine::batch::{BatchEvaluator, LaneResult};
use crate::engine::lane::Lane;
use crate::engine::metrics::{Metrics, METRIC_NAMES};
use crate::engine::EngineError;
use crate::files::{write_atomic, FileSet};
use crate::hash::Fnv1a;
use crate::model::network::Topology;
use crate::model::suspension::{suspension_param, SuspensionParam};
use crate::studies::design::{Conditions, DesignIds};
use crate::studies::ensemble::{summarise, Ensemble, EnsembleError};
use crate::studies::montecarlo::MonteCarlo;

mod merge;
mod points;
mod run;
pub(crate) use merge::*;
pub use points::*;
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
    /// A point whose values give a lane the engine cannot simulate.
    #[error("{point}: {message}; nothing was computed")]
    Point { point: String, message: String },
    /// Something other than a regular file where a partial file goes.
    #[error(
        "{path} is {kind}, not a file of isdlab's: remove it (isdlab writes nothing through it)"
    )]
    NotAFile { path: String, kind: &'static str },
    #[error("merge: {0}")]
    Merge(String),
    #[error("interrupted after {done} of {total} points; the checkpoint is written")]
    Interrupted { done: u64, total: u64 },
}

impl From<EnsembleError> for ScanError {
    fn from(e: EnsembleError) -> ScanError {
        match e {
            EnsembleError::Config(c) => ScanError::Config(c),
            EnsembleError::Engine(e) => ScanError::Engine(e),
        }
    }
}

impl ScanError {
    /// True for bad input (exit status 2), false for a failure of the
    /// machine or backend (exit status 1).
    pub(crate) fn is_bad_input(&self) -> bool {
        match self {
            ScanError::Config(_)
            | ScanError::Resume { .. }
            | ScanError::Merge(_)
            | ScanError::NotAFile { .. }
            | ScanError::Point { .. } => true,
            ScanError::Engine(e) => e.is_bad_input(),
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
pub(crate) fn csv_number(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

/// A text field as CSV: quoted when it holds a comma, a quote or a line
/// break.
pub(crate) fn csv_text(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

impl ScanSpec {
    /// Checks the spec's sizes.
    pub(crate) fn validate(&self) -> Result<(), ScanError> {
        self.config.validate()?;
        self.mc.validate()?;
        if self.topologies.is_empty() {
            return Err(bad("--topology", "no topology given"));
        }
        let total = self.total_points();
        if total == 0 || total > MAX_POINTS {
            // The count as it is, also where it passes 2^64.
            let sets = match &self.points {
                Points::Grid(axes) => axes.iter().map(|a| a.count as f64).product(),
                Points::List { rows, .. } => rows.len() as f64,
            };
            let count = self.topologies.len() as f64 * sets;
            let shown = if count < 1e15 {
                format!("{count}")
            } else {
                format!("about {count:.3e}")
            };
            return Err(bad(
                "--grid",
                format!("{shown} points (topologies × parameter sets) are out of range: allowed 1 to {MAX_POINTS}"),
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
    pub(crate) fn total_points(&self) -> u64 {
        (self.topologies.len() as u64).saturating_mul(self.points.len())
    }

    /// This run's points.
    pub(crate) fn range(&self) -> (u64, u64) {
        self.shard.range(self.total_points())
    }

    /// Everything that fixes the scan's rows, as JSON (the shard left
    /// out, so that every shard of a scan and the unsharded run share it):
    /// the fingerprint's text.
    pub(crate) fn identity(&self, backend: &str) -> Value {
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
            // The files' form: a scan of other columns is another scan.
            "header": self.header(),
            "samples_header": self.samples_header(),
        })
    }

    /// The scan's fingerprint: 16 hex digits of the identity's hash.
    pub(crate) fn fingerprint(&self, backend: &str) -> String {
        format!(
            "{:016x}",
            crate::hash::fnv1a(&self.identity(backend).to_string())
        )
    }

    /// The header of scan.csv.
    pub(crate) fn header(&self) -> String {
        let mut cols = vec!["topology".to_string()];
        cols.extend(self.points.columns());
        cols.extend(metric_columns(self.mc.is_statistical()));
        if self.mc.is_statistical() {
            cols.push("realisations".into());
        }
        cols.push("diverged".into());
        cols.push("design".into());
        cols.join(",")
    }

    /// The header of samples.csv (Monte Carlo only).
    pub(crate) fn samples_header(&self) -> Option<String> {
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
        cols.push("design".into());
        Some(cols.join(","))
    }

    /// Checks that every point of this shard gives every topology a lane
    /// the engine simulates (its network realises, within the supported
    /// order), before anything is computed, naming the first point that
    /// does not: a row's values can raise a network's order (an indexed
    /// inerter that is 0 by default). One realisation per topology and
    /// pattern of the point's values (which are 0, which are equal), so a
    /// large scan costs a few realisations, not one per point; a lane
    /// whose order its exact values lower by cancelling with the
    /// configuration's may still be refused when its batch runs.
    pub(crate) fn check_points(&self) -> Result<(), ScanError> {
        let setters = self.setters();
        let g = self.points.len();
        let (start, end) = self.range();
        let columns = self.points.columns();
        let mut checked = std::collections::HashSet::new();
        for p in start..end {
            let t = (p / g) as usize;
            let values = self.points.values(p % g);
            // The pattern: which values are 0 (an element taken out) and
            // which equal an earlier one (branches that may merge).
            let pattern: Vec<usize> = values
                .iter()
                .map(|v| {
                    if *v == 0.0 {
                        usize::MAX
                    } else {
                        values.iter().position(|w| w == v).unwrap_or(0)
                    }
                })
                .collect();
            if !checked.insert((t, pattern)) {
                continue;
            }
            let mut params = self.config.suspension;
            for (param, v) in setters.iter().zip(&values) {
                param.assign(&mut params, *v);
            }
            let lane = Lane {
                topology: self.topologies[t].clone(),
                params,
                road_seed: self.config.road.seed,
            };
            if let Err(e) = crate::engine::lane::LaneModel::build(
                &lane,
                &self.config.vehicle,
                self.config.integrator.dt,
            ) {
                let assigned: Vec<String> = columns
                    .iter()
                    .zip(&values)
                    .map(|(c, v)| format!("{c}={v}"))
                    .collect();
                let which = match &self.points {
                    Points::List { file, .. } => {
                        format!("{file}: row {} ({})", p % g + 1, assigned.join(","))
                    }
                    Points::Grid(_) => {
                        format!("grid point {} of {g} ({})", p % g + 1, assigned.join(","))
                    }
                };
                return Err(ScanError::Point {
                    point: which,
                    message: e.to_string(),
                });
            }
        }
        Ok(())
    }

    /// The parameters the points set, in column order.
    pub(crate) fn setters(&self) -> Vec<&'static SuspensionParam> {
        self.points
            .columns()
            .iter()
            .map(|c| suspension_param(c).expect("checked when parsed"))
            .collect()
    }

    /// The design ids of the scan's points: their network at the
    /// configuration's values with the point's on top, under the scan's
    /// conditions.
    pub(crate) fn designs(&self) -> ScanDesigns {
        let ids = DesignIds::new(&Conditions::new(&self.config, &self.mc));
        let setters = self.setters();
        let drawn = self
            .topologies
            .iter()
            .map(|t| ids.drawn(&t.network, &setters))
            .collect();
        ScanDesigns {
            ids,
            setters,
            drawn,
        }
    }
}

/// The design ids of a scan's points ([`ScanSpec::designs`]).
pub(crate) struct ScanDesigns {
    ids: DesignIds,
    setters: Vec<&'static SuspensionParam>,
    /// Per topology, the values its realisations draw.
    drawn: Vec<Vec<String>>,
}

impl ScanDesigns {
    /// The id of point p.
    pub(crate) fn id(&self, spec: &ScanSpec, p: u64) -> String {
        let g = spec.points.len();
        let t = (p / g) as usize;
        let mut params = spec.config.suspension;
        for (param, v) in self.setters.iter().zip(spec.points.values(p % g)) {
            param.assign(&mut params, v);
        }
        self.ids
            .id(&spec.topologies[t].network, &params, &self.drawn[t])
    }
}

/// The results of a run of consecutive points: per point, per realisation.
pub(crate) struct ChunkResults {
    pub first: u64,
    /// `results[j][r]`: point first + j, realisation r.
    pub results: Vec<Vec<LaneResult>>,
    /// Per realisation, the values drawn for the perturbed keys.
    pub drawn: Vec<Vec<f64>>,
}

/// Evaluates points [first, end) on every realisation (one
/// [`Ensemble`] of the points' lanes): point p is topology p / G at
/// grid point p mod G, its values on top of the realisation's.
pub(crate) fn evaluate_points(
    spec: &ScanSpec,
    backend: &mut dyn BatchEvaluator,
    first: u64,
    end: u64,
) -> Result<ChunkResults, ScanError> {
    let setters = spec.setters();
    let g = spec.points.len();
    let lane = |j: usize, road_seed: u64, base: &SuspensionParams| {
        let p = first + j as u64;
        let mut params = *base;
        for (param, v) in setters.iter().zip(spec.points.values(p % g)) {
            param.assign(&mut params, v);
        }
        Lane {
            topology: spec.topologies[(p / g) as usize].clone(),
            params,
            road_seed,
        }
    };
    let out =
        Ensemble::new(&spec.config, &spec.mc)?.evaluate(backend, (end - first) as usize, lane)?;
    Ok(ChunkResults {
        first,
        results: out.results,
        drawn: out.drawn,
    })
}

impl ChunkResults {
    /// The rows of scan.csv and samples.csv for this chunk.
    pub(crate) fn rows(&self, spec: &ScanSpec) -> (String, String) {
        let g = spec.points.len();
        let statistical = spec.mc.is_statistical();
        let designs = spec.designs();
        let mut scan = String::new();
        let mut samples = String::new();
        for (j, per_real) in self.results.iter().enumerate() {
            let p = self.first + j as u64;
            let design = designs.id(spec, p);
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
                    row.push(spec.mc.road_seed(r).to_string());
                    row.extend(self.drawn[r].iter().map(|v| csv_number(*v)));
                    row.extend(res.metrics.to_array().map(csv_number));
                    row.push((res.diverged as u8).to_string());
                    row.push(design.clone());
                    samples.push_str(&row.join(","));
                    samples.push('\n');
                }
            } else {
                let res = &per_real[0];
                cols.extend(res.metrics.to_array().map(csv_number));
                cols.push((res.diverged as u8).to_string());
            }
            cols.push(design);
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
    fn csv_fields_are_quoted_only_when_needed() {
        assert_eq!(csv_text("L4"), "L4");
        assert_eq!(csv_text("K | (b, c)"), "\"K | (b, c)\"");
        assert_eq!(csv_number(f64::NAN), "");
        assert_eq!(csv_number(0.1), "0.1");
    }
}
