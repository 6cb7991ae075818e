"""Reading pdlab's output files from Python (docs/output.md).

history.csv names each column with its unit, "name [unit]"; history_rows() yields each row as a
dict keyed by the bare name, values as strings ("" where empty), as csv.DictReader would.
"""
import csv
import re

_UNIT = re.compile(r"^(.*?)\s*\[([^\]]*)\]$")


def column_name(header):
    """'crack_speed [m/s]' -> 'crack_speed' (a header without a unit is returned as it is)."""
    m = _UNIT.match(header)
    return m.group(1) if m else header


def column_units(path):
    """{bare name: unit} of a history.csv."""
    with open(path, newline="") as fh:
        header = next(csv.reader(fh))
    return {column_name(h): (_UNIT.match(h).group(2) if _UNIT.match(h) else "") for h in header}


def history_rows(path):
    """Every row of a history.csv as a dict keyed by the bare column names."""
    with open(path, newline="") as fh:
        reader = csv.reader(fh)
        names = [column_name(h) for h in next(reader)]
        for row in reader:
            yield dict(zip(names, row))


def text_attr(obj, name, default=""):
    """A string attribute of an h5py object (HDF5 stores pdlab's as fixed-length bytes)."""
    v = obj.attrs.get(name, default)
    return v.decode() if isinstance(v, bytes) else str(v)


def on_lattice(f):
    """Whether the points of an open fields.h5 lie on a lattice (False: the root's points_only = 1,
    a mesh or a point file, whose points carry /spacing and /area)."""
    return not int(f.attrs.get("points_only", 0))


def lattice_image(f, values):
    """(image (ny, nx), extent [x0, x1, y0, y1] in m) of a scalar field of an open fields.h5 `f`:
    on a full grid (attributes nx, ny) the values reshaped, x fastest; on any other body
    (lattice_nx, lattice_ny, x0, y0) each point's value in its lattice cell and NaN (drawn blank)
    in the cells that hold no point. Points on no lattice have no image: field_picture draws them."""
    import numpy as np

    if not on_lattice(f):
        raise ValueError("the points of this fields.h5 lie on no lattice (points_only = 1): use field_picture")
    values = np.asarray(values, dtype=float)
    dx = float(f.attrs["dx"])
    if "nx" in f.attrs:
        nx, ny = int(f.attrs["nx"]), int(f.attrs["ny"])
        return values.reshape(ny, nx), [0.0, nx * dx, 0.0, ny * dx]
    nx, ny = int(f.attrs["lattice_nx"]), int(f.attrs["lattice_ny"])
    x0, y0 = float(f.attrs["x0"]), float(f.attrs["y0"])
    xy = np.asarray(f["coordinates"])
    i = np.clip(np.floor((xy[:, 0] - x0) / dx).astype(int), 0, nx - 1)
    j = np.clip(np.floor((xy[:, 1] - y0) / dx).astype(int), 0, ny - 1)
    img = np.full((ny, nx), np.nan)
    img[j, i] = values
    return img, [x0, x0 + nx * dx, y0, y0 + ny * dx]


# A triangle of the points' Delaunay triangulation is drawn where its circumradius is at most this
# many times the mean spacing of its corners: a triangle across a hole, a notch or a concave edge
# is larger and stays blank. Inside a body R is near h / sqrt(2) on a lattice, near 0.88 h among a
# triangle mesh's centroids (a honeycomb) and at most about 1.1 h in the meshes of experiments/;
# across a slot of width w it is about (w + h) / 2, so a slot wider than about two spacings
# stays blank (the compact-tension specimen's 1.5 mm notch among 0.66 mm points: R = 1.7 h).
MASK_CIRCUMRADIUS = 1.5


class PointPicture:
    """A scalar field on points that lie on no lattice: their Delaunay triangulation (`triangles`:
    a matplotlib.tri.Triangulation in m, triangles wider than MASK_CIRCUMRADIUS local spacings
    masked; None where the points make no triangle) and one value per point. np.asarray gives
    the values (for ranges and percentiles)."""

    def __init__(self, xy, spacing, values, triangles):
        self.xy, self.spacing, self.values, self.triangles = xy, spacing, values, triangles

    def __array__(self, dtype=None):
        import numpy as np

        return np.asarray(self.values, dtype=dtype)


def point_triangles(xy, spacing, factor=MASK_CIRCUMRADIUS):
    """matplotlib.tri.Triangulation of points xy (n, 2) [m] with every triangle whose circumradius
    R = abc / (4 area) exceeds `factor` times the mean spacing of its corners masked (degenerate
    ones too); None for fewer than three points or points on one line."""
    import matplotlib.tri as mtri
    import numpy as np

    if len(xy) < 3:
        return None
    try:
        tri = mtri.Triangulation(xy[:, 0], xy[:, 1])
    except (ValueError, RuntimeError):  # every point on one line: Qhull finds no triangle
        return None
    p = xy[tri.triangles]  # (m, 3, 2)
    a = np.linalg.norm(p[:, 1] - p[:, 2], axis=1)
    b = np.linalg.norm(p[:, 0] - p[:, 2], axis=1)
    c = np.linalg.norm(p[:, 0] - p[:, 1], axis=1)
    area = 0.5 * np.abs((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 2, 0] - p[:, 0, 0]) * (p[:, 1, 1] - p[:, 0, 1]))
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = np.where(area > 0, a * b * c / (4 * area), np.inf)
    tri.set_mask(~(radius <= factor * spacing[tri.triangles].mean(axis=1)))
    return tri


def point_spacing(f):
    """Each point's spacing [m] of an open fields.h5: /spacing on no lattice, dx on a lattice."""
    import numpy as np

    if "spacing" in f:
        return np.asarray(f["spacing"], dtype=float)
    return np.full(len(f["coordinates"]), float(f.attrs["dx"]))


def field_picture(f, values, triangles=None):
    """(picture, extent [x0, x1, y0, y1] in m) of a scalar field of an open fields.h5, for draw():
    on a lattice lattice_image's image and extent; on points on no lattice a PointPicture and the
    box the points' cells span (each point +- half its spacing). `triangles` (point_triangles of
    the file's points) saves triangulating again for every field of one file."""
    import numpy as np

    if on_lattice(f):
        return lattice_image(f, values)
    xy, h = np.asarray(f["coordinates"], dtype=float), point_spacing(f)
    tri = triangles if triangles is not None else point_triangles(xy, h)
    extent = [float((xy[:, 0] - h / 2).min()), float((xy[:, 0] + h / 2).max()),
              float((xy[:, 1] - h / 2).min()), float((xy[:, 1] + h / 2).max())]
    return PointPicture(xy, h, np.asarray(values, dtype=float), tri), extent


def draw(ax, picture, extent, scale=1.0, cmap="jet", vmin=None, vmax=None):
    """Draw a field_picture on matplotlib axes `ax`, lengths times `scale` (1e3: mm); returns the
    mappable for a colour bar. A lattice image is drawn cell by cell (NaN cells blank); points on
    no lattice as their masked triangulation, colours interpolated between the points (holes,
    notches blank), or, where they make no triangle, as squares of their spacing."""
    import numpy as np

    box = [v * scale for v in extent]
    if not isinstance(picture, PointPicture):
        return ax.imshow(picture, origin="lower", extent=box, cmap=cmap, vmin=vmin, vmax=vmax, interpolation="nearest")
    ax.set_xlim(box[0], box[1])
    ax.set_ylim(box[2], box[3])
    ax.set_aspect("equal")
    if picture.triangles is not None and not picture.triangles.mask.all():
        import matplotlib.tri as mtri

        t = picture.triangles
        scaled = mtri.Triangulation(t.x * scale, t.y * scale, t.triangles, mask=t.mask)
        return ax.tripcolor(scaled, picture.values, shading="gouraud", cmap=cmap, vmin=vmin, vmax=vmax)
    # No triangle to draw: each point as a square of its spacing (marker size in points^2).
    width_pt = ax.get_window_extent().width * 72.0 / ax.figure.dpi
    per_m = width_pt / max(box[1] - box[0], 1e-300) * scale
    return ax.scatter(picture.xy[:, 0] * scale, picture.xy[:, 1] * scale, c=picture.values, s=(np.asarray(picture.spacing) * per_m) ** 2,
                      marker="s", cmap=cmap, vmin=vmin, vmax=vmax, linewidths=0)


def last_snapshot(path, field):
    """(picture, extent [x0, x1, y0, y1] in m, time in s) of the last snapshot of fields.h5 that
    holds `field`, or None; draw() draws the picture. On a lattice the picture is lattice_image's
    image (NaN where the body has no point) and the extent that of the cells around
    /coordinates; on points on no lattice a PointPicture and the box of the points' cells."""
    import os

    import h5py
    import numpy as np

    if not os.path.exists(path):
        return None
    with h5py.File(path, "r") as f:
        groups = sorted(k for k in f if k.startswith("snapshot_") and field in f[k])
        if not groups:
            return None
        g = f[groups[-1]]
        if not on_lattice(f):
            picture, extent = field_picture(f, g[field])
            return picture, extent, float(g.attrs["time"])
        dx = float(f.attrs["dx"])
        xy = np.asarray(f["coordinates"])
        img, _ = lattice_image(f, g[field])
        extent = [xy[:, 0].min() - dx / 2, xy[:, 0].max() + dx / 2, xy[:, 1].min() - dx / 2, xy[:, 1].max() + dx / 2]
        return img, extent, float(g.attrs["time"])
