"""Particle shifting (``method.particle_shifting``, off by default): after each step every
element moves down the gradient of the element concentration,

    dr_i = -A h |v_i| dt grad C_i,     C_i = sum_j V_j W_ij (+ the walls' share),

the Fickian shifting of Lind et al. (2012) with the velocity-scaled coefficient of Skillen et
al. (2013): A [-] is the key's value, h the smoothing length, V_j = m / rho_j.  An element at
rest does not move.  At a wall the concentration is completed with the kernel support the
wall cuts off: its gradient with the cut-off kernel field P of the wall pressure correction
(grad C_wall = -P, :mod:`taichi_sph.walls.kernel_volume`), its value with the plane's
int_d^R W_plane.  So an element on a regular lattice next to a wall is not pulled into it,
and a file of elements packed against a wall (docs/wall_layer.md) spreads into the gap
beside it.  Near a free surface, where C falls below 1 because the fluid ends, the shift fades
out (full for C >= C_FULL, none below C_NONE).  Each shift is at most MAX_SHIFT s0, and an
element within WALLWARD_FREE s0 (or h_n) of a wall is not shifted towards it (the spring would
throw it back: measured, an element in a corner of the 2D dam break at 10 m/s without this).
Open surfaces (fluid on both sides) are not completed.  Known limits: C_wall adds each
surface's plane share, so at an edge or corner C is too high (by up to ~0.1) and the fade acts
less there; |v| is the element's own speed, also next to a moving wall; temperatures, like
velocities and densities, are not corrected for the move; an element shifted out of the
domain is dropped by the next step.
Positions only: velocities and densities are not corrected for the move.
"""

import taichi as ti

C_NONE, C_FULL = 0.92, 0.99  # the concentration over which the shift fades in (free surface)
MAX_SHIFT = 0.05  # [s0] the largest shift of one step
WALLWARD_FREE = 1.0  # [s0] closer to a wall than this (or its h_n) an element is not shifted towards it
WALLWARD_PASSES = 2  # projections over the surfaces (two walls at an angle: the second can undo the first)


@ti.data_oriented
class ParticleShifting:
    def __init__(self, consts, state, grid, kernel, walls, coefficient: float, real):
        """walls: the wall interaction (its corrections hold the plane table and the cut-off
        field of the wall pressure correction, which this needs) or None."""
        self.dim = consts.dim
        self.mass = consts.mass
        self.h = consts.h
        self.s0 = consts.element_size
        self.state = state
        self.grid = grid
        self.kernel = kernel
        self.walls = walls
        self.has_walls = walls is not None
        self.coefficient = float(coefficient)
        self.grad = ti.Vector.field(self.dim, real, state.capacity)  # grad C [1/m]
        self.conc = ti.field(real, state.capacity)  # C [-]

    @ti.func
    def pair(self, j, xij, r2, acc: ti.template()):
        """Add neighbour j at x_ij (end of the step) to acc[1] (C) and acc[2:] (grad C)."""
        if r2 < self.kernel.radius ** 2:
            r = ti.sqrt(r2)
            vol = self.mass / self.state.rho[j]
            acc[1] += vol * self.kernel.w(r)
            f = vol * self.kernel.grad_factor(r)
            for a in ti.static(range(self.dim)):
                acc[2 + a] += f * xij[a]

    @ti.func
    def store(self, i, acc: ti.template()):
        """C and grad C of element i from the pair sums, its own weight and the walls'."""
        c = acc[1] + self.mass / self.state.rho[i] * self.kernel.w(0.0)
        g = ti.Vector.zero(float, self.dim)
        for a in ti.static(range(self.dim)):
            g[a] = acc[2 + a]
        if ti.static(self.has_walls):
            wi = self.walls
            ws = wi.walls
            mask = wi.surfaces_near(self.state.x[i])
            for surface in range(ws.n_surfaces):
                # closed surfaces only: across an open one the fluid on its far side is a neighbour
                if ((mask >> surface) & 1) == 1 and ws.side[surface] != 0:
                    d, n, hit = ws.sample(surface, self.state.x[i])
                    if hit and d > 0.0 and d < self.kernel.radius:
                        c += wi.corrections.plane_share(d)
                        g -= wi.corrections.cut_off_field(i, ws, surface, d, n, False)[0]
            for _ in ti.static(range(WALLWARD_PASSES)):
                for surface in range(ws.n_surfaces):
                    # the first file is not shifted into the spring: it would come back out fast
                    if ((mask >> surface) & 1) == 1:
                        d, n, hit = ws.sample(surface, self.state.x[i])
                        near = ti.max(WALLWARD_FREE * self.s0, wi.params.wall[ws.owner[surface]].hn)
                        if hit and d < near and g.dot(n) > 0.0:
                            g -= g.dot(n) * n
        self.conc[i] = c
        self.grad[i] = g

    @ti.func
    def shift_loop(self, dt):
        """x_i += dr_i (see the module text), wrapped on periodic axes."""
        st = self.state
        for i in range(st.n_active[None]):
            if ti.static(st.zoned):
                if st.zone[i] >= 0:  # open-boundary buffers move as their boundary sets them
                    continue
            fade = ti.min(ti.max((self.conc[i] - C_NONE) / (C_FULL - C_NONE), 0.0), 1.0)
            dr = -(self.coefficient * self.h * st.v[i].norm() * dt * fade) * self.grad[i]
            size = dr.norm()
            if size > MAX_SHIFT * self.s0:
                dr *= MAX_SHIFT * self.s0 / size
            st.x[i] = self.grid.wrap(st.x[i] + dr)
