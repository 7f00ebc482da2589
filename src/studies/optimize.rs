//! The paper's suspension optimisation (docs/model.md §7) as a [`Problem`]: one
//! batch of lanes per generation through any [`BatchEvaluator`].
//!
//! Variables: the front and rear values of the network's elements within
//! the box ([`network_params`]: [k_f, k_r, c_f, c_r, b_f, b_r] for the
//! paper's layouts, c and b only without an auxiliary spring; k1f, k1r, …
//! for indexed elements); objectives BA, RA,
//! PA; constraints BA < BA_p, RA < RA_p, PA < PA_p, DTL ≤ DTL_p, SWS ≤ SWS_p
//! against the passive suspension on the same vehicle and road, written as
//! g = metric/passive − 1 ≤ 0 (relative, so the five are comparable). A
//! strict inequality is met by requiring g ≤ −1e-9. A lane that diverges is
//! infeasible (violation 1e3 per constraint) with objectives 1e9.

use std::sync::Arc;

use crate::config::Config;
use crate::engine::batch::{BatchEvaluator, LaneResult};
use crate::engine::lane::Lane;
use crate::engine::metrics::Metrics;
use crate::model::network::Topology;
use crate::model::suspension::{network_params, SuspensionParam};

use crate::engine::metrics::METRIC_NAMES;
use crate::opt::{Evaluated, OptError, Problem};
use crate::studies::montecarlo::MonteCarlo;
use crate::studies::scan::{
    evaluate_points, passive_reference, summarise, Points, ScanError, ScanSpec, Shard,
};

/// A scan error inside the optimiser: engine errors keep their kind, bad
/// input is a setting error.
fn scan_error(e: ScanError) -> OptError {
    match e {
        ScanError::Engine(e) => OptError::Engine(e),
        ScanError::Config(c) => OptError::Engine(c.into()),
        other => OptError::Setting {
            field: "monte carlo".into(),
            value: other.to_string(),
            allowed: "a valid Monte Carlo set".into(),
        },
    }
}

/// The objectives (docs/model.md §7), minimised.
pub const OBJECTIVES: [&str; 3] = ["body_acc_rms", "roll_acc_rms", "pitch_acc_rms"];

/// The constrained metrics against the passive reference, in constraint
/// order, with whether the constraint is strict (`<`) or not (`≤`).
pub const CONSTRAINTS: [(&str, bool); 5] = [
    ("body_acc_rms", true),
    ("roll_acc_rms", true),
    ("pitch_acc_rms", true),
    ("dtl_rms", false),
    ("sws_rms", false),
];

/// Names of the five reported metrics (extra columns of pareto.csv): the
/// constrained ones, in constraint order.
pub const EXTRA_METRICS: [&str; 5] = {
    let mut names = [""; 5];
    let mut i = 0;
    while i < 5 {
        names[i] = CONSTRAINTS[i].0;
        i += 1;
    }
    names
};

/// A metric by schema name (the names above are checked by a test).
fn metric(m: &Metrics, name: &str) -> f64 {
    m.get(name).unwrap_or(f64::NAN)
}

/// Margin that turns the strict "<" constraints into "≤ −margin".
const STRICT: f64 = 1e-9;

pub struct SuspensionProblem<'a> {
    pub config: Config,
    pub topology: Arc<Topology>,
    pub road_seed: u64,
    pub passive: Metrics,
    backend: &'a mut dyn BatchEvaluator,
    /// The optimised parameters' table entries ([`network_params`]),
    /// resolved once: a decision vector goes straight into the lane's
    /// parameters.
    setters: Vec<&'static SuspensionParam>,
    /// Robust design: objectives and constraints on the means over these
    /// realisations (None: the one road of `road_seed`).
    monte_carlo: Option<MonteCarlo>,
}

/// The metrics whose spread over the realisations a robust run reports per
/// point (extra columns `{name}_sd`): the objectives and the constrained
/// metrics.
pub const SPREAD_METRICS: [&str; 5] = EXTRA_METRICS;

impl<'a> SuspensionProblem<'a> {
    /// Builds the problem and simulates the passive reference.
    pub fn new(
        config: Config,
        topology: Arc<Topology>,
        road_seed: u64,
        backend: &'a mut dyn BatchEvaluator,
    ) -> Result<SuspensionProblem<'a>, OptError> {
        config
            .validate()
            .map_err(crate::engine::EngineError::from)?;
        let passive_topology =
            Arc::new(crate::model::network::preset("passive").expect("preset passive exists"));
        let lane = Lane {
            topology: passive_topology,
            params: config.suspension,
            road_seed,
        };
        let r = backend.evaluate(&config, &[lane])?;
        if r[0].diverged {
            return Err(OptError::Setting {
                field: "passive reference".into(),
                value: "diverged".into(),
                allowed: "a passive run that stays stable (check the manoeuvre and vehicle)".into(),
            });
        }
        let setters = network_params(&topology.network);
        Ok(SuspensionProblem {
            passive: r[0].metrics,
            config,
            topology,
            road_seed,
            backend,
            setters,
            monte_carlo: None,
        })
    }

    /// Robust design over a Monte Carlo set: the passive reference becomes
    /// the mean over the realisations, every point is evaluated on all of
    /// them, objectives and constraints apply to the means, and each
    /// point's spread (sd) is reported. A point that diverges on any
    /// realisation is infeasible.
    pub fn with_monte_carlo(mut self, mc: MonteCarlo) -> Result<Self, OptError> {
        if !mc.is_statistical() {
            return Ok(self);
        }
        let spec = self.spec(&mc, Vec::new());
        let (passive, diverged) = passive_reference(&spec, self.backend).map_err(scan_error)?;
        if diverged > 0 || passive.to_array().iter().any(|v| !v.is_finite()) {
            return Err(OptError::Setting {
                field: "passive reference".into(),
                value: "diverged".into(),
                allowed: "a passive run that stays stable on every realisation".into(),
            });
        }
        self.passive = passive;
        self.monte_carlo = Some(mc);
        Ok(self)
    }

    /// The scan spec of a set of decision vectors on `mc`.
    fn spec(&self, mc: &MonteCarlo, xs: Vec<Vec<f64>>) -> ScanSpec {
        ScanSpec {
            config: self.config.clone(),
            topologies: vec![self.topology.clone()],
            points: Points::List {
                file: String::new(),
                params: self.setters.iter().map(|p| p.name.to_string()).collect(),
                rows: xs,
            },
            mc: mc.clone(),
            shard: Shard::WHOLE,
        }
    }

    fn evaluated(&self, r: &LaneResult) -> Evaluated {
        let p = &self.passive;
        if r.diverged {
            return Evaluated {
                f: vec![1e9; OBJECTIVES.len()],
                g: vec![1e3; CONSTRAINTS.len()],
                extra: vec![f64::NAN; EXTRA_METRICS.len()],
            };
        }
        let m = &r.metrics;
        // Relative to the passive value; a zero passive value (e.g. a flat
        // road) falls back to an absolute comparison.
        let rel = |v: f64, passive: f64| (v - passive) / passive.abs().max(1e-12);
        let g = CONSTRAINTS
            .iter()
            .map(|&(name, strict)| {
                rel(metric(m, name), metric(p, name)) + if strict { STRICT } else { 0.0 }
            })
            .collect();
        Evaluated {
            f: OBJECTIVES.iter().map(|n| metric(m, n)).collect(),
            g,
            extra: EXTRA_METRICS.iter().map(|n| metric(m, n)).collect(),
        }
    }

    /// The hypervolume reference point: the passive objectives.
    pub fn reference_point(&self) -> Vec<f64> {
        OBJECTIVES
            .iter()
            .map(|n| metric(&self.passive, n))
            .collect()
    }
}

impl Problem for SuspensionProblem<'_> {
    fn obj_units(&self) -> Vec<String> {
        OBJECTIVES
            .iter()
            .map(|n| {
                crate::engine::metrics::METRIC_NAMES
                    .iter()
                    .find(|(m, _)| m == n)
                    .map(|(_, u)| u.to_string())
                    .unwrap_or_default()
            })
            .collect()
    }
    fn reference_objectives(&self) -> Option<Vec<f64>> {
        Some(self.reference_point())
    }
    fn name(&self) -> String {
        format!("suspension:{}", self.topology.name)
    }
    fn var_names(&self) -> Vec<String> {
        self.setters.iter().map(|p| p.name.to_string()).collect()
    }
    fn obj_names(&self) -> Vec<String> {
        OBJECTIVES.iter().map(|s| s.to_string()).collect()
    }
    fn n_constr(&self) -> usize {
        CONSTRAINTS.len()
    }
    fn extra_names(&self) -> Vec<String> {
        let mut names: Vec<String> = EXTRA_METRICS.iter().map(|s| s.to_string()).collect();
        if self.monte_carlo.is_some() {
            names.extend(SPREAD_METRICS.iter().map(|s| format!("{s}_sd")));
        }
        names
    }
    fn fingerprint(&self) -> String {
        let mut v = serde_json::json!({
            "problem": self.name(),
            "expression": self.topology.expression,
            "road_seed": self.road_seed,
            "backend": self.backend.backend_name(),
            "config": self.config,
        });
        if let Some(mc) = &self.monte_carlo {
            v["monte_carlo"] = serde_json::json!(mc);
        }
        v.to_string()
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let range = |p: &&SuspensionParam| p.box_range.unwrap_or((0.0, 0.0));
        (
            self.setters.iter().map(|p| range(p).0).collect(),
            self.setters.iter().map(|p| range(p).1).collect(),
        )
    }
    fn evaluate(&mut self, xs: &[Vec<f64>]) -> Result<Vec<Evaluated>, OptError> {
        if let Some(mc) = self.monte_carlo.clone() {
            let n = xs.len() as u64;
            let spec = self.spec(&mc, xs.to_vec());
            let chunk = evaluate_points(&spec, self.backend, 0, n).map_err(scan_error)?;
            return Ok(chunk
                .results
                .iter()
                .map(|per_real| {
                    let diverged = per_real.iter().any(|r| r.diverged);
                    let s = summarise(per_real);
                    let mean = LaneResult {
                        metrics: Metrics::from_array(std::array::from_fn(|k| s[k].mean)),
                        diverged,
                        diverged_at_s: None,
                    };
                    let mut e = self.evaluated(&mean);
                    e.extra.extend(SPREAD_METRICS.iter().map(|n| {
                        if diverged {
                            f64::NAN
                        } else {
                            let k = METRIC_NAMES.iter().position(|(m, _)| m == n).unwrap_or(0);
                            s[k].sd
                        }
                    }));
                    e
                })
                .collect());
        }
        let lanes: Vec<Lane> = xs
            .iter()
            .map(|x| {
                let mut p = self.config.suspension;
                for (param, &v) in self.setters.iter().zip(x) {
                    // Inside the box (the optimiser bounds it); the lane's
                    // build validates the whole set.
                    param.assign(&mut p, v);
                }
                Lane {
                    topology: self.topology.clone(),
                    params: p,
                    road_seed: self.road_seed,
                }
            })
            .collect();
        let results = self.backend.evaluate(&self.config, &lanes)?;
        Ok(results.iter().map(|r| self.evaluated(r)).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_objective_and_constraint_names_a_metric_of_the_schema() {
        let m = Metrics::from_array([1.0; crate::engine::metrics::METRIC_COUNT]);
        for name in OBJECTIVES.iter().chain(EXTRA_METRICS.iter()) {
            assert!(m.get(name).is_some(), "{name}");
        }
    }
}
