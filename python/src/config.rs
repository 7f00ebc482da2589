//! `Config`: the command line's `--config` from Python, and the checks of
//! the arguments every call shares.

use std::path::Path;

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

use isdlab::config::{Config, Overrides};
use isdlab::engine::open::BackendKind;
use isdlab::model::maneuver::ManeuverKind;

use crate::{bad, py_err, runtime};

/// A run's configuration: the TOML of the command line's `--config`.
#[pyclass(name = "Config", module = "isdlab._isdlab", frozen)]
#[derive(Clone)]
pub(crate) struct PyConfig {
    pub(crate) inner: Config,
}

/// A TOML value of a Python scalar.
fn toml_value(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        Ok(toml::Value::Boolean(v.extract()?))
    } else if v.is_instance_of::<PyInt>() {
        Ok(toml::Value::Integer(v.extract()?))
    } else if v.is_instance_of::<PyFloat>() {
        Ok(toml::Value::Float(v.extract()?))
    } else if v.is_instance_of::<PyString>() {
        Ok(toml::Value::String(v.extract()?))
    } else if v.is_none() {
        Err(bad(format!(
            "config override `{key}`: None is not a value; leave the key out to keep its default"
        )))
    } else {
        Err(bad(format!(
            "config override `{key}`: a {} is not a TOML value; allowed: bool, int, float, str",
            v.get_type().name()?
        )))
    }
}

#[pymethods]
impl PyConfig {
    /// Config(source=None, *, toml=None, overrides=None)
    ///
    /// `source`: a TOML file's path or a built-in name ("liu2023"); `toml`:
    /// the TOML text itself; neither: the built-in defaults. `overrides`:
    /// dotted keys on top, e.g. {"maneuver.speed": 20.0, "road.class": "D",
    /// "suspension.kf": 18000.0}. Checked as `--config` is: an unknown key
    /// or a value out of range raises IsdlabError naming it.
    #[new]
    #[pyo3(signature = (source=None, *, toml=None, overrides=None))]
    fn new(
        source: Option<&str>,
        toml: Option<&str>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PyConfig> {
        let base = match (source, toml) {
            (Some(_), Some(_)) => {
                return Err(bad(
                    "Config: give a source (a path or a built-in name) or toml, not both".into(),
                ))
            }
            (Some(s), None) => Config::load(Some(Path::new(s)), &Overrides::default()),
            (None, Some(t)) => Config::from_toml_str(t),
            (None, None) => Ok(Config::default()),
        }
        .map_err(py_err)?;
        let Some(overrides) = overrides.filter(|d| !d.is_empty()) else {
            base.validate().map_err(py_err)?;
            return Ok(PyConfig { inner: base });
        };
        let mut table = toml::Value::try_from(&base)
            .map_err(|e| runtime(format!("the configuration as TOML: {e}")))?;
        for (k, v) in overrides.iter() {
            let key: String = k
                .extract()
                .map_err(|_| bad("config overrides: every key is a str".into()))?;
            let value = toml_value(&key, &v)?;
            let parts: Vec<&str> = key.split('.').collect();
            let mut at = &mut table;
            for (i, part) in parts.iter().enumerate() {
                let toml::Value::Table(t) = at else {
                    return Err(bad(format!(
                        "config override `{key}`: `{}` is a value, not a section",
                        parts[..i].join(".")
                    )));
                };
                if i + 1 == parts.len() {
                    t.insert(part.to_string(), value.clone());
                    break;
                }
                at = t
                    .entry(part.to_string())
                    .or_insert_with(|| toml::Value::Table(Default::default()));
            }
        }
        let text = toml::to_string(&table)
            .map_err(|e| runtime(format!("the configuration as TOML: {e}")))?;
        let cfg = Config::from_toml_str(&text).map_err(py_err)?;
        cfg.validate().map_err(py_err)?;
        Ok(PyConfig { inner: cfg })
    }

    /// The configuration as TOML (what `Config(toml=...)` and the command
    /// line's `--config` read back).
    fn to_toml(&self) -> PyResult<String> {
        toml::to_string(&self.inner).map_err(|e| runtime(format!("the configuration as TOML: {e}")))
    }

    fn __repr__(&self) -> String {
        let road = match self.inner.road.class {
            Some(c) => format!("class {}", c.letter()),
            None => "flat".into(),
        };
        format!(
            "Config(maneuver={:?}, speed={} m/s, road={road}, dt={} s)",
            self.inner.maneuver.kind.name(),
            self.inner.maneuver.speed,
            self.inner.integrator.dt
        )
    }
}

/// The configuration of a call: `config` (or the defaults) with the
/// manoeuvre by name on top.
pub(crate) fn call_config(config: Option<&PyConfig>, maneuver: Option<&str>) -> PyResult<Config> {
    let mut cfg = config.map(|c| c.inner.clone()).unwrap_or_default();
    if let Some(m) = maneuver {
        cfg.maneuver.kind = ManeuverKind::from_name(m).map_err(py_err)?;
    }
    cfg.validate().map_err(py_err)?;
    Ok(cfg)
}

pub(crate) fn backend_kind(name: &str) -> PyResult<BackendKind> {
    BackendKind::parse(name).map_err(|_| {
        bad(format!(
            "backend {name:?} is not a backend; allowed: \"cpu\", \"gpu\""
        ))
    })
}

pub(crate) fn check_threads(threads: Option<usize>) -> PyResult<()> {
    match threads {
        Some(0) => Err(bad(
            "threads=0 is out of range: allowed 1 or more (None: every core)".into(),
        )),
        _ => Ok(()),
    }
}
