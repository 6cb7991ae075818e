#!/usr/bin/python3
"""pdlab study work-precision: error against cost (wall time, right-hand-side evaluations).

Time integration (each run's error against the finest run of its problem):
  wave   an undamaged elastic wave: rousseau_single with fracture off, dx = 1 mm, m = 3, up to
         20 us (the impact front has crossed about 2/3 of the plate's width), precision
         "double" (mixed precision stalls near 1e-8 relative). Error: L2 norm of the displacement
         field at 20 us, relative to the reference's, against ARKODE Verner 8(5)6 at dt = 10 ns.
  crack  rousseau_single at paper resolution (dx = 0.5 mm, m = 4), default (mixed) precision, to
         125 us. Errors: crack initiation time and crack-tip position at 125 us against velocity
         Verlet at dt = 10 ns.
  Methods: velocity Verlet at several dt; ARKODE tables at several fixed dt; ARKODE adaptive at
  several rtol (atol = rtol x 1e-6 m, displacements are micrometres).
Space (experiments/delta_convergence.toml and m_convergence.toml, rousseau_double): crack path
  distance to the finest grid (mean over the path, mm; validate.py's path extraction from the
  damage field at 240 us) and wave arrival time at the bottom probe, against cost.

Usage: pdlab study work-precision [-j N] [--quick] [--only wave,crack,space] [--out DIR]
Writes docs/work_precision/{time_wave,time_crack,space}.csv and .png (or DIR). Runs are kept in
out/work_precision/ and reused when their summary exists (--force reruns).
"""
import argparse
import concurrent.futures as cf
import csv
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import validate  # noqa: E402  (crack paths from fields.h5)

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import h5py  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXP = os.path.join(ROOT, "experiments")
US = 1e-6

VV = "velocity_verlet"
HE = "ARKODE_HEUN_EULER_2_1_2"
BS = "ARKODE_BOGACKI_SHAMPINE_4_2_3"
DP = "ARKODE_DORMAND_PRINCE_7_4_5"
VE = "ARKODE_VERNER_8_5_6"


def method_sets(method, dt, adaptive=None):
    """--set overrides of one integrator configuration."""
    s = [f"time.dt={dt:.6e}"]
    if method == VV:
        return s + ["time.integrator=velocity_verlet"]
    s += ["time.integrator=arkode", f"time.arkode.method={method}"]
    if adaptive is not None:
        s += ["time.arkode.adaptive=true", f"time.arkode.rtol={adaptive:g}", f"time.arkode.atol={adaptive * 1e-6:g}"]
    return s


# (label, method, dt [s], rtol or None)
def wave_runs(quick):
    dts = [0.2, 0.1, 0.05, 0.025] if not quick else [0.2, 0.1]
    runs = [("vv", VV, dt * US, None) for dt in dts + ([0.0125] if not quick else [])]
    for m in (HE, BS, DP):
        runs += [(m, m, dt * US, None) for dt in dts]
    for m in (BS, DP):
        runs += [(m + "_adaptive", m, 0.1 * US, tol) for tol in ([1e-3, 1e-4, 1e-5, 1e-6] if not quick else [1e-3, 1e-5])]
    return runs, ("ref", VE, 0.01 * US, None)


def crack_runs(quick):
    dts = [0.16, 0.08, 0.04, 0.02] if not quick else [0.16, 0.08]
    runs = [("vv", VV, dt * US, None) for dt in dts]
    runs += [(BS, BS, dt * US, None) for dt in ([0.16, 0.08, 0.04] if not quick else [0.16])]
    runs += [(DP + "_adaptive", DP, 0.04 * US, tol) for tol in ([1e-3, 1e-4] if not quick else [1e-3])]
    return runs, ("ref", VV, 0.01 * US if not quick else 0.04 * US, None)


WAVE_BASE = ["model.fracture=false", "discretization.dx=1.0e-3", "discretization.m=3",
             'model.bond_based.precision="double"', "time.end=20.0e-6", "output.snapshots=[20.0e-6]",
             'output.fields=["displacement"]', "output.history_interval=1.0e-6", "output.plots=false"]
CRACK_BASE = ["time.end=125.0e-6", "output.snapshots=[]", "output.history_interval=4.0e-6", "output.plots=false"]


def run(pdlab, exp, sets, out, threads, force):
    """Runs pdlab once (unless its summary exists); returns the summary with wall_s (process)."""
    summ = os.path.join(out, "summary.json")
    if not force and os.path.exists(summ):
        with open(summ) as f:
            s = json.load(f)
        if s.get("status") == "completed" and "process_wall_s" in s:
            return s
    cmd = [pdlab, "run", exp, "-o", out, "-q", "--no-plots", "-t", str(threads)]
    for x in sets:
        cmd += ["--set", x]
    env = dict(os.environ, OMP_WAIT_POLICY=os.environ.get("OMP_WAIT_POLICY", "PASSIVE"))
    t0 = time.monotonic()
    p = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    wall = time.monotonic() - t0
    if not os.path.exists(summ):
        raise RuntimeError(f"{' '.join(cmd)} failed: {p.stderr.strip()}")
    with open(summ) as f:
        s = json.load(f)
    s["process_wall_s"] = wall
    with open(summ, "w") as f:
        json.dump(s, f, indent=2)
    return s


def final_displacement(out):
    with h5py.File(os.path.join(out, "fields.h5"), "r") as f:
        snaps = sorted((float(f[n].attrs["time"]), n) for n in f if n.startswith("snapshot_"))
        return np.asarray(f[snaps[-1][1]]["displacement"])


def run_all(pdlab, jobs, items, force):
    """items: (key, exp, sets, out). Returns {key: summary}."""
    res = {}
    with cf.ThreadPoolExecutor(max_workers=jobs) as ex:
        fut = {ex.submit(run, pdlab, e, s, o, 1 if jobs > 1 else 2, force): k for k, e, s, o in items}
        for f in cf.as_completed(fut):
            res[fut[f]] = f.result()
            print(f"  {fut[f]}: {res[fut[f]]['process_wall_s']:.1f} s", flush=True)
    return res


def label_of(lab, method, dt, tol):
    name = "velocity Verlet" if method == VV else method.replace("ARKODE_", "").lower()
    return f"{name} {'rtol %g' % tol if tol else 'dt %.4g us' % (dt / US)}"


def time_study(kind, pdlab, root, out_docs, jobs, quick, force):
    runs, ref = wave_runs(quick) if kind == "wave" else crack_runs(quick)
    base = WAVE_BASE if kind == "wave" else CRACK_BASE
    exp = os.path.join(EXP, "rousseau_single.toml")
    key = lambda r: f"{r[0]}_{r[2] / US:.4g}us" + (f"_rtol{r[3]:g}" if r[3] else "")  # noqa: E731
    items = [(key(r), exp, base + method_sets(r[1], r[2], r[3]), os.path.join(root, kind, key(r))) for r in [ref] + runs]
    print(f"work-precision {kind}: {len(items)} runs", flush=True)
    res = run_all(pdlab, jobs, items, force)
    rows = []
    R = res[key(ref)]
    if kind == "wave":
        uref = final_displacement(os.path.join(root, kind, key(ref)))
        nref = np.linalg.norm(uref)
    for r in runs:
        s = res[key(r)]
        row = {"method": r[1], "adaptive": r[3] is not None, "dt_s": r[2], "rtol": r[3] or "",
               "wall_s": s["process_wall_s"], "stepping_s": s["wall_time_s"], "rhs_evaluations": s["rhs_evaluations"],
               "steps": s["steps"], "label": label_of(*r)}
        if kind == "wave":
            u = final_displacement(os.path.join(root, kind, key(r)))
            row["l2_error_rel"] = float(np.linalg.norm(u - uref) / nref)
        else:
            ti, tr = s["crack"]["initiation_time"], R["crack"]["initiation_time"]
            row["initiation_s"] = ti
            row["initiation_error_s"] = abs(ti - tr) if ti is not None and tr is not None else ""
            tip, rtip = s["crack"]["tip"], R["crack"]["tip"]
            row["tip_y_m"] = tip[1] if tip else ""
            row["tip_error_m"] = math.hypot(tip[0] - rtip[0], tip[1] - rtip[1]) if tip and rtip else ""
        rows.append(row)
    ref_row = {"reference": label_of(*ref), "ref_wall_s": R["process_wall_s"], "ref_rhs": R["rhs_evaluations"]}
    if kind == "crack":
        ref_row["ref_initiation_s"] = R["crack"]["initiation_time"]
        ref_row["ref_tip"] = R["crack"]["tip"]
    write_csv(os.path.join(out_docs, f"time_{kind}.csv"), rows, ref_row)
    plot_time(kind, rows, ref_row, os.path.join(out_docs, f"time_{kind}.png"))
    return rows


def write_csv(path, rows, meta):
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as f:
        f.write("# " + json.dumps(meta) + "\n")
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    print(f"  wrote {os.path.relpath(path, ROOT)}")


def groups(rows):
    g = {}
    for r in rows:
        name = ("velocity Verlet" if r["method"] == VV else r["method"].replace("ARKODE_", "").lower()) + \
               (" adaptive" if r["adaptive"] else " fixed dt" if r["method"] != VV else "")
        g.setdefault(name, []).append(r)
    return g


def plot_time(kind, rows, meta, path):
    errs = [("l2_error_rel", "relative L2 error of u at 20 us")] if kind == "wave" else \
        [("initiation_error_s", "|initiation time error| [s]"), ("tip_error_m", "crack-tip position error at 125 us [m]")]
    fig, axes = plt.subplots(len(errs), 2, figsize=(11, 4.2 * len(errs)), squeeze=False)
    for i, (ek, elab) in enumerate(errs):
        for j, (ck, clab) in enumerate([("wall_s", "wall time [s] (pdlab run, 2 threads or 1 per job)"),
                                        ("rhs_evaluations", "right-hand-side evaluations")]):
            ax = axes[i][j]
            for name, rs in groups(rows).items():
                pts = [(r[ck], r[ek]) for r in rs if r[ek] != "" and r[ek] is not None]
                floor = 1e-9 if kind == "wave" else (0.5e-8 if ek == "initiation_error_s" else 0.5e-4)
                pts = [(c, max(e, floor)) for c, e in pts]
                if pts:
                    pts.sort()
                    ax.loglog(*zip(*pts), "o-", label=name)
            ax.set_xlabel(clab)
            ax.set_ylabel(elab)
            ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=7)
    title = ("undamaged elastic wave (rousseau_single, fracture off, dx 1 mm, m 3, double)" if kind == "wave"
             else "rousseau_single (dx 0.5 mm, m 4, mixed precision); zero errors drawn at the floor")
    fig.suptitle(f"work-precision, time integration: {title}\nreference: {meta['reference']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"  wrote {os.path.relpath(path, ROOT)}")


def read_study(path):
    import tomllib  # noqa: F401  (python 3.11)
    with open(path, "rb") as f:
        return tomllib.load(f)


def space_study(pdlab, root, out_docs, jobs, quick, force):
    rows = []
    for study in ("delta_convergence", "m_convergence"):
        doc = read_study(os.path.join(EXP, study + ".toml"))
        base = os.path.join(EXP, doc["study"]["base"])
        with open(base, "rb") as f:
            import tomllib
            bdoc = tomllib.load(f)
        cracks = [{"from": c["from"], "to": c["to"]} for c in bdoc.get("crack", [])]
        variants = []
        if "sweep" in doc:
            sw = doc["sweep"]
            for v, n in zip(sw["values"], sw["names"]):
                variants.append((n, [f"{sw['key']}={v!r}"] + sw.get("set", [])))
        else:
            variants = [(v["name"], v["set"]) for v in doc["variant"]]
        if quick:
            variants = variants[:3]
        end = bdoc["time"]["end"]
        common = [f"output.snapshots=[{end!r}]", 'output.fields=["damage"]', "output.plots=false"]
        items = [(f"{study}/{n}", base, s + common, os.path.join(root, "space", study, n)) for n, s in variants]
        print(f"work-precision space, {study}: {len(items)} runs", flush=True)
        res = run_all(pdlab, jobs, items, force)
        paths = {n: validate.extract_paths(os.path.join(root, "space", study, n), cracks, 0.35) for n, _ in variants}
        finest = variants[-1][0]
        for n, s in variants:
            sm = res[f"{study}/{n}"]
            d = validate.paths_distance(paths[n]["paths"], paths[finest]["paths"]) if n != finest else None
            arr = sm["probes"].get("bottom", {}).get("arrival_time") if sm.get("probes") else None
            farr = res[f"{study}/{finest}"]["probes"].get("bottom", {}).get("arrival_time")
            rows.append({"study": study, "variant": n, "points": sm["points"], "directed_bonds": sm["directed_bonds"],
                         "dx_m": sm["grid"]["dx"], "horizon_m": sm["horizon"], "wall_s": sm["process_wall_s"],
                         "rhs_evaluations": sm["rhs_evaluations"],
                         "bond_updates": sm["rhs_evaluations"] * sm["directed_bonds"],
                         "path_distance_mean_m": d[0] if d else "", "path_distance_max_m": d[1] if d else "",
                         "arrival_s": arr if arr is not None else "",
                         "arrival_error_s": abs(arr - farr) if arr is not None and farr is not None and n != finest else "",
                         "initiation_s": sm["crack"]["initiation_time"] if sm["crack"]["initiation_time"] else ""})
    write_csv(os.path.join(out_docs, "space.csv"), rows, {"reference": "the finest grid of each study"})
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for study, mk in (("delta_convergence", "o-"), ("m_convergence", "s-")):
        rs = [r for r in rows if r["study"] == study]
        for ax, ek, lab in ((axes[0], "path_distance_mean_m", "mean crack-path distance to the finest grid [m]"),
                            (axes[1], "arrival_error_s", "|wave arrival time - finest| [s]")):
            pts = [(r["wall_s"], max(r[ek], 1e-9 if ek == "arrival_error_s" else 1e-6)) for r in rs if r[ek] != ""]
            if pts:
                ax.loglog(*zip(*sorted(pts)), mk, label=study)
                for r in rs:
                    if r[ek] != "":
                        ax.annotate(r["variant"], (r["wall_s"], max(r[ek], 1e-9 if ek == "arrival_error_s" else 1e-6)),
                                    fontsize=6)
            ax.set_xlabel("wall time [s] (pdlab run)")
            ax.set_ylabel(lab)
            ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("work-precision, space: rousseau_double, delta and m convergence (zero errors at the floor)", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(out_docs, "space.png"), dpi=110)
    plt.close(fig)
    print(f"  wrote {os.path.relpath(os.path.join(out_docs, 'space.png'), ROOT)}")
    return rows


def main(argv):
    ap = argparse.ArgumentParser(prog="pdlab study work-precision", description=__doc__.split("\n")[0])
    ap.add_argument("--pdlab", required=True, help="the pdlab executable (pdlab study passes it)")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="runs at once, 1 thread each (1: one run on 2 threads)")
    ap.add_argument("--quick", action="store_true", help="fewer, coarser runs (a smoke test)")
    ap.add_argument("--only", default="wave,crack,space", help="comma list of wave, crack, space")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "work_precision"), help="CSV and PNG folder")
    ap.add_argument("--runs", default=os.path.join("out", "work_precision"), help="run folders")
    ap.add_argument("--force", action="store_true", help="rerun even where a summary exists")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    t0 = time.monotonic()
    for part in a.only.split(","):
        if part in ("wave", "crack"):
            time_study(part, a.pdlab, a.runs, a.out, a.jobs, a.quick, a.force)
        elif part == "space":
            space_study(a.pdlab, a.runs, a.out, a.jobs, a.quick, a.force)
        else:
            sys.exit(f"pdlab study work-precision: unknown part '{part}' (expected wave, crack, space)")
    print(f"work-precision: done in {time.monotonic() - t0:.0f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
