"""Opens the XDMF files of test_xdmf.cpp with ParaView's readers (run with pvpython) and checks
the points, cells and arrays they read. Registered as a test only where pvpython is installed.

usage: pvpython check_xdmf_paraview.py FILE.xdmf N_BALLS N_TRIANGLES [N_FRAMES]
       pvpython check_xdmf_paraview.py --wear FILE.wear.xdmf N_FRAMES
  FILE.xdmf (balls + lifters) is read with both the "XDMF Reader" and the "Xdmf3 Reader"; the
  lifters must carry the facet energies per m^2 and J, and showing the file (what File -> Open,
  Apply does) must colour them by the impact energy per m^2.
  FILE_trajectory.xdmf (N_FRAMES frames, hyperslabs) with the "XDMF Reader" (ParaView's Xdmf3
  reader does not read HyperSlab data items); no trajectory check without N_FRAMES.
  N_BALLS, N_TRIANGLES: "auto" takes them from the HDF5 file the XDMF file names.
  --wear: the worn lifter series of a wear run, read with both readers: N_FRAMES time steps, each
  the lifter's triangles with the cell arrays impact_energy_per_area, abrasion_energy_per_area
  and height_loss, coloured by impact_energy_per_area when shown; height_loss 0 in the first
  frame and above 0 somewhere in the last (the lifter wore).
"""
import os
import sys

from paraview import servermanager as sm
from paraview.simple import CreateRenderView, Show, XDMFReader, Xdmf3ReaderS


def fail(msg):
    print("check_xdmf_paraview: FAIL: " + msg)
    sys.exit(1)


def leaves(data):
    if data.IsA("vtkCompositeDataSet"):
        it = data.NewIterator()
        it.InitTraversal()
        out = []
        while not it.IsDoneWithTraversal():
            out.append(it.GetCurrentDataObject())
            it.GoToNextItem()
        return out
    return [data]


def arrays(attrs):
    return {attrs.GetArrayName(i) for i in range(attrs.GetNumberOfArrays())}


def check_final(reader, what, n_balls, n_tri):
    reader.UpdatePipeline()
    blocks = leaves(sm.Fetch(reader))
    print(what, [(b.GetNumberOfPoints(), b.GetNumberOfCells()) for b in blocks])
    balls = [b for b in blocks if b.GetNumberOfPoints() == n_balls and b.GetNumberOfCells() == n_balls]
    lifters = [b for b in blocks if b.GetNumberOfCells() == n_tri and b.GetNumberOfPoints() != n_balls]
    if not balls:
        fail(f"{what}: no block with one vertex cell per ball")
    if not lifters:
        fail(f"{what}: no block with the lifter triangles")
    if not {"radius", "velocity", "id"} <= arrays(balls[0].GetPointData()):
        fail(f"{what}: ball arrays {arrays(balls[0].GetPointData())}")
    if balls[0].GetPointData().GetArray("velocity").GetNumberOfComponents() != 3:
        fail(f"{what}: velocity is not a vector")
    want = {"impact_energy", "abrasion_energy", "impact_energy_per_area", "abrasion_energy_per_area"}
    if not want <= arrays(lifters[0].GetCellData()):
        fail(f"{what}: lifter cell arrays {arrays(lifters[0].GetCellData())}, want {want}")
    active = lifters[0].GetCellData().GetScalars()
    if active is None or active.GetName() != "impact_energy_per_area":
        fail(f"{what}: the lifters' active cell scalars are "
             f"{active.GetName() if active else None}, not impact_energy_per_area")
    shown = Show(reader, CreateRenderView())
    if list(shown.ColorArrayName) != ["CELLS", "impact_energy_per_area"]:
        fail(f"{what}: opened, it is coloured by {list(shown.ColorArrayName)}")
    if lifters[0].GetCellType(0) != 5:  # VTK_TRIANGLE
        fail(f"{what}: lifter cell type {lifters[0].GetCellType(0)}")


def counts_from_h5(xdmf):
    import re
    import h5py
    text = open(xdmf).read()
    h5 = re.search(r">([^<>:]+\.h5):/particles/final/position<", text).group(1)
    with h5py.File(os.path.join(os.path.dirname(os.path.abspath(xdmf)), h5), "r") as f:
        return f["/particles/final/position"].shape[0], f["/mesh/triangles"].shape[0]


def check_wear(reader, what, n_frames):
    reader.UpdatePipelineInformation()
    times = list(reader.TimestepValues) if reader.TimestepValues else []
    print(what, "wear times", times)
    if len(times) != n_frames:
        fail(f"{what}: {len(times)} time steps, expected {n_frames}")
    want = {"impact_energy_per_area", "abrasion_energy_per_area", "height_loss"}
    loss_range = []
    for t in times:
        reader.UpdatePipeline(t)
        blocks = [b for b in leaves(sm.Fetch(reader)) if b.GetNumberOfCells() > 0]
        if len(blocks) != 1:
            fail(f"{what}: frame at {t}: {len(blocks)} blocks with cells, expected the lifter")
        b = blocks[0]
        if b.GetCellType(0) != 5:  # VTK_TRIANGLE
            fail(f"{what}: frame at {t}: cell type {b.GetCellType(0)}")
        if not want <= arrays(b.GetCellData()):
            fail(f"{what}: frame at {t}: cell arrays {arrays(b.GetCellData())}, want {want}")
        loss_range.append(b.GetCellData().GetArray("height_loss").GetRange())
    print(what, "height_loss ranges", loss_range)
    if loss_range[0] != (0.0, 0.0):
        fail(f"{what}: height_loss of the first frame is {loss_range[0]}, not 0")
    if not loss_range[-1][1] > 0:
        fail(f"{what}: height_loss of the last frame is {loss_range[-1]}: no wear")
    shown = Show(reader, CreateRenderView())
    if list(shown.ColorArrayName) != ["CELLS", "impact_energy_per_area"]:
        fail(f"{what}: opened, it is coloured by {list(shown.ColorArrayName)}")


def main():
    if sys.argv[1] == "--wear":
        path, n_frames = os.path.abspath(sys.argv[2]), int(sys.argv[3])
        check_wear(XDMFReader(FileNames=[path]), "XDMF Reader", n_frames)
        check_wear(Xdmf3ReaderS(FileName=[path]), "Xdmf3 Reader", n_frames)
        print("check_xdmf_paraview: OK")
        return
    xdmf = sys.argv[1]
    path = os.path.abspath(xdmf)
    if "auto" in sys.argv[2:4]:
        n_balls, n_tri = counts_from_h5(path)
    else:
        n_balls, n_tri = int(sys.argv[2]), int(sys.argv[3])
    check_final(XDMFReader(FileNames=[path]), "XDMF Reader", n_balls, n_tri)
    check_final(Xdmf3ReaderS(FileName=[path]), "Xdmf3 Reader", n_balls, n_tri)
    if len(sys.argv) < 5:
        print("check_xdmf_paraview: OK")
        return
    n_frames = int(sys.argv[4])

    t = XDMFReader(FileNames=[path.replace(".xdmf", "_trajectory.xdmf")])
    t.UpdatePipelineInformation()
    times = list(t.TimestepValues) if t.TimestepValues else []
    print("trajectory times", times)
    if len(times) != n_frames:
        fail(f"{len(times)} time steps, expected {n_frames}")
    t.UpdatePipeline(times[-1])
    last = leaves(sm.Fetch(t))
    if not any(b.GetNumberOfPoints() == n_balls and "velocity" in arrays(b.GetPointData())
               for b in last):
        fail("last trajectory frame does not hold the balls with velocities")
    print("check_xdmf_paraview: OK")


main()
