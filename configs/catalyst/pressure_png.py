# script-version: 2
# sph Catalyst pipeline: a PNG of the particles coloured by pressure, every call the run makes
# (catalyst.interval steps), into <out>/catalyst/pressure_NNNNNN.png (NNNNNN: the step).
# Fluid particles are coloured by pressure (Pa, the colour range that of the current call),
# wall particles drawn small and grey. Runs on every MPI rank; ParaView composites the ranks'
# pieces into one image (written by rank 0).
#
#   [catalyst]
#   scripts = ["configs/catalyst/pressure_png.py"]
#   interval = 10
from paraview.simple import *  # noqa: F401,F403 (the ParaView scripting API)
from paraview import catalyst

# The channel sph hands its particles on: one vtkPolyData piece per rank, a vertex cell per
# particle, point arrays velocity, density, pressure, id, kind (0 fluid, 1 wall), surface.
particles = TrivialProducer(registrationName="input")

options = catalyst.Options()
options.GlobalTrigger = "TimeStep"  # run on every call the simulation makes

RESOLUTION = [960, 540]
_view = None
_fluid_display = None


def _setup():
    # Views are made at the first call, not at import: the render window needs the first data.
    global _view, _fluid_display
    fluid = Threshold(registrationName="fluid", Input=particles)
    fluid.Scalars = ["POINTS", "kind"]
    fluid.LowerThreshold = 0
    fluid.UpperThreshold = 0
    walls = Threshold(registrationName="walls", Input=particles)
    walls.Scalars = ["POINTS", "kind"]
    walls.LowerThreshold = 1
    walls.UpperThreshold = 1

    _view = CreateView("RenderView")
    _view.ViewSize = RESOLUTION
    _view.OrientationAxesVisibility = 0
    _view.Background = [1.0, 1.0, 1.0]
    try:  # ParaView 5.10+: the background is the palette's unless told otherwise
        _view.UseColorPaletteForBackground = 0
    except AttributeError:
        pass

    wall_display = Show(walls, _view)
    wall_display.SetRepresentationType("Points")
    wall_display.PointSize = 1
    wall_display.ColorArrayName = ["POINTS", ""]
    wall_display.AmbientColor = [0.6, 0.6, 0.6]
    wall_display.DiffuseColor = [0.6, 0.6, 0.6]

    _fluid_display = Show(fluid, _view)
    _fluid_display.SetRepresentationType("Points")
    _fluid_display.PointSize = 3
    ColorBy(_fluid_display, ("POINTS", "pressure"))
    lut = GetColorTransferFunction("pressure")
    lut.ApplyPreset("Cool to Warm", True)
    _fluid_display.SetScalarBarVisibility(_view, True)
    bar = GetScalarBar(lut, _view)
    bar.Title = "pressure (Pa)"
    bar.ComponentTitle = ""
    bar.TitleColor = [0, 0, 0]
    bar.LabelColor = [0, 0, 0]

    # An oblique view from the front left, fitted to the data (tank and water).
    _view.CameraPosition = [1.0, -1.6, 0.9]
    _view.CameraFocalPoint = [0.0, 0.0, 0.0]
    _view.CameraViewUp = [0.0, 0.0, 1.0]
    _view.ResetCamera(False)


def catalyst_execute(info):
    if _view is None:
        _setup()
    _view.ViewTime = info.time
    _fluid_display.RescaleTransferFunctionToDataRange(False, True)
    SaveScreenshot("pressure_%06d.png" % info.timestep, _view, ImageResolution=RESOLUTION)
