"""Heat conducted across the open boundaries' patches, from the buffers into the fluid.

A buffer element takes part in the fluid's conduction sum (F-21) but its own temperature is
set by its boundary, so the pair's heat reaches the fluid side only: the fluid's energy
changes by that much more than the enthalpy flows and the wall heat say. This sums it per
patch, as the last rate evaluation saw it, so that the balance closes:

    d/dt sum m c_p (T - T_ref) = enthalpy in - enthalpy out + wall heat + patch conduction
"""

import numpy as np
import taichi as ti


@ti.data_oriented
class PatchConduction:
    def __init__(self, n_zones: int, consts, params, state, real):
        self.n_zones = n_zones
        self.mass = consts.mass
        self.fluid = params.fluid
        self.state = state
        self.rate = ti.field(real, n_zones)  # [W] (2D: W per m depth) into the fluid, per patch

    @ti.func
    def clear(self):
        for z in range(self.n_zones):
            self.rate[z] = 0.0

    @ti.func
    def add(self, i, j, q):
        """Fluid element i's temperature rate q [K/s] from buffer element j, if j is one."""
        st = self.state
        if st.zone[i] < 0 and st.zone[j] >= 0:
            self.rate[st.zone[j] % self.n_zones] += self.mass * self.fluid[None].cp * q

    def watts(self) -> np.ndarray:
        return self.rate.to_numpy().astype(float)
