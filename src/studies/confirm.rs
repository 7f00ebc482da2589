//! Fronts found on the GPU, confirmed on the f64 reference: every point of
//! a reported front is evaluated again on the cpu backend, against the
//! reference's own passive run (f32 against f64 would mix two
//! precisions), before the front is written.
//!
//! A point is *confirmed* when the reference finds it feasible. A
//! constraint is *decided within tolerance* when its margin on the
//! reference, |metric / passive − 1|, is within the cross-check's tolerance
//! of the metric ([`crate::studies::crosscheck::tolerance_of`]): the GPU
//! cannot tell such a point's side of the constraint from its own
//! roundoff, whatever its verdict (the passive network's island "beats"
//! passive by 10⁻⁸ relative, at the size of f32's resolution).

use serde::{Deserialize, Serialize};

use crate::config::problem::STRICT;
use crate::engine::batch::BatchEvaluator;
use crate::engine::metrics::Metrics;
use crate::opt::nsga2::nonfinite;
use crate::opt::{Evaluated, OptError};
use crate::studies::crosscheck::tolerance_of;
use crate::studies::optimize::{
    evaluate_together, passive_mean, passive_metrics, Goals, SuspensionModel,
};

/// The file of an optimisation's result set that holds its confirmation.
pub(crate) const CONFIRMATION_JSON: &str = "confirmation.json";

/// One point of a front on the reference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConfirmedPoint {
    /// The decision vector (the front's point it confirms).
    #[serde(with = "nonfinite::vec")]
    pub x: Vec<f64>,
    /// The reference's objectives, constraints and extra values (as the
    /// problem evaluates them).
    #[serde(with = "nonfinite::vec")]
    pub f: Vec<f64>,
    #[serde(with = "nonfinite::vec")]
    pub g: Vec<f64>,
    #[serde(with = "nonfinite::vec")]
    pub extra: Vec<f64>,
}

impl ConfirmedPoint {
    fn new(x: Vec<f64>, e: Evaluated) -> ConfirmedPoint {
        ConfirmedPoint {
            x,
            f: e.f,
            g: e.g,
            extra: e.extra,
        }
    }

    /// The reference's total constraint violation.
    pub(crate) fn cv(&self) -> f64 {
        Evaluated {
            f: Vec::new(),
            g: self.g.clone(),
            extra: Vec::new(),
        }
        .cv()
    }

    /// Whether the reference finds the point feasible.
    pub(crate) fn confirmed(&self) -> bool {
        self.cv() <= 0.0
    }

    /// The reference's value of a metric (objective or constrained) of
    /// the problem of `goals`.
    pub(crate) fn metric(&self, name: &str, goals: &Goals) -> f64 {
        if let Some(k) = goals.objectives().iter().position(|o| *o == name) {
            return self.f.get(k).copied().unwrap_or(f64::NAN);
        }
        goals
            .constrained()
            .iter()
            .position(|o| *o == name)
            .and_then(|k| self.extra.get(k).copied())
            .unwrap_or(f64::NAN)
    }

    /// The constraints of `goals` decided within the cross-check's
    /// tolerance (their metrics).
    pub(crate) fn within_tolerance(&self, goals: &Goals) -> Vec<&'static str> {
        goals
            .constraint_kinds()
            .zip(&self.g)
            .filter(|((name, strict), g)| {
                let margin = **g - if *strict { STRICT } else { 0.0 };
                margin.abs() <= tolerance_of(name)
            })
            .map(|((name, _), _)| name)
            .collect()
    }
}

/// A front on the reference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Confirmation {
    /// `cpu`.
    pub backend: String,
    /// The reference's passive run (the mean over the realisations in
    /// robust design).
    pub passive: Metrics,
    /// The front's points, in the front's order.
    pub points: Vec<ConfirmedPoint>,
}

impl Confirmation {
    /// The point that confirms `x`, if any.
    pub(crate) fn point(&self, x: &[f64]) -> Option<&ConfirmedPoint> {
        self.points.iter().find(|p| p.x == x)
    }

    /// Points the reference did not confirm.
    pub(crate) fn unconfirmed(&self) -> usize {
        self.points.iter().filter(|p| !p.confirmed()).count()
    }

    /// Points with a constraint of `goals` decided within tolerance.
    pub(crate) fn within_tolerance(&self, goals: &Goals) -> usize {
        self.points
            .iter()
            .filter(|p| !p.within_tolerance(goals).is_empty())
            .count()
    }

    /// The file's text.
    pub(crate) fn to_json_text(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }

    /// Reads a confirmation and checks that it confirms `xs`, in order.
    pub(crate) fn from_json_text(text: &str, xs: &[Vec<f64>]) -> Result<Confirmation, String> {
        let c: Confirmation = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let same = c.points.len() == xs.len() && c.points.iter().zip(xs).all(|(p, x)| p.x == *x);
        if !same {
            return Err(format!(
                "it confirms {} points that are not the {} of the front",
                c.points.len(),
                xs.len()
            ));
        }
        Ok(c)
    }
}

/// Confirms the fronts `xs` (one per model, each a list of decision
/// vectors) on `reference` (the cpu backend): the passive reference once
/// per set of conditions, then every point of every front in shared
/// batches.
pub(crate) fn confirm_fronts(
    models: &[&SuspensionModel],
    xs: &[Vec<Vec<f64>>],
    reference: &mut dyn BatchEvaluator,
) -> Result<Vec<Confirmation>, OptError> {
    let mut passives: Vec<(usize, Metrics)> = Vec::new();
    let mut refs: Vec<SuspensionModel> = Vec::with_capacity(models.len());
    for (i, m) in models.iter().enumerate() {
        let same = passives.iter().find(|(j, _)| {
            let o = models[*j];
            o.config == m.config && o.road_seed == m.road_seed && o.monte_carlo() == m.monte_carlo()
        });
        let passive = match same {
            Some((_, p)) => *p,
            None => {
                let p = match m.monte_carlo() {
                    Some(mc) => passive_mean(&m.config, mc, reference)?,
                    None => passive_metrics(&m.config, m.road_seed, reference)?,
                };
                passives.push((i, p));
                p
            }
        };
        refs.push(
            (*m).clone()
                .with_reference(passive, reference.backend_name()),
        );
    }
    // Only the models with points go to the backend.
    let with: Vec<usize> = (0..models.len()).filter(|&i| !xs[i].is_empty()).collect();
    let mut evaluated: Vec<Vec<Evaluated>> = vec![Vec::new(); models.len()];
    if !with.is_empty() {
        let ms: Vec<&SuspensionModel> = with.iter().map(|&i| &refs[i]).collect();
        let ps: Vec<Vec<Vec<f64>>> = with.iter().map(|&i| xs[i].clone()).collect();
        for (i, e) in with.iter().zip(evaluate_together(&ms, &ps, reference)?) {
            evaluated[*i] = e;
        }
    }
    Ok(refs
        .iter()
        .zip(xs)
        .zip(evaluated)
        .map(|((r, x), e)| Confirmation {
            backend: reference.backend_name().to_string(),
            passive: r.passive,
            points: x
                .iter()
                .cloned()
                .zip(e)
                .map(|(x, e)| ConfirmedPoint::new(x, e))
                .collect(),
        })
        .collect())
}

/// Confirms one problem's front (the feasible non-dominated set of its
/// final population) on `reference`.
pub(crate) fn confirm_state(
    model: &SuspensionModel,
    state: &crate::opt::nsga2::RunState,
    reference: &mut dyn BatchEvaluator,
) -> Result<Confirmation, OptError> {
    let mut c = confirm_fronts(&[model], &[front_of(state)], reference)?;
    Ok(c.remove(0))
}

/// The decision vectors of a run's front (the feasible non-dominated set
/// of its final population), in the order of its `pareto.csv`: what a
/// confirmation confirms.
pub(crate) fn front_of(state: &crate::opt::nsga2::RunState) -> Vec<Vec<f64>> {
    crate::opt::nsga2::pareto_set(&state.population)
        .iter()
        .map(|i| i.x.clone())
        .collect()
}
