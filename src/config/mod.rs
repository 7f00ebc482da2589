//! Run configuration: vehicle, tire, suspension, manoeuvre, road and
//! integrator settings, all with the defaults of docs/model.md and all
//! overridable from a TOML file.
//!
//! Every value is validated before a simulation starts; a bad value gives a
//! [`ConfigError`] that names the field, the value and the allowed range.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::model::comfort::ComfortSpec;
pub(crate) mod problem;
pub(crate) use crate::model::suspension::{
    SuspensionParams, ELEMENT_VALUE_MAX, SUSPENSION_PARAM_NAMES,
};
pub(crate) use crate::validate::check_range;
pub use crate::validate::ConfigError;
use problem::ProblemSpec;

use crate::model::maneuver::{ManeuverKind, ManeuverSpec};
use crate::model::road::RoadSpec;
use crate::model::tire::TireParams;
use crate::model::vehicle::VehicleParams;

/// The table of a design file that holds the design itself; the rest of
/// the file is the configuration it was found under.
pub(crate) const DESIGN_TABLE: &str = "design";

/// A configuration built into isdlab, which `--config NAME` takes from any
/// directory and `isdlab config --show NAME` prints.
#[derive(Clone, Copy, Debug)]
pub struct BuiltinConfig {
    pub name: &'static str,
    /// One line: what it sets up.
    pub about: &'static str,
    /// The file, as the repository holds it (`configs/NAME.toml`).
    pub toml: &'static str,
}

/// Every built-in configuration.
pub(crate) const BUILTIN_CONFIGS: [BuiltinConfig; 1] = [BuiltinConfig {
    name: "liu2023",
    about: "the set-up of Liu et al. (2023), every line commented with its source",
    toml: include_str!("../../configs/liu2023.toml"),
}];

/// The built-in configuration of a name, if any.
pub(crate) fn builtin_config(name: &str) -> Option<&'static BuiltinConfig> {
    BUILTIN_CONFIGS.iter().find(|b| b.name == name)
}

/// The built-in names, comma separated (for messages).
pub(crate) fn builtin_names() -> String {
    BUILTIN_CONFIGS
        .iter()
        .map(|b| b.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Where a `--config` value points: a file, or a built-in configuration.
#[derive(Clone, Copy, Debug)]
pub enum ConfigSource<'a> {
    File(&'a Path),
    Builtin(&'static BuiltinConfig),
}

impl<'a> ConfigSource<'a> {
    /// A file where one exists at the path (a path always works), else a
    /// built-in of that name, else the path (which then fails to open).
    pub fn of(source: &'a Path) -> ConfigSource<'a> {
        if std::fs::symlink_metadata(source).is_ok() {
            return ConfigSource::File(source);
        }
        match source.to_str().and_then(builtin_config) {
            Some(b) => ConfigSource::Builtin(b),
            None => ConfigSource::File(source),
        }
    }

    /// As outputs name it: the path, or `NAME (built-in)`.
    pub fn describe(&self) -> String {
        match self {
            ConfigSource::File(p) => p.display().to_string(),
            ConfigSource::Builtin(b) => format!("{} (built-in)", b.name),
        }
    }
}

/// Integrator settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntegratorSpec {
    /// Fixed step, s.
    pub dt: f64,
}

impl Default for IntegratorSpec {
    fn default() -> Self {
        IntegratorSpec { dt: 1e-3 }
    }
}

/// Everything one simulation needs except the per-lane suspension values,
/// topology and road seed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Topology: a preset name (passive, L1–L8) or a network expression.
    pub topology: Option<String>,
    pub vehicle: VehicleParams,
    pub tire: TireParams,
    pub suspension: SuspensionParams,
    pub maneuver: ManeuverSpec,
    pub road: RoadSpec,
    pub integrator: IntegratorSpec,
    pub initial: InitialState,
    pub metrics: MetricsSpec,
    /// The seat of the ISO 2631-1 comfort metrics (left out of the TOML
    /// where it is the default, so designs and run identities of older
    /// files stay as they were).
    #[serde(skip_serializing_if = "ComfortSpec::is_default")]
    pub comfort: ComfortSpec,
    /// The objectives and constraints of `optimize`, `scan` and `search`
    /// (left out of the TOML where they are the seed study's).
    #[serde(skip_serializing_if = "ProblemSpec::is_default")]
    pub problem: ProblemSpec,
}

/// What the metrics are taken over.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsSpec {
    /// Start of the metrics' window, s (0 ≤ start_s < duration): RMS values
    /// and peaks are taken over the samples at t ≥ start_s, for instance to
    /// leave out a start transient. Default 0, the whole run.
    pub start_s: f64,
}

impl MetricsSpec {
    /// Index of the first sample in the window: the first step k with
    /// k·dt ≥ start_s (within 1e-9 of a step, so 0.5 s at dt = 1 ms is
    /// step 500 exactly).
    pub(crate) fn first_sample(&self, dt: f64) -> usize {
        let k = self.start_s / dt;
        let r = k.round();
        if (k - r).abs() <= 1e-9 * r.max(1.0) {
            r as usize
        } else {
            k.ceil() as usize
        }
    }
}

/// Initial displacements from static equilibrium (free-decay studies);
/// all zero by default.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct InitialState {
    /// Body heave, m (up).
    pub heave_m: f64,
    /// Body pitch, rad (nose down).
    pub pitch_rad: f64,
    /// Body roll, rad (left side up).
    pub roll_rad: f64,
    /// Wheel vertical displacements fl, fr, rl, rr, m (up).
    pub wheel_m: [f64; 4],
}

impl InitialState {
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        check_range("initial.heave_m", self.heave_m, -0.5, 0.5)?;
        check_range("initial.pitch_rad", self.pitch_rad, -0.3, 0.3)?;
        check_range("initial.roll_rad", self.roll_rad, -0.3, 0.3)?;
        for (i, w) in self.wheel_m.iter().enumerate() {
            check_range(&format!("initial.wheel_m[{i}]"), *w, -0.5, 0.5)?;
        }
        Ok(())
    }
}

/// Command-line overrides of a config: each given value replaces the
/// file's (or the default's). One type for every command, applied by
/// `Overrides::apply`; errors name the flag.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// `--maneuver`.
    pub maneuver: Option<ManeuverKind>,
    /// `--params`, already split into (name, value).
    pub params: Vec<(String, f64)>,
    /// `--road-class`: an ISO 8608 class, or `Some(None)` for a flat road.
    pub road_class: Option<Option<crate::model::road::RoadClass>>,
    /// `--road-seed`.
    pub road_seed: Option<u64>,
    /// `--dt`, s.
    pub dt: Option<f64>,
    /// `--duration`, s.
    pub duration: Option<f64>,
    /// `--speed`, m/s.
    pub speed: Option<f64>,
    /// `--road-frame`.
    pub road_frame: Option<crate::model::road::RoadFrame>,
    /// `--fade-in`, m.
    pub fade_in: Option<f64>,
    /// `--gd-n0`, m³.
    pub gd_n0: Option<f64>,
    /// `--metrics-start`, s.
    pub metrics_start: Option<f64>,
    /// `--geometric-load-transfer`.
    pub geometric_load_transfer: Option<bool>,
    /// `--objectives`: metric names, comma separated.
    pub objectives: Option<String>,
    /// `--constraints`: `METRIC OP BOUND`, comma separated, or `none`.
    pub constraints: Option<String>,
}

impl Overrides {
    /// Applies every given value to `cfg` (validated later, with the rest).
    pub(crate) fn apply(&self, cfg: &mut Config) -> Result<(), ConfigError> {
        if let Some(m) = self.maneuver {
            cfg.maneuver.kind = m;
        }
        for (name, value) in &self.params {
            cfg.suspension.set(name, *value)?;
        }
        if let Some(c) = self.road_class {
            cfg.road.class = c;
        }
        if let Some(seed) = self.road_seed {
            cfg.road.seed = seed;
        }
        if let Some(dt) = self.dt {
            cfg.integrator.dt = dt;
        }
        if let Some(d) = self.duration {
            cfg.maneuver.duration_s = Some(d);
        }
        if let Some(u) = self.speed {
            cfg.maneuver.speed = u;
        }
        if let Some(f) = self.road_frame {
            cfg.road.frame = f;
        }
        if let Some(v) = self.fade_in {
            cfg.road.fade_in_m = Some(v);
        }
        if let Some(v) = self.gd_n0 {
            cfg.road.gd_n0 = Some(v);
        }
        if let Some(v) = self.metrics_start {
            cfg.metrics.start_s = v;
        }
        if let Some(v) = self.geometric_load_transfer {
            cfg.vehicle.geometric_load_transfer = v;
        }
        cfg.problem = cfg
            .problem
            .with_flags(self.objectives.as_deref(), self.constraints.as_deref());
        Ok(())
    }
}

impl Config {
    /// The settings that differ from the defaults, as (dotted key, value)
    /// in key order (the topology and suspension values left out: a run
    /// names those itself).
    pub(crate) fn differences_from_default(&self) -> Vec<(String, String)> {
        fn flatten(
            prefix: &str,
            v: &serde_json::Value,
            out: &mut Vec<(String, serde_json::Value)>,
        ) {
            match v {
                serde_json::Value::Object(m) => {
                    for (k, x) in m {
                        let key = if prefix.is_empty() {
                            k.clone()
                        } else {
                            format!("{prefix}.{k}")
                        };
                        flatten(&key, x, out);
                    }
                }
                other => out.push((prefix.to_string(), other.clone())),
            }
        }
        let (mut mine, mut base) = (Vec::new(), Vec::new());
        flatten(
            "",
            &serde_json::to_value(self).unwrap_or_default(),
            &mut mine,
        );
        flatten(
            "",
            &serde_json::to_value(Config::default()).unwrap_or_default(),
            &mut base,
        );
        let base: std::collections::BTreeMap<String, serde_json::Value> =
            base.into_iter().collect();
        let mut out: Vec<(String, String)> = mine
            .into_iter()
            .filter(|(k, _)| k != "topology" && !k.starts_with("suspension."))
            .filter(|(k, v)| base.get(k) != Some(v))
            .map(|(k, v)| {
                let text = match &v {
                    serde_json::Value::String(s) => s.clone(),
                    other => other.to_string(),
                };
                (k, text)
            })
            .collect();
        out.sort();
        out
    }

    /// The config of a run: the TOML file or built-in configuration if one
    /// is given (`Config::from_source`; fields left out keep their
    /// defaults), else the defaults, with `overrides` applied. Not yet
    /// validated.
    pub fn load(path: Option<&Path>, overrides: &Overrides) -> Result<Config, ConfigError> {
        let mut cfg = match path {
            Some(p) => Config::from_source(p)?,
            None => Config::default(),
        };
        overrides.apply(&mut cfg)?;
        Ok(cfg)
    }

    /// What `--config` names: a file where one exists at that path, else
    /// the built-in configuration of that name ([`BUILTIN_CONFIGS`]), so
    /// `--config liu2023` works from any directory. A path that is neither
    /// is an error naming the built-in names (and the one it looks like).
    pub(crate) fn from_source(source: &Path) -> Result<Config, ConfigError> {
        match ConfigSource::of(source) {
            ConfigSource::Builtin(b) => Config::from_toml_str(b.toml).map_err(|e| match e {
                ConfigError::Parse { message, .. } => ConfigError::Parse {
                    path: format!("{} (built-in)", b.name),
                    message,
                },
                other => other,
            }),
            ConfigSource::File(p) => {
                if std::fs::symlink_metadata(p).is_err() {
                    let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
                    let hint = match builtin_config(stem) {
                        Some(b) => format!(
                            "; the built-in configuration `{0}` needs no file: --config {0}",
                            b.name
                        ),
                        None => format!("; built-in configurations: {}", builtin_names()),
                    };
                    return Err(ConfigError::Io {
                        path: p.display().to_string(),
                        message: format!("no such file{hint}"),
                    });
                }
                Config::from_toml_file(p)
            }
        }
    }

    /// Reads a TOML file; fields left out keep their defaults.
    pub(crate) fn from_toml_file(path: &Path) -> Result<Config, ConfigError> {
        let text = crate::files::read_text(path).map_err(|e| ConfigError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text).map_err(|e| match e {
            ConfigError::Parse { message, .. } => ConfigError::Parse {
                path: path.display().to_string(),
                message,
            },
            other => other,
        })
    }

    /// Parses a TOML configuration. Every level merges with the defaults:
    /// a file that sets only `[tire.fx] mu = 1.0` keeps every other value
    /// of `tire.fx` (whose defaults differ from `tire.fy`'s) and of every
    /// other section. Unknown keys are errors naming them.
    pub fn from_toml_str(text: &str) -> Result<Config, ConfigError> {
        let parse_err = |message: String| ConfigError::Parse {
            path: "<string>".into(),
            message,
        };
        let mut user: toml::Table =
            toml::from_str(text).map_err(|e| parse_err(toml_message(&e, text)))?;
        // A design file is a configuration too: its `[design]` table (the
        // design and where it came from) is read by `simulate --design`,
        // and as `--config` the file gives the run's conditions.
        if let Some(d) = user.remove(DESIGN_TABLE) {
            if !d.is_table() {
                return Err(parse_err(format!(
                    "`{DESIGN_TABLE}` must be a table (a design file's [design] section)"
                )));
            }
        }
        let mut merged = toml::Table::try_from(Config::default())
            .map_err(|e| parse_err(format!("the defaults: {e}")))?;
        merge_tables(&mut merged, user);
        merged
            .try_into::<Config>()
            .map_err(|e| parse_err(e.to_string()))
    }

    /// The geometric load transfer must stay a small correction: with
    /// friction μ at most, the tire forces it adds can change the planar
    /// accelerations by at most the share (Σ|P_i| + Σ|Q_i|) μ / m_t of
    /// themselves; below 0.9 the loop of load, force and acceleration has a
    /// unique, well-conditioned solution.
    fn check_load_transfer(&self) -> Result<(), ConfigError> {
        let v = &self.vehicle;
        let mu = self.tire.fx.mu.max(self.tire.fy.mu);
        let share = |p: [f64; 4]| p.iter().map(|x| x.abs()).sum::<f64>() * mu / v.total_mass;
        let total = share(v.load_transfer_x()) + share(v.load_transfer_y());
        if total.is_finite() && total <= 0.9 {
            return Ok(());
        }
        Err(ConfigError::Invalid {
            field: "vehicle.h1".into(),
            message: format!(
                "h1 = {} m gives a geometric load transfer of {total:.3} of the planar forces \
                 (with μ = {mu}, h2 = {} m, h3 = {} m, wheelbase {} m); allowed at most 0.9: \
                 lower h1 or set vehicle.geometric_load_transfer = false",
                v.h1,
                v.h2,
                v.h3,
                v.wheelbase()
            ),
        })
    }

    /// Number of steps of a run (its samples are the step boundaries 0..=N).
    pub(crate) fn step_count(&self) -> usize {
        (self.maneuver.duration() / self.integrator.dt)
            .round()
            .max(1.0) as usize
    }

    /// Validates every section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.vehicle.validate()?;
        self.tire.validate()?;
        self.suspension.validate()?;
        self.maneuver.validate()?;
        self.road.validate().map_err(|e| ConfigError::Invalid {
            field: "road".into(),
            message: e.to_string(),
        })?;
        self.initial.validate()?;
        self.comfort.validate()?;
        self.problem.validate()?;
        check_range("integrator.dt", self.integrator.dt, 1e-5, 0.01)?;
        self.check_load_transfer()?;
        let duration = self.maneuver.duration();
        if !(self.metrics.start_s.is_finite()
            && self.metrics.start_s >= 0.0
            && self.metrics.start_s < duration)
        {
            return Err(ConfigError::OutOfRange {
                field: "metrics.start_s".into(),
                value: self.metrics.start_s,
                allowed: format!("finite, 0 ≤ start_s < the duration {duration} s"),
            });
        }
        let steps = self.maneuver.duration() / self.integrator.dt;
        // A whole number of steps, at least one: the run simulates
        // step_count() · dt, which must be the duration it reports.
        let whole = steps.round().max(1.0);
        if (whole - steps).abs() > 1e-9 * steps.max(1.0) {
            let dt = self.integrator.dt;
            return Err(ConfigError::Invalid {
                field: "maneuver.duration".into(),
                message: if steps < 1.0 {
                    format!(
                        "{duration} s is shorter than one step of integrator.dt = {dt} s (--duration, --dt); give at least {dt} s"
                    )
                } else {
                    format!(
                        "{duration} s is not a whole number of steps of integrator.dt = {dt} s ({steps:.4} steps; --duration, --dt); give {} or {} s",
                        (steps.floor() * dt * 1e9).round() / 1e9,
                        (steps.ceil() * dt * 1e9).round() / 1e9,
                    )
                },
            });
        }
        if steps > 1e8 {
            return Err(ConfigError::Invalid {
                field: "maneuver.duration".into(),
                message: format!("{steps:.0} steps of dt; at most 1e8 allowed"),
            });
        }
        Ok(())
    }
}

/// Lays `over` onto `base`, table by table: a key of `over` replaces the
/// same key of `base`, except that two tables merge key by key.
fn merge_tables(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge_tables(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// A TOML parse error as one short message: its line and column, what is
/// wrong, and at most 80 characters of the line around the fault (the
/// parser's own rendering quotes the whole line, however long).
fn toml_message(e: &toml::de::Error, text: &str) -> String {
    let what = e.message().trim().replace('\n', "; ");
    let Some(span) = e.span() else {
        return what;
    };
    let mut start = span.start.min(text.len());
    while !text.is_char_boundary(start) {
        start -= 1;
    }
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let line_no = text[..start].matches('\n').count() + 1;
    let column = text[line_start..start].chars().count();
    let line = &text[line_start..line_end];
    format!(
        "TOML parse error at line {line_no}, column {}: {what}: {}",
        column + 1,
        crate::validate::around(line, column, 80)
    )
}

/// Parses `NAME=VALUE,…` (a flag's text, as `--params kf=20000,cf=1500`)
/// into (name, value) pairs, each name once; values must be finite and
/// ≥ 0. The error names `flag`.
pub fn parse_assignments(text: &str, flag: &str) -> Result<Vec<(String, f64)>, ConfigError> {
    let invalid = |message: String| ConfigError::Invalid {
        field: flag.to_string(),
        message,
    };
    let mut out: Vec<(String, f64)> = Vec::new();
    if text.trim().is_empty() {
        return Err(invalid(format!(
            "no NAME=VALUE given (e.g. {flag} kf=90000,bf=500)"
        )));
    }
    for (k, part) in text.split(',').map(str::trim).enumerate() {
        if part.is_empty() {
            return Err(invalid(format!(
                "assignment {} is empty (a comma too many in '{}')",
                k + 1,
                crate::validate::excerpt(text, 80)
            )));
        }
        let (name, value) = part.split_once('=').ok_or_else(|| {
            invalid(format!(
                "'{}' is not NAME=VALUE",
                crate::validate::excerpt(part, 80)
            ))
        })?;
        let name = name.trim();
        if name.is_empty() {
            return Err(invalid(format!(
                "'{}' has no NAME before '=' (e.g. {flag} kf=90000,bf=500)",
                crate::validate::excerpt(part, 80)
            )));
        }
        if let Some((_, first)) = out.iter().find(|(n, _)| n == name) {
            return Err(invalid(format!(
                "{name} is given twice ({first} and {}); give each name once",
                value.trim()
            )));
        }
        let value: f64 = value
            .trim()
            .parse()
            .map_err(|_| invalid(format!("{name} = '{}' is not a number", value.trim())))?;
        if !value.is_finite() || value < 0.0 {
            return Err(invalid(format!(
                "{name} = {value} is out of range: allowed finite, ≥ 0"
            )));
        }
        out.push((name.to_string(), value));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_differences_from_the_defaults_name_each_changed_key() {
        assert!(Config::default().differences_from_default().is_empty());
        let mut cfg = Config::default();
        cfg.vehicle.geometric_load_transfer = false;
        cfg.integrator.dt = 0.0005;
        cfg.topology = Some("L4".into());
        let d = cfg.differences_from_default();
        assert_eq!(
            d,
            vec![
                ("integrator.dt".to_string(), "0.0005".to_string()),
                (
                    "vehicle.geometric_load_transfer".to_string(),
                    "false".to_string()
                ),
            ]
        );
    }
    use crate::model::road::{RoadClass, RoadFrame};

    #[test]
    fn step_count_rounds_duration_over_dt() {
        let mut cfg = Config::default();
        cfg.maneuver.duration_s = Some(4.0);
        cfg.integrator.dt = 1e-3;
        assert_eq!(cfg.step_count(), 4000, "4 s at 1 ms");
        // The default step-steer-brake runs 4 s by default too.
        assert_eq!(Config::default().step_count(), 4000, "default: 4 s at 1 ms");
        // 0.3 / 0.1 is 2.9999999999999996 in f64: rounded, not truncated.
        cfg.maneuver.duration_s = Some(0.3);
        cfg.integrator.dt = 0.1;
        assert_eq!(cfg.step_count(), 3, "0.3 s at 0.1 s");
        // To the nearest step.
        cfg.integrator.dt = 1e-3;
        cfg.maneuver.duration_s = Some(1.0004);
        assert_eq!(cfg.step_count(), 1000, "1.0004 s at 1 ms rounds down");
        cfg.maneuver.duration_s = Some(1.0006);
        assert_eq!(cfg.step_count(), 1001, "1.0006 s at 1 ms rounds up");
        // At least one step.
        cfg.maneuver.duration_s = Some(1e-4);
        assert_eq!(
            cfg.step_count(),
            1,
            "a duration below dt still takes one step"
        );
        // Brake-to-stop's default duration is 8 s.
        let mut cfg = Config::default();
        cfg.maneuver.kind = ManeuverKind::BrakeToStop;
        cfg.integrator.dt = 2e-3;
        assert_eq!(cfg.step_count(), 4000, "8 s at 2 ms");
    }

    #[test]
    fn a_partial_toml_keeps_every_other_default() {
        let cfg = Config::from_toml_str("[maneuver]\nspeed = 15.0\n").unwrap();
        let mut want = Config::default();
        want.maneuver.speed = 15.0;
        assert_eq!(cfg, want, "only maneuver.speed differs from the defaults");

        let cfg = Config::from_toml_str(
            "topology = \"L4\"\n[integrator]\ndt = 5e-4\n[road]\nclass = \"B\"\n",
        )
        .unwrap();
        let mut want = Config {
            topology: Some("L4".into()),
            ..Config::default()
        };
        want.integrator.dt = 5e-4;
        want.road.class = Some(RoadClass::from_letter("B").unwrap());
        assert_eq!(cfg, want, "topology, integrator.dt and road.class only");

        // An empty file is the defaults; an unknown key is rejected.
        assert_eq!(Config::from_toml_str("").unwrap(), Config::default());
        match Config::from_toml_str("[maneuver]\nsped = 15.0\n") {
            Err(ConfigError::Parse { message, .. }) => {
                assert!(message.contains("sped"), "message names the key: {message}")
            }
            other => panic!("unknown key: want a parse error, got {other:?}"),
        }
    }

    #[test]
    fn overrides_set_exactly_the_fields_given() {
        let overrides = Overrides {
            maneuver: Some(ManeuverKind::BrakeToStop),
            params: vec![("cf".into(), 2100.0), ("kr".into(), 12_000.0)],
            road_class: Some(None),
            road_seed: Some(7),
            dt: Some(5e-4),
            duration: Some(2.5),
            speed: Some(12.0),
            road_frame: Some(crate::model::road::RoadFrame::Time),
            fade_in: Some(3.0),
            gd_n0: Some(2e-6),
            metrics_start: Some(0.5),
            geometric_load_transfer: Some(false),
            objectives: Some("aw_z,av".into()),
            constraints: Some("none".into()),
        };
        let cfg = Config::load(None, &overrides).unwrap();
        let mut want = Config::default();
        want.maneuver.kind = ManeuverKind::BrakeToStop;
        want.suspension.set("cf", 2100.0).unwrap();
        want.suspension.set("kr", 12_000.0).unwrap();
        want.road.class = None;
        want.road.seed = 7;
        want.integrator.dt = 5e-4;
        want.problem.objectives = vec!["aw_z".into(), "av".into()];
        want.problem.constraints.clear();
        want.maneuver.duration_s = Some(2.5);
        want.maneuver.speed = 12.0;
        want.road.frame = RoadFrame::Time;
        want.road.fade_in_m = Some(3.0);
        want.road.gd_n0 = Some(2e-6);
        want.metrics.start_s = 0.5;
        want.vehicle.geometric_load_transfer = false;
        assert_eq!(cfg, want, "every override, nothing else");

        // No overrides: the defaults; one override: that field only.
        assert_eq!(
            Config::load(None, &Overrides::default()).unwrap(),
            Config::default()
        );
        let one = Overrides {
            speed: Some(25.0),
            ..Overrides::default()
        };
        let mut want = Config::default();
        want.maneuver.speed = 25.0;
        assert_eq!(Config::load(None, &one).unwrap(), want, "--speed only");
    }

    #[test]
    fn out_of_range_values_name_their_field() {
        assert_eq!(Config::default().validate(), Ok(()), "defaults are valid");
        // Parsed fine, rejected by validation, naming the field and value.
        let cfg = Config::from_toml_str("[maneuver]\nspeed = 150.0\n").unwrap();
        match cfg.validate() {
            Err(ConfigError::OutOfRange { field, value, .. }) => {
                assert_eq!(field, "maneuver.speed");
                assert_eq!(value, 150.0);
            }
            other => panic!("speed 150: want OutOfRange, got {other:?}"),
        }
        let mut cfg = Config::default();
        cfg.integrator.dt = 0.1;
        let err = cfg.validate().unwrap_err();
        assert!(
            matches!(&err, ConfigError::OutOfRange { field, .. } if field == "integrator.dt"),
            "dt 0.1: {err:?}"
        );
        assert!(err.to_string().starts_with("integrator.dt = 0.1"), "{err}");
        let mut cfg = Config::default();
        cfg.metrics.start_s = 4.0;
        let err = cfg.validate().unwrap_err();
        assert!(
            matches!(&err, ConfigError::OutOfRange { field, .. } if field == "metrics.start_s"),
            "metrics start at the 4 s duration: {err:?}"
        );
        let mut cfg = Config::default();
        cfg.vehicle.h1 = 4.0;
        let err = cfg.validate().unwrap_err();
        assert!(
            matches!(&err, ConfigError::Invalid { field, .. } if field == "vehicle.h1"),
            "h1 = 4 m: too much geometric transfer, {err:?}"
        );
        // An override out of range is caught the same way.
        let cfg = Config::load(
            None,
            &Overrides {
                dt: Some(-1e-3),
                ..Overrides::default()
            },
        )
        .unwrap();
        let err = cfg.validate().unwrap_err();
        assert!(
            matches!(&err, ConfigError::OutOfRange { field, value, .. }
                if field == "integrator.dt" && *value == -1e-3),
            "--dt -1e-3: {err:?}"
        );
    }

    #[test]
    fn a_partial_nested_section_merges_with_its_own_defaults() {
        let cfg = Config::from_toml_str("[tire.fx]\nmu = 1.0\n").expect("partial [tire.fx]");
        let d = Config::default();
        assert_eq!(cfg.tire.fx.mu, 1.0);
        assert_eq!(
            (cfg.tire.fx.b, cfg.tire.fx.c, cfg.tire.fx.e),
            (d.tire.fx.b, d.tire.fx.c, d.tire.fx.e)
        );
        assert_eq!(cfg.tire.fy, d.tire.fy);
        assert_eq!(cfg.vehicle, d.vehicle);
        let err = Config::from_toml_str("[tire.fx]\nmuu = 1.0\n")
            .unwrap_err()
            .to_string();
        assert!(err.contains("muu"), "{err}");
    }
}
