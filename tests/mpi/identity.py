#!/usr/bin/env python3
"""test_mpi: a run over 1, 2, 3 and 4 MPI ranks (mpirun --oversubscribe) gives bit for bit the
results of the plain one-process run: summary.json's numbers, history.csv, fields.h5's datasets
and attributes, fields.xmf, and the broken flag of every bond (mpi_broken_flags).

usage: identity.py PDLAB MPI_BROKEN_FLAGS MPIRUN EXPERIMENT WORKDIR [--ranks 1,2,3,4] [KEY=VALUE ...]
(KEY=VALUE: settings of the experiment, as pdlab run --set takes them, for every run)
"""
import json
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

# Keys of summary.json that measure the run, not its results, or say how it was run.
RUN_KEYS = {"setup_time_s", "wall_time_s", "model_time_s", "bond_updates_per_s", "threads", "ranks",
            "points_per_rank", "mpi"}


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if r.returncode != 0:
        sys.exit(f"FAIL: {' '.join(cmd)} exited {r.returncode}\n{r.stdout}\n{r.stderr}")


def h5_items(path):
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            attrs = {k: np.asarray(v).tobytes() for k, v in obj.attrs.items()}
            data = obj[()].tobytes() if isinstance(obj, h5py.Dataset) else None
            out[name] = (data, attrs)
        f.visititems(visit)
        out["/"] = (None, {k: np.asarray(v).tobytes() for k, v in f.attrs.items()})
    return out


def compare(ref, other, ranks, flags=True, ignore=()):
    """What differs between the runs in folders ref and other (ranks: other's rank count); summary
    keys in `ignore` are not compared."""
    failures = []
    rs, os_ = (json.load(open(os.path.join(d, "summary.json"))) for d in (ref, other))
    for k in sorted(set(rs) | set(os_)):
        if k not in RUN_KEYS and k not in ignore and rs.get(k) != os_.get(k):
            failures.append(f"summary.json[{k}]: {rs.get(k)!r} != {os_.get(k)!r}")
    if os_["ranks"] != ranks or len(os_["points_per_rank"]) != ranks or sum(os_["points_per_rank"]) != rs["points"]:
        failures.append(f"ranks / points_per_rank: {os_['ranks']}, {os_['points_per_rank']}")
    for name in ("history.csv", "fields.xmf") + (("broken.bin",) if flags else ()):
        a, b = (open(os.path.join(d, name), "rb").read() for d in (ref, other))
        if a != b:
            failures.append(f"{name} differs")
    ha, hb = h5_items(os.path.join(ref, "fields.h5")), h5_items(os.path.join(other, "fields.h5"))
    if set(ha) != set(hb):
        failures.append(f"fields.h5 objects: {sorted(ha)} != {sorted(hb)}")
    for name in sorted(set(ha) & set(hb)):
        if ha[name] != hb[name]:
            failures.append(f"fields.h5 /{name} differs")
    return failures


def main():
    pdlab, flags, mpirun, experiment, work = sys.argv[1:6]
    rest = sys.argv[6:]
    counts = (1, 2, 3, 4)
    if rest[:1] == ["--ranks"]:
        counts, rest = tuple(int(n) for n in rest[1].split(",")), rest[2:]
    sets = [a for kv in rest for a in ("--set", kv)]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    env_cmd = [mpirun, "--oversubscribe", "--allow-run-as-root", "-x", "OMP_NUM_THREADS=1"]
    ref = os.path.join(work, "plain")
    run([pdlab, "run", "-q", "--no-plots", experiment, "-o", ref + "_pdlab"] + sets)
    run([flags, experiment, ref] + rest)
    failures = compare(ref, ref + "_pdlab", 1, flags=False)  # the helper's run is pdlab run's
    broken = json.load(open(os.path.join(ref, "summary.json")))["broken_bonds"]
    if broken == 0:
        failures.append("no bond broke: the test would not check the broken flags across ranks")
    for n in counts:
        d = os.path.join(work, f"np{n}")
        run(env_cmd + ["-np", str(n), pdlab, "run", "-q", "--no-plots", experiment, "-o", d + "_pdlab"] + sets)
        run(env_cmd + ["-np", str(n), flags, experiment, d] + rest)
        failures += [f"{n} ranks: {f}" for f in compare(ref, d, n)]
        failures += [f"{n} ranks (pdlab run): {f}" for f in compare(ref, d + "_pdlab", n, flags=False)]
    if failures:
        sys.exit("FAIL:\n  " + "\n  ".join(failures))
    print(f"ok: {', '.join(map(str, counts))} ranks bit for bit the plain run ({broken} bonds broken"
          f"{', with ' + ' '.join(rest) if rest else ''})")


if __name__ == "__main__":
    main()
