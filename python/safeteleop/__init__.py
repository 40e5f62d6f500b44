"""safeteleop from Python: the assistant, scenario files, closed-loop runs and campaigns (docs/python.md).

Every number comes from the C++ library; this package only converts (numpy arrays, a structured log array, a pandas
DataFrame when pandas is installed). Bad input raises ValueError whose message names the field, as the C++ API and
the CLI do.

    import safeteleop as st
    a = st.Assistant(method="guarded", rate=30)
    r = a.step(0.0, p=[0, 0, 1], v=[1, 0, 0], a_operator=[2, 0, 0],
               obstacles=[st.box([2, -1, 0], [2.2, 1, 2])])
    r["a_assisted"], r["status"]

    run = st.run("scenarios/default.yaml", method="guarded")
    run.log["px"], run.summary["min_clearance_m"]
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Dict, Iterable, List, Optional, Sequence

import numpy as np

from . import _safeteleop as _native

__version__: str = _native.__version__
#: every method name, in the C++ library's order
METHODS: List[str] = list(_native.methods)
Assistant = _native.Assistant
Assistant.__doc__ = """The assistant (assist::Assistant): Assistant(method=..., rate=..., horizon=..., acceleration=(lo, hi),
velocity=(lo, hi), vehicle_radius=..., safety_distance=..., comfort_margin=..., deadline_us=..., max_obstacles=...)
or Assistant.from_scenario(path). step(t, p, v, a_operator, obstacles) returns a dict: a_assisted, a_corrective
(numpy (3,)), status, notes, active_obstacles, qp_iterations, plan ((N+1, 3) or empty), halfspaces (per step k an
(m, 4) array [a, b]: a . p[k] <= b), reach_center ((N+1, 3)), reach_shape ((N+1, 3, 3)), times_us. Obstacles: (n, 3)
vertex arrays or dicts {"vertices", "offset", "velocity", "id"}."""


def box(lower: Sequence[float], upper: Sequence[float]) -> np.ndarray:
    """The 8 vertices ((8, 3) array) of the axis-aligned box lower <= x <= upper, an obstacle for Assistant.step."""
    lo = np.asarray(lower, dtype=float)
    hi = np.asarray(upper, dtype=float)
    if lo.shape != (3,) or hi.shape != (3,):
        raise ValueError("box: lower and upper must be 3 numbers")
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def load_scenario(path: str) -> Dict[str, Any]:
    """A scenario file as a dict (name, duration, method, rate, limits, obstacles with their vertices, warnings).
    Raises ValueError naming the file, line and key for a bad file."""
    return _native.load_scenario(str(path))


LOG_FIELDS = ["t", "px", "py", "pz", "vx", "vy", "vz", "ahx", "ahy", "ahz", "ax", "ay", "az", "status", "cycle_us",
              "clearance", "clearance_min", "active"]


@dataclass
class Run:
    """One closed-loop flight: `log` is a numpy structured array with log.csv's columns, `summary` summary.json."""

    scenario: str
    method: str
    seed: int
    log: np.ndarray
    summary: Dict[str, Any]

    def dataframe(self):
        """The log as a pandas DataFrame (pandas must be installed)."""
        import pandas as pd  # optional dependency

        return pd.DataFrame(self.log)


def _run_of(native: Dict[str, Any]) -> Run:
    columns = native["columns"]
    n = len(columns["t"])
    dtype = [(name, "U24" if name == "status" else "f8") for name in LOG_FIELDS]
    log = np.empty(n, dtype=dtype)
    for name in LOG_FIELDS:
        log[name] = columns[name]
    return Run(native["scenario"], native["method"], int(native["seed"]), log, json.loads(native["summary_json"]))


def run(path: str, method: Optional[str] = None, seed: Optional[int] = None, duration: Optional[float] = None,
        timing: bool = False) -> Run:
    """Flies a scenario file in closed loop (flight::run_scenario), as `safeteleop run --no-timing` does (timing=True:
    with the real-time deadline and cycle times). The GIL is released while it flies."""
    return _run_of(_native.run(str(path), method, seed, duration, timing))


def compare(path: str, methods: Iterable[str] = ("none", "reach", "terminal", "tube", "guarded"),
            seeds: Iterable[int] = (0,), duration: Optional[float] = None) -> List[Run]:
    """One run per (method, seed), as `safeteleop compare`."""
    return [run(path, method=m, seed=s, duration=duration) for m in methods for s in seeds]


def campaign(runs: int, out: str, seed: int = 1, methods: Sequence[str] = ("terminal", "tube", "guarded"),
             duration: float = 8.0, threads: int = 0) -> Dict[str, Any]:
    """The randomized campaign (campaign::run) into folder `out`; returns {"table": ..., "markdown": ...,
    "errors": ..., "scenarios": ...}. The GIL is released while it runs."""
    native = _native.campaign(int(runs), int(seed), list(methods), float(duration), int(threads), str(out))
    return {"table": json.loads(native["table_json"]), "markdown": native["markdown"], "errors": native["errors"],
            "scenarios": native["scenarios"]}


__all__ = ["Assistant", "METHODS", "Run", "box", "campaign", "compare", "load_scenario", "run", "__version__"]
