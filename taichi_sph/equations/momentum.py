"""Acceleration terms dv_i/dt [m/s^2]."""

import taichi as ti


@ti.data_oriented
class Pressure:
    """``-sum_j m (p_i/rho_i^2 + p_j/rho_j^2) grad_i W_ij`` (docs/fluid.md (F-14)); p/rho^2 is taken once
    per element before the pair loop (``element``), after the equation of state."""

    one_step_back = False  # every integrator evaluates it at the current state

    def __init__(self, consts, state, real):
        self.mass = consts.mass
        self.state = state
        self.p_over_rho2 = ti.field(real, state.capacity)  # [m^5/(kg s^2)]

    @ti.func
    def element(self, i):
        st = self.state
        self.p_over_rho2[i] = st.p[i] / (st.rho[i] * st.rho[i])

    @ti.func
    def pair(self, i, j, pr):
        return (-self.mass * pr.f * (self.p_over_rho2[i] + self.p_over_rho2[j])) * pr.xij


@ti.data_oriented
class MorrisViscosity:
    """Laminar viscosity (Morris, Fox & Zhu 1997): ``sum_j m (mu_i + mu_j) (x_ij . grad_i W_ij)
    v_ij / (rho_i rho_j (r^2 + eta^2))``, one fluid, mu [Pa s] = ``fluid.viscosity``; divided
    by the operator's second moment on the initial lattice (``Constants.diffusion_scale``)."""

    one_step_back = True  # the Verlet integrator evaluates it from v(n-1), rho(n-1) (taichi_sph.integrator)

    def __init__(self, consts, params):
        self.mass = consts.mass
        self.scale = consts.diffusion_scale
        self.fluid = params.fluid

    @ti.func
    def pair(self, i, j, pr):
        return (self.mass * 2.0 * self.scale * self.fluid[None].mu * pr.f * pr.r2 * pr.inv
                / (pr.rho_i * pr.rho_j)) * pr.vij


@ti.data_oriented
class ArtificialViscosity:
    """Monaghan (1992): ``-sum_j m Pi_ij grad_i W_ij``, ``Pi_ij = -alpha c mu_ij / rho_bar``,
    ``mu_ij = h v_ij . x_ij / (r^2 + eta^2)`` for approaching pairs; alpha [-] is
    ``method.artificial_viscosity``."""

    one_step_back = True  # the Verlet integrator evaluates it from v(n-1), rho(n-1) (taichi_sph.integrator)

    def __init__(self, consts, params):
        self.mass = consts.mass
        self.h = consts.h
        self.fluid = params.fluid

    @ti.func
    def pair(self, i, j, pr):
        coef = 0.0  # receding pairs: none
        vx = pr.vij.dot(pr.xij)
        if vx < 0.0:
            prm = self.fluid[None]
            mu_ij = self.h * vx * pr.inv
            coef = self.mass * prm.alpha * prm.c * mu_ij * pr.f / (0.5 * (pr.rho_i + pr.rho_j))
        return coef * pr.xij


@ti.data_oriented
class Gravity:
    """Body acceleration g [m/s^2] (``fluid.gravity``)."""

    def __init__(self, params):
        self.fluid = params.fluid

    @ti.func
    def element(self, i):
        return self.fluid[None].gravity
