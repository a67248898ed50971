"""taichi-sph: weakly compressible SPH in Taichi with DEM-style walls.

Importing the package does not initialise Taichi; building a :class:`Simulation`
(or calling :func:`taichi_sph.backend.init`) does.  Taichi itself is imported only
when ``Simulation`` or ``SimulationError`` is first used, so the config, schema and
output modules (and ``taichi-sph schema``) load quickly.
"""

from .config import load, validate  # noqa: F401
from .errors import CaseError  # noqa: F401

from ._version import __version__  # noqa: F401


def __getattr__(name):
    if name in ("Simulation", "SimulationError"):
        from . import simulation

        return getattr(simulation, name)
    raise AttributeError(f"module 'taichi_sph' has no attribute {name!r}")
