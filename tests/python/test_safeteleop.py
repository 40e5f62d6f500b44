"""The Python package against the C++ API and CLI: same numbers on the shipped scenarios, the assistant's contract
(finite, inside the box), errors as ValueError naming the field, the GIL released in long runs."""
import csv
import math
import os
import subprocess
import tempfile
import threading

import numpy as np
import pytest

import safeteleop as st

SRC = os.environ.get("SAFETELEOP_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.environ.get("SAFETELEOP_CLI")
SCENARIOS = sorted(os.path.join(SRC, "scenarios", f) for f in os.listdir(os.path.join(SRC, "scenarios"))
                   if f.endswith(".yaml"))


def cli_log(path, method, duration, out):
    # The CLI carries its own sanitizer runtime: the interpreter's preloaded one (sanitizer builds) must not reach it.
    env = {k: v for k, v in os.environ.items() if k != "LD_PRELOAD"}
    subprocess.run([CLI, "run", path, "--method", method, "--duration", str(duration), "--no-timing", "--out", out],
                   check=True, capture_output=True, env=env)
    with open(os.path.join(out, "log.csv"), newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.skipif(CLI is None, reason="SAFETELEOP_CLI not set (ctest sets it)")
@pytest.mark.parametrize("path", SCENARIOS, ids=[os.path.basename(p) for p in SCENARIOS])
def test_run_gives_the_numbers_of_the_cli(path, tmp_path):
    # Every shipped scenario with its own method (and guarded), 2 s: every column of every row equal to log.csv.
    method = st.load_scenario(path)["method"]
    for m in sorted({method, "guarded"}):
        run = st.run(path, method=m, duration=2.0)
        rows = cli_log(path, m, 2.0, str(tmp_path / m))
        assert len(run.log) == len(rows)
        for i, row in enumerate(rows):
            for name in st.LOG_FIELDS:
                if name == "status":
                    assert run.log[name][i] == row[name]
                else:
                    assert float(run.log[name][i]) == float(row[name]), (name, i)
        assert run.method == m
        assert run.summary["steps"] == len(rows)


def test_assistant_steps_stay_finite_and_inside_the_box():
    a = st.Assistant(method="guarded", rate=30, acceleration=([-2, -0.5, -2], [2, 0.5, 2]))
    rng = np.random.default_rng(7)
    wall = st.box([2.0, -2.0, 0.0], [2.2, 2.0, 2.5])
    statuses = set()
    for k in range(200):
        p = rng.uniform([-1, -1, 0.5], [1.6, 1, 2])
        v = rng.uniform(-1.5, 1.5, 3) * [1, 0.3, 1]
        r = a.step(k / 30.0, p, v, rng.uniform(-3, 3, 3), [wall])
        assert np.all(np.isfinite(r["a_assisted"]))
        assert np.all(r["a_assisted"] >= np.array([-2, -0.5, -2]) - 1e-9)
        assert np.all(r["a_assisted"] <= np.array([2, 0.5, 2]) + 1e-9)
        assert np.allclose(r["a_corrective"] + np.clip(r["a_assisted"] - r["a_corrective"], -10, 10),
                           r["a_assisted"])
        statuses.add(r["status"])
        if r["plan"].shape[0]:
            assert r["plan"].shape == (46, 3)
        assert len(r["halfspaces"]) == 45
    assert "correcting" in statuses or "monitoring" in statuses  # the wall was in reach in some draws


def test_the_assistant_stops_a_vehicle_flying_at_a_wall():
    # Closed loop in Python around the C++ assistant: full forward at a wall 2 m ahead, double integrator.
    a = st.Assistant(method="guarded", rate=30)
    wall = st.box([2.0, -2.0, 0.0], [2.2, 2.0, 2.5])
    p, v = np.array([0.0, 0.0, 1.0]), np.zeros(3)
    dt = 1 / 30
    for k in range(240):
        u = a.step(k * dt, p, v, [2.0, 0.0, 0.0], [wall])["a_assisted"]
        p, v = p + v * dt + 0.5 * u * dt * dt, v + u * dt
        assert p[0] + 0.3 < 2.0
    assert abs(v[0]) < 1e-3


def test_a_nan_command_is_an_answer_not_a_crash():
    a = st.Assistant()
    r = a.step(0.0, [0, 0, 1], [0, 0, 0], [math.nan, 0, 0])
    assert r["status"] == "invalid_input"
    assert np.all(np.isfinite(r["a_assisted"]))


@pytest.mark.parametrize("kwargs, field", [({"rate": -1.0}, "rate"), ({"method": "fancy"}, "method"),
                                           ({"horizon": 0.0}, "horizon"), ({"warp": 1}, "warp"),
                                           ({"acceleration": ([1, 1, 1], [-1, -1, -1])}, "acceleration")])
def test_bad_options_raise_value_error_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        st.Assistant(**kwargs)


def test_bad_obstacles_and_files_raise_value_error():
    a = st.Assistant()
    with pytest.raises(ValueError, match=r"obstacles\[0\]"):
        a.step(0.0, [0, 0, 1], [0, 0, 0], [0, 0, 0], [np.zeros((2, 3))])
    with pytest.raises(ValueError, match=r"obstacles\[0\]"):
        a.step(0.0, [0, 0, 1], [0, 0, 0], [0, 0, 0], [np.zeros((5, 3))])  # degenerate
    with pytest.raises(ValueError, match="p: must be 3 numbers"):
        a.step(0.0, [0, 0], [0, 0, 0], [0, 0, 0])
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
        f.write("name: x\nduration: -1\noperator: { model: constant, constant: [0, 0, 0] }\n")
    with pytest.raises(ValueError, match="duration"):
        st.load_scenario(f.name)
    with pytest.raises(ValueError, match="cannot open"):
        st.run("/nonexistent.yaml")
    os.unlink(f.name)


def test_runs_release_the_gil_and_agree_across_threads():
    path = os.path.join(SRC, "scenarios", "default.yaml")
    results = [None, None]

    def fly(i):
        results[i] = st.run(path, method="guarded", duration=3.0)

    threads = [threading.Thread(target=fly, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert np.array_equal(results[0].log["px"], results[1].log["px"])
    assert results[0].summary == results[1].summary


def test_load_scenario_and_compare():
    path = os.path.join(SRC, "scenarios", "default.yaml")
    s = st.load_scenario(path)
    assert s["name"] == "default" and len(s["obstacles"]) == 3
    assert s["obstacles"][0]["vertices"].shape == (8, 3)
    runs = st.compare(path, methods=["none", "guarded"], duration=6.0)
    by_method = {r.method: r for r in runs}
    assert by_method["none"].summary["collided"] is True
    assert by_method["guarded"].summary["collided"] is False


def test_campaign_runs_and_tabulates(tmp_path):
    result = st.campaign(runs=4, out=str(tmp_path / "c"), methods=["guarded"], duration=3.0, threads=1)
    assert result["errors"] == 0 and result["scenarios"] == 4
    assert "guarded" in result["markdown"]
