"""Heat conducted across the open boundaries' patches, from the buffers into the fluid.

A buffer element takes part in the fluid's conduction sum (F-21) but its own temperature is
set by its boundary, so the pair's heat reaches the fluid side only: the fluid's energy
changes by that much more than the enthalpy flows and the wall heat say. This sums it per
patch, as the last rate evaluation saw it, so that the balance closes:

    d/dt sum m c_p (T - T_ref) = enthalpy in - enthalpy out + wall heat + patch conduction

The pair term is antisymmetric, so the heat into the fluid from a buffer is minus the sum of
the buffer's own (discarded) temperature rates: that sum is taken per buffer element, after
its neighbour loop, and the pair loop is left as it is. (Pairs of two buffer elements of one
patch cancel in it; two patches' buffers within a kernel radius of each other would count
their exchange as conduction into the fluid.)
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
    def add_buffer(self, i, q):
        """Buffer element i's temperature rate q [K/s] from its neighbours (before it is discarded)."""
        self.rate[self.state.zone[i] % self.n_zones] -= self.mass * self.fluid[None].cp * q

    def watts(self) -> np.ndarray:
        return self.rate.to_numpy().astype(float)
