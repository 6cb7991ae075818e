#!/usr/bin/python3
"""pdlab validate: run the studies, compare against validation/reference.toml (the experiment's and
the paper's published values, each with its source, tolerance and reason), print one table
(quantity | reference | source | ours | error | tolerance | verdict) and write a report with the
table, the crack-path comparison, figures and a discussion of every miss.

Usage (through the CLI): pdlab validate [--quick] [--allow-known-misses] [-j N] [--force]
                                        [--out DIR] [--report FILE]
  --quick               coarse grids (tools/reproduce.py's quick overrides): a few minutes.
  --allow-known-misses  checks marked known_miss in reference.toml still print FAIL but do not
                        make the exit code non-zero.
  --out DIR             run folder (default out/validate or out/validate_quick).
  --report FILE         report (default validation/report.md for the full pass,
                        DIR/report.md for --quick); figures go to figures/ beside it.
Exit codes: 0 every check passed (or failed as a known miss with --allow-known-misses),
4 a check failed, 2 reference.toml is wrong, 1 a study could not be run at all.

Nothing here knows a study, a material law or a wave speed: the runs are the ones the checks of
reference.toml name, every measured quantity is read from the run's summary.json (the continuum
arrival time of its probes for the model's own wave speed, the crack paths as polylines, the
tip angles) or history.csv, and every reference value, tolerance and "finest" variant comes
from reference.toml. Runs under Debian's /usr/bin/python3 (python3-numpy, -h5py, -matplotlib).
"""
import argparse
import copy
import hashlib
import math
import os
import re
import sys
import tomllib
import time
import types

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pdlab_io  # noqa: E402  (history.csv, fields.h5)
import reproduce  # noqa: E402  (the study registry, its quick overrides and the runner)

plt = reproduce.plt
ROOT = reproduce.ROOT
REFERENCE = os.path.join(ROOT, "validation", "reference.toml")
EXIT_CHECK_FAILED = 4
EXIT_BAD_REFERENCE = 2

# What validation adds to every run: no per-run pictures (the report draws its own), damage as
# the only field, written once at the end of the run, where the run's crack paths are taken.
COMMON_SETS = ["output.plots=false", 'output.fields=["damage"]']


class ReferenceError(Exception):
    """A wrong reference.toml: the message names the check and the key."""


# ---------------------------------------------------------------------------------------------
# The runs the checks read.

def experiment_files():
    """{study or experiment name: file} of experiments/*.toml."""
    out = {}
    for f in sorted(os.listdir(reproduce.EXP)):
        if f.endswith(".toml"):
            doc = reproduce.load_toml(os.path.join(reproduce.EXP, f))
            head = doc.get("study") or doc.get("experiment") or {}
            if "name" in head:
                out[head["name"]] = f
    return out


def end_time(file, sets):
    """time.end of a run: the last `time.end=` of its overrides, else that of the experiment file
    (or of a study file's base)."""
    for o in reversed(sets):
        if o.startswith("time.end="):
            return float(o.split("=", 1)[1])
    doc = reproduce.load_toml(os.path.join(reproduce.EXP, file))
    if "study" in doc:
        doc = reproduce.load_toml(os.path.join(reproduce.EXP, doc["study"]["base"]))
    return doc["time"]["end"]


def run_key(c, quick):
    """The run a check (or table) reads: its study's name, or for `experiment = FILE` the file's
    stem with a hash of its overrides (`set`, and on --quick `quick_set`)."""
    if "study" in c:
        return c["study"]
    if "experiment" not in c:
        raise ReferenceError(f"{REFERENCE}: check '{c.get('id', '?')}' names neither `study` nor `experiment`")
    sets = dict(c.get("set", {}))
    if quick:
        sets.update(c.get("quick_set", {}))
    items = [f"{k}={reproduce.toml_value(v)}" for k, v in sorted(sets.items())]
    stem = c["experiment"].rsplit(".", 1)[0]
    return stem + ("_" + hashlib.sha1("\n".join(items).encode()).hexdigest()[:8] if items else "")


def plan_runs(ref, quick):
    """{run key: reproduce.run_entry entry with every override}, for each run a check names."""
    files = experiment_files()
    registry = {e["file"]: e for e in reproduce.REGISTRY}
    plan = {}
    for c in ref.get("check", []) + ref.get("table", []):
        if quick and c.get("full_only"):
            continue
        key = run_key(c, quick)
        if key in plan:
            continue
        if "study" in c:
            if c["study"] not in files:
                raise ReferenceError(f"{REFERENCE}: check '{c.get('id', '?')}': study '{c['study']}' is no experiments/*.toml")
            e = copy.deepcopy(registry.get(files[c["study"]], {"file": files[c["study"]]}))
            if not quick:  # the full pass runs the study as its file says
                e.pop("quick_study", None)
                e.pop("quick_variants", None)
                e["quick"] = []
        else:
            if not os.path.exists(os.path.join(reproduce.EXP, c["experiment"])):
                raise ReferenceError(f"{REFERENCE}: check '{c.get('id', '?')}': experiment '{c['experiment']}' is not in experiments/")
            sets = dict(c.get("set", {}), **(c.get("quick_set", {}) if quick else {}))
            e = {"file": c["experiment"], "dir": key, "quick": [f"{k}={reproduce.toml_value(v)}" for k, v in sets.items()]}
        e["quick"] = e.get("quick", []) + COMMON_SETS
        e["quick"].append(f"output.snapshots=[{end_time(e['file'], e['quick'])!r}]")
        plan[key] = e
    return plan


def run_all(args, plan, out_root):
    """Run (or reuse, when up to date) every planned run through reproduce.run_entry."""
    results = {}
    for key, e in plan.items():
        run_args = types.SimpleNamespace(pdlab=args.pdlab, quick=True, jobs=args.jobs, force=args.force)
        res = reproduce.run_entry(run_args, e, out_root)
        res["variants"] = {name: (s, d) for name, s, d in reproduce.variants_of(res)}
        res["order"] = [name for name, _, _ in reproduce.variants_of(res)]
        results[key] = res
    return results


# ---------------------------------------------------------------------------------------------
# Geometry of polylines: comparing the run's crack paths (the paths themselves are the run's,
# summary.json crack.cracks[k].path).

def seg_distance(px, py, a, b):
    ax, ay = a
    bx, by = b
    vx, vy = bx - ax, by - ay
    t = np.clip(((px - ax) * vx + (py - ay) * vy) / max(vx * vx + vy * vy, 1e-30), 0.0, 1.0)
    return np.hypot(px - (ax + t * vx), py - (ay + t * vy))


def arc(P):
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))]) if len(P) > 1 else np.zeros(1)


def resample(P, upto, step=1.0e-4):
    s = arc(P)
    q = np.linspace(0.0, upto, max(2, int(upto / step) + 1))
    return np.column_stack([np.interp(q, s, P[:, 0]), np.interp(q, s, P[:, 1])])


def point_to_polyline(pts, P):
    d = np.full(len(pts), np.inf)
    for a, b in zip(P[:-1], P[1:]):
        d = np.minimum(d, seg_distance(pts[:, 0], pts[:, 1], a, b))
    return d


def path_distance(A, B):
    """(mean, max) distance [m] between two paths over their common length (symmetric)."""
    L = min(arc(A)[-1], arc(B)[-1])
    if L < 1.0e-3:
        return None
    a, b = resample(A, L), resample(B, L)
    d1, d2 = point_to_polyline(a, b), point_to_polyline(b, a)
    return 0.5 * (d1.mean() + d2.mean()), max(d1.max(), d2.max())


def paths_distance(pa, pb):
    """Mean over cracks of the mean distance, max over cracks of the max distance, and the
    (1-based) cracks that did not grow in one of the two (those are left out of the numbers)."""
    ds = [path_distance(A, B) for A, B in zip(pa, pb)]
    ok = [d for d in ds if d is not None]
    missing = [k + 1 for k, d in enumerate(ds) if d is None]
    if not ok:
        return None
    return float(np.mean([d[0] for d in ok])), float(max(d[1] for d in ok)), missing


def missing_note(d):
    return "" if not d[2] else f"; crack {', '.join(map(str, d[2]))} did not grow in one of them"


lookup = reproduce.lookup  # obj at a dotted key of summary.json, or None


# ---------------------------------------------------------------------------------------------
# What the runs measured.

class Data:
    def __init__(self, results):
        self.results = results

    def _variant(self, run, variant):
        res = self.results.get(run)
        if not res:
            return None
        if variant is None:
            variant = res["order"][0] if res["order"] else None
        return res["variants"].get(variant)

    def order(self, run):
        return self.results[run]["order"] if run in self.results else []

    def summary(self, run, variant, before_stop=False):
        """The summary of a completed run; with before_stop also that of a run that stopped early
        (unstable, interrupted): its events up to summary end_time are still observations."""
        v = self._variant(run, variant)
        if not v or not v[0]:
            return None
        return v[0] if v[0].get("status") == "completed" or (before_stop and v[0].get("end_time")) else None

    def status(self, run, variant):
        """Why a variant has no numbers: 'not run', 'unstable', 'failed', ..."""
        if run not in self.results:
            return "not run"
        v = self._variant(run, variant)
        return "not run" if not v else ("run " + v[0].get("status", "missing") if v[0] else "no summary")

    def folder(self, run, variant):
        return self._variant(run, variant)[1]

    def value(self, run, variant, key, before_stop=True):
        s = self.summary(run, variant, before_stop)
        return lookup(s, key) if s else None

    def probe(self, run, variant, name=None):
        """The probe `name` of summary.json (the first one when None)."""
        probes = self.value(run, variant, "probes") or {}
        if name is None:
            return next(iter(probes.values()), None)
        return probes.get(name)

    def arrival(self, run, variant, probe=None):
        return (self.probe(run, variant, probe) or {}).get("arrival_time")

    def continuum(self, run, variant, probe=None):
        """The continuum travel time the run computed for its own wave speed along the probe's path."""
        return (self.probe(run, variant, probe) or {}).get("continuum_arrival_time")

    def initiation(self, run, variant, probe=None):
        return self.value(run, variant, "crack.initiation_time")

    def penetration(self, run, variant, probe=None):
        """First history sample with the crack tip in the last row of points (y >= W - dx)."""
        s = self.summary(run, variant, before_stop=True)
        if not s:
            return None
        top = s["grid"]["covers"][1] - s["grid"]["dx"]
        for row in pdlab_io.history_rows(os.path.join(self.folder(run, variant), "history.csv")):
            if row.get("crack_tip_y") and float(row["crack_tip_y"]) >= top - 1e-9:
                return float(row["time"])
        return None

    def paths(self, run, variant):
        """{'time', 'paths': polyline (n, 2) [m] per crack, 'precracks': (from, to) per crack}."""
        s = self.summary(run, variant)
        cracks = (s or {}).get("crack", {}).get("cracks")
        if not cracks:
            return None
        return {"time": s["crack"]["path_time"],
                "paths": [np.asarray(c["path"], dtype=float).reshape(-1, 2) for c in cracks],
                "precracks": [(np.asarray(c["from"]), np.asarray(c["to"])) for c in cracks]}


# ---------------------------------------------------------------------------------------------
# The checks. Each returns rows; a row's `values` fill the {placeholders} of its explanation.

def fmt_us(v):
    return "-" if v is None else f"{v * 1e6:.2f} us"


def fmt_mm(v):
    return "-" if v is None else f"{v * 1e3:.2f} mm"


def row(check, reference, ours, error, tolerance, passed, note="", **values):
    verdict = "MISSING" if passed is None else ("PASS" if passed else "FAIL")
    return {"id": check["id"], "quantity": check["quantity"], "kind": check["kind"], "source": check["source"],
            "reference": reference, "ours": ours, "error": error, "tolerance": tolerance, "verdict": verdict,
            "known_miss": bool(check.get("known_miss", False)) and verdict != "PASS",
            "informative": bool(check.get("informative", False)),
            "explanation": check.get("explanation", ""), "reason": check.get("reason", ""), "note": note,
            "values": dict(values, ours=ours, reference=reference, error=error, tolerance=tolerance)}


def grid_tolerance(data, check, variant):
    t = check["tolerance"]
    if t == "horizon":
        return data.value(check["run"], variant, "horizon")
    if t == "dx":
        return data.value(check["run"], variant, "grid.dx")
    return t


def absent(data, run, *variants):
    """(what 'ours' says, verdict) for a quantity that is missing: a completed run that never
    showed it fails; a run that did not complete is MISSING."""
    for v in variants:
        st = data.status(run, v)
        if st != "run completed":
            return f"{v or run}: {st}", None
    return "not reached in the run", False


def path_absent(data, run, *variants):
    txt, ok = absent(data, run, *variants)
    return ("no crack grown (< 1 mm)" if ok is False else txt), ok


def stopped_note(data, run, variant):
    """' (run unstable at 108.90 us)' for a run that stopped early, else ''."""
    st = data.status(run, variant)
    s = data.summary(run, variant, before_stop=True)
    return "" if st == "run completed" or not s else f" ({st} at {s['end_time'] * 1e6:.2f} us)"


def check_variants(data, check):
    """The variants a check covers: `variant`, or every variant of the run with variant = "*"."""
    v = check.get("variant")
    return data.order(check["run"]) if v == "*" else [v]


def check_time(data, check):
    """arrival | initiation | penetration against `value`, or (reference = "continuum") against the
    run's own continuum travel time along the probe's path; variant = "*": one row per variant."""
    rows = []
    run, probe = check["run"], check.get("probe")
    for v in check_variants(data, check):
        c = check if check.get("variant") != "*" else dict(check, quantity=f"{check['quantity']}: {v}")
        ours = getattr(data, check["metric"])(run, v, probe)
        ref = data.continuum(run, v, probe) if check.get("reference") == "continuum" else check.get("value")
        tol = check["tolerance"]
        ref_txt = ("continuum " if check.get("reference") == "continuum" else "") + fmt_us(ref)
        if ours is None or ref is None:
            txt, ok = absent(data, run, v)
            if ok is None and data.summary(run, v, before_stop=True):
                txt, ok = "not reached" + stopped_note(data, run, v), None
            rows.append(row(c, ref_txt, txt, "-", fmt_us(tol), ok))
            continue
        err = ours - ref
        rows.append(row(c, ref_txt, fmt_us(ours) + stopped_note(data, run, v), f"{err * 1e6:+.2f} us ({100 * err / ref:+.0f}%)",
                        f"±{tol * 1e6:.2f} us", abs(err) <= tol))
    return rows


def check_sign(data, check):
    metric = check.get("of", "initiation")
    a = getattr(data, metric)(check["run"], check["variant"])
    b = getattr(data, metric)(check["run"], check["other"])
    ref = f"{check['value'] * 1e6:+.0f} us ({'>' if check['metric'] == 'later' else '<'} 0)"
    if a is None or b is None:
        txt, ok = absent(data, check["run"], check["variant"], check["other"])
        return [row(check, ref, txt, "-", "sign only", ok)]
    d = a - b
    ok = d > 0 if check["metric"] == "later" else d < 0
    return [row(check, ref, f"{d * 1e6:+.2f} us", f"{(d - check['value']) * 1e6:+.2f} us", "sign only", ok)]


def check_spread(data, check):
    a = data.initiation(check["run"], check["variant"])
    b = data.initiation(check["run"], check["other"])
    tol = check["tolerance"]
    if a is None or b is None:
        txt, ok = absent(data, check["run"], check["variant"], check["other"])
        return [row(check, "0 us", txt, "-", f"<= {tol * 1e6:.1f} us", ok)]
    d = abs(a - b)
    return [row(check, "0 us (same)", f"{d * 1e6:.2f} us", f"{d * 1e6:.2f} us", f"<= {tol * 1e6:.1f} us", d <= tol)]


def check_path_distance(data, check):
    pa = data.paths(check["run"], check["variant"])
    pb = data.paths(check["run"], check["other"])
    tol = grid_tolerance(data, check, check["variant"])
    d = paths_distance(pa["paths"], pb["paths"]) if pa and pb else None
    if d is None or tol is None:
        txt, ok = path_absent(data, check["run"], check["variant"], check["other"])
        return [row(check, "0 mm (same path)", txt, "-", fmt_mm(tol), ok)]
    return [row(check, "0 mm (same path)", f"mean {d[0] * 1e3:.2f}, max {d[1] * 1e3:.2f} mm" + missing_note(d),
                f"{d[0] * 1e3:.2f} mm", f"mean <= {tol * 1e3:.2f} mm", d[0] <= tol and not d[2])]


def check_straightness(data, check):
    p = data.paths(check["run"], check["variant"])
    tol = grid_tolerance(data, check, check["variant"])
    if not p or tol is None or len(p["paths"][0]) < 2:
        txt, ok = path_absent(data, check["run"], check["variant"])
        return [row(check, "0 mm (straight)", txt, "-", fmt_mm(tol), ok)]
    P = p["paths"][0]
    dev = np.abs(P[1:, 0] - check["line_x"])  # the grown nodes (node 0 is the pre-crack's end)
    L = arc(P)[-1]
    return [row(check, "0 mm (straight)", f"max {dev.max() * 1e3:.2f}, mean {dev.mean() * 1e3:.2f} mm over {L * 1e3:.1f} mm "
                f"at {p['time'] * 1e6:.0f} us", f"{dev.max() * 1e3:.2f} mm", f"max <= {tol * 1e3:.2f} mm", dev.max() <= tol)]


def check_straight_start(data, check):
    p = data.paths(check["run"], check.get("variant"))
    tol = grid_tolerance(data, check, check.get("variant"))
    if not p or tol is None:
        txt, ok = path_absent(data, check["run"], check.get("variant"))
        return [row(check, "0 mm (straight)", txt, "-", fmt_mm(tol), ok)]
    devs = []
    for P, (a, b) in zip(p["paths"], p["precracks"]):
        s = arc(P)
        if s[-1] < check["length"]:
            return [row(check, "0 mm (straight)", f"grown only {s[-1] * 1e3:.1f} mm", "-", fmt_mm(tol), False)]
        Q = resample(P, check["length"])
        devs.append(seg_distance(Q[:, 0], Q[:, 1], a, b + (b - a) * 10).max())  # the pre-crack's line ahead of it
    d = max(devs)
    return [row(check, "0 mm (straight)", f"max {d * 1e3:.2f} mm", f"{d * 1e3:.2f} mm", f"max <= {tol * 1e3:.2f} mm", d <= tol)]


def check_turn(data, check):
    p = data.paths(check["run"], check.get("variant"))
    tol = grid_tolerance(data, check, check.get("variant"))
    ref = f"toward x = {check['centre'] * 1e3:.0f} mm"
    if not p or tol is None:
        txt, ok = path_absent(data, check["run"], check.get("variant"))
        return [row(check, ref, txt, "-", fmt_mm(tol), ok)]
    shifts = [(P[-1, 0] - P[0, 0]) * math.copysign(1.0, check["centre"] - P[0, 0]) for P in p["paths"]]
    s = min(shifts)
    txt = ", ".join(f"{v * 1e3:+.2f}" for v in shifts)
    return [row(check, ref, f"tip shifts {txt} mm at {p['time'] * 1e6:.0f} us", f"min {s * 1e3:+.2f} mm",
                f">= {tol * 1e3:.2f} mm", s >= tol, shifts=txt + " mm")]


def check_reaches(data, check):
    """The crack path `crack` (default 0) comes within `tolerance` of `point` at one of its nodes."""
    p = data.paths(check["run"], check.get("variant"))
    tol = grid_tolerance(data, check, check.get("variant"))
    pt = check["point"]
    ref = f"a node within {fmt_mm(tol)} of ({pt[0] * 1e3:.1f}, {pt[1] * 1e3:.1f}) mm"
    k = check.get("crack", 0)
    if not p or tol is None or len(p["paths"]) <= k:
        txt, ok = path_absent(data, check["run"], check.get("variant"))
        return [row(check, ref, txt, "-", fmt_mm(tol), ok)]
    P = p["paths"][k]
    d = float(np.min(np.hypot(P[:, 0] - pt[0], P[:, 1] - pt[1])))
    return [row(check, ref, f"nearest node {d * 1e3:.2f} mm away at {p['time'] * 1e6:.0f} us", f"{d * 1e3:.2f} mm",
                f"<= {tol * 1e3:.2f} mm", d <= tol)]


def finest_of(check, order, quick):
    """The variant a convergence check compares against: `quick_finest` on --quick, else `finest`."""
    finest = check.get("quick_finest", check.get("finest")) if quick else check.get("finest")
    if finest is None:
        raise ReferenceError(f"{REFERENCE}: check '{check['id']}': `finest` (the variant to compare against) is required")
    if order and finest not in order:
        raise ReferenceError(f"{REFERENCE}: check '{check['id']}': finest = '{finest}' is not a variant of the run "
                             f"({', '.join(order)})")
    return finest


def check_convergence(data, check):
    order = data.order(check["run"])
    if not order:
        return [row(check, "0 mm", "-", "-", "-", None)]
    finest = finest_of(check, order, check["quick"])
    ref_paths = data.paths(check["run"], finest)
    rows, means = [], []
    for v in order:
        if v == finest:
            continue
        c = dict(check, quantity=f"{check['quantity']}: {v} vs {finest}")
        c["tolerance"] = check.get("tolerance_per_variant", check["tolerance"])
        tol = grid_tolerance(data, c, v)
        p = data.paths(check["run"], v)
        d = paths_distance(p["paths"], ref_paths["paths"]) if p and ref_paths else None
        if d is None or tol is None:
            txt, ok = path_absent(data, check["run"], v, finest)
            rows.append(row(c, "0 mm (same path)", txt, "-", fmt_mm(tol), ok))
            means.append(None)
            continue
        means.append(d[0])
        rows.append(row(c, "0 mm (same path)", f"mean {d[0] * 1e3:.2f}, max {d[1] * 1e3:.2f} mm" + missing_note(d),
                        f"{d[0] * 1e3:.2f} mm", f"mean <= {tol * 1e3:.2f} mm", d[0] <= tol and not d[2]))
    got = [m for m in means if m is not None]
    values = {"distances": " / ".join("-" if m is None else f"{m * 1e3:.2f}" for m in means) + " mm",
              "min_distance": f"{min(got) * 1e3:.2f} mm" if got else "-",
              "max_distance": f"{max(got) * 1e3:.2f} mm" if got else "-",
              "finest_dx": fmt_mm(data.value(check["run"], finest, "grid.dx")),
              "finest_horizon": fmt_mm(data.value(check["run"], finest, "horizon"))}
    if check.get("monotone", True) and len(means) > 1:
        c = dict(check, quantity=f"{check['quantity']}: distance shrinks under refinement")
        if None in means:  # a variant without a comparable path: FAIL when every run completed
            ok = False if all(data.status(check["run"], v) == "run completed" for v in order) else None
        else:
            ok = all(a > b for a, b in zip(means[:-1], means[1:]))
        rows.append(row(c, "decreasing", " > ".join("-" if m is None else f"{m * 1e3:.2f}" for m in means) + " mm",
                        "-", "monotone", ok))
    for r in rows:
        r["values"].update(values)
    return rows


def check_arrival_convergence(data, check):
    """|arrival - continuum travel time| of every variant, in the run's order (coarse to fine)."""
    run, probe = check["run"], check.get("probe")
    errs = []
    for v in data.order(run):
        a, t = data.arrival(run, v, probe), data.continuum(run, v, probe)
        errs.append(None if a is None or t is None else abs(a - t))
    ok = None if None in errs or len(errs) < 2 else all(x > y for x, y in zip(errs[:-1], errs[1:]))
    tts = sorted({round(t * 1e8) / 1e8 for t in (data.continuum(run, v, probe) for v in data.order(run)) if t is not None})
    return [row(check, "decreasing (continuum " + ", ".join(fmt_us(t) for t in tts) + ")",
                "|error| " + " > ".join("-" if e is None else f"{e * 1e6:.2f}" for e in errs) + " us", "-", "monotone", ok)]


def format_number(v, unit):
    scale = {"us": 1e6, "mm": 1e3, "ms": 1e3, "%": 1e2}.get(unit, 1.0)
    return f"{v * scale:.4g}" + (f" {unit}" if unit else "")


def check_summary(data, check):
    """Any number of summary.json at a dotted key against `value`, within `tolerance`;
    `unit` (us, mm, m/s, deg, ...) only formats the numbers."""
    run, v, key, unit = check["run"], check.get("variant"), check["key"], check.get("unit", "")
    ours = data.value(run, v, key, before_stop=False)
    ref, tol = check["value"], grid_tolerance(data, check, v)
    if tol is None:  # "horizon" or "dx" of a run that did not complete
        txt, ok = absent(data, run, v)
        return [row(check, format_number(ref, unit), txt, "-", str(check["tolerance"]), ok)]
    tol_txt = f"±{format_number(tol, unit)}"
    if not isinstance(ours, (int, float)) or isinstance(ours, bool):
        txt, ok = absent(data, run, v)
        if ok is False:
            txt = f"{key}: " + ("not in summary.json" if ours is None and data.summary(run, v) and
                                lookup(data.summary(run, v), key) is None else f"{ours!r}, not a number")
        return [row(check, format_number(ref, unit), txt, "-", tol_txt, ok)]
    err = ours - ref
    return [row(check, format_number(ref, unit), format_number(ours, unit), f"{err:+.3g}" if not unit else
                f"{'+' if err >= 0 else '-'}{format_number(abs(err), unit)}", tol_txt, abs(err) <= tol)]


METRICS = {"arrival": check_time, "initiation": check_time, "penetration": check_time, "later": check_sign,
           "earlier": check_sign, "initiation_spread": check_spread, "path_distance": check_path_distance,
           "straightness": check_straightness, "straight_start": check_straight_start, "turn_to_centre": check_turn,
           "reaches": check_reaches, "convergence": check_convergence, "arrival_convergence": check_arrival_convergence,
           "summary": check_summary}
PATH_METRICS = {"path_distance", "straightness", "straight_start", "turn_to_centre", "reaches", "convergence"}
TIME_METRICS = {"arrival", "initiation", "penetration"}
REQUIRED = {"id", "quantity", "kind", "source", "metric", "tolerance", "reason"}


def validate_checks(checks):
    for c in checks:
        missing = sorted(REQUIRED - set(c))
        if missing:
            raise ReferenceError(f"{REFERENCE}: check '{c.get('id', '?')}' lacks {', '.join(missing)}")
        if c["metric"] not in METRICS:
            raise ReferenceError(f"{REFERENCE}: check '{c['id']}': metric '{c['metric']}' is not one of {', '.join(METRICS)}")
        if c["metric"] == "summary" and "key" not in c:
            raise ReferenceError(f"{REFERENCE}: check '{c['id']}': metric 'summary' needs `key` (a dotted path in summary.json)")


def evaluate(data, checks, quick):
    """One or more rows per check. On the coarse grids of --quick a check may carry its own known
    miss (quick_known_miss, quick_explanation): a failure of the coarse grid, not of the model."""
    rows = []
    for check in checks:
        c = dict(check, run=run_key(check, quick), quick=quick)
        if c["run"] not in data.results:
            rows.append(row(c, "-", "not run" + (" (full pass only)" if c.get("full_only") else ""), "-", "-", None))
            continue
        for r in METRICS[c["metric"]](data, c):
            if quick and c.get("quick_known_miss") and r["verdict"] != "PASS" and not r["known_miss"]:
                r["known_miss"], r["explanation"] = True, "(coarse grid of --quick) " + c.get("quick_explanation", "")
            r["run"] = c["run"]
            rows.append(r)
    return rows


# ---------------------------------------------------------------------------------------------
# Explanations with numbers from the run: {name} is a value of the row's check (ours, reference,
# error, tolerance and what the metric adds, e.g. distances), {run:variant:dotted.key|unit} a
# number of a run's summary.json in this pass (variant may be empty: the run's first).

PLACEHOLDER = re.compile(r"\{([A-Za-z0-9_.]+)(?::([A-Za-z0-9_.\-]*):([A-Za-z0-9_.\-]+))?(?:\|([^}]*))?\}")


def fill(text, values, data):
    def one(m):
        name, variant, key, unit = m.group(1), m.group(2), m.group(3), m.group(4) or ""
        if key is None:
            return str(values.get(name, "(not measured)"))
        v = data.value(name, variant or None, key)
        return format_number(v, unit) if isinstance(v, (int, float)) else "(not run in this pass)"
    return PLACEHOLDER.sub(one, text)


def explain(rows, data):
    """Fill each row's explanation with the values of every row of its check."""
    merged = {}
    for r in rows:
        merged.setdefault(r["id"], {}).update(r["values"])
    for r in rows:
        r["explanation"] = fill(r["explanation"], merged[r["id"]], data)


# ---------------------------------------------------------------------------------------------
# Output: the terminal table, the figures, the report.

COLS = ["quantity", "reference", "source", "ours", "error", "tolerance", "verdict"]


def short_source(s):
    return s.split(":")[0]


def print_table(rows):
    cells = [[r[c] if c != "source" else short_source(r[c]) for c in COLS[:-1]]
             + [r["verdict"] + (" (known miss)" if r["known_miss"] else "") + (" (informative)" if r["informative"] else "")]
             for r in rows]
    widths = [min(60, max(len(h), *(len(x[i]) for x in cells))) for i, h in enumerate(COLS)]
    line = " | ".join(h.ljust(w) for h, w in zip(COLS, widths))
    print(line)
    print("-+-".join("-" * w for w in widths))
    for x in cells:
        print(" | ".join(v[:w].ljust(w) for v, w in zip(x, widths)))


LABEL_BOX = dict(boxstyle="round,pad=0.2", fc="white", ec="none", alpha=0.85)  # readable on the jet colour map


def draw_damage(ax, data, run, variant):
    """The damage field of the variant's last snapshot, on the points' own coordinates."""
    folder = data.folder(run, variant)
    snap = pdlab_io.last_snapshot(os.path.join(folder, "fields.h5"), "damage") if folder else None
    if snap is None:
        return None
    img, extent, t = snap
    pdlab_io.draw(ax, img, extent, scale=1e3, cmap="jet", vmin=0, vmax=1)
    return t


def draw_guides(ax, checks):
    """What the checks of a figure compare against: the straight line, the centre line."""
    for c in checks:
        if c["metric"] == "straightness":
            ax.axvline(c["line_x"] * 1e3, color="k", ls="--", lw=1)
            ax.text(c["line_x"] * 1e3 + 0.5, 1.0, f"straight: x = {c['line_x'] * 1e3:g} mm", fontsize=7, bbox=LABEL_BOX)
        if c["metric"] == "turn_to_centre":
            ax.axvline(c["centre"] * 1e3, color="w", lw=1.0, ls=":")
            ax.text(c["centre"] * 1e3 + 0.5, 1.0, "centre line", fontsize=7, color="k", bbox=LABEL_BOX)


def figure_variant(data, run, checks, quick):
    """The variant a run's path figure shows: a check's own variant, else a convergence check's
    finest, else the run's first."""
    order = data.order(run)
    for c in checks:
        if c.get("variant") not in (None, "*"):
            return c["variant"]
    for c in checks:
        if c["metric"] == "convergence":
            return finest_of(c, order, quick)
    return order[0] if order else None


def figure_paths(data, run, checks, quick, fig_dir):
    """Damage of one variant with every crack path of the run, and (for several variants) all
    variants' paths together."""
    order = data.order(run)
    main = figure_variant(data, run, checks, quick)
    p = data.paths(run, main)
    if not p:
        return None
    many = len(order) > 1
    xs = np.concatenate([P[:, 0] for v in order if data.paths(run, v) for P in data.paths(run, v)["paths"]]) * 1e3
    x0, x1 = xs.min() - 12, xs.max() + 12
    covers = data.value(run, main, "grid.covers.1")  # a lattice's; a mesh's or point file's: its bounds
    bounds = data.value(run, main, "grid.bounds")
    height = (covers if covers is not None else bounds[1][1] - bounds[0][1]) * 1e3
    width = max(4.5, 1.2 + 3.4 * (x1 - x0) / height)  # the damage panel drawn to scale, 3.4 in high
    fig, axes = plt.subplots(1, 2 if many else 1, figsize=(width + (4.5 if many else 0), 4.2), squeeze=False,
                             gridspec_kw={"width_ratios": [width, 4.5]} if many else None)
    a1 = axes[0, 0]
    t = draw_damage(a1, data, run, main)
    for P in p["paths"]:
        a1.plot(P[:, 0] * 1e3, P[:, 1] * 1e3, "-o", color="w", ms=2, lw=1.2)
    snap = "" if t is None or abs(t - p["time"]) < 1e-9 else f" (damage at {t * 1e6:.0f} us)"
    name = run if main == run else f"{run}, {main}"
    a1.set_title(f"{name}\ndamage and the run's crack paths (white), t = {p['time'] * 1e6:.0f} us{snap}", fontsize=9)
    draw_guides(a1, checks)
    if many:
        a2 = axes[0, 1]
        for v in order:
            q = data.paths(run, v)
            if q:
                lines = [a2.plot(P[:, 0] * 1e3, P[:, 1] * 1e3, "-")[0] for P in q["paths"]]
                for ln in lines[1:]:
                    ln.set_color(lines[0].get_color())
                lines[0].set_label(v)
        draw_guides(a2, checks)
        a2.set_title(f"crack paths of the {len(order)} variants", fontsize=9)
        a2.set_xlim(xs.min() - 6, xs.max() + 6)
        a2.grid(alpha=0.3)
        a2.legend(fontsize=7)
        a2.set_ylim(a1.get_ylim())
    a1.set_xlim(x0, x1)
    for a in axes[0]:
        a.set_xlabel("x [mm]")
        a.set_ylabel("y [mm]")
    fig.tight_layout()
    png = os.path.join(fig_dir, f"crack_paths_{run}.png")
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def figure_times(data, run, checks, fig_dir):
    """Per time metric of the run's checks: ours per variant, the checks' reference values, and
    for arrival the run's own continuum travel time."""
    metrics = [m for m in ("arrival", "initiation", "penetration") if any(c["metric"] == m for c in checks)]
    order = data.order(run)
    if not metrics or not order:
        return None
    fig, axes = plt.subplots(1, len(metrics), figsize=(5.5 * len(metrics), 4), squeeze=False)
    x = np.arange(len(order))
    styles = ["--", ":", "-.", (0, (5, 1))]
    for ax, m in zip(axes[0], metrics):
        ours = [getattr(data, m)(run, v) for v in order]
        ax.plot(x, [np.nan if a is None else a * 1e6 for a in ours], "o", color="C0", label="ours")
        if m == "arrival":
            cont = [data.continuum(run, v) for v in order]
            ax.plot(x, [np.nan if a is None else a * 1e6 for a in cont], "_", ms=18, color="C2",
                    label="continuum travel time (the run's wave speed)")
        refs = sorted({(c["value"], c["kind"]) for c in checks if c["metric"] == m and "value" in c})
        for k, (val, kind) in enumerate(refs):
            ax.axhline(val * 1e6, color="gray", ls=styles[k % len(styles)], lw=1, label=f"{kind.replace('_', ' ')}: {val * 1e6:g} us")
        ax.set_ylabel(f"{m} [us]")
        ax.set_xticks(x, order, fontsize=8, rotation=15)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(run, fontsize=9)
    fig.tight_layout()
    png = os.path.join(fig_dir, f"times_{run}.png")
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def figures(data, checks, quick, fig_dir):
    by_run = {}
    for c in checks:
        by_run.setdefault(run_key(c, quick), []).append(c)
    out = []
    for run, cs in by_run.items():
        if run not in data.results:
            continue
        if any(c["metric"] in PATH_METRICS for c in cs):
            out.append(figure_paths(data, run, cs, quick, fig_dir))
        if any(c["metric"] in TIME_METRICS for c in cs):
            out.append(figure_times(data, run, cs, fig_dir))
    return [p for p in out if p]


def path_distance_table(data, runs):
    """Every pair of variants within each run whose paths a check compares."""
    lines = []
    for run in runs:
        order = data.order(run)
        if len(order) < 2:
            continue
        lines += [f"**{run}** (mean / max distance in mm over the common length; the runs' paths at their end)", "",
                  "| | " + " | ".join(order) + " |", "|---" * (len(order) + 1) + "|"]
        for a in order:
            cells = []
            for b in order:
                pa, pb = data.paths(run, a), data.paths(run, b)
                d = paths_distance(pa["paths"], pb["paths"]) if pa and pb and a != b else None
                cells.append("-" if d is None else f"{d[0] * 1e3:.2f} / {d[1] * 1e3:.2f}" + ("*" if d[2] else ""))
            lines.append(f"| {a} | " + " | ".join(cells) + " |")
        lengths = []
        for v in order:
            p = data.paths(run, v)
            lengths.append("-" if not p else ", ".join(f"{arc(P)[-1] * 1e3:.1f}" for P in p["paths"]))
        lines += ["", "(* a crack that did not grow in one of the pair is left out.) Grown path length [mm]: " +
                  "; ".join(f"{v} {L}" for v, L in zip(order, lengths)), ""]
    return lines


def tables(data, ref, quick):
    """The informational [[table]]s of reference.toml: summary keys per variant of a run."""
    md = []
    for t in ref.get("table", []):
        run = run_key(t, quick)
        if run not in data.results:
            continue
        cols, units = t["columns"], t.get("units", [""] * len(t["columns"]))
        labels = t.get("labels", cols)
        md += [f"## {t['title']}", "", t.get("text", ""), "", "| variant | " + " | ".join(labels) + " |",
               "|---" * (len(cols) + 1) + "|"]
        for v in data.order(run):
            vals = [data.value(run, v, k) for k in cols]
            md.append(f"| {v} | " + " | ".join("-" if not isinstance(x, (int, float)) else format_number(x, u)
                                                for x, u in zip(vals, units)) + " |")
        md.append("")
    return md


def md_cell(s):
    return str(s).replace("|", "/")


def write_report(args, data, rows, ref, report, wall, fig_paths):
    rel = lambda p: os.path.relpath(p, os.path.dirname(os.path.abspath(report)))  # noqa: E731
    cmd = "pdlab validate" + (" --quick" if args.quick else "") + f" -j {args.jobs}"
    md = ["# pdlab validation report", "",
          f"Regenerate with `OMP_WAIT_POLICY=PASSIVE {cmd}` from the source directory "
          f"({'coarse quick pass' if args.quick else 'full paper resolution'}); "
          f"this pass {wall:.0f} s on {os.cpu_count()} cores (runs that are up to date are reused; the "
          f"{sum(len(r['order']) for r in data.results.values())} runs took "
          f"{sum((v[0] or {}).get('wall_time_s', 0) for r in data.results.values() for v in r['variants'].values()):.0f} s "
          "of stepping in all). References, tolerances and their reasons: "
          "[validation/reference.toml](" + rel(REFERENCE) + ").", "",
          "Kinds: **experiment** (Rousseau & Tippur 2001, as quoted by the paper), **paper_simulation** (the paper's own "
          "PD results), **qualitative** (the paper's described outcomes, made numbers), **verification** (the code "
          "against the model's own continuum limit: does it solve the equations right, independent of the experiment).", ""]
    npass = sum(r["verdict"] == "PASS" for r in rows)
    nkm = sum(r["known_miss"] for r in rows)
    md += [f"**{npass} of {len(rows)} checks pass; {len(rows) - npass} fail, {nkm} of them known misses "
           "(explained below).**", "", "| quantity | reference | source | ours | error | tolerance | verdict |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        v = r["verdict"] + (" (known miss)" if r["known_miss"] else "") + (" (informative)" if r["informative"] else "")
        md.append("| " + " | ".join(md_cell(r[c]) for c in COLS[:-1]) + f" | **{v}** |")
    md += ["", "## Where the model stands", ""]
    for kind, what in (("verification", "the code solves the PD equations right"),
                       ("experiment", "the PD model matches the experiment"),
                       ("paper_simulation", "we reproduce the paper's own PD results"),
                       ("qualitative", "the paper's described outcomes hold")):
        ks = [r for r in rows if r["kind"] == kind]
        if ks:
            md.append(f"- **{kind}** ({what}): {sum(r['verdict'] == 'PASS' for r in ks)} of {len(ks)} pass.")
    md += ["", "## Misses", "", "Every failed row, grouped by its explanation (reference.toml `explanation`, its "
           "numbers filled from this pass's runs); the tolerance's reason is the one stated there before the run.", ""]
    groups = {}
    for r in rows:
        if r["verdict"] != "PASS":
            groups.setdefault(r["explanation"] or "Not yet explained.", []).append(r)
    for why, rs in groups.items():
        for r in rs:
            md.append(f"- **{r['quantity']}** ({r['verdict']}{', known miss' if r['known_miss'] else ''}): ours "
                      f"{r['ours']} against {r['reference']}, tolerance {r['tolerance']} ({r['reason']})")
        md += ["", f"  *Why:* {why}", ""]
    path_ids = {c["id"] for c in ref["check"] if c["metric"] in PATH_METRICS}
    path_runs = list(dict.fromkeys(r["run"] for r in rows if r["id"] in path_ids and r.get("run")))
    md += ["", "## Crack paths, quantitatively", "",
           "Each path is the run's own polyline (summary.json `crack.cracks[k].path`, written at the end of the run; "
           "its definition: docs/output.md). Two paths are compared over their common length: the mean and the "
           "maximum of the point-to-polyline distance, both ways.", ""]
    md += path_distance_table(data, path_runs)
    md += ["## Figures", ""]
    for p in fig_paths:
        md += [f"![{os.path.basename(p)}]({rel(p)})", ""]
    md += tables(data, ref, args.quick)
    md += ["## Runs", "", "| run | variants | points | stepping wall time of the runs [s] | this pass [s] | exit |",
           "|---|---|---|---|---|---|"]
    for key, res in data.results.items():
        run_s = sum((v[0] or {}).get("wall_time_s", 0) for v in res["variants"].values())
        pts = sorted({(v[0] or {}).get("points") for v in res["variants"].values()} - {None})
        md.append(f"| {key} | {len(res['order'])} | {', '.join(map(str, pts)) or '-'} | {run_s:.0f} | {res['wall']:.0f} | {res['rc']} |")
    with open(report, "w") as fh:
        fh.write("\n".join(md) + "\n")


def main():
    ap = argparse.ArgumentParser(prog="pdlab validate", description=__doc__.splitlines()[0])
    ap.add_argument("--pdlab", required=True)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--allow-known-misses", action="store_true")
    ap.add_argument("-j", "--jobs", type=int, default=1)
    ap.add_argument("--force", action="store_true")
    ap.add_argument("--out", default=None)
    ap.add_argument("--report", default=None)
    args = ap.parse_args()
    reproduce.PROG = ap.prog
    out_root = args.out or os.path.join("out", "validate_quick" if args.quick else "validate")
    report = args.report or (os.path.join(out_root, "report.md") if args.quick
                             else os.path.join(ROOT, "validation", "report.md"))
    try:
        ref = reproduce.load_toml(REFERENCE)
    except tomllib.TOMLDecodeError as e:
        print(f"pdlab validate: {REFERENCE}: not valid TOML: {e}", file=sys.stderr)
        return EXIT_BAD_REFERENCE
    checks = ref.get("check", [])
    try:
        validate_checks(checks)
        plan = plan_runs(ref, args.quick)
        for c in checks:  # a convergence check's finest variant must be named before anything runs
            if c["metric"] == "convergence":
                finest_of(c, [], args.quick)
    except ReferenceError as e:
        print(f"pdlab validate: {e}", file=sys.stderr)
        return EXIT_BAD_REFERENCE
    os.makedirs(out_root, exist_ok=True)
    fig_dir = os.path.join(os.path.dirname(os.path.abspath(report)), "figures")
    os.makedirs(fig_dir, exist_ok=True)

    t0 = time.time()
    results = run_all(args, plan, out_root)
    data = Data(results)
    try:
        rows = evaluate(data, checks, args.quick)
    except ReferenceError as e:
        print(f"pdlab validate: {e}", file=sys.stderr)
        return EXIT_BAD_REFERENCE
    explain(rows, data)
    wall = time.time() - t0
    figs = figures(data, checks, args.quick, fig_dir)
    write_report(args, data, rows, ref, report, wall, figs)
    print()
    print_table(rows)
    failed = [r for r in rows if r["verdict"] != "PASS"]
    blocking = [r for r in failed if not (args.allow_known_misses and r["known_miss"]) and not r["informative"]]
    print(f"\npdlab validate: {len(rows) - len(failed)} of {len(rows)} checks pass, {len(failed)} fail "
          f"({sum(r['known_miss'] for r in failed)} known misses); report {report}")
    if any(r["rc"] not in (0, 3) for r in results.values()) and not any(r["variants"] for r in results.values()):
        return 1
    return EXIT_CHECK_FAILED if blocking else 0


if __name__ == "__main__":
    sys.exit(main())
