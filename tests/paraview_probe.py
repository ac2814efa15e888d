"""Opens an XDMF view with ParaView's Python module, as a user's ParaView would, in its own process
(ParaView's VTK and MPI stay out of pytest's). `probe(view)` returns what the child prints: the reader,
the time steps, and for the first and the last step every block's point and cell count, its point arrays
(components, sum) and the sum of its point coordinates."""
import json
import subprocess
import sys


def probe(view) -> dict:
    run = subprocess.run([sys.executable, __file__, str(view)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, f"ParaView could not read {view}:\n{run.stderr[-3000:]}"
    return json.loads(run.stdout.strip().splitlines()[-1])


def _blocks(data, out):
    from vtk.util.numpy_support import vtk_to_numpy
    if data.IsA("vtkCompositeDataSet"):
        it = data.NewIterator()
        it.InitTraversal()
        while not it.IsDoneWithTraversal():
            _blocks(it.GetCurrentDataObject(), out)
            it.GoToNextItem()
        return out
    pd = data.GetPointData()
    arrays = {pd.GetArrayName(i): [pd.GetArray(i).GetNumberOfComponents(),
                                   float(vtk_to_numpy(pd.GetArray(i)).astype(float).sum())]
              for i in range(pd.GetNumberOfArrays())}
    points = data.GetPoints()
    out.append({"points": data.GetNumberOfPoints(), "cells": data.GetNumberOfCells(), "arrays": arrays,
                "coordinate_sum": float(vtk_to_numpy(points.GetData()).astype(float).sum()) if points else 0.0})
    return out


def main(view: str) -> None:
    from paraview import servermanager
    from paraview.simple import OpenDataFile
    reader = OpenDataFile(view)
    if reader is None:
        raise SystemExit(f"ParaView has no reader for {view}")
    times = [float(t) for t in getattr(reader, "TimestepValues", [])]
    steps = []
    for t in (times[:1] + times[-1:]) if times else [None]:
        reader.UpdatePipeline() if t is None else reader.UpdatePipeline(t)
        steps.append(_blocks(servermanager.Fetch(reader), []))
    print(json.dumps({"reader": reader.GetXMLName(), "times": times, "steps": steps}))


if __name__ == "__main__":
    main(sys.argv[1])
