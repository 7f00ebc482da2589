//! What isdlab says about its inputs without running anything: the
//! configuration (`isdlab config`), one network (`isdlab topology`) and
//! every network of an element budget (`isdlab networks`), each as a
//! typed value that renders itself as text, JSON or CSV.

use serde_json::json;

use super::search::enumerate_error;
use super::AppError;
use crate::config::{builtin_config, builtin_names, Config, SuspensionParams, BUILTIN_CONFIGS};
use crate::model::network::{
    enumerate, resolve, Admittance, Budget, Element, ElementValues, Enumerated, MAX_LISTING,
};
use crate::model::suspension::{network_params, Axle, ElementKey};

/// What `isdlab config` prints.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ConfigQuery {
    /// Every default as TOML, headed by the built-in names.
    Defaults,
    /// The built-in configurations, a line each.
    List,
    /// One built-in configuration (or `default`) as TOML.
    Show(String),
}

/// The text `isdlab config` prints for `query`.
pub fn config_text(query: &ConfigQuery) -> Result<String, AppError> {
    // Every section, also those a configuration leaves out where they
    // are the default ([comfort], [problem]).
    let defaults = || {
        let c = Config::default();
        let failed =
            |e: toml::ser::Error| AppError::Failed(format!("serialising the default config: {e}"));
        let mut text = toml::to_string_pretty(&c).map_err(failed)?;
        for (name, table) in [
            (
                "comfort",
                toml::to_string_pretty(&c.comfort).map_err(failed)?,
            ),
            (
                "problem",
                toml::to_string_pretty(&c.problem).map_err(failed)?,
            ),
        ] {
            text.push_str(&format!("\n[{name}]\n{table}"));
        }
        Ok::<String, AppError>(text)
    };
    Ok(match query {
        ConfigQuery::List => {
            let width = BUILTIN_CONFIGS
                .iter()
                .map(|b| b.name.len())
                .max()
                .unwrap_or(7)
                .max(7);
            let mut t = format!(
                "{:<width$}  the built-in defaults (isdlab config)\n",
                "default"
            );
            for b in &BUILTIN_CONFIGS {
                t.push_str(&format!("{:<width$}  {}\n", b.name, b.about));
            }
            t
        }
        ConfigQuery::Show(name) if name == "default" => defaults()?,
        ConfigQuery::Show(name) => builtin_config(name)
            .ok_or_else(|| {
                AppError::Input(format!(
                    "--show: no built-in configuration '{}'; allowed: default, {}",
                    crate::validate::excerpt(name, 80),
                    builtin_names()
                ))
            })?
            .toml
            .to_string(),
        ConfigQuery::Defaults => format!(
            "# isdlab {}: every default. Built-in configurations (--config NAME from any directory; \
             isdlab config --show NAME prints one): {}\n{}",
            env!("CARGO_PKG_VERSION"),
            builtin_names(),
            defaults()?
        ),
    })
}

/// One network at given element values: its expression and admittance.
#[derive(Clone, Debug)]
pub struct TopologyInfo {
    pub name: String,
    pub expression: String,
    /// The element values it was evaluated at (the front axle's
    /// defaults, then `--params`).
    pub values: ElementValues,
    pub admittance: Admittance,
}

/// The network `name` (a preset or an expression) at the front axle's
/// default element values, with `params` (`K`, `k`, `c`, `b`) on top; the
/// spring k is the support spring K unless given.
pub fn topology(name: &str, params: &[(String, f64)]) -> Result<TopologyInfo, AppError> {
    let topology = resolve(name).map_err(|e| AppError::Input(e.to_string()))?;
    // The front axle's values, by key: `k` follows `K` unless given.
    let mut p = SuspensionParams::default();
    for (name, value) in params {
        let mut chars = name.chars();
        let element = match (chars.next().and_then(Element::from_symbol), chars.next()) {
            (Some(e), None) => e,
            _ => {
                return Err(AppError::Input(format!(
                    "--params: unknown element '{name}'; allowed: K, k, c, b"
                )))
            }
        };
        p.set_value(ElementKey::new(Axle::Front, element, 0), *value);
    }
    let v = p.axle_values(Axle::Front);
    let admittance = topology
        .network
        .admittance(&v)
        .map_err(|e| AppError::Input(e.to_string()))?;
    Ok(TopologyInfo {
        name: topology.name,
        expression: topology.expression,
        values: v,
        admittance,
    })
}

impl TopologyInfo {
    pub fn to_json(&self) -> serde_json::Value {
        let v = &self.values;
        json!({
            "name": self.name,
            "expression": self.expression,
            "numerator": self.admittance.numerator,
            "denominator": self.admittance.denominator,
            "params": {
                "K": v.get(Element::SupportSpring),
                "k": v.get(Element::Spring),
                "c": v.get(Element::Damper),
                "b": v.get(Element::Inerter),
            },
        })
    }

    /// The lines of `isdlab topology`.
    pub fn text(&self) -> String {
        let v = &self.values;
        format!(
            "{} = {}\nK = {} N/m, k = {} N/m, c = {} N·s/m, b = {} kg\n\
             Y(s) = N(s)/D(s), descending powers of s\n  N: {:?}\n  D: {:?}\n",
            self.name,
            self.expression,
            v.get(Element::SupportSpring),
            v.get(Element::Spring),
            v.get(Element::Damper),
            v.get(Element::Inerter),
            self.admittance.numerator,
            self.admittance.denominator
        )
    }
}

/// Every network of an element budget (`isdlab networks`).
pub struct Listing {
    pub budget: Budget,
    /// With the supporting spring K.
    pub support: bool,
    pub networks: Vec<Enumerated>,
}

/// The networks of the budget `elements` (`b=1,k=2,c=2`), at most `max`
/// of them (1 to [`MAX_LISTING`]); an error names `--elements` or
/// `--max` and the value given.
pub fn networks(elements: &str, support: bool, max: usize) -> Result<Listing, AppError> {
    let named = |e| enumerate_error("--elements", elements, e);
    let budget = Budget::parse(elements).map_err(named)?;
    if !(1..=MAX_LISTING).contains(&max) {
        return Err(AppError::Input(format!(
            "--max {max} is out of range: allowed 1 to {MAX_LISTING} (a listing of that many holds under 1 GiB)"
        )));
    }
    let networks = enumerate(budget, support, max).map_err(named)?;
    Ok(Listing {
        budget,
        support,
        networks,
    })
}

/// A network's parameter names, as `--params` and the optimisation name
/// them.
pub(crate) fn parameters_of(e: &Enumerated) -> Vec<String> {
    network_params(&e.network)
        .iter()
        .map(|p| p.name.to_string())
        .collect()
}

impl Listing {
    /// The listing as JSON, the count last.
    pub fn json_text(&self) -> String {
        let nets: Vec<serde_json::Value> = self
            .networks
            .iter()
            .map(|e| {
                json!({
                    "id": e.id,
                    "expression": e.expression,
                    "preset": e.preset,
                    "states": e.order,
                    "elements": e.elements,
                    "parameters": parameters_of(e),
                })
            })
            .collect();
        // Written by hand so that the count comes last.
        let nets = serde_json::to_string_pretty(&nets)
            .unwrap_or_default()
            .replace('\n', "\n  ");
        format!(
            "{{\n  \"budget\": {},\n  \"support\": {},\n  \"networks\": {nets},\n  \"count\": {}\n}}",
            json!(self.budget.to_text()),
            self.support,
            self.networks.len()
        )
    }

    /// The CSV header, then a row per network.
    pub fn csv_lines(&self) -> impl Iterator<Item = String> + '_ {
        let header = "id,expression,preset,states,elements,parameters".to_string();
        std::iter::once(header).chain(self.networks.iter().map(|e| {
            format!(
                "{},{},{},{},{},{}",
                e.id,
                crate::studies::scan::csv_text(&e.expression),
                e.preset.unwrap_or(""),
                e.order,
                e.elements,
                parameters_of(e).join(" ")
            )
        }))
    }

    /// The table: a header, a line per network, and the count.
    pub fn table_lines(&self) -> impl Iterator<Item = String> + '_ {
        let width = self
            .networks
            .iter()
            .map(|e| e.expression.chars().count())
            .max()
            .unwrap_or(10)
            .max(10);
        let header = format!(
            "{:<12}  {:>6}  {:<7}  {:<width$}  parameters",
            "id", "states", "preset", "expression"
        );
        let with = if self.support {
            "with the supporting spring K"
        } else {
            "without the supporting spring"
        };
        let b = self.budget;
        let count = format!(
            "{} networks within b={}, k={}, c={}, {with}",
            self.networks.len(),
            b.inerters,
            b.springs,
            b.dampers
        );
        std::iter::once(header)
            .chain(self.networks.iter().map(move |e| {
                format!(
                    "{:<12}  {:>6}  {:<7}  {:<width$}  {}",
                    e.id,
                    e.order,
                    e.preset.unwrap_or("-"),
                    e.expression,
                    parameters_of(e).join(" ")
                )
            }))
            .chain(std::iter::once(count))
    }
}
