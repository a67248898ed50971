"""Time integration: kick-drift-kick with the density drifted, one Taichi kernel per step,
and the time-step control.

    v(n+1/2)   = v(n) + dt/2 a(n)
    x(n+1)     = x(n) + dt v(n+1/2)                    (wrapped on periodic axes)
    -- neighbour grid rebuilt, particles reordered, those outside the domain dropped
    rho(n+1/2) = rho(n) + dt/2 drho/dt(n-1/2)           (predictor)
    rho(n+1)   = rho(n) + dt drho/dt(x(n+1/2), rho(n+1/2), v(n+1/2)),
                 x_ij(n+1/2) = x_ij(n+1) - dt/2 v_ij(n+1/2)   (midpoint rule)
    a(n+1)     = a(x(n+1), rho(n+1), v(n+1/2))          (pressure, viscosity, walls)
    v(n+1)     = v(n+1/2) + dt/2 a(n+1)
    T(n+1)     = T(n) + dt dT/dt(x(n+1), T(n))          (thermal model)
    x(n+1)    += -A h |v(n+1)| dt grad C               (particle shifting, .equations.shifting)

``method.time_integrator = "verlet"`` takes one neighbour loop per step instead of two: the
two-step Verlet scheme of DualSPHysics (Crespo et al. 2015, docs/fluid.md (F-22b)), every
rate of a step evaluated at one state (x(n), v(n), rho(n); the viscous terms and the wall
forces' velocity at v(n-1), rho(n-1)) after the previous step's update:

    x(n+1)   = x(n) + dt v(n) + dt^2/2 a(n)
    v(n+1)   = v(n-1) + (dt(n-1) + dt) a(n),   rho(n+1) = rho(n-1) + (dt(n-1) + dt) drho/dt(n)
    T(n+1)   = T(n) + dt dT/dt(n)
    -- neighbour grid rebuilt; a(n+1), drho/dt(n+1), dT/dt(n+1) in one loop; shifting

and every ``verlet_euler_interval``-th step (and the first after a build, reset or
evaluation) an Euler step v(n+1) = v(n) + dt a(n), rho(n+1) = rho(n) + dt drho/dt(n), which
keeps the scheme's second, alternating solution small.  After each centred step the
Robert-Asselin filter v(n) += nu (v(n+1) - 2 v(n) + v(n-1)) (and rho alike) damps it
further, enough for the density diffusion; the viscous terms (Morris, artificial) and the
wall forces' velocity (dashpot, wall shear), stiffer, see v(n-1), rho(n-1): centred, they
make that solution grow (measured: Poiseuille and Couette flows blew up within 180 steps).  The centred step is neutrally stable for the
acoustic modes only below omega dt = 1 (the midpoint scheme's leapfrog below 2).

Positions and density drift together, so pressure is evaluated with a density in step
with the positions (a density lagging half a step behind drives the acoustic modes
unstable at C_t = 0.25), and the density drift is second order (midpoint rule;
tests/test_integrator.py measures the order).  The viscous terms see v(n+1/2).  Fusing
the phases into one kernel keeps the per-step launch cost low for small cases; a step of
dt = 0 is the evaluation of the rates at the current state (``evaluate``), so a build
compiles the physics once.
"""

import math

import taichi as ti

from .schema import INTEGRATORS
from .walls.contact import stiffness
from .walls.law_registry import WALL_LAWS

NO_PARTICLES = -2.0  # returned instead of a time step when every element has left
NOT_FINITE = -1.0  # returned when an element has a non-finite velocity, acceleration or density
CAPACITY_FULL = -3.0  # returned when an inlet could not seed an element (the capacity is full)
FINITE_BOUND = 1e30  # |v|, |a|, rho at or above this count as non-finite
CONTACT_DENSITY_MARGIN = 1.05  # K of the time-step limit taken at 1.05 rho0
CONTACT_STEP_FACTOR = 0.5  # dt <= 0.5 / (omega (1 + f_d)), omega = sqrt(K/m) of the wall spring
FORCE_STEP_FACTOR = 0.25  # dt <= 0.25 sqrt(h / max|a|), Monaghan (1989)
VISCOUS_STEP_FACTOR = 0.125  # dt <= 0.125 rho h^2 / mu, Morris et al. (1997)
THERMAL_STEP_FACTOR = 0.1  # dt <= 0.1 rho c_p h^2 / k (docs/fluid.md (F-23))
WALL_SHEAR_STEP_FACTOR = 1.0  # dt <= 1 / lambda, lambda = dF_t/dU / m of the stiffest wall shear contact
                              # (explicit damping is stable below 2 / lambda; half of that leaves room
                              # for the SPH viscous term acting on the same element)
VERLET_SHEAR_SHARE = 0.5  # of WALL_SHEAR_STEP_FACTOR with the Verlet integrator
STATIC_LIMITS = ("viscous", "wall_contact", "wall_shear", "thermal")  # limits fixed during a run


@ti.data_oriented
class Midpoint:
    """The drift's midpoint the density loop sees: half the step [s] and rho(n+1/2) [kg/m^3]."""

    def __init__(self, state, real):
        self.half_dt = ti.field(real, ())
        self.rho = ti.field(real, state.capacity)


ROBERT_ASSELIN = 0.05  # nu of the filter q(n) += nu (q(n+1) - 2 q(n) + q(n-1)) after a centred Verlet step
NO_HISTORY = -1  # Stepper.verlet_steps after a build, reset or evaluation: the next step is an Euler step


@ti.data_oriented
class Stepper:
    def __init__(self, consts, params, state, grid, scheme, midpoint, real, walls=None,
                 integrator: str = "midpoint", euler_interval: int = 40, openings=None):
        """scheme: the fluid's loops (:mod:`.equations.scheme`); midpoint: the midpoint
        integrator's :class:`Midpoint` (None with "verlet"); walls: the wall interaction or
        None (its stiffest shear contact bounds the step); integrator: one of INTEGRATORS;
        euler_interval: the Verlet scheme's every how many steps an Euler step; openings:
        the open boundaries (:class:`taichi_sph.openings.zones.OpenBoundaries`) or None."""
        if integrator not in INTEGRATORS:
            raise ValueError(f"integrator {integrator!r}: expected one of {INTEGRATORS}")
        self.verlet = integrator == "verlet"
        self.euler_interval = int(euler_interval)
        # the Verlet step damps over dt(n-1) + dt with the shear one step back: a single
        # damped mode is unstable from lambda dt ~ 1.04, so it keeps half the midpoint's margin
        self.shear_factor = WALL_SHEAR_STEP_FACTOR * (VERLET_SHEAR_SHARE if self.verlet else 1.0)
        if self.verlet:
            self.verlet_steps = ti.field(ti.i32, ())  # Verlet steps since the last Euler step, or NO_HISTORY
            self.dt_prev = ti.field(real, ())  # the last step [s]
            self.verlet_steps[None] = NO_HISTORY
        self.consts = consts
        self.params = params
        self.state = state
        self.grid = grid
        self.scheme = scheme
        self.midpoint = midpoint
        self.walls = walls
        self.openings = openings
        self.has_openings = openings is not None
        self.shear_limited = walls is not None and walls.no_slip
        self.max_speed = ti.field(real, ())
        self.max_accel = ti.field(real, ())
        self.n_bad = ti.field(ti.i32, ())
        self.dt_out = ti.field(real, ())
        self.max_speed_seen = ti.field(real, ())  # largest max|v| since the build or reset [m/s]

    def step(self, dt: float, time_step_factor: float, other_limit: float) -> float:
        """Advance by dt [s] (0: evaluate the rates only); return the next adaptive step [s]
        (NOT_FINITE, NO_PARTICLES: the run cannot go on)."""
        if self.verlet:
            return self._verlet_step(dt, time_step_factor, other_limit)
        return self._midpoint_step(dt, time_step_factor, other_limit)

    def half_step(self) -> float:
        """Half the last step [s] (the midpoint integrator's forces saw v - half_step a); 0
        with the Verlet integrator, whose forces' velocity is the state's v_prev."""
        return 0.0 if self.verlet else float(self.midpoint.half_dt[None])

    @ti.kernel
    def _midpoint_step(self, dt: float, time_step_factor: float, other_limit: float) -> float:
        self.kick_drift_loop(dt)
        self.resort_loops()
        self.predict_density_loop(dt)
        self.scheme.density_rate_loop()
        self.drift_density_loop(dt)
        self.scheme.acceleration_loops()
        self.kick_loop(dt)
        self.end_of_step_loops(dt, time_step_factor, other_limit)
        return self.dt_out[None]

    @ti.kernel
    def _verlet_step(self, dt: float, time_step_factor: float, other_limit: float) -> float:
        self.verlet_update_loop(dt)
        self.resort_loops()
        self.scheme.rates_loops()
        self.end_of_step_loops(dt, time_step_factor, other_limit)
        return self.dt_out[None]

    @ti.func
    def resort_loops(self):
        """The neighbour grid rebuilt and the elements reordered by cell (those outside dropped)."""
        self.grid.bin_loop(self.state.x, self.state.n_active)
        self.grid.scan_loop(self.state.n_active)
        self.state.permute_loops(self.grid.dest, self.grid.n_kept)

    @ti.func
    def end_of_step_loops(self, dt, time_step_factor, other_limit):
        """The shifting (if on), the open boundaries' pass (if any), then the next step into
        dt_out (NO_PARTICLES when none is left, CAPACITY_FULL when an inlet found no room)."""
        if ti.static(self.scheme.shifted):
            self.scheme.shifting.shift_loop(dt)
        if ti.static(self.has_openings):
            self.openings.update_loops()
        self.time_step_loop(time_step_factor, other_limit)
        if self.state.n_active[None] == 0:
            self.dt_out[None] = NO_PARTICLES
        if ti.static(self.has_openings):
            if self.openings.overflow[None] > 0:
                self.dt_out[None] = CAPACITY_FULL

    @ti.kernel
    def next_time_step(self, time_step_factor: float, other_limit: float) -> float:
        """The adaptive step [s] of the current state without stepping (after a parameter change)."""
        self.time_step_loop(time_step_factor, other_limit)
        return self.dt_out[None]

    # --- kick-drift-kick ------------------------------------------------------------
    @ti.func
    def kick_drift_loop(self, dt):
        """v(n+1/2) = v(n) + dt/2 a(n); x(n+1) = x(n) + dt v(n+1/2)."""
        st = self.state
        for i in range(st.n_active[None]):
            st.v[i] += 0.5 * dt * st.a[i]
            st.x[i] = self.grid.wrap(st.x[i] + dt * st.v[i])

    @ti.func
    def predict_density_loop(self, dt):
        """rho(n+1/2) = rho(n) + dt/2 drho/dt(n-1/2), the predictor of the midpoint rule."""
        st = self.state
        self.midpoint.half_dt[None] = 0.5 * dt
        for i in range(st.n_active[None]):
            self.midpoint.rho[i] = st.rho[i] + 0.5 * dt * st.drho[i]

    @ti.func
    def drift_density_loop(self, dt):
        """rho(n+1) = rho(n) + dt drho/dt(n+1/2)."""
        st = self.state
        for i in range(st.n_active[None]):
            st.rho[i] += dt * st.drho[i]

    @ti.func
    def kick_loop(self, dt):
        """v(n+1) = v(n+1/2) + dt/2 a(n+1); T(n+1) = T(n) + dt dT/dt."""
        st = self.state
        for i in range(st.n_active[None]):
            st.v[i] += 0.5 * dt * st.a[i]
            if ti.static(self.consts.thermal):
                st.T[i] += dt * st.dTdt[i]

    # --- Verlet ------------------------------------------------------------------------
    @ti.func
    def verlet_update_loop(self, dt):
        """x, v, rho (and T) to step n+1 from the rates of step n: a centred step, or an
        Euler step every euler_interval steps and when there is no history; dt = 0 leaves
        the state as it is and forgets the history."""
        st = self.state
        centred = False
        if dt == 0.0:
            self.verlet_steps[None] = NO_HISTORY
        elif self.verlet_steps[None] == NO_HISTORY or self.verlet_steps[None] >= self.euler_interval - 1:
            self.verlet_steps[None] = 0
        else:
            self.verlet_steps[None] += 1
            centred = True
        span = self.dt_prev[None] + dt  # t(n+1) - t(n-1)
        for i in range(st.n_active[None]):
            v, rho = st.v[i], st.rho[i]
            st.x[i] = self.grid.wrap(st.x[i] + dt * v + (0.5 * dt * dt) * st.a[i])
            if centred:
                st.v[i] = st.v_prev[i] + span * st.a[i]
                st.rho[i] = st.rho_prev[i] + span * st.drho[i]
            else:
                st.v[i] = v + dt * st.a[i]
                st.rho[i] = rho + dt * st.drho[i]
            if centred:  # the Robert-Asselin filter of the middle level damps the second solution
                st.v_prev[i] = v + ROBERT_ASSELIN * (st.v[i] - 2.0 * v + st.v_prev[i])
                st.rho_prev[i] = rho + ROBERT_ASSELIN * (st.rho[i] - 2.0 * rho + st.rho_prev[i])
            else:
                st.v_prev[i] = v
                st.rho_prev[i] = rho
            if ti.static(self.consts.thermal):
                st.T[i] += dt * st.dTdt[i]
        self.dt_prev[None] = dt

    # --- time-step control ----------------------------------------------------------
    @ti.func
    def time_step_loop(self, time_step_factor, other_limit):
        """Adaptive step [s] into dt_out from the acoustic and body-force limits,
        `other_limit` (the static limits) and the wall-shear limit of the last force
        evaluation; NOT_FINITE when any element has a non-finite velocity, acceleration or
        density."""
        st = self.state
        self.max_speed[None] = 0.0
        self.max_accel[None] = 0.0
        self.n_bad[None] = 0
        for i in range(st.n_active[None]):
            vs = st.v[i].norm()
            am = st.a[i].norm()
            if not (vs < FINITE_BOUND and am < FINITE_BOUND and st.rho[i] > 0.0 and st.rho[i] < FINITE_BOUND):
                self.n_bad[None] += 1
            else:
                ti.atomic_max(self.max_speed[None], vs)
                ti.atomic_max(self.max_accel[None], am)
        ti.atomic_max(self.max_speed_seen[None], self.max_speed[None])
        dt = NOT_FINITE
        if self.n_bad[None] == 0:
            h = self.consts.h
            dt = time_step_factor * h / (self.params.fluid[None].c + self.max_speed[None])
            if self.max_accel[None] > 0.0:
                dt = ti.min(dt, FORCE_STEP_FACTOR * ti.sqrt(h / self.max_accel[None]))
            if ti.static(self.shear_limited):
                if self.walls.max_rate[None] > 0.0:
                    dt = ti.min(dt, self.shear_factor / self.walls.max_rate[None])
            dt = ti.min(dt, other_limit)
        self.dt_out[None] = dt

    def time_step_limits(self, time_step_factor, max_speed, max_accel, wall_configs) -> dict:
        """The individual limits [s] at the current parameters (:func:`time_step_limits`)."""
        p = self.params
        return time_step_limits(self.consts, p.value("c"), p.value("mu"),
                                p.value("cp") if self.consts.thermal else 0.0,
                                p.value("k_heat") if self.consts.thermal else 0.0,
                                time_step_factor, max_speed, max_accel, wall_configs, self.shear_factor)

    def static_limit(self, time_step_factor, wall_configs) -> float:
        """The smallest of the limits that do not change during a run [s] (inf: none)."""
        lim = self.time_step_limits(time_step_factor, 0.0, 0.0, wall_configs)
        return min([v for k, v in lim.items() if k in STATIC_LIMITS], default=math.inf)


def contact_omega(consts, c, wall_configs) -> float:
    """Largest wall-spring angular frequency sqrt(K/m) times (1 + f_d) [1/s], K at
    CONTACT_DENSITY_MARGIN rho0 and sound speed c [m/s]."""
    best = 0.0
    for wc in wall_configs:
        k = stiffness(wc.stiffness_factor, CONTACT_DENSITY_MARGIN * consts.rho0, c, consts.element_size, consts.dim)
        best = max(best, math.sqrt(k / consts.mass) * (1.0 + wc.damping_factor))
    return best


def time_step_limits(consts, c, mu, cp, k_heat, time_step_factor, max_speed, max_accel, wall_configs,
                     shear_factor: float = WALL_SHEAR_STEP_FACTOR) -> dict:
    """The individual limits [s] (docs/fluid.md (F-23)) for sound speed c [m/s], viscosity mu [Pa s],
    c_p [J/(kg K)] and k [W/(m K)] (read only with the thermal model), the given max |v|
    [m/s] and max |a| [m/s^2].  Host only: ``taichi-sph info`` calls it before Taichi starts."""
    cs = consts
    lim = {"acoustic": time_step_factor * cs.h / (c + max_speed)}
    if mu > 0:
        lim["viscous"] = VISCOUS_STEP_FACTOR * cs.rho0 * cs.h ** 2 / mu
    if max_accel > 0:
        lim["body_force"] = FORCE_STEP_FACTOR * math.sqrt(cs.h / max_accel)
    omega = contact_omega(cs, c, wall_configs)
    if omega > 0:
        lim["wall_contact"] = CONTACT_STEP_FACTOR / omega
    if cs.thermal:
        lim["thermal"] = THERMAL_STEP_FACTOR * cs.rho0 * cp * cs.h ** 2 / k_heat
    floors = [wc.distance_floor_factor * cs.element_size for wc in wall_configs
              if WALL_LAWS[wc.boundary_type].floor_shear_limit]
    if floors and mu > 0:
        # the laminar wall shear at d = d_min: lambda = mu A / (d_min m) = nu / (d_min s0)
        lim["wall_shear"] = shear_factor * min(floors) * cs.element_size * cs.rho0 / mu
    return lim
