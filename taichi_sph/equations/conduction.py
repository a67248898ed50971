"""Temperature rate terms dT_i/dt [K/s]."""

import taichi as ti


@ti.data_oriented
class Conduction:
    """Cleary & Monaghan (1999), one fluid: ``m c_p dT_i/dt = sum_j 4 m^2/(rho_i rho_j) (k/2)
    (T_i - T_j) (x_ij . grad_i W_ij)/(r^2 + eta^2)``, divided by m c_p here; k [W/(m K)] and
    c_p [J/(kg K)] from [fluid]; scaled by the lattice moment as the viscosity is."""

    def __init__(self, consts, params, state):
        self.mass = consts.mass
        self.scale = consts.diffusion_scale
        self.fluid = params.fluid
        self.state = state

    @ti.func
    def pair(self, i, j, pr):
        prm = self.fluid[None]
        st = self.state
        # k_i k_j / (k_i + k_j) = k/2 for one fluid
        return (2.0 * self.scale * self.mass * prm.k_heat / (prm.cp * pr.rho_i * pr.rho_j)
                * (st.T[i] - st.T[j]) * pr.f * pr.r2 * pr.inv)
