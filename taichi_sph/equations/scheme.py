"""The weakly compressible scheme (docs/fluid.md): which terms a case needs, and the loops
that evaluate them.

The midpoint integrator (see :mod:`taichi_sph.integrator`) takes two neighbour loops per
step: the density rate at the drift's midpoint, then the accelerations (and temperature
rates) at its end, with the wall interaction (:mod:`taichi_sph.walls.interaction`) per
element.  The Verlet integrator takes one: density rate, accelerations and temperature
rates of the same state in one loop (``rates_loops``), each pair's geometry and kernel
gradient computed once.  The loops run ``for t in ti.static(terms)``, so every term is
inlined into one fused loop body.
"""

import taichi as ti

from .conduction import Conduction
from .continuity import Continuity, DensityDiffusion
from .eos import EQUATIONS_OF_STATE
from .momentum import ArtificialViscosity, Gravity, MorrisViscosity, Pressure
from .pair import pair_type
from ..walls.interaction import NO_Y_PLUS


@ti.data_oriented
class WeaklyCompressibleScheme:
    def __init__(self, consts, params, state, grid, kernel, real, midpoint, thin_walls, walls=None, shifting=None,
                 patch_heat=None):
        """midpoint: the integrator's half step and rho(n+1/2); thin_walls: pairs they cut
        are skipped; walls: the wall interaction, None without wall surfaces; shifting: the
        particle shifting (:mod:`.shifting`), whose concentration sums the density loop
        takes, or None; patch_heat: the open boundaries' patch conduction
        (:class:`taichi_sph.openings.patch_heat.PatchConduction`), or None."""
        self.consts = consts
        self.params = params
        self.state = state
        self.grid = grid
        self.kernel = kernel
        self.midpoint = midpoint
        self.thin_walls = thin_walls
        self.walls = walls
        self.has_walls = walls is not None
        self.no_slip_walls = self.has_walls and walls.no_slip  # the walls keep each element's y+
        self.shifting = shifting
        self.shifted = shifting is not None
        self.patch_heat = patch_heat
        self.counts_patch_heat = patch_heat is not None
        # the near-wall pressure correction renormalises the pressure part of the pair sum
        self.renormalised = self.has_walls and walls.renormalised
        self.Pair = pair_type(consts.dim)
        vec = ti.types.vector(consts.dim, float)
        self.Rates = ti.types.struct(a=vec, q=float, **({"ap": vec} if self.renormalised else {}))
        # the one-loop sums: the acceleration's and d = [drho (, C, grad C of the shifting)]
        self.n_density = 2 + consts.dim if self.shifted else 1
        self.AllRates = ti.types.struct(a=vec, q=float, d=ti.types.vector(self.n_density, float),
                                        **({"ap": vec} if self.renormalised else {}))
        self.terms_for(consts, params, state, real)

    def terms_for(self, consts, params, state, real):
        """The lists of terms; a new term is one line here."""
        self.eos = EQUATIONS_OF_STATE[consts.eos](consts, params, state)
        pressure = Pressure(consts, state, real)
        self.element_terms = [self.eos, pressure]  # per element, before the force loop
        self.density_terms = [Continuity(consts), DensityDiffusion(consts, params)]
        self.momentum_terms = [pressure, MorrisViscosity(consts, params), ArtificialViscosity(consts, params)]
        self.body_terms = [Gravity(params)]
        self.heat_terms = [Conduction(consts, params, state)] if consts.thermal else []

    # --- density rate ----------------------------------------------------------------
    @ti.func
    def density_rate_loop(self):
        """drho/dt of every live element at the drift's midpoint (x, rho at n+1/2, v(n+1/2))."""
        st = self.state
        if ti.static(self.thin_walls.active):
            for i in range(st.n_active[None]):
                self.thin_walls.sample(i)
        for i in range(st.n_active[None]):
            if ti.static(self.shifted):  # [drho, C, grad C]
                acc = ti.Vector.zero(float, 2 + self.consts.dim)
                self.grid.for_each_neighbor(i, st.x[i], st.x, self._density_pair, acc)
                st.drho[i] = acc[0]
                self.shifting.store(i, acc)
            else:
                acc = ti.Vector([0.0])
                self.grid.for_each_neighbor(i, st.x[i], st.x, self._density_pair, acc)
                st.drho[i] = acc[0]
            if ti.static(st.zoned):
                if st.zone[i] >= 0:  # an open boundary's buffer: its density is set by its boundary
                    st.drho[i] = 0.0

    @ti.func
    def _density_pair(self, i, j, xij_end, r2_end, acc: ti.template()):
        # the drift's midpoint: x_ij(n+1/2) = x_ij(n+1) - dt/2 v_ij(n+1/2), rho(n+1/2)
        st = self.state
        vij = st.v[i] - st.v[j]
        xij = xij_end - self.midpoint.half_dt[None] * vij
        r2 = xij.norm_sqr()
        if r2 > self.consts.r_min2 and r2 < self.grid.radius2 and not self.thin_walls.crosses(i, j, xij_end):
            pr = self.Pair(xij=xij, r2=r2, inv=1.0 / (r2 + self.consts.eta2), f=self.kernel.grad_factor(ti.sqrt(r2)),
                           vij=vij, rho_i=self.midpoint.rho[i], rho_j=self.midpoint.rho[j])
            drho = 0.0
            for t in ti.static(self.density_terms):
                drho += t.pair(i, j, pr)
            acc[0] += drho
        if ti.static(self.shifted):  # at the step's end, where the shift is applied
            if r2_end > self.consts.r_min2 and not self.thin_walls.crosses(i, j, xij_end):
                self.shifting.pair(j, xij_end, r2_end, acc)

    # --- accelerations ---------------------------------------------------------------
    @ti.func
    def acceleration_loops(self):
        """p from rho, then the acceleration (and temperature rate) of every live element
        and the wall loads."""
        st = self.state
        self.element_loop()
        for i in range(st.n_active[None]):
            acc = self.Rates(a=ti.Vector.zero(float, self.consts.dim), q=0.0)
            if ti.static(self.renormalised):
                acc.ap = ti.Vector.zero(float, self.consts.dim)
            self.grid.for_each_neighbor(i, st.x[i], st.x, self._force_pair, acc)
            self.finish_element(i, acc, False)

    @ti.func
    def element_loop(self):
        """The per-element terms (p from rho, p/rho^2) and cleared wall loads, before a force loop."""
        for i in range(self.state.n_active[None]):
            for t in ti.static(self.element_terms):
                t.element(i)
        if ti.static(self.has_walls):
            self.walls.clear_loads()
        if ti.static(self.counts_patch_heat):
            self.patch_heat.clear()

    @ti.func
    def finish_element(self, i, acc: ti.template(), lagged: ti.template()):
        """a_i (and dT_i/dt) from the pair sums `acc`, the walls (lagged: at v one step
        back) and the body force."""
        st = self.state
        a = acc.a
        heat = 0.0
        fluid = True
        if ti.static(st.zoned):  # an open boundary's buffer element: moved by taichi_sph.openings only
            fluid = st.zone[i] < 0
        if ti.static(self.has_walls):
            if fluid:
                v_i = st.v[i]
                if ti.static(lagged):  # (a static if scopes what it assigns: v_i is set before it)
                    v_i = st.v_prev[i]
                w = self.walls.force_on(i, v_i)
                a += w.force / self.consts.mass
                heat = w.heat
                if ti.static(self.renormalised):
                    a += acc.ap + self.walls.renormalise(i, w, acc.ap)
        for t in ti.static(self.body_terms):
            a += t.element(i)
        q = acc.q
        if ti.static(st.zoned):
            if not fluid:
                if ti.static(self.counts_patch_heat):
                    self.patch_heat.add_buffer(i, q)
                a = ti.Vector.zero(float, self.consts.dim)
                q = 0.0
                if ti.static(self.no_slip_walls):
                    self.walls.y_plus[i] = NO_Y_PLUS
        st.a[i] = a
        if ti.static(self.consts.thermal):
            # m c_p dT/dt = sum_j Q_ij + Q_wall; the pair terms are already per unit m c_p
            st.dTdt[i] = q + heat / (self.consts.mass * self.params.fluid[None].cp)

    # --- all rates in one loop (the Verlet integrator) ----------------------------------
    @ti.func
    def rates_loops(self):
        """drho/dt, the acceleration (and temperature rate) of every live element at the
        current x, v, rho, and the wall loads, in one neighbour loop."""
        st = self.state
        if ti.static(self.thin_walls.active):
            for i in range(st.n_active[None]):
                self.thin_walls.sample(i)
        self.element_loop()
        for i in range(st.n_active[None]):
            acc = self.AllRates(a=ti.Vector.zero(float, self.consts.dim), q=0.0,
                                d=ti.Vector.zero(float, self.n_density))
            if ti.static(self.renormalised):
                acc.ap = ti.Vector.zero(float, self.consts.dim)
            self.grid.for_each_neighbor(i, st.x[i], st.x, self._all_pair, acc)
            st.drho[i] = acc.d[0]
            if ti.static(st.zoned):
                if st.zone[i] >= 0:
                    st.drho[i] = 0.0
            if ti.static(self.shifted):
                self.shifting.store(i, acc.d)
            self.finish_element(i, acc, True)

    @ti.func
    def _all_pair(self, i, j, xij, r2, acc: ti.template()):
        if r2 > self.consts.r_min2 and not self.thin_walls.crosses(i, j, xij):
            st = self.state
            pr = self._pair_now(i, j, xij, r2)
            # the viscous terms one step back: centred, the scheme's second solution would grow
            lag = self.Pair(xij=xij, r2=r2, inv=pr.inv, f=pr.f, vij=st.v_prev[i] - st.v_prev[j],
                            rho_i=st.rho_prev[i], rho_j=st.rho_prev[j])
            drho = 0.0
            for t in ti.static(self.density_terms):
                drho += t.pair(i, j, lag if ti.static(t.one_step_back) else pr)
            acc.d[0] += drho
            self._momentum_and_heat(i, j, pr, lag, acc)
            if ti.static(self.shifted):
                self.shifting.pair(j, xij, r2, acc.d)

    @ti.func
    def _force_pair(self, i, j, xij, r2, acc: ti.template()):
        if r2 > self.consts.r_min2 and not self.thin_walls.crosses(i, j, xij):
            pr = self._pair_now(i, j, xij, r2)
            self._momentum_and_heat(i, j, pr, pr, acc)

    @ti.func
    def _pair_now(self, i, j, xij, r2):
        """The pair at the end-of-step state (x, v, rho)."""
        st = self.state
        return self.Pair(xij=xij, r2=r2, inv=1.0 / (r2 + self.consts.eta2), f=self.kernel.grad_factor(ti.sqrt(r2)),
                         vij=st.v[i] - st.v[j], rho_i=st.rho[i], rho_j=st.rho[j])

    @ti.func
    def _momentum_and_heat(self, i, j, pr, lag, acc: ti.template()):
        """The momentum terms (those evaluated one step back of `lag`) and heat terms of pair pr into acc."""
        if ti.static(self.renormalised):  # the pressure part apart
            acc.ap += self.momentum_terms[0].pair(i, j, pr)
            a = ti.Vector.zero(float, self.consts.dim)
            for t in ti.static(self.momentum_terms[1:]):
                a += t.pair(i, j, lag if ti.static(t.one_step_back) else pr)
            acc.a += a
        else:
            a = self.momentum_terms[0].pair(i, j, pr)
            for t in ti.static(self.momentum_terms[1:]):
                a += t.pair(i, j, lag if ti.static(t.one_step_back) else pr)
            acc.a += a
        if ti.static(len(self.heat_terms) > 0):
            q = 0.0
            for t in ti.static(self.heat_terms):
                q += t.pair(i, j, pr)
            acc.q += q
