//! The optimisation problem's objectives and constraints by metric name
//! (`[problem]` in the configuration; `--objectives`, `--constraints`):
//! what `optimize`, `scan`, `search`, designs and the Python package
//! minimise and constrain. The default is the seed study's (docs/model.md
//! §7): BA, RA and PA minimised, each below passive, DTL and SWS at most
//! passive.
//!
//! A constraint is `METRIC OP BOUND`: OP one of `<`, `<=`, `>`, `>=`
//! (`≤`, `≥` too), BOUND `passive` (the passive suspension's value of the
//! metric on the same vehicle and road), `K*passive` (K > 0) or a number in
//! the metric's unit. It is met where g ≤ 0 with g relative to the bound:
//! g = m/b − 1 for `<`/`<=`, 1 − m/b for `>`/`>=`; a strict one needs
//! g ≤ −1e-9. The metric names are the schema's; the study checks them
//! (this layer sees no schema).

use serde::{Deserialize, Serialize};

use crate::validate::ConfigError;

/// The objectives (minimised) and constraints of the suspension problem,
/// as written (`[problem]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProblemSpec {
    /// Metric names, minimised (1 to [`MAX_OBJECTIVES`]).
    pub objectives: Vec<String>,
    /// `METRIC OP BOUND` each (none: unconstrained).
    pub constraints: Vec<String>,
}

/// The most objectives a problem may have.
pub(crate) const MAX_OBJECTIVES: usize = 6;

/// The seed study's objectives (docs/model.md §7).
pub(crate) const SEED_OBJECTIVES: [&str; 3] = ["body_acc_rms", "roll_acc_rms", "pitch_acc_rms"];

/// The seed study's constraints, against passive.
pub(crate) const SEED_CONSTRAINTS: [&str; 5] = [
    "body_acc_rms<passive",
    "roll_acc_rms<passive",
    "pitch_acc_rms<passive",
    "dtl_rms<=passive",
    "sws_rms<=passive",
];

impl Default for ProblemSpec {
    fn default() -> ProblemSpec {
        ProblemSpec {
            objectives: SEED_OBJECTIVES.iter().map(|s| s.to_string()).collect(),
            constraints: SEED_CONSTRAINTS.iter().map(|s| s.to_string()).collect(),
        }
    }
}

/// A constraint's comparison.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Comparison {
    Less,
    AtMost,
    Greater,
    AtLeast,
}

impl Comparison {
    /// As written in canonical text.
    fn text(self) -> &'static str {
        match self {
            Comparison::Less => "<",
            Comparison::AtMost => "<=",
            Comparison::Greater => ">",
            Comparison::AtLeast => ">=",
        }
    }

    /// Whether the inequality is strict.
    pub(crate) fn strict(self) -> bool {
        matches!(self, Comparison::Less | Comparison::Greater)
    }

    /// Whether the metric must stay below its bound.
    pub(crate) fn upper(self) -> bool {
        matches!(self, Comparison::Less | Comparison::AtMost)
    }
}

/// What a constraint compares a metric with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Bound {
    /// K times the passive suspension's value of the metric.
    Passive(f64),
    /// A value in the metric's unit.
    Value(f64),
}

/// One constraint, parsed: `metric op bound`.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Constraint {
    pub(crate) metric: String,
    pub(crate) comparison: Comparison,
    pub(crate) bound: Bound,
}

/// Margin that turns a strict constraint into "g ≤ −margin".
pub(crate) const STRICT: f64 = 1e-9;

impl Constraint {
    /// Parses `METRIC OP BOUND` (spaces allowed around each part).
    pub(crate) fn parse(text: &str) -> Result<Constraint, String> {
        let form = "METRIC OP BOUND, OP one of <, <=, >, >=, BOUND `passive`, `K*passive` (K > 0) or a number, e.g. sws_rms_max<=passive";
        let t = text.replace('≤', "<=").replace('≥', ">=");
        let Some(at) = t.find(['<', '>']) else {
            return Err(format!("`{text}` has no comparison; allowed {form}"));
        };
        let (metric, rest) = t.split_at(at);
        let (comparison, bound) = match rest.as_bytes() {
            [b'<', b'=', ..] => (Comparison::AtMost, &rest[2..]),
            [b'>', b'=', ..] => (Comparison::AtLeast, &rest[2..]),
            [b'<', ..] => (Comparison::Less, &rest[1..]),
            _ => (Comparison::Greater, &rest[1..]),
        };
        let metric = metric.trim();
        if metric.is_empty()
            || !metric
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err(format!(
                "`{text}`: `{metric}` is not a metric name; allowed {form}"
            ));
        }
        let b = bound.trim();
        let number = |s: &str| s.trim().parse::<f64>().ok().filter(|v| v.is_finite());
        let bound = if b == "passive" {
            Bound::Passive(1.0)
        } else if let Some(k) = b
            .strip_suffix("passive")
            .and_then(|k| k.trim().strip_suffix('*'))
        {
            match number(k) {
                Some(k) if k > 0.0 => Bound::Passive(k),
                _ => {
                    return Err(format!(
                        "`{text}`: the factor `{}` is not a number > 0; allowed {form}",
                        k.trim()
                    ))
                }
            }
        } else {
            match number(b) {
                Some(v) => Bound::Value(v),
                None => return Err(format!("`{text}`: `{b}` is not a bound; allowed {form}")),
            }
        };
        Ok(Constraint {
            metric: metric.to_string(),
            comparison,
            bound,
        })
    }

    /// The canonical text: `sws_rms_max<=passive`, `aw_z<=0.9*passive`,
    /// `final_speed>=15`.
    pub(crate) fn text(&self) -> String {
        let bound = match self.bound {
            Bound::Passive(k) => match k == 1.0 {
                true => "passive".to_string(),
                false => format!("{k}*passive"),
            },
            Bound::Value(v) => format!("{v}"),
        };
        format!("{}{}{bound}", self.metric, self.comparison.text())
    }

    /// g of metric value `m` with the passive value `passive` (feasible
    /// where g ≤ 0): relative to the bound, plus [`STRICT`] for a strict
    /// one; a zero bound (a flat road's passive value) compares absolutely.
    pub(crate) fn value(&self, m: f64, passive: f64) -> f64 {
        let b = match self.bound {
            Bound::Passive(k) => k * passive,
            Bound::Value(v) => v,
        };
        let excess = if self.comparison.upper() {
            m - b
        } else {
            b - m
        };
        excess / b.abs().max(1e-12)
            + if self.comparison.strict() {
                STRICT
            } else {
                0.0
            }
    }
}

impl ProblemSpec {
    pub(crate) fn is_default(&self) -> bool {
        *self == ProblemSpec::default()
    }

    /// The constraints, parsed.
    pub(crate) fn parsed_constraints(&self) -> Result<Vec<Constraint>, ConfigError> {
        self.constraints
            .iter()
            .enumerate()
            .map(|(i, c)| {
                Constraint::parse(c).map_err(|message| ConfigError::Invalid {
                    field: format!("problem.constraints[{i}] (--constraints)"),
                    message,
                })
            })
            .collect()
    }

    /// The problem's form (metric names are checked against the schema by
    /// the study): 1 to [`MAX_OBJECTIVES`] distinct objectives, each
    /// constraint well formed and no metric constrained twice the same way.
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        let n = self.objectives.len();
        if n == 0 || n > MAX_OBJECTIVES {
            return Err(ConfigError::Invalid {
                field: "problem.objectives (--objectives)".into(),
                message: format!(
                    "{n} objectives ({}); allowed 1 to {MAX_OBJECTIVES} metric names",
                    self.objectives.join(",")
                ),
            });
        }
        for (i, o) in self.objectives.iter().enumerate() {
            if self.objectives[..i].contains(o) {
                return Err(ConfigError::Invalid {
                    field: "problem.objectives (--objectives)".into(),
                    message: format!("`{o}` is named twice; allowed each metric once"),
                });
            }
        }
        let parsed = self.parsed_constraints()?;
        for (i, c) in parsed.iter().enumerate() {
            if parsed[..i]
                .iter()
                .any(|d| d.metric == c.metric && d.comparison.upper() == c.comparison.upper())
            {
                return Err(ConfigError::Invalid {
                    field: format!("problem.constraints[{i}] (--constraints)"),
                    message: format!(
                        "`{}` bounds {} on the same side twice; allowed one bound per side",
                        c.text(),
                        c.metric
                    ),
                });
            }
        }
        Ok(())
    }

    /// The spec of `--objectives a,b,c` and `--constraints "x<=passive,…"`
    /// (`none`: unconstrained) on top of this one.
    pub(crate) fn with_flags(
        &self,
        objectives: Option<&str>,
        constraints: Option<&str>,
    ) -> ProblemSpec {
        let list = |s: &str| -> Vec<String> {
            s.split(',')
                .map(str::trim)
                .filter(|p| !p.is_empty())
                .map(str::to_string)
                .collect()
        };
        ProblemSpec {
            objectives: objectives
                .map(list)
                .unwrap_or_else(|| self.objectives.clone()),
            constraints: match constraints.map(str::trim) {
                Some("none") => Vec::new(),
                Some(c) => list(c),
                None => self.constraints.clone(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constraints_parse_to_their_canonical_text_and_values() {
        for (text, canonical) in [
            ("sws_rms_max<=passive", "sws_rms_max<=passive"),
            (" aw_z < 0.9 * passive ", "aw_z<0.9*passive"),
            ("final_speed ≥ 15", "final_speed>=15"),
            ("ltr_peak>0.5", "ltr_peak>0.5"),
        ] {
            assert_eq!(Constraint::parse(text).unwrap().text(), canonical);
        }
        // g relative to the bound: 10 % over passive, 10 % over 0.9 passive.
        let c = Constraint::parse("aw_z<=passive").unwrap();
        assert!((c.value(1.1, 1.0) - 0.1).abs() < 1e-12);
        let c = Constraint::parse("aw_z<0.5*passive").unwrap();
        assert!((c.value(0.55, 1.0) - (0.1 + STRICT)).abs() < 1e-12);
        let c = Constraint::parse("final_speed>=15").unwrap();
        assert!((c.value(12.0, 99.0) - 0.2).abs() < 1e-12);
        assert!(c.value(16.0, 99.0) < 0.0);
        for bad in [
            "aw_z",
            "aw_z<=",
            "<=passive",
            "aw z<=1",
            "aw_z<=-1*passive",
            "aw_z<=x",
        ] {
            assert!(Constraint::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_problem_form_is_checked_and_flags_replace_the_lists() {
        assert!(ProblemSpec::default().validate().is_ok());
        let p = ProblemSpec::default().with_flags(Some("aw_z, roll_acc_rms"), Some("none"));
        assert_eq!(p.objectives, ["aw_z", "roll_acc_rms"]);
        assert!(p.constraints.is_empty());
        assert!(p.validate().is_ok());
        for bad in [
            ProblemSpec::default().with_flags(Some(""), None),
            ProblemSpec::default().with_flags(Some("aw_z,aw_z"), None),
            ProblemSpec::default().with_flags(None, Some("aw_z<=passive,aw_z<1")),
            ProblemSpec::default().with_flags(None, Some("aw_z=1")),
        ] {
            let e = bad.validate().unwrap_err().to_string();
            assert!(e.starts_with("problem."), "{e}");
        }
        let both_sides =
            ProblemSpec::default().with_flags(None, Some("final_speed>=10,final_speed<=20"));
        assert!(both_sides.validate().is_ok());
    }
}
