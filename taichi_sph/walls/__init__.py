"""Walls: geometry (host) -> voxelised distance grid -> Taichi sampling -> contact laws.

- :mod:`.geometry` primitives with exact closest-point queries (numpy)
- :mod:`.sdf`      voxelisation of a shape onto a node grid
- :mod:`.field`    the grids in Taichi fields and their trilinear sampling
- :mod:`.contact`  eqs. (2-49)/(2-50) of WALLS.md
"""

from .geometry import make_shape  # noqa: F401
