"""Open boundaries on the device: the buffers' update at the end of every step, element
creation at inlets and removal at outlets, and the counters of what crossed
(docs/open_boundaries.md).

Each element has a zone (``state.zone``): FLUID (-1), or the patch z whose buffer holds it:
z itself for an element of the buffer's lattice, z + Z (Z patches) for a fluid element pushed
back into an inlet's buffer, which moves as the buffer does but seeds no new element when it
crosses again (so that the buffer keeps its count and the backflow its mass), and for an
element seeded in an outlet's buffer at the start, which takes the extrapolated velocity
whatever the outlet's `velocity` (frozen, the buffer at rest would stand like a wall).
At the end of each step (after the shifting, before the next step is chosen), per element:

- an inlet buffer element in front of its patch (signed distance d = n.(x - c) >= 0) turns
  into fluid and is counted; a new buffer element is seeded a buffer length L upstream on
  the same line, numbered on from the largest id;
- any other inlet buffer element gets the imposed velocity U(t) f(r) n, density, temperature;
- a buffer element outside the domain box, or an outlet's beyond its buffer (d < -L), is
  removed (its position made NaN: the next step's binning drops it, and the host's read-outs
  leave it out until then, :meth:`ParticleState.live`); an outlet buffer element back in front of its
  patch (d >= 0) is fluid again (and counted back); the others keep their velocity
  (frozen) and take the outlet's density;
- a fluid element behind a patch (-L < d < 0, within its extent) joins its buffer and is
  counted (an outlet's: out; an inlet's: backflow, against the inflow).

Buffer elements take part in every neighbour sum of the fluid; their own rates are zeroed
(``scheme.finish_element``) and the walls leave them alone, so they move only as set here.
Extrapolated quantities come from a Shepard interpolation of the fluid at the element's
mirror point x - 2 d n.  Counts are exact integers; the volume and temperature sums since
the host last read them are kept apart (:meth:`take_sums`), so that f32 sums stay short.
"""

import numpy as np
import taichi as ti

from .patches import FLUID, INLET, SHAPE_CODES

P_CONSTANT, P_HYDROSTATIC, P_EXTRAPOLATED = 0, 1, 2  # how a buffer's density is set
V_FROZEN, V_EXTRAPOLATED = 0, 1  # an outlet buffer's velocity
EMPTY_MIRROR = 0.1  # Shepard sum below which a mirror point sees no fluid (the value stays)


@ti.data_oriented
class OpenBoundaries:
    def __init__(self, consts, state, grid, kernel, eos, patches, cfg, real):
        self.consts = consts
        self.state = state
        self.grid = grid
        self.kernel = kernel
        self.eos = eos
        self.patches = list(patches)
        dim = consts.dim
        self.dim = dim
        n = len(self.patches)
        self.n_zones = n
        self.kind = ti.field(ti.i32, n)
        self.shape = ti.field(ti.i32, n)
        self.center = ti.Vector.field(dim, real, n)
        self.normal = ti.Vector.field(dim, real, n)
        self.t1 = ti.Vector.field(dim, real, n)
        self.t2 = ti.Vector.field(dim, real, n)
        self.half = ti.Vector.field(2, real, n)
        self.length = ti.field(real, n)  # buffer length L [m]
        self.speed = ti.field(real, n)  # U(t) [m/s], set by the host before each step
        self.profile_scale = ti.field(real, n)  # 0: uniform; else f = scale (1 - (r/a)^2)
        self.p_mode = ti.field(ti.i32, n)
        self.p_value = ti.field(real, n)  # [Pa] constant pressure, or rho0 |g| free_surface height
        self.v_mode = ti.field(ti.i32, n)
        self.temperature = ti.field(real, n)  # T_in - T_ref [K]
        verts = [len(p.polygon) for p in self.patches if p.polygon is not None]
        self.max_verts = max(verts, default=1)
        self.n_verts = ti.field(ti.i32, n)
        self.verts = ti.Vector.field(2, real, (n, self.max_verts))
        self.extrapolates = any(self._p_mode(p) == P_EXTRAPOLATED or p.kind != INLET for p in self.patches)
        # counters: net elements through each patch (inlets: in, outlets: out), seeded, removed
        self.count = ti.field(ti.i32, n)
        self.created = ti.field(ti.i32, n)
        self.removed = ti.field(ti.i32, n)
        self.vol_sum = ti.field(real, n)  # sum m/rho of the net crossings since the host's last read [m^D]
        self.temp_sum = ti.field(real, n)  # sum T - T_ref of the same [K]
        self.progress = ti.Vector.field(3, real, n)  # see inlet_progress
        self.next_id = ti.field(ti.i32, ())
        self.overflow = ti.field(ti.i32, ())
        self.pending = ti.field(ti.i32, ())  # elements removed by the last pass, dropped by the next binning
        g = np.asarray(cfg.fluid.gravity, float)
        self.up = tuple(float(c) for c in (-g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.zeros(dim)))
        self.g_norm = float(np.linalg.norm(g))
        self._fill(cfg)

    @staticmethod
    def _p_mode(p) -> int:
        c = p.config
        if p.kind == INLET:
            return {"imposed": P_CONSTANT, "hydrostatic": P_HYDROSTATIC, "extrapolated": P_EXTRAPOLATED}[c.density]
        return P_EXTRAPOLATED if c.pressure is None else P_CONSTANT

    @staticmethod
    def _v_mode(p) -> int:
        return V_EXTRAPOLATED if p.kind != INLET and p.config.velocity == "extrapolated" else V_FROZEN

    def _fill(self, cfg):
        t_ref = self.consts.t_ref
        for k, p in enumerate(self.patches):
            c = p.config
            self.kind[k] = p.kind
            self.shape[k] = SHAPE_CODES[p.shape]
            self.center[k] = p.center.tolist()
            self.normal[k] = p.normal.tolist()
            self.t1[k] = p.tangents[0].tolist()
            self.t2[k] = (p.tangents[1] if self.dim == 3 else p.tangents[0]).tolist()
            self.half[k] = [p.half[0], p.half[-1]]
            self.length[k] = p.buffer_length
            self.p_mode[k] = self._p_mode(p)
            self.v_mode[k] = self._v_mode(p)
            if p.kind == INLET:
                self.profile_scale[k] = p.profile_scale
                self.p_value[k] = (self.consts.rho0 * self.g_norm * c.free_surface) if c.density == "hydrostatic" \
                    else 0.0
                self.temperature[k] = (c.temperature - t_ref) if c.temperature is not None else 0.0
            else:
                self.p_value[k] = c.pressure if c.pressure is not None else 0.0
            if p.polygon is not None:
                self.n_verts[k] = len(p.polygon)
                for q, v in enumerate(p.polygon):
                    self.verts[k, q] = v.tolist()

    # --- geometry -----------------------------------------------------------------
    @ti.func
    def signed_distance(self, z, x):
        """n.(x - c) [m]: > 0 in front of patch z (the fluid domain), < 0 behind it."""
        return (x - self.center[z]).dot(self.normal[z])

    @ti.func
    def within(self, z, x):
        """x lies over patch z (its projection along the normal inside the patch)."""
        r = x - self.center[z]
        u = r.dot(self.t1[z])
        ok = ti.abs(u) <= self.half[z][0]
        if ti.static(self.dim == 3):
            w = r.dot(self.t2[z])
            shape = self.shape[z]
            if shape == SHAPE_CODES["disc"]:
                ok = u * u + w * w <= self.half[z][0] ** 2
            elif shape == SHAPE_CODES["rectangle"]:
                ok = ok and ti.abs(w) <= self.half[z][1]
            elif shape == SHAPE_CODES["polygon"]:
                inside = False
                m = self.n_verts[z]
                for q in range(m):
                    a = self.verts[z, q]
                    b = self.verts[z, (q + 1) % m]
                    if (a[1] > w) != (b[1] > w):
                        if u < a[0] + (w - a[1]) * (b[0] - a[0]) / (b[1] - a[1]):
                            inside = not inside
                ok = inside
        return ok

    @ti.func
    def inflow_velocity(self, z, x):
        """U(t) f(r) n of inlet z at x [m/s]."""
        f = 1.0
        if self.profile_scale[z] > 0.0:
            r = x - self.center[z]
            r = r - r.dot(self.normal[z]) * self.normal[z]
            q = r.norm_sqr() / (self.half[z][0] ** 2)
            f = self.profile_scale[z] * ti.max(1.0 - q, 0.0)
        return (self.speed[z] * f) * self.normal[z]

    @ti.func
    def imposed_density(self, z, x):
        p = self.p_value[z]
        if self.p_mode[z] == P_HYDROSTATIC:  # rho0 |g| (h - z), z the height along -g
            p = self.p_value[z] - self.consts.rho0 * self.g_norm * x.dot(ti.Vector(self.up))
        return self.eos.density(p)

    # --- the end-of-step pass ----------------------------------------------------------
    @ti.func
    def update_loops(self):
        st = self.state
        n = st.n_active[None]
        self.overflow[None] = 0
        self.pending[None] = 0
        if ti.static(self.grid.stable):  # seeds in index order, so that a CPU run repeats bit for bit
            ti.loop_config(serialize=True)
        for i in range(n):
            zone = st.zone[i]
            if zone >= 0:
                z = zone % self.n_zones
                d = self.signed_distance(z, st.x[i])
                if not self.grid.in_domain(st.x[i]):  # an outlet's buffer element carried out sideways
                    self._remove(i, z)
                elif self.kind[z] == INLET:
                    if d >= 0.0:
                        self._enter(i, z, zone == z)
                    else:
                        self._drive_inlet(i, z)
                elif d < -self.length[z]:
                    self._remove(i, z)
                elif d >= 0.0:
                    st.zone[i] = FLUID  # back into the domain: counted back
                    self._count(i, z, -1)
                else:
                    self._hold_outlet(i, z)
            else:
                for k in range(self.n_zones):
                    d = self.signed_distance(k, st.x[i])
                    if d < 0.0 and d > -self.length[k] and self.within(k, st.x[i]):
                        if self.kind[k] == INLET:  # backflow into an inlet's buffer: carried back in
                            st.zone[i] = k + self.n_zones
                            self._count(i, k, -1)
                            self._drive_inlet(i, k)
                        else:
                            st.zone[i] = k
                            self._count(i, k, 1)
                            self._hold_outlet(i, k)
                        break
        if st.n_active[None] > st.capacity:
            st.n_active[None] = st.capacity
        if ti.static(self.extrapolates):
            for i in range(n):
                zone = st.zone[i]
                if zone >= 0:
                    z = zone % self.n_zones
                    outlet = self.kind[z] != INLET
                    moves = outlet and (self.v_mode[z] == V_EXTRAPOLATED or zone != z)
                    if self.p_mode[z] == P_EXTRAPOLATED or moves:
                        self._extrapolate(i, z, moves)

    @ti.func
    def _count(self, i, z, sign):
        st = self.state
        self.count[z] += sign
        self.vol_sum[z] += sign * self.consts.mass / st.rho[i]
        if ti.static(self.consts.thermal):
            self.temp_sum[z] += sign * st.T[i]

    @ti.func
    def _set_rest(self, i):
        """Zero rates and the history equal to the state: nothing but this pass moves a buffer element."""
        st = self.state
        st.a[i] = ti.Vector.zero(float, self.dim)
        st.drho[i] = 0.0
        if ti.static(st.history):
            st.v_prev[i] = st.v[i]
            st.rho_prev[i] = st.rho[i]
        if ti.static(self.consts.thermal):
            st.dTdt[i] = 0.0

    @ti.func
    def _drive_inlet(self, i, z):
        st = self.state
        st.v[i] = self.inflow_velocity(z, st.x[i])
        if self.p_mode[z] != P_EXTRAPOLATED:
            st.rho[i] = self.imposed_density(z, st.x[i])
        if ti.static(self.consts.thermal):
            st.T[i] = self.temperature[z]
        self._set_rest(i)

    @ti.func
    def _hold_outlet(self, i, z):
        st = self.state
        if self.p_mode[z] == P_CONSTANT:
            st.rho[i] = self.eos.density(self.p_value[z])
        self._set_rest(i)

    @ti.func
    def _remove(self, i, z):
        st = self.state
        self.removed[z] += 1
        self.pending[None] += 1
        st.x[i] = ti.Vector([ti.math.nan] * self.dim)  # the next binning drops it

    @ti.func
    def _enter(self, i, z, seeds):
        """Inlet buffer element i crossed its patch: fluid now; a new one a buffer length
        upstream when it was of the lattice (`seeds`)."""
        st = self.state
        st.zone[i] = FLUID
        self._count(i, z, 1)
        if seeds:
            self._seed(i, z)

    @ti.func
    def _seed(self, i, z):
        st = self.state
        k = ti.atomic_add(st.n_active[None], 1)
        if k < st.capacity:
            self.created[z] += 1
            st.x[k] = self.grid.wrap(st.x[i] - self.length[z] * self.normal[z])
            st.rho[k] = st.rho[i]
            st.id[k] = ti.atomic_add(self.next_id[None], 1)
            st.zone[k] = z
            if ti.static(self.consts.thermal):
                st.T[k] = self.temperature[z]
            self._drive_inlet(k, z)
        else:
            self.overflow[None] += 1

    @ti.func
    def _mirror_pair(self, i, j, xij, r2, acc: ti.template()):
        st = self.state
        if st.zone[j] == FLUID:
            wv = self.kernel.w(ti.sqrt(r2)) * self.consts.mass / st.rho[j]
            acc[0] += wv
            acc[1] += wv * st.rho[j]
            for a in ti.static(range(self.dim)):
                acc[2 + a] += wv * st.v[j][a]

    @ti.func
    def _extrapolate(self, i, z, moves):
        st = self.state
        d = self.signed_distance(z, st.x[i])
        xm = st.x[i] - 2.0 * d * self.normal[z]
        acc = ti.Vector.zero(float, 2 + self.dim)
        self.grid.for_each_neighbor(-1, xm, st.x, self._mirror_pair, acc)
        if acc[0] > EMPTY_MIRROR:
            if self.p_mode[z] == P_EXTRAPOLATED:
                st.rho[i] = acc[1] / acc[0]
                if ti.static(st.history):
                    st.rho_prev[i] = st.rho[i]
            if moves:
                v = ti.Vector.zero(float, self.dim)
                for a in ti.static(range(self.dim)):
                    v[a] = acc[2 + a] / acc[0]
                st.v[i] = v
                if ti.static(st.history):
                    st.v_prev[i] = v

    # --- the inlets' buffers in progress --------------------------------------------
    @ti.kernel
    def _measure_progress(self):
        st = self.state
        for k in range(self.n_zones):
            self.progress[k] = ti.Vector.zero(float, 3)
        for i in range(st.n_active[None]):
            z = st.zone[i]
            if z >= 0 and z < self.n_zones:
                if self.kind[z] == INLET:
                    f = (self.signed_distance(z, st.x[i]) + self.length[z]) / self.length[z]
                    t = 0.0
                    if ti.static(self.consts.thermal):
                        t = st.T[i]
                    self.progress[z] += ti.Vector([f, f * self.consts.mass / st.rho[i], f * t])

    def inlet_progress(self) -> np.ndarray:
        """(Z, 3): per inlet the sum over its lattice's buffer elements of the fraction of the
        buffer each has crossed, (d + L) / L, and the same weighted with m / rho [m^D] and with
        T - T_ref [K].  Each crossing takes 1 from it as the count gains 1, so count + this
        grows smoothly, at the rate of the inflow, between the lattice's crossings."""
        self._measure_progress()
        return self.progress.to_numpy().astype(float)

    # --- host ------------------------------------------------------------------------
    def set_speeds(self, speeds) -> None:
        """U [m/s] per zone (0 for outlets) for the next step."""
        for k, u in enumerate(speeds):
            self.speed[k] = u

    def take_sums(self) -> tuple[np.ndarray, np.ndarray]:
        """(volume [m^D], sum of T - T_ref [K]) of the crossings since the last call, then zeroed."""
        vol = self.vol_sum.to_numpy().astype(float)
        temp = self.temp_sum.to_numpy().astype(float)
        self.vol_sum.fill(0.0)
        self.temp_sum.fill(0.0)
        return vol, temp
