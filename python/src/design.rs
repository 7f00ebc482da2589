//! Designs: a design file (`isdlab design DIR --out FILE`) or a row of a
//! result directory (`isdlab design DIR --id ID | --knee`), as
//! `isdlab.Design`; `simulate(design=...)` re-runs one as `isdlab
//! simulate --design` does.

use std::path::{Path, PathBuf};

use pyo3::prelude::*;
use pyo3::types::PyDict;

use isdlab::app::simulate::Source;
use isdlab::report::design::{Design, ResultDir};

use crate::config::PyConfig;
use crate::{bad, from_json, named, py_err, runtime};

/// A design: a network, its element values, the conditions it was found
/// under and the row it came from, with the row's metrics and its passive
/// reference.
#[pyclass(name = "Design", module = "isdlab._isdlab", frozen)]
#[derive(Clone)]
pub(crate) struct PyDesign {
    inner: Design,
    /// Its file, or the row it was read from (what the re-run's check
    /// names).
    name: String,
}

impl PyDesign {
    /// The design as a simulation's source.
    pub(crate) fn as_source(&self) -> Source {
        Source::Loaded {
            design: Box::new(self.inner.clone()),
            name: self.name.clone(),
        }
    }

    fn picked(inner: Design, dir: &Path) -> PyDesign {
        let name = format!(
            "{} row {} of {}",
            inner.origin.file,
            inner.origin.row,
            dir.display()
        );
        PyDesign { inner, name }
    }
}

/// load_design(path, id=None, knee=False): a design file, or with `id` (4
/// or more hex digits of its design id) or `knee` a design of a result
/// directory (an optimisation's, a network search's or a scan's), as
/// `isdlab design DIR --id ID | --knee` picks it.
#[pyfunction]
#[pyo3(signature = (path, id=None, knee=false))]
pub(crate) fn load_design(path: PathBuf, id: Option<&str>, knee: bool) -> PyResult<PyDesign> {
    if path.is_dir() {
        let dir = ResultDir::open(&path).map_err(bad)?;
        let d = match (id, knee) {
            (Some(_), true) => {
                return Err(bad("load_design: give id or knee=True, not both".into()))
            }
            (Some(id), false) => dir.find(id),
            (None, true) => dir.knee(),
            (None, false) => {
                return Err(bad(format!(
                "load_design: {} is a result directory; give id=\"…\" (a design id) or knee=True \
                     (isdlab.designs(dir) lists its front)",
                path.display()
            )))
            }
        }
        .map_err(bad)?;
        return Ok(PyDesign::picked(d, &path));
    }
    if id.is_some() || knee {
        return Err(bad(format!(
            "load_design: id and knee pick a design of a result directory; {} is not a directory",
            path.display()
        )));
    }
    let inner = Design::load(&path).map_err(py_err)?;
    Ok(PyDesign {
        inner,
        name: path.display().to_string(),
    })
}

/// The front of a result directory as `isdlab design DIR` lists it: its
/// designs, and the index of the knee among them (None where it has
/// none).
#[pyfunction]
pub(crate) fn front_designs(path: PathBuf) -> PyResult<(Vec<PyDesign>, Option<usize>)> {
    let dir = ResultDir::open(&path).map_err(bad)?;
    let (front, knee) = dir.front().map_err(bad)?;
    Ok((
        front
            .into_iter()
            .map(|d| PyDesign::picked(d, &path))
            .collect(),
        knee,
    ))
}

#[pymethods]
impl PyDesign {
    /// The design id (16 hex digits): the network, values and conditions.
    #[getter]
    fn id(&self) -> &str {
        &self.inner.id
    }

    /// The network as its row ran it.
    #[getter]
    fn expression(&self) -> &str {
        &self.inner.expression
    }

    /// The name `topology=` takes: a preset's ("L4"), else the expression.
    #[getter]
    fn topology(&self) -> &str {
        &self.inner.topology
    }

    /// The preset the network equals, if any.
    #[getter]
    fn preset(&self) -> Option<&str> {
        self.inner.preset.as_deref()
    }

    /// The element values by parameter name (`kf`, `bf`, `k1f`, …; N/m,
    /// N·s/m, kg), as `params=` takes them.
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.inner.values)
    }

    /// The parameters drawn per realisation (a robust design's `--perturb`
    /// keys), which its values do not fix.
    #[getter]
    fn drawn(&self) -> Vec<String> {
        self.inner.drawn.clone()
    }

    /// The backend its row came from ("cpu" or "gpu").
    #[getter]
    fn backend(&self) -> &str {
        &self.inner.backend
    }

    /// The objectives of the study it came from.
    #[getter]
    fn objectives(&self) -> Vec<String> {
        self.inner.objectives.clone()
    }

    /// The row's metrics by name (the means over the realisations of a
    /// robust design).
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.inner.metrics.0)
    }

    /// The passive reference's metrics under the same conditions.
    #[getter]
    fn passive<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.inner.passive.0)
    }

    /// The row's total constraint violation (0: feasible), where recorded.
    #[getter]
    fn cv(&self) -> Option<f64> {
        self.inner.cv
    }

    /// Where it came from: source, directory, file, row, knee.
    #[getter]
    fn origin<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.inner.to_json()["origin"])
    }

    /// Whether it is the knee of its front.
    #[getter]
    fn knee(&self) -> bool {
        self.inner.origin.knee
    }

    /// The f64 reference's values of a row found on the GPU (a dict), or
    /// None.
    #[getter]
    fn reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.inner.to_json()["reference"])
    }

    /// The isdlab version that found it.
    #[getter]
    fn isdlab_version(&self) -> &str {
        &self.inner.isdlab
    }

    /// The configuration of its nominal run: the conditions with its
    /// values (what `evaluate(design.topology, ..., config=design.config)`
    /// runs at).
    #[getter]
    fn config(&self) -> PyConfig {
        PyConfig {
            inner: self.inner.config(),
        }
    }

    /// The conditions it was found under (their suspension values are the
    /// passive reference's, the base its own values replace).
    #[getter]
    fn conditions(&self) -> PyConfig {
        PyConfig {
            inner: self.inner.conditions.config.clone(),
        }
    }

    /// Its file or the row it was read from.
    #[getter]
    fn source(&self) -> &str {
        &self.name
    }

    /// The design file (`isdlab design DIR --out FILE` writes the same
    /// text), which `isdlab simulate --design` and `load_design` read.
    fn to_toml(&self) -> PyResult<String> {
        self.inner.to_toml().map_err(py_err)
    }

    /// Writes the design file to `path` (atomically: a complete file or
    /// none).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        let text = self.to_toml()?;
        isdlab::files::write_atomic(&path, text.as_bytes())
            .map_err(|e| runtime(format!("writing {}: {e}", path.display())))
    }

    /// The design as `isdlab design --json` gives it (a dict).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        from_json(py, &self.inner.to_json())
    }

    fn __repr__(&self) -> String {
        format!(
            "Design(id={:?}, topology={:?}, source={:?})",
            self.inner.id, self.inner.topology, self.name
        )
    }

    /// The readable account `isdlab design` prints.
    fn __str__(&self) -> String {
        self.inner.table()
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other
            .extract::<PyRef<'_, PyDesign>>()
            .is_ok_and(|o| o.inner == self.inner)
    }
}
