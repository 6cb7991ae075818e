"""A run's results as numpy arrays: from a run in this process, or read back from a run folder."""
import csv
import json
import math
import os
import re

import numpy as np

_UNIT = re.compile(r"^(.*?)\s*\[([^\]]*)\]$")


class Result:
    """What a run gives: `summary` (summary.json as a dict), `history` (a numpy array per column
    of history.csv, NaN where the file's cell is empty), `history_units`, `coordinates` ((n, 2)
    point positions [m]), `spacing` ((n,) each point's spacing h [m]: dx on a lattice), `area`
    ((n,) each point's area [m^2]; None for a lattice run read back from its folder, whose
    fields.h5 holds no areas), `on_lattice`, `snapshot_times` and `field(name, t)`; `out` is the
    run folder or None."""

    def __init__(self, summary, history, history_units, coordinates, snapshots, out=None, spacing=None, area=None):
        self.summary = summary
        self.history = history
        self.history_units = history_units
        self.coordinates = coordinates
        self._snapshots = snapshots  # [(t, {field: array})]
        self.out = out
        self.spacing = spacing
        self.area = area

    @classmethod
    def _from_raw(cls, raw, out=None):
        cols = list(raw["history_columns"])
        rows = raw["history"]
        history = {c: np.ascontiguousarray(rows[:, k]) for k, c in enumerate(cols)}
        spacing, area = raw.get("spacing"), raw.get("area")
        return cls(raw["summary"], history, dict(zip(cols, raw["history_units"])), raw["coordinates"],
                   [(t, dict(f)) for t, f in raw["snapshots"]], out,
                   spacing=spacing if spacing is not None and len(spacing) else None,
                   area=area if area is not None and len(area) else None)

    @property
    def on_lattice(self):
        """False for a body whose points lie on no lattice (a mesh, a point file: summary.json's
        grid.lattice is null), True otherwise."""
        grid = self.summary.get("grid")
        return not (isinstance(grid, dict) and "lattice" in grid and grid["lattice"] is None)

    @property
    def status(self):
        """"completed", "unstable", "interrupted" or "failed" (summary.json's status)."""
        return self.summary.get("status", "failed")

    @property
    def x(self):
        return self.coordinates[:, 0]

    @property
    def y(self):
        return self.coordinates[:, 1]

    @property
    def snapshot_times(self):
        """The times [s] of the snapshots kept, in order (a numpy array)."""
        return np.array([t for t, _ in self._snapshots])

    @property
    def fields(self):
        """The names of the fields in the snapshots."""
        return sorted(self._snapshots[0][1]) if self._snapshots else []

    def field(self, name, t=None):
        """The field `name` at the snapshot nearest to time t [s] (the last one if t is None):
        an array of n values (scalars) or (n, 3) (vectors, z = 0), as in fields.h5."""
        if not self._snapshots:
            raise KeyError(f"no snapshots in this result (output.snapshots and output.fields choose them)")
        if t is None:
            k = len(self._snapshots) - 1
        else:
            times = self.snapshot_times
            k = int(np.argmin(np.abs(times - t)))
            gaps = np.diff(times)
            tol = 0.5 * (gaps.min() if len(gaps) else max(abs(times[0]), 1e-300))
            if abs(times[k] - t) > tol + 1e-12 * abs(t):
                raise ValueError(f"no snapshot near t = {t:g} s; snapshots at {', '.join(f'{x:g}' for x in times)} s")
        fields = self._snapshots[k][1]
        if name not in fields:
            raise KeyError(f"no field '{name}' in the snapshots; they hold {', '.join(sorted(fields))}")
        return fields[name]

    def history_frame(self):
        """history as a pandas DataFrame (pandas needed)."""
        import pandas as pd
        return pd.DataFrame(self.history)

    def __repr__(self):
        s = self.summary
        return (f"<pdlab.Result {s.get('experiment', '?')}: {self.status}, {s.get('points', '?')} points, "
                f"{s.get('steps', '?')} steps, {len(self._snapshots)} snapshots{', in ' + str(self.out) if self.out else ''}>")


def _history(path):
    if not os.path.exists(path):
        return {}, {}
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = [[float(c) if c != "" else math.nan for c in r] for r in reader]
    names, units = [], {}
    for h in header:
        m = _UNIT.match(h)
        name = m.group(1) if m else h
        names.append(name)
        units[name] = m.group(2) if m else ""
    arr = np.array(rows, dtype=float).reshape(len(rows), len(names))
    return {n: np.ascontiguousarray(arr[:, k]) for k, n in enumerate(names)}, units


def _fields(path):
    """(coordinates, snapshots, spacing, area) of a fields.h5: a point set on no lattice has its
    /spacing and /area; on a lattice every point's spacing is dx and the file holds no areas."""
    if not os.path.exists(path):
        return np.zeros((0, 2)), [], None, None
    import h5py
    with h5py.File(path, "r") as f:
        coords = np.array(f["coordinates"])
        groups = sorted(g for g in f if g.startswith("snapshot_"))
        snaps = [(float(f[g].attrs["time"]), {k: np.array(f[g][k]) for k in f[g]}) for g in groups]
        if "spacing" in f:
            spacing, area = np.array(f["spacing"]), np.array(f["area"])
        else:
            spacing, area = np.full(len(coords), float(f.attrs["dx"])), None
    return coords, snaps, spacing, area


def load(out):
    """The Result of the run written to folder `out` (summary.json, history.csv, fields.h5)."""
    with open(os.path.join(out, "summary.json")) as fh:
        summary = json.load(fh)
    history, units = _history(os.path.join(out, "history.csv"))
    coords, snaps, spacing, area = _fields(os.path.join(out, "fields.h5"))
    return Result(summary, history, units, coords, snaps, out=str(out), spacing=spacing, area=area)
