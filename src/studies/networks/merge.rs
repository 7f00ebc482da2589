//! `isdlab merge` of a sharded network search: every shard of one search
//! once, finished, read and checked before anything is written.

use std::path::{Path, PathBuf};

use super::{island_dir, SearchNetwork, SearchOutcome, SearchRecord};
use crate::opt::nsga2::RunState;
use crate::studies::confirm::Confirmation;
use crate::studies::scan::Shard;
use crate::studies::shards::{check_shard_set, ShardOf};

/// Whether `dir` holds a network search (its `search.json`).
pub(crate) fn is_search(dir: &Path) -> bool {
    dir.join("search.json").exists()
}

/// The shards of one network search, read and checked.
pub(crate) struct SearchShards {
    dirs: Vec<PathBuf>,
    records: Vec<SearchRecord>,
    /// Every island's final state, in network order.
    states: Vec<RunState>,
    /// The shards' summed wall time, s.
    wall_time_s: f64,
    /// The search's context (run.json's).
    context: serde_json::Value,
}

fn fail(path: &Path, message: impl std::fmt::Display) -> String {
    format!("{}: {message}", path.display())
}

/// A shard's record, once a commit a crash interrupted there is finished.
fn read_record(dir: &Path) -> Result<SearchRecord, String> {
    crate::files::settle_for_reading(dir)?;
    let path = dir.join("search.json");
    let text = crate::files::read_text(&path).map_err(|e| fail(&path, e))?;
    serde_json::from_str(&text)
        .map_err(|e| fail(&path, format!("not a network search's record: {e}")))
}

/// What identifies a shard's search: its fingerprint, networks and
/// settings.
fn identity(r: &SearchRecord) -> String {
    let body = serde_json::json!([r.fingerprint, r.networks, r.settings]);
    crate::hash::fnv1a(&body.to_string()).to_string()
}

/// What merge reads of a shard's run.json.
#[derive(serde::Deserialize)]
struct ShardRun {
    wall_time_s: f64,
    context: serde_json::Value,
}

impl SearchShards {
    /// Reads and checks the shards in `dirs`: shards of one search, each
    /// once, none missing, each finished and holding its part of the
    /// split, every island's checkpoint checked. The error names the
    /// directory or file.
    pub(crate) fn read(dirs: &[PathBuf]) -> Result<SearchShards, String> {
        let records: Vec<SearchRecord> = dirs
            .iter()
            .map(|d| read_record(d))
            .collect::<Result<_, _>>()?;
        let ids: Vec<String> = records.iter().map(identity).collect();
        let mut of = Vec::new();
        for ((dir, r), id) in dirs.iter().zip(&records).zip(&ids) {
            let shard = Shard::parse(&r.shard).map_err(|e| fail(dir, e))?;
            of.push(ShardOf {
                dir,
                shard,
                identity: id,
            });
        }
        check_shard_set(&of, "search")?;
        let n = records[0].networks.len() as u64;
        for (s, r) in of.iter().zip(&records) {
            let (a, b) = s.shard.range(n);
            if (r.first, r.end) != (a as usize, b as usize) {
                return Err(fail(
                    s.dir,
                    format!(
                        "shard {} holds networks {}..{}, not the {a}..{b} of its split",
                        r.shard, r.first, r.end
                    ),
                ));
            }
            if !r.finished {
                return Err(fail(
                    s.dir,
                    format!(
                        "shard {} is unfinished (generation {}); run it to the end (--resume) first",
                        r.shard, r.generation
                    ),
                ));
            }
        }
        let mut shards = SearchShards {
            dirs: dirs.to_vec(),
            records,
            states: Vec::new(),
            wall_time_s: 0.0,
            context: serde_json::Value::Null,
        };
        shards.read_islands()?;
        Ok(shards)
    }

    /// Every island's final state (its checksum and generation checked),
    /// the shards' summed wall time and the search's context.
    fn read_islands(&mut self) -> Result<(), String> {
        let networks = &self.records[0].networks;
        let mut states: Vec<Option<RunState>> = vec![None; networks.len()];
        for (dir, r) in self.dirs.iter().zip(&self.records) {
            for (k, slot) in states.iter_mut().enumerate().take(r.end).skip(r.first) {
                let src = island_dir(dir, &networks[k].id);
                crate::files::settle_for_reading(&src)?;
                let path = src.join("checkpoint.json");
                let text = crate::files::read_text(&path).map_err(|e| fail(&path, e))?;
                let state: RunState = serde_json::from_str(&text).map_err(|e| fail(&path, e))?;
                if state.checksum != crate::opt::run::checksum(&state) {
                    return Err(fail(&path, "its checksum does not match its contents"));
                }
                if state.generation != r.generation {
                    return Err(fail(
                        &path,
                        format!(
                            "it is at generation {}, the shard at {}",
                            state.generation, r.generation
                        ),
                    ));
                }
                *slot = Some(state);
            }
            let run_path = dir.join("run.json");
            let run: ShardRun = crate::files::read_text(&run_path)
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok())
                .ok_or_else(|| {
                    fail(
                        &run_path,
                        "missing, or without wall_time_s and context; the shard did not finish",
                    )
                })?;
            self.wall_time_s += run.wall_time_s;
            self.context = run.context;
        }
        self.states = states
            .into_iter()
            .enumerate()
            .map(|(k, s)| s.ok_or_else(|| format!("network {} is in no shard", networks[k].id)))
            .collect::<Result<_, _>>()?;
        Ok(())
    }

    /// Each island's directory in its shard, with the network: what the
    /// merge copies.
    pub(crate) fn islands(&self) -> impl Iterator<Item = (&SearchNetwork, PathBuf)> + '_ {
        let networks = &self.records[0].networks;
        self.dirs
            .iter()
            .zip(&self.records)
            .flat_map(move |(dir, r)| {
                networks[r.first..r.end]
                    .iter()
                    .map(move |net| (net, island_dir(dir, &net.id)))
            })
    }

    /// The search's context (run.json's `context`).
    pub(crate) fn context(&self) -> &serde_json::Value {
        &self.context
    }

    /// The merged search: every island, the record of the whole (shard
    /// 1/1, not yet marked finished) and the shards' summed wall time,
    /// with the islands' confirmations as read from the merged directory.
    pub(crate) fn outcome(&self, confirmations: Vec<Option<Confirmation>>) -> SearchOutcome {
        let first = &self.records[0];
        let generation = self.states.iter().map(|s| s.generation).min().unwrap_or(0);
        SearchOutcome {
            networks: first.networks.clone(),
            states: self.states.clone(),
            models: Vec::new(),
            record: SearchRecord {
                shard: "1/1".into(),
                first: 0,
                end: first.networks.len(),
                generation,
                finished: false,
                ..first.clone()
            },
            wall_time_s: self.wall_time_s,
            confirmations,
        }
    }

    /// The networks and their states, for reading the confirmations.
    pub(crate) fn networks_and_states(&self) -> (&[SearchNetwork], &[RunState]) {
        (&self.records[0].networks, &self.states)
    }
}
