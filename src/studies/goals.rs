//! The suspension problem's objectives and constraints, resolved against
//! the metric schema (`[problem]`, `--objectives`, `--constraints`;
//! docs/model.md §7): every study that judges a point against passive
//! (`optimize`, `search`, a scan's front, designs, the Python problem)
//! takes them from here.

use crate::config::problem::{Constraint, ProblemSpec};
use crate::config::{Config, ConfigError};
use crate::engine::metrics::{Metrics, METRIC_NAMES};

/// Objectives (minimised) and constraints, every metric one of the schema.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Goals {
    objectives: Vec<&'static str>,
    /// Each constraint with its metric's schema name.
    constraints: Vec<(Constraint, &'static str)>,
}

/// The schema's name of `name`, or an error naming `field` and the names
/// allowed.
fn schema_name(field: &str, name: &str) -> Result<&'static str, ConfigError> {
    METRIC_NAMES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(n, _)| *n)
        .ok_or_else(|| ConfigError::Invalid {
            field: field.to_string(),
            message: format!(
                "`{name}` is not a metric; allowed: {}",
                METRIC_NAMES
                    .iter()
                    .map(|(n, _)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })
}

impl Goals {
    /// The goals of a `[problem]`, checked: its form, and every name a
    /// metric of the schema.
    pub(crate) fn of(spec: &ProblemSpec) -> Result<Goals, ConfigError> {
        spec.validate()?;
        let objectives = spec
            .objectives
            .iter()
            .map(|o| schema_name("problem.objectives (--objectives)", o))
            .collect::<Result<_, _>>()?;
        let constraints = spec
            .parsed_constraints()?
            .into_iter()
            .enumerate()
            .map(|(i, c)| {
                let name = schema_name(
                    &format!("problem.constraints[{i}] (--constraints)"),
                    &c.metric,
                )?;
                Ok((c, name))
            })
            .collect::<Result<_, ConfigError>>()?;
        Ok(Goals {
            objectives,
            constraints,
        })
    }

    /// The goals of a configuration.
    pub(crate) fn of_config(config: &Config) -> Result<Goals, ConfigError> {
        Goals::of(&config.problem)
    }

    /// The seed study's (the default `[problem]`).
    #[cfg(test)]
    pub(crate) fn seed() -> Goals {
        Goals::of(&ProblemSpec::default()).expect("the default problem is valid")
    }

    /// The objectives' metric names, in order.
    pub(crate) fn objectives(&self) -> &[&'static str] {
        &self.objectives
    }

    /// The number of constraints.
    pub(crate) fn n_constraints(&self) -> usize {
        self.constraints.len()
    }

    /// Each constraint's metric and whether it is strict, in order.
    pub(crate) fn constraint_kinds(&self) -> impl Iterator<Item = (&'static str, bool)> + '_ {
        self.constraints
            .iter()
            .map(|(c, n)| (*n, c.comparison.strict()))
    }

    /// The constraints as canonical text (`sws_rms_max<=passive`), in
    /// order.
    pub(crate) fn constraint_texts(&self) -> Vec<String> {
        self.constraints.iter().map(|(c, _)| c.text()).collect()
    }

    /// The constrained metrics, each once, in constraint order: the extra
    /// columns a front reports beside its objectives.
    pub(crate) fn constrained(&self) -> Vec<&'static str> {
        let mut names: Vec<&'static str> = Vec::new();
        for (_, n) in &self.constraints {
            if !names.contains(n) {
                names.push(n);
            }
        }
        names
    }

    /// The metrics a point is judged by: the objectives, then the other
    /// constrained metrics.
    pub(crate) fn reported(&self) -> Vec<&'static str> {
        let mut names = self.objectives.clone();
        names.extend(
            self.constrained()
                .into_iter()
                .filter(|n| !self.objectives.contains(n)),
        );
        names
    }

    /// The objectives of metrics `m`.
    pub(crate) fn objective_values(&self, m: &Metrics) -> Vec<f64> {
        self.objectives
            .iter()
            .map(|n| m.get(n).unwrap_or(f64::NAN))
            .collect()
    }

    /// The constraints of metrics `m` against the passive reference `p`,
    /// in order; feasible where every g ≤ 0 (docs/model.md §7).
    pub(crate) fn constraint_values(&self, m: &Metrics, p: &Metrics) -> Vec<f64> {
        self.constraints
            .iter()
            .map(|(c, n)| c.value(m.get(n).unwrap_or(f64::NAN), p.get(n).unwrap_or(f64::NAN)))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::metrics::METRIC_COUNT;

    #[test]
    fn the_seed_goals_are_the_seed_studys_and_names_are_checked() {
        let g = Goals::seed();
        assert_eq!(
            g.objectives(),
            ["body_acc_rms", "roll_acc_rms", "pitch_acc_rms"]
        );
        assert_eq!(
            g.reported(),
            [
                "body_acc_rms",
                "roll_acc_rms",
                "pitch_acc_rms",
                "dtl_rms",
                "sws_rms"
            ]
        );
        // g = m/p − 1 (+1e-9 where strict): 2 against 1 is 1 over.
        let m = Metrics::from_array([2.0; METRIC_COUNT]);
        let p = Metrics::from_array([1.0; METRIC_COUNT]);
        let v = g.constraint_values(&m, &p);
        assert_eq!(v.len(), 5);
        assert!((v[0] - (1.0 + 1e-9)).abs() < 1e-15 && (v[4] - 1.0).abs() < 1e-15);
        let bad = ProblemSpec::default().with_flags(Some("aw_z,aw_q"), None);
        let e = Goals::of(&bad).unwrap_err().to_string();
        assert!(
            e.contains("problem.objectives (--objectives)")
                && e.contains("aw_q")
                && e.contains("sws_rms_max"),
            "{e}"
        );
        let bad = ProblemSpec::default().with_flags(None, Some("sws_max<=passive"));
        let e = Goals::of(&bad).unwrap_err().to_string();
        assert!(e.contains("problem.constraints[0]"), "{e}");
        let issue = ProblemSpec::default().with_flags(
            Some("aw_z,roll_acc_rms,pitch_acc_rms"),
            Some("sws_rms_max<=passive,dtl_rms_max<=passive"),
        );
        let g = Goals::of(&issue).unwrap();
        assert_ne!(g, Goals::seed());
        assert_eq!(
            g.constraint_texts(),
            ["sws_rms_max<=passive", "dtl_rms_max<=passive"]
        );
        assert_eq!(
            g.reported(),
            [
                "aw_z",
                "roll_acc_rms",
                "pitch_acc_rms",
                "sws_rms_max",
                "dtl_rms_max"
            ]
        );
    }
}
