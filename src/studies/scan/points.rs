//! The points of a scan: grid axes, lists of parameter sets from a CSV
//! file, and the deterministic shards that split them.

use std::fs::File;
use std::io::{BufRead, BufReader};
use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use crate::config::SUSPENSION_PARAM_NAMES;
use crate::model::suspension::suspension_param;

use super::{bad, ScanError};

/// Most points of one scan (all shards together).
pub(crate) const MAX_POINTS: u64 = 1_000_000_000_000;
/// Most bytes of a `--points` file: 4 GiB.
pub(crate) const MAX_POINTS_FILE_BYTES: u64 = 4 << 30;
/// Most values on one grid axis.
pub(crate) const MAX_AXIS_POINTS: usize = 10_000_000;

/// One axis of a grid: the parameters it sets (several for the inertance
/// sweep, b_f = b_r) and its values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    pub(crate) fn parse(
        label: &str,
        params: &[&str],
        text: &str,
        flag: &str,
    ) -> Result<Axis, ScanError> {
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
    pub(crate) fn value(&self, i: usize) -> f64 {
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
    pub(crate) fn inertance(text: &str) -> Result<Points, ScanError> {
        Ok(Points::Grid(vec![Axis::parse(
            "inertance",
            &["bf", "br"],
            text,
            "--inertance",
        )?]))
    }

    /// `--grid bf=0:5000:101,br=0:5000:101`.
    pub(crate) fn grid(text: &str) -> Result<Points, ScanError> {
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
    pub(crate) fn from_csv(path: &Path) -> Result<Points, ScanError> {
        let file = path.display().to_string();
        let unreadable = |e: std::io::Error| bad("--points", format!("{file}: {e}"));
        crate::files::check_input_file(path, MAX_POINTS_FILE_BYTES).map_err(unreadable)?;
        let f = File::open(path).map_err(unreadable)?;
        let mut lines = BufReader::new(f).lines();
        let header = lines
            .next()
            .transpose()
            .map_err(unreadable)?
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
            let line = line.map_err(unreadable)?;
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
                        format!(
                            "{file} line {}: '{}' is not a row of numbers",
                            n + 2,
                            crate::validate::excerpt(&line, 80)
                        ),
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
    pub(crate) fn len(&self) -> u64 {
        match self {
            Points::Grid(axes) => axes
                .iter()
                .try_fold(1u64, |n, a| n.checked_mul(a.count as u64))
                .unwrap_or(u64::MAX),
            Points::List { rows, .. } => rows.len() as u64,
        }
    }

    /// The varied parameters, in column order.
    pub(crate) fn columns(&self) -> Vec<String> {
        match self {
            Points::Grid(axes) => axes.iter().flat_map(|a| a.params.clone()).collect(),
            Points::List { params, .. } => params.clone(),
        }
    }

    /// The values of parameter set `g`, in column order.
    pub(crate) fn values(&self, g: u64) -> Vec<f64> {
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
    pub(crate) fn to_json(&self) -> Value {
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
    pub(crate) fn range(&self, total: u64) -> (u64, u64) {
        let at = |k: u64| ((total as u128 * k as u128) / self.count as u128) as u64;
        (at(self.index - 1), at(self.index))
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
}
