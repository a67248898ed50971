"""Voxelisation: a wall shape sampled on a regular node grid.

Each node stores the signed distance ``phi`` to the surface and the offset vector from
the node to the closest surface point.  The normal comes from the interpolated offset:
exact for a flat wall, and across an open surface the offset turns smoothly through
zero, so the normal flips to the element's side by itself.  Near a vertex the offset
field bends inside a voxel cell and the normal errs by roughly 14 deg * voxel / r at a
distance r from it (tests/test_wall_field.py); the distance stays within half a voxel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import Plane, Shape


@dataclass
class VoxelGrid:
    origin: np.ndarray  # (D,) position of node 0 [m]
    voxel: float  # node spacing [m]
    shape: tuple  # nodes per axis
    phi: np.ndarray  # (nodes,) signed distance [m], x index fastest
    offset: np.ndarray  # (nodes, D) closest point minus node position [m]

    @property
    def n_nodes(self) -> int:
        return int(np.prod(self.shape))

    def node_positions(self) -> np.ndarray:
        axes = [self.origin[a] + self.voxel * np.arange(n) for a, n in enumerate(self.shape)]
        mesh = np.meshgrid(*axes, indexing="ij")
        return np.stack([m.ravel(order="F") for m in mesh], axis=1)


def grid_extent(shape: Shape, domain_lo, domain_hi, margin: float):
    """Box to voxelise: the surface's bounds within the domain, grown by `margin` [m]."""
    dlo = np.asarray(domain_lo, float) - margin
    dhi = np.asarray(domain_hi, float) + margin
    b = shape.bounds()
    if b is None:
        lo, hi = dlo.copy(), dhi.copy()
        if isinstance(shape, Plane):
            for a, na in enumerate(shape.normal):
                if abs(na) > 0.999:  # axis-aligned plane: a thin slab is enough
                    lo[a] = shape.point[a] - margin
                    hi[a] = shape.point[a] + margin
        return lo, hi
    lo = np.maximum(b[0] - margin, dlo)
    hi = np.minimum(b[1] + margin, dhi)
    return lo, np.maximum(hi, lo)


def voxelise(shape: Shape, lo, hi, voxel: float) -> VoxelGrid:
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    n = tuple(int(np.ceil((b - a) / voxel)) + 1 for a, b in zip(lo, hi))
    n = tuple(max(2, k) for k in n)
    grid = VoxelGrid(origin=lo, voxel=float(voxel), shape=n, phi=np.empty(0), offset=np.empty((0, len(n))))
    nodes = grid.node_positions()
    q, phi = shape.closest(nodes)
    grid.phi = phi
    grid.offset = q - nodes
    return grid
