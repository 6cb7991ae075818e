#!/usr/bin/env python3
"""test_mpi_study: a study file under mpirun (docs/scaling.md, "Studies across ranks") gives the
plain one-process study's results. tests/data/mpi_study.toml (three variants) runs plainly (each
variant its own pdlab process) and with mpirun --oversubscribe -np 2, 4 and 5: the exit code,
sweep.json and sweep.csv (less the wall times), and every variant's folder (summary.json's
numbers, history.csv, fields.xmf, every fields.h5 dataset and attribute) are the plain study's;
summary.json's `ranks` and `points_per_rank` are those of the variant's group as the rule gives
it (groups of consecutive ranks, sizes differing by at most one, variant k on group k mod G, a
variant that cannot be decomposed on its group's first rank alone); a variant refused at set-up
on a group of two ranks is recorded as one process records it; -j is refused under mpirun.

usage: study.py PDLAB MPIRUN STUDY WORKDIR PLUGIN   (PLUGIN: the walkthrough plugin library)
"""
import csv
import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from identity import RUN_KEYS, h5_items  # noqa: E402

ALONE = {"symplectic_euler"}  # variants of mpi_study.toml that cannot be decomposed (the plugin's integrator)
FILES = ("history.csv", "fields.xmf", "fields.h5", "summary.json")


def run(cmd, expect):
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if r.returncode != expect:
        sys.exit(f"FAIL: {' '.join(cmd)} exited {r.returncode}, expected {expect}\n{r.stdout}\n{r.stderr}")
    return r


def group_sizes(ranks, variants):
    """The rule, written out independently of the code: min(N, V) groups, the first N mod G one larger."""
    groups = min(ranks, variants)
    return [ranks // groups + (1 if g < ranks % groups else 0) for g in range(groups)]


def compare_variant(ref, other, ranks):
    failures = []
    present = [f for f in FILES if os.path.exists(os.path.join(ref, f))]
    if [f for f in FILES if os.path.exists(os.path.join(other, f))] != present:
        return [f"files {present} in the plain run, not the same here"]
    if "summary.json" not in present:
        return failures
    rs, os_ = (json.load(open(os.path.join(d, "summary.json"))) for d in (ref, other))
    for k in sorted(set(rs) | set(os_)):
        if k not in RUN_KEYS and rs.get(k) != os_.get(k):
            failures.append(f"summary.json[{k}]: {rs.get(k)!r} != {os_.get(k)!r}")
    if os_["ranks"] != ranks or len(os_["points_per_rank"]) != ranks or sum(os_["points_per_rank"]) != rs["points"]:
        failures.append(f"ranks {os_['ranks']}, points_per_rank {os_['points_per_rank']}: expected {ranks} ranks")
    for name in ("history.csv", "fields.xmf"):
        if name in present and open(os.path.join(ref, name), "rb").read() != open(os.path.join(other, name), "rb").read():
            failures.append(f"{name} differs")
    if "fields.h5" in present and h5_items(os.path.join(ref, "fields.h5")) != h5_items(os.path.join(other, "fields.h5")):
        failures.append("fields.h5 differs")
    return failures


def index_rows(out):
    idx = json.load(open(os.path.join(out, "sweep.json")))
    for row in idx["variants"]:
        row.pop("wall_time_s")
    with open(os.path.join(out, "sweep.csv")) as f:
        table = [dict(r, wall_time_s=None) for r in csv.DictReader(f)]
    return idx, table


def check_ranks(ref, out, ranks):
    idx_ref, csv_ref = index_rows(ref)
    idx, table = index_rows(out)
    failures = [] if (idx, table) == (idx_ref, csv_ref) else ["sweep.json / sweep.csv differ from the plain study's"]
    names = [row["variant"] for row in idx_ref["variants"]]
    sizes = group_sizes(ranks, len(names))
    for k, name in enumerate(names):
        expected = 1 if name in ALONE else sizes[k % len(sizes)]
        failures += [f"{name}: {f}" for f in compare_variant(os.path.join(ref, name), os.path.join(out, name), expected)]
        if not os.path.exists(os.path.join(out, name + ".log")):
            failures.append(f"{name}.log missing")
    return failures


def main():
    pdlab, mpirun, study, work, plugin = sys.argv[1:6]
    os.environ["PDLAB_PLUGIN_PATH"] = plugin  # the plain study's children and every rank load it
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    mpi = [mpirun, "--oversubscribe", "--allow-run-as-root", "-x", "OMP_NUM_THREADS=1", "-x", "PDLAB_PLUGIN_PATH"]
    ref = os.path.join(work, "plain")
    run([pdlab, "run", "-q", "--no-plots", "-t", "1", study, "-o", ref], 3)  # unstable's exit code, the worst
    statuses = [r["status"] for r in json.load(open(os.path.join(ref, "sweep.json")))["variants"]]
    if statuses != ["completed", "completed", "unstable"]:
        sys.exit(f"FAIL: the plain study's statuses are {statuses}: the test would not check what it means to")
    failures = []
    for n in (2, 4, 5):
        run(mpi + ["-np", str(n), pdlab, "run", "-q", "--no-plots", study, "-o", os.path.join(work, f"np{n}")], 3)
        failures += [f"{n} ranks: {f}" for f in check_ranks(ref, os.path.join(work, f"np{n}"), n)]
    # Bad input found at set-up (a step above the stable estimate) on the group of ranks 0-1, and
    # in the other groups: recorded as the plain study records it, the other groups run on.
    bad = ["--set", "time.dt=1.0e-6"]
    run([pdlab, "run", "-q", "--no-plots", "-t", "1", study, "-o", ref + "_bad"] + bad, 3)
    run(mpi + ["-np", "4", pdlab, "run", "-q", "--no-plots", study, "-o", os.path.join(work, "np4_bad")] + bad, 3)
    statuses = [r["status"] for r in index_rows(ref + "_bad")[0]["variants"]]
    if statuses != ["failed", "failed", "unstable"]:
        failures.append(f"the plain study with {bad}: statuses {statuses}, expected failed, failed, unstable")
    if index_rows(ref + "_bad") != index_rows(os.path.join(work, "np4_bad")):
        failures.append(f"4 ranks with {bad}: sweep.json / sweep.csv differ from the plain study's")
    r = run(mpi + ["-np", "2", pdlab, "run", "-q", "--no-plots", "-j", "2", study, "-o", os.path.join(work, "j2")], 2)
    ours = [line for line in r.stderr.splitlines() if line.startswith("pdlab:")]
    if len(ours) != 1 or not ours[0].startswith("pdlab: error: run: -j 2"):
        failures.append(f"-j under mpirun: expected one line naming -j (from rank 0), got {ours!r}")
    if failures:
        sys.exit("FAIL:\n  " + "\n  ".join(failures))
    print("ok: the study on 2, 4 and 5 ranks gives the plain study's index and every variant's results")


if __name__ == "__main__":
    main()
