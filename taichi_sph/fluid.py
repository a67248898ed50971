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
  v_ij / (rho_i rho_j (r^2 + eta^2))``, divided by the operator's second moment on the
  initial lattice (``diffusion_scale``: the discrete sum gives 0.963 of the viscosity with
  Wendland in 2D; the same scale applies to the conduction)
- heat (Cleary & Monaghan 1999), one fluid: ``m c_p dT_i/dt = sum_j 4 m^2/(rho_i rho_j)
  (k/2) (T_i - T_j) (x_ij . grad_i W_ij)/(r^2 + eta^2) + Q_wall``
- artificial viscosity (Monaghan 1992): ``-sum_j m Pi_ij grad_i W_ij``, ``Pi_ij = -alpha c
  mu_ij / rho_bar``, ``mu_ij = h v_ij . x_ij / (r^2 + eta^2)`` for approaching pairs
- walls: eq. (2-49)/(2-50) and the tangential laws (2-51..2-54), see
  :mod:`taichi_sph.walls.contact`, with v_rel relative to the wall's velocity at the
  contact point (moving walls); wall heat (2-55..2-57) into fixed-temperature walls' contacts;
  optionally (``method.wall_diffusion_correction``, on by default) the viscous force and
  conduction of the neighbours a no-slip laminar / heated wall cuts off, for elements
  between h_t and a kernel radius; each element samples only the wall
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

from .walls.contact import normal_force, stiffness, stiffness_func, tangential_force
from .walls.wall_laws import (FREE_SLIP, LAW_CODES, NO_SLIP_LAMINAR, NO_SLIP_TURBULENT,
                               thermal_sublayer_y_plus, wall_heat_flux_func)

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
THERMAL_STEP_FACTOR = 0.1  # dt <= 0.1 rho c_p h^2 / k (FLUID.md)
WALL_SHEAR_STEP_FACTOR = 1.0  # dt <= 1 / lambda, lambda = dF_t/dU / m of the stiffest wall shear contact
                              # (explicit damping is stable below 2 / lambda; half of that leaves room
                              # for the SPH viscous term acting on the same element)
THERMAL_CODES = {"adiabatic": 0, "fixed_temperature": 1}
NO_Y_PLUS = -1.0  # y_plus of an element touching no no-slip wall (NaN on the host)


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
                 eos, tait_exponent, fluid, method, wall_configs, thermal, snapshot_size=0,
                 surface_boxes=None):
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
        # the pair sums of the Morris viscosity and the Cleary conduction are second
        # differences whose weight sums to -lattice_moment instead of 1 on the initial
        # lattice (Wendland 2D: 0.963, i.e. 3.7 % too little viscosity); divide it out
        self.lattice_moment = -kernel.lattice_second_moment(self.s0, self.eta2)
        self.diffusion_scale = 1.0 / self.lattice_moment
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
        # tangential laws and wall heat (WALLS.md 2-51..2-57); the law of each wall is fixed
        # at build, so free-slip-only cases compile none of it
        self.area = self.s0 ** (dim - 1)  # A = s0^(D-1) [m^2] (2D: m per m depth)
        self.wall_law = ti.field(ti.i32, nw)
        self.wall_ht = ti.field(real, nw)  # h_t = f_t s0 [m]
        self.wall_dmin = ti.field(real, nw)  # d_min [m]
        self.wall_kappa = ti.field(real, nw)
        self.wall_E = ti.field(real, nw)
        self.wall_ypv = ti.field(real, nw)  # y+_v
        self.wall_ks = ti.field(real, nw)  # k_s [m]
        self.wall_thermal = ti.field(ti.i32, nw)
        self.wall_T = ti.field(real, nw)  # T_w - T_ref [K]
        self.wall_prw = ti.field(real, nw)  # Pr_w
        self.wall_ypt = ti.field(real, nw)  # y+_T (where the two T+ branches meet)
        self.no_slip = any(LAW_CODES[wc.boundary_type] != FREE_SLIP for wc in wall_configs)
        self.thermal = bool(thermal.enabled)
        self.wall_heating = self.thermal and any(wc.thermal_boundary_type == "fixed_temperature"
                                                 for wc in wall_configs)
        # temperatures are stored relative to T_ref (the fluid's initial temperature): the
        # small increments of slow heating would otherwise round away in f32 (measured:
        # 1 % of the heat lost at 300 K in the heated channel)
        self.t_ref = float(fluid.initial_temperature) if self.thermal else 0.0  # [K]
        self.cp = ti.field(real, ())  # [J/(kg K)]
        self.k_heat = ti.field(real, ())  # thermal conductivity [W/(m K)]
        # per-wall loads of the last force evaluation, besides force and torque
        self.wall_heat = ti.field(real, nw)  # heat into the fluid [W] (2D: W/m)
        self.wall_shear_sum = ti.field(real, nw)  # sum of |tau_w| over shear contacts [Pa]
        self.wall_utau_sum = ti.field(real, nw)  # sum of u_tau [m/s]
        self.wall_yplus_sum = ti.field(real, nw)
        self.wall_shear_contacts = ti.field(ti.i32, nw)  # elements with d < h_t of a no-slip wall
        self.max_wall_rate = ti.field(real, ())  # largest dF_t/dU / m over contacts [1/s]
        if self.no_slip:
            self.y_plus = ti.field(real, state.capacity)  # of the nearest no-slip contact, else NO_Y_PLUS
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
        # wall diffusion correction (method.wall_diffusion_correction): only where some wall
        # needs it (no-slip laminar, or a heated wall that is not turbulent)
        self.diffusion_correction = bool(method.wall_diffusion_correction) and any(
            wc.boundary_type == "no_slip_laminar"
            or (thermal.enabled and wc.thermal_boundary_type == "fixed_temperature"
                and wc.boundary_type != "no_slip_turbulent") for wc in wall_configs)
        self.plane_w = ti.field(real, PLANE_TABLE_SIZE + 1)  # W_plane on [0, R] [1/m]
        if self.wall_pressure_correction or self.diffusion_correction:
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
        if self.thermal:
            self.cp[None] = fluid.specific_heat
            self.k_heat[None] = fluid.thermal_conductivity
        for w, wc in enumerate(wall_configs):
            self.wall_fk[w] = wc.stiffness_factor
            self.wall_fd[w] = wc.damping_factor
            self.wall_hn[w] = wc.normal_distance_factor * self.s0
            self.wall_law[w] = LAW_CODES[wc.boundary_type]
            self.wall_ht[w] = wc.tangential_distance_factor * self.s0
            self.wall_dmin[w] = wc.distance_floor_factor * self.s0
            self.wall_kappa[w] = wc.kappa
            self.wall_E[w] = wc.log_law_e
            self.wall_ypv[w] = wc.viscous_sublayer_y_plus
            self.wall_ks[w] = wc.roughness
            self.wall_thermal[w] = THERMAL_CODES[wc.thermal_boundary_type]
            self.wall_T[w] = (wc.temperature - self.t_ref) if wc.temperature is not None else 0.0  # T_w - T_ref
            self.wall_prw[w] = wc.wall_prandtl_number
            self.wall_ypt[w] = 0.0
            if self.thermal and wc.thermal_boundary_type == "fixed_temperature" \
                    and wc.boundary_type == "no_slip_turbulent":
                pr = fluid.viscosity * fluid.specific_heat / fluid.thermal_conductivity
                self.wall_ypt[w] = thermal_sublayer_y_plus(pr, wc.wall_prandtl_number, wc.kappa, wc.log_law_e)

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
            a += (self.mass * 2.0 * self.diffusion_scale * self.mu[None] * f * r2 * inv / (rho_i * rho_j)) * vij
            vx = vij.dot(xij)
            if vx < 0.0:
                mu_ij = self.h * vx * inv
                a += (self.mass * self.alpha[None] * self.c[None] * mu_ij * f / (0.5 * (rho_i + rho_j))) * xij
            if ti.static(self.thermal):
                for k in ti.static(range(self.dim)):
                    acc[k] += a[k]
                # Cleary & Monaghan (1999), one fluid: k_i k_j/(k_i + k_j) = k/2, divided by m_i c_p
                acc[self.dim] += (2.0 * self.diffusion_scale * self.mass * self.k_heat[None] / (self.cp[None] * rho_i * rho_j)
                                  * (st.T[i] - st.T[j]) * f * r2 * inv)
            else:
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
        """Force of one wall surface on element i moving at v_i [N] (normal contact (2-49),
        tangential law (2-51..2-54), and the pressure correction when on), with the
        distance d, normal n, whether the normal spring acts, and the wall-law numbers
        of the contact: shear contact (d < h_t on a no-slip wall), tau_w [Pa], u_tau [m/s],
        y+, and dF_t/dU / m [1/s] (for the time step)."""
        st = self.state
        w = self.walls.owner[surface]
        d, n, hit = self.walls.sample(surface, st.x[i])
        f = ti.Vector.zero(float, self.dim)
        touching = 0
        sheared = 0
        tau = 0.0
        u_tau = 0.0
        y_plus = 0.0
        rate = 0.0
        reach = self.wall_hn[w]
        if ti.static(self.no_slip):
            reach = ti.max(reach, self.wall_ht[w])
        if ti.static(self.diffusion_correction):
            reach = ti.max(reach, self.kernel.radius)
        if hit and d < reach:
            v_rel = v_i - self.walls.velocity_at(w, st.x[i] - d * n)
            if d < self.wall_hn[w]:
                k = stiffness_func(self.wall_fk[w], st.rho[i], self.c[None], self.s0, self.dim)  # (2-50)
                f = normal_force(d, n, v_rel, self.mass, k, self.wall_fd[w], self.wall_hn[w])
                touching = 1
            if ti.static(self.no_slip):
                law = self.wall_law[w]
                if law != FREE_SLIP and d < self.wall_ht[w]:
                    d_eff = ti.max(d, self.wall_dmin[w])
                    ft, tau, u_tau, rate = tangential_force(
                        v_rel, n, d_eff, st.rho[i], self.mu[None], self.area, law, self.wall_kappa[w],
                        self.wall_E[w], self.wall_ypv[w], self.wall_ks[w])
                    f += ft
                    rate /= self.mass
                    y_plus = st.rho[i] * u_tau * d_eff / self.mu[None]
                    sheared = 1
            if ti.static(self.diffusion_correction):
                if self.wall_law[w] == NO_SLIP_LAMINAR and d >= self.wall_ht[w]:
                    # the cut-off neighbours as mirrors moving at v_w - (d_g/d)(v_i - v_w)
                    v_t = v_rel - v_rel.dot(n) * n
                    f -= (2.0 * self.mu[None] * self.mass / st.rho[i] * self.plane_kernel_integral(d) / d) * v_t
        if ti.static(self.wall_pressure_correction):
            # beyond the spring's reach, push as the cut-off neighbours would (mirror
            # pressure p_j = p_i); inside it the spring already carries the element
            if hit and d > self.wall_hn[w] and d < self.kernel.radius:
                ramp = ti.min((d - self.wall_hn[w]) / (CORRECTION_RAMP * self.s0), 1.0)
                f += (ramp * 2.0 * ti.max(st.p[i], 0.0) * self.mass / st.rho[i] * self.plane_kernel_integral(d)) * n
        return f, d, n, hit, touching, sheared, tau, u_tau, y_plus, rate

    @ti.func
    def surface_heat(self, i, surface, d, hit, u_tau):
        """Heat rate from one wall surface into element i [W] (2D: W/m): (2-55)..(2-57) on a
        turbulent wall, conduction k A (T_w - T_i) / d_eff otherwise; 0 for an adiabatic wall
        or beyond h_t."""
        w = self.walls.owner[surface]
        q = 0.0
        if hit and self.wall_thermal[w] == 1 and d < self.wall_ht[w]:
            st = self.state
            d_eff = ti.max(d, self.wall_dmin[w])
            q = self.area * wall_heat_flux_func(
                self.wall_T[w] - st.T[i], d_eff, st.rho[i], self.cp[None], self.k_heat[None], self.mu[None], u_tau,
                self.wall_law[w], self.wall_prw[w], self.wall_kappa[w], self.wall_E[w], self.wall_ypt[w])
        if ti.static(self.diffusion_correction):
            if hit and self.wall_thermal[w] == 1 and self.wall_law[w] != NO_SLIP_TURBULENT \
                    and d >= self.wall_ht[w] and d < self.kernel.radius:
                st = self.state
                # mirrors at T_w - (d_g/d)(T_i - T_w): conduction of the cut-off neighbours
                q = (2.0 * self.k_heat[None] * self.mass / st.rho[i] * self.plane_kernel_integral(d) / d
                     * (self.wall_T[w] - st.T[i]))
        return q

    @ti.func
    def wall_force_on(self, i):
        """Sum of wall forces on element i [N] and of wall heat into it [W]; adds the
        reactions (force, torque about the wall's reference point, contact counts, heat,
        shear diagnostics) to the walls and sets the element's y+."""
        f = ti.Vector.zero(float, self.dim)
        heat = 0.0
        mask = -1
        if ti.static(self.masked):
            mask = self.surface_mask[self.grid.flat(self.grid.cell_coord(self.state.x[i]))]
        nearest = 1e30
        yp = NO_Y_PLUS
        for surface in range(self.walls.n_surfaces):
            if ((mask >> surface) & 1) == 0:
                continue
            w = self.walls.owner[surface]
            fs, d, n, hit, touching, sheared, tau, u_tau, y_plus, rate = self.surface_force(i, surface, self.state.v[i])
            if touching or sheared or fs.norm_sqr() > 0.0:  # atomics only for elements that touch
                f += fs
                self.wall_force[w] -= fs
                self.wall_torque[w] += self.torque(self.state.x[i] - d * n - self.wall_ref[w], -fs)
                self.wall_contacts[w] += touching
            if ti.static(self.no_slip):
                if sheared:
                    self.wall_shear_sum[w] += tau
                    self.wall_utau_sum[w] += u_tau
                    self.wall_yplus_sum[w] += y_plus
                    self.wall_shear_contacts[w] += 1
                    ti.atomic_max(self.max_wall_rate[None], rate)
                    if d < nearest:
                        nearest = d
                        yp = y_plus
            if ti.static(self.wall_heating):
                q = self.surface_heat(i, surface, d, hit, u_tau)
                if q != 0.0:
                    heat += q
                    self.wall_heat[w] += q
        if ti.static(self.no_slip):
            self.y_plus[i] = yp
        return f, heat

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
                fs, d, n, hit, touching, sheared, tau, u_tau, y_plus, rate = self.surface_force(i, surface, v_half)
                if touching or sheared or fs.norm_sqr() > 0.0:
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
            self.wall_heat[w] = 0.0
            self.wall_shear_sum[w] = 0.0
            self.wall_utau_sum[w] = 0.0
            self.wall_yplus_sum[w] = 0.0
            self.wall_shear_contacts[w] = 0
        self.max_wall_rate[None] = 0.0
        for i in range(st.n_active[None]):
            acc = ti.Vector.zero(float, self.dim + ti.static(1 if self.thermal else 0))
            self.grid.for_each_neighbor(i, st.x[i], st.x, self._force_pair, acc)
            a = ti.Vector([acc[k] for k in ti.static(range(self.dim))])
            heat = 0.0
            if ti.static(self.walls.n_surfaces > 0):
                fw, heat = self.wall_force_on(i)
                a += fw / self.mass
            st.a[i] = a + self.gravity[None]
            if ti.static(self.thermal):
                # m c_p dT/dt = sum_j Q_ij + Q_wall; the pair sum is already per unit m c_p
                st.dTdt[i] = acc[self.dim] + heat / (self.mass * self.cp[None])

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
        """v(n+1) = v(n+1/2) + dt/2 a(n+1); T(n+1) = T(n) + dt dT/dt(x(n+1), T(n))."""
        st = self.state
        for i in range(st.n_active[None]):
            st.v[i] += 0.5 * dt * st.a[i]
            if ti.static(self.thermal):
                st.T[i] += dt * st.dTdt[i]

    @ti.kernel
    def next_time_step(self, time_step_factor: float, other_limit: float) -> float:
        self.time_step_loop(time_step_factor, other_limit)
        return self.dt_out[None]

    @ti.func
    def time_step_loop(self, time_step_factor, other_limit):
        """Adaptive step [s] into dt_out from the acoustic and body-force limits and
        `other_limit` (viscous, thermal and wall-contact limits, which do not change
        during a run) and the wall-shear limit of the last force evaluation; -1 when any element has a non-finite velocity, acceleration or density."""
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
            if ti.static(self.no_slip):
                if self.max_wall_rate[None] > 0.0:
                    dt = ti.min(dt, WALL_SHEAR_STEP_FACTOR / self.max_wall_rate[None])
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
        if self.thermal:
            lim["thermal"] = THERMAL_STEP_FACTOR * self.rho0 * float(self.cp[None]) * self.h ** 2 / float(self.k_heat[None])
        floors = [wc.distance_floor_factor * self.s0 for wc in wall_configs if wc.boundary_type == "no_slip_laminar"]
        if floors and mu > 0:
            # the laminar wall shear at d = d_min: lambda = mu A / (d_min m) = nu / (d_min s0)
            lim["wall_shear"] = WALL_SHEAR_STEP_FACTOR * min(floors) * self.s0 * self.rho0 / mu
        return lim
