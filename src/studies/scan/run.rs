//! A scan's run: streaming rows to the partial files, the progress record
//! after every batch, `--resume`, and the finished files.

use super::*;

/// Where a run stands, saved after every batch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScanProgressFile {
    pub fingerprint: String,
    pub shard: Shard,
    /// Points of this shard already written, from the range's start.
    pub next_point: u64,
    pub scan_bytes: u64,
    pub samples_bytes: u64,
}

/// Options of a run.
pub struct ScanRun<'a> {
    pub out: PathBuf,
    pub resume: bool,
    /// Points per batch (lanes per batch divided by the realisations that
    /// share one).
    pub batch_points: usize,
    /// Called with (points done, points of this run) after every batch.
    pub progress: Option<Box<dyn FnMut(u64, u64) + 'a>>,
    /// Set (e.g. by Ctrl-C) to stop after the current batch, once its
    /// checkpoint is written: the run then ends with
    /// [`ScanError::Interrupted`].
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct ScanOutcome {
    pub fingerprint: String,
    pub range: (u64, u64),
    pub wall_time_s: f64,
    /// Metrics of the passive suspension at the base parameters (means
    /// over the realisations): the reference of the plots.
    pub passive: Metrics,
    /// False when `--resume` found the run already finished.
    pub ran: bool,
}

pub const SCAN_CSV: &str = "scan.csv";
pub const SAMPLES_CSV: &str = "samples.csv";
pub const SCAN_JSON: &str = "scan.json";
pub(super) const PROGRESS: &str = "scan.progress.json";

pub(super) fn partial(out: &Path, name: &str) -> PathBuf {
    out.join(format!("{name}.partial"))
}

/// Opens a partial file for appending at `len` bytes (truncating what a
/// killed run wrote after its last checkpoint), or creates it with `header`.
fn open_partial(path: &Path, header: &str, len: Option<u64>) -> Result<File, ScanError> {
    match len {
        Some(len) => {
            let mut f = OpenOptions::new()
                .write(true)
                .open(path)
                .map_err(io(path))?;
            let actual = f.metadata().map_err(io(path))?.len();
            if actual < len {
                return Err(ScanError::Resume {
                    path: path.display().to_string(),
                    message: format!("holds {actual} bytes, the checkpoint recorded {len}; start afresh without --resume"),
                });
            }
            f.set_len(len).map_err(io(path))?;
            f.seek(SeekFrom::End(0)).map_err(io(path))?;
            Ok(f)
        }
        None => {
            let mut f = File::create(path).map_err(io(path))?;
            f.write_all(header.as_bytes()).map_err(io(path))?;
            f.write_all(b"\n").map_err(io(path))?;
            Ok(f)
        }
    }
}

/// Runs (or resumes) this shard of the scan, streaming rows to the partial
/// files and checkpointing after every batch; at the end the partial files
/// are renamed into place.
pub fn run_scan(
    spec: &ScanSpec,
    backend: &mut dyn BatchEvaluator,
    backend_name: &str,
    mut run: ScanRun,
) -> Result<ScanOutcome, ScanError> {
    spec.validate()?;
    let fingerprint = spec.fingerprint(backend_name);
    let (start, end) = spec.range();
    let out = &run.out;
    let progress_path = out.join(PROGRESS);
    let started = Instant::now();
    let saved: Option<ScanProgressFile> = if run.resume {
        match std::fs::read_to_string(&progress_path) {
            Ok(text) => {
                let p: ScanProgressFile =
                    serde_json::from_str(&text).map_err(|e| ScanError::Resume {
                        path: progress_path.display().to_string(),
                        message: format!("unreadable checkpoint: {e}"),
                    })?;
                if p.fingerprint != fingerprint || p.shard != spec.shard {
                    return Err(ScanError::Resume {
                        path: progress_path.display().to_string(),
                        message: "it belongs to another scan (settings, grid, topologies, roads, backend or shard differ); resume with the original arguments".into(),
                    });
                }
                if p.next_point > end - start {
                    return Err(ScanError::Resume {
                        path: progress_path.display().to_string(),
                        message: format!(
                            "next point {} is beyond the shard's {} points",
                            p.next_point,
                            end - start
                        ),
                    });
                }
                Some(p)
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                if finished_fingerprint(out).as_deref() == Some(fingerprint.as_str())
                    && finished_shard(out) == Some(spec.shard)
                {
                    return Ok(ScanOutcome {
                        fingerprint,
                        range: (start, end),
                        wall_time_s: 0.0,
                        passive: Metrics::nan(),
                        ran: false,
                    });
                }
                return Err(ScanError::Resume {
                    path: progress_path.display().to_string(),
                    message: "there is no unfinished scan to resume here; run without --resume"
                        .into(),
                });
            }
            Err(e) => return Err(io(&progress_path)(e)),
        }
    } else {
        None
    };
    std::fs::create_dir_all(out).map_err(io(out))?;
    crate::files::remove_stale_temporaries(out);
    let (passive, _) = Ensemble::new(&spec.config, &spec.mc)?.passive(backend)?;
    let total = end - start;
    let mut next = saved.as_ref().map(|p| p.next_point).unwrap_or(0);
    if next == total && saved.is_some() {
        // Killed after its last batch: only the finishing steps remain.
        return Ok(ScanOutcome {
            fingerprint,
            range: (start, end),
            wall_time_s: started.elapsed().as_secs_f64(),
            passive,
            ran: true,
        });
    }
    let scan_path = partial(out, SCAN_CSV);
    let samples_path = partial(out, SAMPLES_CSV);
    let mut scan_file = open_partial(
        &scan_path,
        &spec.header(),
        saved.as_ref().map(|p| p.scan_bytes),
    )?;
    let mut samples_file = match spec.samples_header() {
        Some(h) => Some(open_partial(
            &samples_path,
            &h,
            saved.as_ref().map(|p| p.samples_bytes),
        )?),
        None => None,
    };
    let batch = run.batch_points.max(1) as u64;
    let checkpoint =
        |next: u64, scan_file: &File, samples_file: &Option<File>| -> Result<(), ScanError> {
            scan_file.sync_data().map_err(io(&scan_path))?;
            let samples_bytes = match samples_file {
                Some(f) => {
                    f.sync_data().map_err(io(&samples_path))?;
                    f.metadata().map_err(io(&samples_path))?.len()
                }
                None => 0,
            };
            let p = ScanProgressFile {
                fingerprint: fingerprint.clone(),
                shard: spec.shard,
                next_point: next,
                scan_bytes: scan_file.metadata().map_err(io(&scan_path))?.len(),
                samples_bytes,
            };
            let text = serde_json::to_string(&p).unwrap_or_default();
            write_atomic(&progress_path, text.as_bytes()).map_err(io(&progress_path))
        };
    checkpoint(next, &scan_file, &samples_file)?;
    if let Some(p) = run.progress.as_mut() {
        p(next, total);
    }
    while next < total {
        if run
            .stop
            .as_ref()
            .is_some_and(|s| s.load(std::sync::atomic::Ordering::SeqCst))
        {
            return Err(ScanError::Interrupted { done: next, total });
        }
        let upto = (next + batch).min(total);
        let chunk = evaluate_points(spec, backend, start + next, start + upto)?;
        let (rows, sample_rows) = chunk.rows(spec);
        scan_file
            .write_all(rows.as_bytes())
            .map_err(io(&scan_path))?;
        if let Some(f) = samples_file.as_mut() {
            f.write_all(sample_rows.as_bytes())
                .map_err(io(&samples_path))?;
        }
        next = upto;
        checkpoint(next, &scan_file, &samples_file)?;
        if let Some(p) = run.progress.as_mut() {
            p(next, total);
        }
    }
    Ok(ScanOutcome {
        fingerprint,
        range: (start, end),
        wall_time_s: started.elapsed().as_secs_f64(),
        passive,
        ran: true,
    })
}

/// Renames a finished run's partial files into place (scan.csv and, with
/// Monte Carlo, samples.csv; a stale samples.csv of an earlier run is
/// removed). Safe to repeat.
pub fn finalize(out: &Path) -> Result<(), ScanError> {
    let statistical = partial(out, SAMPLES_CSV).exists();
    for name in [SCAN_CSV, SAMPLES_CSV] {
        let from = partial(out, name);
        if from.exists() {
            std::fs::rename(&from, out.join(name)).map_err(io(&out.join(name)))?;
        }
    }
    if !statistical && out.join(PROGRESS).exists() {
        let stale = out.join(SAMPLES_CSV);
        if stale.exists() && !samples_belong(out) {
            let _ = std::fs::remove_file(stale);
        }
    }
    Ok(())
}

/// True when the checkpoint says this run writes samples.
fn samples_belong(out: &Path) -> bool {
    std::fs::read_to_string(out.join(PROGRESS))
        .ok()
        .and_then(|t| serde_json::from_str::<ScanProgressFile>(&t).ok())
        .is_some_and(|p| p.samples_bytes > 0)
}

/// Removes the checkpoint of a finished run (after scan.json is written).
pub fn finish(out: &Path) -> Result<(), ScanError> {
    let p = out.join(PROGRESS);
    match std::fs::remove_file(&p) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(io(&p)(e)),
    }
}

/// The fingerprint of a finished scan in `dir` (its scan.json), if any.
pub fn finished_fingerprint(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join(SCAN_JSON)).ok()?;
    let v: Value = serde_json::from_str(&text).ok()?;
    if dir.join(PROGRESS).exists() || !dir.join(SCAN_CSV).exists() {
        return None;
    }
    v.get("fingerprint")?.as_str().map(str::to_string)
}

/// The shard of a finished scan in `dir` (its scan.json), if any.
pub fn finished_shard(dir: &Path) -> Option<Shard> {
    let text = std::fs::read_to_string(dir.join(SCAN_JSON)).ok()?;
    let v: Value = serde_json::from_str(&text).ok()?;
    match v.get("shard")? {
        Value::Null => Some(Shard::WHOLE),
        s => serde_json::from_value(s.clone()).ok(),
    }
}

/// The scan.json of a run: the settings, versions, backend and wall time.
pub fn scan_json(
    spec: &ScanSpec,
    outcome: &ScanOutcome,
    backend: Value,
    wall_time_s: f64,
) -> Value {
    let shard = if spec.shard == Shard::WHOLE {
        Value::Null
    } else {
        json!(spec.shard)
    };
    json!({
        "fingerprint": outcome.fingerprint,
        "shard": shard,
        "points": spec.total_points(),
        "range": [outcome.range.0, outcome.range.1],
        "topologies": spec.topologies.iter().map(|t| json!({"name": t.name, "expression": t.expression})).collect::<Vec<_>>(),
        "grid": spec.points.to_json(),
        "columns": spec.points.columns(),
        "monte_carlo": spec.mc,
        "maneuver": spec.config.maneuver.kind.name(),
        "road_class": spec.config.road.class.map(|c| c.letter().to_string()).unwrap_or_else(|| "none".into()),
        "config": spec.config,
        "passive": outcome.passive.to_json(),
        "backend": backend,
        "wall_time_s": wall_time_s,
        "versions": {"isdlab": env!("CARGO_PKG_VERSION")},
    })
}
