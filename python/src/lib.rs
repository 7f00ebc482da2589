//! `isdlab._isdlab`: the native half of the Python package. Every function
//! calls the isdlab library's public API (never the binary); the Python
//! half (`python/isdlab/__init__.py`) shapes arrays and dicts around it.
//!
//! Batches run with the interpreter released (`Python::detach`), so other
//! Python threads go on; errors become `IsdlabError` (a `ValueError`: bad
//! input, the message naming the parameter, key or value) or
//! `IsdlabRuntimeError` (a `RuntimeError`: no GPU adapter, a failed
//! backend). Nothing panics across the boundary: a panic inside a batch
//! becomes a `RuntimeError` naming it.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::RecvTimeoutError;
use std::sync::Arc;
use std::time::Duration;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

use isdlab::app::optimize::suspension_problem;
use isdlab::app::simulate::{prepare, SimulateRequest, Source};
use isdlab::app::{AppError, ErrorKind};
use isdlab::config::{Config, Overrides};
use isdlab::engine::metrics::METRIC_NAMES;
use isdlab::engine::open::{open_backend, BackendKind};
use isdlab::engine::{BatchEvaluator, Lane};
use isdlab::model::maneuver::ManeuverKind;
use isdlab::model::network::resolve;
use isdlab::opt::Problem;
use isdlab::studies::montecarlo::MonteCarloFlags;

pyo3::create_exception!(
    _isdlab,
    IsdlabError,
    PyValueError,
    "Bad input: the message names the parameter, key or value at fault and what is allowed."
);
pyo3::create_exception!(
    _isdlab,
    IsdlabRuntimeError,
    PyRuntimeError,
    "A failure that is not the input's: no GPU adapter, a backend that failed."
);

/// The Python exception of a library error, by its kind.
fn py_err(e: impl Into<AppError>) -> PyErr {
    let e: AppError = e.into();
    match e.kind() {
        ErrorKind::BadInput => IsdlabError::new_err(e.to_string()),
        ErrorKind::Interrupted => pyo3::exceptions::PyKeyboardInterrupt::new_err(e.to_string()),
        ErrorKind::Failed => IsdlabRuntimeError::new_err(e.to_string()),
    }
}

fn bad(message: String) -> PyErr {
    IsdlabError::new_err(message)
}

/// The outcome of a batch's thread: its result, or the panic it raised.
type Outcome<T> = std::thread::Result<Result<T, AppError>>;

/// Runs `f` on a thread of its own while this one waits with the
/// interpreter released, so other Python threads go on. Every 100 ms the
/// wait looks for signals: on Ctrl-C (KeyboardInterrupt) it sets the stop
/// flag `f` was given, which the backend checks before every lane (cpu)
/// or after every submission (gpu), waits for the batch to stop and
/// raises KeyboardInterrupt. A panic inside becomes a `RuntimeError`
/// instead of crossing the boundary.
fn interruptible<T: Send + 'static>(
    py: Python<'_>,
    f: impl FnOnce(Arc<AtomicBool>) -> Result<T, AppError> + Send + 'static,
) -> PyResult<T> {
    let stop = Arc::new(AtomicBool::new(false));
    let (tx, rx) = std::sync::mpsc::channel::<Outcome<T>>();
    let flag = stop.clone();
    std::thread::Builder::new()
        .name("isdlab-batch".into())
        .spawn(move || {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(flag)));
            let _ = tx.send(r);
        })
        .map_err(|e| IsdlabRuntimeError::new_err(format!("starting the batch's thread: {e}")))?;
    let finish = |r: Outcome<T>| -> PyResult<T> {
        r.map_err(|p| {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into());
            IsdlabRuntimeError::new_err(format!("internal error in isdlab: {what}"))
        })?
        .map_err(py_err)
    };
    // The receiver travels into each wait and back (it is Send, not Sync).
    let mut rx = rx;
    loop {
        let (got, back) = py.detach(move || (rx.recv_timeout(Duration::from_millis(100)), rx));
        rx = back;
        match got {
            Ok(r) => return finish(r),
            Err(RecvTimeoutError::Timeout) => {
                if let Err(interrupt) = py.check_signals() {
                    stop.store(true, Ordering::Relaxed);
                    // The batch stops at its next lane or submission.
                    let _ = py.detach(move || rx.recv());
                    return Err(interrupt);
                }
            }
            Err(RecvTimeoutError::Disconnected) => {
                return Err(IsdlabRuntimeError::new_err(
                    "the batch's thread ended without a result",
                ))
            }
        }
    }
}

/// A run's configuration: the TOML of the command line's `--config`.
#[pyclass(name = "Config", module = "isdlab._isdlab", frozen)]
#[derive(Clone)]
struct PyConfig {
    inner: Config,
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
            .map_err(|e| IsdlabRuntimeError::new_err(format!("the configuration as TOML: {e}")))?;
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
            .map_err(|e| IsdlabRuntimeError::new_err(format!("the configuration as TOML: {e}")))?;
        let cfg = Config::from_toml_str(&text).map_err(py_err)?;
        cfg.validate().map_err(py_err)?;
        Ok(PyConfig { inner: cfg })
    }

    /// The configuration as TOML (what `Config(toml=...)` and the command
    /// line's `--config` read back).
    fn to_toml(&self) -> PyResult<String> {
        toml::to_string(&self.inner)
            .map_err(|e| IsdlabRuntimeError::new_err(format!("the configuration as TOML: {e}")))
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
fn call_config(config: Option<&PyConfig>, maneuver: Option<&str>) -> PyResult<Config> {
    let mut cfg = config.map(|c| c.inner.clone()).unwrap_or_default();
    if let Some(m) = maneuver {
        cfg.maneuver.kind = ManeuverKind::from_name(m).map_err(py_err)?;
    }
    cfg.validate().map_err(py_err)?;
    Ok(cfg)
}

fn backend_kind(name: &str) -> PyResult<BackendKind> {
    BackendKind::parse(name).map_err(|_| {
        bad(format!(
            "backend {name:?} is not a backend; allowed: \"cpu\", \"gpu\""
        ))
    })
}

fn check_threads(threads: Option<usize>) -> PyResult<()> {
    match threads {
        Some(0) => Err(bad(
            "threads=0 is out of range: allowed 1 or more (None: every core)".into(),
        )),
        _ => Ok(()),
    }
}

/// Evaluates a batch: row i of `values` (one column per name of `names`)
/// on every road seed, point-major (row i, seed r at i·R + r). Returns the
/// metric names, the metrics (N·R × M) and the divergence flags (N·R).
#[pyfunction]
#[pyo3(signature = (topology, names, values, config=None, maneuver=None, road_seeds=None, backend="cpu", threads=None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn evaluate_batch<'py>(
    py: Python<'py>,
    topology: &str,
    names: Vec<String>,
    values: PyReadonlyArray2<'py, f64>,
    config: Option<PyRef<'py, PyConfig>>,
    maneuver: Option<&str>,
    road_seeds: Option<Vec<u64>>,
    backend: &str,
    threads: Option<usize>,
) -> PyResult<(
    Vec<String>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<bool>>,
)> {
    let cfg = call_config(config.as_deref(), maneuver)?;
    let kind = backend_kind(backend)?;
    check_threads(threads)?;
    let topology = Arc::new(resolve(topology).map_err(|e| bad(format!("topology: {e}")))?);
    let values = values.as_array();
    if values.ncols() != names.len() {
        return Err(bad(format!(
            "params: {} columns for {} parameter names",
            values.ncols(),
            names.len()
        )));
    }
    let seeds = road_seeds.unwrap_or_else(|| vec![cfg.road.seed]);
    if seeds.is_empty() {
        return Err(bad(
            "road_seeds: an empty list; give one seed at least (None: the config's)".into(),
        ));
    }
    let mut lanes = Vec::with_capacity(values.nrows() * seeds.len());
    for (i, row) in values.rows().into_iter().enumerate() {
        let mut params = cfg.suspension;
        for (name, &v) in names.iter().zip(row.iter()) {
            params
                .set(name, v)
                .map_err(|e| bad(format!("params[{name:?}][{i}]: {e}")))?;
        }
        for &road_seed in &seeds {
            lanes.push(Lane {
                topology: topology.clone(),
                params,
                road_seed,
            });
        }
    }
    if lanes.is_empty() {
        return Err(bad(
            "params: no rows; give one parameter set at least".into()
        ));
    }
    let n = lanes.len();
    let results = interruptible(py, move |stop| {
        let mut b = open_backend(kind, threads, None, n)?;
        b.set_stop(Some(stop));
        Ok(b.evaluate(&cfg, &lanes)?)
    })?;
    let m = METRIC_NAMES.len();
    let flat: Vec<f64> = results.iter().flat_map(|r| r.metrics.to_array()).collect();
    let diverged: Vec<bool> = results.iter().map(|r| r.diverged).collect();
    let metrics = Array2::from_shape_vec((n, m), flat)
        .map_err(|e| IsdlabRuntimeError::new_err(e.to_string()))?
        .into_pyarray(py);
    Ok((
        METRIC_NAMES.iter().map(|(n, _)| n.to_string()).collect(),
        metrics,
        diverged.into_pyarray(py),
    ))
}

/// One simulation as `isdlab simulate --topology T --params …` runs it:
/// its metrics by name, whether it diverged, and with `trace` its time
/// series by timeseries.csv's column names.
#[pyfunction]
#[pyo3(signature = (topology, params, config=None, maneuver=None, road_seed=None, trace=false, backend="cpu"))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn simulate_one<'py>(
    py: Python<'py>,
    topology: &str,
    params: Vec<(String, f64)>,
    config: Option<PyRef<'py, PyConfig>>,
    maneuver: Option<&str>,
    road_seed: Option<u64>,
    trace: bool,
    backend: &str,
) -> PyResult<(
    Vec<(String, f64)>,
    bool,
    Option<Vec<(String, Bound<'py, PyArray1<f64>>)>>,
)> {
    let base = call_config(config.as_deref(), maneuver)?;
    let kind = backend_kind(backend)?;
    let mut cfg = base.clone();
    if let Some(seed) = road_seed {
        cfg.road.seed = seed;
    }
    for (name, v) in &params {
        cfg.suspension
            .set(name, *v)
            .map_err(|e| bad(format!("params[{name:?}]: {e}")))?;
    }
    let request = SimulateRequest {
        source: Source::Config {
            config: cfg,
            base,
            params_given: !params.is_empty(),
            config_file: None,
        },
        overrides: Overrides::default(),
        topology: Some(topology.to_string()),
        compare: None,
        compare_params: Vec::new(),
        monte_carlo: MonteCarloFlags::default(),
        backend: Some(kind),
        record_every: trace.then_some(1),
    };
    let out = interruptible(py, move |stop| {
        let sim = prepare(request)?;
        let mut b = open_backend(sim.backend(), None, None, sim.lanes())?;
        b.set_stop(Some(stop));
        sim.run(&mut b)
    })?;
    let metrics = METRIC_NAMES
        .iter()
        .zip(out.result.metrics.to_array())
        .map(|((n, _), v)| (n.to_string(), v))
        .collect();
    let columns = out.timeseries.map(|ts| {
        ts.columns()
            .into_iter()
            .map(|(name, col)| (name, col.into_pyarray(py)))
            .collect()
    });
    Ok((metrics, out.result.diverged, columns))
}

/// The metric schema: (name, unit, label, kind, lower_is_better) of every
/// metric, in output order.
#[pyfunction]
fn metric_schema() -> Vec<(&'static str, &'static str, &'static str, String, bool)> {
    isdlab::engine::metrics::METRICS
        .iter()
        .map(|m| {
            let kind = format!("{:?}", m.kind).to_lowercase();
            (m.name, m.unit, m.label, kind, m.lower_is_better)
        })
        .collect()
}

/// The networks of an element budget ("b=1,k=2,c=2"), as `isdlab networks
/// --json` lists them (a JSON text).
#[pyfunction]
#[pyo3(signature = (elements, support=true, max=100_000))]
fn networks_json(elements: &str, support: bool, max: usize) -> PyResult<String> {
    isdlab::app::inspect::networks(elements, support, max)
        .map(|l| l.json_text())
        .map_err(py_err)
}

/// A network (a preset or an expression) at the front axle's default
/// values with `params` (K, k, c, b) on top, as `isdlab topology --json`
/// gives it (a JSON text: name, expression, numerator, denominator in
/// descending powers of s, params).
#[pyfunction]
#[pyo3(signature = (name, params=Vec::new()))]
fn topology_json(name: &str, params: Vec<(String, f64)>) -> PyResult<String> {
    isdlab::app::inspect::topology(name, &params)
        .map(|t| t.to_json().to_string())
        .map_err(py_err)
}

/// `isdlab optimize --topology`'s problem, on a backend of its own: the
/// same variables, box, objectives and constraints against the same
/// passive reference. Evaluated with the interpreter held (the problem
/// keeps its backend, which stays on the thread that made it).
#[pyclass(name = "SuspensionModel", module = "isdlab._isdlab", unsendable)]
struct PySuspensionModel {
    problem: Box<dyn Problem>,
}

#[pymethods]
impl PySuspensionModel {
    /// SuspensionModel(topology, config=None, backend="cpu", roads=1,
    /// threads=None): the problem of `topology` (a preset or an
    /// expression); with roads > 1, robust design on the mean over that
    /// many road realisations (`isdlab optimize --roads`).
    #[new]
    #[pyo3(signature = (topology, config=None, backend="cpu", roads=1, threads=None))]
    fn new(
        topology: &str,
        config: Option<PyRef<'_, PyConfig>>,
        backend: &str,
        roads: usize,
        threads: Option<usize>,
    ) -> PyResult<PySuspensionModel> {
        let cfg = call_config(config.as_deref(), None)?;
        let kind = backend_kind(backend)?;
        check_threads(threads)?;
        let topology = Arc::new(resolve(topology).map_err(|e| bad(format!("topology: {e}")))?);
        let mc = MonteCarloFlags {
            roads: Some(roads),
            ..MonteCarloFlags::default()
        }
        .at(cfg.road.seed)
        .map_err(py_err)?;
        let b = open_backend(kind, threads, None, 256).map_err(py_err)?;
        let problem = suspension_problem(cfg, mc, topology, b).map_err(py_err)?;
        Ok(PySuspensionModel {
            problem: Box::new(problem),
        })
    }

    /// The decision variables' parameter names, in order.
    fn variables(&self) -> Vec<String> {
        self.problem.var_names()
    }

    /// The box: (lower bounds, upper bounds).
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        self.problem.bounds()
    }

    /// The objectives' metric names (minimised).
    fn objectives(&self) -> Vec<String> {
        self.problem.obj_names()
    }

    /// The constrained metrics, in constraint order (each g ≤ 0 against
    /// the passive reference).
    fn constraints(&self) -> Vec<String> {
        self.problem
            .extra_names()
            .into_iter()
            .take(self.problem.n_constr())
            .collect()
    }

    /// Objectives F (N × n_obj) and constraints G (N × n_constr) of a
    /// population X (N × n_var), one batch.
    #[allow(clippy::type_complexity)]
    fn evaluate<'py>(
        &mut self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        let x = x.as_array();
        let nv = self.problem.var_names().len();
        if x.ncols() != nv {
            return Err(bad(format!("X: {} columns for {nv} variables", x.ncols())));
        }
        let xs: Vec<Vec<f64>> = x.rows().into_iter().map(|r| r.to_vec()).collect();
        let evaluated = self.problem.evaluate(&xs).map_err(py_err)?;
        let (no, nc) = (self.problem.obj_names().len(), self.problem.n_constr());
        let f: Vec<f64> = evaluated.iter().flat_map(|e| e.f.clone()).collect();
        let g: Vec<f64> = evaluated.iter().flat_map(|e| e.g.clone()).collect();
        let shape_err = |e: numpy::ndarray::ShapeError| IsdlabRuntimeError::new_err(e.to_string());
        Ok((
            Array2::from_shape_vec((xs.len(), no), f)
                .map_err(shape_err)?
                .into_pyarray(py),
            Array2::from_shape_vec((xs.len(), nc), g)
                .map_err(shape_err)?
                .into_pyarray(py),
        ))
    }
}

#[pymodule]
fn _isdlab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("IsdlabError", m.py().get_type::<IsdlabError>())?;
    m.add(
        "IsdlabRuntimeError",
        m.py().get_type::<IsdlabRuntimeError>(),
    )?;
    m.add_class::<PyConfig>()?;
    m.add_class::<PySuspensionModel>()?;
    m.add_function(wrap_pyfunction!(evaluate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_one, m)?)?;
    m.add_function(wrap_pyfunction!(networks_json, m)?)?;
    m.add_function(wrap_pyfunction!(metric_schema, m)?)?;
    m.add_function(wrap_pyfunction!(topology_json, m)?)?;
    Ok(())
}
