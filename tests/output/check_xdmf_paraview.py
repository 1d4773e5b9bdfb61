"""Opens XDMF files with ParaView's own XDMF 3 reader (run with pvpython) and checks the number of
points, cells and arrays that it reads. Registered as a test only where pvpython is installed.

usage: pvpython check_xdmf_paraview.py FILE.xdmf N_BALLS N_TRIANGLES N_FRAMES
   (FILE.xdmf holds balls + lifters; FILE_trajectory.xdmf next to it holds N_FRAMES frames)
"""
import os
import sys

from paraview import servermanager as sm
from paraview.simple import Xdmf3ReaderS


def fail(msg):
    print("check_xdmf_paraview: FAIL: " + msg)
    sys.exit(1)


def blocks(data):
    """Leaf datasets of a (multi)block dataset."""
    if data.IsA("vtkMultiBlockDataSet") or data.IsA("vtkCompositeDataSet"):
        it = data.NewIterator()
        it.InitTraversal()
        out = []
        while not it.IsDoneWithTraversal():
            out.append(it.GetCurrentDataObject())
            it.GoToNextItem()
        return out
    return [data]


def main():
    xdmf, n_balls, n_tri, n_frames = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    r = Xdmf3ReaderS(FileName=[os.path.abspath(xdmf)])
    r.UpdatePipeline()
    data = sm.Fetch(r)
    leaves = blocks(data)
    pts = sorted(b.GetNumberOfPoints() for b in leaves)
    cells = sorted(b.GetNumberOfCells() for b in leaves)
    print(f"{xdmf}: {len(leaves)} blocks, points {pts}, cells {cells}")
    balls = [b for b in leaves if b.GetNumberOfPoints() == n_balls and b.GetNumberOfCells() == n_balls]
    lifters = [b for b in leaves if b.GetNumberOfCells() == n_tri and b.GetNumberOfPoints() != n_balls]
    if not balls:
        fail("no block with one vertex cell per ball")
    if not lifters:
        fail("no block with the lifter triangles")
    for name in ("radius", "velocity", "id"):
        if balls[0].GetPointData().GetArray(name) is None:
            fail(f"balls lack point array {name}")
    if balls[0].GetPointData().GetArray("velocity").GetNumberOfComponents() != 3:
        fail("velocity is not a vector")
    if lifters[0].GetCellData().GetArray("impact_energy") is None:
        fail("lifters lack cell array impact_energy")
    if lifters[0].GetCellType(0) != 5:  # VTK_TRIANGLE
        fail(f"lifter cell type {lifters[0].GetCellType(0)} is not a triangle")

    traj = xdmf.replace(".xdmf", "_trajectory.xdmf")
    t = Xdmf3ReaderS(FileName=[os.path.abspath(traj)])
    t.UpdatePipelineInformation()
    times = list(t.TimestepValues) if t.TimestepValues else []
    print(f"{traj}: times {times}")
    if len(times) != n_frames:
        fail(f"{len(times)} time steps, expected {n_frames}")
    t.UpdatePipeline(times[-1])
    last = blocks(sm.Fetch(t))
    if not any(b.GetNumberOfPoints() == n_balls for b in last):
        fail("last frame does not hold the balls")
    print("check_xdmf_paraview: OK")


main()
