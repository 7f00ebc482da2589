//! A design's re-run (`simulate --design`) checked against its row: bit
//! for bit on the cpu reference, within the cross-check's tolerance where
//! a GPU ran either.

use super::{Conditions, Design};
use crate::engine::metrics::{Metrics, METRIC_NAMES};

/// A design's re-run (`simulate --design`) against the values its row
/// recorded.
#[derive(Clone, Debug, PartialEq)]
pub struct RerunCheck {
    /// The design file.
    pub file: String,
    /// The id the file records, and that of its contents now.
    pub id: String,
    pub current_id: String,
    /// The backends of the row and of the re-run.
    pub recorded_backend: String,
    pub backend: String,
    /// Why the values were not compared (the file was edited, or flags
    /// changed the conditions); None where they were.
    pub not_compared: Option<String>,
    /// Per recorded metric: name, recorded, re-run, relative difference
    /// (the cross-check's measure).
    pub values: Vec<(String, f64, f64, f64)>,
    /// Every value equal bit for bit.
    pub exact: bool,
    /// The largest difference as a share of its cross-check tolerance.
    pub worst_ratio: f64,
    /// Exact where row and re-run are both on the cpu reference; within
    /// the cross-check's tolerance where either ran on the GPU.
    pub reproduces: bool,
}

/// Checks a re-run of `design` (its metrics `rerun`: the nominal run's, or
/// the means over the realisations of a robust design) under
/// `conditions` on `backend`.
pub(crate) fn check_rerun(
    design: &Design,
    file: &str,
    rerun: &Metrics,
    conditions: &Conditions,
    backend: &str,
) -> RerunCheck {
    let current_id = design.current_id().unwrap_or_default();
    let mut check = RerunCheck {
        file: file.to_string(),
        id: design.id.clone(),
        current_id: current_id.clone(),
        recorded_backend: design.backend.clone(),
        backend: backend.to_string(),
        not_compared: None,
        values: Vec::new(),
        exact: false,
        worst_ratio: f64::NAN,
        reproduces: false,
    };
    if current_id != design.id {
        check.not_compared = Some(format!(
            "the file's values or conditions were edited: they are design {current_id} now"
        ));
        return check;
    }
    if *conditions != design.conditions {
        check.not_compared = Some(
            "flags changed the design's conditions (road, manoeuvre, Monte Carlo set, …)".into(),
        );
        return check;
    }
    let u0 = conditions.config.maneuver.speed;
    let now = rerun.to_array();
    let mut exact = true;
    let mut worst: f64 = 0.0;
    for (name, recorded) in &design.metrics.0 {
        let Some(k) = METRIC_NAMES.iter().position(|(n, _)| n == name) else {
            continue;
        };
        let same = now[k].to_bits() == recorded.to_bits() || (now[k].is_nan() && recorded.is_nan());
        exact &= same;
        let rel = if same {
            0.0
        } else {
            crate::studies::crosscheck::metric_diff(k, now[k], *recorded, u0)
        };
        let rel = if rel.is_nan() { f64::INFINITY } else { rel };
        worst = worst.max(rel / crate::studies::crosscheck::tolerance_of(name));
        check.values.push((name.clone(), *recorded, now[k], rel));
    }
    check.exact = exact;
    check.worst_ratio = worst;
    check.reproduces = if backend == "cpu" && design.backend == "cpu" {
        exact
    } else {
        worst <= 1.0
    };
    check
}

impl RerunCheck {
    /// The check's lines under `simulate`'s table.
    pub(crate) fn table(&self) -> String {
        let head = format!("design {} ({})", self.id, self.file);
        if let Some(why) = &self.not_compared {
            return format!("{head}: not compared with its recorded values: {why}\n");
        }
        let n = self.values.len();
        let on = if self.backend == self.recorded_backend {
            format!("backend {}", self.backend)
        } else {
            format!(
                "recorded on {}, re-run on {}",
                self.recorded_backend, self.backend
            )
        };
        let worst = self
            .values
            .iter()
            .max_by(|a, b| a.3.total_cmp(&b.3))
            .map(|(name, rec, now, rel)| {
                format!("{name}: recorded {rec}, re-run {now}, relative {rel:.2e}")
            })
            .unwrap_or_default();
        if self.exact {
            format!("{head}: reproduces its row exactly ({n} of {n} values bit for bit, {on})\n")
        } else if self.reproduces {
            format!(
                "{head}: reproduces its row within the cross-check's tolerance ({on}; worst {worst}, {} of its tolerance)\n",
                share(self.worst_ratio)
            )
        } else {
            format!(
                "{head}: does NOT reproduce its row ({on}; worst {worst}, {} times its tolerance)\n",
                share(self.worst_ratio)
            )
        }
    }

    /// `design_check` of `simulate --json`.
    pub fn to_json(&self) -> serde_json::Value {
        use crate::json::json_number;
        serde_json::json!({
            "file": self.file,
            "id": self.id,
            "current_id": self.current_id,
            "recorded_backend": self.recorded_backend,
            "backend": self.backend,
            "compared": self.not_compared.is_none(),
            "not_compared": self.not_compared,
            "exact": self.exact,
            "reproduces": self.reproduces,
            "worst_ratio": json_number(self.worst_ratio),
            "values": self.values.iter().map(|(n, a, b, r)| serde_json::json!({
                "metric": n, "recorded": json_number(*a), "rerun": json_number(*b), "rel_diff": json_number(*r),
            })).collect::<Vec<_>>(),
        })
    }
}

/// A ratio readable at any size: 0.42, 3.1e-4.
fn share(x: f64) -> String {
    if x == 0.0 || (0.01..1e4).contains(&x) {
        format!("{x:.2}")
    } else {
        format!("{x:.1e}")
    }
}
