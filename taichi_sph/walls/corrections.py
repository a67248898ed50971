"""Near-wall corrections for the neighbours a wall cuts off (no boundary particles).

An element at distance d < R from a wall misses the neighbours that would lie behind it.
Treating the wall as a plane, those missing neighbours weigh ``W_plane(d) = int_{z>d} W``
(a table over [0, R] from :meth:`SmoothingKernel.plane_integral`), and their pull is added as
if they were mirrors of the element:

- pressure (``method.wall_pressure_correction``): mirrors at p_j = p_i push with
  ``2 p_i m / rho_i P(x)`` beyond the spring's reach h_n (ramped in over
  ``CORRECTION_RAMP`` s0 so the wall force stays continuous), P the cut-off kernel field
  of the surface (:mod:`.kernel_volume`: corners, edges, curved and concave walls), for an
  open surface the plane's ``W_plane(d) n``; with ``method.wall_moment_correction`` also the
  pressure gradient the pair sum carries along the wall, short of the cut-off part B of its
  first moment, renormalised by (I - B)^-1
- viscosity (``method.wall_diffusion_correction``, on no-slip laminar walls beyond h_t):
  mirrors moving at v_w - (d_g/d)(v_i - v_w): ``-2 mu m / rho_i W_plane(d) / d v_t``
- conduction (same switch, heated walls that are not turbulent, beyond h_t): mirrors at
  T_w - (d_g/d)(T_i - T_w): ``2 k m / rho_i W_plane(d) / d (T_w - T_i)``
"""

import numpy as np
import taichi as ti

PLANE_TABLE_SIZE = 128  # intervals of the W_plane(d) table on [0, R]
CORRECTION_RAMP = 0.5  # [s0] the pressure correction blends in over this width beyond h_n
                       # (tuned: 0.5 and 1.0 are both stable, 0.5 gives the smaller near-wall
                       # error in the hydrostatic tank)


@ti.data_oriented
class NearWallCorrections:
    def __init__(self, consts, params, state, kernel, real, pressure: bool, diffusion: bool):
        """pressure / diffusion: which corrections are compiled in."""
        self.mass = consts.mass
        self.dim = consts.dim
        self.s0 = consts.element_size
        self.radius = kernel.radius
        self.fluid = params.fluid
        self.state = state
        self.pressure = bool(pressure)
        self.diffusion = bool(diffusion)
        self.plane_w = ti.field(real, PLANE_TABLE_SIZE + 1)  # W_plane on [0, R] [1/m]
        if self.pressure or self.diffusion:
            table = kernel.plane_integral(np.linspace(0.0, kernel.radius, PLANE_TABLE_SIZE + 1))
            self.plane_w.from_numpy(table.astype(self.plane_w.to_numpy().dtype))
        # the cut-off moment of a plane, normal and tangential parts B_nn(d), B_tt(d) [-], and
        # the share of the kernel support behind it, int_d^R W_plane [-] (particle shifting)
        self.plane_b = ti.Vector.field(2, real, PLANE_TABLE_SIZE + 1)
        self.plane_c = ti.field(real, PLANE_TABLE_SIZE + 1)
        if self.pressure:
            from .kernel_volume import plane_tables

            d = np.linspace(0.0, kernel.radius, PLANE_TABLE_SIZE + 1)
            _, b_nn, b_tt = plane_tables(kernel, self.dim, d)
            self.plane_b.from_numpy(np.stack([b_nn, b_tt], 1).astype(self.plane_w.to_numpy().dtype))
            piece = 0.5 * (table[1:] + table[:-1]) * np.diff(d)  # trapezoids of W_plane
            self.plane_c.from_numpy(np.concatenate([np.cumsum(piece[::-1])[::-1], [0.0]]).astype(
                self.plane_w.to_numpy().dtype))

    @ti.func
    def _table_at(self, table: ti.template(), d):
        """A table over [0, R] at distance d, linear between its nodes; 0 beyond R."""
        u = ti.max(d, 0.0) / self.radius * PLANE_TABLE_SIZE
        val = table[0] * 0.0
        if u < PLANE_TABLE_SIZE:
            k = ti.cast(ti.floor(u), ti.i32)
            t = u - k
            val = (1.0 - t) * table[k] + t * table[k + 1]
        return val

    @ti.func
    def plane_kernel_integral(self, d):
        """W_plane(d) [1/m]; 0 beyond the kernel radius."""
        return self._table_at(self.plane_w, d)

    @ti.func
    def plane_share(self, d):
        """int_d^R W_plane [-]: the share of the kernel support behind a plane at distance d."""
        return self._table_at(self.plane_c, d)

    @ti.func
    def plane_moment(self, d, n):
        """The cut-off moment B [-] of a plane at distance d with normal n (0 beyond R)."""
        b = self._table_at(self.plane_b, d)
        nn = n.outer_product(n)
        return b[0] * nn + b[1] * (ti.Matrix.identity(float, self.dim) - nn)

    @ti.func
    def pressure_completion(self, i, walls, surface, d, n, h_n, with_moment: ti.template()):
        """(push [N], ramp [-], moment B [-]) of the neighbours a wall surface cuts off element
        i at distance d: their pull ``2 p m / rho P`` had they the element's pressure (the
        wall force applies it only under compression), the share of it the wall force
        applies (0 inside the spring's reach h_n, which carries the element there, 1 from
        CORRECTION_RAMP s0 beyond), and the part B of the
        pressure gradient's first moment they would carry (renormalised in
        :meth:`WallInteraction.renormalise`; only with_moment, else 0).  An open surface has
        the plane's push and no moment."""
        ramp = ti.min(ti.max((d - h_n) / (CORRECTION_RAMP * self.s0), 0.0), 1.0)
        st = self.state
        cut, db = self.cut_off_field(i, walls, surface, d, n, with_moment)
        moment = ti.Matrix.zero(float, self.dim, self.dim)
        if ti.static(with_moment and walls.kernel_volume):
            if walls.side[surface] != 0:
                # only the moment along the surface: across it the lattice's own moment
                # differs from the continuum's (measured: renormalising it too puts the 2D
                # floor layers 2.4 % of rho g H above hydrostatic)
                along = ti.Matrix.identity(float, self.dim) - n.outer_product(n)
                moment = along @ (self.plane_moment(d, n) + db) @ along
        push = (2.0 * st.p[i] * self.mass / st.rho[i]) * cut
        return push, ramp, moment

    @ti.func
    def cut_off_field(self, i, walls, surface, d, n, with_moment: ti.template()):
        """(P [1/m], the stored part of B [-]) of a wall surface at element i (distance d,
        normal n): P = -int_solid grad W, the plane's W_plane(d) n plus the field's difference
        from it (zero on a flat wall away from its edges; an open surface has the plane's
        alone); B's difference from the plane's only with_moment, else 0.  The particle
        shifting's grad C_wall is -P."""
        cut = self.plane_kernel_integral(d) * n
        db = ti.Matrix.zero(float, self.dim, self.dim)
        if ti.static(walls.kernel_volume):  # the field is held (always, with the pressure correction)
            if walls.side[surface] != 0:
                dp, db = walls.kernel_volume_at(surface, self.state.x[i], with_moment)
                cut += dp
        return cut, db

    @ti.func
    def viscous_mirror(self, i, d, n, v_rel):
        """Viscous force [N] of the cut-off neighbours on element i (v_rel relative to the wall)."""
        v_t = v_rel - v_rel.dot(n) * n
        return -(2.0 * self.fluid[None].mu * self.mass / self.state.rho[i] * self.plane_kernel_integral(d) / d) * v_t

    @ti.func
    def conduction_mirror(self, i, d, t_wall):
        """Heat rate [W] of the cut-off neighbours into element i, wall at t_wall (- T_ref) [K]."""
        st = self.state
        return (2.0 * self.fluid[None].k_heat * self.mass / st.rho[i] * self.plane_kernel_integral(d) / d
                * (t_wall - st.T[i]))
