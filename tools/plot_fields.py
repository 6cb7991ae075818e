#!/usr/bin/python3
"""Draw the pictures of a pdlab run: every scalar field at every snapshot (damage, strain energy
density, ...; axes in mm, colour bar with the unit stored in fields.h5, like the paper's figs.
14-17; material fields once; points on no lattice, from a mesh or a point file, as their
triangulation with holes and notches blank: tools/pdlab_io.py's draw), the crack length and speed against time from history.csv, and for
every J-integral probe its J(t) and K(t) (history.csv's probe_<name>_J and _K) beside the G0 at
the probe's centre and the crack's initiation time (summary.json). Reads OUT/fields.h5,
OUT/history.csv and OUT/summary.json, writes OUT/*.png.

Usage: /usr/bin/python3 tools/plot_fields.py OUT [--quiet]
Runs under Debian's interpreter (python3-matplotlib, python3-h5py, python3-numpy).
"""
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pdlab_io  # noqa: E402  (history.csv)

# Display names and colour scales; a field's unit comes from its dataset's `unit` attribute.
TITLES = {"damage": "damage", "strain_energy_density": "strain energy density", "E": "Young's modulus",
          "rho": "density", "G0": "fracture energy"}
FIXED_RANGE = {"damage": (0.0, 1.0)}
STATIC = {"E", "rho", "G0"}  # properties of the points: drawn at the first snapshot only


def unit_label(ds):
    u = ds.attrs.get("unit", b"")
    u = u.decode() if isinstance(u, bytes) else str(u)
    return "-" if u in ("", "1") else u.replace("^3", "$^3$").replace("^2", "$^2$")


def field_maps(out, quiet):
    path = os.path.join(out, "fields.h5")
    if not os.path.exists(path):
        return []
    written = []
    with h5py.File(path, "r") as f:
        # Points on no lattice (a mesh, a point file) are triangulated once for every picture.
        tri = None if pdlab_io.on_lattice(f) else pdlab_io.point_triangles(np.asarray(f["coordinates"]), pdlab_io.point_spacing(f))
        _, box = pdlab_io.field_picture(f, np.zeros(len(f["coordinates"])), tri)
        aspect_h = max(2.2, 7.5 * (box[3] - box[2]) / (box[1] - box[0]) + 1.0)
        drawn_static = set()
        for name in sorted(k for k in f.keys() if k.startswith("snapshot_")):
            g = f[name]
            t = float(g.attrs["time"])
            for field in sorted(g.keys()):
                if g[field].ndim != 1 or field in drawn_static:  # scalars only; vectors: ParaView
                    continue
                if field in STATIC:
                    drawn_static.add(field)
                title, lim = TITLES.get(field, field), FIXED_RANGE.get(field)
                unit = f"{field} [{unit_label(g[field])}]"
                img, _ = pdlab_io.field_picture(f, g[field], tri)  # blank where the body has no point
                fig, ax = plt.subplots(figsize=(8.0, aspect_h))
                lo = 0.0 if field not in STATIC else float(np.nanmin(img))
                vmin, vmax = lim if lim else (lo, max(float(np.nanpercentile(img, 99.5)), lo + 1e-30))
                im = pdlab_io.draw(ax, img, box, scale=1e3, cmap="jet", vmin=vmin, vmax=vmax)
                ax.set_xlabel("x [mm]")
                ax.set_ylabel("y [mm]")
                ax.set_title(f"{title}, t = {t * 1e6:.1f} $\\mu$s")
                cb = fig.colorbar(im, ax=ax, fraction=0.025, pad=0.02)
                cb.set_label(unit + ("" if lim or field in STATIC else ", top 0.5% clipped"))
                written.append(_save(fig, out, f"{field}_t{t * 1e6:06.1f}us.png"))
    return written


def _save(fig, out, name):
    """Lays the figure out, writes it as OUT/name at 110 dpi, closes it; the file's path."""
    fig.tight_layout()
    png = os.path.join(out, name)
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def _history(out):
    """The rows of OUT/history.csv as dicts; [] where it is missing or empty."""
    path = os.path.join(out, "history.csv")
    return list(pdlab_io.history_rows(path)) if os.path.exists(path) else []


def crack_history(out):
    """Length of every crack and speed of every tip against time, labelled (history.csv's
    crack<c>_length and crack<c>_tip<k>_speed columns)."""
    rows = _history(out)
    if not rows:
        return []
    names = rows[0].keys()
    cracks = sorted({n.split("_")[0] for n in names if n.startswith("crack") and n.endswith("_length")
                     and n.split("_")[0][5:].isdigit()}, key=lambda c: int(c[5:]))
    if not cracks:
        return []
    t = np.array([float(r["time"]) * 1e6 for r in rows])
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for c in cracks:
        a1.plot(t, [float(r[f"{c}_length"]) * 1e3 for r in rows], label=f"crack {c[5:]}")
        tips = sorted(n for n in names if n.startswith(c + "_tip") and n.endswith("_speed"))
        for n in tips:
            k = n[len(c) + 4:].split("_")[0]
            a2.plot(t, [float(r[n]) for r in rows], label=f"crack {c[5:]}, tip {k}")
    a1.set_ylabel("crack length [mm]")
    a1.grid(alpha=0.3)
    a1.legend(fontsize=8)
    a2.set_ylabel("tip speed [m/s]")
    a2.set_xlabel("t [$\\mu$s]")
    a2.grid(alpha=0.3)
    a2.legend(fontsize=8)
    fig.suptitle("crack length (pre-crack + growth of each tip) and tip speed\n"
                 "(least-squares slope over output.speed_window)", fontsize=10)
    return [_save(fig, out, "crack_history.png")]


def j_history(out):
    """J(t) and K(t) of every j_integral probe (history.csv's probe_<name>_J and probe_<name>_K;
    empty cells, where the probe was invalid, are gaps), with G0 at the probe's centre at the end
    of the run and the crack's initiation time from summary.json. OUT/j_integral_<name>.png."""
    rows = _history(out)
    if not rows:
        return []
    probes = [n[len("probe_"):-len("_J")] for n in rows[0] if n.startswith("probe_") and n.endswith("_J")
              and f"{n[:-2]}_K" in rows[0]]
    summary = {}
    if os.path.exists(os.path.join(out, "summary.json")):
        with open(os.path.join(out, "summary.json")) as fh:
            summary = json.load(fh)
    t = np.array([float(r["time"]) * 1e6 for r in rows])
    value = lambda s: float(s) if s not in ("", None) else math.nan  # noqa: E731
    written = []
    for name in probes:
        J = np.array([value(r[f"probe_{name}_J"]) for r in rows])
        K = np.array([value(r[f"probe_{name}_K"]) for r in rows]) / 1e6
        mine = summary.get("probes", {}).get(name, {})
        init = (summary.get("crack") or {}).get("initiation_time")
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        a1.plot(t, J, label="J (domain integral)")
        if mine.get("G0_at_centre") is not None:
            a1.axhline(mine["G0_at_centre"], color="k", ls="--", lw=0.8, label="G0 at the probe's centre (end of run)")
        a2.plot(t, K, label="K = sqrt(J E') (energy-equivalent once the crack runs)")
        for a in (a1, a2):
            if init is not None:
                a.axvline(init * 1e6, color="r", ls=":", lw=0.8, label="crack initiation")
            a.grid(alpha=0.3)
            a.legend(fontsize=8)
        a1.set_ylabel("J [J/m$^2$]")
        a2.set_ylabel("K [MPa$\\sqrt{m}$]")
        a2.set_xlabel("t [$\\mu$s]")
        fig.suptitle(f"J-integral probe '{name}' (radius {mine.get('radius', math.nan) * 1e3:.1f} mm)", fontsize=10)
        written.append(_save(fig, out, f"j_integral_{name}.png"))
    return written


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = argv[1]
    quiet = "--quiet" in argv
    written = field_maps(out, quiet) + crack_history(out) + j_history(out)
    if not quiet:
        print(f"pdlab: wrote {len(written)} pictures in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
