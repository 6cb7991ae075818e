#!/usr/bin/python3
"""fields.xmf says what fields.h5 holds, in the form ParaView's XDMF readers need.

Usage: /usr/bin/python3 tests/output/check_xdmf.py RUN_DIR   (the ctest xdmf_layout)

Checked against the HDF5 file itself (docs/output.md): a temporal collection with one uniform
grid per snapshot group, each with its time; a Polyvertex topology of n points; XY geometry
from /coordinates (n, 2); every dataset of the group as an Attribute with Center="Node", a
Scalar for an (n,) dataset and a Vector for an (n, 3) one (ParaView's WarpByVector and glyph
filters accept nothing else), whose DataItem points at that dataset with its dimensions; and a
`unit` attribute on every dataset. Points on a lattice: n = nx * ny on the full grid, at most
lattice_nx * lattice_ny on a shaped body. Points on no lattice (points_only = 1: a mesh, a point
file): no lattice attribute, dx > 0, /spacing (n,) [m] and /area (n,) [m^2] positive and finite,
and every grid has one more Scalar attribute, `spacing`, reading /spacing. Exit 0 when all hold,
1 with one line per failure.
"""
import os
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np

run = sys.argv[1]
h5_path, xmf_path = os.path.join(run, "fields.h5"), os.path.join(run, "fields.xmf")
errors = []


def expect(ok, msg):
    if not ok:
        errors.append(msg)


def item(elem, what):
    """(file, dataset path, dims) of the HDF DataItem under elem."""
    di = elem.find("DataItem")
    if di is None:
        errors.append(f"{what}: no DataItem")
        return None, None, None
    expect(di.get("Format") == "HDF", f"{what}: Format {di.get('Format')}, not HDF")
    expect(di.get("NumberType") == "Float" and di.get("Precision") == "8", f"{what}: not Float, Precision 8")
    file, _, path = di.text.strip().partition(":")
    return file, path, tuple(int(d) for d in di.get("Dimensions").split())


root = ET.parse(xmf_path).getroot()
with h5py.File(h5_path, "r") as f:
    coords = f["coordinates"]
    n = coords.shape[0]
    expect(coords.shape == (n, 2), f"/coordinates has shape {coords.shape}, not (n, 2)")
    points_only = bool(int(f.attrs.get("points_only", 0)))
    lattice_attrs = [a for a in ("nx", "ny", "lattice_nx", "lattice_ny", "x0", "y0") if a in f.attrs]
    if points_only:
        expect(not lattice_attrs, f"points on no lattice, yet lattice attributes {lattice_attrs}")
        expect(float(f.attrs.get("dx", 0)) > 0, "points on no lattice: no positive dx (the mean spacing)")
        for name, unit in (("spacing", "m"), ("area", "m^2")):
            ds = f.get(name)
            expect(ds is not None and ds.shape == (n,), f"points on no lattice: /{name} is not ({n},)")
            if ds is not None:
                v = np.asarray(ds)
                expect(bool(np.all(np.isfinite(v) & (v > 0))), f"/{name}: not every value positive and finite")
                expect(ds.attrs.get("unit", b"").decode() == unit, f"/{name}: unit is not {unit}")
    elif "nx" in f.attrs:
        expect(n == int(f.attrs["nx"]) * int(f.attrs["ny"]), "/coordinates: n != nx * ny")
    else:
        expect("lattice_nx" in f.attrs and n <= int(f.attrs["lattice_nx"]) * int(f.attrs["lattice_ny"]),
               "/coordinates: neither nx, ny nor lattice_nx, lattice_ny holding n points")
    groups = sorted(k for k in f if k.startswith("snapshot_"))
    collection = root.find("Domain/Grid")
    expect(collection is not None and collection.get("GridType") == "Collection"
           and collection.get("CollectionType") == "Temporal", "no temporal Grid collection under Domain")
    grids = [] if collection is None else collection.findall("Grid")
    expect([g.get("Name") for g in grids] == groups, f"grids {[g.get('Name') for g in grids]} != groups {groups}")
    for g in grids:
        name = g.get("Name")
        if name not in f:
            continue
        h = f[name]
        t = g.find("Time")
        expect(t is not None and abs(float(t.get("Value")) - float(h.attrs["time"])) <= 1e-9 * max(1.0, abs(float(h.attrs["time"]))),
               f"{name}: Time differs from the group's time attribute")
        topo = g.find("Topology")
        expect(topo is not None and topo.get("TopologyType") == "Polyvertex" and int(topo.get("NumberOfElements")) == n
               and topo.get("NodesPerElement") == "1", f"{name}: Topology is not Polyvertex with {n} elements of 1 node")
        geo = g.find("Geometry")
        expect(geo is not None and geo.get("GeometryType") == "XY", f"{name}: Geometry is not XY")
        if geo is not None:
            file, path, dims = item(geo, f"{name} Geometry")
            expect((file, path, dims) == ("fields.h5", "/coordinates", (n, 2)), f"{name}: Geometry reads {file}:{path} {dims}")
        attrs = {a.get("Name"): a for a in g.findall("Attribute")}
        if points_only:  # each point's spacing, from the root's /spacing
            a = attrs.pop("spacing", None)
            expect(a is not None and a.get("AttributeType") == "Scalar" and a.get("Center") == "Node",
                   f"{name}: no Scalar Node attribute spacing (points on no lattice)")
            if a is not None:
                expect(item(a, f"{name}/spacing") == ("fields.h5", "/spacing", (n,)), f"{name}/spacing: does not read fields.h5:/spacing ({n},)")
        expect(sorted(attrs) == sorted(h.keys()), f"{name}: attributes {sorted(attrs)} != datasets {sorted(h.keys())}")
        for field, ds in h.items():
            expect("unit" in ds.attrs, f"{name}/{field}: no unit attribute")
            a = attrs.get(field)
            if a is None:
                continue
            expect(a.get("Center") == "Node", f"{name}/{field}: Center {a.get('Center')}, not Node")
            kind = "Scalar" if ds.ndim == 1 else ("Vector" if ds.ndim == 2 and ds.shape[1] == 3 else None)
            expect(kind is not None and ds.shape[0] == n, f"{name}/{field}: dataset shape {ds.shape} is neither ({n},) nor ({n}, 3)")
            if kind == "Vector":
                expect(not ds[:, 2].any(), f"{name}/{field}: the z component of a 2D vector is not 0")
            expect(a.get("AttributeType") == kind, f"{name}/{field}: AttributeType {a.get('AttributeType')}, not {kind}")
            file, path, dims = item(a, f"{name}/{field}")
            expect((file, path, dims) == ("fields.h5", f"/{name}/{field}", ds.shape),
                   f"{name}/{field}: DataItem reads {file}:{path} {dims}, the dataset is {ds.shape}")
    expect("unit" in coords.attrs, "/coordinates: no unit attribute")

for e in errors:
    print("FAIL", e)
if not errors:
    print(f"fields.xmf matches fields.h5: {len(groups)} snapshots of {n} points{' (on no lattice)' if points_only else ''}")
sys.exit(1 if errors else 0)
