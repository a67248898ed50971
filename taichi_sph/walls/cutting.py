"""Thin walls that cut element-element interactions (``walls.cut_interactions``).

Per step, each element samples the nearest cutting surface (distance and normal); a pair
is skipped in both neighbour loops when the segment between its elements crosses that
wall.  Without a cutting wall nothing here is compiled.
"""

import numpy as np
import taichi as ti

NO_CUTTING_WALL = 1e30  # [m] distance stored when no cutting surface is within its band


@ti.data_oriented
class ThinWalls:
    def __init__(self, dim, state, walls, wall_configs, real):
        """walls: the WallSet; wall_configs: the case's [[walls]]."""
        self.dim = dim
        self.state = state
        self.walls = walls
        self.surfaces = [k for k in range(walls.n_surfaces)
                         if wall_configs[int(walls.owner[k])].cut_interactions]
        self.active = len(self.surfaces) > 0
        if self.active:
            self.surface_list = ti.field(ti.i32, len(self.surfaces))
            self.surface_list.from_numpy(np.array(self.surfaces, np.int32))
            self.d = ti.field(real, state.capacity)  # [m]
            self.n = ti.Vector.field(dim, real, state.capacity)

    @ti.func
    def sample(self, i):
        """Distance [m] and normal of the nearest cutting surface at element i."""
        best = NO_CUTTING_WALL
        nb = ti.Vector.zero(float, self.dim)
        for k in range(ti.static(len(self.surfaces))):
            d, n, hit = self.walls.sample(self.surface_list[k], self.state.x[i])
            if hit and ti.abs(d) < best:
                best = ti.abs(d)
                nb = n
        self.d[i] = best
        self.n[i] = nb

    @ti.func
    def crosses(self, i, j, xij):
        """Whether the segment i-j (x_ij = x_i - x_j) crosses a cutting wall: i and j see
        it from opposite sides (normals opposed) and each lies behind the other's tangent
        plane of the wall, (x_j - p_i) . n_i < 0 with p_i = x_i - d_i n_i, and the same
        for j; two elements on opposite faces of a channel are in front of both."""
        cross = False
        if ti.static(self.active):
            ni = self.n[i]
            nj = self.n[j]
            if ni.dot(nj) < 0.0 and self.d[i] - xij.dot(ni) < 0.0 and self.d[j] + xij.dot(nj) < 0.0:
                cross = True
        return cross
