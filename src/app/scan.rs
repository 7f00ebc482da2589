//! `isdlab scan`: parameter grids (the inertance sweep, any grid, a list of
//! points) over topologies, with Monte Carlo and shards, streamed to its
//! rows with a checkpoint and finished into its result set.

use crate::engine::BatchEvaluator as _;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use super::AppError;
use crate::config::Config;
use crate::engine::open::Backend;
use crate::model::network::{resolve, Topology, PRESET_NAMES};
use crate::studies::montecarlo::MonteCarloFlags;
use crate::studies::scan::{
    finished_rows, run_scan, scan_record, Points, ScanRecord, ScanRun, ScanSpec, Shard,
};

/// The topologies of `--topology` (comma separated), each once; passive
/// and L1–L8 where None.
pub(crate) fn topologies(list: Option<&str>) -> Result<Vec<Arc<Topology>>, AppError> {
    let input = AppError::Input;
    let names: Vec<String> = match list {
        Some(l) => l
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect(),
        None => PRESET_NAMES.iter().map(|s| s.to_string()).collect(),
    };
    if names.is_empty() {
        return Err(input("--topology: the list is empty".into()));
    }
    let topologies: Vec<Arc<Topology>> = names
        .iter()
        .map(|n| {
            resolve(n)
                .map(Arc::new)
                .map_err(|e| input(format!("--topology {n}: {e}")))
        })
        .collect::<Result<_, _>>()?;
    // Each topology once: a repeat would give duplicate rows.
    for (k, t) in topologies.iter().enumerate() {
        if let Some(j) = topologies[..k].iter().position(|u| u.name == t.name) {
            return Err(input(format!(
                "--topology: {} is listed twice (entries {} and {}); list each topology once",
                t.name,
                j + 1,
                k + 1
            )));
        }
    }
    Ok(topologies)
}

/// Where a scan's points come from.
#[derive(Clone, Debug)]
pub enum PointsSource {
    /// `--inertance START:END:COUNT`: b_f = b_r swept.
    Inertance(String),
    /// `--grid NAME=START:END:COUNT,...`.
    Grid(String),
    /// `--points FILE.csv`.
    List(PathBuf),
}

impl PointsSource {
    /// The one source given of `--inertance`, `--grid` and `--points`.
    pub fn of(
        inertance: Option<&str>,
        grid: Option<&str>,
        points: Option<&std::path::Path>,
    ) -> Result<PointsSource, AppError> {
        match (inertance, grid, points) {
            (Some(i), None, None) => Ok(PointsSource::Inertance(i.to_string())),
            (None, Some(g), None) => Ok(PointsSource::Grid(g.to_string())),
            (None, None, Some(p)) => Ok(PointsSource::List(p.to_path_buf())),
            (None, None, None) => Err(AppError::Input(
                "give one of --inertance START:END:COUNT, --grid NAME=START:END:COUNT,... or --points FILE.csv".into(),
            )),
            _ => Err(AppError::Input(
                "give only one of --inertance, --grid and --points".into(),
            )),
        }
    }
}

/// A scan to run.
#[derive(Clone, Debug)]
pub struct ScanRequest {
    /// The configuration, with `params` set (not yet validated).
    pub config: Config,
    /// The values `--params` set on it: none may be one the points set.
    pub params: Vec<(String, f64)>,
    pub points: PointsSource,
    /// `--topology`: passive and L1–L8 where None.
    pub topologies: Option<String>,
    pub monte_carlo: MonteCarloFlags,
    pub shard: Shard,
}

/// The scan's specification, checked (every point of the shard too)
/// before anything runs.
pub fn scan_spec(r: ScanRequest) -> Result<ScanSpec, AppError> {
    let cfg = r.config;
    cfg.validate()?;
    // The objectives and constraints a design of the scan is judged by.
    crate::studies::goals::Goals::of_config(&cfg)?;
    let points = match &r.points {
        PointsSource::Inertance(i) => Points::inertance(i)?,
        PointsSource::Grid(g) => Points::grid(g)?,
        PointsSource::List(p) => Points::from_csv(p)?,
    };
    // A parameter the points set cannot also be fixed by --params.
    let set: Vec<(&str, String)> = match &points {
        Points::Grid(axes) => axes
            .iter()
            .flat_map(|a| {
                let flag = match r.points {
                    PointsSource::Inertance(_) => "--inertance".to_string(),
                    _ => format!("--grid {}", a.label),
                };
                a.params.iter().map(move |n| (n.as_str(), flag.clone()))
            })
            .collect(),
        Points::List { params, file, .. } => params
            .iter()
            .map(|n| (n.as_str(), format!("--points {file}")))
            .collect(),
    };
    for (name, _) in &r.params {
        if let Some((_, by)) = set.iter().find(|(n, _)| n == name) {
            return Err(AppError::Input(format!(
                "--params {name}: {name} is set by {by}; leave it out of --params"
            )));
        }
    }
    let spec = ScanSpec {
        mc: r.monte_carlo.at(cfg.road.seed)?,
        config: cfg,
        topologies: topologies(r.topologies.as_deref())?,
        points,
        shard: r.shard,
    };
    spec.validate()?;
    Ok(spec)
}

/// How a scan runs.
pub struct ScanRunOptions {
    pub out: PathBuf,
    /// Continue from the checkpoint in `out`.
    pub resume: bool,
    /// Lanes per batch: 16 384 on a GPU, 512 per core on the cpu backend
    /// where None.
    pub batch: Option<usize>,
    /// Called with (points done, points) after every batch.
    pub progress: Option<Box<dyn FnMut(u64, u64)>>,
    /// Set to stop after the current batch, the checkpoint written.
    pub stop: Option<Arc<AtomicBool>>,
}

/// The largest batch a scan takes, lanes.
pub const MAX_SCAN_BATCH: usize = 4_194_304;

/// Checks a scan's `--threads` and `--batch` (1 to [`MAX_SCAN_BATCH`]).
pub fn check_run_flags(threads: Option<usize>, batch: Option<usize>) -> Result<(), AppError> {
    super::check_threads(threads)?;
    match batch {
        Some(b) if b == 0 || b > MAX_SCAN_BATCH => Err(AppError::Input(format!(
            "--batch {b} is out of range: allowed 1 to {MAX_SCAN_BATCH}"
        ))),
        _ => Ok(()),
    }
}

/// A scan that ended.
pub struct ScanDone {
    /// The finished scan's record; None where `out` held the whole scan
    /// already (a resume with nothing left to do).
    pub record: Option<ScanRecord>,
    /// The scan's fingerprint.
    pub fingerprint: String,
}

/// Runs (or resumes) the scan of `spec` on `backend` into `opts.out`
/// (taken by the caller) and writes its result set.
pub fn run(
    spec: &ScanSpec,
    backend: &mut Backend,
    opts: ScanRunOptions,
) -> Result<ScanDone, AppError> {
    let lanes = opts.batch.unwrap_or(match backend.adapter() {
        Some(_) => 16_384,
        None => 512 * backend.cores().unwrap_or(1).max(1),
    });
    // Without perturbations every realisation of a point shares its batch.
    let batch_points = if spec.mc.perturb.is_empty() {
        (lanes / spec.mc.roads).max(1)
    } else {
        lanes
    };
    let backend_json = match backend.adapter() {
        None => serde_json::json!({"name": "cpu", "device": backend.device()}),
        Some(a) => serde_json::json!({"name": "gpu", "adapter": a}),
    };
    let backend_name = backend.backend_name();
    let outcome = run_scan(
        spec,
        backend.evaluator(),
        backend_name,
        ScanRun {
            out: opts.out.clone(),
            resume: opts.resume,
            batch_points,
            progress: opts.progress,
            stop: opts.stop,
        },
    )?;
    if !outcome.ran {
        return Ok(ScanDone {
            record: None,
            fingerprint: outcome.fingerprint,
        });
    }
    let mut record = scan_record(spec, &outcome, backend_json, outcome.wall_time_s);
    let set = finished_rows(&opts.out, spec.samples_header().is_some())?;
    record.seal(&set)?;
    let record = crate::report::scan::write_report(&opts.out, set, record)?;
    Ok(ScanDone {
        record: Some(record),
        fingerprint: outcome.fingerprint,
    })
}
