#!/usr/bin/python3
"""pdlab reproduce: run every registered study of the paper and write report/index.md (and
report/index.html): per study, what the paper reports, what we get, the figures, run times and
the assumptions made.

Usage (through the CLI): pdlab reproduce [--quick] [-j N] [--force] [--out DIR] [--report DIR]
  --quick   coarse grids (dx = 1 mm on the 152 x 37 mm plate, 0.5 mm on the 50 x 25 mm plate):
            a few minutes here; the full pass runs at the paper's resolution.
  -j N      variants run at once (each with cores / N threads).
  --force   rerun variants whose results are up to date.
Runs under Debian's /usr/bin/python3 (python3-numpy, -h5py, -matplotlib, -markdown).
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
import tomllib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PROG = "pdlab reproduce"  # the command its progress lines name (validate.py runs studies through run_entry too)
EXP = os.path.join(ROOT, "experiments")

# The registry: every study of docs/model.md sec. 11, in the paper's order, with what the paper
# reports (docs/model.md) and the overrides of the quick pass. A study file ([study]) runs all
# its variants; a plain experiment file runs once. `quick_study` replaces a study's sweep for
# the quick pass where the sweep itself is over the grid.
REGISTRY = [
    {
        "file": "rousseau_single_variants.toml",
        "section": "Sec. 5, 6.1, figs. 11-19",
        "paper": "First wave reaches the bottom at ~12 us (experiment 12.5 us); crack initiation "
                 "~76 us (constant kernel), ~83 us (conical), experiment ~85 us; bond models "
                 "differ little.",
        "quick": ["discretization.dx=1.0e-3"],
    },
    {
        "file": "rousseau_double.toml",
        "section": "Sec. 4, 6.2, figs. 6-7, 20-21",
        "paper": "Both cracks run straight at first, then turn toward the centre line; "
                 "snapshots at 178 and 240 us.",
        "quick": ["discretization.dx=1.0e-3"],
    },
    {
        "file": "delta_convergence.toml",
        "section": "Sec. 4.1, fig. 8",
        "paper": "m = 4 with (dx, delta) = (1, 4), (0.75, 3), (0.5, 2), (0.4, 1.6) mm: the same "
                 "path trend; 6006 / 10455 / 23256 / 35908 points.",
        "quick_study": {"key": "discretization.dx", "values": [2.0e-3, 1.5e-3, 1.0e-3],
                        "names": ["dx2.0mm_d8.0mm", "dx1.5mm_d6.0mm", "dx1.0mm_d4.0mm"],
                        "set": ["discretization.m=4"]},
    },
    {
        "file": "m_convergence.toml",
        "section": "Sec. 4.2, fig. 9",
        "paper": "delta = 2 mm, m = 2, 3, 4, 5: paths do not change with m, only sharpen; "
                 "6006 / 13340 / 23256 / 35908 points.",
        "quick_variants": [("m2", ["discretization.dx=2.0e-3", "discretization.m=2"]),
                           ("m3", ["discretization.dx=1.3333333333333333e-3", "discretization.m=3"]),
                           ("m4", ["discretization.dx=1.0e-3", "discretization.m=4"])],
    },
    {
        "file": "dt_convergence.toml",
        "section": "Sec. 4.3, fig. 10",
        "paper": "dt = 0.02, 0.04, 0.06 us: crack paths very similar.",
        "quick": ["discretization.dx=1.0e-3"],
    },
    {
        "file": "gradient_forms.toml",
        "section": "Sec. 6.3, figs. 22-25",
        "paper": "Initiation at 25 us (exponential) vs 62 us (trigonometric); full penetration at "
                 "92 us vs 189 us; deflection grows toward the compliant side.",
        "quick": ["discretization.dx=0.5e-3"],
    },
    {
        "file": "load_width_sensitivity.toml",
        "section": "docs/model.md sec. 10 (assumption)",
        "paper": "Not in the paper: the width of the impacted zone is assumed (10 mm). This study "
                 "shows how wave arrival and crack initiation depend on it.",
        "quick": ["discretization.dx=1.0e-3"],
        # summary.json numbers drawn per variant, with the `value` of these reference.toml checks
        "variant_plot": {"keys": ["probes.bottom.arrival_time", "crack.initiation_time"],
                         "labels": ["wave arrival (bottom probe)", "crack initiation"],
                         "references": ["arrival_experiment", "initiation_experiment"]},
    },
    {
        "file": "failure_rules.toml",
        "section": "Sec. 6.1-6.2 plates; Foster, Silling & Chen 2011 (energy rule)",
        "paper": "Not in the paper, which breaks bonds by critical stretch only: the single- and double-crack "
                 "plates under critical stretch and under critical energy (docs/failure_rules.md; "
                 "tools/failure_rules.py OUT writes its table).",
        "quick": ["discretization.dx=1.0e-3"],
    },
    {
        "file": "rousseau_single_power_law.toml",
        "section": "Sec. 5.2 (linear law, n = 1); power-law profiles of Rousseau & Tippur 2001",
        "paper": "Not in the paper: the single-crack plate with E, rho, K_IC ~ (y/W)^n for n = 0.5, 1, 2 "
                 "(the power_law plugin); n = 1 is the paper's linear plate.",
        "quick": ["discretization.dx=1.0e-3"],
    },
]

# The paper's point counts (docs/model.md sec. 7): (plate L, W, dx, count). The report sets them
# beside the grids this pass ran (summary.json grid and points).
PAPER_POINTS = [
    (0.152, 0.037, 1.0e-3, 6006),
    (0.152, 0.037, 0.75e-3, 10455),
    (0.152, 0.037, 2.0e-3 / 3, 13340),
    (0.152, 0.037, 0.5e-3, 23256),
    (0.152, 0.037, 0.4e-3, 35908),
    (0.050, 0.025, 0.25e-3, 20604),
]
REFERENCE = os.path.join(ROOT, "validation", "reference.toml")


def us(v):
    return "-" if v is None else f"{v * 1e6:.2f}"


def mm(v):
    return "-" if v is None else f"{v * 1e3:.2f}"


def load_toml(path):
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def toml_value(v):
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return repr(v)


def quick_study_file(entry, out):
    """A temporary study file for the quick pass of a study swept over the grid."""
    src = load_toml(os.path.join(EXP, entry["file"]))
    st = src["study"]
    base = os.path.join(EXP, st["base"])
    lines = ["[study]", f"name = {toml_value(st['name'])}", f"title = {toml_value(st.get('title', '') + ' (quick)')}",
             f"base = {toml_value(base)}"]
    if "quick_study" in entry:
        q = entry["quick_study"]
        lines += ["[sweep]", f"key = {toml_value(q['key'])}", f"values = {toml_value(q['values'])}",
                  f"names = {toml_value(q['names'])}", f"set = {toml_value(q['set'])}"]
    else:
        for name, sets in entry["quick_variants"]:
            lines += ["[[variant]]", f"name = {toml_value(name)}", f"set = {toml_value(sets)}"]
    os.makedirs(out, exist_ok=True)
    path = os.path.join(out, "quick_" + entry["file"])
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")
    return path


def run_entry(args, entry, out_root):
    path = os.path.join(EXP, entry["file"])
    doc = load_toml(path)
    is_study = "study" in doc
    name = doc["study"]["name"] if is_study else doc["experiment"]["name"]
    out = os.path.join(out_root, entry.get("dir", name))
    sets = []
    if args.quick:
        if "quick_study" in entry or "quick_variants" in entry:
            path = quick_study_file(entry, out_root)
        sets = entry.get("quick", [])
    cmd = [args.pdlab, "run", path, "-o", out, "-q"]
    if is_study:
        cmd += ["-j", str(args.jobs)]
        if args.force:
            cmd.append("--force")
    for s in sets:
        cmd += ["--set", s]
    print(f"{PROG}: {name} ...", flush=True)
    t0 = time.time()
    rc = subprocess.call(cmd)
    wall = time.time() - t0
    print(f"{PROG}: {name} finished in {wall:.1f} s (exit {rc})", flush=True)
    return {"name": name, "path": path, "out": out, "is_study": is_study, "rc": rc, "wall": wall, "doc": doc,
            "entry": entry}


def variants_of(res):
    """(variant name, summary dict, folder) for a study or a single run."""
    if res["is_study"]:
        idx_path = os.path.join(res["out"], "sweep.json")
        if not os.path.exists(idx_path):
            return []
        with open(idx_path) as fh:
            idx = json.load(fh)
        out = []
        for row in idx["variants"]:
            d = os.path.join(res["out"], row["dir"])
            s = {}
            if os.path.exists(os.path.join(d, "summary.json")):
                with open(os.path.join(d, "summary.json")) as fh:
                    s = json.load(fh)
            out.append((row["variant"], s, d))
        return out
    p = os.path.join(res["out"], "summary.json")
    if not os.path.exists(p):
        return []
    with open(p) as fh:
        return [(res["name"], json.load(fh), res["out"])]


def assumptions_of(res):
    doc = res["doc"]
    if "experiment" in doc:
        return doc["experiment"].get("assumptions", [])
    base = load_toml(os.path.join(EXP, doc["study"]["base"]))
    return doc["study"].get("assumptions", []) + base["experiment"].get("assumptions", [])


def first_arrival(s):
    probes = s.get("probes") or {}
    for p in probes.values():
        return p.get("arrival_time")
    return None


def lookup(obj, key):
    """obj at a dotted key of summary.json ('crack.cracks.0.angle'; integers index lists), or None."""
    for part in key.split("."):
        if isinstance(obj, list) and re.fullmatch(r"-?\d+", part) and -len(obj) <= int(part) < len(obj):
            obj = obj[int(part)]
        elif isinstance(obj, dict) and part in obj:
            obj = obj[part]
        else:
            return None
    return obj


def variant_plot(res, fig_dir):
    """The entry's variant_plot: summary.json numbers (times, in us) of every variant, with the
    values of the named reference.toml checks as horizontal lines. (png, table rows)."""
    spec = res["entry"]["variant_plot"]
    runs = [(name, s) for name, s, _ in variants_of(res) if s]
    if not runs:
        return None, []
    checks = {c["id"]: c for c in load_toml(REFERENCE).get("check", [])}
    rows = [(name, [lookup(s, k) for k in spec["keys"]]) for name, s in runs]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    x = list(range(len(rows)))
    for k, label in enumerate(spec["labels"]):
        ax.plot(x, [r[1][k] * 1e6 if isinstance(r[1][k], (int, float)) else float("nan") for r in rows], "o-", label=label)
    for cid, ls in zip(spec.get("references", []), ("--", ":", "-.")):
        c = checks[cid]
        ax.axhline(c["value"] * 1e6, color="gray", ls=ls, lw=0.8)
        ax.text(x[-1], c["value"] * 1e6 + 1, f"{c['kind']}: {c['quantity']}, {c['value'] * 1e6:g} us", ha="right",
                fontsize=7, color="dimgray")
    ax.set_xticks(x, [r[0] for r in rows], fontsize=8)
    ax.set_xlabel("variant")
    ax.set_ylabel("time [$\\mu$s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    png = os.path.join(fig_dir, "variants_" + res["name"] + ".png")
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png, rows


def grid_table(results):
    """Every grid this pass ran (summary.json), with the paper's count for the same plate and dx."""
    seen = {}
    for res in results:
        for name, s, _ in variants_of(res):
            g = s.get("grid") if s else None
            if g and "nx" in g:  # full grids (a shaped body reports its lattice instead)
                seen.setdefault((round(g["covers"][0], 9), round(g["covers"][1], 9), g["dx"], g["nx"], g["ny"], s["points"]),
                                []).append(f"{res['name']}/{name}" if res["is_study"] else res["name"])
    md = ["## Point counts: the grids of this pass and the paper's", "",
          "Our grid is cell-centred, nx = round(L/dx) by ny = round(W/dx) points (docs/experiment-format.md); "
          "the counts are the runs' own (summary.json `grid`, `points`). The paper's counts equal (nx + 2)(ny + 2): "
          "a node grid with one more row and column on each side.", "",
          "| points cover [mm] | dx [mm] | ours: nx x ny = points | (nx+2)(ny+2) | paper | runs |", "|---|---|---|---|---|---|"]
    for (L, W, dx, nx, ny, pts), runs in sorted(seen.items()):
        paper = next((c for pl, pw, pdx, c in PAPER_POINTS
                      if round(pl / pdx) == nx and round(pw / pdx) == ny and abs(pdx - dx) <= 1e-9 * dx), None)
        plus2 = (nx + 2) * (ny + 2)
        md.append(f"| {L * 1e3:g} x {W * 1e3:g} | {dx * 1e3:.4g} | {nx} x {ny} = {pts} | {plus2} | "
                  f"{'-' if paper is None else paper}{' = ours + ring' if paper == plus2 else ''} | "
                  f"{', '.join(runs[:4])}{f' (+{len(runs) - 4})' if len(runs) > 4 else ''} |")
    return md + [""]


def points_cell(s):
    """A variant's points for the report: with its grid (nx x ny, dx), its lattice (a shaped body)
    or, for points on no lattice (a mesh, a point file), the range of their spacing."""
    g = s.get("grid") if s else None
    if not g:
        return "-"
    if "nx" in g:
        return f"{s['points']} ({g['nx']} x {g['ny']}, {g['dx'] * 1e3:.4g} mm)"
    if g.get("lattice"):
        return f"{s['points']} (lattice {g['lattice'][0]} x {g['lattice'][1]}, {g['dx'] * 1e3:.4g} mm)"
    h = g["spacing"]
    return f"{s['points']} (no lattice, spacing {h['min'] * 1e3:.3g} to {h['max'] * 1e3:.3g} mm)"


def write_report(args, results, report_dir, total_wall):
    fig_root = os.path.join(report_dir, "figures")
    os.makedirs(fig_root, exist_ok=True)
    md = ["# pdlab: reproduction of the paper's studies", "",
          f"Regenerate with `pdlab reproduce{' --quick' if args.quick else ''} -j {args.jobs}` "
          f"({'coarse quick pass' if args.quick else 'full paper resolution'}). "
          f"Total wall time {total_wall:.0f} s on {os.cpu_count()} cores.", "",
          "Paper: *Peridynamic method with the composite weighted bond for FGMs* (ASEM19, 2019); "
          "the model, its sources and its assumptions: `docs/model.md`. Times in us, lengths in mm.", ""]
    md += grid_table(results)
    for res in results:
        name = res["name"]
        title = res["doc"].get("study", res["doc"].get("experiment", {})).get("title", name)
        md += [f"## {name}: {title}", "", f"**Paper** ({res['entry']['section']}): {res['entry']['paper']}", ""]
        rows = variants_of(res)
        md += ["**Ours:**", "", "| variant | points (nx x ny, dx) | steps | arrival | initiation | crack length at end | max tip speed [m/s] | wall [s] | status |",
               "|---|---|---|---|---|---|---|---|---|"]
        for vname, s, _ in rows:
            crack = s.get("crack") or {}
            spd = crack.get("max_speed")
            pts = points_cell(s)
            md.append(f"| {vname} | {pts} | {s.get('steps', '-')} | {us(first_arrival(s))} | "
                      f"{us(crack.get('initiation_time'))} | {mm(crack.get('length'))} | "
                      f"{'-' if spd is None else f'{spd:.0f}'} | {s.get('wall_time_s', 0):.1f} | {s.get('status', 'missing')} |")
        md += ["", f"Run time of the study: {res['wall']:.0f} s (exit code {res['rc']}).", ""]
        fig_dir = os.path.join(fig_root, name)
        os.makedirs(fig_dir, exist_ok=True)
        figs = []
        if res["is_study"]:
            for f in sorted(os.listdir(res["out"])):
                if f.endswith(".png"):
                    shutil.copy(os.path.join(res["out"], f), fig_dir)
                    figs.append(f)
        else:
            for f in sorted(os.listdir(res["out"])):
                if f.endswith(".png") and (f.startswith("damage_") or f.startswith("strain_energy") or f == "crack_history.png"):
                    shutil.copy(os.path.join(res["out"], f), fig_dir)
                    figs.append(f)
        if "variant_plot" in res["entry"]:
            png, _ = variant_plot(res, fig_dir)
            if png:
                figs.insert(0, os.path.basename(png))
        for f in figs:
            md.append(f"![{f}](figures/{name}/{f})")
        md += ["", "**Assumptions** (as the experiment files state them, for their own settings; this pass's "
               "grids and overrides are in the table above):", ""] + [f"- {a}" for a in assumptions_of(res)] + [""]
    text = "\n".join(md) + "\n"
    with open(os.path.join(report_dir, "index.md"), "w") as fh:
        fh.write(text)
    try:
        import markdown
        body = markdown.markdown(text, extensions=["tables"])
        html = ("<!DOCTYPE html><html><head><meta charset='utf-8'><title>pdlab reproduction</title>"
                "<style>body{font-family:sans-serif;max-width:70em;margin:auto;padding:1em}"
                "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px}"
                "img{max-width:100%}</style></head><body>" + body + "</body></html>\n")
        with open(os.path.join(report_dir, "index.html"), "w") as fh:
            fh.write(html)
    except ImportError:
        print("pdlab reproduce: python3-markdown is missing; wrote index.md only", file=sys.stderr)


def main():
    ap = argparse.ArgumentParser(prog="pdlab reproduce", description=__doc__.splitlines()[0])
    ap.add_argument("--pdlab", required=True)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("-j", "--jobs", type=int, default=1)
    ap.add_argument("--force", action="store_true")
    ap.add_argument("--out", default=None, help="run folder (default out/reproduce or out/reproduce_quick)")
    ap.add_argument("--report", default=None, help="report folder (default report/ or report_quick/)")
    ap.add_argument("--only", action="append", default=[], help="run only these studies (names), repeatable")
    args = ap.parse_args()
    out_root = args.out or os.path.join("out", "reproduce_quick" if args.quick else "reproduce")
    report_dir = args.report or ("report_quick" if args.quick else "report")
    os.makedirs(out_root, exist_ok=True)
    os.makedirs(report_dir, exist_ok=True)
    t0 = time.time()
    results = []
    for entry in REGISTRY:
        stem = entry["file"].rsplit(".", 1)[0]
        if args.only and stem not in args.only:
            continue
        results.append(run_entry(args, entry, out_root))
    total = time.time() - t0
    write_report(args, results, report_dir, total)
    bad = [r["name"] for r in results if r["rc"] != 0]
    print(f"pdlab reproduce: {len(results)} studies in {total:.0f} s; report in {report_dir}/index.md"
          + (f"; FAILED: {', '.join(bad)}" if bad else ""))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
