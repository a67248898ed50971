"""Wall distance grids in Taichi fields and their sampling in a ``ti.func``.

All surfaces' stored bricks live in one concatenated node field, their brick tables in
one slot field; per-surface origin, spacing, node and brick counts and start indices
are small fields (layout: :mod:`.sdf`).  Outside a surface's grid, or in a cell with a
corner in a brick that is not stored (farther than the band from the surface), the
sample reports no contact (``hit = 0``): no force, no crash.

Each wall has a rigid pose (a moving wall, :mod:`.motion`): its grids stay in the
wall's frame at t = 0, ``x_world = rot x_0 + trans``; the sample maps the element into
that frame and the normal back.  The wall velocity at a point is ``lin + spin x``.
"""


import numpy as np
import taichi as ti

from ..backend import numpy_real
from .sdf import BRICK

SIDE_CODE = {"outside": 1, "inside": -1, "both": 0}
MIN_OFFSET = 1e-9  # [m] an element this close to the surface has no defined normal


@ti.data_oriented
class WallSet:
    def __init__(self, dim: int, grids: list, sides: list[str], owners: list[int], n_walls: int, real,
                 moving: bool = False, kernel_volume: bool = False):
        """One entry per contact surface: its grid, fluid side and owning wall.
        `moving`: some wall moves (compiles the pose transform into the sampling);
        `kernel_volume`: hold the cut-off kernel field P per node (:mod:`.kernel_volume`)."""
        self.dim = dim
        self.moving = bool(moving)
        self.n_surfaces = len(grids)
        self.n_walls = n_walls
        nw = max(1, self.n_surfaces)
        total = max(1, sum(g.n_nodes for g in grids))
        total_bricks = max(1, sum(len(g.slot) for g in grids))
        self.total_nodes = total
        self.total_bricks = total_bricks
        self.phi = ti.field(real, total)
        self.offset = ti.Vector.field(dim, real, total)
        self.kernel_volume = bool(kernel_volume)
        kv_nodes = total if self.kernel_volume else 1
        self.push = ti.Vector.field(dim, real, kv_nodes)  # P [1/m], wall frame
        self.moment = ti.Matrix.field(dim, dim, real, kv_nodes)  # B [-], wall frame
        self.slot = ti.field(ti.i32, total_bricks)
        self.origin = ti.Vector.field(dim, real, nw)
        self.inv_voxel = ti.field(real, nw)
        self.nodes = ti.Vector.field(dim, ti.i32, nw)
        self.bricks = ti.Vector.field(dim, ti.i32, nw)
        self.first = ti.field(ti.i32, nw)
        self.first_brick = ti.field(ti.i32, nw)
        self.side = ti.field(ti.i32, nw)
        self.owner = ti.field(ti.i32, nw)
        nwall = max(1, n_walls)
        # pose of each wall: x_world = rot x_0 + trans; velocity lin + spin x [m/s]
        self.rot = ti.Matrix.field(dim, dim, real, nwall)
        self.trans = ti.Vector.field(dim, real, nwall)
        self.spin = ti.Matrix.field(dim, dim, real, nwall)
        self.lin = ti.Vector.field(dim, real, nwall)
        npr = numpy_real()
        self.rot.from_numpy(np.tile(np.eye(dim), (nwall, 1, 1)).astype(npr))
        if self.n_surfaces:
            if total > 2 ** 31 - 1 or total_bricks > 2 ** 31 - 1:
                raise ValueError(f"wall grids of {total} nodes exceed the 2^31 a Taichi index can address")
            self.phi.from_numpy(np.concatenate([g.phi for g in grids]).astype(npr))
            self.offset.from_numpy(np.concatenate([g.offset for g in grids]).astype(npr))
            self.slot.from_numpy(np.concatenate([g.slot for g in grids]).astype(np.int32))
            self.origin.from_numpy(np.stack([g.origin for g in grids]).astype(npr))
            self.inv_voxel.from_numpy(np.array([1.0 / g.voxel for g in grids], npr))
            self.nodes.from_numpy(np.array([g.shape for g in grids], np.int32))
            self.bricks.from_numpy(np.array([g.bricks for g in grids], np.int32))
            self.first.from_numpy(np.cumsum([0] + [g.n_nodes for g in grids[:-1]]).astype(np.int32))
            self.first_brick.from_numpy(np.cumsum([0] + [len(g.slot) for g in grids[:-1]]).astype(np.int32))
            self.side.from_numpy(np.array([SIDE_CODE[s] for s in sides], np.int32))
            self.owner.from_numpy(np.array(owners, np.int32))

    def bytes(self, real_bytes: int) -> int:
        per_node = 1 + self.dim + (self.dim + self.dim ** 2 if self.kernel_volume else 0)
        return self.total_nodes * real_bytes * per_node + 4 * self.total_bricks

    def set_poses(self, rot: np.ndarray, trans: np.ndarray, lin: np.ndarray, spin: np.ndarray) -> None:
        """All walls' poses and velocity fields at once: arrays (n_walls, D, D) / (n_walls, D)."""
        npr = numpy_real()
        self.rot.from_numpy(np.ascontiguousarray(rot, npr))
        self.trans.from_numpy(np.ascontiguousarray(trans, npr))
        self.lin.from_numpy(np.ascontiguousarray(lin, npr))
        self.spin.from_numpy(np.ascontiguousarray(spin, npr))

    @ti.func
    def velocity_at(self, wall, x):
        """Velocity [m/s] of wall `wall` at the world point x."""
        v = ti.Vector.zero(float, self.dim)
        if ti.static(self.moving):
            v = self.lin[wall] + self.spin[wall] @ x
        return v

    @ti.func
    def brick_slot(self, w, idx):
        """Slot of the brick holding node idx of surface w: its stored index, or ABSENT_*."""
        bl = 0
        for a in ti.static(range(self.dim)):
            ax = ti.static(self.dim - 1 - a)
            bl = bl * self.bricks[w][ax] + idx[ax] // BRICK
        return self.slot[self.first_brick[w] + bl]

    @ti.func
    def storage_index(self, w, s, idx):
        """Storage index of node idx of surface w in its stored brick s."""
        ll = 0
        for a in ti.static(range(self.dim)):
            ax = ti.static(self.dim - 1 - a)
            ll = ll * BRICK + idx[ax] % BRICK
        return self.first[w] + s * ti.static(BRICK ** self.dim) + ll

    @ti.func
    def node(self, w, idx):
        """Storage index of node idx of surface w, or -1 when its brick is not stored."""
        s = self.brick_slot(w, idx)
        k = -1
        if s >= 0:
            k = self.storage_index(w, s, idx)
        return k

    @ti.func
    def cell(self, w, x):
        """The grid cell of surface w holding the world point x: its first node, the
        fractions along each axis, and 1 when the whole cell lies in the grid (NaN: 0)."""
        xl = x
        if ti.static(self.moving):
            wall = self.owner[w]
            xl = self.rot[wall].transpose() @ (x - self.trans[wall])
        u = (xl - self.origin[w]) * self.inv_voxel[w]
        inside = 1
        base = ti.Vector([0] * self.dim)
        frac = ti.Vector([0.0] * self.dim)
        for a in ti.static(range(self.dim)):
            fa = ti.floor(u[a])
            if not (fa >= 0 and fa < self.nodes[w][a] - 1):  # also rejects NaN
                inside = 0
            base[a] = ti.cast(fa, ti.i32)
            frac[a] = u[a] - fa
        return base, frac, inside

    @ti.func
    def corner_weight(self, c: ti.template(), frac):
        """Trilinear weight of the cell corner c (a static 0/1 index vector)."""
        wgt = 1.0
        for a in ti.static(range(self.dim)):
            if ti.static(c[a] == 1):
                wgt *= frac[a]
            else:
                wgt *= 1.0 - frac[a]
        return wgt

    @ti.func
    def sample(self, w, x):
        """Distance d [m] from surface w on the fluid side (< 0 once through a closed
        wall), unit normal n towards the fluid, and hit = 1 inside the stored band."""
        base, frac, hit = self.cell(w, x)
        d = 0.0
        n = ti.Vector([0.0] * self.dim)
        if hit:
            phi = 0.0
            off = ti.Vector([0.0] * self.dim)
            n_neg = 0
            for c in ti.static(ti.grouped(ti.ndrange(*([2] * self.dim)))):
                wgt = self.corner_weight(c, frac)
                k = self.node(w, base + c)
                if k < 0:
                    hit = 0
                else:
                    phi += wgt * self.phi[k]
                    off += wgt * self.offset[k]
                    if self.phi[k] < 0.0:
                        n_neg += 1
            length = off.norm()
            if length < MIN_OFFSET:
                hit = 0
            if hit:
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
                if ti.static(self.moving):
                    n = self.rot[self.owner[w]] @ n
        return d, n, hit

    @ti.func
    def kernel_volume_at(self, w, x, with_moment: ti.template()):
        """The cut-off kernel field P [1/m] and (with_moment, else 0) moment B [-] of surface
        w at the world point x (trilinear in the stored nodes; 0 where a corner is not stored)."""
        base, frac, inside = self.cell(w, x)
        p = ti.Vector.zero(float, self.dim)
        b = ti.Matrix.zero(float, self.dim, self.dim)
        if inside:
            for c in ti.static(ti.grouped(ti.ndrange(*([2] * self.dim)))):
                wgt = self.corner_weight(c, frac)
                k = self.node(w, base + c)
                if k >= 0:
                    p += wgt * self.push[k]
                    if ti.static(with_moment):
                        b += wgt * self.moment[k]
            if ti.static(self.moving):
                rot = self.rot[self.owner[w]]
                p = rot @ p
                if ti.static(with_moment):
                    b = rot @ b @ rot.transpose()
        return p, b
