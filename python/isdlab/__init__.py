"""isdlab from Python: batches of lanes as numpy arrays.

One call to :func:`evaluate` is one isdlab batch: N parameter sets of one
network (on every road seed given) run together on the f64 CPU reference
or, with ``backend="gpu"``, on the GPU, and every metric comes back as a
numpy array. :func:`simulate` runs one simulation as ``isdlab simulate``
does (with its time series on request); :func:`networks` lists the
networks of an element budget; :class:`Network` gives a network's
admittance; :class:`Config` is the command line's ``--config``;
:func:`load_design` reads a design (a design file, or a row of a result
directory) that ``simulate(design=...)`` re-runs and :meth:`Design.save`
hands on.

Units are SI throughout (metric units: :data:`METRIC_UNITS`). Bad input
raises :class:`IsdlabError` (a ``ValueError``) naming the parameter, key
or value at fault; a failure that is not the input's (no GPU adapter)
raises :class:`IsdlabRuntimeError` (a ``RuntimeError``).

The pymoo problem of ``isdlab optimize --topology`` is in
:mod:`isdlab.pymoo` (``pip install ./python[pymoo]``).
"""

from __future__ import annotations

import json
from typing import Dict, List, Mapping, Optional, Sequence, Union

import numpy as np

from ._isdlab import (
    Config,
    Design,
    IsdlabError,
    IsdlabRuntimeError,
    __version__,
    evaluate_batch as _evaluate_batch,
    front_designs as _front_designs,
    load_design,
    metric_schema as _metric_schema,
    networks_json as _networks_json,
    simulate_one as _simulate_one,
    topology_json as _topology_json,
)

__all__ = [
    "__version__",
    "Config",
    "Design",
    "IsdlabError",
    "IsdlabRuntimeError",
    "METRICS",
    "METRIC_SCHEMA",
    "METRIC_UNITS",
    "Network",
    "designs",
    "evaluate",
    "load_design",
    "networks",
    "simulate",
]

#: Every metric: (name, unit, label, kind, lower_is_better), in isdlab's
#: output order (the metric schema of the library).
METRIC_SCHEMA = [tuple(m) for m in _metric_schema()]

#: Every metric name, in isdlab's output order (the columns of scan.csv).
METRICS: List[str] = [m[0] for m in METRIC_SCHEMA]

#: The unit of each metric.
METRIC_UNITS: Dict[str, str] = {m[0]: m[1] for m in METRIC_SCHEMA}

Params = Union[Mapping[str, Sequence[float]], np.ndarray]


def _params_matrix(params: Params, param_names: Optional[Sequence[str]]):
    """(names, N × P float64 array) of a dict of equal-length 1-D arrays or
    a 2-D array with its column names."""
    if isinstance(params, Mapping):
        if param_names is not None:
            raise IsdlabError(
                "param_names: give it with a 2-D array only; a dict names its own columns"
            )
        names = [str(k) for k in params]
        cols = []
        length = None
        for k in names:
            col = np.asarray(params[k], dtype=np.float64)
            if col.ndim == 0:
                col = col.reshape(1)
            if col.ndim != 1:
                raise IsdlabError(f"params[{k!r}]: a 1-D array is needed, got {col.ndim}-D")
            if length is None:
                length = len(col)
            elif len(col) != length:
                raise IsdlabError(
                    f"params[{k!r}]: {len(col)} values where {names[0]!r} has {length}; "
                    "every array must have the same length"
                )
            cols.append(col)
        if not names:
            raise IsdlabError("params: an empty dict; give one parameter at least")
        return names, np.ascontiguousarray(np.column_stack(cols))
    arr = np.asarray(params, dtype=np.float64)
    if arr.ndim != 2:
        raise IsdlabError(f"params: a 2-D array (N × P) is needed, got {arr.ndim}-D")
    if param_names is None:
        raise IsdlabError("param_names: a 2-D params array needs its column names")
    names = [str(n) for n in param_names]
    if len(names) != arr.shape[1]:
        raise IsdlabError(
            f"param_names: {len(names)} names for {arr.shape[1]} columns of params"
        )
    return names, np.ascontiguousarray(arr)


def evaluate(
    topology: str,
    params: Params,
    *,
    param_names: Optional[Sequence[str]] = None,
    config: Optional[Config] = None,
    maneuver: Optional[str] = None,
    road_seeds: Optional[Sequence[int]] = None,
    backend: str = "cpu",
    threads: Optional[int] = None,
) -> Dict[str, np.ndarray]:
    """Evaluate N parameter sets of one network as one isdlab batch.

    Parameters
    ----------
    topology:
        A preset ("passive", "L1" … "L8") or a network expression such as
        ``"K | b - (k | c)"``.
    params:
        A dict of equal-length 1-D arrays keyed by parameter name (``kf``,
        ``cr``, ``bf``, ``k1f`` …, the names of ``isdlab simulate
        --params``), or a 2-D array (N × P) with ``param_names``. Values
        not given are the configuration's.
    config:
        A :class:`Config` (default: the built-in defaults).
    maneuver:
        "step-steer-brake", "fishhook-brake", … on top of the config's.
    road_seeds:
        Road realisations; every parameter set runs on each. Default: the
        config's road seed.
    backend:
        "cpu" (the f64 reference) or "gpu" (f32; all lanes on the device
        together).
    threads:
        CPU threads (default: every core).

    Returns
    -------
    dict
        Every metric name (:data:`METRICS`) to an array of length N, or
        with several road seeds of shape (N, R) plus ``"<metric>_mean"``
        over the roads (length N); ``"diverged"`` likewise (bool).
        A diverged lane's metrics are NaN.
    """
    names, values = _params_matrix(params, param_names)
    seeds = None if road_seeds is None else [int(s) for s in road_seeds]
    metric_names, metrics, diverged = _evaluate_batch(
        topology, names, values, config, maneuver, seeds, backend, threads
    )
    n = values.shape[0]
    out: Dict[str, np.ndarray] = {}
    if seeds is not None and len(seeds) > 1:
        r = len(seeds)
        m3 = metrics.reshape(n, r, len(metric_names))
        for k, name in enumerate(metric_names):
            out[name] = m3[:, :, k]
        for k, name in enumerate(metric_names):
            out[name + "_mean"] = m3[:, :, k].mean(axis=1)
        out["diverged"] = diverged.reshape(n, r)
    else:
        for k, name in enumerate(metric_names):
            out[name] = metrics[:, k]
        out["diverged"] = diverged
    return out


def simulate(
    topology: Optional[str] = None,
    params: Optional[Mapping[str, float]] = None,
    *,
    config: Optional[Config] = None,
    maneuver: Optional[str] = None,
    road_seed: Optional[int] = None,
    trace: bool = False,
    backend: Optional[str] = None,
    design: Optional[Design] = None,
) -> Dict[str, object]:
    """One simulation, as ``isdlab simulate --topology T --params …`` runs
    it; with ``design``, the design's re-run as ``isdlab simulate --design``
    does it.

    Parameters
    ----------
    topology:
        A preset or a network expression (default: the config's, else
        passive). Not with ``design``.
    params:
        Values on top of the config's, by parameter name. Not with
        ``design``.
    config:
        A :class:`Config` (default: the built-in defaults). Not with
        ``design``: a design carries the conditions it was found under.
    maneuver, road_seed:
        Change the config's (or the design's conditions; the re-run then
        says it was not compared with its row).
    trace:
        Also return the time series.
    backend:
        "cpu" or "gpu"; default cpu, or a design's own row's backend.
    design:
        A :class:`Design` (:func:`load_design`).

    Returns
    -------
    dict
        ``"metrics"`` (metric name to value), ``"diverged"`` (bool),
        ``"design_id"`` (the run's design id), ``"backend"``; with
        ``trace=True``, ``"trace"``: the time series as arrays keyed by
        timeseries.csv's column names (``time_s``, ``x_m``, …), a dict that
        ``pandas.DataFrame`` takes as it is; with ``design``, ``"rerun"``:
        the check against the design's row (``"reproduces"``, ``"exact"``,
        ``"values"``, … as ``simulate --json``'s ``design_check``); over
        several realisations (a robust design), ``"mean"``: each metric's
        mean over them.
    """
    items = [(str(k), float(v)) for k, v in (params or {}).items()]
    return _simulate_one(
        topology,
        items,
        config,
        maneuver,
        None if road_seed is None else int(road_seed),
        bool(trace),
        backend,
        design,
    )


def designs(result_dir) -> List[Design]:
    """The front of a result directory (an ``isdlab optimize``, ``search``
    or ``scan`` output), as ``isdlab design DIR`` lists it; the knee has
    ``.knee`` true."""
    front, _knee = _front_designs(result_dir)
    return list(front)


def networks(elements: str, *, support: bool = True, max: int = 100_000) -> List[dict]:
    """The networks of an element budget ("b=1,k=2,c=2"), as ``isdlab
    networks --json`` lists them: id, expression, the preset it equals, its
    parameter names, …"""
    return json.loads(_networks_json(elements, support, max))["networks"]


class Network:
    """A network (a preset or an expression) at element values.

    ``Network("K | b - (k | c)", K=25000, k=30000, c=1800, b=500)``: the
    values default to the front axle's defaults, ``k`` to ``K``.
    """

    def __init__(self, expression: str, **values: float):
        info = json.loads(
            _topology_json(expression, [(str(k), float(v)) for k, v in values.items()])
        )
        #: The preset's name, or the expression.
        self.name: str = info["name"]
        #: The expression, written out.
        self.expression: str = info["expression"]
        #: Admittance Y(s) = N(s)/D(s): coefficients in descending powers of s.
        self.numerator = np.asarray(info["numerator"], dtype=np.float64)
        self.denominator = np.asarray(info["denominator"], dtype=np.float64)
        #: The element values used (K, k, c, b).
        self.values: Dict[str, float] = dict(info["params"])

    def admittance(self, omega) -> np.ndarray:
        """Y(jω) (force per velocity, N·s/m) at angular frequencies ω
        (rad/s), an array of complex values."""
        s = 1j * np.asarray(omega, dtype=np.float64)
        return np.polyval(self.numerator, s) / np.polyval(self.denominator, s)

    def __repr__(self) -> str:
        return f"Network({self.expression!r})"
