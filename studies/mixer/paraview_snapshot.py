"""A picture of a mixer run in ParaView, as a user would set it up by hand: the solids as spheres of their
own radius coloured by species, the liquid particles as small blue points, seen from above at an angle.

    xvfb-run -a -s "-screen 0 1600x1200x24" /usr/bin/python3 studies/mixer/paraview_snapshot.py RESULT.h5 OUT.png [--time T]

(`xvfb-run` gives Debian's ParaView a display to render into on a machine without one; Debian package
`xvfb`.) It reads the views RESULT.mixer_solids.xdmf and RESULT.mixer_liquid.xdmf that every mixer run
writes beside RESULT.h5 (sphdem.liquid.xdmf). T [s] defaults to the last frame.
"""
import argparse
import os

import h5py
from paraview import simple as pv


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("result", help="RESULT.h5 of a mixer run")
    ap.add_argument("png")
    ap.add_argument("--time", type=float, default=None, help="frame time [s] (default: the last)")
    ap.add_argument("--size", type=int, nargs=2, default=(1200, 900), metavar=("W", "H"))
    args = ap.parse_args()

    # Absolute: given a bare file name, ParaView 5.11's Xdmf3 reader looks for "VIEW.xdmfRESULT.h5".
    stem = os.path.splitext(os.path.abspath(args.result))[0]
    solids = pv.OpenDataFile(stem + ".mixer_solids.xdmf")
    liquid = pv.OpenDataFile(stem + ".mixer_liquid.xdmf")
    t = args.time if args.time is not None else solids.TimestepValues[-1]
    view = pv.CreateView("RenderView")
    view.ViewSize = list(args.size)
    view.ViewTime = t
    view.UseColorPaletteForBackground = 0
    view.Background = [1.0, 1.0, 1.0]
    view.OrientationAxesVisibility = 0

    shown = pv.Show(solids, view)
    shown.SetRepresentationType("Point Gaussian")
    shown.ScaleByArray = 1
    shown.SetScaleArray = ["POINTS", "radius"]
    shown.UseScaleFunction = 0  # each point's radius [m] is its solid's radius itself
    shown.GaussianRadius = 1.0
    shown.ShaderPreset = "Sphere"
    pv.ColorBy(shown, ("POINTS", "species"))
    species = pv.GetColorTransferFunction("species")
    species.InterpretValuesAsCategories = 1
    species.Annotations = ["0", "species 0", "1", "species 1"]
    species.IndexedColors = [0.85, 0.33, 0.10, 0.45, 0.45, 0.45]
    shown.SetScalarBarVisibility(view, True)
    bar = pv.GetScalarBar(species, view)
    bar.TitleColor = bar.LabelColor = [0.0, 0.0, 0.0]

    with h5py.File(args.result, "r") as f:
        spacing = float(f["parameters"].attrs["particle_spacing"])  # [m]
    wet = pv.Show(liquid, view)
    wet.SetRepresentationType("Point Gaussian")
    wet.ShaderPreset = "Sphere"
    wet.GaussianRadius = 0.5 * spacing
    wet.Opacity = 0.5
    wet.ColorArrayName = ["POINTS", ""]  # one colour, not an array
    wet.AmbientColor = wet.DiffuseColor = [0.12, 0.47, 0.71]

    if os.path.exists(stem + ".walls.xdmf"):  # the vessel as its dummy wall particles, faint
        walls = pv.Show(pv.OpenDataFile(stem + ".walls.xdmf"), view)
        walls.SetRepresentationType("Points")
        walls.PointSize = 1
        walls.ColorArrayName = ["POINTS", ""]
        walls.AmbientColor = walls.DiffuseColor = [0.6, 0.6, 0.6]
        walls.Opacity = 0.25

    view.ResetCamera()
    camera = view.GetActiveCamera()
    camera.Elevation(-55)
    camera.Azimuth(20)
    view.ResetCamera()
    pv.Render(view)
    pv.SaveScreenshot(args.png, view, ImageResolution=list(args.size))
    print(f"{args.png}: t = {t:.3f} s")


if __name__ == "__main__":
    main()
