# script-version: 2
# sph Catalyst pipeline: VTK extracts of the particles, every call the run makes
# (catalyst.interval steps), into <out>/catalyst/ (NNNNNN: the step):
#   particles_NNNNNN.pvtp  every particle (fluid and wall), with all point arrays
#   surface_NNNNNN.pvtp    the free-surface fluid particles only (point array surface = 1)
# Parallel XML polydata, at any rank count: the .pvtp names one .vtp piece per MPI rank
# (particles_NNNNNN/particles_NNNNNN_R.vtp, each rank writes its own). Open the .pvtp in
# ParaView (or a piece .vtp alone).
#
#   [catalyst]
#   scripts = ["configs/catalyst/particles_vtp.py"]
#   interval = 10
from paraview.simple import *  # noqa: F401,F403 (the ParaView scripting API)
from paraview import catalyst

# The channel sph hands its particles on (configs/catalyst/pressure_png.py says what it holds).
particles = TrivialProducer(registrationName="input")

options = catalyst.Options()
options.GlobalTrigger = "TimeStep"  # run on every call the simulation makes

_surface = None


def _setup():
    global _surface
    # Threshold keeps vertex cells whose point has surface = 1 (wall particles have 0); the
    # surface filter turns its unstructured grid back into polydata for the .vtp writer.
    flagged = Threshold(registrationName="surface_threshold", Input=particles)
    flagged.Scalars = ["POINTS", "surface"]
    flagged.LowerThreshold = 1
    flagged.UpperThreshold = 1
    _surface = ExtractSurface(registrationName="surface", Input=flagged)


def catalyst_execute(info):
    if _surface is None:
        _setup()
    SaveData("particles_%06d.pvtp" % info.timestep, proxy=particles)
    SaveData("surface_%06d.pvtp" % info.timestep, proxy=_surface)
