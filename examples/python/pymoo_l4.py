"""pymoo's NSGA-II on the L4 suspension through isdlab, beside `isdlab
optimize` on the same problem.

    pip install './python[pymoo]' matplotlib
    python examples/python/pymoo_l4.py [OUT_DIR]

Writes OUT_DIR/pymoo_l4_front.png (the front, roll against body
acceleration RMS, with the passive reference) and prints the front. The
same study on the command line:

    isdlab optimize --topology L4 --pop 40 --gens 10 --out l4
"""

import pathlib
import sys

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.optimize import minimize

import isdlab
from isdlab.pymoo import SuspensionProblem

out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".")
out.mkdir(parents=True, exist_ok=True)

problem = SuspensionProblem("L4")  # the built-in defaults: step-steer-brake, road class C
res = minimize(problem, NSGA2(pop_size=40), ("n_gen", 10), seed=1, verbose=False)

# Passive at the configuration's own values (cf as configured).
passive = isdlab.evaluate("passive", {"cf": [1800.0]})
print(f"variables  {problem.variables}")
print(f"objectives {problem.objectives} (minimised; each below passive to be feasible)")
if res.X is None:
    print("no feasible design in 10 generations")
    sys.exit(0)
X, F = np.atleast_2d(res.X), np.atleast_2d(res.F)
print(f"front: {len(F)} designs")
for x, f in sorted(zip(X, F), key=lambda p: p[1][1]):
    params = ",".join(f"{n}={v:.1f}" for n, v in zip(problem.variables, x))
    print(f"  body {f[0]:.4f}  roll {f[1]:.4f}  pitch {f[2]:.4f}   --params {params}")

# The front's points re-simulated one batch: the same numbers.
again = isdlab.evaluate("L4", X, param_names=problem.variables)
assert np.array_equal(again["roll_acc_rms"], F[:, 1])

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no plot")
    sys.exit(0)
fig, ax = plt.subplots(figsize=(6, 4.5))
ax.scatter(F[:, 0], F[:, 1], label="L4 front (pymoo NSGA-II)")
ax.scatter(passive["body_acc_rms"], passive["roll_acc_rms"], marker="x", color="k", label="passive")
ax.set_xlabel(f"body acceleration RMS ({isdlab.METRIC_UNITS['body_acc_rms']})")
ax.set_ylabel(f"roll acceleration RMS ({isdlab.METRIC_UNITS['roll_acc_rms']})")
ax.legend()
fig.tight_layout()
fig.savefig(out / "pymoo_l4_front.png", dpi=120)
print(f"wrote {out / 'pymoo_l4_front.png'}")
