"""Pictures of points that lie on no lattice (a mesh, a point file): tools/pdlab_io.py's
triangulation and drawing and tools/plot_fields.py, on a fields.h5 this test writes itself (the
layout of docs/output.md, points_only = 1): a jittered point set about 1 mm apart with a hole of
radius 4 mm and a notch 5 mm wide. The hole and the notch stay blank, every point is drawn, the
pictures of every scalar field are made; a lattice file gives the images it always gave.

Run: /usr/bin/python3 -m pytest -q tests/output/test_point_pictures.py (the ctest output_point_pictures)
"""
import os
import subprocess
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

TOOLS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools")
sys.path.insert(0, TOOLS)
import pdlab_io  # noqa: E402

H = 1e-3                              # nominal spacing [m]
HOLE, RADIUS = (25e-3, 10e-3), 4e-3   # the hole's centre and radius [m]
NOTCH_Y, NOTCH_HALF, NOTCH_END = 10e-3, 2.5e-3, 12e-3  # a slot from the left edge to x = 12 mm


def in_hole(x, y, margin=0.0):
    return np.hypot(x - HOLE[0], y - HOLE[1]) < RADIUS - margin


def in_notch(x, y, margin=0.0):
    return (x < NOTCH_END - margin) & (np.abs(y - NOTCH_Y) < NOTCH_HALF - margin)


def jittered_points():
    """(xy (n, 2), spacing (n,)) of a 40 x 20 jittered grid, less the hole and the notch, with
    areas varying by +-20 % (spacing = sqrt(area))."""
    rng = np.random.default_rng(3)
    i, j = np.meshgrid(np.arange(40), np.arange(20))
    x = (i.ravel() + 0.5) * H + rng.uniform(-0.2, 0.2, i.size) * H
    y = (j.ravel() + 0.5) * H + rng.uniform(-0.2, 0.2, i.size) * H
    keep = ~in_hole(x, y) & ~in_notch(x, y)
    area = H * H * (1 + 0.2 * np.sin(0.7 * i.ravel() + 1.3 * j.ravel()))
    return np.column_stack([x[keep], y[keep]]), np.sqrt(area[keep])


def write_points_file(path, xy, h):
    n = len(xy)
    with h5py.File(path, "w") as f:
        f.attrs["points_only"] = np.int32(1)
        f.attrs["dx"] = float(np.sqrt((h * h).sum() / n))
        for name, data, unit in (("coordinates", xy, "m"), ("spacing", h, "m"), ("area", h * h, "m^2")):
            f.create_dataset(name, data=data).attrs["unit"] = np.bytes_(unit)
        for k, t in enumerate((0.0, 1e-6)):
            g = f.create_group(f"snapshot_{k:03d}")
            g.attrs["time"] = t
            crack = np.clip(1.0 - np.abs(xy[:, 1] - NOTCH_Y) / (2 * H), 0.0, 1.0) * (xy[:, 0] < NOTCH_END + 8e-3 * k)
            u = np.zeros((n, 3))
            u[:, 0] = 1e-6 * xy[:, 1]
            for name, data, unit in (("damage", crack, "1"), ("strain_energy_density", 1e3 * (1 + xy[:, 0] / 40e-3), "J/m^3"),
                                     ("E", 2e11 * (1 + xy[:, 0] / 40e-3), "Pa"), ("rho", np.full(n, 7800.0), "kg/m^3"),
                                     ("G0", np.full(n, 1e3), "J/m^2"), ("displacement", u, "m"), ("velocity", u / 1e-6, "m/s")):
                g.create_dataset(name, data=data).attrs["unit"] = np.bytes_(unit)


@pytest.fixture()
def points_run(tmp_path):
    xy, h = jittered_points()
    write_points_file(tmp_path / "fields.h5", xy, h)
    return tmp_path, xy, h


def drawn(tri):
    """The corners (m, 3) of the triangles a Triangulation draws."""
    return tri.triangles[~tri.mask]


def centroids(tri):
    t = drawn(tri)
    return tri.x[t].mean(axis=1), tri.y[t].mean(axis=1)


def test_triangulation_leaves_the_hole_and_the_notch_blank_and_draws_every_point(points_run):
    _, xy, h = points_run
    tri = pdlab_io.point_triangles(xy, h)
    cx, cy = centroids(tri)
    assert not in_hole(cx, cy).any()
    assert not in_notch(cx, cy, margin=0.5 * H).any()
    # Unmasked, the Delaunay triangulation bridges both: the check above can fail.
    bare = pdlab_io.point_triangles(xy, h, factor=np.inf)
    bx, by = centroids(bare)
    assert in_hole(bx, by, margin=H).any() and in_notch(bx, by, margin=H).any()
    # Every point is a corner of a drawn triangle, and the drawn area is the body's, less a
    # band of half a spacing along its edges (the centroids' hull).
    assert set(np.unique(drawn(tri))) == set(range(len(xy)))
    t = drawn(tri)
    p = xy[t]
    area = 0.5 * np.abs((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 2, 0] - p[:, 0, 0]) * (p[:, 1, 1] - p[:, 0, 1]))
    inner = 39 * 19 * H * H - np.pi * (RADIUS + H / 2) ** 2 - (NOTCH_END + H / 2 - H / 2) * (2 * NOTCH_HALF + H)
    assert 0.93 * inner < area.sum() < 1.07 * inner


def pixel(rgba, extent, x, y):
    """The colour at (x, y) [m] of an image of an axes filling the whole figure with limits extent."""
    ny, nx = rgba.shape[:2]
    i = int((x - extent[0]) / (extent[1] - extent[0]) * nx)
    j = int((extent[3] - y) / (extent[3] - extent[2]) * ny)
    return rgba[j, i, :3]


def test_drawn_picture_is_blank_in_the_hole_and_coloured_on_the_body(points_run):
    out, xy, h = points_run
    with h5py.File(out / "fields.h5", "r") as f:
        picture, extent = pdlab_io.field_picture(f, f["snapshot_000"]["E"])
    assert isinstance(picture, pdlab_io.PointPicture)
    assert extent[0] == pytest.approx((xy[:, 0] - h / 2).min()) and extent[3] == pytest.approx((xy[:, 1] + h / 2).max())
    fig = plt.figure(figsize=(8, 4), dpi=100)
    ax = fig.add_axes([0, 0, 1, 1])
    ax.set_axis_off()
    pdlab_io.draw(ax, picture, extent, cmap="jet", vmin=2e11, vmax=4e11)
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba(), dtype=float) / 255
    plt.close(fig)
    white = np.ones(3)
    assert np.allclose(pixel(rgba, extent, *HOLE), white)                      # the hole
    assert np.allclose(pixel(rgba, extent, 4e-3, NOTCH_Y), white)              # the notch
    for x, y in ((5e-3, 4e-3), (35e-3, 15e-3), (25e-3, 17e-3)):                # the body
        assert not np.allclose(pixel(rgba, extent, x, y), white, atol=0.05)
    # E grows with x: jet's blue on the left, red on the right.
    left, right = pixel(rgba, extent, 2e-3, 3e-3), pixel(rgba, extent, 38e-3, 3e-3)
    assert left[2] > left[0] and right[0] > right[2]


def test_plot_fields_draws_every_scalar_field_of_points_on_no_lattice(points_run):
    out, _, _ = points_run
    r = subprocess.run(["/usr/bin/python3", os.path.join(TOOLS, "plot_fields.py"), str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    pngs = sorted(p for p in os.listdir(out) if p.endswith(".png"))
    # Two snapshots of damage and strain energy density, the material once; vectors: ParaView.
    assert pngs == ["E_t0000.0us.png", "G0_t0000.0us.png", "damage_t0000.0us.png", "damage_t0001.0us.png",
                    "rho_t0000.0us.png", "strain_energy_density_t0000.0us.png", "strain_energy_density_t0001.0us.png"]
    for p in pngs:
        img = plt.imread(out / p)[..., :3]
        coloured = (np.abs(img - img.mean(axis=2, keepdims=True)) > 0.2).any(axis=2)  # not grey or white
        assert coloured.mean() > 0.05, p


def test_last_snapshot_of_points_on_no_lattice(points_run):
    out, xy, _ = points_run
    picture, extent, t = pdlab_io.last_snapshot(str(out / "fields.h5"), "damage")
    assert t == 1e-6
    with h5py.File(out / "fields.h5", "r") as f:
        assert np.array_equal(np.asarray(picture), f["snapshot_001"]["damage"][:])
        assert not pdlab_io.on_lattice(f)
        with pytest.raises(ValueError, match="no lattice"):
            pdlab_io.lattice_image(f, f["snapshot_001"]["damage"])
    assert extent[0] < xy[:, 0].min() and extent[1] > xy[:, 0].max()


def test_too_few_points_for_a_triangle_are_drawn_as_squares(tmp_path):
    xy, h = np.array([[0.0, 0.0], [1e-3, 0.0], [2e-3, 0.0]]), np.full(3, 1e-3)  # on one line
    assert pdlab_io.point_triangles(xy, h) is None
    write_points_file(tmp_path / "fields.h5", xy, h)
    with h5py.File(tmp_path / "fields.h5", "r") as f:
        picture, extent = pdlab_io.field_picture(f, [0.0, 0.5, 1.0])
    fig, ax = plt.subplots()
    m = pdlab_io.draw(ax, picture, extent, scale=1e3, vmin=0, vmax=1)
    assert len(m.get_offsets()) == 3 and (m.get_sizes() > 0).all()
    plt.close(fig)


def test_a_lattice_file_gives_its_images_as_before(tmp_path):
    with h5py.File(tmp_path / "fields.h5", "w") as f:
        f.attrs["nx"], f.attrs["ny"], f.attrs["dx"] = np.int32(3), np.int32(2), 1e-3
        f["coordinates"] = [[(i + 0.5) * 1e-3, (j + 0.5) * 1e-3] for j in range(2) for i in range(3)]
        f.create_group("snapshot_000").attrs["time"] = 0.0
        f["snapshot_000/damage"] = np.arange(6.0)
    with h5py.File(tmp_path / "fields.h5", "r") as f:
        assert pdlab_io.on_lattice(f)
        img, extent = pdlab_io.field_picture(f, f["snapshot_000/damage"])
        assert np.array_equal(img, np.arange(6.0).reshape(2, 3)) and extent == [0.0, 3e-3, 0.0, 2e-3]
    img, extent, t = pdlab_io.last_snapshot(str(tmp_path / "fields.h5"), "damage")
    assert isinstance(img, np.ndarray) and img.shape == (2, 3) and t == 0.0
    fig, ax = plt.subplots()
    assert isinstance(pdlab_io.draw(ax, img, extent, scale=1e3), matplotlib.image.AxesImage)
    plt.close(fig)
