"""Wall distance grids in Taichi fields and their sampling in a ``ti.func``.

All walls' nodes live in one concatenated field; per-wall origin, spacing, node counts
and start index are small fields.  Outside a wall's grid the sample reports no contact
(``hit = 0``): no force, no crash.
"""


import numpy as np
import taichi as ti

from ..backend import numpy_real

SIDE_CODE = {"outside": 1, "inside": -1, "both": 0}
MIN_OFFSET = 1e-9  # [m] an element this close to the surface has no defined normal


@ti.data_oriented
class WallSet:
    def __init__(self, dim: int, grids: list, sides: list[str], owners: list[int], n_walls: int, real):
        """One entry per contact surface: its grid, fluid side and owning wall."""
        self.dim = dim
        self.n_surfaces = len(grids)
        self.n_walls = n_walls
        nw = max(1, self.n_surfaces)
        total = max(1, sum(g.n_nodes for g in grids))
        self.total_nodes = total
        self.phi = ti.field(real, total)
        self.offset = ti.Vector.field(dim, real, total)
        self.origin = ti.Vector.field(dim, real, nw)
        self.inv_voxel = ti.field(real, nw)
        self.nodes = ti.Vector.field(dim, ti.i32, nw)
        self.first = ti.field(ti.i32, nw)
        self.side = ti.field(ti.i32, nw)
        self.owner = ti.field(ti.i32, nw)
        # rigid pose of each wall's frame (moving walls slot in here): x_wall = x - shift
        self.shift = ti.Vector.field(dim, real, max(1, n_walls))
        self.velocity = ti.Vector.field(dim, real, max(1, n_walls))
        if self.n_surfaces:
            npr = numpy_real()
            self.phi.from_numpy(np.concatenate([g.phi for g in grids]).astype(npr))
            self.offset.from_numpy(np.concatenate([g.offset for g in grids]).astype(npr))
            self.origin.from_numpy(np.stack([g.origin for g in grids]).astype(npr))
            self.inv_voxel.from_numpy(np.array([1.0 / g.voxel for g in grids], npr))
            self.nodes.from_numpy(np.array([g.shape for g in grids], np.int32))
            self.first.from_numpy(np.cumsum([0] + [g.n_nodes for g in grids[:-1]]).astype(np.int32))
            self.side.from_numpy(np.array([SIDE_CODE[s] for s in sides], np.int32))
            self.owner.from_numpy(np.array(owners, np.int32))

    def bytes(self, real_bytes: int) -> int:
        return self.total_nodes * real_bytes * (1 + self.dim)

    @ti.func
    def sample(self, w, x):
        """Distance d [m] from surface w on the fluid side (< 0 once through a closed
        wall), unit normal n towards the fluid, and hit = 1 inside the grid."""
        u = (x - self.shift[self.owner[w]] - self.origin[w]) * self.inv_voxel[w]
        hit = 1
        base = ti.Vector([0] * self.dim)
        frac = ti.Vector([0.0] * self.dim)
        for a in ti.static(range(self.dim)):
            fa = ti.floor(u[a])
            if not (fa >= 0 and fa < self.nodes[w][a] - 1):  # also rejects NaN
                hit = 0
            base[a] = ti.cast(fa, ti.i32)
            frac[a] = u[a] - fa
        d = 0.0
        n = ti.Vector([0.0] * self.dim)
        if hit:
            phi = 0.0
            off = ti.Vector([0.0] * self.dim)
            n_neg = 0
            for c in ti.static(ti.grouped(ti.ndrange(*([2] * self.dim)))):
                wgt = 1.0
                idx = 0
                stride = 1
                for a in ti.static(range(self.dim)):
                    if ti.static(c[a] == 1):
                        wgt *= frac[a]
                    else:
                        wgt *= 1.0 - frac[a]
                    idx += (base[a] + c[a]) * stride
                    stride *= self.nodes[w][a]
                k = self.first[w] + idx
                phi += wgt * self.phi[k]
                off += wgt * self.offset[k]
                if self.phi[k] < 0.0:
                    n_neg += 1
            length = off.norm()
            if length < MIN_OFFSET:
                hit = 0
            else:
                # corners on one side: the interpolated distance is accurate, also in a
                # concave corner where offsets to different faces average to a short
                # vector; corners on both sides (the element is at the surface, or by
                # the rim of an open surface): the offset is exact, phi is not
                dist = ti.abs(phi)
                if n_neg > 0 and n_neg < ti.static(2 ** self.dim):
                    dist = length
                s = 1.0  # +1 on the fluid side, -1 on the solid side of a closed wall
                if self.side[w] != 0:
                    s = 1.0 * self.side[w] * ti.select(phi >= 0.0, 1.0, -1.0)
                d = s * dist
                n = (-s / length) * off
        return d, n, hit
