#!/usr/bin/python3
"""The failure-rule study's table (experiments/failure_rules.toml, docs/failure_rules.md): per
variant, crack initiation (summary.json crack.initiation_time, the first bond break, and the
first history sample at which a tip has grown by one grid spacing dx), path and speed from
summary.json, and the energy a running crack dissipates per unit of crack growth over a window
of its growth, against G0 along its path and against what one line of the lattice's bonds holds
(lattice_line_energy).

Usage: tools/failure_rules.py OUT [--window LO HI]
  OUT     the study's output folder (pdlab run experiments/failure_rules.toml -o OUT), or one
          run's folder (its snapshots must hold the G0 field: output.fields)
  LO HI   the window, as fractions of the final crack growth (default 0.25 0.75)

The measure (docs/failure_rules.md): with A(t) the summed growth of every tip (history.csv
`crack<k>_tip<i>_growth`), D(t) the dissipated energy (`dissipated`) and N(t) the broken bond
pairs (`broken_bonds`), t_lo and t_hi the first times A reaches LO and HI times its final value
(linear between samples), and n_tips the number of tips,
    speed = (A(t_hi) - A(t_lo)) / ((t_hi - t_lo) n_tips)       [m/s]
    G_d = (D(t_hi) - D(t_lo)) / ((A(t_hi) - A(t_lo)) h)        [J/m^2]
    n   = (N(t_hi) - N(t_lo)) / ((A(t_hi) - A(t_lo)) / dx) / n_line    [1]
n_line is the number of bond pairs of the cell-centred square lattice that cross a straight
grid line per dx of its length and can break (lattice_crossing_pairs): n = 1 when the bonds
crossing one line break and no others, more when they break in a band. G0 along the path is the
mean of the G0 field (fields.h5, the grid point nearest each tip) over the history samples in
the window.
  --self-test  checks the lattice count against the continuum count and the window measure on a
               synthetic straight crack (exit 1 on a failure)
Runs under Debian's /usr/bin/python3 (python3-numpy, -h5py).
"""
import argparse
import json
import os
import re
import sys
import tomllib

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pdlab_io  # noqa: E402


def partial_volume(r, m):
    """framework/src/neighbors.cpp's partial-volume factor, r and the horizon m in units of dx."""
    return 1.0 if r <= m - 0.5 + 1e-12 else 0.0 if r >= m + 0.5 - 1e-12 else m + 0.5 - r


def lattice_crossing_pairs(m, inside_horizon_only, weighted=False):
    """Bond pairs of the square lattice (horizon m dx, partial volumes) crossing a grid line per
    dx of its length: an offset (a, b), b >= 1, crosses it b times per column. With
    inside_horizon_only, only |xi| < d (a conical kernel's bonds of c > 0); weighted: each pair
    counted with its partial-volume factor (whose sum tends to the continuum 2 m^3 / 3)."""
    n = 0.0
    reach = int(m) + 1
    for a in range(-reach, reach + 1):
        for b in range(1, reach + 1):
            r = float(np.hypot(a, b))
            if r >= m + 0.5 - 1e-12 or (inside_horizon_only and r >= m - 1e-12):
                continue
            n += b * (partial_volume(r, m) if weighted else 1.0)
    return n


def at_level(t, a, level):
    """The first time a(t) reaches `level`, linear between samples (a is non-decreasing)."""
    k = int(np.argmax(a >= level))
    if k == 0:
        return t[0]
    f = (level - a[k - 1]) / (a[k] - a[k - 1])
    return t[k - 1] + f * (t[k] - t[k - 1])


# Kernel shape(q) and its moment M3 = int_0^1 shape(q) q^3 dq (docs/model.md sec. 2).
KERNELS = {"conical": (lambda q: 1.0 - q, 1.0 / 20.0), "constant": (lambda q: 1.0, 1.0 / 4.0)}


def lattice_line_energy(m, rule, kernel):
    """The energy the lattice's bonds crossing one grid line hold at break, per unit length, over
    G0: critical stretch, each at s0, sum b beta c(r) s0^2 r / 2 against the continuum
    G0 = h c0 s0^2 d^4 M3; critical energy, each of c > 0 at w_c, sum b beta against the
    continuum 2 d^3 / 3 (docs/model.md sec. 2a; in units of dx)."""
    shape, m3 = KERNELS[kernel]
    total = 0.0
    for a in range(-m - 1, m + 2):
        for b in range(1, m + 2):
            r = float(np.hypot(a, b))
            if r >= m + 0.5 - 1e-12:
                continue
            c = shape(min(r / m, 1.0)) if r < m else shape(1.0) if kernel == "constant" else 0.0
            if rule == "critical_energy":
                total += b * partial_volume(r, m) * (1.0 if c > 0 else 0.0)
            else:
                total += b * partial_volume(r, m) * c * r / 2.0
    return total / (2.0 * m ** 3 / 3.0) if rule == "critical_energy" else total / (m ** 4 * m3)


def window_measure(t, growth, dissipated, broken, lo, hi):
    """(t_lo, t_hi, dA, dD, dN) over the window [lo, hi] of the final growth, or None."""
    final = growth[-1]
    if not final > 0:
        return None
    t_lo, t_hi = at_level(t, growth, lo * final), at_level(t, growth, hi * final)
    da = np.interp(t_hi, t, growth) - np.interp(t_lo, t, growth)
    if not da > 0:
        return None
    dd = np.interp(t_hi, t, dissipated) - np.interp(t_lo, t, dissipated)
    dn = np.interp(t_hi, t, broken) - np.interp(t_lo, t, broken)
    return t_lo, t_hi, da, dd, dn


def g0_lookup(fields_path):
    """G0 [J/m^2] at the grid point nearest (x, y), from the first snapshot holding G0."""
    import h5py

    with h5py.File(fields_path, "r") as f:
        xy = np.asarray(f["coordinates"])[:, :2]
        g = next((f[k] for k in sorted(f) if k.startswith("snapshot_") and "G0" in f[k]), None)
        if g is None:
            sys.exit(f"{fields_path}: no snapshot holds the G0 field (run with output.fields including \"G0\")")
        g0 = np.asarray(g["G0"])
    return lambda x, y: float(g0[np.argmin((xy[:, 0] - x) ** 2 + (xy[:, 1] - y) ** 2)])


def variant_row(d, lo, hi):
    with open(os.path.join(d, "summary.json")) as fh:
        s = json.load(fh)
    rows = list(pdlab_io.history_rows(os.path.join(d, "history.csv")))
    col = lambda name: np.array([float(r[name]) if r[name] != "" else 0.0 for r in rows])  # noqa: E731
    tips = sorted({m.group(1) for name in rows[0] for m in [re.match(r"(crack\d+_tip\d+)_growth$", name)] if m})
    t = col("time")
    if not tips:
        sys.exit(f"{d}: history.csv has no crack tips (the experiment has no [[crack]])")
    with open(os.path.join(d, "config.resolved.toml"), "rb") as fh:  # the run's resolved configuration
        cfg = tomllib.load(fh)
    h, dx, m = cfg["geometry"]["thickness"], s["grid"]["dx"], round(s["horizon"] / s["grid"]["dx"])
    # Critical energy never breaks a bond of zero micromodulus (the conical kernel at |xi| >= d).
    energy_rule = cfg["model"].get("failure") == "critical_energy" and cfg["model"].get("micromodulus") == "conical"
    n_line = lattice_crossing_pairs(m, energy_rule)
    line_energy = lattice_line_energy(m, cfg["model"].get("failure", "critical_stretch"), cfg["model"]["micromodulus"])
    growth = sum(col(p + "_growth") for p in tips)
    w = window_measure(t, growth, col("dissipated"), col("broken_bonds"), lo, hi)
    lead = np.max([col(p + "_growth") for p in tips], axis=0)
    row = {"summary": s, "window": w, "grows": float(t[np.argmax(lead >= dx)]) if lead[-1] >= dx else None}
    if w:
        t_lo, t_hi, da, dd, dn = w
        g0 = g0_lookup(os.path.join(d, "fields.h5"))
        inside = (t >= t_lo) & (t <= t_hi)
        along = [g0(float(rows[k][p + "_x"]), float(rows[k][p + "_y"])) for k in np.nonzero(inside)[0] for p in tips]
        row.update(speed=da / (t_hi - t_lo) / len(tips), G_d=dd / (da * h), G0_path=float(np.mean(along)),
                   band=dn / (da / dx) / n_line, n_line=n_line, line=line_energy)
    return row


def fmt(v, scale=1.0, spec=".1f"):
    return "-" if v is None else format(v * scale, spec)


def table(out, lo, hi):
    """The table of a study's folder (sweep.json), or of one run's folder (summary.json)."""
    if os.path.exists(os.path.join(out, "sweep.json")):
        with open(os.path.join(out, "sweep.json")) as fh:
            idx = json.load(fh)
    else:
        idx = {"variants": [{"variant": os.path.basename(os.path.normpath(out)), "dir": "."}]}
    head = ["variant", "first break [us]", "tip grows [us]", "final length [mm]", "tip [mm]", "angle [deg]",
            "max speed [m/s]", "window [us]", "mean speed in window [m/s]", f"G_d, {lo:g}-{hi:g} of growth [J/m^2]",
            "G0 along path [J/m^2]", "G_d / G0", "one line of bonds / G0", "broken / crossing pairs (crossing per dx)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for v in idx["variants"]:
        r = variant_row(os.path.join(out, v["dir"]), lo, hi)
        c = r["summary"]["crack"]
        tips = "; ".join(f"({k['tip'][0] * 1e3:.2f}, {k['tip'][1] * 1e3:.2f})" for k in c["cracks"] if k["tip"])
        angles = "; ".join(fmt(k["angle"]) for k in c["cracks"])
        ratio = r["G_d"] / r["G0_path"] if r.get("G_d") else None
        win = f"{r['window'][0] * 1e6:.1f}-{r['window'][1] * 1e6:.1f}" if r["window"] else "-"
        cells = [v["variant"], fmt(c["initiation_time"], 1e6, ".2f"), fmt(r["grows"], 1e6, ".0f"),
                 fmt(c["length"], 1e3, ".2f"), tips, angles, fmt(c["max_speed"], 1, ".0f"), win,
                 fmt(r.get("speed"), 1, ".0f"), fmt(r.get("G_d"), 1, ".4g"), fmt(r.get("G0_path"), 1, ".4g"),
                 fmt(ratio, 1, ".2f"), fmt(r.get("line"), 1, ".2f"),
                 f"{fmt(r.get('band'), 1, '.2f')} ({fmt(r.get('n_line'), 1, '.0f')})"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def self_test():
    """The lattice count against the continuum one, and the window measure on a synthetic record."""
    failures = []
    # Continuum: pairs crossing a unit length of line = int_0^d int_z^d 2 arccos(z/xi) xi dxi dz
    # / dx^4 = 2 d^3 / (3 dx^4) (order swapped, int_0^xi arccos(z/xi) dz = xi); per dx: 2 m^3 / 3.
    # The partial-volume weights make the lattice sum converge to it (docs/model.md sec. 2).
    for m in (3, 4, 6, 8):
        got, want = lattice_crossing_pairs(m, False, weighted=True), 2.0 * m ** 3 / 3.0
        if abs(got / want - 1) > 0.02:
            failures.append(f"lattice count at m = {m}: {got:.3f} against the continuum {want:.3f}")
    # m = 4 by hand: offsets (a, b) with b >= 1 and |(a, b)| < 4.5, each b times: 68; |xi| < 4: 36.
    if lattice_crossing_pairs(4, False) != 68 or lattice_crossing_pairs(4, True) != 36:
        got = (lattice_crossing_pairs(4, False), lattice_crossing_pairs(4, True))
        failures.append(f"lattice count at m = 4: {got} against 68 and 36 counted by hand")
    # The conical kernel's c = 0 bonds cannot store w_c: docs/model.md sec. 2a (and
    # tests/test_critical_energy.cpp) give 0.82 G0 at m = 4 and 0.92 G0 at m = 8; the constant
    # kernel holds G0 (within its lattice error).
    for m, want in ((4, 0.82), (8, 0.92)):
        got = lattice_line_energy(m, "critical_energy", "conical")
        if abs(got - want) > 0.005:
            failures.append(f"critical-energy line energy at m = {m}: {got:.4f} G0 against {want} G0")
    if abs(lattice_line_energy(4, "critical_energy", "constant") - 1) > 0.02:
        failures.append("critical-energy line energy, constant kernel, m = 4: not G0 within 2%")
    # Critical stretch: the bonds at s0 hold the continuum's G0 = h c0 s0^2 d^4 M3 as the grid
    # refines (docs/model.md sec. 2); at m = 8 within 2% for both kernels.
    for kernel in KERNELS:
        got = lattice_line_energy(8, "critical_stretch", kernel)
        if abs(got - 1) > 0.02:
            failures.append(f"critical-stretch line energy, {kernel} kernel, m = 8: {got:.4f} G0, not G0 within 2%")
    # A straight crack that dissipates G per unit area while growing at a varying speed, with a
    # dissipation of 5 J before it started (elsewhere in the body, outside the window).
    G, h = 1234.0, 0.009
    t = np.linspace(0.0, 100e-6, 101)
    growth = np.where(t < 20e-6, 0.0, 0.03 * ((t - 20e-6) / 80e-6) ** 2)
    w = window_measure(t, growth, 5.0 + G * h * growth, 7.0 * growth, 0.25, 0.75)
    if w is None or abs(w[3] / (w[2] * h) / G - 1) > 1e-12 or abs(w[4] / w[2] / 7.0 - 1) > 1e-12:
        failures.append(f"window measure on a straight crack: {w} against G = {G}")
    if w is not None and abs(w[2] / 0.015 - 1) > 1e-12:  # half the final growth, 0.03 m
        failures.append(f"window growth {w[2]} against 0.015 m")
    for f in failures:
        print(f"failure_rules self-test: {f}")
    return 1 if failures else 0


def main():
    if sys.argv[1:] == ["--self-test"]:
        sys.exit(self_test())
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out")
    ap.add_argument("--window", nargs=2, type=float, default=[0.25, 0.75], metavar=("LO", "HI"))
    a = ap.parse_args()
    if not 0 <= a.window[0] < a.window[1] <= 1:
        sys.exit(f"{sys.argv[0]}: --window expects 0 <= LO < HI <= 1, got {a.window}")
    print(table(a.out, *a.window))


if __name__ == "__main__":
    main()
