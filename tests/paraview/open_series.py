# Opens series.xdmf with each of ParaView's three XDMF readers and checks that every reader
# finds, at every time step, a "fluid" and a "boundary" block with the particle counts and point
# arrays of the HDF5 files, and the run's output times. Run by tests/paraview/readers.sh:
#   pvpython open_series.py SERIES.xdmf STEPS FLUID_POINTS BOUNDARY_POINTS TIME0,TIME1,...
import re
import sys

from paraview.simple import Delete, XDMFReader, Xdmf3ReaderS, Xdmf3ReaderT
from vtkmodules.vtkCommonDataModel import vtkCompositeDataSet, vtkDataObjectTreeIterator

path = sys.argv[1]
steps, n_fluid, n_boundary = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
times = [float(t) for t in sys.argv[5].split(",")]
want_arrays = {"fluid": {"velocity", "density", "pressure", "id"}, "boundary": {"id"}}
want_points = {"fluid": n_fluid, "boundary": n_boundary}
failures = []


def leaves(data):
    """(name, dataset) of every leaf block; a reader that drops the boundary may give a plain
    dataset instead of a multiblock."""
    if not data.IsA("vtkDataObjectTree"):
        return [("", data)]
    out = []
    it = vtkDataObjectTreeIterator()
    it.SetDataSet(data)
    it.VisitOnlyLeavesOn()
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        info = it.GetCurrentMetaData()
        name = info.Get(vtkCompositeDataSet.NAME()) if info.Has(vtkCompositeDataSet.NAME()) else ""
        out.append((name, it.GetCurrentDataObject()))
        it.GoToNextItem()
    return out


def check(label, make):
    reader = make()
    got_times = list(reader.TimestepValues) if reader.TimestepValues else []
    if len(got_times) != steps or any(abs(a - b) > 1e-12 for a, b in zip(got_times, times)):
        failures.append(f"{label}: time steps {got_times}, expected {times}")
    first_z = None
    for t in times:
        # The proxy's own UpdatePipeline: paraview.simple's skips the time when it is 0.0, and
        # the Xdmf3 readers then return every step at once.
        reader.UpdatePipeline(t)
        data = reader.GetClientSideObject().GetOutputDataObject(0)
        blocks = {}
        for name, ds in leaves(data):
            if ds is None or ds.GetNumberOfPoints() == 0:
                continue
            # XDMFReader names them "fluid[2]" after the step, Xdmf3ReaderT "fluid", and
            # Xdmf3ReaderS not at all: then the arrays tell (only the fluid has velocities).
            name = re.sub(r"\[\d+\]$", "", name)
            if name == "":
                name = "fluid" if ds.GetPointData().HasArray("velocity") else "boundary"
            if name in blocks:
                failures.append(f"{label} t={t}: two {name} blocks (every step at once?)")
            blocks[name] = ds
        if sorted(blocks) != ["boundary", "fluid"]:
            failures.append(f"{label} t={t}: blocks {sorted(blocks)}, expected boundary and fluid")
            continue
        for name, ds in blocks.items():
            if ds.GetNumberOfPoints() != want_points[name]:
                failures.append(f"{label} t={t}: {name} has {ds.GetNumberOfPoints()} points, "
                                f"expected {want_points[name]}")
            if ds.GetNumberOfCells() != want_points[name]:
                failures.append(f"{label} t={t}: {name} has {ds.GetNumberOfCells()} cells, "
                                f"expected one per point")
            pd = ds.GetPointData()
            arrays = {pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())}
            if not want_arrays[name] <= arrays:
                failures.append(f"{label} t={t}: {name} arrays {sorted(arrays)}, missing "
                                f"{sorted(want_arrays[name] - arrays)}")
        # The fluid falls: its highest particle at the last time is below that at the first.
        z = blocks["fluid"].GetBounds()[5]
        if first_z is None:
            first_z = z
        elif t == times[-1] and not z < first_z:
            failures.append(f"{label}: fluid top {z} at t={t} not below {first_z} at t=0: "
                            "the time steps read the same file")
    Delete(reader)
    print(f"{label}: {steps} time steps, fluid and boundary blocks checked")


check("XDMFReader", lambda: XDMFReader(FileNames=[path]))
check("Xdmf3ReaderS", lambda: Xdmf3ReaderS(FileName=[path]))
check("Xdmf3ReaderT", lambda: Xdmf3ReaderT(FileName=[path]))
for f in failures:
    print("FAIL: " + f)
sys.exit(1 if failures else 0)
