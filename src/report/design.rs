//! Designs read back from result directories (`isdlab design DIR`): the
//! rows of an optimisation's `pareto.csv` and `population.csv`, of a
//! network search's `combined_pareto.csv` and islands, and of a scan's
//! `scan.csv`, each with the conditions, backend and passive reference its
//! run records. Every row's values are checked against its `design`
//! column: a row whose values do not give its id was edited and is
//! refused.
//!
//! A scan has no optimiser's front: its front is that of the suspension
//! problem over its rows (the rows feasible against the scan's passive
//! reference, docs/model.md §7, non-dominated in the objectives), and its
//! knee the same rule's (`crate::studies::design::knee`).

pub use crate::studies::design::Design;

use std::io::BufRead;
use std::path::{Path, PathBuf};

use crate::config::Config;
use crate::engine::metrics::{Metrics, METRIC_NAMES};
use crate::model::network::{parse, preset_of, Network};
use crate::model::suspension::{suspension_param, SuspensionParam};
use crate::opt::nsga2::dominates;
use crate::report::optimize::short_name;
use crate::studies::design::{
    network_values, Conditions, DesignIds, Named, Origin, ReferenceValues,
};
use crate::studies::montecarlo::MonteCarlo;
use crate::studies::optimize::Goals;

/// The fields of one CSV line (quoted fields as `crate::studies::scan::csv_text`
/// writes them).
pub fn csv_fields(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut field = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut field)),
            c => field.push(c),
        }
    }
    out.push(field);
    out
}

/// What a result directory is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Optimize,
    Search,
    Scan,
}

impl Kind {
    pub(crate) fn name(self) -> &'static str {
        match self {
            Kind::Optimize => "optimize",
            Kind::Search => "network-search",
            Kind::Scan => "scan",
        }
    }
}

/// A result directory as its designs need it.
pub struct ResultDir {
    pub kind: Kind,
    dir: PathBuf,
    /// The directory as it was named.
    label: String,
    conditions: Conditions,
    /// The conditions' design ids, hashed once.
    ids: DesignIds,
    /// The objectives and constraints the run judged its points by.
    goals: Goals,
    backend: String,
    passive: Named,
    reference_passive: Option<Named>,
    /// Optimize: the network; search: id → (topology name, expression).
    networks: Vec<(String, String, String)>,
    /// Scan: topology name → expression.
    topologies: Vec<(String, String)>,
    /// Scan: the varied parameters.
    columns: Vec<String>,
}

fn named_of_json(v: &serde_json::Value) -> Named {
    Named(
        METRIC_NAMES
            .iter()
            .filter_map(|(n, _)| {
                let x = v.get(n)?;
                Some((n.to_string(), x.as_f64().unwrap_or(f64::NAN)))
            })
            .collect(),
    )
}

fn read_json(path: &Path) -> Result<serde_json::Value, String> {
    let text = crate::files::read_text(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// The backend a context records: `{"backend": "cpu"}` or `"gpu"`.
fn backend_of(context: &serde_json::Value) -> String {
    context["backend"]["backend"]
        .as_str()
        .or_else(|| context["backend"]["name"].as_str())
        .unwrap_or("cpu")
        .to_string()
}

/// The configuration a run's context records.
fn config_of(context: &serde_json::Value, path: &Path) -> Result<Config, String> {
    let c = context.get("config").ok_or_else(|| {
        format!(
            "{}: records no configuration (an earlier isdlab wrote it); run it again to pick its designs",
            path.display()
        )
    })?;
    serde_json::from_value(c.clone()).map_err(|e| format!("{}: config: {e}", path.display()))
}

impl ResultDir {
    /// Opens `dir`: an optimisation's (run.json of kind `suspension`), a
    /// network search's (`network-search`) or a scan's (scan.json).
    pub fn open(dir: &Path) -> Result<ResultDir, String> {
        crate::files::settle_for_reading(dir)?;
        let label = dir.display().to_string();
        if dir.join("scan.json").exists() {
            let r = crate::studies::scan::ScanRecord::read(dir)?;
            let passive = Named(
                METRIC_NAMES
                    .iter()
                    .map(|(n, _)| {
                        (
                            n.to_string(),
                            r.passive.get(*n).copied().flatten().unwrap_or(f64::NAN),
                        )
                    })
                    .collect(),
            );
            return Ok(ResultDir {
                kind: Kind::Scan,
                dir: dir.to_path_buf(),
                label,
                conditions: Conditions::new(&r.config, &r.monte_carlo),
                ids: DesignIds::new(&Conditions::new(&r.config, &r.monte_carlo)),
                goals: Goals::of_config(&r.config)
                    .map_err(|e| format!("{}: {e}", dir.join("scan.json").display()))?,
                backend: r.backend["name"].as_str().unwrap_or("cpu").to_string(),
                passive,
                reference_passive: None,
                networks: Vec::new(),
                topologies: r
                    .topologies
                    .iter()
                    .map(|t| (t.name.clone(), t.expression.clone()))
                    .collect(),
                columns: r.columns.clone(),
            });
        }
        let run_path = dir.join("run.json");
        if !run_path.exists() {
            return Err(format!(
                "{}: no run.json or scan.json: not the directory of optimize, a network search or scan",
                dir.display()
            ));
        }
        let run = read_json(&run_path)?;
        let context = &run["context"];
        let config = config_of(context, &run_path)?;
        let mc: MonteCarlo = match context.get("monte_carlo") {
            Some(m) => serde_json::from_value(m.clone())
                .map_err(|e| format!("{}: monte_carlo: {e}", run_path.display()))?,
            None => MonteCarlo::single(config.road.seed),
        };
        let conditions = Conditions::new(&config, &mc);
        let goals =
            Goals::of_config(&config).map_err(|e| format!("{}: {e}", run_path.display()))?;
        let backend = backend_of(context);
        let (kind, passive, reference_passive, networks) = match context["kind"].as_str() {
            Some("suspension") => {
                let passive = named_of_json(&read_json(&dir.join("passive.json"))?["metrics"]);
                let reference_passive = run
                    .get("confirmation")
                    .map(|c| named_of_json(&c["passive"]));
                let s = |k: &str| context[k].as_str().unwrap_or_default().to_string();
                let network = (String::new(), s("topology"), s("expression"));
                (Kind::Optimize, passive, reference_passive, vec![network])
            }
            Some("network-search") => {
                let passive = named_of_json(&context["passive"]);
                let reference_passive = context.get("reference_passive").map(named_of_json);
                let record = read_json(&dir.join("search.json"))?;
                let networks = record["networks"]
                    .as_array()
                    .map(|a| {
                        a.iter()
                            .map(|n| {
                                let s = |k: &str| n[k].as_str().unwrap_or_default().to_string();
                                (s("id"), s("topology"), s("expression"))
                            })
                            .collect()
                    })
                    .unwrap_or_default();
                (Kind::Search, passive, reference_passive, networks)
            }
            _ => {
                return Err(format!(
                    "{}: a benchmark's run (--problem) has no designs",
                    run_path.display()
                ))
            }
        };
        Ok(ResultDir {
            kind,
            dir: dir.to_path_buf(),
            label,
            ids: DesignIds::new(&conditions),
            conditions,
            goals,
            backend,
            passive,
            reference_passive,
            networks,
            topologies: Vec::new(),
            columns: Vec::new(),
        })
    }

    /// The front's designs (an optimisation's pareto.csv, a search's
    /// combined_pareto.csv, a scan's front over its rows) and the index of
    /// the knee among them.
    pub fn front(&self) -> Result<(Vec<Design>, Option<usize>), String> {
        match self.kind {
            Kind::Optimize => {
                let d = self.rows("pareto.csv")?;
                let knee = d.iter().position(|d| d.origin.knee);
                Ok((d, knee))
            }
            Kind::Search => {
                let d = self.rows("combined_pareto.csv")?;
                let knee = d.iter().position(|d| d.origin.knee);
                Ok((d, knee))
            }
            Kind::Scan => self.scan_front(),
        }
    }

    /// The design whose id begins with `prefix` (4 or more hex digits):
    /// the first row of that id, the front's files first.
    pub fn find(&self, prefix: &str) -> Result<Design, String> {
        let prefix = prefix.trim().to_ascii_lowercase();
        if prefix.len() < 4 || prefix.len() > 16 || !prefix.chars().all(|c| c.is_ascii_hexdigit()) {
            return Err(format!(
                "--id '{}': a design id is 4 to 16 hex digits (the design column)",
                crate::validate::excerpt(&prefix, 80)
            ));
        }
        let mut found: Option<Design> = None;
        let mut ids: Vec<String> = Vec::new();
        for file in self.files()? {
            self.each_row(&file, &mut |row, k| {
                let id = row.text("design").unwrap_or_default();
                if !id.starts_with(&prefix) {
                    return Ok(true);
                }
                if !ids.contains(&id) {
                    ids.push(id);
                }
                if found.is_none() {
                    found = Some(self.design(&file, k, row)?);
                }
                Ok(true)
            })?;
        }
        match (ids.len(), found) {
            (1, Some(mut d)) => {
                // A scan's knee is marked nowhere but its front.
                if self.kind == Kind::Scan {
                    if let (front, Some(k)) = self.scan_front()? {
                        d.origin.knee = front[k].id == d.id;
                    }
                }
                Ok(d)
            }
            (0, _) | (_, None) => Err(format!(
                "--id {prefix}: no design of {} has that id",
                self.label
            )),
            (n, _) => Err(format!(
                "--id {prefix}: {n} designs begin so ({}); give more digits",
                ids.iter()
                    .take(5)
                    .map(|s| s.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
        }
    }

    /// The knee of the front.
    pub fn knee(&self) -> Result<Design, String> {
        let (mut front, knee) = self.front()?;
        match knee {
            Some(k) => Ok(front.swap_remove(k)),
            None => Err(format!(
                "{}: its front has no knee (no feasible point{})",
                self.label,
                if self.backend == "gpu" && self.kind != Kind::Scan {
                    " that the reference confirms"
                } else {
                    ""
                }
            )),
        }
    }

    /// The files whose rows are designs, front first.
    fn files(&self) -> Result<Vec<String>, String> {
        Ok(match self.kind {
            Kind::Optimize => vec!["pareto.csv".into(), "population.csv".into()],
            Kind::Scan => vec!["scan.csv".into()],
            Kind::Search => {
                let mut f = vec!["combined_pareto.csv".to_string()];
                for (id, _, _) in &self.networks {
                    for name in ["pareto.csv", "population.csv"] {
                        f.push(format!("networks/{id}/{name}"));
                    }
                }
                f
            }
        })
    }

    /// The network of a row: (topology name, expression).
    fn network_of(&self, file: &str, row: &Row) -> Result<(String, String), String> {
        match self.kind {
            Kind::Optimize => Ok((self.networks[0].1.clone(), self.networks[0].2.clone())),
            Kind::Search => {
                let id = match file.strip_prefix("networks/") {
                    Some(rest) => rest.split('/').next().unwrap_or_default().to_string(),
                    None => row.text("network").unwrap_or_default(),
                };
                self.networks
                    .iter()
                    .find(|(i, _, _)| *i == id)
                    .map(|(_, t, e)| (t.clone(), e.clone()))
                    .ok_or_else(|| format!("{file}: network {id} is not in search.json"))
            }
            Kind::Scan => {
                let name = row.text("topology").unwrap_or_default();
                self.topologies
                    .iter()
                    .find(|(n, _)| *n == name)
                    .cloned()
                    .ok_or_else(|| format!("{file}: topology '{name}' is not in scan.json"))
            }
        }
    }

    /// The designs of every row of `file`.
    fn rows(&self, file: &str) -> Result<Vec<Design>, String> {
        let mut out = Vec::new();
        self.each_row(file, &mut |row, k| {
            out.push(self.design(file, k, row)?);
            Ok(true)
        })?;
        Ok(out)
    }

    /// Calls `f` with every data row of `file` and its number (from 1).
    fn each_row(
        &self,
        file: &str,
        f: &mut dyn FnMut(&Row, u64) -> Result<bool, String>,
    ) -> Result<(), String> {
        let path = self.dir.join(file);
        crate::files::check_input_file(&path, u64::MAX)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let reader = std::io::BufReader::new(
            std::fs::File::open(&path).map_err(|e| format!("{}: {e}", path.display()))?,
        );
        let mut lines = reader.lines();
        let header = match lines.next() {
            Some(h) => csv_fields(&h.map_err(|e| format!("{}: {e}", path.display()))?),
            None => return Err(format!("{}: empty", path.display())),
        };
        if !header.iter().any(|h| h == "design") {
            return Err(format!(
                "{}: has no design column (an earlier isdlab wrote it); run it again to pick its designs",
                path.display()
            ));
        }
        for (k, line) in lines.enumerate() {
            let line = line.map_err(|e| format!("{}: {e}", path.display()))?;
            let row = Row {
                header: &header,
                fields: csv_fields(&line),
            };
            if row.fields.len() != header.len() {
                return Err(format!(
                    "{}: row {} has {} fields for a header of {}",
                    path.display(),
                    k + 1,
                    row.fields.len(),
                    header.len()
                ));
            }
            if !f(&row, k as u64 + 1)? {
                break;
            }
        }
        Ok(())
    }

    /// The values a row sets on top of the configuration's: an
    /// optimisation's variables, a search's `parameters`, a scan's varied
    /// columns.
    fn on_top(
        &self,
        file: &str,
        row: &Row,
        network: &Network,
    ) -> Result<Vec<(&'static SuspensionParam, f64)>, String> {
        let bad = |m: String| format!("{file}: {m}");
        match self.kind {
            Kind::Scan => self
                .columns
                .iter()
                .map(|c| {
                    let p =
                        suspension_param(c).ok_or_else(|| bad(format!("unknown column {c}")))?;
                    Ok((
                        p,
                        row.number(c)
                            .ok_or_else(|| bad(format!("no value of {c}")))?,
                    ))
                })
                .collect(),
            Kind::Search if !file.starts_with("networks/") => {
                let text = row.text("parameters").unwrap_or_default();
                text.split(',')
                    .filter(|p| !p.is_empty())
                    .map(|p| {
                        let (n, v) = p
                            .split_once('=')
                            .ok_or_else(|| bad(format!("parameters '{text}'")))?;
                        let param = suspension_param(n)
                            .ok_or_else(|| bad(format!("unknown parameter {n}")))?;
                        let v: f64 = v.parse().map_err(|_| bad(format!("parameters '{text}'")))?;
                        Ok((param, v))
                    })
                    .collect()
            }
            _ => crate::model::suspension::network_params(network)
                .into_iter()
                .map(|p| {
                    Ok((
                        p,
                        row.number(p.name)
                            .ok_or_else(|| bad(format!("no value of {}", p.name)))?,
                    ))
                })
                .collect(),
        }
    }

    /// The design of one row.
    fn design(&self, file: &str, number: u64, row: &Row) -> Result<Design, String> {
        let (topology, expression) = self.network_of(file, row)?;
        let network = parse(&expression).map_err(|e| format!("{file}: {expression}: {e}"))?;
        let on_top = self.on_top(file, row, &network)?;
        let mut params = self.conditions.config.suspension;
        for (p, v) in &on_top {
            p.assign(&mut params, *v);
        }
        let setters: Vec<&'static SuspensionParam> = on_top.iter().map(|(p, _)| *p).collect();
        let drawn = self.ids.drawn(&network, &setters);
        let id = self.ids.id(&network, &params, &drawn);
        let recorded = row.text("design").unwrap_or_default();
        if recorded != id {
            return Err(format!(
                "{}: row {number}: its design column {recorded} does not match its values and the run's conditions ({id}): the file was edited",
                self.dir.join(file).display()
            ));
        }
        let statistical = self.kind == Kind::Scan && self.conditions.mc.is_statistical();
        let metrics = Named(
            METRIC_NAMES
                .iter()
                .filter_map(|(n, _)| {
                    let col = if statistical {
                        format!("{n}_mean")
                    } else {
                        n.to_string()
                    };
                    row.has(&col)
                        .then(|| (n.to_string(), row.number(&col).unwrap_or(f64::NAN)))
                })
                .collect(),
        );
        let cv = match row.number("cv") {
            Some(cv) => Some(cv),
            None if self.kind == Kind::Scan => Some(self.scan_cv(&metrics)),
            None => None,
        };
        let reference = row.has("confirmed").then(|| {
            let names = self.goals.reported();
            ReferenceValues {
                backend: "cpu".into(),
                confirmed: row.text("confirmed").as_deref() == Some("1"),
                cv: row.number("ref_cv").unwrap_or(f64::NAN),
                within_tolerance: row
                    .text("within_tolerance")
                    .unwrap_or_default()
                    .split(';')
                    .filter(|s| !s.is_empty())
                    .map(String::from)
                    .collect(),
                metrics: Named(
                    names
                        .iter()
                        .map(|n| {
                            (
                                n.to_string(),
                                row.number(&format!("ref_{n}")).unwrap_or(f64::NAN),
                            )
                        })
                        .collect(),
                ),
                passive: self.reference_passive.clone().unwrap_or_default(),
            }
        });
        Ok(Design {
            id,
            expression,
            topology,
            preset: preset_of(&network).map(str::to_string),
            values: network_values(&network, &params),
            drawn,
            conditions: self.conditions.clone(),
            backend: self.backend.clone(),
            origin: Origin {
                source: self.kind.name().into(),
                directory: self.label.clone(),
                file: file.to_string(),
                row: number,
                knee: row.text("knee").as_deref() == Some("1"),
            },
            objectives: self
                .goals
                .objectives()
                .iter()
                .map(|s| s.to_string())
                .collect(),
            metrics,
            cv,
            passive: self.passive.clone(),
            reference,
            isdlab: env!("CARGO_PKG_VERSION").into(),
        })
    }

    /// The total constraint violation of a scan row's metrics against the
    /// scan's passive reference (NaN metrics: infinite).
    fn scan_cv(&self, metrics: &Named) -> f64 {
        let m = |n: &Named| {
            Metrics::from_array(std::array::from_fn(|k| {
                n.get(METRIC_NAMES[k].0).unwrap_or(f64::NAN)
            }))
        };
        crate::opt::Evaluated {
            f: Vec::new(),
            g: self.goals.constraint_values(&m(metrics), &m(&self.passive)),
            extra: Vec::new(),
        }
        .cv()
    }

    /// A scan's front: its feasible rows, non-dominated in the
    /// objectives, in row order; the knee among them.
    fn scan_front(&self) -> Result<(Vec<Design>, Option<usize>), String> {
        let statistical = self.conditions.mc.is_statistical();
        let col = |n: &str| {
            if statistical {
                format!("{n}_mean")
            } else {
                n.to_string()
            }
        };
        let passive = Metrics::from_array(std::array::from_fn(|k| {
            self.passive.get(METRIC_NAMES[k].0).unwrap_or(f64::NAN)
        }));
        // (row number, objectives, fields) of the front so far.
        let mut front: Vec<(u64, Vec<f64>, Vec<String>)> = Vec::new();
        let mut header: Vec<String> = Vec::new();
        self.each_row("scan.csv", &mut |row, k| {
            if header.is_empty() {
                header = row.header.to_vec();
            }
            let m = Metrics::from_array(std::array::from_fn(|j| {
                row.number(&col(METRIC_NAMES[j].0)).unwrap_or(f64::NAN)
            }));
            let g = self.goals.constraint_values(&m, &passive);
            if !g.iter().all(|g| *g <= 0.0) {
                return Ok(true);
            }
            let f = self.goals.objective_values(&m);
            if front.iter().any(|(_, q, _)| dominates(q, &f) || *q == f) {
                return Ok(true);
            }
            front.retain(|(_, q, _)| !dominates(&f, q));
            front.push((k, f, row.fields.clone()));
            Ok(true)
        })?;
        let reference = self.goals.objective_values(&passive);
        let knee = crate::studies::design::knee(
            front.iter().map(|(_, f, _)| (f.as_slice(), true)),
            &reference,
        );
        let designs = front
            .iter()
            .enumerate()
            .map(|(j, (k, _, fields))| {
                let row = Row {
                    header: &header,
                    fields: fields.clone(),
                };
                let mut d = self.design("scan.csv", *k, &row)?;
                d.origin.knee = knee == Some(j);
                Ok(d)
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok((designs, knee))
    }
}

/// One data row and its header.
struct Row<'a> {
    header: &'a [String],
    fields: Vec<String>,
}

impl Row<'_> {
    fn has(&self, name: &str) -> bool {
        self.header.iter().any(|h| h == name)
    }
    fn text(&self, name: &str) -> Option<String> {
        let k = self.header.iter().position(|h| h == name)?;
        self.fields.get(k).cloned()
    }
    /// A numeric field; NaN where empty (a diverged run's metric).
    fn number(&self, name: &str) -> Option<f64> {
        let t = self.text(name)?;
        if t.is_empty() {
            return Some(f64::NAN);
        }
        t.parse().ok()
    }
}

/// The listing of a front as `isdlab design DIR --json` prints it: the
/// directory `dir` (of `kind`), its knee's id and every design.
pub fn front_json(
    dir: &Path,
    kind: Kind,
    designs: &[Design],
    knee: Option<usize>,
) -> serde_json::Value {
    serde_json::json!({
        "directory": dir.display().to_string(),
        "kind": kind.name(),
        "knee": knee.map(|k| designs[k].id.clone()),
        "designs": designs.iter().map(|d| d.to_json()).collect::<Vec<_>>(),
    })
}

impl ResultDir {
    /// The listing of a front: one line per design, the knee marked, with
    /// each judged metric's change against passive (objectives first).
    pub fn listing(&self, designs: &[Design], knee: Option<usize>) -> String {
        let confirmed = designs.iter().any(|d| d.reference.is_some());
        let metrics = self.goals.reported();
        let heads: Vec<String> = metrics
            .iter()
            .map(|n| format!("{} %", short_name(n)))
            .collect();
        let widths: Vec<usize> = heads.iter().map(|h| h.chars().count().max(8)).collect();
        let mut s = format!("{:<16}  {:<4}", "design", "knee");
        for (h, w) in heads.iter().zip(&widths) {
            s.push_str(&format!("  {h:>w$}"));
        }
        s.push_str(&format!(
            "{}  network; values\n",
            if confirmed { "  confirmed" } else { "" }
        ));
        for (k, d) in designs.iter().enumerate() {
            let changes = d.changes();
            let ch = |n: &str| {
                changes
                    .iter()
                    .find(|(m, _)| m == n)
                    .and_then(|(_, c)| *c)
                    .map(|c| format!("{c:+.2}"))
                    .unwrap_or_else(|| "-".into())
            };
            let conf = match &d.reference {
                Some(r) if !r.confirmed => "  no       ",
                Some(r) if !r.within_tolerance.is_empty() => "  tolerance",
                Some(_) => "  yes      ",
                None if confirmed => "  -        ",
                None => "",
            };
            s.push_str(&format!(
                "{:<16}  {:<4}",
                d.id,
                if knee == Some(k) { "*" } else { "" }
            ));
            for (n, w) in metrics.iter().zip(&widths) {
                s.push_str(&format!("  {:>w$}", ch(n)));
            }
            s.push_str(&format!(
                "{conf}  {}{}; {}\n",
                d.expression,
                d.preset
                    .as_ref()
                    .map(|p| format!(" ({p})"))
                    .unwrap_or_default(),
                d.params_text()
            ));
        }
        let objectives: Vec<&str> = self
            .goals
            .objectives()
            .iter()
            .map(|o| short_name(o))
            .collect();
        s.push_str(&format!(
            "{} designs on the front{}; the knee (*) maximises the smallest improvement over passive across {}\n",
            designs.len(),
            if confirmed { " (confirmed: whether the cpu f64 reference finds the point feasible; tolerance: a constraint decided within the cross-check's tolerance)" } else { "" },
            and_list(&objectives)
        ));
        s
    }
}

/// `a`, `a and b`, `a, b and c`.
fn and_list(items: &[&str]) -> String {
    match items {
        [] => String::new(),
        [a] => a.to_string(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_undo_csv_text() {
        use crate::studies::scan::csv_text;
        let a = ["K | b1 - (k1 | c1)", "kf=1,kr=2", "say \"hi\"", ""];
        let line = a.iter().map(|s| csv_text(s)).collect::<Vec<_>>().join(",");
        assert_eq!(csv_fields(&line), a);
    }
}
