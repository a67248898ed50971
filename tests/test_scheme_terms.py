"""A new term is one class and one line: a scheme subclass adds a uniform body force, and
a periodic box at rest accelerates as a rigid body, v = b t (the pressure and viscous
terms of a uniform state cancel)."""

import numpy as np
import pytest
import taichi as ti

from taichi_sph import Simulation
from taichi_sph.equations.scheme import WeaklyCompressibleScheme

B = (0.3, -0.2)  # [m/s^2]
T_END = 0.05  # [s]


@ti.data_oriented
class UniformForce:
    """Body acceleration b [m/s^2] (the README's example term)."""

    def __init__(self, b):
        self.b = b

    @ti.func
    def element(self, i):
        return ti.Vector(self.b)


class PushedScheme(WeaklyCompressibleScheme):
    def terms_for(self, consts, params, state, real):
        super().terms_for(consts, params, state, real)
        self.body_terms = self.body_terms + [UniformForce(B)]  # the one line


def test_added_body_term_accelerates_a_periodic_box_uniformly():
    raw = {
        "case": {"name": "push", "dimension": 2, "end_time": T_END, "output_interval": T_END},
        "domain": {"min": [0.0, 0.0], "max": [0.2, 0.2], "periodic": [True, True]},
        "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 10.0, "gravity": [0.0, 0.0]},
        "method": {"element_size": 0.02},
        "fluid_blocks": [{"min": [0.0, 0.0], "max": [0.2, 0.2], "hydrostatic": False}],
    }
    sim = Simulation.from_dict(raw, arch="cpu", scheme=PushedScheme)
    sim.run(until=T_END)
    v = sim.velocities().astype(float)
    expected = np.array(B) * T_END
    # within 0.1 % of |b| t per element: f32 round-off of the pair sums that cancel on a lattice
    np.testing.assert_allclose(v, np.broadcast_to(expected, v.shape), rtol=0, atol=1e-3 * np.abs(expected).max())
    assert np.mean(v, axis=0) == pytest.approx(expected, rel=1e-4)
