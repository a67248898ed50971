"""Density rate terms drho_i/dt [kg/(m^3 s)], evaluated at the drift's midpoint (midpoint
integrator) or at the current state (Verlet integrator, taichi_sph.integrator)."""

import taichi as ti


@ti.data_oriented
class Continuity:
    """``drho_i/dt = rho_i sum_j V_j v_ij . grad_i W_ij``, V_j = m / rho_j (docs/fluid.md (F-7))."""

    one_step_back = False  # every integrator evaluates it at the current state

    def __init__(self, consts):
        self.mass = consts.mass

    @ti.func
    def pair(self, i, j, pr):
        vol_j = self.mass / pr.rho_j
        return pr.rho_i * vol_j * pr.f * pr.vij.dot(pr.xij)


@ti.data_oriented
class DensityDiffusion:
    """delta-SPH (Molteni & Colagrossi 2009) with the hydrostatic correction of Fourtakas et
    al. (2019): ``+ delta h c sum_j 2 (rho_j - rho_i - rho^H_ji) (x_ji . grad_i W_ij) /
    (r^2 + eta^2) V_j``; delta [-] is ``method.delta_sph``, h the smoothing length [m]."""

    one_step_back = False  # centred in the Verlet integrator too: its Robert-Asselin filter damps it

    def __init__(self, consts, params):
        self.mass = consts.mass
        self.h = consts.h
        self.rho0 = consts.rho0
        self.eta2 = consts.eta2
        self.fluid = params.fluid

    @ti.func
    def hydrostatic_density_difference(self, xij):
        """rho^H_j - rho^H_i for x_ij = x_i - x_j, linearised: (p^H_j - p^H_i) / c^2.  Over one
        kernel radius |p^H_j - p^H_i| / (rho0 c^2) is of order g R / c^2 (1e-4 here), so the
        Tait form differs by less than its square."""
        return -self.rho0 * self.fluid[None].gravity.dot(xij) / (self.fluid[None].c ** 2)

    @ti.func
    def pair(self, i, j, pr):
        prm = self.fluid[None]
        vol_j = self.mass / pr.rho_j
        psi = pr.rho_j - pr.rho_i - self.hydrostatic_density_difference(pr.xij)
        return -(prm.delta * self.h * prm.c * 2.0 * psi * pr.f * pr.r2 / (pr.r2 + self.eta2) * vol_j)
