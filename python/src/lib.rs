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
//!
//! The parts: this file (errors, the interruptible wait, the module),
//! `config` (`Config`), `batch` (`evaluate`, `simulate`, the schema and
//! the networks), `design` (`Design`, `load_design`, `designs`) and
//! `problem` (the pymoo problem's model).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::sync::Arc;
use std::time::Duration;

use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use isdlab::app::{AppError, ErrorKind};

mod batch;
mod config;
mod design;
mod problem;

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

fn runtime(message: String) -> PyErr {
    IsdlabRuntimeError::new_err(message)
}

/// The outcome of work on a thread of its own: its result, or the panic it
/// raised.
type Outcome<T> = std::thread::Result<Result<T, AppError>>;

/// Runs `f`, catching a panic as an [`Outcome`].
fn outcome<T>(f: impl FnOnce() -> Result<T, AppError>) -> Outcome<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
}

/// Waits for `rx`'s outcome with the interpreter released, so other
/// Python threads go on. Every 100 ms the wait looks for signals: on
/// Ctrl-C (KeyboardInterrupt) it sets `stop`, which the backend checks
/// before every lane (cpu) or after every submission (gpu), waits for the
/// work to stop and raises KeyboardInterrupt. A panic becomes a
/// `RuntimeError` instead of crossing the boundary.
fn wait<T: Send>(py: Python<'_>, rx: Receiver<Outcome<T>>, stop: &AtomicBool) -> PyResult<T> {
    let finish = |r: Outcome<T>| -> PyResult<T> {
        r.map_err(|p| {
            let what = p
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into());
            runtime(format!("internal error in isdlab: {what}"))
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
                    // The work stops at its next lane or submission.
                    let _ = py.detach(move || rx.recv());
                    return Err(interrupt);
                }
            }
            Err(RecvTimeoutError::Disconnected) => {
                return Err(runtime(
                    "isdlab's worker thread ended without a result".into(),
                ))
            }
        }
    }
}

/// Runs `f` on a thread of its own while this one [`wait`]s: `f` is given
/// the stop flag that Ctrl-C sets.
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
            let _ = tx.send(outcome(|| f(flag)));
        })
        .map_err(|e| runtime(format!("starting the batch's thread: {e}")))?;
    wait(py, rx, &stop)
}

/// A dict of (name, value) pairs in their order.
fn named<'py>(
    py: Python<'py>,
    pairs: &[(String, f64)],
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let d = pyo3::types::PyDict::new(py);
    for (k, v) in pairs {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// A JSON value as Python objects (`json.loads` of its text).
fn from_json<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (v.to_string(),))
}

#[pymodule]
fn _isdlab(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("IsdlabError", m.py().get_type::<IsdlabError>())?;
    m.add(
        "IsdlabRuntimeError",
        m.py().get_type::<IsdlabRuntimeError>(),
    )?;
    m.add_class::<config::PyConfig>()?;
    m.add_class::<design::PyDesign>()?;
    m.add_class::<problem::PySuspensionModel>()?;
    m.add_function(wrap_pyfunction!(batch::evaluate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(batch::simulate_one, m)?)?;
    m.add_function(wrap_pyfunction!(batch::networks_json, m)?)?;
    m.add_function(wrap_pyfunction!(batch::metric_schema, m)?)?;
    m.add_function(wrap_pyfunction!(batch::topology_json, m)?)?;
    m.add_function(wrap_pyfunction!(design::load_design, m)?)?;
    m.add_function(wrap_pyfunction!(design::front_designs, m)?)?;
    Ok(())
}
