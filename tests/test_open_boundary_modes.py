"""Open-boundary modes the flow tests do not reach, each against a closed form after one step:
an inlet's hydrostatic density, an outlet's pressure, the extrapolated velocity of an outlet's
starting buffer, and the patch
test of every 3D shape, on the device (the pass's ti.func) against the host
(taichi_sph.openings.patches.within)."""

import copy

import numpy as np
import pytest
import taichi as ti

from taichi_sph import Simulation
from taichi_sph.openings.patches import outline, within

RHO0, C0, G = 1000.0, 10.0, 9.81

TANK_2D = {  # fluid at rest between an inlet (left) and an outlet (right), under gravity
    "case": {"name": "modes", "dimension": 2, "end_time": 0.1, "output_interval": 0.05},
    "domain": {"min": [-0.05, -0.01], "max": [0.25, 0.12]},
    "fluid": {"density": RHO0, "viscosity": 1e-3, "sound_speed": C0, "gravity": [0.0, -G]},
    "method": {"element_size": 0.005},
    "fluid_blocks": [  # a slow lower and a fast upper half: the outlet's buffer starts at their mean
        {"min": [0.0, 0.0], "max": [0.2, 0.05], "initial_velocity": [0.02, 0.0], "hydrostatic": False},
        {"min": [0.0, 0.05], "max": [0.2, 0.1], "initial_velocity": [0.08, 0.0], "hydrostatic": False}],
    "inlets": [{"name": "left", "shape": "segment", "points": [[0.0, 0.0], [0.0, 0.1]], "normal": [1.0, 0.0],
                "velocity": 0.05, "density": "hydrostatic", "free_surface": 0.1}],
    "outlets": [{"name": "right", "shape": "segment", "points": [[0.2, 0.0], [0.2, 0.1]], "normal": [-1.0, 0.0],
                 "pressure": 50.0, "velocity": "extrapolated"}],
}


@pytest.fixture(scope="module")
def tank():
    sim = Simulation.from_dict(copy.deepcopy(TANK_2D), arch="cpu")
    sim.step()
    return sim


def test_hydrostatic_inlet_density(tank):
    zone, x, p = tank.zones(), tank.positions(), tank.pressures()
    mine = zone == 0
    assert mine.sum() == 20 * 3  # 20 lattice points, 3 layers
    # p = rho0 |g| (h - y), set through the equation of state (f32 densities: ~0.1 Pa)
    expected = RHO0 * G * (0.1 - x[mine, 1])
    assert np.abs(p[mine] - expected).max() < 1e-3 * RHO0 * G * 0.1


def test_outlet_pressure_and_the_starting_buffers_extrapolated_velocity(tank):
    zone, v, p = tank.zones(), tank.velocities(), tank.pressures()
    mine = zone == 1
    assert mine.sum() > 0
    assert np.abs(p[mine] - 50.0).max() < 0.5  # f32 densities: ~0.1 Pa
    # the buffer started at the fluid's mean, 0.05 m/s; its elements were never fluid, so they
    # follow the fluid (docs/open_boundaries.md) whatever `velocity` says: each takes the
    # Shepard mean at its mirror point, of the half it faces where the kernel sees only that half
    y = tank.positions()[mine, 1]
    low, high = y < 0.05 - 2.5 * 0.005, y > 0.05 + 2.5 * 0.005
    assert low.sum() > 5 and high.sum() > 5
    assert np.abs(v[mine][low, 0] - 0.02).max() < 1e-3
    assert np.abs(v[mine][high, 0] - 0.08).max() < 1e-3


SHAPES_3D = {
    "case": {"name": "shapes", "dimension": 3, "end_time": 0.1, "output_interval": 0.05},
    "domain": {"min": [-0.1, -0.1, -0.1], "max": [0.3, 0.3, 0.3]},
    "fluid": {"density": RHO0, "viscosity": 1e-3, "sound_speed": C0, "gravity": [0.0, 0.0, 0.0]},
    "method": {"element_size": 0.01},
    "fluid_blocks": [{"min": [0.1, 0.1, 0.1], "max": [0.12, 0.12, 0.12]}],
    "inlets": [
        {"name": "round", "shape": "disc", "center": [0.0, 0.05, 0.05], "radius": 0.03, "normal": [1.0, 0.0, 0.0],
         "velocity": 0.1},
        {"name": "slot", "shape": "rectangle", "center": [0.1, 0.0, 0.15], "size": [0.08, 0.03],
         "up": [1.0, 0.0, 1.0], "normal": [0.0, 1.0, 0.0], "velocity": 0.1},
    ],
    "outlets": [  # an L-shaped (concave) polygon in the plane z = 0.25
        {"name": "ell", "shape": "polygon", "normal": [0.0, 0.0, -1.0],
         "points": [[0.0, 0.0, 0.25], [0.12, 0.0, 0.25], [0.12, 0.04, 0.25], [0.04, 0.04, 0.25],
                    [0.04, 0.12, 0.25], [0.0, 0.12, 0.25]]},
    ],
}


def test_device_and_host_patch_tests_agree_for_every_3d_shape():
    sim = Simulation.from_dict(copy.deepcopy(SHAPES_3D), arch="cpu")
    openings = sim.openings
    out = ti.ndarray(ti.i32, 4000)

    @ti.kernel
    def device_within(z: ti.i32, pts: ti.types.ndarray(), res: ti.types.ndarray()):
        for i in range(pts.shape[0]):
            x = ti.Vector([pts[i, 0], pts[i, 1], pts[i, 2]], dt=float)
            res[i] = 1 if openings.within(z, x) else 0

    rng = np.random.default_rng(7)
    for z, p in enumerate(sim.patches):
        span = 1.5 * float(np.max(np.abs(outline(p)[0] - p.center)))
        pts = p.center + rng.uniform(-span, span, (4000, 3))
        host = within(p, pts)
        device_within(z, pts.astype(np.float32), out)
        dev = out.to_numpy().astype(bool)
        assert 0.1 < host.mean() < 0.9, p.name  # both sides of the edge are sampled
        # f32 on the device: points within 1e-5 m of an edge may fall either way
        differ = np.flatnonzero(host != dev)
        near = within(p, pts[differ] + 1e-5) != within(p, pts[differ] - 1e-5) if len(differ) else []
        assert len(differ) <= 4 and all(near), (p.name, len(differ))
