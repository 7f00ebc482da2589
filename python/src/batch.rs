//! Batches and runs: `evaluate` (N parameter sets as one batch),
//! `simulate` (one run as `isdlab simulate` does it, or a design's
//! re-run), the metric schema and the networks.

use std::sync::Arc;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use isdlab::app::simulate::{prepare, SimulateRequest, Source};
use isdlab::config::Overrides;
use isdlab::engine::metrics::METRIC_NAMES;
use isdlab::engine::open::open_backend;
use isdlab::engine::{BatchEvaluator, Lane};
use isdlab::model::maneuver::ManeuverKind;
use isdlab::model::network::resolve;
use isdlab::studies::montecarlo::MonteCarloFlags;

use crate::config::{backend_kind, call_config, check_threads, PyConfig};
use crate::design::PyDesign;
use crate::{bad, from_json, interruptible, py_err, runtime};

/// Evaluates a batch: row i of `values` (one column per name of `names`)
/// on every road seed, point-major (row i, seed r at i·R + r). Returns the
/// metric names, the metrics (N·R × M) and the divergence flags (N·R).
#[pyfunction]
#[pyo3(signature = (topology, names, values, config=None, maneuver=None, road_seeds=None, backend="cpu", threads=None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub(crate) fn evaluate_batch<'py>(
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
        .map_err(|e| runtime(e.to_string()))?
        .into_pyarray(py);
    Ok((
        METRIC_NAMES.iter().map(|(n, _)| n.to_string()).collect(),
        metrics,
        diverged.into_pyarray(py),
    ))
}

/// One simulation as `isdlab simulate --topology T --params …` runs it,
/// or with `design` the design's re-run as `isdlab simulate --design`
/// does it (`maneuver` and `road_seed` change its conditions; its
/// backend is its row's unless `backend` is given). Returns a dict:
/// "metrics" (name to value), "diverged", "design_id", with `trace` the
/// time series by timeseries.csv's column names, with a design "rerun"
/// (`simulate --json`'s `design_check`) and, over several realisations,
/// "mean" (each metric's mean over them).
#[pyfunction]
#[pyo3(signature = (topology=None, params=Vec::new(), config=None, maneuver=None, road_seed=None, trace=false, backend=None, design=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate_one<'py>(
    py: Python<'py>,
    topology: Option<&str>,
    params: Vec<(String, f64)>,
    config: Option<PyRef<'py, PyConfig>>,
    maneuver: Option<&str>,
    road_seed: Option<u64>,
    trace: bool,
    backend: Option<&str>,
    design: Option<PyRef<'py, PyDesign>>,
) -> PyResult<Bound<'py, PyDict>> {
    let kind = backend.map(backend_kind).transpose()?;
    let (source, overrides) = match &design {
        Some(d) => {
            if topology.is_some() || !params.is_empty() {
                return Err(bad(
                    "simulate(design=...): the design sets its network and values; give no topology or params \
                     (evaluate(design.topology, ..., config=design.conditions) runs other values)"
                        .into(),
                ));
            }
            if config.is_some() {
                return Err(bad(
                    "simulate(design=...): the design carries the configuration it was found under; \
                     give no config (maneuver= and road_seed= change its conditions)"
                        .into(),
                ));
            }
            let overrides = Overrides {
                maneuver: maneuver
                    .map(ManeuverKind::from_name)
                    .transpose()
                    .map_err(py_err)?,
                road_seed,
                ..Overrides::default()
            };
            (d.as_source(), overrides)
        }
        None => {
            let base = call_config(config.as_deref(), maneuver)?;
            let mut cfg = base.clone();
            if let Some(seed) = road_seed {
                cfg.road.seed = seed;
            }
            for (name, v) in &params {
                cfg.suspension
                    .set(name, *v)
                    .map_err(|e| bad(format!("params[{name:?}]: {e}")))?;
            }
            let source = Source::Config {
                config: cfg,
                base,
                params_given: !params.is_empty(),
                config_file: None,
            };
            (source, Overrides::default())
        }
    };
    let request = SimulateRequest {
        source,
        overrides,
        topology: topology.map(str::to_string),
        compare: None,
        compare_params: Vec::new(),
        monte_carlo: MonteCarloFlags::default(),
        backend: kind,
        record_every: trace.then_some(1),
    };
    let out = interruptible(py, move |stop| {
        let sim = prepare(request)?;
        let mut b = open_backend(sim.backend(), None, None, sim.lanes())?;
        b.set_stop(Some(stop));
        sim.run(&mut b)
    })?;
    let d = PyDict::new(py);
    let metrics = PyDict::new(py);
    for ((name, _), v) in METRIC_NAMES.iter().zip(out.result.metrics.to_array()) {
        metrics.set_item(*name, v)?;
    }
    d.set_item("metrics", metrics)?;
    d.set_item("diverged", out.result.diverged)?;
    d.set_item("design_id", &out.design_id)?;
    d.set_item("backend", out.backend)?;
    if let Some(ts) = out.timeseries {
        let columns = PyDict::new(py);
        for (name, col) in ts.columns() {
            columns.set_item(name, col.into_pyarray(py))?;
        }
        d.set_item("trace", columns)?;
    }
    if let Some(mc) = &out.monte_carlo {
        let mean = PyDict::new(py);
        for ((name, _), s) in METRIC_NAMES.iter().zip(&mc.summaries) {
            mean.set_item(*name, s.mean)?;
        }
        d.set_item("mean", mean)?;
    }
    if let Some(check) = &out.rerun {
        d.set_item("rerun", from_json(py, &check.to_json())?)?;
    }
    Ok(d)
}

/// The metric schema: (name, unit, label, kind, lower_is_better) of every
/// metric, in output order.
#[pyfunction]
pub(crate) fn metric_schema() -> Vec<(&'static str, &'static str, &'static str, String, bool)> {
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
pub(crate) fn networks_json(elements: &str, support: bool, max: usize) -> PyResult<String> {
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
pub(crate) fn topology_json(name: &str, params: Vec<(String, f64)>) -> PyResult<String> {
    isdlab::app::inspect::topology(name, &params)
        .map(|t| t.to_json().to_string())
        .map_err(py_err)
}
