//! Multi-objective optimisation: a general NSGA-II evaluated one whole
//! population (one batch) per generation, its benchmark problems, exact
//! hypervolume and checkpointed runs. It knows nothing of vehicles: the
//! suspension problem is a study (`crate::studies::optimize`).

pub(crate) mod hypervolume;
pub mod nsga2;
pub mod problems;
pub mod run;

use thiserror::Error;

/// The objective and constraint values of one decision vector.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluated {
    /// Objectives, minimised.
    pub f: Vec<f64>,
    /// Constraints, feasible where g ≤ 0.
    pub g: Vec<f64>,
    /// Extra values reported with a point (not optimised).
    pub extra: Vec<f64>,
}

impl Evaluated {
    /// Total constraint violation Σ max(0, g_i); a NaN constraint is an
    /// infinite violation, never feasible.
    pub(crate) fn cv(&self) -> f64 {
        self.g
            .iter()
            .map(|g| {
                if g.is_nan() {
                    f64::INFINITY
                } else {
                    g.max(0.0)
                }
            })
            .sum()
    }
}

/// An optimisation problem that evaluates a whole population in one call.
pub trait Problem {
    /// A short name (e.g. "zdt1").
    fn name(&self) -> String;
    /// Decision-variable names, in order.
    fn var_names(&self) -> Vec<String>;
    /// Objective names, in order.
    fn obj_names(&self) -> Vec<String>;
    /// Number of constraints g(x) ≤ 0.
    fn n_constr(&self) -> usize;
    /// The constraints as text, in order (default `g1`, `g2`, …; the
    /// suspension problem's read `sws_rms_max<=passive`).
    fn constraint_names(&self) -> Vec<String> {
        (1..=self.n_constr()).map(|k| format!("g{k}")).collect()
    }
    /// Names of the extra values of each point (default none).
    fn extra_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// Units of the objectives, in order, for plot axes (default none).
    fn obj_units(&self) -> Vec<String> {
        Vec::new()
    }
    /// Axis labels of the objectives, in order (default: each name with
    /// its unit).
    fn obj_labels(&self) -> Vec<String> {
        let units = self.obj_units();
        self.obj_names()
            .into_iter()
            .enumerate()
            .map(|(k, n)| match units.get(k) {
                Some(u) if !u.is_empty() => format!("{n} ({u})"),
                _ => n,
            })
            .collect()
    }
    /// The 95 % half-widths of a point's objectives, from its extra values,
    /// where the objectives are means over realisations (default none).
    fn obj_errors(&self, _extra: &[f64]) -> Option<Vec<f64>> {
        None
    }
    /// A reference point to mark in the plots, in objective space (the
    /// suspension problem's passive suspension; default none).
    fn reference_objectives(&self) -> Option<Vec<f64>> {
        None
    }
    /// Lower and upper bounds of the variables.
    fn bounds(&self) -> (Vec<f64>, Vec<f64>);
    /// Evaluates every decision vector (one batch).
    fn evaluate(&mut self, xs: &[Vec<f64>]) -> Result<Vec<Evaluated>, OptError>;
    /// Everything that defines the problem's values beyond its name (model
    /// configuration, road, backend): a checkpoint resumes only the same
    /// problem. Default: the name.
    fn fingerprint(&self) -> String {
        self.name()
    }
}

#[derive(Debug, Error)]
pub enum OptError {
    #[error("{field} = {value} is out of range: allowed {allowed}")]
    Setting {
        field: String,
        value: String,
        allowed: String,
    },
    #[error(transparent)]
    Engine(#[from] crate::engine::EngineError),
    #[error("checkpoint {path}: {message}")]
    Checkpoint { path: String, message: String },
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Write(#[from] crate::files::WriteError),
    #[error(
        "interrupted after generation {generation} of {generations}; the checkpoint is written"
    )]
    Interrupted {
        generation: usize,
        generations: usize,
    },
    #[error("serialising the checkpoint: {0}")]
    Serialize(#[from] serde_json::Error),
    #[error("the problem returned {returned} evaluations for {points} points")]
    EvaluationCount { returned: usize, points: usize },
}
