"""One time step as one Taichi kernel: kick-drift-kick with the density drifted.

    v(n+1/2)   = v(n) + dt/2 a(n)
    x(n+1)     = x(n) + dt v(n+1/2)                    (wrapped on periodic axes)
    -- neighbour grid rebuilt, particles reordered, those outside the domain dropped
    rho(n+1/2) = rho(n) + dt/2 drho/dt(n-1/2)           (predictor)
    rho(n+1)   = rho(n) + dt drho/dt(x(n+1/2), rho(n+1/2), v(n+1/2)),
                 x_ij(n+1/2) = x_ij(n+1) - dt/2 v_ij(n+1/2)   (midpoint rule)
    a(n+1)     = a(x(n+1), rho(n+1), v(n+1/2))          (pressure, viscosity, walls)
    v(n+1)     = v(n+1/2) + dt/2 a(n+1)

Positions and density drift together, so pressure is evaluated with a density in step
with the positions (a density lagging half a step behind drives the acoustic modes
unstable at C_t = 0.25), and the density drift is second order (midpoint rule;
tests/test_integrator.py measures the order).  The viscous terms see v(n+1/2).  Fusing
the phases into one kernel keeps the per-step launch cost low for small cases.
"""

import taichi as ti

NO_PARTICLES = -2.0  # returned instead of a time step when every element has left


@ti.data_oriented
class Stepper:
    def __init__(self, fluid, grid, state):
        self.fluid = fluid
        self.grid = grid
        self.state = state

    @ti.kernel
    def step(self, dt: float, time_step_factor: float, other_limit: float) -> float:
        """Advance by dt [s]; return the next adaptive step [s] (< 0: see fluid/NO_PARTICLES)."""
        self.fluid.kick_drift_loop(dt)
        self.grid.bin_loop(self.state.x, self.state.n_active)
        self.grid.scan_loop(self.state.n_active)
        self.state.permute_loops(self.grid.dest, self.grid.n_kept)
        self.fluid.half_density_loop(dt)
        self.fluid.density_rate_loop()
        self.fluid.drift_density_loop(dt)
        self.fluid.acceleration_loops()
        self.fluid.kick_loop(dt)
        self.fluid.time_step_loop(time_step_factor, other_limit)
        if self.state.n_active[None] == 0:
            self.fluid.dt_out[None] = NO_PARTICLES
        return self.fluid.dt_out[None]
