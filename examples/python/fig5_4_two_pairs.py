"""Thesis Fig. 5.3 / 5.4 re-drawn from Python: the two-pairs scene flown with the SVM planes (Ch. 4) and with the
forward-reachability regions (Ch. 5), top view and speed (docs/python.md).

    PYTHONPATH=build/release/python /usr/bin/python3 examples/python/fig5_4_two_pairs.py [OUT.png]

Needs matplotlib (Debian: python3-matplotlib).
"""
import sys

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon

import safeteleop as st

SCENARIO = "scenarios/ch5-fig5.4-two-pairs.yaml"


def hull_xy(vertices):
    """The obstacle's outline in the x-y plane (convex hull of its vertices' projection, monotone chain)."""
    pts = sorted({(round(x, 9), round(y, 9)) for x, y, _ in vertices})
    if len(pts) < 3:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def main(out):
    scenario = st.load_scenario(SCENARIO)
    runs = {m: st.run(SCENARIO, method=m) for m in ("svm", "reach")}
    fig, (top, speed) = plt.subplots(1, 2, figsize=(11, 4.2))
    for o in scenario["obstacles"]:
        top.add_patch(Polygon(hull_xy(o["vertices"]), closed=True, color="0.6"))
    colours = {"svm": "tab:red", "reach": "tab:blue"}
    for method, run in runs.items():
        top.plot(run.log["px"], run.log["py"], color=colours[method], label=f"{method}")
        speed.plot(run.log["t"], np.hypot(run.log["vx"], run.log["vy"]), color=colours[method], label=method)
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_aspect("equal")
    top.legend()
    top.set_title("top view (thesis Fig. 5.3 / 5.4)")
    speed.set_xlabel("t [s]")
    speed.set_ylabel("horizontal speed [m/s]")
    speed.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    for method, run in runs.items():
        s = run.summary
        print(f"{method:6s} min clearance {s['min_clearance_m']:.3f} m, final x {run.log['px'][-1]:.2f} m, "
              f"intervention rms {s['intervention_rms']:.3f} m/s^2")
    print(f"figure: {out}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "fig5_4_two_pairs.png")
