"""pdlab.Result's points: coordinates, spacing and area, from a run in this process and read back
by pdlab.load; for points on no lattice (a mesh, a point file) from a run folder this test writes
itself in the layout of docs/output.md (fields.h5 with points_only = 1, /spacing, /area;
summary.json's grid with lattice null), and end to end from a point file: check(), run() and load()."""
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


POINT_BODY = """[experiment]
name = "cloud"
[geometry]
shape = "points"
file = "points.csv"
thickness = 0.001
[discretization]
m = 3
[material]
gradient = "homogeneous"
E = 8.0e9
rho = 1000.0
G0 = 100.0
[time]
end = 2.0e-6
dt = 2.0e-8
[[load]]
kind = "velocity"
box = [[0.0, 0.018], [0.030, 0.020]]
velocity = [0.0, 5.0]
[output]
snapshots = [0.0, 2.0e-6]
fields = ["damage", "displacement"]
"""


def point_body(tmp_path):
    """An experiment file of a point file: a 30 x 20 jittered grid about 1 mm apart with a hole of
    radius 4 mm, areas varying by +-20 %; (file, x, y, area)."""
    rng = np.random.default_rng(11)
    i, j = np.meshgrid(np.arange(30), np.arange(20))
    x = (i.ravel() + 0.5) * 1e-3 + rng.uniform(-0.2e-3, 0.2e-3, i.size)
    y = (j.ravel() + 0.5) * 1e-3 + rng.uniform(-0.2e-3, 0.2e-3, i.size)
    area = 1e-6 * (1 + 0.2 * np.sin(0.7 * i.ravel() + 1.3 * j.ravel()))
    keep = np.hypot(x - 15e-3, y - 10e-3) > 4e-3
    x, y, area = x[keep], y[keep], area[keep]
    with open(tmp_path / "points.csv", "w") as fh:
        fh.write("x,y,area\n")
        for row in zip(x, y, area):
            fh.write(",".join(v.hex() for v in row) + "\n")
    (tmp_path / "cloud.toml").write_text(POINT_BODY)
    return str(tmp_path / "cloud.toml"), x, y, area


def test_a_point_file_body_check_run_and_load(tmp_path):
    file, x, y, area = point_body(tmp_path)
    exp = pdlab.Experiment(file)
    grid = exp.check(threads=1)["grid"]
    assert grid["lattice"] is None and "nx" not in grid
    assert grid["area"] == pytest.approx(area.sum(), rel=1e-12)
    assert grid["spacing"]["mean"] == pytest.approx(np.sqrt(area.sum() / len(area)), rel=1e-12)
    assert grid["spacing"]["min"] == np.sqrt(area.min()) and grid["spacing"]["max"] == np.sqrt(area.max())
    res = exp.run(threads=1, out=str(tmp_path / "out"))
    assert res.status == "completed" and not res.on_lattice
    assert res.summary["grid"] == grid  # summary.json's grid is check()'s
    # The run's own order of the points (not the file's): each point's spacing and area go with it.
    order = np.lexsort((y, x))
    got = np.lexsort((res.y, res.x))
    assert np.array_equal(res.coordinates[got], np.column_stack([x, y])[order])
    assert np.allclose(res.area[got], area[order], rtol=1e-15, atol=0)
    assert np.allclose(res.spacing, np.sqrt(res.area), rtol=1e-15, atol=0)  # h = sqrt(area), area = volume / thickness
    back = pdlab.load(tmp_path / "out")
    assert not back.on_lattice
    assert np.array_equal(back.coordinates, res.coordinates)
    assert np.array_equal(back.spacing, res.spacing) and np.array_equal(back.area, res.area)
    assert np.array_equal(back.field("displacement"), res.field("displacement"))
    assert np.abs(res.field("displacement")[:, 1]).max() > 0  # the load moved the points
