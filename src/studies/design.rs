//! Designs: one network with its element values, found under one set of
//! run conditions, as a researcher picks it from a front, a search or a
//! scan, re-runs it and hands it on.
//!
//! * **The id** ([`DesignIds`]): 16 hex digits of FNV-1a over the
//!   network's canonical form with every element labelled by its front and
//!   rear values ([`labelled_key`]: member order, nesting and symbol names
//!   do not matter) and the conditions: the whole configuration but the
//!   topology and the suspension values (the design's own values are in the
//!   labels; the others do not enter its run), and the Monte Carlo set of a
//!   robust design. Equal ids are the same lanes: the same metrics on the
//!   same backend.
//! * **The knee** ([`knee`]): the recommended compromise of a front, the
//!   eligible point whose smallest improvement over passive across the
//!   objectives, min_j (1 − f_j / f_j^passive), is largest.
//! * **The design file** ([`Design::to_toml`]): a TOML whose `[design]`
//!   table holds the network, the values, the row's metrics, the passive
//!   reference and where the row came from, and whose other tables are the
//!   whole configuration it was found under; `--config` reads it as that
//!   configuration, `simulate --design` re-runs the design.

use serde::{Deserialize, Serialize};

use crate::config::{Config, ConfigError, SuspensionParams, DESIGN_TABLE, ELEMENT_VALUE_MAX};
use crate::engine::metrics::{Metrics, METRIC_NAMES};
use crate::hash::Fnv1a;
use crate::model::network::{labelled_key, parse, preset_of, Network, Symbol, Topology};
use crate::model::suspension::{suspension_param, symbol_param, SuspensionParam};
use crate::studies::montecarlo::MonteCarlo;

/// The version tag of the id's text: a change of what the id covers
/// changes the tag.
const ID_TAG: &str = "isdlab-design-1";

/// The run conditions a design was found under: the configuration (its
/// suspension values are the base the design's own values sit on, and the
/// passive reference's) and the Monte Carlo set (one road, or robust
/// design over several realisations).
#[derive(Clone, Debug, PartialEq)]
pub struct Conditions {
    pub config: Config,
    pub mc: MonteCarlo,
}

impl Conditions {
    /// The conditions of `config` (its topology left out: a design names
    /// its network) and `mc`.
    pub fn new(config: &Config, mc: &MonteCarlo) -> Conditions {
        let mut config = config.clone();
        config.topology = None;
        Conditions {
            config,
            mc: mc.clone(),
        }
    }

    /// The text the id hashes: every configuration key but the topology
    /// and the suspension values, and the Monte Carlo set where it is
    /// statistical.
    fn id_text(&self) -> String {
        let mut v = serde_json::to_value(&self.config).unwrap_or_default();
        if let Some(m) = v.as_object_mut() {
            m.remove("topology");
            m.remove("suspension");
        }
        let mc = if self.mc.is_statistical() {
            serde_json::to_value(&self.mc).unwrap_or_default()
        } else {
            serde_json::Value::Null
        };
        serde_json::json!({"config": v, "monte_carlo": mc}).to_string()
    }
}

/// A value as the id and `--params` write it: Rust's shortest round-trip
/// decimal form (`20000`, `0.1`), −0 as 0.
pub fn exact(v: f64) -> String {
    format!("{}", v + 0.0)
}

/// The parameters of a network's elements on both axles, in symbol order
/// (K, k, c, b, plain before indexed), front before rear: the values that
/// enter its run.
pub fn network_symbol_params(network: &Network) -> Vec<&'static SuspensionParam> {
    network
        .symbols()
        .into_iter()
        .flat_map(|s| [symbol_param(s, true), symbol_param(s, false)])
        .collect()
}

/// The values of a network's elements in `params` ([`network_symbol_params`]).
pub fn network_values(network: &Network, params: &SuspensionParams) -> Vec<(String, f64)> {
    network_symbol_params(network)
        .into_iter()
        .map(|p| (p.name.to_string(), p.value(params)))
        .collect()
}

/// Values as `--params` takes them: `kf=20000,cf=1500`.
pub fn params_text<'a>(values: impl IntoIterator<Item = (&'a str, f64)>) -> String {
    values
        .into_iter()
        .map(|(n, v)| format!("{n}={}", exact(v)))
        .collect::<Vec<_>>()
        .join(",")
}

/// Design ids of one set of conditions (hashed once, so that a scan of a
/// million rows hashes only each row's network and values).
#[derive(Clone, Debug)]
pub struct DesignIds {
    prefix: Fnv1a,
    /// The suspension parameters that the Monte Carlo set draws per
    /// realisation.
    perturbed: Vec<&'static SuspensionParam>,
    base: SuspensionParams,
}

impl DesignIds {
    pub fn new(conditions: &Conditions) -> DesignIds {
        let mut prefix = Fnv1a::new();
        prefix.update(ID_TAG.as_bytes());
        prefix.update(b"\n");
        prefix.update(conditions.id_text().as_bytes());
        prefix.update(b"\n");
        let perturbed = conditions
            .mc
            .perturb
            .iter()
            .filter_map(|p| p.key.strip_prefix("suspension."))
            .filter_map(suspension_param)
            .collect();
        DesignIds {
            prefix,
            perturbed,
            base: conditions.config.suspension,
        }
    }

    /// The network values that a realisation draws rather than the design
    /// sets: those that follow a perturbed suspension key and that the row
    /// does not set on top of the realisation's values (`on_top`: the
    /// optimised variables, a scan's varied parameters).
    pub fn drawn(&self, network: &Network, on_top: &[&'static SuspensionParam]) -> Vec<String> {
        if self.perturbed.is_empty() {
            return Vec::new();
        }
        let mut p = self.base;
        for q in &self.perturbed {
            q.assign(&mut p, f64::NAN);
        }
        for q in on_top {
            q.assign(&mut p, 0.0);
        }
        network_symbol_params(network)
            .into_iter()
            .filter(|q| q.value(&p).is_nan())
            .map(|q| q.name.to_string())
            .collect()
    }

    /// The id of `network` at the values of `params` (the row's: the base
    /// with its own values on top), `drawn` ([`DesignIds::drawn`]) labelled
    /// as drawn.
    pub fn id(&self, network: &Network, params: &SuspensionParams, drawn: &[String]) -> String {
        let value = |p: &SuspensionParam| {
            if drawn.iter().any(|d| d == p.name) {
                "~".to_string()
            } else {
                exact(p.value(params))
            }
        };
        let label = |s: Symbol| {
            format!(
                "{}({}/{})",
                s.element.symbol(),
                value(symbol_param(s, true)),
                value(symbol_param(s, false))
            )
        };
        let mut h = self.prefix;
        h.update(labelled_key(network, &label).as_bytes());
        h.hex()
    }
}

/// A point's smallest improvement over the reference across the
/// objectives: min_j (1 − f_j / r_j) (0.1 is 10 % better in the objective
/// it improves least). −∞ where a value is not finite.
pub fn smallest_improvement(f: &[f64], reference: &[f64]) -> f64 {
    f.iter()
        .zip(reference)
        .map(|(v, r)| 1.0 - v / r)
        .map(|x| if x.is_finite() { x } else { f64::NEG_INFINITY })
        .fold(f64::INFINITY, f64::min)
}

/// The knee of a front: among the eligible points (`(objectives,
/// eligible)`, feasible and, on a GPU run, confirmed by the reference),
/// the one of largest [`smallest_improvement`] over `reference`, the first
/// of equals; None where no point is eligible.
pub fn knee<'a>(
    points: impl IntoIterator<Item = (&'a [f64], bool)>,
    reference: &[f64],
) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (k, (f, eligible)) in points.into_iter().enumerate() {
        if !eligible {
            continue;
        }
        let s = smallest_improvement(f, reference);
        if best.is_none_or(|(_, b)| s > b) {
            best = Some((k, s));
        }
    }
    best.map(|(k, _)| k)
}

/// Change of a value against its reference, %: None where the reference
/// is zero or not finite, or for the final speed (how far the car got,
/// not how well it rode).
pub fn change_pct(name: &str, value: f64, reference: f64) -> Option<f64> {
    if name == "final_speed" || !reference.is_finite() || reference.abs() < 1e-12 {
        return None;
    }
    let c = 100.0 * (value / reference - 1.0);
    c.is_finite().then_some(c)
}

/// Named values in a fixed order (a TOML table written in that order).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Named(pub Vec<(String, f64)>);

impl Named {
    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }

    /// Metrics in schema order (the others after, as given).
    fn in_metric_order(mut self) -> Named {
        let rank = |n: &str| {
            METRIC_NAMES
                .iter()
                .position(|(m, _)| *m == n)
                .unwrap_or(METRIC_NAMES.len())
        };
        self.0.sort_by_key(|(n, _)| rank(n));
        self
    }

    /// Every metric of `m`.
    pub fn of_metrics(m: &Metrics) -> Named {
        Named(
            METRIC_NAMES
                .iter()
                .zip(m.to_array())
                .map(|((n, _), v)| (n.to_string(), v))
                .collect(),
        )
    }
}

impl Serialize for Named {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for Named {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let m = std::collections::BTreeMap::<String, f64>::deserialize(d)?;
        Ok(Named(m.into_iter().collect()))
    }
}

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
    /// ([`DesignIds::drawn`]; empty unless a suspension key is perturbed).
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
    pub fn network(&self) -> Result<Network, ConfigError> {
        parse(&self.expression).map_err(|e| invalid("expression", e.to_string()))
    }

    /// The topology the design runs: its name and its expression as the
    /// row ran it.
    pub fn topology(&self) -> Result<Topology, ConfigError> {
        Ok(Topology {
            name: self.topology.clone(),
            expression: self.expression.clone(),
            network: self.network()?,
        })
    }

    /// The values the design sets on top of a realisation's (all but the
    /// drawn ones).
    pub fn set_values(&self) -> Vec<(&'static SuspensionParam, f64)> {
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
    pub fn current_id(&self) -> Result<String, ConfigError> {
        let ids = DesignIds::new(&self.conditions);
        Ok(ids.id(&self.network()?, &self.config().suspension, &self.drawn))
    }

    /// The values as `--params` takes them.
    pub fn params_text(&self) -> String {
        params_text(self.values.iter().map(|(n, v)| (n.as_str(), *v)))
    }

    /// The change of each of the row's metrics against passive, %.
    pub fn changes(&self) -> Vec<(String, Option<f64>)> {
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
    pub fn from_toml_str(text: &str, path: &str) -> Result<Design, ConfigError> {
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

    /// Reads a design file.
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
pub fn check_rerun(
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
    pub fn table(&self) -> String {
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

/// A road class as outputs name it: A–H, or `none`.
fn road_class(cfg: &Config) -> String {
    cfg.road
        .class
        .map(|c| c.letter().to_string())
        .unwrap_or_else(|| "none".into())
}

/// Six decimals; empty-looking `-` where not finite.
fn fixed(v: f64) -> String {
    if v.is_finite() {
        let s = format!("{v:.6}");
        match s.strip_prefix('-') {
            Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
            _ => s,
        }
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
    use crate::model::network::resolve;

    fn conditions() -> Conditions {
        Conditions::new(&Config::default(), &MonteCarlo::single(1))
    }

    #[test]
    fn the_id_is_the_network_and_its_values_whatever_the_writing() {
        let ids = DesignIds::new(&conditions());
        let mut p = SuspensionParams::default();
        p.set("kf", 12_000.0).unwrap();
        let l4 = resolve("L4").unwrap().network;
        let turned = parse("(c | k) - b | K").unwrap();
        assert_eq!(ids.id(&l4, &p, &[]), ids.id(&turned, &p, &[]));
        // Indexed symbols with the same values: the same design.
        let mut q = p;
        for (n, v) in [
            ("k1f", 12_000.0),
            ("k1r", p.spring_rear()),
            ("c1f", p.damper_front),
            ("c1r", p.damper_rear),
            ("b1f", p.inerter_front),
            ("b1r", p.inerter_rear),
        ] {
            q.set(n, v).unwrap();
        }
        let indexed = parse("K | b1 - (k1 | c1)").unwrap();
        assert_eq!(ids.id(&l4, &p, &[]), ids.id(&indexed, &q, &[]));
        // Another value, another network or other conditions: another id.
        let mut r = p;
        r.set("kf", 12_000.000_000_001).unwrap();
        assert_ne!(ids.id(&l4, &p, &[]), ids.id(&l4, &r, &[]));
        let l5 = resolve("L5").unwrap().network;
        assert_ne!(ids.id(&l4, &p, &[]), ids.id(&l5, &p, &[]));
        let mut cfg = Config::default();
        cfg.maneuver.speed = 21.0;
        let other = DesignIds::new(&Conditions::new(&cfg, &MonteCarlo::single(1)));
        assert_ne!(ids.id(&l4, &p, &[]), other.id(&l4, &p, &[]));
        // A value the network lacks is not the design's.
        let mut s = p;
        s.set("bf", 900.0).unwrap();
        let passive = resolve("passive").unwrap().network;
        assert_eq!(ids.id(&passive, &p, &[]), ids.id(&passive, &s, &[]));
        assert_eq!(ids.id(&l4, &p, &[]).len(), 16);
    }

    #[test]
    fn the_knee_maximises_the_smallest_improvement() {
        let reference = [1.0, 1.0, 1.0];
        let pts: [[f64; 3]; 3] = [[0.5, 0.99, 0.9], [0.9, 0.9, 0.92], [0.95, 0.6, 0.7]];
        let k = knee(pts.iter().map(|p| (p.as_slice(), true)), &reference);
        assert_eq!(k, Some(1), "0.08 against 0.01 and 0.05");
        let k = knee(
            pts.iter().enumerate().map(|(i, p)| (p.as_slice(), i != 1)),
            &reference,
        );
        assert_eq!(k, Some(2));
        assert_eq!(
            knee(pts.iter().map(|p| (p.as_slice(), false)), &reference),
            None
        );
        assert!((smallest_improvement(&pts[1], &reference) - 0.08).abs() < 1e-12);
    }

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
            passive: Named::of_metrics(&Metrics::from_array([1.0 / 7.0; 9])),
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
