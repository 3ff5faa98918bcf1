"""A ParaView screenshot of a run, opened with ParaView's own default reader for
``trajectory.xdmf`` (Xdmf3ReaderS in 5.11): the frame at mid-run, points coloured
by |velocity|, the walls from ``sphrun export`` (walls.vtp) as wireframe.

    sphrun export RUN -f vtu
    xvfb-run -a pvpython benchmarks/paraview_screenshot.py RUN/trajectory.xdmf RUN/export/walls.vtp out.png

(results/screenshots/paraview_funnel.png is configs/funnel.yaml's run.)
"""

import sys

from paraview.simple import (ColorBy, GetActiveViewOrCreate, GetAnimationScene, OpenDataFile, SaveScreenshot,
                             Show)


def main(xdmf: str, walls: str, png: str) -> None:
    r = OpenDataFile(xdmf)
    r.UpdatePipelineInformation()
    times = r.TimestepValues
    GetAnimationScene().UpdateAnimationUsingDataTimeSteps()
    view = GetActiveViewOrCreate("RenderView")
    view.ViewSize = [1000, 750]
    view.ViewTime = times[len(times) // 2]
    d = Show(r, view)
    d.SetRepresentationType("Points")
    d.PointSize = 3
    ColorBy(d, ("POINTS", "velocity", "Magnitude"))
    d.RescaleTransferFunctionToDataRange(True, False)
    d.SetScalarBarVisibility(view, True)
    w = Show(OpenDataFile(walls), view)
    w.SetRepresentationType("Wireframe")
    w.AmbientColor = w.DiffuseColor = [0.2, 0.2, 0.2]
    view.CameraPosition, view.CameraFocalPoint, view.CameraViewUp = [2.6, -2.0, 1.6], [0.5, 0.5, 0.5], [0, 0, 1]
    print("reader", r.GetXMLName(), "frames", len(times), "time shown", view.ViewTime)
    SaveScreenshot(png, view, ImageResolution=[1000, 750])


if __name__ == "__main__":
    main(*sys.argv[1:4])
