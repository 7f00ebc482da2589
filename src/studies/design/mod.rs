//! Designs: one network with its element values, found under one set of
//! run conditions, as a researcher picks it from a front, a search or a
//! scan, re-runs it and hands it on.
//!
//! * **The id** (`DesignIds`): 16 hex digits of FNV-1a over the
//!   network's canonical form with every element labelled by its front and
//!   rear values ([`labelled_key`]: member order, nesting and symbol names
//!   do not matter) and the conditions: the whole configuration but the
//!   topology and the suspension values (the design's own values are in the
//!   labels; the others do not enter its run), and the Monte Carlo set of a
//!   robust design. Equal ids are the same lanes: the same metrics on the
//!   same backend.
//! * **The knee** (`knee`): the recommended compromise of a front, the
//!   eligible point whose smallest improvement over passive across the
//!   objectives, min_j (1 − f_j / f_j^passive), is largest.
//! * **The design file** ([`Design::to_toml`]): a TOML whose `[design]`
//!   table holds the network, the values, the row's metrics, the passive
//!   reference and where the row came from, and whose other tables are the
//!   whole configuration it was found under; `--config` reads it as that
//!   configuration, `simulate --design` re-runs the design.
//!
//! The parts: this module (ids, values, the knee), [`file`] (the design
//! and its file), `rerun` (a re-run against its row).

mod file;
mod rerun;
pub use file::Design;
pub(crate) use file::*;
pub(crate) use rerun::*;

use serde::{Deserialize, Serialize};

use crate::config::{Config, SuspensionParams};
use crate::engine::metrics::METRIC_NAMES;
use crate::hash::Fnv1a;
use crate::model::network::{labelled_key, Network, Symbol};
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
    pub(crate) fn new(config: &Config, mc: &MonteCarlo) -> Conditions {
        let mut config = config.clone();
        config.topology = None;
        Conditions {
            config,
            mc: mc.clone(),
        }
    }

    /// The text the id hashes: every configuration key but the topology,
    /// the suspension values and the problem (what a study judged the
    /// design by is not the design), and the Monte Carlo set where it is
    /// statistical.
    fn id_text(&self) -> String {
        let mut v = serde_json::to_value(&self.config).unwrap_or_default();
        if let Some(m) = v.as_object_mut() {
            m.remove("topology");
            m.remove("suspension");
            m.remove("problem");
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
pub(crate) fn exact(v: f64) -> String {
    format!("{}", v + 0.0)
}

/// The parameters of a network's elements on both axles, in symbol order
/// (K, k, c, b, plain before indexed), front before rear: the values that
/// enter its run.
pub(crate) fn network_symbol_params(network: &Network) -> Vec<&'static SuspensionParam> {
    network
        .symbols()
        .into_iter()
        .flat_map(|s| [symbol_param(s, true), symbol_param(s, false)])
        .collect()
}

/// The values of a network's elements in `params` ([`network_symbol_params`]).
pub(crate) fn network_values(network: &Network, params: &SuspensionParams) -> Vec<(String, f64)> {
    network_symbol_params(network)
        .into_iter()
        .map(|p| (p.name.to_string(), p.value(params)))
        .collect()
}

/// Values as `--params` takes them: `kf=20000,cf=1500`.
pub(crate) fn params_text<'a>(values: impl IntoIterator<Item = (&'a str, f64)>) -> String {
    values
        .into_iter()
        .map(|(n, v)| format!("{n}={}", exact(v)))
        .collect::<Vec<_>>()
        .join(",")
}

/// Design ids of one set of conditions (hashed once, so that a scan of a
/// million rows hashes only each row's network and values).
#[derive(Clone, Debug)]
pub(crate) struct DesignIds {
    prefix: Fnv1a,
    /// The suspension parameters that the Monte Carlo set draws per
    /// realisation.
    perturbed: Vec<&'static SuspensionParam>,
    base: SuspensionParams,
}

impl DesignIds {
    pub(crate) fn new(conditions: &Conditions) -> DesignIds {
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
    pub(crate) fn drawn(
        &self,
        network: &Network,
        on_top: &[&'static SuspensionParam],
    ) -> Vec<String> {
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
    pub(crate) fn id(
        &self,
        network: &Network,
        params: &SuspensionParams,
        drawn: &[String],
    ) -> String {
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
pub(crate) fn smallest_improvement(f: &[f64], reference: &[f64]) -> f64 {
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
pub(crate) fn knee<'a>(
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
/// is zero or not finite, or for a metric where lower is not better (the
/// final speed: how far the car got, not how well it rode).
pub(crate) fn change_pct(name: &str, value: f64, reference: f64) -> Option<f64> {
    let rated = crate::engine::metrics::metric(name).is_none_or(|m| m.lower_is_better);
    if !rated || !reference.is_finite() || reference.abs() < 1e-12 {
        return None;
    }
    let c = 100.0 * (value / reference - 1.0);
    c.is_finite().then_some(c)
}

/// Six decimals, and no sign on a value that rounds to zero (a final
/// speed of −1.9e-8 m/s prints 0.000000, not -0.000000).
pub(crate) fn fixed(v: f64) -> String {
    let s = format!("{v:.6}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// Named values in a fixed order (a TOML table written in that order).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Named(pub Vec<(String, f64)>);

impl Named {
    pub(crate) fn get(&self, name: &str) -> Option<f64> {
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
    #[cfg(test)]
    pub(crate) fn of_metrics(m: &crate::engine::metrics::Metrics) -> Named {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::network::{parse, resolve};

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
            ("k1r", p.get("kr").unwrap()),
            ("c1f", p.get("cf").unwrap()),
            ("c1r", p.get("cr").unwrap()),
            ("b1f", p.get("bf").unwrap()),
            ("b1r", p.get("br").unwrap()),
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
        // What a study judged it by is not the design.
        let mut cfg = Config::default();
        cfg.problem.objectives = vec!["aw_z".into()];
        let judged = DesignIds::new(&Conditions::new(&cfg, &MonteCarlo::single(1)));
        assert_eq!(ids.id(&l4, &p, &[]), judged.id(&l4, &p, &[]));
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
}
