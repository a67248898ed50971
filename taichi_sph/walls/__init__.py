"""Walls: geometry (host) -> voxelised distance grid -> Taichi sampling -> contact laws.

- :mod:`.geometry` primitives and triangle meshes with exact closest-point queries (numpy)
- :mod:`.mesh`     mesh files: reading, transforms, repair, the 2D section z = 0 (trimesh)
- :mod:`.build`    a case's walls -> contact surfaces, their grid boxes, checks, voxelisation
- :mod:`.sdf`      narrow-band node grids of primitives, and of meshes with the cache
- :mod:`.mesh_sdf` the Taichi mesh voxeliser
- :mod:`.field`    the grids in Taichi fields, trilinear sampling, wall poses
- :mod:`.motion`   prescribed rigid motion of a wall
- :mod:`.contact`  eqs. (2-49)..(2-52) of docs/walls.md: normal spring-dashpot, tangential force
- :mod:`.wall_laws` the law of the wall and the thermal wall function (2-53..2-57), one
  implementation for Python and kernels
- :mod:`.loads`    contacts mapped onto a wall's faces (wall-load files)
"""
