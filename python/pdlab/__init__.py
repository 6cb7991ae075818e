"""pdlab from Python: run experiments and studies in this process, post-process their results
as numpy arrays, and write gradient laws and bond rules in Python (docs/python.md).

    exp = pdlab.Experiment("experiments/rousseau_single.toml", set={"discretization.dx": 1e-3})
    info = exp.check()            # resolved configuration, counts, stable step, cost estimate
    res = exp.run(threads=2)      # nothing written to disk unless out="DIR"
    res.summary, res.history["crack_length"], res.field("damage", 100e-6)
    table = pdlab.sweep(exp, {"material.gradient": ["linear", "exponential"]}, jobs=2)
"""
import itertools
import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path



def _openmp_loaded():
    try:
        with open("/proc/self/maps") as fh:
            return "libgomp" in fh.read()
    except OSError:
        return False


# Idle OpenMP threads sleep instead of spinning, as for the pdlab command (main.cpp): spinning
# threads of one job steal the cores of the other on a shared machine. libgomp reads this when it
# loads, so it is set before the compiled module is imported; if another module loaded libgomp
# first (Debian's PIL does, and matplotlib imports PIL), it is too late, and runs on two threads
# of a busy 2-core machine were measured 3-5 times slower: say so once.
if "OMP_WAIT_POLICY" not in os.environ:
    if _openmp_loaded():
        import warnings
        warnings.warn("pdlab: OpenMP (libgomp) was loaded by another module before pdlab (matplotlib through PIL, "
                      "for one), so its idle threads spin: runs on several threads can be several times slower on a "
                      "busy machine; import pdlab first, or set OMP_WAIT_POLICY=PASSIVE in the environment",
                      RuntimeWarning, stacklevel=2)
    os.environ["OMP_WAIT_POLICY"] = "PASSIVE"

from . import _pdlab  # noqa: E402
from ._errors import Error, InputError, InterruptedError, RunError, UnstableError, for_run  # noqa: E402,A004
from ._plugins import bond_rule, gradient_law  # noqa: E402
from ._plugins import code_text as _plugin_code  # noqa: E402
from ._result import Result, load  # noqa: E402
from ._toml import literal, overrides as _overrides  # noqa: E402

MaterialProps = _pdlab.MaterialProps
Progress = _pdlab.Progress
__version__ = _pdlab.__version__
__all__ = ["Experiment", "Result", "sweep", "load", "gradient_law", "bond_rule", "plugins", "load_plugins",
           "data_dir", "Error", "InputError", "UnstableError", "InterruptedError", "RunError", "MaterialProps",
           "Progress"]


def data_dir():
    """The folder with experiments/, tools/ and validation/: PDLAB_SOURCE_DIR if set, else the
    source tree of the build this module belongs to, else PREFIX/share/pdlab of an installed one."""
    env = os.environ.get("PDLAB_SOURCE_DIR")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    try:
        if here.samefile(_pdlab.BUILD_PACKAGE_DIR):
            return Path(_pdlab.SOURCE_DIR)
    except OSError:
        pass
    return (here / _pdlab.PACKAGE_TO_DATA).resolve()


def _find_file(file):
    """`file` as given when it exists; else, if relative, under data_dir() or its experiments/."""
    p = Path(file)
    if p.exists() or p.is_absolute():
        return str(file)
    for cand in (data_dir() / p, data_dir() / "experiments" / p, data_dir() / "experiments" / (str(p) + ".toml")):
        if cand.exists():
            return str(cand)
    return str(file)  # load_experiment names it in its error


def plugins():
    """Every registered plugin's name, by family (as `pdlab list` shows them)."""
    return _pdlab.plugin_names()


def load_plugins(*files):
    """Load C++ plugin libraries (.so files or folders of them), as `pdlab run --plugin`."""
    _pdlab.load_plugins([str(f) for f in files])


class Experiment:
    """An experiment file with overrides, read and checked (bad input raises pdlab.InputError).

    file: the TOML file (relative to the current folder; else found under data_dir(), e.g.
    "rousseau_single" or "experiments/rousseau_single.toml"). set: overrides, a dict
    {"dotted.key": value} (or a list of "key=value" strings, as --set takes them)."""

    def __init__(self, file, set=None):  # noqa: A002 (the contract's name)
        self.file = _find_file(file)
        self.overrides = _overrides(set)
        self._config = _pdlab.load_experiment(self.file, self.overrides)

    @property
    def name(self):
        return self._config.name

    @property
    def title(self):
        return self._config.title

    @property
    def toml(self):
        """The resolved configuration as TOML text (what pdlab check prints)."""
        return self._config.toml

    @property
    def config(self):
        """The resolved configuration as a dict."""
        return tomllib.loads(self._config.toml)

    def with_set(self, set):  # noqa: A002
        """A new Experiment of the same file with these overrides added."""
        return Experiment(self.file, self.overrides + _overrides(set))

    def check(self, threads=None):
        """What a run would do, as pdlab check prints it: the resolved configuration
        ("configuration", a dict, and "configuration_toml"), points, bonds, grid, horizon,
        stable_dt, dt, steps, estimated_seconds on `threads` (default: all) threads.
        A dt above the stable estimate raises pdlab.InputError, as the run would."""
        d = self._config.check(int(threads or 0))
        d["name"] = self.name
        d["configuration"] = tomllib.loads(d["configuration_toml"])
        return d

    def run(self, threads=None, progress=None, out=None, *, keep=True, plots=False, checkpoint_interval=None):
        """Run in this process (the GIL released while it steps) and return a Result.

        threads: OpenMP threads (default: all cores). progress: None (quiet), True (the command
        line's progress lines on stderr) or a function called with a pdlab.Progress every 1% of
        simulated time; an exception it raises stops the run and is raised again. out: None
        writes nothing to disk; a folder gets what pdlab run -o writes (keep=True keeps the
        results in memory too; plots=True draws the pictures). Ctrl-C stops the run cleanly, as
        SIGINT stops pdlab run, and raises pdlab.InterruptedError; an unstable run raises
        pdlab.UnstableError; each carries the partial Result as `.result`."""
        out_dir = "" if out is None else str(out)
        raw = self._config.run(int(threads or 0), progress, out_dir, bool(keep),
                               -1.0 if checkpoint_interval is None else float(checkpoint_interval))
        res = Result._from_raw(raw, out=out_dir or None)
        if raw["exit_code"] != 0:
            raise for_run(raw["exit_code"], res.summary.get("message", res.status), result=res)
        if plots and out_dir:
            script = data_dir() / "tools" / "plot_fields.py"
            subprocess.run(["/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable,
                            str(script), out_dir, "--quiet"], check=False)
        return res

    def __repr__(self):
        extra = f", set={self.overrides!r}" if self.overrides else ""
        return f"pdlab.Experiment({self.file!r}{extra})"


def _short(v):
    """A value as it appears in a variant's name (the study files' rule, study.cpp)."""
    out = re.sub(r"[^A-Za-z0-9._-]+", "_", literal(v)).strip("_")
    return out or "value"


def _variants(grid):
    """[(name, {key: value})]: the Cartesian product of a dict of value lists (the first key
    varies slowest), or a list of dicts, one variant each."""
    if isinstance(grid, dict):
        keys = list(grid)
        combos = [dict(zip(keys, vals)) for vals in itertools.product(*(list(grid[k]) for k in keys))]
    else:
        combos = [dict(c) for c in grid]
    named = [("__".join(f"{k.rsplit('.', 1)[-1]}_{_short(v)}" for k, v in c.items()) or "base", c) for c in combos]
    names = [n for n, _ in named]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"two variants would share the folder name {dup[0]}; give distinct values")
    return named


# sweep.json's columns, in the order sweep.csv has them (study.cpp)
_INDEX_COLUMNS = ["status", "skipped", "points", "steps", "wall_time_s", "arrival_time", "initiation_time",
                  "crack_length", "crack_max_speed", "broken_bonds", "overrides"]


def sweep(base, grid, jobs=1, *, set=None, out=None, name=None, force=False, quiet=True):  # noqa: A002
    """Run every variant of `base` (an Experiment or an experiment file) that `grid` names, in
    this process, `jobs` at a time, each into OUT/<variant>/ as pdlab run STUDY.toml does: a
    variant whose results are up to date (same resolved configuration, same code, Python
    plugins included, completed) is skipped unless force=True. Writes OUT/sweep.json and
    OUT/sweep.csv (OUT: `out`, default out/<name>, name default <experiment>_sweep).

    grid: {"dotted.key": [values], ...} (every combination) or a list of {key: value} dicts.
    Returns one row per variant (a pandas DataFrame when pandas is installed, else a list of
    dicts): variant, the swept keys, status, skipped, points, steps, wall_time_s, arrival_time,
    initiation_time, crack_length, crack_max_speed, broken_bonds, overrides, out. A variant that
    fails or goes unstable is a row with that status; bad input raises pdlab.InputError before
    anything runs, and Ctrl-C stops the sweep with pdlab.InterruptedError."""
    exp = base if isinstance(base, Experiment) else Experiment(base)
    if set is not None:
        exp = exp.with_set(set)
    variants = _variants(grid)
    name = name or f"{exp.name}_sweep"
    out_dir = Path(out) if out is not None else Path("out") / name
    spec = [(vname, exp.overrides + _overrides(vals)) for vname, vals in variants]
    _, interrupted = _pdlab.run_sweep(name, exp.file, spec, str(out_dir), int(jobs), bool(force), bool(quiet),
                                      _plugin_code())
    with open(out_dir / "sweep.json") as fh:
        index = {row["variant"]: row for row in json.load(fh)["variants"]}
    rows = []
    for vname, vals in variants:
        r = index[vname]
        row = {"variant": vname, **vals}
        row.update({k: r.get(k) for k in _INDEX_COLUMNS})
        row["out"] = str(out_dir / r["dir"])
        rows.append(row)
    table = rows
    try:
        import pandas as pd
        table = pd.DataFrame(rows)
    except ImportError:
        pass
    if interrupted:
        raise InterruptedError(f"sweep {name} interrupted; the variants that completed are in {out_dir}", result=table)
    return table
