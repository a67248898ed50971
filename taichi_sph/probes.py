"""Point probes: Shepard-normalised SPH interpolation of pressure, density, velocity,
temperature.

    f(x) = sum_j V_j f_j W(x - x_j) / sum_j V_j W(x - x_j)

A probe whose kernel sum is below ``EMPTY_SHEPARD`` (no fluid around it, e.g. above
the free surface) reports NaN.
"""


import numpy as np
import taichi as ti

from .backend import numpy_real

EMPTY_SHEPARD = 0.1  # sum_j V_j W_j below this: the probe is out of the fluid


@ti.data_oriented
class ProbeSet:
    def __init__(self, dim, probe_configs, state, grid, kernel, mass, real, t_ref=0.0):
        """t_ref: the reference the state's temperatures are stored against [K]."""
        self.dim = dim
        self.configs = tuple(probe_configs)
        self.n = len(self.configs)
        self.state = state
        self.grid = grid
        self.kernel = kernel
        self.mass = float(mass)
        self.t_ref = float(t_ref)
        n = max(1, self.n)
        self.position = ti.Vector.field(dim, real, n)
        # [shepard sum, pressure, density, temperature, velocity...]
        self.values = ti.Vector.field(4 + dim, real, n)
        if self.n:
            self.position.from_numpy(np.array([p.position for p in self.configs], numpy_real()))

    @ti.func
    def _pair(self, i, j, xij, r2, acc: ti.template()):
        st = self.state
        wv = self.kernel.w(ti.sqrt(r2)) * self.mass / st.rho[j]
        acc[0] += wv
        acc[1] += wv * st.p[j]
        acc[2] += wv * st.rho[j]
        if ti.static(st.thermal):
            acc[3] += wv * st.T[j]
        for a in ti.static(range(self.dim)):
            acc[4 + a] += wv * st.v[j][a]

    @ti.kernel
    def _sample(self):
        for k in range(self.n):
            acc = ti.Vector.zero(float, 4 + self.dim)
            self.grid.for_each_neighbor(-1, self.position[k], self.state.x, self._pair, acc)
            self.values[k] = acc

    def sample(self) -> dict:
        """{column name: value} for probes.csv."""
        out = {}
        if not self.n:
            return out
        self._sample()
        vals = self.values.to_numpy()
        for k, cfg in enumerate(self.configs):
            s = vals[k, 0]
            empty = not s > EMPTY_SHEPARD
            norm = np.nan if empty else 1.0 / s
            if cfg.quantity == "pressure":
                out[cfg.name] = vals[k, 1] * norm
            elif cfg.quantity == "density":
                out[cfg.name] = vals[k, 2] * norm
            elif cfg.quantity == "temperature":  # the field holds T - T_ref
                out[cfg.name] = vals[k, 3] * norm + self.t_ref
            else:
                for a, axis in enumerate("xyz"[: self.dim]):
                    out[f"{cfg.name}.{axis}"] = vals[k, 4 + a] * norm
        return out

    def columns(self) -> list[str]:
        cols = []
        for cfg in self.configs:
            if cfg.quantity == "velocity":
                cols += [f"{cfg.name}.{a}" for a in "xyz"[: self.dim]]
            else:
                cols.append(cfg.name)
        return cols
