#!/usr/bin/python3
"""pdlab from Python, notebook style (each "# %%" is a cell; Jupyter and VS Code run them so):
a coarse single-edge-crack run (experiments/rousseau_single.toml on a 2 mm grid), its damage
field and crack history drawn with matplotlib, and a three-point sweep over the gradient law,
one of them written in Python. About half a minute on two cores.

    /usr/bin/python3 examples/python_notebook.py [OUT]      (pictures in OUT, default out/python_notebook)
"""
# %% set-up: pdlab before matplotlib, so that its OpenMP threads sleep when idle (docs/python.md)
import math
import sys
from pathlib import Path

import pdlab
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/python_notebook")
out.mkdir(parents=True, exist_ok=True)

# %% the experiment, coarse: 2 mm grid (horizon 8 mm) instead of 0.5 mm, 16 x fewer points
exp = pdlab.Experiment("experiments/rousseau_single.toml", set={"discretization.dx": 2e-3})
info = exp.check()
print(f"{exp.name}: {info['points']} points, {info['bonds']} bonds, {info['steps']} steps of {info['dt']:.3g} s "
      f"(stable {info['stable_dt']:.3g} s), estimated {info['estimated_seconds']:.1f} s")

# %% run it in this process; nothing is written to disk
res = exp.run(threads=2)
s = res.summary
print(f"wave at the bottom edge: {s['probes']['bottom']['arrival_time'] * 1e6:.2f} us; "
      f"crack initiation: {s['crack']['initiation_time'] * 1e6:.2f} us; "
      f"length at the end: {s['crack']['length'] * 1e3:.2f} mm; wall time {s['wall_time_s']:.2f} s")

# %% damage at every snapshot, axes in mm
times = res.snapshot_times
fig, axes = plt.subplots(len(times), 1, figsize=(7, 1.9 * len(times)), constrained_layout=True)
for ax, t in zip(axes, times):
    sc = ax.scatter(res.x * 1e3, res.y * 1e3, c=res.field("damage", t), s=6, vmin=0, vmax=1, cmap="inferno")
    ax.set_aspect("equal")
    ax.set_title(f"damage at t = {t * 1e6:.0f} us", fontsize=9)
    ax.set_ylabel("y [mm]")
axes[-1].set_xlabel("x [mm]")
fig.colorbar(sc, ax=axes, shrink=0.6, label="damage")
fig.savefig(out / "damage.png", dpi=120)

# %% the crack history: length and speed of the main tip
h = res.history
fig, (a1, a2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True, constrained_layout=True)
a1.plot(h["time"] * 1e6, h["crack_length"] * 1e3)
a1.set_ylabel("crack length [mm]")
a2.plot(h["time"] * 1e6, h["crack_speed"])
a2.set_ylabel("crack speed [m/s]")
a2.set_xlabel("t [us]")
fig.savefig(out / "crack_history.png", dpi=120)
print(f"pictures: {out / 'damage.png'}, {out / 'crack_history.png'}")


# %% a gradient law written in Python: a smooth step between the two ends (called at set-up only)
@pdlab.gradient_law("smooth_step", params={"width": {"default": 0.2, "min": 0.0, "min_exclusive": True, "unit": "1",
                                                     "doc": "width of the transition, as a fraction of the axis"}})
def smooth_step(at_from, at_to, t, width):
    """P = P0 + (P1 - P0) (1 + tanh((t - 1/2) / width)) / 2"""
    return at_from + (at_to - at_from) * 0.5 * (1.0 + math.tanh((t - 0.5) / width))


# %% three-point sweep over the gradient law, two variants at a time; a second call skips them
table = pdlab.sweep(exp, {"material.gradient": ["linear", "exponential", "smooth_step"]}, jobs=2,
                    out=out / "sweep")
table["arrival [us]"] = table["arrival_time"] * 1e6
table["initiation [us]"] = table["initiation_time"] * 1e6
table["crack length [mm]"] = table["crack_length"] * 1e3
cols = ["variant", "status", "skipped", "arrival [us]", "initiation [us]", "crack length [mm]", "wall_time_s"]
print(table[cols].to_string(index=False, float_format=lambda v: f"{v:.2f}"))
