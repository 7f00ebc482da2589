//! The model behind `isdlab.pymoo.SuspensionProblem`: `isdlab optimize
//! --topology`'s problem on a backend of its own.
//!
//! The problem and its backend live on a worker thread of their own (a
//! backend stays on the thread that opened it), which evaluates one
//! population at a time; a call sends it the population and [`wait`]s
//! with the interpreter released, so other Python threads go on and
//! Ctrl-C stops the population at its next lane.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Sender};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;

use isdlab::app::optimize::suspension_problem;
use isdlab::engine::open::open_backend;
use isdlab::engine::BatchEvaluator;
use isdlab::model::network::resolve;
use isdlab::opt::{Evaluated, Problem};
use isdlab::studies::montecarlo::MonteCarloFlags;

use crate::config::{backend_kind, call_config, check_threads, PyConfig};
use crate::{bad, outcome, runtime, wait, Outcome};

/// A population to evaluate, and where its result goes.
struct Job {
    xs: Vec<Vec<f64>>,
    reply: Sender<Outcome<Vec<Evaluated>>>,
}

/// What a problem is: its names and box.
struct Shape {
    variables: Vec<String>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    objectives: Vec<String>,
    /// The constraints as text (`sws_rms_max<=passive`).
    constraint_specs: Vec<String>,
}

/// `isdlab optimize --topology`'s problem, on a backend of its own: the
/// same variables, box, objectives and constraints against the same
/// passive reference.
#[pyclass(name = "SuspensionModel", module = "isdlab._isdlab", frozen)]
pub(crate) struct PySuspensionModel {
    jobs: Mutex<Sender<Job>>,
    /// The backend's stop flag (Ctrl-C sets it; each population clears it).
    stop: Arc<AtomicBool>,
    /// Whether a population is being evaluated (one at a time).
    busy: AtomicBool,
    shape: Shape,
}

/// Clears the busy flag however the evaluation ends.
struct Release<'a>(&'a AtomicBool);

impl Drop for Release<'_> {
    fn drop(&mut self) {
        self.0.store(false, Ordering::Release);
    }
}

#[pymethods]
impl PySuspensionModel {
    /// SuspensionModel(topology, config=None, backend="cpu", roads=1,
    /// threads=None, objectives=None, constraints=None): the problem of
    /// `topology` (a preset or an expression); with roads > 1, robust
    /// design on the mean over that many road realisations (`isdlab
    /// optimize --roads`). `objectives` (metric names) and `constraints`
    /// (`"sws_rms_max<=passive"`, …; an empty list for none) replace the
    /// config's `[problem]`, as `--objectives` and `--constraints` do.
    #[new]
    #[pyo3(signature = (topology, config=None, backend="cpu", roads=1, threads=None, objectives=None, constraints=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        topology: &str,
        config: Option<PyRef<'_, PyConfig>>,
        backend: &str,
        roads: usize,
        threads: Option<usize>,
        objectives: Option<Vec<String>>,
        constraints: Option<Vec<String>>,
    ) -> PyResult<PySuspensionModel> {
        let mut cfg = call_config(config.as_deref(), None)?;
        if let Some(o) = objectives {
            cfg.problem.objectives = o;
        }
        if let Some(c) = constraints {
            cfg.problem.constraints = c;
        }
        cfg.validate().map_err(crate::py_err)?;
        let kind = backend_kind(backend)?;
        check_threads(threads)?;
        let topology = Arc::new(resolve(topology).map_err(|e| bad(format!("topology: {e}")))?);
        let mc = MonteCarloFlags {
            roads: Some(roads),
            ..MonteCarloFlags::default()
        }
        .at(cfg.road.seed)
        .map_err(crate::py_err)?;
        let stop = Arc::new(AtomicBool::new(false));
        let (jobs, inbox) = channel::<Job>();
        let (ready, made) = channel::<Outcome<Shape>>();
        let flag = stop.clone();
        std::thread::Builder::new()
            .name("isdlab-problem".into())
            .spawn(move || {
                let mut problem = None;
                let _ = ready.send(outcome(|| {
                    let mut b = open_backend(kind, threads, None, 256)?;
                    b.set_stop(Some(flag));
                    let p = suspension_problem(cfg, mc, topology, b)?;
                    let (lower, upper) = p.bounds();
                    let shape = Shape {
                        variables: p.var_names(),
                        lower,
                        upper,
                        objectives: p.obj_names(),
                        constraint_specs: p.constraint_names(),
                    };
                    problem = Some(p);
                    Ok(shape)
                }));
                let Some(mut problem) = problem else { return };
                // Until the model is dropped (its sender with it); a panic
                // ends the thread, and later calls say so.
                while let Ok(job) = inbox.recv() {
                    let r = outcome(|| Ok(problem.evaluate(&job.xs)?));
                    let panicked = r.is_err();
                    let _ = job.reply.send(r);
                    if panicked {
                        return;
                    }
                }
            })
            .map_err(|e| runtime(format!("starting the problem's thread: {e}")))?;
        let shape = wait(py, made, &stop)?;
        Ok(PySuspensionModel {
            jobs: Mutex::new(jobs),
            stop,
            busy: AtomicBool::new(false),
            shape,
        })
    }

    /// The decision variables' parameter names, in order.
    fn variables(&self) -> Vec<String> {
        self.shape.variables.clone()
    }

    /// The box: (lower bounds, upper bounds).
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (self.shape.lower.clone(), self.shape.upper.clone())
    }

    /// The objectives' metric names (minimised).
    fn objectives(&self) -> Vec<String> {
        self.shape.objectives.clone()
    }

    /// The constrained metrics, in constraint order (each g ≤ 0 against
    /// its bound).
    fn constraints(&self) -> Vec<String> {
        self.shape
            .constraint_specs
            .iter()
            .map(|c| c.split(['<', '>']).next().unwrap_or(c).to_string())
            .collect()
    }

    /// The constraints as text, in order (`sws_rms_max<=passive`).
    fn constraint_specs(&self) -> Vec<String> {
        self.shape.constraint_specs.clone()
    }

    /// Objectives F (N × n_obj) and constraints G (N × n_constr) of a
    /// population X (N × n_var), one batch, with the interpreter released.
    /// A second thread's call waits for the first's to end.
    #[allow(clippy::type_complexity)]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        x: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
        let x = x.as_array();
        let nv = self.shape.variables.len();
        if x.ncols() != nv {
            return Err(bad(format!("X: {} columns for {nv} variables", x.ncols())));
        }
        let xs: Vec<Vec<f64>> = x.rows().into_iter().map(|r| r.to_vec()).collect();
        let n = xs.len();
        // One population at a time: the stop flag is the backend's.
        while self
            .busy
            .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
            .is_err()
        {
            py.detach(|| std::thread::sleep(Duration::from_millis(10)));
            py.check_signals()?;
        }
        let _release = Release(&self.busy);
        self.stop.store(false, Ordering::Relaxed);
        let (reply, result) = channel();
        self.jobs
            .lock()
            .map_err(|_| runtime("the problem's queue is poisoned".into()))?
            .send(Job { xs, reply })
            .map_err(|_| {
                runtime("the problem's thread has ended (after an internal error)".into())
            })?;
        let evaluated = wait(py, result, &self.stop)?;
        let (no, nc) = (
            self.shape.objectives.len(),
            self.shape.constraint_specs.len(),
        );
        let f: Vec<f64> = evaluated.iter().flat_map(|e| e.f.clone()).collect();
        let g: Vec<f64> = evaluated.iter().flat_map(|e| e.g.clone()).collect();
        let shape_err = |e: numpy::ndarray::ShapeError| runtime(e.to_string());
        Ok((
            Array2::from_shape_vec((n, no), f)
                .map_err(shape_err)?
                .into_pyarray(py),
            Array2::from_shape_vec((n, nc), g)
                .map_err(shape_err)?
                .into_pyarray(py),
        ))
    }
}
