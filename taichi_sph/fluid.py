"""Weakly compressible SPH: equation of state, continuity with density diffusion,
momentum (pressure, laminar and artificial viscosity, gravity) and wall contact.

Two neighbour loops per step (FLUID.md): the density rate at the midpoint of the
drift, then the forces at its end (see :mod:`taichi_sph.integrator`).

- continuity: ``drho_i/dt = rho_i sum_j V_j v_ij . grad_i W_ij``
- density diffusion (Molteni & Colagrossi 2009, hydrostatic correction of Fourtakas et
  al. 2019): ``+ delta h c sum_j 2 (rho_j - rho_i - rho^H_ji) (x_ji . grad_i W_ij) /
  (r^2 + eta^2) V_j`` with ``rho^H_ji`` the hydrostatic density difference of j over i
- pressure: ``-sum_j m (p_i/rho_i^2 + p_j/rho_j^2) grad_i W_ij``
- laminar viscosity (Morris, Fox & Zhu 1997): ``sum_j m (mu_i + mu_j) (x_ij . grad_i W_ij)
  v_ij / (rho_i rho_j (r^2 + eta^2))``
- artificial viscosity (Monaghan 1992): ``-sum_j m Pi_ij grad_i W_ij``, ``Pi_ij = -alpha c
  mu_ij / rho_bar``, ``mu_ij = h v_ij . x_ij / (r^2 + eta^2)`` for approaching pairs
- walls: eq. (2-49)/(2-50), see :mod:`taichi_sph.walls.contact`, with v_n relative to the
  wall's velocity at the contact point (moving walls); each element samples only the wall
  surfaces whose grid overlaps its neighbour cell (``surface_mask``); optionally the
  pressure push of the neighbours a wall cuts off (``method.wall_pressure_correction``);
  reactions: force, torque about the wall's reference point, contact count
- thin walls: pairs across a wall with ``cut_interactions`` are skipped in both loops

``eta^2 = 0.01 h^2`` (named ``ETA2_FACTOR``) keeps the 1/r^2 terms finite; a pair closer
than ``COINCIDENT_FACTOR * h`` is skipped (two elements on one point have no direction).
"""


import math

import numpy as np
import taichi as ti

from .walls.contact import normal_force, stiffness, stiffness_func

PLANE_TABLE_SIZE = 128  # intervals of the W_plane(d) table on [0, R]
CORRECTION_RAMP = 0.5  # [s0] the wall pressure correction blends in over this width beyond h_n,
                       # so the wall force stays continuous (tuned: 0.5 and 1.0 are both stable,
                       # 0.5 gives the smaller near-wall error in the hydrostatic tank)
ETA2_FACTOR = 0.01  # eta^2 = 0.01 h^2, Monaghan (1992) / Morris et al. (1997)
COINCIDENT_FACTOR = 1e-6  # pairs closer than this times h are skipped
CONTACT_DENSITY_MARGIN = 1.05  # K of the time-step limit taken at 1.05 rho0
CONTACT_STEP_FACTOR = 0.5  # dt <= 0.5 / (omega (1 + f_d)), omega = sqrt(K/m) of the wall spring
FORCE_STEP_FACTOR = 0.25  # dt <= 0.25 sqrt(h / max|a|), Monaghan (1989)
VISCOUS_STEP_FACTOR = 0.125  # dt <= 0.125 rho h^2 / mu, Morris et al. (1997)


MASK_BITS = 31  # wall surfaces a cell mask can tell apart (int32 bits); more: every surface is sampled


def surface_cell_mask(grid, boxes) -> np.ndarray:
    """(num_cells,) int32: bit s set where surface s's box (lo, hi) overlaps the cell,
    on every cell for a box of None (a moving wall)."""
    shape = tuple(reversed(grid.n))  # flat index: x fastest
    mask = np.zeros(shape, np.int64)
    lo0 = np.asarray(grid.lo)
    cell = np.asarray(grid.cell)
    for s, box in enumerate(boxes):
        if box is None:
            mask |= 1 << s
            continue
        a = np.clip(np.floor((np.asarray(box[0]) - lo0) / cell).astype(int), 0, np.asarray(grid.n) - 1)
        b = np.clip(np.floor((np.asarray(box[1]) - lo0) / cell).astype(int), 0, np.asarray(grid.n) - 1)
        if np.any(np.asarray(box[1]) < lo0) or np.any(np.asarray(box[0]) > lo0 + cell * np.asarray(grid.n)):
            continue
        sl = tuple(slice(a[k], b[k] + 1) for k in reversed(range(len(a))))
        mask[sl] |= 1 << s
    return mask.ravel().astype(np.int32)


@ti.data_oriented
class FluidModel:
    def __init__(self, *, dim, state, grid, kernel, walls, real, rho0, mass, element_size,
                 eos, tait_exponent, fluid, method, wall_configs, snapshot_size=0, surface_boxes=None):
        """snapshot_size: room for that many element-wall contacts in contact_snapshot
        (per-face wall loads); 0 allocates nothing.  surface_boxes: per wall surface the
        world box (lo, hi) its grid covers, or None for a moving one (see surface_mask)."""
        self.dim = dim
        self.state = state
        self.grid = grid
        self.kernel = kernel
        self.walls = walls
        self.rho0 = float(rho0)
        self.mass = float(mass)
        self.s0 = float(element_size)
        self.h = kernel.h
        self.eta2 = ETA2_FACTOR * self.h ** 2
        self.r_min2 = (COINCIDENT_FACTOR * self.h) ** 2
        self.eos = eos
        self.gamma = float(tait_exponent)
        self.n_walls = walls.n_walls
        nw = max(1, self.n_walls)
        # runtime parameters: changing them does not recompile any kernel
        self.mu = ti.field(real, ())
        self.c = ti.field(real, ())
        self.delta = ti.field(real, ())
        self.alpha = ti.field(real, ())
        self.gravity = ti.Vector.field(dim, real, ())
        self.wall_fk = ti.field(real, nw)
        self.wall_fd = ti.field(real, nw)
        self.wall_hn = ti.field(real, nw)
        # per-wall loads of the last force evaluation: force on the wall [N] (2D: N/m)
        self.wall_force = ti.Vector.field(dim, real, nw)
        self.wall_torque = ti.Vector.field(3, real, nw)  # about wall_ref [N m] (2D: N m/m, z only)
        self.wall_ref = ti.Vector.field(dim, real, nw)  # torque reference point of each wall [m]
        self.wall_contacts = ti.field(ti.i32, nw)
        self.p_over_rho2 = ti.field(real, state.capacity)  # p / rho^2 [m^5/(kg s^2)], per step
        # per-step reductions
        self.max_speed = ti.field(real, ())
        self.max_accel = ti.field(real, ())
        self.n_bad = ti.field(ti.i32, ())
        self.dt_out = ti.field(real, ())
        self.max_speed_seen = ti.field(real, ())  # largest max|v| since the build [m/s]
        # midpoint of the density drift: half the step [s] and rho(n+1/2) [kg/m3]
        self.half_dt = ti.field(real, ())
        self.rho_half = ti.field(real, state.capacity)
        # wall pressure correction (schema: method.wall_pressure_correction)
        self.wall_pressure_correction = bool(method.wall_pressure_correction)
        self.plane_w = ti.field(real, PLANE_TABLE_SIZE + 1)  # W_plane on [0, R] [1/m]
        if self.wall_pressure_correction:
            table = kernel.plane_integral(np.linspace(0.0, kernel.radius, PLANE_TABLE_SIZE + 1))
            self.plane_w.from_numpy(table.astype(self.plane_w.to_numpy().dtype))
        # walls that cut element-element interactions (walls.cut_interactions): the
        # nearest such surface's distance and normal per element, sampled each step
        self.cut_surfaces = [k for k in range(walls.n_surfaces)
                             if wall_configs[int(walls.owner[k])].cut_interactions]
        self.cutting = len(self.cut_surfaces) > 0
        if self.cutting:
            self.cut_list = ti.field(ti.i32, len(self.cut_surfaces))
            self.cut_list.from_numpy(np.array(self.cut_surfaces, np.int32))
            self.cut_d = ti.field(real, state.capacity)
            self.cut_n = ti.Vector.field(dim, real, state.capacity)
        # per neighbour cell, a bit per wall surface whose grid overlaps the cell (moving
        # surfaces: every cell): an element samples only those, not every surface
        self.masked = 0 < walls.n_surfaces <= MASK_BITS
        if self.masked:
            self.surface_mask = ti.field(ti.i32, grid.num_cells)
            self.surface_mask.from_numpy(surface_cell_mask(grid, surface_boxes or [None] * walls.n_surfaces))
        self.snapshot_size = int(snapshot_size)
        if self.snapshot_size:
            self.snap_count = ti.field(ti.i32, ())
            self.snap_wall = ti.field(ti.i32, self.snapshot_size)
            self.snap_point = ti.Vector.field(dim, real, self.snapshot_size)  # contact point x_i - d n [m]
            self.snap_normal = ti.Vector.field(dim, real, self.snapshot_size)  # towards the fluid
            self.snap_force = ti.Vector.field(dim, real, self.snapshot_size)  # on the wall [N]
        self.set_parameters(fluid, method, wall_configs)

    # --- parameters ---------------------------------------------------------------
    def set_parameters(self, fluid, method, wall_configs):
        self.mu[None] = fluid.viscosity
        self.c[None] = fluid.sound_speed
        self.delta[None] = method.delta_sph
        self.alpha[None] = method.artificial_viscosity
        self.gravity[None] = list(fluid.gravity)
        for w, wc in enumerate(wall_configs):
            self.wall_fk[w] = wc.stiffness_factor
            self.wall_fd[w] = wc.damping_factor
            self.wall_hn[w] = wc.normal_distance_factor * self.s0

    # --- equation of state --------------------------------------------------------
    @ti.func
    def pressure(self, rho):
        p = 0.0
        c2 = self.c[None] ** 2
        if ti.static(self.eos == "tait"):
            p = self.rho0 * c2 / self.gamma * ((rho / self.rho0) ** self.gamma - 1.0)
        else:
            p = c2 * (rho - self.rho0)
        return p

    @ti.func
    def hydrostatic_density_difference(self, xij):
        """rho^H_j - rho^H_i for x_ij = x_i - x_j (Fourtakas et al. 2019), linearised:
        (p^H_j - p^H_i) / c^2.  Over one kernel radius |p^H_j - p^H_i| / (rho0 c^2) is
        of order g R / c^2 (1e-4 here), so the Tait form differs by less than its square."""
        return -self.rho0 * self.gravity[None].dot(xij) / (self.c[None] ** 2)

    # --- rates --------------------------------------------------------------------
    @ti.func
    def _density_pair(self, i, j, xij_end, r2_end, acc: ti.template()):
        # the drift's midpoint: x_ij(n+1/2) = x_ij(n+1) - dt/2 v_ij(n+1/2), rho(n+1/2)
        st = self.state
        xij = xij_end - self.half_dt[None] * (st.v[i] - st.v[j])
        r2 = xij.norm_sqr()
        if r2 > self.r_min2 and r2 < self.grid.radius2 and not self.crosses_wall(i, j, xij_end):
            f = self.kernel.grad_factor(ti.sqrt(r2))  # grad_i W_ij = f x_ij
            rho_i = self.rho_half[i]
            rho_j = self.rho_half[j]
            vol_j = self.mass / rho_j
            drho = rho_i * vol_j * f * (st.v[i] - st.v[j]).dot(xij)
            psi = rho_j - rho_i - self.hydrostatic_density_difference(xij)
            drho -= self.delta[None] * self.h * self.c[None] * 2.0 * psi * f * r2 / (r2 + self.eta2) * vol_j
            acc[0] += drho

    @ti.func
    def sample_cutting_wall(self, i):
        """Distance [m] and normal of the nearest cutting wall surface at element i
        (distance +inf when none is within its band)."""
        best = 1e30
        nb = ti.Vector.zero(float, self.dim)
        for k in range(ti.static(len(self.cut_surfaces))):
            d, n, hit = self.walls.sample(self.cut_list[k], self.state.x[i])
            if hit and ti.abs(d) < best:
                best = ti.abs(d)
                nb = n
        self.cut_d[i] = best
        self.cut_n[i] = nb

    @ti.func
    def crosses_wall(self, i, j, xij):
        """Whether the segment i-j (x_ij = x_i - x_j) crosses a cutting wall: i and j see
        it from opposite sides (normals opposed) and each lies behind the other's tangent
        plane of the wall, (x_j - p_i) . n_i < 0 with p_i = x_i - d_i n_i, and the same
        for j; two elements on opposite faces of a channel are in front of both."""
        cross = False
        if ti.static(self.cutting):
            ni = self.cut_n[i]
            nj = self.cut_n[j]
            if ni.dot(nj) < 0.0 and self.cut_d[i] - xij.dot(ni) < 0.0 and self.cut_d[j] + xij.dot(nj) < 0.0:
                cross = True
        return cross

    @ti.func
    def _force_pair(self, i, j, xij, r2, acc: ti.template()):
        if r2 > self.r_min2 and not self.crosses_wall(i, j, xij):
            st = self.state
            f = self.kernel.grad_factor(ti.sqrt(r2))  # grad_i W_ij = f x_ij
            vij = st.v[i] - st.v[j]
            inv = 1.0 / (r2 + self.eta2)
            rho_i = st.rho[i]
            rho_j = st.rho[j]
            # p_over_rho2 holds p / rho^2 (set in compute_acceleration)
            a = (-self.mass * f * (self.p_over_rho2[i] + self.p_over_rho2[j])) * xij
            a += (self.mass * 2.0 * self.mu[None] * f * r2 * inv / (rho_i * rho_j)) * vij
            vx = vij.dot(xij)
            if vx < 0.0:
                mu_ij = self.h * vx * inv
                a += (self.mass * self.alpha[None] * self.c[None] * mu_ij * f / (0.5 * (rho_i + rho_j))) * xij
            acc += a

    @ti.func
    def plane_kernel_integral(self, d):
        """W_plane(d) [1/m], linear in the table; 0 beyond the kernel radius."""
        u = ti.max(d, 0.0) / self.kernel.radius * PLANE_TABLE_SIZE
        val = 0.0
        if u < PLANE_TABLE_SIZE:
            k = ti.cast(ti.floor(u), ti.i32)
            t = u - k
            val = (1.0 - t) * self.plane_w[k] + t * self.plane_w[k + 1]
        return val

    @ti.func
    def torque(self, r, f):
        """r x f as a 3-vector (2D: only z)."""
        t = ti.Vector.zero(float, 3)
        if ti.static(self.dim == 2):
            t[2] = r[0] * f[1] - r[1] * f[0]
        else:
            t = r.cross(f)
        return t

    @ti.func
    def surface_force(self, i, surface, v_i):
        """Force of one wall surface on element i moving at v_i [N] (contact, and the
        pressure correction when on), with the contact's distance d, normal n and whether
        it acts."""
        st = self.state
        w = self.walls.owner[surface]
        d, n, hit = self.walls.sample(surface, st.x[i])
        f = ti.Vector.zero(float, self.dim)
        touching = 0
        if hit and d < self.wall_hn[w]:
            k = stiffness_func(self.wall_fk[w], st.rho[i], self.c[None], self.s0, self.dim)  # (2-50)
            v_rel = v_i - self.walls.velocity_at(w, st.x[i] - d * n)
            f = normal_force(d, n, v_rel, self.mass, k, self.wall_fd[w], self.wall_hn[w])
            touching = 1
        if ti.static(self.wall_pressure_correction):
            # beyond the spring's reach, push as the cut-off neighbours would (mirror
            # pressure p_j = p_i); inside it the spring already carries the element
            if hit and d > self.wall_hn[w] and d < self.kernel.radius:
                ramp = ti.min((d - self.wall_hn[w]) / (CORRECTION_RAMP * self.s0), 1.0)
                f += (ramp * 2.0 * ti.max(st.p[i], 0.0) * self.mass / st.rho[i] * self.plane_kernel_integral(d)) * n
        return f, d, n, touching

    @ti.func
    def wall_force_on(self, i):
        """Sum of wall forces on element i [N]; adds the reactions (force, torque about
        the wall's reference point, contact count) to the walls."""
        f = ti.Vector.zero(float, self.dim)
        mask = -1
        if ti.static(self.masked):
            mask = self.surface_mask[self.grid.flat(self.grid.cell_coord(self.state.x[i]))]
        for surface in range(self.walls.n_surfaces):
            if ((mask >> surface) & 1) == 0:
                continue
            w = self.walls.owner[surface]
            fs, d, n, touching = self.surface_force(i, surface, self.state.v[i])
            if touching or fs.norm_sqr() > 0.0:  # atomics only for elements that touch
                f += fs
                self.wall_force[w] -= fs
                self.wall_torque[w] += self.torque(self.state.x[i] - d * n - self.wall_ref[w], -fs)
                self.wall_contacts[w] += touching
        return f

    @ti.kernel
    def contact_snapshot(self) -> ti.i32:
        """Every element-wall contact of the current state into the snap_* fields
        (wall, contact point, normal, force on the wall); returns how many there were
        (more than snapshot_size: the rest are not stored)."""
        self.snap_count[None] = 0
        st = self.state
        for i in range(st.n_active[None]):
            # the step's forces saw v(n+1/2) = v(n+1) - dt/2 a(n+1)
            v_half = st.v[i] - self.half_dt[None] * st.a[i]
            for surface in range(self.walls.n_surfaces):
                fs, d, n, touching = self.surface_force(i, surface, v_half)
                if touching or fs.norm_sqr() > 0.0:
                    k = ti.atomic_add(self.snap_count[None], 1)
                    if k < self.snapshot_size:
                        self.snap_wall[k] = self.walls.owner[surface]
                        self.snap_point[k] = st.x[i] - d * n
                        self.snap_normal[k] = n
                        self.snap_force[k] = -fs
        return self.snap_count[None]

    @ti.kernel
    def compute_density_rate(self):
        """drho/dt at the current state (at the build, to start the midpoint predictor)."""
        self.half_dt[None] = 0.0
        self.half_density_loop(0.0)
        self.density_rate_loop()

    @ti.func
    def half_density_loop(self, dt):
        """rho(n+1/2) = rho(n) + dt/2 drho/dt(n-1/2), the predictor of the midpoint rule."""
        st = self.state
        self.half_dt[None] = 0.5 * dt
        for i in range(st.n_active[None]):
            self.rho_half[i] = st.rho[i] + 0.5 * dt * st.drho[i]
            if ti.static(self.cutting):
                self.sample_cutting_wall(i)

    @ti.func
    def density_rate_loop(self):
        """drho/dt of every live element at the drift's midpoint (x, rho at n+1/2, v(n+1/2))."""
        st = self.state
        for i in range(st.n_active[None]):
            acc = ti.Vector([0.0])
            self.grid.for_each_neighbor(i, st.x[i], st.x, self._density_pair, acc)
            st.drho[i] = acc[0]

    @ti.kernel
    def compute_acceleration(self):
        self.acceleration_loops()

    @ti.func
    def acceleration_loops(self):
        """p from rho, then the acceleration of every live element and the wall loads."""
        st = self.state
        for i in range(st.n_active[None]):
            st.p[i] = self.pressure(st.rho[i])
            self.p_over_rho2[i] = st.p[i] / (st.rho[i] * st.rho[i])
        for w in range(self.n_walls):
            self.wall_force[w] = ti.Vector.zero(float, self.dim)
            self.wall_torque[w] = ti.Vector.zero(float, 3)
            self.wall_contacts[w] = 0
        for i in range(st.n_active[None]):
            a = ti.Vector.zero(float, self.dim)
            self.grid.for_each_neighbor(i, st.x[i], st.x, self._force_pair, a)
            if ti.static(self.walls.n_surfaces > 0):
                a += self.wall_force_on(i) / self.mass
            st.a[i] = a + self.gravity[None]

    # --- integration: kick-drift-kick, density drifted with the positions -----------
    @ti.func
    def kick_drift_loop(self, dt):
        """v(n+1/2) = v(n) + dt/2 a(n); x(n+1) = x(n) + dt v(n+1/2)."""
        st = self.state
        for i in range(st.n_active[None]):
            st.v[i] += 0.5 * dt * st.a[i]
            st.x[i] = self.grid.wrap(st.x[i] + dt * st.v[i])

    @ti.func
    def drift_density_loop(self, dt):
        """rho(n+1) = rho(n) + dt drho/dt(n+1/2)."""
        st = self.state
        for i in range(st.n_active[None]):
            st.rho[i] += dt * st.drho[i]

    @ti.func
    def kick_loop(self, dt):
        """v(n+1) = v(n+1/2) + dt/2 a(n+1)."""
        st = self.state
        for i in range(st.n_active[None]):
            st.v[i] += 0.5 * dt * st.a[i]

    @ti.kernel
    def next_time_step(self, time_step_factor: float, other_limit: float) -> float:
        self.time_step_loop(time_step_factor, other_limit)
        return self.dt_out[None]

    @ti.func
    def time_step_loop(self, time_step_factor, other_limit):
        """Adaptive step [s] into dt_out from the acoustic and body-force limits and
        `other_limit` (viscous and wall-contact limits, which do not change during a
        run); -1 when any element has a non-finite velocity, acceleration or density."""
        st = self.state
        self.max_speed[None] = 0.0
        self.max_accel[None] = 0.0
        self.n_bad[None] = 0
        for i in range(st.n_active[None]):
            vs = st.v[i].norm()
            am = st.a[i].norm()
            if not (vs < 1e30 and am < 1e30 and st.rho[i] > 0.0 and st.rho[i] < 1e30):
                self.n_bad[None] += 1
            else:
                ti.atomic_max(self.max_speed[None], vs)
                ti.atomic_max(self.max_accel[None], am)
        ti.atomic_max(self.max_speed_seen[None], self.max_speed[None])
        dt = -1.0
        if self.n_bad[None] == 0:
            dt = time_step_factor * self.h / (self.c[None] + self.max_speed[None])
            if self.max_accel[None] > 0.0:
                dt = ti.min(dt, FORCE_STEP_FACTOR * ti.sqrt(self.h / self.max_accel[None]))
            dt = ti.min(dt, other_limit)
        self.dt_out[None] = dt

    # --- time step limits ---------------------------------------------------------
    def contact_omega(self, wall_configs) -> float:
        """Largest wall-spring angular frequency sqrt(K/m) times (1 + f_d) [1/s]."""
        best = 0.0
        for wc in wall_configs:
            k = stiffness(wc.stiffness_factor, CONTACT_DENSITY_MARGIN * self.rho0, float(self.c[None]), self.s0, self.dim)
            best = max(best, math.sqrt(k / self.mass) * (1.0 + wc.damping_factor))
        return best

    def time_step_limits(self, time_step_factor, max_speed, max_accel, wall_configs):
        """The individual limits [s] as a dict (FLUID.md), for given max |v|, max |a|."""
        c = float(self.c[None])
        mu = float(self.mu[None])
        lim = {"acoustic": time_step_factor * self.h / (c + max_speed)}
        if mu > 0:
            lim["viscous"] = VISCOUS_STEP_FACTOR * self.rho0 * self.h ** 2 / mu
        if max_accel > 0:
            lim["body_force"] = FORCE_STEP_FACTOR * math.sqrt(self.h / max_accel)
        omega = self.contact_omega(wall_configs)
        if omega > 0:
            lim["wall_contact"] = CONTACT_STEP_FACTOR / omega
        return lim
