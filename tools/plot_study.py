#!/usr/bin/python3
"""Figures of a pdlab study (a folder with sweep.json and one sub-folder per variant):
damage maps of every variant side by side at each snapshot time (like the paper's convergence
panels, figs. 8-10, and the single-crack variants, figs. 14-17), the same panels of the strain
energy density where the variants wrote it (figs. 18-19, 24-25), and the crack length and tip
speed of every variant against time on one plot.

Usage: /usr/bin/python3 tools/plot_study.py OUT [--quiet]
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pdlab_io  # noqa: E402  (history.csv)


# field -> (file prefix, colour-bar label, colour scale: fixed [0, 1] or None = per panel)
FIELDS = {
    "damage": ("damage_panels", "damage [-]", (0.0, 1.0)),
    "strain_energy_density": ("sed_panels", "strain energy density [J/m$^3$]", None),
}


def snapshots(path, field="damage"):
    out = {}
    with h5py.File(path, "r") as f:
        tri = None if pdlab_io.on_lattice(f) else pdlab_io.point_triangles(np.asarray(f["coordinates"]), pdlab_io.point_spacing(f))
        box = pdlab_io.field_picture(f, np.zeros(len(f["coordinates"])), tri)[1]
        for name in f:
            if name.startswith("snapshot_") and field in f[name]:
                t = round(float(f[name].attrs["time"]) * 1e6, 3)
                out[t] = pdlab_io.field_picture(f, f[name][field], tri)[0]  # blank where the body has no point
    return out, box


def panels(root, variants, quiet, field="damage"):
    prefix, label, scale = FIELDS[field]
    data = {}
    for v in variants:
        p = os.path.join(root, v, "fields.h5")
        if os.path.exists(p):
            d = snapshots(p, field)
            if d[0]:
                data[v] = d
    if not data:
        return []
    times = sorted(set().union(*[set(d[0]) for d in data.values()]))
    written = []
    for t in times:
        vs = [v for v in variants if v in data and t in data[v][0]]
        fig, axes = plt.subplots(len(vs), 1, figsize=(8, 2.3 * len(vs) + 0.6), squeeze=False)
        for ax, v in zip(axes[:, 0], vs):
            img, ext = data[v][0][t], data[v][1]
            lo, hi = scale if scale else (0.0, max(float(np.percentile(img, 99.5)), 1e-30))
            im = pdlab_io.draw(ax, img, ext, scale=1e3, cmap="jet", vmin=lo, vmax=hi)
            ax.set_title(f"{v}, t = {t:.1f} $\\mu$s", fontsize=10)
            ax.set_ylabel("y [mm]")
            if not scale:
                fig.colorbar(im, ax=ax, fraction=0.02, pad=0.02)
        axes[-1, 0].set_xlabel("x [mm]")
        if scale:
            fig.colorbar(im, ax=axes[:, 0].tolist(), fraction=0.02, pad=0.02, label=label)
        else:
            fig.suptitle(f"{label} (colour scale per panel: 0 to its 99.5th percentile)", fontsize=9)
        png = os.path.join(root, f"{prefix}_t{t:06.1f}us.png")
        fig.savefig(png, dpi=100)
        plt.close(fig)
        written.append(png)
    return written


def tips(root, variants):
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True)
    any_data = False
    for v in variants:
        p = os.path.join(root, v, "history.csv")
        if not os.path.exists(p):
            continue
        t, length, speed = [], [], []
        for row in pdlab_io.history_rows(p):
            if row.get("crack_length"):
                t.append(float(row["time"]) * 1e6)
                length.append(float(row["crack_length"]) * 1e3)
                speed.append(float(row["crack_speed"]))
        if t:
            any_data = True
            a1.plot(t, length, label=v)
            a2.plot(t, speed, label=v)
    if not any_data:
        plt.close(fig)
        return []
    a1.set_ylabel("crack length [mm]")
    a2.set_ylabel("tip speed [m/s]")
    a2.set_xlabel("t [$\\mu$s]")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    a1.legend(fontsize=8)
    fig.tight_layout()
    png = os.path.join(root, "crack_tips.png")
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return [png]


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    root = argv[1]
    with open(os.path.join(root, "sweep.json")) as fh:
        idx = json.load(fh)
    variants = [r["variant"] for r in idx["variants"]]
    quiet = "--quiet" in argv
    written = [png for field in FIELDS for png in panels(root, variants, quiet, field)] + tips(root, variants)
    if "--quiet" not in argv:
        print(f"pdlab: wrote {len(written)} study figures in {root}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
