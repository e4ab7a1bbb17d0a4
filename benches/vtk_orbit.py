"""VTK's mesh path on isocast's orbit views: flying edges at a new iso value, then each
view drawn by OpenGL and read back (as isocast's frames are), timed on the wall clock.

Usage: python vtk_orbit.py --data bonsai.raw --dims 256,256,256 --iso 40
           --eyes isocast.json --json out.json
`--eyes` is the JSON of `isocast render --orbit N --json`: its frames' eyes (voxel-index
units, unit spacing), the volume's centre as the point looked at, +z up, its fov.
"""

import argparse
import json
import statistics
import time

import vtk
from vtk.util import numpy_support
import numpy as np


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", required=True)
    parser.add_argument("--dims", required=True)
    parser.add_argument("--iso", type=float, required=True)
    parser.add_argument("--eyes", required=True)
    parser.add_argument("--json", required=True)
    args = parser.parse_args()
    dims = [int(d) for d in args.dims.split(",")]
    views = json.load(open(args.eyes))
    width, height, fov = views["width"], views["height"], views["fov"]

    samples = np.fromfile(args.data, dtype=np.uint8)
    image = vtk.vtkImageData()
    image.SetDimensions(*dims)
    image.SetSpacing(1.0, 1.0, 1.0)
    array = numpy_support.numpy_to_vtk(samples, deep=True, array_type=vtk.VTK_UNSIGNED_CHAR)
    image.GetPointData().SetScalars(array)

    contour = vtk.vtkFlyingEdges3D()
    contour.SetInputData(image)
    contour.ComputeNormalsOn()
    # Extract once at another value first, so the timed extraction is a change of iso
    # value on a warm filter (as a slider drag is), not the first run.
    contour.SetValue(0, args.iso + 10.0)
    contour.Update()
    started = time.perf_counter()
    contour.SetValue(0, args.iso)
    contour.Update()
    extract_ms = (time.perf_counter() - started) * 1e3
    triangles = contour.GetOutput().GetNumberOfCells()

    mapper = vtk.vtkPolyDataMapper()
    mapper.SetInputConnection(contour.GetOutputPort())
    mapper.ScalarVisibilityOff()
    actor = vtk.vtkActor()
    actor.SetMapper(mapper)
    renderer = vtk.vtkRenderer()
    renderer.AddActor(actor)
    renderer.SetBackground(0.0, 0.0, 0.0)
    window = vtk.vtkRenderWindow()
    window.SetOffScreenRendering(1)
    window.SetSize(width, height)
    window.AddRenderer(renderer)
    camera = renderer.GetActiveCamera()
    camera.SetViewAngle(fov)
    centre = [(d - 1) / 2.0 for d in dims]
    camera.SetFocalPoint(*centre)
    camera.SetViewUp(0.0, 0.0, 1.0)

    frames, drawn = [], []
    for frame in views["frames"]:
        camera.SetPosition(*frame["eye"])
        renderer.ResetCameraClippingRange()
        started = time.perf_counter()
        window.Render()
        window.WaitForCompletion()
        drawn.append((time.perf_counter() - started) * 1e3)
        # The pixels back on the host, as isocast's frames are.
        window.GetRGBACharPixelData(0, 0, width - 1, height - 1, 0)
        frames.append((time.perf_counter() - started) * 1e3)
    lines = window.ReportCapabilities().splitlines()
    result = {
        "renderer": [l.strip() for l in lines if "renderer string" in l or "version string" in l and "OpenGL" in l],
        "drawn_ms": drawn,
        "drawn_ms_median": statistics.median(drawn),
        "vtk": vtk.vtkVersion.GetVTKVersion(),
        "triangles": triangles,
        "extract_ms": extract_ms,
        "frame_ms": frames,
        "frame_ms_median": statistics.median(frames),
    }
    json.dump(result, open(args.json, "w"), indent=1)


if __name__ == "__main__":
    main()
