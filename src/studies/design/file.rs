//! A design ([`Design`]): its network, values, conditions and the row it
//! came from; its file, a TOML of the `[design]` table and the whole
//! configuration it was found under; its JSON and its readable account.

use serde::{Deserialize, Serialize};

use super::{
    change_pct, network_symbol_params, network_values, params_text, Conditions, DesignIds, Named,
};
use crate::config::{Config, ConfigError, DESIGN_TABLE, ELEMENT_VALUE_MAX};
use crate::model::network::{parse, preset_of, Network, Topology};
use crate::model::suspension::{suspension_param, SuspensionParam};
use crate::studies::montecarlo::MonteCarlo;

/// Where a design came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Origin {
    /// `optimize`, `network-search` or `scan`.
    pub source: String,
    /// The result directory, as it was named.
    pub directory: String,
    /// The file of the row (`pareto.csv`, `networks/ID/population.csv`, …).
    pub file: String,
    /// The row's number among the file's data rows, from 1.
    pub row: u64,
    /// Whether the row is its front's knee.
    pub knee: bool,
}

/// The f64 reference's values of a row found on the GPU.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceValues {
    /// `cpu`.
    pub backend: String,
    /// Whether the reference finds the point feasible against its own
    /// passive run.
    pub confirmed: bool,
    /// Its total constraint violation.
    pub cv: f64,
    /// The constraints whose margin on the reference is within the
    /// cross-check's tolerance: decided by less than the GPU can resolve.
    #[serde(default)]
    pub within_tolerance: Vec<String>,
    pub metrics: Named,
    pub passive: Named,
}

/// A design: a network, its values, the conditions it was found under and
/// the row it was picked from.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// The id the row carried (and the file records).
    pub id: String,
    /// The network as the row ran it (its member order fixes the last
    /// bits of the admittance's coefficients).
    pub expression: String,
    /// The name `--topology` takes (a preset's name, else the expression).
    pub topology: String,
    pub preset: Option<String>,
    /// Every element value of the network, both axles, as the row ran it.
    pub values: Vec<(String, f64)>,
    /// The values a realisation draws rather than the design sets
    /// (`DesignIds::drawn`; empty unless a suspension key is perturbed).
    pub drawn: Vec<String>,
    pub conditions: Conditions,
    /// The backend the row came from: `cpu` or `gpu`.
    pub backend: String,
    pub origin: Origin,
    /// The objectives, by name (the row's metric values include them).
    pub objectives: Vec<String>,
    /// The row's metrics (means over the realisations of a robust design).
    pub metrics: Named,
    /// The row's total constraint violation against passive (fronts).
    pub cv: Option<f64>,
    /// The passive reference of the run (every metric).
    pub passive: Named,
    /// The f64 reference's values of a GPU front's row.
    pub reference: Option<ReferenceValues>,
    /// The isdlab that wrote it.
    pub isdlab: String,
}

/// The `[design]` table of a design file.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Section {
    id: String,
    expression: String,
    topology: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    preset: Option<String>,
    backend: String,
    isdlab: String,
    objectives: Vec<String>,
    #[serde(default)]
    drawn: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    cv: Option<f64>,
    origin: Origin,
    values: Named,
    monte_carlo: MonteCarlo,
    metrics: Named,
    passive: Named,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    reference: Option<ReferenceValues>,
}

/// A design file that cannot be read.
fn invalid(field: &str, message: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        field: format!("{DESIGN_TABLE}.{field}"),
        message: message.into(),
    }
}

impl Design {
    /// The network, parsed.
    pub(crate) fn network(&self) -> Result<Network, ConfigError> {
        parse(&self.expression).map_err(|e| invalid("expression", e.to_string()))
    }

    /// The topology the design runs: its name and its expression as the
    /// row ran it.
    pub(crate) fn topology(&self) -> Result<Topology, ConfigError> {
        Ok(Topology {
            name: self.topology.clone(),
            expression: self.expression.clone(),
            network: self.network()?,
        })
    }

    /// The values the design sets on top of a realisation's (all but the
    /// drawn ones).
    pub(crate) fn set_values(&self) -> Vec<(&'static SuspensionParam, f64)> {
        self.values
            .iter()
            .filter(|(n, _)| !self.drawn.contains(n))
            .filter_map(|(n, v)| suspension_param(n).map(|p| (p, *v)))
            .collect()
    }

    /// The configuration of the design's nominal run: the conditions with
    /// the design's values.
    pub fn config(&self) -> Config {
        let mut c = self.conditions.config.clone();
        for (p, v) in self.set_values() {
            p.assign(&mut c.suspension, v);
        }
        c.topology = Some(self.topology.clone());
        c
    }

    /// The id of this design's network, values and conditions as they are
    /// now (the recorded [`Design::id`] differs where the file was edited).
    pub(crate) fn current_id(&self) -> Result<String, ConfigError> {
        let ids = DesignIds::new(&self.conditions);
        Ok(ids.id(&self.network()?, &self.config().suspension, &self.drawn))
    }

    /// The values as `--params` takes them.
    pub(crate) fn params_text(&self) -> String {
        params_text(self.values.iter().map(|(n, v)| (n.as_str(), *v)))
    }

    /// The change of each of the row's metrics against passive, %.
    pub(crate) fn changes(&self) -> Vec<(String, Option<f64>)> {
        self.metrics
            .0
            .iter()
            .map(|(n, v)| {
                let p = self.passive.get(n).unwrap_or(f64::NAN);
                (n.clone(), change_pct(n, *v, p))
            })
            .collect()
    }

    /// The design file: a commented header, the `[design]` table and the
    /// whole configuration of the conditions.
    pub fn to_toml(&self) -> Result<String, ConfigError> {
        let section = Section {
            id: self.id.clone(),
            expression: self.expression.clone(),
            topology: self.topology.clone(),
            preset: self.preset.clone(),
            backend: self.backend.clone(),
            isdlab: self.isdlab.clone(),
            objectives: self.objectives.clone(),
            drawn: self.drawn.clone(),
            cv: self.cv,
            origin: self.origin.clone(),
            values: Named(self.values.clone()),
            monte_carlo: self.conditions.mc.clone(),
            metrics: self.metrics.clone(),
            passive: self.passive.clone(),
            reference: self.reference.clone(),
        };
        let ser = |e: toml::ser::Error| invalid("", format!("writing the design: {e}"));
        #[derive(Serialize)]
        struct File<'a> {
            design: &'a Section,
        }
        let design = toml::to_string_pretty(&File { design: &section }).map_err(ser)?;
        let config = toml::to_string_pretty(&self.conditions.config).map_err(ser)?;
        let o = &self.origin;
        let mut head = format!(
            "# isdlab design {}: {}{}\n# {} row {} of {} ({}, backend {}){}\n",
            self.id,
            self.expression,
            self.preset
                .as_ref()
                .map(|p| format!(" ({p})"))
                .unwrap_or_default(),
            o.file,
            o.row,
            o.directory,
            o.source,
            self.backend,
            if o.knee {
                ", the knee of its front"
            } else {
                ""
            },
        );
        head.push_str(&format!("# values (as --params): {}\n", self.params_text()));
        head.push_str(
            "# Re-run it:    isdlab simulate --design THIS_FILE\n\
             # As --config THIS_FILE, the file sets the conditions the design was found under\n\
             # (the tables after [design]; their [suspension] holds the base values, the passive\n\
             # reference's, that the design's own values replace).\n\n",
        );
        Ok(format!(
            "{head}{design}\n# The conditions: the whole configuration.\n{config}"
        ))
    }

    /// Reads a design file; `path` names it in errors.
    pub(crate) fn from_toml_str(text: &str, path: &str) -> Result<Design, ConfigError> {
        let parse_err = |message: String| ConfigError::Parse {
            path: path.to_string(),
            message,
        };
        let mut table: toml::Table =
            toml::from_str(text).map_err(|e| parse_err(e.message().to_string()))?;
        let section = table.remove(DESIGN_TABLE).ok_or_else(|| {
            parse_err(format!(
                "no [{DESIGN_TABLE}] table: not a design file (isdlab design DIR --out FILE writes one)"
            ))
        })?;
        let section: Section = section
            .try_into()
            .map_err(|e: toml::de::Error| parse_err(format!("[{DESIGN_TABLE}]: {e}")))?;
        let config = Config::from_toml_str(text).map_err(|e| match e {
            ConfigError::Parse { message, .. } => parse_err(message),
            other => other,
        })?;
        config.validate()?;
        section.monte_carlo.validate()?;
        if section.monte_carlo.road_seed_base != config.road.seed {
            return Err(invalid(
                "monte_carlo.road_seed_base",
                format!(
                    "{} is not the configuration's road.seed {}",
                    section.monte_carlo.road_seed_base, config.road.seed
                ),
            ));
        }
        if !["cpu", "gpu"].contains(&section.backend.as_str()) {
            return Err(invalid(
                "backend",
                format!("'{}': allowed cpu, gpu", section.backend),
            ));
        }
        let network =
            parse(&section.expression).map_err(|e| invalid("expression", e.to_string()))?;
        let wanted = network_symbol_params(&network);
        for (name, v) in &section.values.0 {
            let Some(p) = suspension_param(name) else {
                return Err(invalid("values", format!("unknown parameter '{name}'")));
            };
            if !wanted.iter().any(|w| w.name == p.name) {
                return Err(invalid(
                    "values",
                    format!(
                        "'{name}' is not a value of the network {}",
                        section.expression
                    ),
                ));
            }
            if !(v.is_finite() && (0.0..=ELEMENT_VALUE_MAX).contains(v)) {
                return Err(ConfigError::OutOfRange {
                    field: format!("{DESIGN_TABLE}.values.{name}"),
                    value: *v,
                    allowed: format!("0 to {ELEMENT_VALUE_MAX}"),
                });
            }
        }
        if let Some(w) = wanted.iter().find(|w| {
            section.values.get(w.name).is_none() && !section.drawn.iter().any(|d| d == w.name)
        }) {
            return Err(invalid(
                "values",
                format!(
                    "no value for '{}' of the network {}",
                    w.name, section.expression
                ),
            ));
        }
        // The values in the network's order.
        let values = wanted
            .iter()
            .filter_map(|w| section.values.get(w.name).map(|v| (w.name.to_string(), v)))
            .collect();
        Ok(Design {
            id: section.id,
            preset: preset_of(&network).map(str::to_string).or(section.preset),
            expression: section.expression,
            topology: section.topology,
            values,
            drawn: section.drawn,
            conditions: Conditions::new(&config, &section.monte_carlo),
            backend: section.backend,
            origin: section.origin,
            objectives: section.objectives,
            metrics: section.metrics.in_metric_order(),
            cv: section.cv,
            passive: section.passive.in_metric_order(),
            reference: section.reference.map(|mut r| {
                r.metrics = r.metrics.in_metric_order();
                r.passive = r.passive.in_metric_order();
                r
            }),
            isdlab: section.isdlab,
        })
    }

    /// Reads a design file (`isdlab design DIR --out FILE` writes one),
    /// checking it as `simulate --design` does.
    pub fn load(path: &std::path::Path) -> Result<Design, ConfigError> {
        let text = crate::files::read_text(path).map_err(|e| ConfigError::Invalid {
            field: "--design".into(),
            message: format!(
                "cannot read the design file {}: {e} (isdlab design DIR --knee --out FILE writes one)",
                path.display()
            ),
        })?;
        Design::from_toml_str(&text, &path.display().to_string())
    }

    /// The design as JSON (`isdlab design --json`, `simulate --json`).
    pub fn to_json(&self) -> serde_json::Value {
        let named = |n: &Named| {
            let mut m = serde_json::Map::new();
            for (k, v) in &n.0 {
                m.insert(k.clone(), crate::json::json_number(*v));
            }
            serde_json::Value::Object(m)
        };
        let changes: serde_json::Map<String, serde_json::Value> = self
            .changes()
            .into_iter()
            .map(|(n, c)| (n, c.map(crate::json::json_number).unwrap_or_default()))
            .collect();
        serde_json::json!({
            "id": self.id,
            "expression": self.expression,
            "topology": self.topology,
            "preset": self.preset,
            "values": named(&Named(self.values.clone())),
            "params": self.params_text(),
            "drawn": self.drawn,
            "backend": self.backend,
            "origin": self.origin,
            "objectives": self.objectives,
            "metrics": named(&self.metrics),
            "cv": self.cv.map(crate::json::json_number),
            "passive": named(&self.passive),
            "change_pct": changes,
            "reference": self.reference.as_ref().map(|r| serde_json::json!({
                "backend": r.backend,
                "confirmed": r.confirmed,
                "cv": crate::json::json_number(r.cv),
                "within_tolerance": r.within_tolerance,
                "metrics": named(&r.metrics),
                "passive": named(&r.passive),
            })),
            "conditions": {
                "maneuver": self.conditions.config.maneuver.kind.name(),
                "road_class": road_class(&self.conditions.config),
                "road_seed": self.conditions.config.road.seed,
                "dt": self.conditions.config.integrator.dt,
                "duration": self.conditions.config.maneuver.duration(),
                "differs_from_defaults": self.conditions.config.differences_from_default()
                    .into_iter().map(|(k, v)| serde_json::json!({"key": k, "value": v})).collect::<Vec<_>>(),
                "monte_carlo": self.conditions.mc,
            },
            "isdlab": self.isdlab,
        })
    }

    /// The readable account `isdlab design` prints.
    pub fn table(&self) -> String {
        let o = &self.origin;
        let cfg = &self.conditions.config;
        let mut s = format!(
            "design {}{} of {} ({}): {} row {}\n",
            self.id,
            if o.knee { " (the knee)" } else { "" },
            o.directory,
            o.source,
            o.file,
            o.row
        );
        s.push_str(&format!(
            "network     {}{}\n",
            self.expression,
            self.preset
                .as_ref()
                .map(|p| format!(" ({p})"))
                .unwrap_or_default()
        ));
        s.push_str(&format!("values      {}\n", self.params_text()));
        if !self.drawn.is_empty() {
            s.push_str(&format!(
                "drawn       {} (per realisation, from the perturbed keys)\n",
                self.drawn.join(", ")
            ));
        }
        s.push_str(&format!(
            "conditions  {}, road class {} seed {}, dt {} s, {} s, backend {}\n",
            cfg.maneuver.kind.name(),
            road_class(cfg),
            cfg.road.seed,
            cfg.integrator.dt,
            cfg.maneuver.duration(),
            self.backend
        ));
        let differs = cfg.differences_from_default();
        if !differs.is_empty() {
            let d: Vec<String> = differs.iter().map(|(k, v)| format!("{k} = {v}")).collect();
            s.push_str(&format!(
                "            differs from the defaults: {}\n",
                d.join(", ")
            ));
        }
        let mc = &self.conditions.mc;
        if mc.is_statistical() {
            s.push_str(&format!(
                "robust      means over {} realisations (roads from seed {}, {} perturbed key(s), perturb seed {})\n",
                mc.roads,
                mc.road_seed_base,
                mc.perturb.len(),
                mc.perturb_seed
            ));
        }
        let passive = crate::model::network::preset("passive").expect("preset passive exists");
        let base = network_values(&passive.network, &cfg.suspension);
        s.push_str(&format!(
            "passive at  {} (the configuration's values)\n",
            params_text(base.iter().map(|(n, v)| (n.as_str(), *v)))
        ));
        let reference = self.reference.as_ref();
        s.push_str(&format!(
            "{:<16} {:>14} {:>14} {:>9}{}\n",
            "metric",
            "design",
            "passive",
            "change",
            if reference.is_some() {
                "   reference (f64)  change"
            } else {
                ""
            }
        ));
        for ((name, v), (_, c)) in self.metrics.0.iter().zip(self.changes()) {
            let p = self.passive.get(name).unwrap_or(f64::NAN);
            let objective = if self.objectives.contains(name) {
                " *"
            } else {
                ""
            };
            let mut line = format!(
                "{:<16} {:>14} {:>14} {:>9}",
                format!("{name}{objective}"),
                fixed(*v),
                fixed(p),
                pct(c)
            );
            if let Some(r) = reference {
                let rv = r.metrics.get(name).unwrap_or(f64::NAN);
                let rp = r.passive.get(name).unwrap_or(f64::NAN);
                line.push_str(&format!(
                    "   {:>14} {:>9}",
                    fixed(rv),
                    pct(change_pct(name, rv, rp))
                ));
            }
            s.push_str(line.trim_end());
            s.push('\n');
        }
        if !self.objectives.is_empty() {
            s.push_str("(* an objective)\n");
        }
        if let Some(r) = reference {
            s.push_str(&format!(
                "reference   the cpu f64 reference {} the point feasible (violation {}){}\n",
                if r.confirmed {
                    "confirms"
                } else {
                    "does NOT confirm"
                },
                r.cv,
                if r.within_tolerance.is_empty() {
                    String::new()
                } else {
                    format!(
                        "; decided within the cross-check's tolerance: {}",
                        r.within_tolerance.join(", ")
                    )
                }
            ));
        }
        s
    }
}

/// A road class as outputs name it: A–H, or `none`.
fn road_class(cfg: &Config) -> String {
    cfg.road
        .class
        .map(|c| c.letter().to_string())
        .unwrap_or_else(|| "none".into())
}

/// [`super::fixed`], `-` where not finite.
fn fixed(v: f64) -> String {
    if v.is_finite() {
        super::fixed(v)
    } else {
        "-".into()
    }
}

fn pct(c: Option<f64>) -> String {
    c.map(|c| format!("{c:+.2}%")).unwrap_or_else(|| "-".into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::metrics::Metrics;
    use crate::model::network::resolve;

    #[test]
    fn a_design_file_round_trips_every_value_exactly() {
        let topology = resolve("L4").unwrap();
        let mut cfg = Config::default();
        cfg.maneuver.speed = 17.3;
        cfg.suspension.set("kf", 13_456.789_012_345_67).unwrap();
        let cond = Conditions::new(&cfg, &MonteCarlo::single(1));
        let ids = DesignIds::new(&cond);
        let values = network_values(&topology.network, &cfg.suspension);
        let metrics = Metrics::from_array(std::array::from_fn(|k| 0.1 + k as f64 / 3.0));
        let d = Design {
            id: ids.id(&topology.network, &cfg.suspension, &[]),
            expression: topology.expression.clone(),
            topology: topology.name.clone(),
            preset: Some("L4".into()),
            values,
            drawn: Vec::new(),
            conditions: cond,
            backend: "cpu".into(),
            origin: Origin {
                source: "optimize".into(),
                directory: "l4".into(),
                file: "pareto.csv".into(),
                row: 3,
                knee: true,
            },
            objectives: vec!["body_acc_rms".into()],
            metrics: Named::of_metrics(&metrics),
            cv: Some(0.0),
            passive: Named::of_metrics(&Metrics::from_array(
                [1.0 / 7.0; crate::engine::metrics::METRIC_COUNT],
            )),
            reference: None,
            isdlab: "0.0.0".into(),
        };
        let text = d.to_toml().unwrap();
        let back = Design::from_toml_str(&text, "d.toml").unwrap();
        assert_eq!(back, d, "{text}");
        assert_eq!(back.current_id().unwrap(), d.id);
        // As a configuration, the file is the conditions.
        assert_eq!(Config::from_toml_str(&text).unwrap(), cfg);
        // An edited value changes the id.
        let edited = text.replace("bf = 500.0", "bf = 501.0");
        assert_ne!(
            Design::from_toml_str(&edited, "d.toml")
                .unwrap()
                .current_id()
                .unwrap(),
            d.id
        );
    }
}
