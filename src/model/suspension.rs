//! The suspension parameters: one table ([`SUSPENSION_PARAMS`]) of names,
//! units, meanings, defaults and optimisation-box ranges, from which the
//! CLI's `--params`, the config's `[suspension]`, the optimisation box, the
//! random sampling and the JSON outputs all read; and the per-run values of
//! both axles ([`SuspensionParams`]).

use serde::{Deserialize, Serialize};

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
    get: fn(&SuspensionParams) -> f64,
    set: fn(&mut SuspensionParams, f64),
}

/// Every suspension parameter, in the order of the optimisation vector
/// [k_f, k_r, c_f, c_r, b_f, b_r] and then the fixed springs K_f, K_r.
pub const SUSPENSION_PARAMS: [SuspensionParam; 8] = [
    SuspensionParam {
        name: "kf",
        unit: "N/m",
        meaning: "auxiliary spring k, front",
        default: None,
        box_range: Some((0.0, 30_000.0)),
        get: |p| p.spring_front(),
        set: |p, v| p.spring_front = Some(v),
    },
    SuspensionParam {
        name: "kr",
        unit: "N/m",
        meaning: "auxiliary spring k, rear",
        default: None,
        box_range: Some((0.0, 30_000.0)),
        get: |p| p.spring_rear(),
        set: |p, v| p.spring_rear = Some(v),
    },
    SuspensionParam {
        name: "cf",
        unit: "N·s/m",
        meaning: "damper c, front",
        default: Some(1800.0),
        box_range: Some((0.0, 5000.0)),
        get: |p| p.damper_front,
        set: |p, v| p.damper_front = v,
    },
    SuspensionParam {
        name: "cr",
        unit: "N·s/m",
        meaning: "damper c, rear",
        default: Some(1500.0),
        box_range: Some((0.0, 5000.0)),
        get: |p| p.damper_rear,
        set: |p, v| p.damper_rear = v,
    },
    SuspensionParam {
        name: "bf",
        unit: "kg",
        meaning: "inerter b, front",
        default: Some(DEFAULT_INERTANCE),
        box_range: Some((0.0, 5000.0)),
        get: |p| p.inerter_front,
        set: |p, v| p.inerter_front = v,
    },
    SuspensionParam {
        name: "br",
        unit: "kg",
        meaning: "inerter b, rear",
        default: Some(DEFAULT_INERTANCE),
        box_range: Some((0.0, 5000.0)),
        get: |p| p.inerter_rear,
        set: |p, v| p.inerter_rear = v,
    },
    SuspensionParam {
        name: "Kf",
        unit: "N/m",
        meaning: "supporting spring K, front",
        default: Some(25_000.0),
        box_range: None,
        get: |p| p.support_spring_front,
        set: |p, v| p.support_spring_front = v,
    },
    SuspensionParam {
        name: "Kr",
        unit: "N/m",
        meaning: "supporting spring K, rear",
        default: Some(22_000.0),
        box_range: None,
        get: |p| p.support_spring_rear,
        set: |p, v| p.support_spring_rear = v,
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
    pub fn value(&self, p: &SuspensionParams) -> f64 {
        (self.get)(p)
    }

    /// Sets this parameter in `p` (unchecked: [`SuspensionParams::validate`]
    /// checks the whole set).
    pub fn assign(&self, p: &mut SuspensionParams, v: f64) {
        (self.set)(p, v)
    }
}

/// The table entry of a parameter name.
pub fn suspension_param(name: &str) -> Option<&'static SuspensionParam> {
    SUSPENSION_PARAMS.iter().find(|p| p.name == name)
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
/// Defaults: [`SUSPENSION_PARAMS`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SuspensionParams {
    /// Supporting spring K, front / rear (N/m).
    #[serde(rename = "Kf")]
    pub support_spring_front: f64,
    #[serde(rename = "Kr")]
    pub support_spring_rear: f64,
    /// Auxiliary spring k, front / rear (N/m). Default: K of that axle.
    #[serde(rename = "kf")]
    pub spring_front: Option<f64>,
    #[serde(rename = "kr")]
    pub spring_rear: Option<f64>,
    /// Damper c, front / rear (N·s/m).
    #[serde(rename = "cf")]
    pub damper_front: f64,
    #[serde(rename = "cr")]
    pub damper_rear: f64,
    /// Inerter b, front / rear (kg).
    #[serde(rename = "bf")]
    pub inerter_front: f64,
    #[serde(rename = "br")]
    pub inerter_rear: f64,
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
        }
    }
}

impl SuspensionParams {
    pub fn spring_front(&self) -> f64 {
        self.spring_front.unwrap_or(self.support_spring_front)
    }
    pub fn spring_rear(&self) -> f64 {
        self.spring_rear.unwrap_or(self.support_spring_rear)
    }

    /// Sets one value by its `--params` name.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), ConfigError> {
        check_range(name, value, 0.0, ELEMENT_VALUE_MAX)?;
        let param = suspension_param(name).ok_or_else(|| ConfigError::Invalid {
            field: name.to_string(),
            message: format!(
                "unknown suspension parameter; allowed: {}",
                SUSPENSION_PARAM_NAMES.join(", ")
            ),
        })?;
        (param.set)(self, value);
        Ok(())
    }

    /// Value by `--params` name.
    pub fn get(&self, name: &str) -> Option<f64> {
        suspension_param(name).map(|p| (p.get)(self))
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        for p in &SUSPENSION_PARAMS {
            check_range(
                &format!("suspension.{}", p.name),
                (p.get)(self),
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
    fn every_table_name_is_the_config_key_of_its_field() {
        for (i, p) in SUSPENSION_PARAMS.iter().enumerate() {
            let v = 2000.0 + i as f64;
            let parsed: SuspensionParams =
                toml::from_str(&format!("{} = {v}", p.name)).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(parsed.get(p.name), Some(v), "config key {}", p.name);
        }
    }
}
