#!/usr/bin/python3
"""The table of docs/poisson_ratio.md from a run of experiments/poisson_ratio.toml.

Usage: /usr/bin/python3 tools/poisson_ratio_table.py [OUT]   (OUT: the study's folder, default out/poisson_ratio)

Per variant, from its summary.json and history.csv:
  arrival      probes.bottom.arrival_time (0.1 m/s at the bottom edge under the impact)
  continuum    probes.bottom.continuum_arrival_time (the model's own long-wave P speed through E(y), rho(y))
  initiation   crack.initiation_time
  growth       the crack tip's growth by the end [mm]
  max speed    crack.max_speed (least-squares tip speed, pdlab's crack tracker)
  mean speed   growth / (time the tip reached its final position - initiation)
  path to BB   mean and max distance between this variant's crack path (summary.json) and the
               bond-based baseline's over their common length (both directions averaged: the
               definition of tools/validate.py's path_distance, on the tracker's paths)
"""
import csv
import json
import os
import sys
import tomllib

import numpy as np


def arc(P):
    d = np.hypot(*np.diff(P, axis=0).T)
    return np.concatenate([[0.0], np.cumsum(d)])


def resample(P, L, n=200):
    s = arc(P)
    t = np.linspace(0.0, L, n)
    return np.column_stack([np.interp(t, s, P[:, 0]), np.interp(t, s, P[:, 1])])


def to_polyline(pts, P):
    best = np.full(len(pts), np.inf)
    for a, b in zip(P[:-1], P[1:]):
        ab = b - a
        den = max(float(ab @ ab), 1e-30)
        t = np.clip(((pts - a) @ ab) / den, 0.0, 1.0)
        best = np.minimum(best, np.hypot(*(pts - (a + t[:, None] * ab)).T))
    return best


def path_distance(A, B):
    L = min(arc(A)[-1], arc(B)[-1])
    if L < 1.0e-3:
        return None
    a, b = resample(A, L), resample(B, L)
    d1, d2 = to_polyline(a, b), to_polyline(b, a)
    return 0.5 * (d1.mean() + d2.mean()), max(d1.max(), d2.max())


def mean_speed(folder, t0):
    rows = list(csv.DictReader(open(os.path.join(folder, "history.csv"))))
    g = np.array([float(r["crack0_tip0_growth [m]"]) for r in rows])
    t = np.array([float(r["time [s]"]) for r in rows])
    if t0 is None or g[-1] <= 0:
        return None
    t_end = t[np.argmax(g >= g[-1])]
    return g[-1] / (t_end - t0) if t_end > t0 else None


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join("out", "poisson_ratio")
    sweep = json.load(open(os.path.join(out, "sweep.json")))
    names = [v["dir"] for v in sweep["variants"]]
    runs = {n: json.load(open(os.path.join(out, n, "summary.json"))) for n in names}
    base = np.array(runs["bond_based"]["crack"]["cracks"][0]["path"])
    print("| variant | model | nu | plane | arrival [us] | continuum [us] | initiation [us] | growth [mm] "
          "| max speed [m/s] | mean speed [m/s] | path to bond-based, mean / max [mm] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for n in names:
        s = runs[n]
        cfg = tomllib.load(open(os.path.join(out, n, "config.resolved.toml"), "rb"))
        model = s["rhs"]
        sb = cfg.get("model", {}).get("state_based", {})
        nu = sb.get("nu", 1.0 / 3.0) if model == "state_based" else 1.0 / 3.0
        plane = sb.get("plane", "stress") if model == "state_based" else "stress"
        p = s["probes"]["bottom"]
        c = s["crack"]
        tip = c["cracks"][0]["tips"][0]
        P = np.array(c["cracks"][0]["path"])
        d = path_distance(P, base)
        ms = mean_speed(os.path.join(out, n), c.get("initiation_time"))
        print(f"| {n} | {model} | {nu:.4g} | {plane} | {p['arrival_time'] * 1e6:.2f} | {p['continuum_arrival_time'] * 1e6:.2f} "
              f"| {c['initiation_time'] * 1e6:.2f} | {tip['growth'] * 1e3:.2f} | {c['max_speed']:.0f} "
              f"| {ms:.0f} | " + (f"{d[0] * 1e3:.2f} / {d[1] * 1e3:.2f}" if d else "-") + " |")


if __name__ == "__main__":
    main()
