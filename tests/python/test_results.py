"""pdlab.Result's points: coordinates, spacing and area, from a run in this process and read back
by pdlab.load; for points on no lattice (a mesh, a point file) from a run folder this test writes
itself in the layout of docs/output.md (fields.h5 with points_only = 1, /spacing, /area;
summary.json's grid with lattice null), since no experiment key builds such a body here."""
import json

import h5py
import numpy as np
import pytest

import pdlab
from conftest import COARSE, RS


def write_points_folder(out, xy, h, fields):
    """A run folder of points on no lattice: summary.json, history.csv, fields.h5."""
    area = h * h
    grid = {"lattice": None, "spacing": {"mean": float(np.sqrt(area.sum() / len(h))), "min": float(h.min()),
                                         "max": float(h.max())}, "area": float(area.sum())}
    (out / "summary.json").write_text(json.dumps({"status": "completed", "experiment": "cloud", "points": len(h), "grid": grid}))
    (out / "history.csv").write_text("time [s],kinetic_energy [J]\n0,0\n1e-06,2.5\n")
    with h5py.File(out / "fields.h5", "w") as f:
        f.attrs["points_only"] = np.int32(1)
        f.attrs["dx"] = grid["spacing"]["mean"]
        for name, data, unit in (("coordinates", xy, "m"), ("spacing", h, "m"), ("area", area, "m^2")):
            f.create_dataset(name, data=data).attrs["unit"] = np.bytes_(unit)
        for k, (t, snap) in enumerate(fields):
            g = f.create_group(f"snapshot_{k:03d}")
            g.attrs["time"] = t
            for name, data in snap.items():
                g.create_dataset(name, data=data).attrs["unit"] = np.bytes_("1")


def test_load_gives_the_points_spacing_area_and_fields_of_points_on_no_lattice(tmp_path):
    rng = np.random.default_rng(5)
    xy = rng.uniform(0, 0.01, (50, 2))
    h = rng.uniform(0.5e-3, 1.5e-3, 50)
    D0, D1 = np.zeros(50), rng.uniform(0, 1, 50)
    u = np.column_stack([xy[:, 1] * 1e-3, np.zeros(50), np.zeros(50)])
    write_points_folder(tmp_path, xy, h, [(0.0, {"damage": D0}), (1e-6, {"damage": D1, "displacement": u})])
    res = pdlab.load(tmp_path)
    assert not res.on_lattice
    assert np.array_equal(res.coordinates, xy) and np.array_equal(res.x, xy[:, 0])
    assert np.array_equal(res.spacing, h) and np.array_equal(res.area, h * h)
    assert list(res.snapshot_times) == [0.0, 1e-6]
    assert np.array_equal(res.field("damage"), D1) and np.array_equal(res.field("damage", 0.0), D0)
    assert np.array_equal(res.field("displacement", 1e-6), u)
    assert res.summary["grid"]["spacing"]["max"] == h.max()


def test_a_lattice_run_gives_dx_for_every_point_in_memory_and_read_back(tmp_path):
    res = pdlab.Experiment(RS, set=COARSE).run(threads=1, out=str(tmp_path))
    assert res.on_lattice
    g = res.summary["grid"]
    n = g["nx"] * g["ny"]
    assert res.spacing.shape == (n,) and np.all(res.spacing == g["dx"])
    assert res.area.sum() == pytest.approx(g["covers"][0] * g["covers"][1], rel=1e-12)  # the cells tile the plate
    back = pdlab.load(tmp_path)
    assert back.on_lattice and np.array_equal(back.spacing, res.spacing)
    assert back.area is None  # fields.h5 of a lattice body holds no areas
