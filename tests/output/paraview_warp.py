"""ParaView reads fields.xmf headless and WarpByVector moves every point by its displacement.

Run by the ctest xdmf_paraview through pvbatch (Debian's paraview + python3-paraview):
    pvbatch tests/output/paraview_warp.py RUN_DIR
Exit 0 when ParaView reads it right, 1 when not, 77 (skipped) without ParaView's Python modules.
RUN_DIR holds fields.h5 / fields.xmf of a run with the fields displacement and velocity. Both of
ParaView's XDMF readers (Xdmf3ReaderS and the older XDMFReader) must give n points, the vectors
as 3-component arrays and, after WarpByVector(displacement, scale 1), points equal to
/coordinates + displacement (z = 0) of the last snapshot as h5py reads them.
"""
import os
import sys

import h5py
import numpy as np

try:
    from paraview import servermanager
    from paraview.simple import WarpByVector, XDMFReader, Xdmf3ReaderS
    from vtk.util.numpy_support import vtk_to_numpy
except ImportError as e:  # pvbatch without its Python modules (Debian python3-paraview)
    print(f"skipped: {e}")
    sys.exit(77)

run = sys.argv[1]
xmf = os.path.join(run, "fields.xmf")
with h5py.File(os.path.join(run, "fields.h5"), "r") as f:
    xy = np.asarray(f["coordinates"])
    last = sorted(k for k in f if k.startswith("snapshot_"))[-1]
    t_last = float(f[last].attrs["time"])
    u = np.asarray(f[last]["displacement"])
n = len(xy)
expected = np.column_stack([xy, np.zeros(n)])
expected[:, : u.shape[1]] += u  # (n, 3) as written; (n, 2) is what ParaView must not be given
failures = []

for make in (Xdmf3ReaderS, XDMFReader):
    name = make.__name__
    reader = make(FileName=xmf) if make is Xdmf3ReaderS else make(FileNames=[xmf])
    reader.UpdatePipeline(t_last)
    info = reader.GetDataInformation()
    if info.GetNumberOfPoints() != n:
        failures.append(f"{name}: {info.GetNumberOfPoints()} points, fields.h5 has {n}")
    for vec in ("displacement", "velocity"):
        a = reader.PointData[vec] if vec in reader.PointData.keys() else None
        if a is None or a.GetNumberOfComponents() != 3:
            failures.append(f"{name}: point array {vec} " + ("missing" if a is None else f"has {a.GetNumberOfComponents()} components, not 3"))
    warp = WarpByVector(Input=reader, Vectors=["POINTS", "displacement"], ScaleFactor=1.0)
    warp.UpdatePipeline(t_last)
    data = servermanager.Fetch(warp)
    if data.IsA("vtkMultiBlockDataSet"):  # a temporal collection may come back as one block
        data = data.GetBlock(0)
    pts = vtk_to_numpy(data.GetPoints().GetData())
    err = np.abs(pts - expected).max() if pts.shape == expected.shape else None
    if err is None or err > 1e-12:
        failures.append(f"{name}: warped points differ from coordinates + displacement by {err}")
    else:
        print(f"{name}: {n} points, displacement and velocity with 3 components, "
              f"WarpByVector at t = {t_last:.3g} s matches /coordinates + displacement (max error {err:.1e} m)")

for msg in failures:
    print("FAIL", msg)
sys.exit(1 if failures else 0)
