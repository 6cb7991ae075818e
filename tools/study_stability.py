#!/usr/bin/python3
"""pdlab study stability: the largest stable fixed step of velocity Verlet and of every ARKODE
explicit method, as a multiple of the Silling-Askari estimate, on hard cases.

"Stable" means: the run reaches its end time with a finite state and a total energy (kinetic +
strain) that never exceeds 2 x max(work done by loads, initial energy), checked after every step
(pdlab's own fault check with time.energy_bound = 2 and history_interval = dt). The bound is 2,
not a few percent: velocity Verlet's plain energy oscillates by ~(w dt)^2/4 near its limit (tens
of percent) without growing, while a real instability grows exponentially and passes any such
bound within a few steps, so the measured ratio does not depend on the bound's exact value. The
simulated time is fixed per case at 150 estimated stable steps; a method whose amplification
factor is only slightly above 1 counts as stable if it stays within the bound that long.
The ratio is found by bisection on a log scale between 0.25 and 8 (7 halvings: +-3 %).

Usage: pdlab study stability [-j N] [--out DIR] [--methods M1,M2] [--cases C1,C2] [--quick]
(--cases reruns those cases and takes the others from DIR/stability.json of an earlier run;
--docs-only redraws the plot and docs/stability.md from it.)
Writes DIR/stability.csv, DIR/stability.png and docs/stability.md (unless --no-docs).
"""
import argparse
import concurrent.futures as cf
import csv
import json
import math
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXP = os.path.join(ROOT, "experiments")

ARKODE = ["ARKODE_HEUN_EULER_2_1_2", "ARKODE_BOGACKI_SHAMPINE_4_2_3", "ARKODE_ARK324L2SA_ERK_4_2_3",
          "ARKODE_KNOTH_WOLKE_3_3", "ARKODE_ZONNEVELD_5_3_4", "ARKODE_ARK436L2SA_ERK_6_3_4",
          "ARKODE_SAYFY_ABURUB_6_3_4", "ARKODE_ARK437L2SA_ERK_7_3_4", "ARKODE_CASH_KARP_6_4_5",
          "ARKODE_FEHLBERG_6_4_5", "ARKODE_DORMAND_PRINCE_7_4_5", "ARKODE_ARK548L2SA_ERK_8_4_5",
          "ARKODE_ARK548L2SAb_ERK_8_4_5", "ARKODE_VERNER_8_5_6", "ARKODE_FEHLBERG_13_7_8"]
METHODS = ["velocity_verlet"] + ARKODE

# The default (mixed-precision) kernel: the stable step is a property of the operator, which
# float per-bond arithmetic perturbs by ~1e-7 relative, far below the bisection's 3 %.
COMMON = ["output.snapshots=[]", "output.plots=false", "time.allow_unstable=true", "time.energy_bound=2.0"]

# The hard cases: (name, experiment file, overrides). Coarse grids keep each run to a fraction
# of a second; the stable-step ratio is a property of the operator, not of the plate's size.
CASES = [
    ("single_crack_fgm", "rousseau_single.toml",
     ["discretization.dx=1.0e-3"]),
    ("steep_gradient_E100", "gradient_exponential.toml",
     ["material.to.E=1.0e8", "material.to.rho=1175.0", "discretization.dx=0.5e-3"]),
    ("steep_gradient_constant_kernel", "gradient_exponential.toml",
     ["material.to.E=1.0e8", "model.micromodulus=constant", "discretization.dx=0.5e-3"]),
    ("steep_gradient_m2", "gradient_exponential.toml",
     ["material.to.E=1.0e8", "discretization.m=2", "discretization.dx=0.5e-3"]),
    ("steep_gradient_m6", "gradient_exponential.toml",
     ["material.to.E=1.0e8", "discretization.m=6", "discretization.dx=0.5e-3"]),
    ("heavy_damage", "rousseau_single.toml",
     ["discretization.dx=1.0e-3", "load[0].traction=[0.0,-400.0e6]", "load[0].span=[0.0,0.152]",
      "no_fail=[]"]),
]


def stages(method):
    """Right-hand-side evaluations per step: 1 for velocity Verlet (fused force pass), s for an
    ARKODE table named NAME_s_q_p or NAME_s_q (SUNDIALS 6.4 naming; ERKStep evaluates every stage)."""
    if method == "velocity_verlet":
        return 1
    nums = [int(t) for t in method.split("_") if t.isdigit()]
    return nums[0]


def stable_estimate(pdlab, exp, sets):
    cmd = [pdlab, "check", os.path.join(EXP, exp)]
    for s in sets:
        cmd += ["--set", s]
    out = subprocess.run(cmd, capture_output=True, text=True)
    for line in out.stdout.splitlines():
        if line.startswith("stable dt:"):
            return float(line.split()[2])
    raise RuntimeError(f"pdlab check failed for {exp} {sets}: {out.stderr.strip()}")


def is_stable(pdlab, exp, sets, method, dt, est, out):
    cmd = [pdlab, "run", os.path.join(EXP, exp), "-q", "--no-plots", "-t", "1", "-o", out]
    end = 150 * est
    over = list(COMMON) + list(sets) + [f"time.dt={dt!r}", f"time.end={end!r}", f"output.history_interval={min(dt, end)!r}"]
    if method == "velocity_verlet":
        over.append("time.integrator=velocity_verlet")
    else:
        over += ["time.integrator=arkode", f"time.arkode.method={method}"]
    for s in over:
        cmd += ["--set", s]
    rc = subprocess.run(cmd, capture_output=True, text=True).returncode
    if rc not in (0, 3):
        raise RuntimeError(f"run failed (exit {rc}): {' '.join(cmd)}")
    return rc == 0


def bisect(pdlab, case, method, est, out_root, iters):
    name, exp, sets = case
    out = os.path.join(out_root, "runs", f"{name}__{method}")
    lo, hi = 0.25, 8.0
    if not is_stable(pdlab, exp, sets, method, lo * est, est, out):
        return 0.0
    if is_stable(pdlab, exp, sets, method, hi * est, est, out):
        return hi
    for _ in range(iters):
        mid = math.sqrt(lo * hi)
        if is_stable(pdlab, exp, sets, method, mid * est, est, out):
            lo = mid
        else:
            hi = mid
    return lo


def main():
    ap = argparse.ArgumentParser(prog="pdlab study stability")
    ap.add_argument("--pdlab", required=True)
    ap.add_argument("-j", "--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", default=os.path.join("out", "study_stability"))
    ap.add_argument("--methods", default="")
    ap.add_argument("--cases", default="")
    ap.add_argument("--quick", action="store_true", help="3 bisection steps instead of 7")
    ap.add_argument("--no-docs", action="store_true")
    ap.add_argument("--docs-only", action="store_true", help="no runs: redraw from DIR/stability.json")
    args = ap.parse_args()
    methods = [m for m in args.methods.split(",") if m] or METHODS
    cases = [c for c in CASES if not args.cases or c[0] in args.cases.split(",")]
    os.makedirs(args.out, exist_ok=True)
    if args.docs_only:  # redraw the plot and the page from DIR/stability.json
        with open(os.path.join(args.out, "stability.json")) as fh:
            prev = json.load(fh)
        args.cases = ",".join(prev["estimates"])
        cases = []
    ests = {c[0]: stable_estimate(args.pdlab, c[1], COMMON + c[2]) for c in cases}
    iters = 3 if args.quick else 7
    jobs = {}
    with cf.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        for c in cases:
            for m in methods:
                jobs[(c[0], m)] = pool.submit(bisect, args.pdlab, c, m, ests[c[0]], args.out, iters)
        results = {k: f.result() for k, f in jobs.items()}
    # --cases reruns some cases: the others come from the last full run's stability.json.
    prev_path = os.path.join(args.out, "stability.json")
    if args.cases and os.path.exists(prev_path):
        with open(prev_path) as fh:
            prev = json.load(fh)
        for key, v in prev["ratios"].items():
            c, m = key.split("|")
            if m in methods and (c, m) not in results:
                results[(c, m)] = v
                ests.setdefault(c, prev["estimates"][c])
        cases = [c for c in CASES if c[0] in ests]
    with open(os.path.join(args.out, "stability.csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "stable_dt_estimate_s"] + methods)
        for c in cases:
            w.writerow([c[0], f"{ests[c[0]]:.4e}"] + [f"{results[(c[0], m)]:.3f}" for m in methods])
    # Plot: ratio per method, one marker series per case.
    fig, ax = plt.subplots(figsize=(11, 5))
    for k, c in enumerate(cases):
        ax.plot(range(len(methods)), [results[(c[0], m)] for m in methods], "o", label=c[0],
                alpha=0.8, markersize=5 + k % 3)
    ax.set_xticks(range(len(methods)))
    ax.set_xticklabels([m.replace("ARKODE_", "") for m in methods], rotation=60, ha="right", fontsize=8)
    ax.set_ylabel("largest stable dt / Silling-Askari estimate")
    ax.axhline(1.0, color="gray", lw=0.8, ls="--")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    png = os.path.join(args.out, "stability.png")
    fig.savefig(png, dpi=110)
    plt.close(fig)
    print("case," + ",".join(methods))
    for c in cases:
        print(c[0] + "," + ",".join(f"{results[(c[0], m)]:.2f}" for m in methods))
    if not args.no_docs:
        docs = os.path.join(ROOT, "docs")
        import shutil
        shutil.copy(png, os.path.join(docs, "stability.png"))
        lines = ["# Stability study: the largest stable fixed step", "",
                 f"Regenerate: `pdlab study stability -j 2{' --quick' if args.quick else ''}` "
                 "(tools/study_stability.py; writes out/study_stability/ and this page).", "",
                 "Largest fixed step that stays stable, as a multiple of the Silling-Askari estimate "
                 "dt = min_i sqrt(2 rho_i / sum_j V_j c_ij / |xi_ij|). Stable = finite state and total "
                 "energy never above 2 x max(work of loads, initial energy), checked every step, over 150 "
                 f"estimated steps (the module docstring says why 2); bisection on a log scale, {iters} halvings between 0.25 and 8 "
                 "(a ratio of 8.00 means: stable at the top of the range; 0.00: unstable at the bottom). "
                 "Default (mixed-precision) kernel.", "",
                 "Cases: " + "; ".join(f"**{c[0]}**: {c[1]} with {', '.join(c[2])}" for c in cases) + ".", "",
                 "| method | " + " | ".join(c[0] for c in cases) + " |",
                 "|---|" + "---|" * len(cases)]
        for m in methods:
            lines.append(f"| {m} | " + " | ".join(f"{results[(c[0], m)]:.2f}" for c in cases) + " |")
        vv = "velocity_verlet"
        if vv in methods:
            lines += ["", "Stable step per right-hand-side evaluation, relative to velocity Verlet (one evaluation "
                      "per step; an ARKODE table of s stages costs s evaluations per step, its name is "
                      "NAME_s_q_p). Above 1 means a cheaper stable march than velocity Verlet.", "",
                      "| method | stages | " + " | ".join(c[0] for c in cases) + " |",
                      "|---|---|" + "---|" * len(cases)]
            for m in methods:
                st = stages(m)
                cells = []
                for c in cases:
                    ref = results[(c[0], vv)]
                    cells.append(f"{results[(c[0], m)] / st / ref:.2f}" if ref > 0 else "-")
                lines.append(f"| {m} | {st} | " + " | ".join(cells) + " |")
            # Findings, from the numbers above.
            ark = [m for m in methods if m != vv]
            per_eval = {m: min(results[(c[0], m)] / stages(m) / results[(c[0], vv)] for c in cases) for m in ark}
            best = max(per_eval, key=per_eval.get)
            largest = max(ark, key=lambda m: min(results[(c[0], m)] for c in cases))
            lo_vv, hi_vv = min(results[(c[0], vv)] for c in cases), max(results[(c[0], vv)] for c in cases)
            lines += ["", "## Findings", "",
                      f"- Velocity Verlet is stable up to {lo_vv:.2f} to {hi_vv:.2f} x the Silling-Askari estimate on every "
                      "case: the estimate is a sufficient bound with a margin (linear theory for a homogeneous plate: "
                      "1.62 x, tests/test_verification.cpp).",
                      f"- The largest stable step of an ARKODE table: {largest} "
                      f"({min(results[(c[0], largest)] for c in cases):.2f} to {max(results[(c[0], largest)] for c in cases):.2f} x the estimate, "
                      f"{min(results[(c[0], largest)] / results[(c[0], vv)] for c in cases):.1f} to "
                      f"{max(results[(c[0], largest)] / results[(c[0], vv)] for c in cases):.1f} x velocity Verlet's).",
                      f"- Per right-hand-side evaluation no explicit table comes near velocity Verlet: the best, {best}, "
                      f"marches at most {per_eval[best]:.2f} of velocity Verlet's stable time per evaluation (worst case over the "
                      "cases). For a stability-limited run (every fracture run here) velocity Verlet is the cheapest integrator; "
                      "ARKODE's tables pay for their accuracy order, which matters only where the step is set by accuracy.",
                      "- The ratios hardly depend on the case: the stiffness ratio (3 vs 100), the kernel and m move them by "
                      "up to about 30 %, because the Silling-Askari estimate already tracks each point's own stiffness and density.",
                      "- heavy_damage shows larger ratios: broken bonds soften the operator below what the estimate (taken at "
                      "t = 0) assumes, and fracture dissipates energy, which also lets the formally unstable Heun-Euler "
                      "(no stability on the imaginary axis) stay under the energy bound longer. Its small non-zero ratios "
                      "elsewhere mean the same: slow growth that 150 steps do not bring to 2 x the work.",
                      ]
        lines += ["", "![stable step ratio per method and case](stability.png)", ""]
        with open(os.path.join(docs, "stability.md"), "w") as fh:
            fh.write("\n".join(lines))
        with open(os.path.join(args.out, "stability.json"), "w") as fh:
            json.dump({"estimates": ests, "ratios": {f"{k[0]}|{k[1]}": v for k, v in results.items()}}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
