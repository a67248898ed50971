"""taichi-sph: weakly compressible SPH in Taichi with DEM-style walls.

Importing the package does not initialise Taichi; building a :class:`Simulation`
(or calling :func:`taichi_sph.backend.init`) does.
"""

from .config import CaseError, load, validate  # noqa: F401
from .simulation import Simulation, SimulationError  # noqa: F401

__version__ = "0.1.0"
