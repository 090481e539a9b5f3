# Checks what the shipped Catalyst scripts (configs/catalyst/) wrote during a run of sph. Run by
# tests/paraview/catalyst.sh:
#   pvpython check_catalyst.py CATALYST_DIR RANKS PARTICLES FLUID STEP0,STEP1,...
# For every step: particles_STEP.pvtp has RANKS pieces holding every particle once (ids 0..N-1),
# with the point arrays sph passes; surface_STEP.pvtp only free-surface fluid particles (some,
# fewer than the fluid); pressure_STEP.png a 960 x 540 picture that is not blank (coloured
# pixels and several colours). Prints one line per step, "surface STEP COUNT" lines for the
# caller to compare across rank counts, and exits 1 on any failure.
import os
import sys

from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOImage import vtkPNGReader
from vtkmodules.vtkIOXML import vtkXMLPPolyDataReader
import numpy as np

folder, ranks, n_all, n_fluid = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
steps = [int(s) for s in sys.argv[5].split(",")]
want_arrays = {"velocity", "density", "pressure", "id", "kind", "surface"}
failures = []


def fail(msg):
    failures.append(msg)
    print("FAIL: " + msg)


def read_pvtp(path):
    r = vtkXMLPPolyDataReader()
    r.SetFileName(path)
    r.Update()
    return r, r.GetOutput()


for step in steps:
    name = "%06d" % step
    path = os.path.join(folder, "particles_%s.pvtp" % name)
    if not os.path.exists(path):
        fail("%s is missing" % path)
        continue
    reader, pd = read_pvtp(path)
    pieces = reader.GetNumberOfPieces()
    if pieces != ranks:
        fail("%s: %d pieces, want one per rank (%d)" % (path, pieces, ranks))
    if pd.GetNumberOfPoints() != n_all or pd.GetNumberOfVerts() != n_all:
        fail("%s: %d points and %d vertex cells, the run has %d particles"
             % (path, pd.GetNumberOfPoints(), pd.GetNumberOfVerts(), n_all))
    arrays = {pd.GetPointData().GetArrayName(i) for i in range(pd.GetPointData().GetNumberOfArrays())}
    if not want_arrays <= arrays:
        fail("%s: point arrays %s lack %s" % (path, sorted(arrays), sorted(want_arrays - arrays)))
        continue
    ids = np.sort(vtk_to_numpy(pd.GetPointData().GetArray("id")).astype(np.int64))
    if len(ids) != n_all or not np.array_equal(ids, np.arange(n_all)):
        fail("%s: the ids are not 0..%d, each once" % (path, n_all - 1))
    kind = vtk_to_numpy(pd.GetPointData().GetArray("kind"))
    if int((kind == 0).sum()) != n_fluid:
        fail("%s: %d fluid particles (kind 0), the run has %d" % (path, int((kind == 0).sum()), n_fluid))

    spath = os.path.join(folder, "surface_%s.pvtp" % name)
    if not os.path.exists(spath):
        fail("%s is missing" % spath)
        continue
    _, sd = read_pvtp(spath)
    ns = sd.GetNumberOfPoints()
    if not 0 < ns < n_fluid:
        fail("%s: %d surface particles, want some but fewer than the %d fluid" % (spath, ns, n_fluid))
    elif (vtk_to_numpy(sd.GetPointData().GetArray("surface")) != 1).any() or \
            (vtk_to_numpy(sd.GetPointData().GetArray("kind")) != 0).any():
        fail("%s: holds particles that are not free-surface fluid" % spath)
    if int(vtk_to_numpy(pd.GetPointData().GetArray("surface")).sum()) != ns:
        fail("%s: %d particles flagged surface, the surface extract holds %d" % (path,
             int(vtk_to_numpy(pd.GetPointData().GetArray("surface")).sum()), ns))

    png = os.path.join(folder, "pressure_%s.png" % name)
    if not os.path.exists(png):
        fail("%s is missing" % png)
        continue
    r = vtkPNGReader()
    r.SetFileName(png)
    r.Update()
    img = r.GetOutput()
    w, h, _ = img.GetDimensions()
    pix = vtk_to_numpy(img.GetPointData().GetScalars())[:, :3].astype(np.int32)
    coloured = int((np.abs(pix[:, 0] - pix[:, 2]) > 40).sum())  # red or blue: the colour map
    colours = len(np.unique(pix[:, 0] * 65536 + pix[:, 1] * 256 + pix[:, 2]))
    if (w, h) != (960, 540):
        fail("%s: %d x %d pixels, want 960 x 540" % (png, w, h))
    if coloured < 1000 or colours < 16:
        fail("%s: looks blank (%d pixels in colour-map colours, %d distinct colours)"
             % (png, coloured, colours))
    print("ok   step %d: %d particles in %d piece(s), %d surface particles, %s: %d coloured "
          "pixels, %d colours" % (step, pd.GetNumberOfPoints(), pieces, ns,
                                  os.path.basename(png), coloured, colours))
    print("surface %d %d" % (step, ns))

sys.exit(1 if failures else 0)
