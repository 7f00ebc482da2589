//! A scan's run: streaming rows to the partial files, the progress record
//! after every batch, `--resume`, and the finished files.

use super::*;

/// Where a run stands, saved after every batch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct ScanProgressFile {
    pub fingerprint: String,
    pub shard: Shard,
    /// Points of this shard already written, from the range's start.
    pub next_point: u64,
    pub scan_bytes: u64,
    pub samples_bytes: u64,
    /// FNV-1a of the first `scan_bytes` bytes of scan.csv.partial (and of
    /// `samples_bytes` of samples.csv.partial): the rows a resume keeps.
    pub scan_fnv: String,
    pub samples_fnv: String,
    /// FNV-1a of this record with this field empty.
    pub checksum: String,
}

impl ScanProgressFile {
    fn own_checksum(&self) -> String {
        let body = ScanProgressFile {
            checksum: String::new(),
            ..self.clone()
        };
        format!(
            "{:016x}",
            crate::hash::fnv1a(&serde_json::to_string(&body).unwrap_or_default())
        )
    }

    /// The record with its checksum.
    fn sealed(mut self) -> ScanProgressFile {
        self.checksum = self.own_checksum();
        self
    }
}

/// Options of a run.
pub(crate) struct ScanRun<'a> {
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
pub(crate) struct ScanOutcome {
    pub fingerprint: String,
    pub range: (u64, u64),
    pub wall_time_s: f64,
    /// Metrics of the passive suspension at the base parameters (means
    /// over the realisations): the reference of the plots.
    pub passive: Metrics,
    /// False when `--resume` found the run already finished.
    pub ran: bool,
}

pub(crate) const SCAN_CSV: &str = "scan.csv";
pub(crate) const SAMPLES_CSV: &str = "samples.csv";
pub const SCAN_JSON: &str = "scan.json";
pub const PROGRESS: &str = "scan.progress.json";

pub(super) fn partial(out: &Path, name: &str) -> PathBuf {
    out.join(format!("{name}.partial"))
}

/// Opens a partial file for appending at `len` bytes (truncating what a
/// killed run wrote after its last checkpoint), its prefix already
/// verified ([`verify_prefix`]), or creates it with `header`. Returns the
/// file and the hash of what it holds.
fn open_partial(
    path: &Path,
    header: &str,
    kept: Option<(u64, Fnv1a)>,
) -> Result<(File, Fnv1a), ScanError> {
    // A symbolic link, FIFO or directory planted where the partial file
    // goes is refused, never followed or blocked on.
    let open = |options: &mut OpenOptions| {
        crate::files::open_in_place(options, path).map_err(|e| match e {
            crate::files::InPlaceError::NotAFile(kind) => ScanError::NotAFile {
                path: path.display().to_string(),
                kind,
            },
            crate::files::InPlaceError::Io(e) => io(path)(e),
        })
    };
    let mut options = OpenOptions::new();
    options.write(true);
    match kept {
        Some((len, hash)) => {
            let mut f = open(&mut options)?;
            f.set_len(len).map_err(io(path))?;
            f.seek(SeekFrom::End(0)).map_err(io(path))?;
            Ok((f, hash))
        }
        None => {
            let mut f = open(options.create(true).truncate(true))?;
            let line = format!("{header}\n");
            f.write_all(line.as_bytes()).map_err(io(path))?;
            let mut hash = Fnv1a::new();
            hash.update(line.as_bytes());
            Ok((f, hash))
        }
    }
}

/// Checks that the partial file at `path` begins with the `len` bytes
/// whose hash its checkpoint recorded: nothing is changed, and a file that
/// is missing, shorter, or not what the checkpoint saw is refused.
fn verify_prefix(path: &Path, len: u64, want: &str) -> Result<Fnv1a, ScanError> {
    let refuse = |message: String| ScanError::Resume {
        path: path.display().to_string(),
        message: format!("{message}; start afresh without --resume"),
    };
    crate::files::check_input_file(path, u64::MAX).map_err(|e| refuse(e.to_string()))?;
    let f = File::open(path).map_err(|e| refuse(e.to_string()))?;
    let actual = f.metadata().map_err(io(path))?.len();
    if actual < len {
        return Err(refuse(format!(
            "holds {actual} bytes, the checkpoint recorded {len}"
        )));
    }
    let (hash, _) = hash_lines(f.take(len), path)?;
    if hash.hex() != want {
        return Err(refuse(format!(
            "its first {len} bytes are not those the checkpoint recorded (the file was changed or damaged)"
        )));
    }
    Ok(hash)
}

/// Runs (or resumes) this shard of the scan, streaming rows to the partial
/// files and checkpointing after every batch; at the end the partial files
/// are renamed into place.
pub(crate) fn run_scan(
    spec: &ScanSpec,
    backend: &mut dyn BatchEvaluator,
    backend_name: &str,
    mut run: ScanRun,
) -> Result<ScanOutcome, ScanError> {
    spec.validate()?;
    spec.check_points()?;
    let fingerprint = spec.fingerprint(backend_name);
    let (start, end) = spec.range();
    let out = run.out.clone();
    let started = Instant::now();
    let outcome = |passive: Metrics, ran: bool| ScanOutcome {
        fingerprint: fingerprint.clone(),
        range: (start, end),
        wall_time_s: if ran {
            started.elapsed().as_secs_f64()
        } else {
            0.0
        },
        passive,
        ran,
    };
    let saved = if run.resume {
        match saved_progress(spec, &out, &fingerprint)? {
            Saved::Finished => return Ok(outcome(Metrics::nan(), false)),
            Saved::At(p) => Some(p),
        }
    } else {
        None
    };
    std::fs::create_dir_all(&out).map_err(io(&out))?;
    crate::files::remove_stale_temporaries(&out);
    let (passive, _) = Ensemble::new(&spec.config, &spec.mc)?.passive(backend)?;
    let next = saved.as_ref().map(|p| p.next_point).unwrap_or(0);
    // A run killed after its last batch resumes at its end: its verified
    // rows are opened and no batch remains, only the finishing steps.
    let mut files = PartialFiles::open(spec, &out, saved.as_ref(), fingerprint.clone())?;
    stream_batches(spec, backend, &mut run, &mut files, next)?;
    Ok(outcome(passive, true))
}

/// Where `--resume` starts.
enum Saved {
    /// The run had finished: nothing to do.
    Finished,
    /// From this checkpoint.
    At(ScanProgressFile),
}

/// The checkpoint `--resume` continues from, checked against this scan.
fn saved_progress(spec: &ScanSpec, out: &Path, fingerprint: &str) -> Result<Saved, ScanError> {
    let progress_path = out.join(PROGRESS);
    let (start, end) = spec.range();
    let refuse = |message: String| ScanError::Resume {
        path: progress_path.display().to_string(),
        message,
    };
    match crate::files::read_text(&progress_path) {
        Ok(text) => {
            let p: ScanProgressFile = serde_json::from_str(&text)
                .map_err(|e| refuse(format!("unreadable checkpoint: {e}")))?;
            if p.checksum != p.own_checksum() {
                return Err(refuse(
                    "its checksum does not match its contents (the file was changed or cut short); start afresh without --resume".into(),
                ));
            }
            if p.fingerprint != fingerprint || p.shard != spec.shard {
                return Err(refuse("it belongs to another scan (settings, grid, topologies, roads, backend or shard differ); resume with the original arguments".into()));
            }
            if p.next_point > end - start {
                return Err(refuse(format!(
                    "next point {} is beyond the shard's {} points",
                    p.next_point,
                    end - start
                )));
            }
            Ok(Saved::At(p))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if finished(out).is_some_and(|r| {
                r.fingerprint == fingerprint && r.shard.unwrap_or(Shard::WHOLE) == spec.shard
            }) {
                return Ok(Saved::Finished);
            }
            Err(refuse(
                "there is no unfinished scan to resume here; run without --resume".into(),
            ))
        }
        Err(e) => Err(refuse(format!(
            "unreadable checkpoint: {e}; start afresh without --resume"
        ))),
    }
}

/// The kept length and hash of each partial file (samples.csv's with
/// Monte Carlo), verified against the checkpoint.
type Kept = ((u64, Fnv1a), Option<(u64, Fnv1a)>);

fn verify_kept(spec: &ScanSpec, out: &Path, p: &ScanProgressFile) -> Result<Kept, ScanError> {
    let scan = verify_prefix(&partial(out, SCAN_CSV), p.scan_bytes, &p.scan_fnv)?;
    let samples = match spec.samples_header() {
        Some(_) => Some((
            p.samples_bytes,
            verify_prefix(&partial(out, SAMPLES_CSV), p.samples_bytes, &p.samples_fnv)?,
        )),
        None => None,
    };
    Ok(((p.scan_bytes, scan), samples))
}

/// The partial files of a run and its checkpoint.
struct PartialFiles {
    scan_path: PathBuf,
    scan: File,
    scan_hash: Fnv1a,
    samples_path: PathBuf,
    samples: Option<(File, Fnv1a)>,
    progress_path: PathBuf,
    fingerprint: String,
    shard: Shard,
}

impl PartialFiles {
    /// Opens the partial files where the checkpoint left them, once both
    /// are verified against it (or anew), and writes the first checkpoint.
    fn open(
        spec: &ScanSpec,
        out: &Path,
        saved: Option<&ScanProgressFile>,
        fingerprint: String,
    ) -> Result<PartialFiles, ScanError> {
        let scan_path = partial(out, SCAN_CSV);
        let samples_path = partial(out, SAMPLES_CSV);
        let samples_header = spec.samples_header();
        // Both verified before either is touched: a link, FIFO or
        // directory at either is refused before anything is written.
        for path in [&scan_path, &samples_path] {
            if let Some(kind) = crate::files::not_a_regular_file(path) {
                return Err(ScanError::NotAFile {
                    path: path.display().to_string(),
                    kind,
                });
            }
        }
        let kept = match saved {
            Some(p) => Some(verify_kept(spec, out, p)?),
            None => None,
        };
        let (scan, scan_hash) = open_partial(&scan_path, &spec.header(), kept.map(|(s, _)| s))?;
        let samples = match samples_header {
            Some(h) => Some(open_partial(&samples_path, &h, kept.and_then(|(_, s)| s))?),
            None => None,
        };
        let files = PartialFiles {
            scan_path,
            scan,
            scan_hash,
            samples_path,
            samples,
            progress_path: out.join(PROGRESS),
            fingerprint,
            shard: spec.shard,
        };
        files.checkpoint(saved.map(|p| p.next_point).unwrap_or(0))?;
        Ok(files)
    }

    /// Appends a batch's rows.
    fn append(&mut self, rows: &str, sample_rows: &str) -> Result<(), ScanError> {
        self.scan
            .write_all(rows.as_bytes())
            .map_err(io(&self.scan_path))?;
        self.scan_hash.update(rows.as_bytes());
        if let Some((f, hash)) = self.samples.as_mut() {
            f.write_all(sample_rows.as_bytes())
                .map_err(io(&self.samples_path))?;
            hash.update(sample_rows.as_bytes());
        }
        Ok(())
    }

    /// Syncs the partial files and records that `next` points are in them,
    /// with the hashes of what they hold.
    fn checkpoint(&self, next: u64) -> Result<(), ScanError> {
        self.scan.sync_data().map_err(io(&self.scan_path))?;
        let (samples_bytes, samples_fnv) = match &self.samples {
            Some((f, hash)) => {
                f.sync_data().map_err(io(&self.samples_path))?;
                (
                    f.metadata().map_err(io(&self.samples_path))?.len(),
                    hash.hex(),
                )
            }
            None => (0, Fnv1a::new().hex()),
        };
        let p = ScanProgressFile {
            fingerprint: self.fingerprint.clone(),
            shard: self.shard,
            next_point: next,
            scan_bytes: self.scan.metadata().map_err(io(&self.scan_path))?.len(),
            samples_bytes,
            scan_fnv: self.scan_hash.hex(),
            samples_fnv,
            checksum: String::new(),
        }
        .sealed();
        let text = serde_json::to_string(&p).unwrap_or_default();
        write_atomic(&self.progress_path, text.as_bytes()).map_err(io(&self.progress_path))
    }
}

/// Evaluates the shard's points from `next` on, batch by batch, each
/// batch's rows appended and checkpointed before the next.
fn stream_batches(
    spec: &ScanSpec,
    backend: &mut dyn BatchEvaluator,
    run: &mut ScanRun,
    files: &mut PartialFiles,
    mut next: u64,
) -> Result<(), ScanError> {
    let (start, end) = spec.range();
    let total = end - start;
    let batch = run.batch_points.max(1) as u64;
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
        files.append(&rows, &sample_rows)?;
        next = upto;
        files.checkpoint(next)?;
        if let Some(p) = run.progress.as_mut() {
            p(next, total);
        }
    }
    Ok(())
}

/// The set that puts a finished run's files in place: its rows
/// (`scan.csv.partial`, and with Monte Carlo `samples.csv.partial`) become
/// scan.csv and samples.csv, and its checkpoint and a samples.csv of an
/// earlier run go, together with whatever the report adds (plots,
/// scan.json) when the set is committed.
pub(crate) fn finished_rows(out: &Path, statistical: bool) -> Result<FileSet, ScanError> {
    let mut set = FileSet::new(out)?;
    set.adopt(SCAN_CSV, &partial(out, SCAN_CSV))?;
    if statistical {
        set.adopt(SAMPLES_CSV, &partial(out, SAMPLES_CSV))?;
    } else {
        set.remove(SAMPLES_CSV);
        set.remove(&format!("{SAMPLES_CSV}.partial"));
    }
    set.remove(PROGRESS);
    Ok(set)
}

/// One topology as a scan's record names it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TopologyRecord {
    pub name: String,
    pub expression: String,
}

/// The points of a scan's record: a grid's axes, or a list's file and
/// size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum GridRecord {
    Grid {
        axes: Vec<Axis>,
    },
    Points {
        file: String,
        params: Vec<String>,
        count: usize,
    },
}

/// The versions that wrote a record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Versions {
    pub isdlab: String,
}

/// scan.json: what a scan ran, on what, and its passive reference, as the
/// scan writes it and the report and merge read it; the report adds its
/// summary and the names of its plots. Every field is required: a record
/// that lacks one is refused, not read as a default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScanRecord {
    pub fingerprint: String,
    /// None for the whole scan (or a merge of its shards).
    pub shard: Option<Shard>,
    /// Points of the whole scan.
    pub points: u64,
    /// This run's points [first, end).
    pub range: [u64; 2],
    pub topologies: Vec<TopologyRecord>,
    pub grid: GridRecord,
    pub columns: Vec<String>,
    pub monte_carlo: MonteCarlo,
    pub maneuver: String,
    pub road_class: String,
    pub config: Config,
    /// Every metric of the passive reference (null where not finite).
    pub passive: std::collections::BTreeMap<String, Option<f64>>,
    /// The backend as run: `{"name": "cpu", "device": …}` or `{"name":
    /// "gpu", "adapter": …}`.
    pub backend: Value,
    pub wall_time_s: f64,
    pub versions: Versions,
    /// Data rows of scan.csv (its header apart) and the FNV-1a of the
    /// whole file: what a merge verifies.
    pub rows: u64,
    pub scan_csv_fnv: String,
    /// The same of samples.csv (Monte Carlo only).
    pub samples_rows: Option<u64>,
    pub samples_csv_fnv: Option<String>,
    /// The report's summary (null where it has none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub summary: Option<Value>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plots: Option<Vec<String>>,
}

impl ScanRecord {
    /// Reads `dir`'s scan.json; an error names the file and what is
    /// wrong with it.
    pub fn read(dir: &Path) -> Result<ScanRecord, String> {
        let path = dir.join(SCAN_JSON);
        let text =
            crate::files::read_text(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let record: ScanRecord =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        if let Some((name, _)) = METRIC_NAMES
            .iter()
            .find(|(n, _)| !record.passive.contains_key(*n))
        {
            return Err(format!(
                "{}: passive: no value for the metric {name}",
                path.display()
            ));
        }
        Ok(record)
    }

    /// The passive reference's value of metric `k` ([`METRIC_NAMES`]
    /// order), NaN where it was not finite.
    pub(crate) fn passive_value(&self, k: usize) -> f64 {
        self.passive
            .get(METRIC_NAMES[k].0)
            .copied()
            .flatten()
            .unwrap_or(f64::NAN)
    }

    /// The axes of a grid (none for a list of points).
    pub(crate) fn axes(&self) -> &[Axis] {
        match &self.grid {
            GridRecord::Grid { axes } => axes,
            GridRecord::Points { .. } => &[],
        }
    }

    /// The record as scan.json holds it: keys in sorted order, pretty.
    pub(crate) fn to_json_text(&self) -> String {
        let value = serde_json::to_value(self).unwrap_or_default();
        serde_json::to_string_pretty(&value).unwrap_or_default() + "\n"
    }
}

/// The record of a finished scan in `dir` (its scan.json, with its
/// scan.csv and no checkpoint), if any.
fn finished(dir: &Path) -> Option<ScanRecord> {
    if dir.join(PROGRESS).exists() || !dir.join(SCAN_CSV).exists() {
        return None;
    }
    ScanRecord::read(dir).ok()
}

/// The record of a run: the settings, versions, backend and wall time.
pub(crate) fn scan_record(
    spec: &ScanSpec,
    outcome: &ScanOutcome,
    backend: Value,
    wall_time_s: f64,
) -> ScanRecord {
    let grid = match &spec.points {
        Points::Grid(axes) => GridRecord::Grid { axes: axes.clone() },
        Points::List { file, params, rows } => GridRecord::Points {
            file: file.clone(),
            params: params.clone(),
            count: rows.len(),
        },
    };
    let passive = METRIC_NAMES
        .iter()
        .zip(outcome.passive.to_array())
        .map(|((n, _), v)| (n.to_string(), v.is_finite().then_some(v)))
        .collect();
    ScanRecord {
        fingerprint: outcome.fingerprint.clone(),
        shard: (spec.shard != Shard::WHOLE).then_some(spec.shard),
        points: spec.total_points(),
        range: [outcome.range.0, outcome.range.1],
        topologies: spec
            .topologies
            .iter()
            .map(|t| TopologyRecord {
                name: t.name.clone(),
                expression: t.expression.clone(),
            })
            .collect(),
        grid,
        columns: spec.points.columns(),
        monte_carlo: spec.mc.clone(),
        maneuver: spec.config.maneuver.kind.name().to_string(),
        road_class: spec
            .config
            .road
            .class
            .map(|c| c.letter().to_string())
            .unwrap_or_else(|| "none".into()),
        config: spec.config.clone(),
        passive,
        backend,
        wall_time_s,
        versions: Versions {
            isdlab: env!("CARGO_PKG_VERSION").to_string(),
        },
        rows: 0,
        scan_csv_fnv: String::new(),
        samples_rows: None,
        samples_csv_fnv: None,
        summary: None,
        plots: None,
    }
}

/// FNV-1a and line count of what `r` (read from `path`) holds, read in
/// pieces.
fn hash_lines(mut r: impl Read, path: &Path) -> Result<(Fnv1a, u64), ScanError> {
    let mut hash = Fnv1a::new();
    let mut lines = 0u64;
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = r.read(&mut buf).map_err(io(path))?;
        if n == 0 {
            return Ok((hash, lines));
        }
        hash.update(&buf[..n]);
        lines += buf[..n].iter().filter(|&&b| b == b'\n').count() as u64;
    }
}

/// Data rows (the header apart) and FNV-1a of a CSV file.
pub(crate) fn csv_digest(path: &Path) -> Result<(u64, String), ScanError> {
    let (hash, lines) = hash_lines(File::open(path).map_err(io(path))?, path)?;
    Ok((lines.saturating_sub(1), hash.hex()))
}

impl ScanRecord {
    /// The rows the finished files of this record must hold: one per point
    /// of its range in scan.csv, one per point and realisation in
    /// samples.csv (Monte Carlo only).
    fn expected_rows(&self) -> (u64, Option<u64>) {
        let points = self.range[1] - self.range[0];
        let samples = self
            .monte_carlo
            .is_statistical()
            .then(|| points * self.monte_carlo.roads as u64);
        (points, samples)
    }

    /// Records the digests of the rows that `set` puts in place (scan.csv
    /// and samples.csv where it stages them), once their row counts are
    /// checked against the range.
    pub(crate) fn seal(&mut self, set: &FileSet) -> Result<(), ScanError> {
        let (points, samples) = self.expected_rows();
        let staged = |name: &str| {
            set.staged_path(name).ok_or_else(|| ScanError::Resume {
                path: name.to_string(),
                message: "is not among the run's files".into(),
            })
        };
        let scan_path = staged(SCAN_CSV)?;
        let (rows, fnv) = csv_digest(scan_path)?;
        let (samples_rows, samples_fnv) = match samples {
            Some(_) => {
                let (r, h) = csv_digest(staged(SAMPLES_CSV)?)?;
                (Some(r), Some(h))
            }
            None => (None, None),
        };
        if rows != points || samples_rows != samples {
            return Err(ScanError::Resume {
                path: scan_path.display().to_string(),
                message: format!(
                    "holds {rows} rows (samples.csv {samples_rows:?}) where the scan's {points} points give {points} ({samples:?}); the run's files are damaged: start afresh without --resume"
                ),
            });
        }
        self.rows = rows;
        self.scan_csv_fnv = fnv;
        self.samples_rows = samples_rows;
        self.samples_csv_fnv = samples_fnv;
        Ok(())
    }

    /// Checks the finished files in `dir` against this record's digests;
    /// the error says what differs.
    pub fn verify(&self, dir: &Path) -> Result<(), String> {
        let (points, samples) = self.expected_rows();
        if self.rows != points || self.samples_rows != samples {
            return Err(format!(
                "{}: records {} rows for the {points} points of its range",
                dir.join(SCAN_JSON).display(),
                self.rows
            ));
        }
        let mut files = vec![(SCAN_CSV, self.rows, self.scan_csv_fnv.clone())];
        if let (Some(r), Some(h)) = (self.samples_rows, &self.samples_csv_fnv) {
            files.push((SAMPLES_CSV, r, h.clone()));
        }
        for (name, rows, fnv) in files {
            let path = dir.join(name);
            let (have_rows, have_fnv) = csv_digest(&path).map_err(|e| e.to_string())?;
            if (have_rows, &have_fnv) != (rows, &fnv) {
                return Err(format!(
                    "{}: holds {have_rows} rows (FNV-1a {have_fnv}), its scan.json records {rows} ({fnv}): the shard was changed or is incomplete",
                    path.display()
                ));
            }
        }
        Ok(())
    }
}
