"""Element-wall interaction per step: each element against the wall surfaces near it.

Per surface (:meth:`WallInteraction.contact`): sample the distance field, then the normal
spring-dashpot (2-49)/(2-50), the wall's tangential law (2-51..2-54, chosen from
:mod:`.law_registry`), the near-wall corrections (:mod:`.corrections`), and on heated walls
the wall heat (2-55..2-57).  v_rel is relative to the wall's velocity at the contact point
(moving walls).  The reactions go to the wall: force, torque about the wall's reference
point, contact counts, heat and shear diagnostics, in one :data:`loads` struct per wall.

Each element samples only the surfaces whose grid overlaps its neighbour cell
(``surface_mask``).  What is not needed by any wall of the case (shear, heat,
corrections) is not compiled.
"""

import numpy as np
import taichi as ti

from .contact import normal_force, stiffness_func, tangential_force
from .corrections import NearWallCorrections
from .law_registry import FIXED_TEMPERATURE, FREE_SLIP, THERMAL_WALLS, WALL_LAWS
from .wall_laws import wall_heat_flux_func

MASK_BITS = 31  # wall surfaces a cell mask can tell apart (int32 bits); more: every surface is sampled
NO_Y_PLUS = -1.0  # y_plus of an element touching no no-slip wall (NaN on the host)
FAR = 1e30  # [m] larger than any wall distance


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


def load_type(dim: int):
    """Per-wall loads of the last force evaluation (2D: per m depth):
    ``force`` on the wall [N], ``torque`` about the wall's reference point [N m] (2D: z only),
    ``contacts`` (elements within h_n), ``heat`` into the fluid [W], and over the shear
    contacts (d < h_t of a no-slip wall) ``shear_contacts`` and the sums of |tau_w| [Pa],
    u_tau [m/s] and y+."""
    # the counts are reals: an atomic add into these i32 members, taken by the touching elements
    # only, made the last, partly filled workgroup of the force loop drop its writes on Vulkan
    # (Mesa's lavapipe, Taichi 1.7; not isolated further: the plain i32 counter of
    # snapshot.py, taken the same way, works); exact up to 2^24 contacts per wall in f32
    return ti.types.struct(force=ti.types.vector(dim, float), torque=ti.types.vector(3, float), contacts=float,
                           heat=float, shear_contacts=float, shear_sum=float, utau_sum=float, yplus_sum=float)


def contact_type(dim: int, renormalised: bool = False):
    """One element against one surface: the force on the element [N], distance d [m] and
    normal n, hit (inside the stored band), touching (the normal spring acts), sheared
    (d < h_t on a no-slip wall) with tau_w [Pa], u_tau [m/s], y+ and dF_t/dU / m [1/s];
    `renormalised` (the moment correction): the full push [N] (in force beyond the spring's
    reach, under compression) and the moment B [-]."""
    vec = ti.types.vector(dim, float)
    extra = {"push": vec, "moment": ti.types.matrix(dim, dim, float)} if renormalised else {}
    return ti.types.struct(force=vec, d=float, n=vec, hit=ti.i32, touching=ti.i32, sheared=ti.i32,
                           tau=float, u_tau=float, y_plus=float, rate=float, **extra)


MAX_MOMENT = 0.75  # the renormalisation (I - B)^-1 amplifies the pressure force at most 4 times


@ti.data_oriented
class WallInteraction:
    def __init__(self, consts, params, state, grid, kernel, walls, wall_configs, method, real,
                 surface_boxes=None):
        """walls: the WallSet; surface_boxes: per surface the world box (lo, hi) its grid
        covers, or None for a moving one."""
        self.consts = consts
        self.dim = consts.dim
        self.params = params
        self.state = state
        self.grid = grid
        self.kernel = kernel
        self.walls = walls
        self.n_walls = walls.n_walls
        nw = max(1, self.n_walls)
        laws = [WALL_LAWS[wc.boundary_type] for wc in wall_configs]
        heated = [consts.thermal and THERMAL_WALLS[wc.thermal_boundary_type].heats for wc in wall_configs]
        self.no_slip = any(law.no_slip for law in laws)
        self.wall_heating = any(heated)
        diffusion = bool(method.wall_diffusion_correction) and any(
            law.viscous_mirror or (h and law.conduction_mirror) for law, h in zip(laws, heated))
        self.corrections = NearWallCorrections(consts, params, state, kernel, real,
                                               pressure=method.wall_pressure_correction, diffusion=diffusion)
        self.completed = bool(method.wall_pressure_correction)
        self.renormalised = self.completed and bool(method.wall_moment_correction)
        self.Contact = contact_type(self.dim, self.renormalised)
        extra = {}
        if self.renormalised:  # the pushes, the moments and the wall of the largest moment
            extra = {"push": ti.types.vector(self.dim, float), "moment": ti.types.matrix(self.dim, self.dim, float),
                     "deepest": ti.i32, "depth": float}
        self.Result = ti.types.struct(force=ti.types.vector(self.dim, float), heat=float, **extra)
        self.loads = load_type(self.dim).field(shape=nw)
        self.ref = ti.Vector.field(self.dim, real, nw)  # torque reference point of each wall [m]
        self.max_rate = ti.field(real, ())  # largest dF_t/dU / m over the contacts [1/s]
        if self.no_slip:
            self.y_plus = ti.field(real, state.capacity)  # of the nearest no-slip contact, else NO_Y_PLUS
        # a bit per wall surface whose grid overlaps the neighbour cell (moving: every cell)
        self.masked = 0 < walls.n_surfaces <= MASK_BITS
        if self.masked:
            self.surface_mask = ti.field(ti.i32, grid.num_cells)
            self.surface_mask.from_numpy(surface_cell_mask(grid, surface_boxes or [None] * walls.n_surfaces))

    @ti.func
    def clear_loads(self):
        for w in range(self.n_walls):
            self.loads[w] = ti.Struct(force=ti.Vector.zero(float, self.dim), torque=ti.Vector.zero(float, 3),
                                      contacts=0.0, heat=0.0, shear_contacts=0.0, shear_sum=0.0, utau_sum=0.0,
                                      yplus_sum=0.0)
        self.max_rate[None] = 0.0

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
    def contact(self, i, surface, v_i):
        """Element i, moving at v_i, against one wall surface (see :func:`contact_type`)."""
        st = self.state
        prm = self.params.wall[self.walls.owner[surface]]
        d, n, hit = self.walls.sample(surface, st.x[i])
        c = self.Contact(force=ti.Vector.zero(float, self.dim), d=d, n=n, hit=hit, touching=0, sheared=0,
                         tau=0.0, u_tau=0.0, y_plus=0.0, rate=0.0)
        if ti.static(self.renormalised):
            c.push = ti.Vector.zero(float, self.dim)
            c.moment = ti.Matrix.zero(float, self.dim, self.dim)
        reach = prm.hn
        if ti.static(self.no_slip):
            reach = ti.max(reach, prm.ht)
        if ti.static(self.corrections.diffusion):
            reach = ti.max(reach, self.kernel.radius)
        if hit and d < reach:
            v_rel = v_i - self.walls.velocity_at(self.walls.owner[surface], st.x[i] - d * n)
            if d < prm.hn:
                k = stiffness_func(prm.fk, st.rho[i], self.params.fluid[None].c, self.consts.element_size,
                                   self.dim)  # (2-50)
                c.force = normal_force(d, n, v_rel, self.consts.mass, k, prm.fd, prm.hn)
                c.touching = 1
            if ti.static(self.no_slip):
                if prm.law != FREE_SLIP and d < prm.ht:
                    mu = self.params.fluid[None].mu
                    d_eff = ti.max(d, prm.dmin)
                    ft, tau, u_tau, rate = tangential_force(v_rel, n, d_eff, st.rho[i], mu, self.consts.area,
                                                            prm.law, prm.kappa, prm.E, prm.ypv, prm.ks)
                    c.force += ft
                    c.tau = tau
                    c.u_tau = u_tau
                    c.rate = rate / self.consts.mass
                    c.y_plus = st.rho[i] * u_tau * d_eff / mu
                    c.sheared = 1
            if ti.static(self.corrections.diffusion):
                if prm.viscous_mirror == 1 and d >= prm.ht:
                    c.force += self.corrections.viscous_mirror(i, d, n, v_rel)
        if ti.static(self.completed):
            # beyond the spring's reach push as the cut-off neighbours would (inside it the
            # spring already carries the element), and note the moment they would carry
            if hit and d > 0.0 and d < self.kernel.radius:
                push, ramp, moment = self.corrections.pressure_completion(i, self.walls, surface, d, n, prm.hn,
                                                                          self.renormalised)
                if ti.static(self.renormalised):
                    c.push = push
                    c.moment = moment
                if self.state.p[i] > 0.0:  # the wall pushes, it does not pull
                    c.force += ramp * push
        return c

    @ti.func
    def heat(self, i, surface, c):
        """Heat rate from one wall surface into element i [W] (2D: W/m): (2-55)..(2-57) on a
        turbulent wall, conduction k A (T_w - T_i) / d_eff otherwise, within h_t; 0 for an
        adiabatic wall."""
        prm = self.params.wall[self.walls.owner[surface]]
        q = 0.0
        if c.hit and prm.thermal == FIXED_TEMPERATURE and c.d < prm.ht:
            st = self.state
            fl = self.params.fluid[None]
            d_eff = ti.max(c.d, prm.dmin)
            q = self.consts.area * wall_heat_flux_func(
                prm.T - st.T[i], d_eff, st.rho[i], fl.cp, fl.k_heat, fl.mu, c.u_tau,
                prm.law, prm.prw, prm.kappa, prm.E, prm.ypt)
        if ti.static(self.corrections.diffusion):
            if c.hit and prm.thermal == FIXED_TEMPERATURE and prm.conduction_mirror == 1 \
                    and c.d >= prm.ht and c.d < self.kernel.radius:
                q = self.corrections.conduction_mirror(i, c.d, prm.T)
        return q

    @ti.func
    def surfaces_near(self, x):
        """Bit s set for each wall surface whose grid overlaps the neighbour cell of x (all
        bits without the mask)."""
        mask = -1
        if ti.static(self.masked):
            mask = self.surface_mask[self.grid.flat(self.grid.cell_coord(x))]
        return mask

    @ti.func
    def force_on(self, i, v_i):
        """Wall force on element i [N] moving at v_i [m/s] (the Verlet integrator: one step
        back, so that the dashpot and the wall shear damp) and wall heat into it [W] (a Result
        struct); adds the reactions to the walls' loads and sets the element's y+."""
        out = self.Result(force=ti.Vector.zero(float, self.dim), heat=0.0)
        if ti.static(self.renormalised):
            out.push = ti.Vector.zero(float, self.dim)
            out.moment = ti.Matrix.zero(float, self.dim, self.dim)
            out.deepest = -1
            out.depth = 0.0
        mask = self.surfaces_near(self.state.x[i])
        nearest = FAR
        yp = NO_Y_PLUS
        for surface in range(self.walls.n_surfaces):
            if ((mask >> surface) & 1) == 0:
                continue
            w = self.walls.owner[surface]
            c = self.contact(i, surface, v_i)
            if ti.static(self.renormalised):
                out.push += c.push
                out.moment += c.moment
                if c.moment.trace() > out.depth:
                    out.depth = c.moment.trace()
                    out.deepest = w
            if c.touching or c.sheared or c.force.norm_sqr() > 0.0:  # atomics only for elements that touch
                out.force += c.force
                self.loads[w].force -= c.force
                self.loads[w].torque += self.torque(self.state.x[i] - c.d * c.n - self.ref[w], -c.force)
                self.loads[w].contacts += ti.cast(c.touching, float)
            if ti.static(self.no_slip):
                if c.sheared:
                    self.loads[w].shear_sum += c.tau
                    self.loads[w].utau_sum += c.u_tau
                    self.loads[w].yplus_sum += c.y_plus
                    self.loads[w].shear_contacts += 1.0
                    ti.atomic_max(self.max_rate[None], c.rate)
                    if c.d < nearest:
                        nearest = c.d
                        yp = c.y_plus
            if ti.static(self.wall_heating):
                q = self.heat(i, surface, c)
                if q != 0.0:
                    out.heat += q
                    self.loads[w].heat += q
        if ti.static(self.no_slip):
            self.y_plus[i] = yp
        return out

    @ti.func
    def renormalise(self, i, out, a_pressure):
        """The acceleration [m/s^2] to add to element i's so that the gradient part of its
        pressure force, the pair sum a_pressure plus the full push of the cut-off
        neighbours, -(I - B) grad p / rho, becomes -grad p / rho: B the cut-off moment summed
        over the surfaces (its largest eigenvalue held below MAX_MOMENT); the reaction goes
        to the wall of the largest moment."""
        extra = ti.Vector.zero(float, self.dim)
        if out.deepest >= 0:
            b = out.moment
            bound = 0.0  # Gershgorin: no eigenvalue above the largest absolute row sum
            for r in ti.static(range(self.dim)):
                row = 0.0
                for c in ti.static(range(self.dim)):
                    row += ti.abs(b[r, c])
                bound = ti.max(bound, row)
            if bound > MAX_MOMENT:
                b *= MAX_MOMENT / bound
            total = a_pressure + out.push / self.consts.mass
            extra = (ti.Matrix.identity(float, self.dim) - b).inverse() @ total - total
            f = self.consts.mass * extra
            w = out.deepest
            self.loads[w].force -= f
            self.loads[w].torque += self.torque(self.state.x[i] - self.ref[w], -f)
        return extra
