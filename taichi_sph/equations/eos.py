"""Equations of state p(rho) [Pa] (docs/fluid.md (F-11), (F-12)), written into ``state.p`` per element."""

import taichi as ti


@ti.data_oriented
class TaitEOS:
    """Tait (Batchelor 1967; Monaghan 1994): ``p = rho0 c^2 / gamma ((rho/rho0)^gamma - 1)``,
    rho0 the reference density [kg/m^3], c the sound speed [m/s], gamma the exponent [-]."""

    def __init__(self, consts, params, state):
        self.rho0 = consts.rho0
        self.gamma = consts.tait_exponent
        self.fluid = params.fluid
        self.state = state

    @ti.func
    def pressure(self, rho):
        c2 = self.fluid[None].c ** 2
        return self.rho0 * c2 / self.gamma * ((rho / self.rho0) ** self.gamma - 1.0)

    @ti.func
    def density(self, p):
        """The inverse: rho [kg/m^3] of pressure p [Pa]."""
        c2 = self.fluid[None].c ** 2
        return self.rho0 * (1.0 + p * self.gamma / (self.rho0 * c2)) ** (1.0 / self.gamma)

    @ti.func
    def element(self, i):
        self.state.p[i] = self.pressure(self.state.rho[i])


@ti.data_oriented
class LinearEOS(TaitEOS):
    """Linear (Morris et al. 1997): ``p = c^2 (rho - rho0)``."""

    @ti.func
    def pressure(self, rho):
        c2 = self.fluid[None].c ** 2
        return c2 * (rho - self.rho0)

    @ti.func
    def density(self, p):
        return self.rho0 + p / (self.fluid[None].c ** 2)


EQUATIONS_OF_STATE = {"tait": TaitEOS, "linear": LinearEOS}
