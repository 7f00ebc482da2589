"""The Python package against the command line: the same lanes give the
same numbers (bit for bit on the f64 CPU reference), the arrays have the
shapes the docstrings promise, designs read, re-run and write back as the
command line's, bad input raises IsdlabError naming what is wrong, and a
batch releases the interpreter.

The command line is ISDLAB_BIN (the Rust test sets it to the binary it
built); tests that need it are skipped without it.
"""

import csv
import json
import os
import pathlib
import re
import subprocess
import threading
import time

import numpy as np
import pytest

import isdlab

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = os.environ.get("ISDLAB_BIN")
needs_bin = pytest.mark.skipif(not BIN, reason="ISDLAB_BIN is not set")

# A short manoeuvre keeps the suite quick; the numbers' identity holds at
# any length.
SHORT = {"maneuver.duration_s": 1.0}


def cli(*args):
    out = subprocess.run([BIN, *args], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_version_is_the_crates():
    text = (ROOT / "Cargo.toml").read_text()
    version = re.search(r'^version = "([^"]+)"', text, re.M).group(1)
    assert isdlab.__version__ == version


def test_metric_schema_is_the_librarys():
    assert isdlab.METRICS[0] == "body_acc_rms"
    assert isdlab.METRIC_UNITS["dtl_rms"] == "kN"
    assert len(isdlab.METRICS) == len(set(isdlab.METRICS)) == len(isdlab.METRIC_SCHEMA)
    kinds = {m[0]: m[3] for m in isdlab.METRIC_SCHEMA}
    assert kinds["ltr_peak"] == "peak" and kinds["final_speed"] == "final"


@needs_bin
@pytest.mark.parametrize(
    "topology,params",
    [
        ("passive", {"cf": 2100.0, "Kr": 21000.0}),
        ("L4", {"kf": 12000.0, "cr": 1300.0, "bf": 750.0, "br": 420.0}),
        ("K | b1 - (k1 | c1) | c2", {"k1f": 9000.0, "c2r": 300.0, "b1f": 640.0}),
    ],
)
def test_evaluate_equals_simulate_params_bit_for_bit(topology, params):
    got = isdlab.evaluate(topology, {k: [v] for k, v in params.items()})
    spec = ",".join(f"{k}={v!r}" for k, v in params.items())
    want = json.loads(cli("simulate", "--topology", topology, "--params", spec, "--json"))
    for name in isdlab.METRICS:
        assert got[name][0] == want["metrics"][name], name
    one = isdlab.simulate(topology, params)
    assert one["metrics"] == want["metrics"]
    assert one["design_id"] == want["design"]
    assert one["diverged"] is False and not got["diverged"][0]


def test_a_dict_and_a_matrix_are_the_same_batch():
    cfg = isdlab.Config(overrides=SHORT)
    bf = np.array([0.0, 400.0, 1600.0])
    cf = np.array([900.0, 1800.0, 3600.0])
    a = isdlab.evaluate("L4", {"bf": bf, "cf": cf}, config=cfg)
    b = isdlab.evaluate(
        "L4", np.column_stack([bf, cf]), param_names=["bf", "cf"], config=cfg
    )
    for name in isdlab.METRICS:
        assert a[name].shape == (3,)
        np.testing.assert_array_equal(a[name], b[name])
    # Lanes are independent: a batch is its lanes one by one.
    for i in range(3):
        c = isdlab.evaluate("L4", {"bf": [bf[i]], "cf": [cf[i]]}, config=cfg)
        assert c["roll_acc_rms"][0] == a["roll_acc_rms"][i]


def test_several_roads_give_n_by_r_and_the_means():
    cfg = isdlab.Config(overrides=SHORT)
    r = isdlab.evaluate("L4", {"bf": [300.0, 900.0]}, config=cfg, road_seeds=[1, 2, 3])
    assert r["body_acc_rms"].shape == (2, 3)
    assert r["diverged"].shape == (2, 3)
    np.testing.assert_array_equal(r["body_acc_rms_mean"], r["body_acc_rms"].mean(axis=1))
    # Column r is that road alone.
    alone = isdlab.evaluate("L4", {"bf": [300.0, 900.0]}, config=cfg, road_seeds=[2])
    np.testing.assert_array_equal(r["body_acc_rms"][:, 1], alone["body_acc_rms"])
    # The config's road seed is the default road.
    seed3 = isdlab.Config(overrides={**SHORT, "road.seed": 3})
    d = isdlab.evaluate("L4", {"bf": [300.0]}, config=seed3)
    assert d["body_acc_rms"][0] == r["body_acc_rms"][0, 2]


def test_bad_input_raises_isdlab_error_naming_it():
    assert issubclass(isdlab.IsdlabError, ValueError)
    cases = [
        (lambda: isdlab.evaluate("L4", {"bx": [1.0]}), "bx"),
        (lambda: isdlab.evaluate("L4", {"cf": [-5.0]}), "cf"),
        (lambda: isdlab.evaluate("L4", {"cf": [1.0, 2.0], "bf": [1.0]}), "bf"),
        (lambda: isdlab.evaluate("L9", {"cf": [1.0]}), "L9"),
        (lambda: isdlab.evaluate("L4", {"cf": [1.0]}, backend="tpu"), "tpu"),
        (lambda: isdlab.evaluate("L4", {"cf": [1.0]}, maneuver="loop"), "loop"),
        (lambda: isdlab.evaluate("L4", {"cf": [1.0]}, threads=0), "threads"),
        (lambda: isdlab.evaluate("L4", np.ones((2, 2))), "param_names"),
        (lambda: isdlab.Config(overrides={"maneuver.sped": 3.0}), "sped"),
        (lambda: isdlab.Config(overrides={"maneuver.speed": 1e6}), "maneuver.speed"),
        (lambda: isdlab.Config("no/such/file.toml"), "no/such/file.toml"),
        (lambda: isdlab.Config(toml="[maneuver]\nspeed = 'fast'"), "speed"),
        (lambda: isdlab.networks("b=1,q=2"), "q"),
        (lambda: isdlab.Network("K | (b"), "("),
    ]
    for call, named in cases:
        with pytest.raises(isdlab.IsdlabError) as e:
            call()
        assert named in str(e.value), (named, str(e.value))


def test_config_round_trips_and_names_builtins():
    paper = isdlab.Config("liu2023")
    again = isdlab.Config(toml=paper.to_toml())
    assert again.to_toml() == paper.to_toml()
    assert paper.to_toml() != isdlab.Config().to_toml()
    fast = isdlab.Config(overrides={"maneuver.speed": 25.0, "suspension.cf": 2000.0})
    assert "speed = 25.0" in fast.to_toml()
    # Overrides act as --params does.
    cfg = isdlab.Config(overrides={**SHORT, "suspension.cf": 2000.0})
    a = isdlab.evaluate("L4", {"bf": [500.0]}, config=cfg)
    b = isdlab.evaluate("L4", {"bf": [500.0], "cf": [2000.0]}, config=isdlab.Config(overrides=SHORT))
    assert a["roll_acc_rms"][0] == b["roll_acc_rms"][0]


@needs_bin
def test_simulate_trace_has_timeseries_csv_columns(tmp_path):
    cfg_path = tmp_path / "short.toml"
    cfg_path.write_text("[maneuver]\nduration_s = 0.5\n")
    cfg = isdlab.Config(str(cfg_path))
    out = isdlab.simulate("L4", {"bf": 600.0}, config=cfg, trace=True)
    cli("simulate", "--config", str(cfg_path), "--topology", "L4", "--params", "bf=600",
        "--out", str(tmp_path / "run"))
    with open(tmp_path / "run" / "timeseries.csv") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    assert list(out["trace"]) == header
    assert len(out["trace"]["time_s"]) == len(rows) - 1 == 501
    # Every recorded value equals the file's (time as printed, to 1 µs).
    for k, name in enumerate(header):
        col = np.array([float(r[k]) for r in rows[1:]])
        if name == "time_s":
            np.testing.assert_allclose(out["trace"][name], col, atol=1e-9)
        else:
            np.testing.assert_array_equal(out["trace"][name], col, err_msg=name)


@needs_bin
def test_networks_and_admittance_match_the_command_line():
    nets = isdlab.networks("b=1,k=1,c=1")
    want = json.loads(cli("networks", "--elements", "b=1,k=1,c=1", "--json"))["networks"]
    assert nets == want and len(nets) > 3
    # passive = K | c: Y(jω) = c − jK/ω.
    n = isdlab.Network("passive", K=25000.0, c=1800.0)
    w = np.array([0.5, 3.0, 40.0])
    np.testing.assert_allclose(n.admittance(w), 1800.0 - 1j * 25000.0 / w, rtol=1e-12)
    topo = json.loads(cli("topology", "L4", "--json"))
    l4 = isdlab.Network("L4")
    np.testing.assert_array_equal(l4.numerator, topo["numerator"])
    np.testing.assert_array_equal(l4.denominator, topo["denominator"])


def test_a_batch_releases_the_interpreter():
    # While one thread evaluates, another runs Python code, and two
    # batches overlap in time: neither holds the interpreter.
    cfg = isdlab.Config(overrides={"maneuver.duration_s": 2.0})
    spans = []

    def run():
        t0 = time.perf_counter()
        isdlab.evaluate("L4", {"bf": np.linspace(0, 2000, 64)}, config=cfg, threads=1)
        spans.append((t0, time.perf_counter()))

    threads = [threading.Thread(target=run) for _ in range(2)]
    for t in threads:
        t.start()
    ticks = 0
    while any(t.is_alive() for t in threads):
        ticks += 1
        time.sleep(0.001)
    for t in threads:
        t.join()
    assert len(spans) == 2
    assert max(s for s, _ in spans) < min(e for _, e in spans), spans
    assert ticks > 10, ticks


def _optimized_population(tmp_path, *flags):
    """A short `isdlab optimize --topology L4` run with `flags`: its config
    file and the rows of its population.csv."""
    cfg_path = tmp_path / "short.toml"
    cfg_path.write_text("[maneuver]\nduration_s = 1.0\n")
    out = tmp_path / "opt"
    cli("optimize", "--config", str(cfg_path), "--topology", "L4", "--pop", "8", "--gens", "2",
        *flags, "--out", str(out), "--quiet")
    with open(out / "population.csv") as f:
        return cfg_path, list(csv.DictReader(f))


@needs_bin
def test_suspension_problem_evaluates_as_isdlab_optimize_records(tmp_path):
    pytest.importorskip("pymoo")
    from isdlab.pymoo import SuspensionProblem

    cfg_path, rows = _optimized_population(tmp_path)
    problem = SuspensionProblem("L4", config=isdlab.Config(str(cfg_path)))
    assert problem.variables == ["kf", "kr", "cf", "cr", "bf", "br"]
    X = np.array([[float(r[v]) for v in problem.variables] for r in rows])
    res = {}
    problem._evaluate(X, res)
    F, G = res["F"], res["G"]
    assert F.shape == (len(rows), 3) and G.shape == (len(rows), 5)
    for i, r in enumerate(rows):
        for j, name in enumerate(problem.objectives):
            assert F[i, j] == float(r[name]), (i, name)
        cv = float(np.maximum(G[i], 0.0).sum())
        assert cv == pytest.approx(float(r["cv"]), rel=1e-12, abs=1e-15), i


@needs_bin
def test_objectives_and_constraints_by_name_are_the_command_lines(tmp_path):
    pytest.importorskip("pymoo")
    from isdlab.pymoo import SuspensionProblem

    objectives = ["aw_z", "roll_acc_rms", "pitch_acc_rms"]
    constraints = ["sws_rms_max<=passive", "dtl_rms_max<=1.1*passive", "final_speed>=5"]
    cfg_path, rows = _optimized_population(
        tmp_path, "--objectives", ",".join(objectives), "--constraints", ",".join(constraints))
    problem = SuspensionProblem("L4", config=isdlab.Config(str(cfg_path)),
                                objectives=objectives, constraints=constraints)
    assert problem.objectives == objectives
    assert problem.constraints == ["sws_rms_max", "dtl_rms_max", "final_speed"]
    assert problem.constraint_specs == constraints
    X = np.array([[float(r[v]) for v in problem.variables] for r in rows])
    res = {}
    problem._evaluate(X, res)
    F, G = res["F"], res["G"]
    assert F.shape == (len(rows), 3) and G.shape == (len(rows), 3)
    for i, r in enumerate(rows):
        for j, name in enumerate(objectives):
            assert F[i, j] == float(r[name]), (i, name)
        # final_speed >= 5 m/s: g = 1 - v/5, well inside (the run brakes
        # from 20 m/s for a second).
        assert G[i, 2] == pytest.approx(1.0 - float(r["final_speed"]) / 5.0, rel=1e-12)
        cv = float(np.maximum(G[i], 0.0).sum())
        assert cv == pytest.approx(float(r["cv"]), rel=1e-12, abs=1e-15), i
    with pytest.raises(isdlab.IsdlabError, match="aw_q"):
        SuspensionProblem("L4", objectives=["aw_q"])
    with pytest.raises(isdlab.IsdlabError, match="constraints"):
        SuspensionProblem("L4", constraints=["aw_z=1"])


def test_pymoo_nsga2_front_re_simulates_to_its_objectives():
    pytest.importorskip("pymoo")
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.optimize import minimize

    from isdlab.pymoo import SuspensionProblem

    cfg = isdlab.Config(overrides=SHORT)
    problem = SuspensionProblem("L4", config=cfg)
    res = minimize(problem, NSGA2(pop_size=40), ("n_gen", 10), seed=1, verbose=False)
    pop = res.pop
    X, F, G = pop.get("X"), pop.get("F"), pop.get("G")
    assert X.shape == (40, 6)
    assert np.isfinite(F).all() and np.isfinite(G).all()
    # The objectives pymoo recorded are the metrics isdlab.evaluate gives
    # for the same points, bit for bit: the final population and the front.
    again = isdlab.evaluate("L4", X, param_names=problem.variables, config=cfg)
    for j, name in enumerate(problem.objectives):
        np.testing.assert_array_equal(F[:, j], again[name])
    if res.X is not None:
        front = isdlab.evaluate(
            "L4", np.atleast_2d(res.X), param_names=problem.variables, config=cfg
        )
        for j, name in enumerate(problem.objectives):
            np.testing.assert_array_equal(np.atleast_2d(res.F)[:, j], front[name])


def test_ctrl_c_stops_a_long_batch():
    # 4 096 lanes of 4 s on one thread (half a minute or more on one core);
    # a Ctrl-C 0.3 s in stops it at the next lane: KeyboardInterrupt
    # within the 100 ms the wait looks for signals, not at the batch's end.
    import _thread

    timer = threading.Timer(0.3, _thread.interrupt_main)
    t0 = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        isdlab.evaluate("L4", {"bf": np.linspace(0.0, 3000.0, 4096)}, threads=1)
    took = time.perf_counter() - t0
    timer.cancel()
    assert took < 5.0, took
    # The package goes on working.
    r = isdlab.evaluate("L4", {"bf": [300.0]}, config=isdlab.Config(overrides=SHORT))
    assert not r["diverged"][0]


@pytest.fixture(scope="module")
def optimised(tmp_path_factory):
    """An ``isdlab optimize`` of L4 (3 s manoeuvre, pop 24, 8 generations:
    a front with a knee) and its knee's design file, written by
    ``isdlab design --knee --out``."""
    root = tmp_path_factory.mktemp("designs")
    cfg = root / "short.toml"
    cfg.write_text("[maneuver]\nduration_s = 3.0\n")
    out = root / "opt"
    cli("optimize", "--config", str(cfg), "--topology", "L4", "--pop", "24", "--gens", "8",
        "--out", str(out), "--quiet")
    knee = root / "knee.toml"
    cli("design", str(out), "--knee", "--out", str(knee))
    return out, knee


@needs_bin
def test_a_design_reads_re_runs_and_writes_back_as_the_command_lines(optimised, tmp_path):
    out, knee_file = optimised
    d = isdlab.load_design(knee_file)
    # The same design from its result directory, by the knee and by id.
    assert isdlab.load_design(out, knee=True) == d
    assert isdlab.load_design(out, id=d.id[:8]) == d
    assert d.knee and d.topology == "L4" and d.backend == "cpu"
    want = json.loads(cli("design", str(out), "--knee", "--json"))
    assert d.to_dict() == want
    assert d.id == want["id"] and d.values == want["values"]
    assert d.metrics == want["metrics"] and d.passive == want["passive"]
    assert d.origin == want["origin"] and d.cv == 0.0
    assert list(d.values) == ["Kf", "Kr", "kf", "kr", "cf", "cr", "bf", "br"]
    # The front, as `isdlab design DIR --json` lists it, the knee marked.
    front = isdlab.designs(out)
    listed = json.loads(cli("design", str(out), "--json"))
    assert [f.id for f in front] == [f["id"] for f in listed["designs"]]
    assert [f.knee for f in front].count(True) == 1
    # The re-run reproduces its row bit for bit on the cpu reference, as
    # `simulate --design` does, from the file and from the directory.
    for design in (d, isdlab.load_design(out, knee=True)):
        r = isdlab.simulate(design=design)
        assert r["rerun"]["reproduces"] and r["rerun"]["exact"], r["rerun"]
        assert r["design_id"] == d.id and r["backend"] == "cpu"
        for name, v in d.metrics.items():
            assert r["metrics"][name] == v, name
    cli_check = json.loads(cli("simulate", "--design", str(knee_file), "--json"))["design_check"]
    py_check = isdlab.simulate(design=d)["rerun"]
    assert py_check == cli_check
    # Its values on its conditions are the same lanes in a batch.
    again = isdlab.evaluate(d.topology, {k: [v] for k, v in d.values.items()}, config=d.conditions)
    for name, v in d.metrics.items():
        assert again[name][0] == v, name
    nominal = isdlab.evaluate(d.topology, {"bf": [d.values["bf"]]}, config=d.config)
    assert nominal["body_acc_rms"][0] == d.metrics["body_acc_rms"]
    # Changed conditions run, and the check says it did not compare them.
    moved = isdlab.simulate(design=d, road_seed=7)
    assert moved["rerun"]["compared"] is False and "conditions" in moved["rerun"]["not_compared"]
    assert moved["metrics"]["body_acc_rms"] != d.metrics["body_acc_rms"]
    # Saved, it is the command line's design file byte for byte, and the
    # command line re-runs it.
    saved = tmp_path / "handed-on.toml"
    d.save(saved)
    assert saved.read_bytes() == knee_file.read_bytes()
    assert d.to_toml() == knee_file.read_text()
    check = json.loads(cli("simulate", "--design", str(saved), "--json"))["design_check"]
    assert check["reproduces"] and check["exact"]
    assert isdlab.load_design(saved) == d
    assert "reproduces" not in str(d) and d.id in str(d) and d.id in repr(d)


@needs_bin
def test_bad_designs_raise_isdlab_error_naming_them(optimised, tmp_path):
    out, knee_file = optimised
    d = isdlab.load_design(knee_file)
    edited = tmp_path / "edited.toml"
    edited.write_text(knee_file.read_text().replace('backend = "cpu"', 'backend = "tpu"', 1))
    cases = [
        (lambda: isdlab.load_design(out), "knee=True"),
        (lambda: isdlab.load_design(out, id="zz"), "zz"),
        (lambda: isdlab.load_design(out, id="0000"), "0000"),
        (lambda: isdlab.load_design(out, id=d.id, knee=True), "not both"),
        (lambda: isdlab.load_design(knee_file, knee=True), "not a directory"),
        (lambda: isdlab.load_design(tmp_path / "none.toml"), "none.toml"),
        (lambda: isdlab.load_design(edited), "tpu"),
        (lambda: isdlab.simulate("L4", design=d), "topology"),
        (lambda: isdlab.simulate(params={"bf": 1.0}, design=d), "params"),
        (lambda: isdlab.simulate(design=d, config=isdlab.Config()), "config"),
        (lambda: isdlab.simulate(design=d, maneuver="loop"), "loop"),
    ]
    for call, named in cases:
        with pytest.raises(isdlab.IsdlabError) as e:
            call()
        assert named in str(e.value), (named, str(e.value))


def test_a_suspension_problem_releases_the_interpreter_and_stops_on_ctrl_c():
    pytest.importorskip("pymoo")
    import _thread

    from isdlab.pymoo import SuspensionProblem

    problem = SuspensionProblem("L4", config=isdlab.Config(overrides=SHORT), threads=1)
    lo, hi = problem.xl, problem.xu
    X = lo + (hi - lo) * np.linspace(0.05, 0.95, 48)[:, None]
    # While another thread evaluates a population, this one runs.
    res = {}
    worker = threading.Thread(target=lambda: problem._evaluate(X, res))
    worker.start()
    ticks = 0
    while worker.is_alive():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    assert res["F"].shape == (48, 3) and ticks > 10, ticks
    # Ctrl-C 0.3 s into a population of 4 096 lanes of 4 s (half a minute
    # or more on one thread) stops it at the next lane.
    long = SuspensionProblem("L4", threads=1)
    big = lo + (hi - lo) * np.linspace(0.0, 1.0, 4096)[:, None]
    timer = threading.Timer(0.3, _thread.interrupt_main)
    t0 = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        long._evaluate(big, {})
    took = time.perf_counter() - t0
    timer.cancel()
    assert took < 5.0, took
    # The problem goes on: the next population runs to the same numbers.
    again = {}
    problem._evaluate(X, again)
    np.testing.assert_array_equal(again["F"], res["F"])
    after = {}
    long._evaluate(X[:2], after)
    assert np.isfinite(after["F"]).all()
