//! The suspension parameters: one table (`SUSPENSION_PARAMS`) of names,
//! units, defaults and optimisation-box ranges, from which the
//! CLI's `--params`, the config's `[suspension]`, the optimisation box, the
//! random sampling and the JSON outputs all read; and the per-run values of
//! both axles ([`SuspensionParams`]), one map keyed by `ElementKey`
//! (axle, element kind, index) from which every parameter name, the
//! axles' [`ElementValues`], the lane-model cache key and the optimisation
//! box are derived.

use std::sync::LazyLock;

use serde::{Deserialize, Serialize};

use crate::model::network::{Element, ElementValues, Symbol, KINDS, MAX_INDEX, SLOTS};
use crate::validate::{check_range, ConfigError};

/// Inertance used where none is given (kg). The paper gives no default
/// inertance; 500 kg is inside the optimisation box and of the size used
/// in vehicle inerter studies. A documented assumption.
pub(crate) const DEFAULT_INERTANCE: f64 = 500.0;

/// Upper limit accepted for any element value (N/m, N·s/m or kg): far
/// beyond any real strut, low enough to keep the arithmetic well scaled.
pub(crate) const ELEMENT_VALUE_MAX: f64 = 1e7;

/// An axle: the values of one corner's network are mirrored left/right.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) enum Axle {
    Front,
    Rear,
}

impl Axle {
    /// Front, rear.
    pub(crate) const ALL: [Axle; 2] = [Axle::Front, Axle::Rear];

    /// The axle of `front`.
    pub(crate) const fn of(front: bool) -> Axle {
        if front {
            Axle::Front
        } else {
            Axle::Rear
        }
    }

    /// 0 front, 1 rear.
    pub(crate) const fn index(self) -> usize {
        match self {
            Axle::Front => 0,
            Axle::Rear => 1,
        }
    }

    /// The suffix of its parameter names: `f` or `r`.
    pub(crate) const fn suffix(self) -> char {
        match self {
            Axle::Front => 'f',
            Axle::Rear => 'r',
        }
    }
}

/// The key of one suspension value: an axle and an element symbol (kind
/// and index, 0 for the plain `K`, `k`, `c`, `b`; 1–9 for `k1`…`b9`). Its
/// parameter name is the symbol and the axle's suffix (`k1f`, `Kr`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub(crate) struct ElementKey {
    pub axle: Axle,
    pub symbol: Symbol,
}

impl ElementKey {
    pub const fn new(axle: Axle, element: Element, index: u8) -> ElementKey {
        ElementKey {
            axle,
            symbol: Symbol { element, index },
        }
    }

    /// The key of a plain element (`kf`).
    pub(crate) const fn plain(axle: Axle, element: Element) -> ElementKey {
        ElementKey::new(axle, element, 0)
    }

    /// The parameter name: `kf`, `k1f`, `Kr`.
    pub(crate) fn name(&self) -> String {
        format!("{}{}", self.symbol, self.axle.suffix())
    }

    /// Every key, axle by axle in symbol order (K; k, k1…k9; c…; b…): 31
    /// per axle (the supporting spring has no indexed symbols).
    pub(crate) fn all() -> impl Iterator<Item = ElementKey> {
        Axle::ALL.into_iter().flat_map(|axle| {
            Element::ALL.into_iter().flat_map(move |e| {
                let top = if e == Element::SupportSpring {
                    0
                } else {
                    MAX_INDEX
                };
                (0..=top).map(move |i| ElementKey::new(axle, e, i))
            })
        })
    }

    /// The key whose value this one reads (an indexed `K` reads `K`).
    fn normalised(self) -> ElementKey {
        ElementKey {
            axle: self.axle,
            symbol: self.symbol.normalised(),
        }
    }
}

/// One suspension parameter: an [`ElementKey`] with its name, unit,
/// default and box.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SuspensionParam {
    /// Name in `--params`, the config's `[suspension]` and every output:
    /// the key's name.
    pub name: &'static str,
    pub unit: &'static str,
    /// Default value; `None` for the auxiliary springs, whose default is
    /// the supporting spring K of the same axle, and for the indexed
    /// elements, which follow their kind.
    pub default: Option<f64>,
    /// Range in the paper's optimisation box (docs/model.md §7); `None`
    /// for the supporting springs, which stay fixed.
    pub box_range: Option<(f64, f64)>,
    /// Which value it is.
    pub key: ElementKey,
}

/// Every suspension parameter, in the order of the optimisation vector
/// [k_f, k_r, c_f, c_r, b_f, b_r] and then the fixed springs K_f, K_r.
pub(crate) const SUSPENSION_PARAMS: [SuspensionParam; 8] = [
    SuspensionParam {
        name: "kf",
        unit: "N/m",
        default: None,
        box_range: Some((0.0, 30_000.0)),
        key: ElementKey::plain(Axle::Front, Element::Spring),
    },
    SuspensionParam {
        name: "kr",
        unit: "N/m",
        default: None,
        box_range: Some((0.0, 30_000.0)),
        key: ElementKey::plain(Axle::Rear, Element::Spring),
    },
    SuspensionParam {
        name: "cf",
        unit: "N·s/m",
        default: Some(1800.0),
        box_range: Some((0.0, 5000.0)),
        key: ElementKey::plain(Axle::Front, Element::Damper),
    },
    SuspensionParam {
        name: "cr",
        unit: "N·s/m",
        default: Some(1500.0),
        box_range: Some((0.0, 5000.0)),
        key: ElementKey::plain(Axle::Rear, Element::Damper),
    },
    SuspensionParam {
        name: "bf",
        unit: "kg",
        default: Some(DEFAULT_INERTANCE),
        box_range: Some((0.0, 5000.0)),
        key: ElementKey::plain(Axle::Front, Element::Inerter),
    },
    SuspensionParam {
        name: "br",
        unit: "kg",
        default: Some(DEFAULT_INERTANCE),
        box_range: Some((0.0, 5000.0)),
        key: ElementKey::plain(Axle::Rear, Element::Inerter),
    },
    SuspensionParam {
        name: "Kf",
        unit: "N/m",
        default: Some(25_000.0),
        box_range: None,
        key: ElementKey::plain(Axle::Front, Element::SupportSpring),
    },
    SuspensionParam {
        name: "Kr",
        unit: "N/m",
        default: Some(22_000.0),
        box_range: None,
        key: ElementKey::plain(Axle::Rear, Element::SupportSpring),
    },
];

/// Names accepted by `--params` on `simulate`, in table order.
pub(crate) const SUSPENSION_PARAM_NAMES: [&str; 8] = {
    let mut names = [""; 8];
    let mut i = 0;
    while i < 8 {
        names[i] = SUSPENSION_PARAMS[i].name;
        i += 1;
    }
    names
};

/// The optimisation box, (name, lower, upper, unit), from the table.
pub const OPT_BOX: [(&str, f64, f64, &str); 6] = {
    let mut b = [("", 0.0, 0.0, ""); 6];
    let mut i = 0;
    let mut k = 0;
    while i < SUSPENSION_PARAMS.len() {
        if let Some((lo, hi)) = SUSPENSION_PARAMS[i].box_range {
            b[k] = (SUSPENSION_PARAMS[i].name, lo, hi, SUSPENSION_PARAMS[i].unit);
            k += 1;
        }
        i += 1;
    }
    assert!(k == 6);
    b
};

impl SuspensionParam {
    /// This parameter's value in `p`.
    pub(crate) fn value(&self, p: &SuspensionParams) -> f64 {
        p.value(self.key)
    }

    /// Sets this parameter in `p` (unchecked: [`SuspensionParams::validate`]
    /// checks the whole set).
    pub(crate) fn assign(&self, p: &mut SuspensionParams, v: f64) {
        p.set_value(self.key, v);
    }

    /// Whether this is an indexed element's parameter (`k1f`).
    pub(crate) fn is_indexed(&self) -> bool {
        self.key.symbol.index > 0
    }

    /// Whether the value is set in `p` (not following a default).
    fn is_set(&self, p: &SuspensionParams) -> bool {
        p.own(self.key).is_some()
    }
}

/// The per-axle parameters of the indexed elements, `k1f, k1r, …, b9r`
/// (kind k, c, b; index 1–9; front, rear), named by their keys. Each
/// takes its kind's unit and box and (until set) value: `k2f` is `kf`
/// until given.
pub(crate) static INDEXED_PARAMS: LazyLock<Vec<SuspensionParam>> = LazyLock::new(|| {
    let mut out = Vec::with_capacity(54);
    for element in [Element::Spring, Element::Damper, Element::Inerter] {
        for index in 1..=MAX_INDEX {
            for axle in Axle::ALL {
                let key = ElementKey::new(axle, element, index);
                let base = plain_param(ElementKey::plain(axle, element));
                out.push(SuspensionParam {
                    name: Box::leak(key.name().into_boxed_str()),
                    unit: base.unit,
                    default: None,
                    box_range: base.box_range,
                    key,
                });
            }
        }
    }
    out
});

/// The table entry of a plain key.
fn plain_param(key: ElementKey) -> &'static SuspensionParam {
    SUSPENSION_PARAMS
        .iter()
        .find(|p| p.key == key)
        .expect("every plain key has a table entry")
}

/// Every parameter: the table's, then the indexed.
pub(crate) fn all_params() -> impl Iterator<Item = &'static SuspensionParam> {
    SUSPENSION_PARAMS.iter().chain(INDEXED_PARAMS.iter())
}

/// The table entry of a parameter name: one of [`SUSPENSION_PARAMS`] or of
/// [`INDEXED_PARAMS`].
pub(crate) fn suspension_param(name: &str) -> Option<&'static SuspensionParam> {
    all_params().find(|p| p.name == name)
}

/// The parameter of a key.
pub(crate) fn key_param(key: ElementKey) -> &'static SuspensionParam {
    let key = key.normalised();
    all_params()
        .find(|p| p.key == key)
        .expect("every key has a parameter")
}

/// The parameter of a network symbol on one axle (`k1`, front: `k1f`).
pub(crate) fn symbol_param(symbol: Symbol, front: bool) -> &'static SuspensionParam {
    key_param(ElementKey {
        axle: Axle::of(front),
        symbol,
    })
}

/// The optimised parameters of a network: for every element symbol but
/// the supporting spring K (which stays fixed), in symbol order (springs,
/// dampers, inerters; plain before indexed), its front and rear values.
/// A network without any inerter still optimises b (bf, br) when it uses
/// plain symbols only, as the optimisation of the paper's layouts always
/// has; a network of indexed symbols optimises exactly its elements.
pub(crate) fn network_params(
    network: &crate::model::network::Network,
) -> Vec<&'static SuspensionParam> {
    let symbols = network.symbols();
    let mut chosen: Vec<Symbol> = symbols
        .iter()
        .copied()
        .filter(|s| s.element != Element::SupportSpring)
        .collect();
    let plain_only = chosen.iter().all(|s| s.index == 0);
    for e in [Element::Damper, Element::Inerter] {
        if plain_only && !chosen.iter().any(|s| s.element == e) {
            chosen.push(Symbol::plain(e));
        }
    }
    chosen.sort();
    chosen
        .into_iter()
        .flat_map(|s| [symbol_param(s, true), symbol_param(s, false)])
        .collect()
}

/// Every parameter name `--params` takes, for messages: the table's and
/// the indexed pattern.
pub(crate) fn param_names_help() -> String {
    format!(
        "{}, and per indexed element k1f…k9f, k1r…k9r, c1f…c9r, b1f…b9r",
        SUSPENSION_PARAM_NAMES.join(", ")
    )
}

/// Suspension element values of both axles (one corner's network is
/// mirrored left/right), one map keyed by `ElementKey`. An element that a
/// topology lacks is ignored. Defaults: `SUSPENSION_PARAMS`; an auxiliary
/// spring `k` follows its axle's `K` and an indexed element its kind
/// (`INDEXED_PARAMS`) until set. In a config file and in JSON the keys are
/// the parameter names (`Kf`, `kf`, …, `k1f`, …); an unknown key is an
/// error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SuspensionParams {
    /// Own values, [axle][kind, `Element::row`][index]; `None` follows.
    own: [[[Option<f64>; SLOTS]; KINDS]; 2],
}

impl Serialize for SuspensionParams {
    /// The table's keys (`Kf`, `Kr`, then `kf` … `br`; `kf`, `kr` as null
    /// while they follow K), then the indexed values that are set.
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(None)?;
        for p in SUSPENSION_PARAMS[6..].iter().chain(&SUSPENSION_PARAMS[..6]) {
            m.serialize_entry(p.name, &self.own(p.key))?;
        }
        for p in INDEXED_PARAMS.iter().filter(|p| p.is_set(self)) {
            m.serialize_entry(p.name, &p.value(self))?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for SuspensionParams {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let map: std::collections::BTreeMap<String, Option<f64>> =
            std::collections::BTreeMap::deserialize(d)?;
        let mut p = SuspensionParams::default();
        for (key, value) in map {
            let param = suspension_param(&key).ok_or_else(|| {
                D::Error::custom(format!(
                    "unknown suspension parameter `{key}`; allowed: {}",
                    param_names_help()
                ))
            })?;
            match value {
                Some(v) => param.assign(&mut p, v),
                // An auxiliary spring may follow its K again.
                None if param.default.is_none() && !param.is_indexed() => *p.slot(param.key) = None,
                None => {
                    return Err(D::Error::custom(format!(
                        "suspension parameter `{key}` must be a number ({})",
                        param.unit
                    )))
                }
            }
        }
        Ok(p)
    }
}

impl Default for SuspensionParams {
    fn default() -> Self {
        let mut s = SuspensionParams {
            own: [[[None; SLOTS]; KINDS]; 2],
        };
        for p in &SUSPENSION_PARAMS {
            *s.slot(p.key) = p.default;
        }
        s
    }
}

impl SuspensionParams {
    /// A key's own value: `None` where it follows (an auxiliary spring its
    /// axle's K, an indexed element its kind).
    pub(crate) fn own(&self, key: ElementKey) -> Option<f64> {
        let k = key.normalised();
        self.own[k.axle.index()][k.symbol.element.row()][k.symbol.index as usize]
    }

    /// A key's slot in the map.
    fn slot(&mut self, key: ElementKey) -> &mut Option<f64> {
        let k = key.normalised();
        &mut self.own[k.axle.index()][k.symbol.element.row()][k.symbol.index as usize]
    }

    /// A key's value, following where it has none of its own.
    pub(crate) fn value(&self, key: ElementKey) -> f64 {
        let k = key.normalised();
        self.own(k)
            .unwrap_or_else(|| match (k.symbol.element, k.symbol.index) {
                (Element::Spring, 0) => {
                    self.value(ElementKey::plain(k.axle, Element::SupportSpring))
                }
                (e, i) if i > 0 => self.value(ElementKey::plain(k.axle, e)),
                _ => 0.0,
            })
    }

    /// Sets a key's value (unchecked: `SuspensionParams::validate` checks
    /// the whole set; [`SuspensionParams::set`] checks one by name).
    pub(crate) fn set_value(&mut self, key: ElementKey, value: f64) {
        *self.slot(key) = Some(value);
    }

    /// The values of one axle's elements, as its networks read them.
    pub(crate) fn axle_values(&self, axle: Axle) -> ElementValues {
        let mut v = ElementValues::new(0.0, 0.0, 0.0, 0.0);
        for key in ElementKey::all().filter(|k| k.axle == axle) {
            if key.symbol.index == 0 {
                v.set(key.symbol, self.value(key));
            } else {
                v.set_own(key.symbol, self.own(key));
            }
        }
        v
    }

    /// Sets one value by its `--params` name.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ConfigError> {
        check_range(name, value, 0.0, ELEMENT_VALUE_MAX)?;
        let param = suspension_param(name).ok_or_else(|| ConfigError::Invalid {
            field: name.to_string(),
            message: format!(
                "unknown suspension parameter; allowed: {}",
                param_names_help()
            ),
        })?;
        param.assign(self, value);
        Ok(())
    }

    /// Value by `--params` name.
    pub fn get(&self, name: &str) -> Option<f64> {
        suspension_param(name).map(|p| p.value(self))
    }

    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        for p in SUSPENSION_PARAMS
            .iter()
            .chain(INDEXED_PARAMS.iter().filter(|p| p.is_set(self)))
        {
            check_range(
                &format!("suspension.{}", p.name),
                p.value(self),
                0.0,
                ELEMENT_VALUE_MAX,
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_table_entry_reads_and_writes_its_own_field() {
        for (i, p) in SUSPENSION_PARAMS.iter().enumerate() {
            let mut s = SuspensionParams::default();
            let v = 1000.0 + i as f64;
            s.set(p.name, v).unwrap();
            assert_eq!(s.get(p.name), Some(v), "{}", p.name);
            // No other parameter moved (the auxiliary springs follow K only
            // while unset).
            let base = SuspensionParams::default();
            for q in &SUSPENSION_PARAMS {
                if q.name != p.name && !(p.name.starts_with('K') && q.name.starts_with('k')) {
                    assert_eq!(
                        s.get(q.name),
                        base.get(q.name),
                        "{} moved {}",
                        p.name,
                        q.name
                    );
                }
            }
        }
    }

    #[test]
    fn the_defaults_are_the_tables_and_the_auxiliary_springs_follow_k() {
        let s = SuspensionParams::default();
        for p in &SUSPENSION_PARAMS {
            match p.default {
                Some(v) => assert_eq!(s.get(p.name), Some(v), "{}", p.name),
                None => {
                    let k = if p.name == "kf" { "Kf" } else { "Kr" };
                    assert_eq!(s.get(p.name), s.get(k));
                }
            }
        }
        assert_eq!(OPT_BOX.map(|b| b.0), ["kf", "kr", "cf", "cr", "bf", "br"]);
    }

    #[test]
    fn indexed_parameters_follow_their_kind_until_set_and_round_trip() {
        let mut s = SuspensionParams::default();
        assert_eq!(
            s.get("k3f"),
            s.get("Kf"),
            "k3f follows kf, which follows Kf"
        );
        assert_eq!(s.get("c1r"), s.get("cr"));
        assert_eq!(s.get("b9f"), s.get("bf"));
        s.set("kf", 18_000.0).unwrap();
        assert_eq!(s.get("k3f"), Some(18_000.0));
        s.set("k3f", 9_000.0).unwrap();
        s.set("b2r", 700.0).unwrap();
        assert_eq!(
            (s.get("k3f"), s.get("k3r"), s.get("kf")),
            (Some(9_000.0), Some(22_000.0), Some(18_000.0))
        );
        assert_eq!(s.get("b2r"), Some(700.0));
        // The config and JSON forms carry exactly the set values.
        let text = toml::to_string(&s).unwrap();
        assert!(
            text.contains("k3f = 9000.0") && !text.contains("k4f"),
            "{text}"
        );
        let back: SuspensionParams = toml::from_str(&text).unwrap();
        assert_eq!(back, s);
        let json: SuspensionParams =
            serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(json, s);
        // Unknown and out-of-range names are errors naming them.
        assert!(s.set("k0f", 1.0).unwrap_err().to_string().contains("k0f"));
        assert!(s.set("K1f", 1.0).is_err());
        assert!(s.set("k10f", 1.0).is_err());
        let err = toml::from_str::<SuspensionParams>("k1x = 3.0")
            .unwrap_err()
            .to_string();
        assert!(err.contains("k1x"), "{err}");
        assert!(s.set("c4f", -1.0).unwrap_err().to_string().contains("c4f"));
        // The box of an indexed parameter is its kind's.
        let k = suspension_param("k5r").unwrap();
        assert_eq!(k.box_range, suspension_param("kr").unwrap().box_range);
        assert_eq!(INDEXED_PARAMS.len(), 54);
    }

    #[test]
    fn every_parameter_is_one_key_of_the_map_and_named_by_it() {
        let keys: Vec<ElementKey> = ElementKey::all().collect();
        assert_eq!(keys.len(), 62);
        let params: Vec<&SuspensionParam> = all_params().collect();
        assert_eq!(params.len(), keys.len());
        for p in &params {
            assert_eq!(p.name, p.key.name(), "the name is the key's");
            assert_eq!(key_param(p.key).name, p.name);
            assert!(keys.contains(&p.key), "{}", p.name);
        }
        // Each key reads and writes its own slot, and the axle's values
        // carry it: what axle_values (and so the model key) derive from.
        for key in keys {
            let mut s = SuspensionParams::default();
            s.set_value(key, 4321.0);
            assert_eq!(s.value(key), 4321.0, "{}", key.name());
            let v = s.axle_values(key.axle);
            assert_eq!(v.value(key.symbol), 4321.0, "{}", key.name());
            let other = Axle::ALL[1 - key.axle.index()];
            assert_eq!(
                s.axle_values(other),
                SuspensionParams::default().axle_values(other)
            );
        }
    }

    #[test]
    fn every_table_name_is_the_config_key_of_its_field() {
        for (i, p) in SUSPENSION_PARAMS.iter().enumerate() {
            let v = 2000.0 + i as f64;
            let parsed: SuspensionParams =
                toml::from_str(&format!("{} = {v}", p.name)).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(parsed.get(p.name), Some(v), "config key {}", p.name);
        }
    }
}
