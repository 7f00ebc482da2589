"""The suspension problem of ``isdlab optimize --topology`` as a pymoo
problem.

``SuspensionProblem("L4")`` has the same variables (the network's
parameters: ``kf, kr, cf, cr, bf, br`` for the paper's layouts), bounds,
objectives (by default body, roll and pitch acceleration RMS, minimised)
and constraints (by default each against the passive suspension on the
same road) as ``isdlab optimize --topology L4``; ``objectives=`` and
``constraints=`` choose them by metric name, as ``--objectives`` and
``--constraints`` do. It is vectorised
(``elementwise=False``): ``_evaluate`` sends the whole population to
isdlab as one batch. pymoo is an optional dependency: ``pip install
./python[pymoo]``.
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

try:
    from pymoo.core.problem import Problem as _Problem
except ImportError as e:  # pragma: no cover - exercised without pymoo only
    raise ImportError(
        "isdlab.pymoo needs pymoo: pip install 'pymoo>=0.6' (or ./python[pymoo])"
    ) from e

from ._isdlab import Config, SuspensionModel

__all__ = ["SuspensionProblem"]


class SuspensionProblem(_Problem):
    """``isdlab optimize --topology``'s problem for pymoo's algorithms.

    Parameters
    ----------
    topology:
        A preset ("L4") or a network expression.
    config:
        A :class:`isdlab.Config` (default: the built-in defaults); its road
        seed is the problem's road.
    backend:
        "cpu" (f64) or "gpu" (f32).
    roads:
        With more than one, robust design: objectives and constraints on
        the means over that many road realisations (``--roads``).
    threads:
        CPU threads (default: every core).
    objectives:
        Metric names to minimise, e.g. ``["aw_z", "roll_acc_rms",
        "pitch_acc_rms"]`` (default: the config's ``[problem]``, else the
        seed study's).
    constraints:
        ``"METRIC OP BOUND"`` each, e.g. ``["sws_rms_max<=passive",
        "dtl_rms_max<=passive"]``; ``[]`` for none.

    Attributes
    ----------
    variables, objectives, constraints:
        The names of the decision variables, the objectives and the
        constrained metrics, in order.
    constraint_specs:
        The constraints as text (``"sws_rms_max<=passive"``), in order.
    """

    def __init__(
        self,
        topology: str,
        config: Optional[Config] = None,
        backend: str = "cpu",
        roads: int = 1,
        threads: Optional[int] = None,
        objectives: Optional[Sequence[str]] = None,
        constraints: Optional[Sequence[str]] = None,
        **kwargs,
    ):
        self.model = SuspensionModel(
            topology,
            config,
            backend,
            int(roads),
            threads,
            None if objectives is None else [str(o) for o in objectives],
            None if constraints is None else [str(c) for c in constraints],
        )
        self.topology = topology
        self.variables = self.model.variables()
        self.objectives = self.model.objectives()
        self.constraints = self.model.constraints()
        self.constraint_specs = self.model.constraint_specs()
        xl, xu = self.model.bounds()
        super().__init__(
            n_var=len(self.variables),
            n_obj=len(self.objectives),
            n_ieq_constr=len(self.constraints),
            xl=np.asarray(xl, dtype=np.float64),
            xu=np.asarray(xu, dtype=np.float64),
            elementwise=False,
            **kwargs,
        )

    def _evaluate(self, X, out, *args, **kwargs):
        F, G = self.model.evaluate(np.ascontiguousarray(X, dtype=np.float64))
        # A lane that diverged has NaN metrics: never feasible, never
        # chosen (isdlab's own NSGA-II counts a NaN constraint as an
        # infinite violation).
        out["F"] = np.where(np.isnan(F), np.inf, F)
        out["G"] = np.where(np.isnan(G), np.inf, G)
