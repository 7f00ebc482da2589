//! The suspension parameters: one table (`SUSPENSION_PARAMS`) of names,
//! units, meanings, defaults and optimisation-box ranges, from which the
//! CLI's `--params`, the config's `[suspension]`, the optimisation box, the
//! random sampling and the JSON outputs all read; and the per-run values of
//! both axles ([`SuspensionParams`]).

use std::sync::LazyLock;

use serde::{Deserialize, Serialize};

use crate::model::network::{indexed_row, Element, Symbol, MAX_INDEX};
use crate::validate::{check_range, ConfigError};

/// Inertance used where none is given (kg). The paper gives no default
/// inertance; 500 kg is inside the optimisation box and of the size used
/// in vehicle inerter studies. A documented assumption.
pub const DEFAULT_INERTANCE: f64 = 500.0;

/// Upper limit accepted for any element value (N/m, N·s/m or kg): far
/// beyond any real strut, low enough to keep the arithmetic well scaled.
pub const ELEMENT_VALUE_MAX: f64 = 1e7;

/// One suspension parameter.
#[derive(Clone, Copy, Debug)]
pub struct SuspensionParam {
    /// Name in `--params`, the config's `[suspension]` and every output.
    pub name: &'static str,
    pub unit: &'static str,
    pub meaning: &'static str,
    /// Default value; `None` for the auxiliary springs, whose default is
    /// the supporting spring K of the same axle.
    pub default: Option<f64>,
    /// Range in the paper's optimisation box (docs/model.md §7); `None`
    /// for the supporting springs, which stay fixed.
    pub box_range: Option<(f64, f64)>,
    access: Access,
}

/// Where a parameter's value lives.
#[derive(Clone, Copy, Debug)]
enum Access {
    /// A field of [`SuspensionParams`].
    Field {
        get: fn(&SuspensionParams) -> f64,
        set: fn(&mut SuspensionParams, f64),
    },
    /// An indexed element's own value (`k1f`): axle 0 front, 1 rear; row
    /// k 0, c 1, b 2; index 1–9. Unset, it is the plain element's value on
    /// that axle (`k1f` is `kf`).
    Indexed {
        axle: usize,
        row: usize,
        index: usize,
    },
}

const fn field(get: fn(&SuspensionParams) -> f64, set: fn(&mut SuspensionParams, f64)) -> Access {
    Access::Field { get, set }
}

/// Every suspension parameter, in the order of the optimisation vector
/// [k_f, k_r, c_f, c_r, b_f, b_r] and then the fixed springs K_f, K_r.
pub(crate) const SUSPENSION_PARAMS: [SuspensionParam; 8] = [
    SuspensionParam {
        name: "kf",
        unit: "N/m",
        meaning: "auxiliary spring k, front",
        default: None,
        box_range: Some((0.0, 30_000.0)),
        access: field(|p| p.spring_front(), |p, v| p.spring_front = Some(v)),
    },
    SuspensionParam {
        name: "kr",
        unit: "N/m",
        meaning: "auxiliary spring k, rear",
        default: None,
        box_range: Some((0.0, 30_000.0)),
        access: field(|p| p.spring_rear(), |p, v| p.spring_rear = Some(v)),
    },
    SuspensionParam {
        name: "cf",
        unit: "N·s/m",
        meaning: "damper c, front",
        default: Some(1800.0),
        box_range: Some((0.0, 5000.0)),
        access: field(|p| p.damper_front, |p, v| p.damper_front = v),
    },
    SuspensionParam {
        name: "cr",
        unit: "N·s/m",
        meaning: "damper c, rear",
        default: Some(1500.0),
        box_range: Some((0.0, 5000.0)),
        access: field(|p| p.damper_rear, |p, v| p.damper_rear = v),
    },
    SuspensionParam {
        name: "bf",
        unit: "kg",
        meaning: "inerter b, front",
        default: Some(DEFAULT_INERTANCE),
        box_range: Some((0.0, 5000.0)),
        access: field(|p| p.inerter_front, |p, v| p.inerter_front = v),
    },
    SuspensionParam {
        name: "br",
        unit: "kg",
        meaning: "inerter b, rear",
        default: Some(DEFAULT_INERTANCE),
        box_range: Some((0.0, 5000.0)),
        access: field(|p| p.inerter_rear, |p, v| p.inerter_rear = v),
    },
    SuspensionParam {
        name: "Kf",
        unit: "N/m",
        meaning: "supporting spring K, front",
        default: Some(25_000.0),
        box_range: None,
        access: field(
            |p| p.support_spring_front,
            |p, v| p.support_spring_front = v,
        ),
    },
    SuspensionParam {
        name: "Kr",
        unit: "N/m",
        meaning: "supporting spring K, rear",
        default: Some(22_000.0),
        box_range: None,
        access: field(|p| p.support_spring_rear, |p, v| p.support_spring_rear = v),
    },
];

/// Names accepted by `--params` on `simulate`, in table order.
pub const SUSPENSION_PARAM_NAMES: [&str; 8] = {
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
        match self.access {
            Access::Field { get, .. } => get(p),
            Access::Indexed { axle, row, index } => p.indexed[axle][row][index - 1]
                .unwrap_or_else(|| SUSPENSION_PARAMS[2 * row + axle].value(p)),
        }
    }

    /// Sets this parameter in `p` (unchecked: [`SuspensionParams::validate`]
    /// checks the whole set).
    pub(crate) fn assign(&self, p: &mut SuspensionParams, v: f64) {
        match self.access {
            Access::Field { set, .. } => set(p, v),
            Access::Indexed { axle, row, index } => p.indexed[axle][row][index - 1] = Some(v),
        }
    }

    /// Whether this is an indexed element's parameter (`k1f`).
    pub(crate) fn is_indexed(&self) -> bool {
        matches!(self.access, Access::Indexed { .. })
    }

    /// Whether the value is set in `p` (not following a default).
    fn is_set(&self, p: &SuspensionParams) -> bool {
        match self.access {
            Access::Field { .. } => true,
            Access::Indexed { axle, row, index } => p.indexed[axle][row][index - 1].is_some(),
        }
    }
}

/// The per-axle parameters of the indexed elements, `k1f, k1r, …, b9r`
/// (kind k, c, b; index 1–9; front, rear). Each takes its kind's unit,
/// box and (until set) value: `k2f` is `kf` until given.
pub(crate) static INDEXED_PARAMS: LazyLock<Vec<SuspensionParam>> = LazyLock::new(|| {
    let mut out = Vec::with_capacity(54);
    for (row, kind) in ["k", "c", "b"].iter().enumerate() {
        for index in 1..=MAX_INDEX as usize {
            for (axle, side) in [("f", "front"), ("r", "rear")]
                .iter()
                .enumerate()
                .map(|(a, s)| (a, *s))
            {
                let base = &SUSPENSION_PARAMS[2 * row + axle];
                let what = ["spring", "damper", "inerter"][row];
                out.push(SuspensionParam {
                    name: Box::leak(format!("{kind}{index}{}", side.0).into_boxed_str()),
                    unit: base.unit,
                    meaning: Box::leak(
                        format!("{what} {kind}{index}, {}", side.1).into_boxed_str(),
                    ),
                    default: None,
                    box_range: base.box_range,
                    access: Access::Indexed { axle, row, index },
                });
            }
        }
    }
    out
});

/// The table entry of a parameter name: one of [`SUSPENSION_PARAMS`] or of
/// [`INDEXED_PARAMS`].
pub(crate) fn suspension_param(name: &str) -> Option<&'static SuspensionParam> {
    SUSPENSION_PARAMS
        .iter()
        .find(|p| p.name == name)
        .or_else(|| INDEXED_PARAMS.iter().find(|p| p.name == name))
}

/// The parameter of a network symbol on one axle (`k1`, front: `k1f`).
pub(crate) fn symbol_param(symbol: Symbol, front: bool) -> &'static SuspensionParam {
    let axle = usize::from(!front);
    match indexed_row(symbol.element) {
        None => &SUSPENSION_PARAMS[6 + axle],
        Some(row) if symbol.index == 0 => &SUSPENSION_PARAMS[2 * row + axle],
        Some(row) => {
            &INDEXED_PARAMS[(row * MAX_INDEX as usize + symbol.index as usize - 1) * 2 + axle]
        }
    }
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

/// A table default, for the parameters that have a fixed one.
const fn default_of(i: usize) -> f64 {
    match SUSPENSION_PARAMS[i].default {
        Some(v) => v,
        None => 0.0,
    }
}

/// Suspension element values of both axles (one corner's network is
/// mirrored left/right). An element that a topology lacks is ignored.
/// Defaults: `SUSPENSION_PARAMS`; the indexed elements follow their
/// kind (`INDEXED_PARAMS`). In a config file and in JSON the keys are the
/// parameter names (`Kf`, `kf`, …, `k1f`, …); an unknown key is an error.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SuspensionParams {
    /// Supporting spring K, front / rear (N/m).
    pub support_spring_front: f64,
    pub support_spring_rear: f64,
    /// Auxiliary spring k, front / rear (N/m). Default: K of that axle.
    pub spring_front: Option<f64>,
    pub spring_rear: Option<f64>,
    /// Damper c, front / rear (N·s/m).
    pub damper_front: f64,
    pub damper_rear: f64,
    /// Inerter b, front / rear (kg).
    pub inerter_front: f64,
    pub inerter_rear: f64,
    /// Own values of the indexed elements, [axle front 0, rear 1][kind k 0,
    /// c 1, b 2][index − 1]; `None` follows the plain element of the axle.
    pub indexed: [[[Option<f64>; MAX_INDEX as usize]; 3]; 2],
}

impl Serialize for SuspensionParams {
    /// The table's keys in table order (`kf`, `kr` as null while they follow
    /// K), then the indexed values that are set.
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut m = s.serialize_map(None)?;
        m.serialize_entry("Kf", &self.support_spring_front)?;
        m.serialize_entry("Kr", &self.support_spring_rear)?;
        m.serialize_entry("kf", &self.spring_front)?;
        m.serialize_entry("kr", &self.spring_rear)?;
        m.serialize_entry("cf", &self.damper_front)?;
        m.serialize_entry("cr", &self.damper_rear)?;
        m.serialize_entry("bf", &self.inerter_front)?;
        m.serialize_entry("br", &self.inerter_rear)?;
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
            match (value, key.as_str()) {
                (Some(v), _) => param.assign(&mut p, v),
                (None, "kf") => p.spring_front = None,
                (None, "kr") => p.spring_rear = None,
                (None, _) => {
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
        SuspensionParams {
            support_spring_front: default_of(6),
            support_spring_rear: default_of(7),
            spring_front: None,
            spring_rear: None,
            damper_front: default_of(2),
            damper_rear: default_of(3),
            inerter_front: default_of(4),
            inerter_rear: default_of(5),
            indexed: [[[None; MAX_INDEX as usize]; 3]; 2],
        }
    }
}

impl SuspensionParams {
    pub(crate) fn spring_front(&self) -> f64 {
        self.spring_front.unwrap_or(self.support_spring_front)
    }
    pub(crate) fn spring_rear(&self) -> f64 {
        self.spring_rear.unwrap_or(self.support_spring_rear)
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
    pub(crate) fn get(&self, name: &str) -> Option<f64> {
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
    fn every_table_name_is_the_config_key_of_its_field() {
        for (i, p) in SUSPENSION_PARAMS.iter().enumerate() {
            let v = 2000.0 + i as f64;
            let parsed: SuspensionParams =
                toml::from_str(&format!("{} = {v}", p.name)).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(parsed.get(p.name), Some(v), "config key {}", p.name);
        }
    }
}
