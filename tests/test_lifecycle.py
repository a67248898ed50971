"""A built simulation serves several runs: reset() returns to the seeded state without
recompiling, evaluate() computes the rates of the current state and moves nothing.

On the CPU the binning is serial, so a run repeats bit for bit; the checks below are exact.
"""

import copy

import numpy as np
import pytest

from taichi_sph import Simulation

from conftest import TINY_CASE

STEPS = 15


@pytest.fixture(scope="module")
def sim():
    raw = copy.deepcopy(TINY_CASE)
    raw["walls"][0]["boundary_type"] = "no_slip_laminar"  # the shear diagnostics take part too
    return Simulation.from_dict(raw, arch="cpu")


def _record(sim):
    return {"x": sim.positions().copy(), "v": sim.velocities().copy(), "rho": sim.densities().copy(),
            "a": sim.accelerations().copy(), "force": sim.wall_forces()["tank"].copy(),
            "shear": sim.wall_shear()["tank"]["contacts"], "time": sim.time, "dt": sim.time_step}


def test_reset_repeats_a_run_exactly(sim):
    sim.reset()
    start = _record(sim)
    for _ in range(STEPS):
        sim.step()
    first = _record(sim)
    assert first["time"] > 0 and not np.array_equal(first["x"], start["x"])  # the run moved
    sim.reset()
    assert sim.time == 0.0 and sim.steps == 0 and sim.n_particles == sim.n_initial
    again = _record(sim)
    for key in ("x", "v", "rho", "a", "force"):
        np.testing.assert_array_equal(again[key], start[key], err_msg=key)
    assert again["dt"] == start["dt"]
    for _ in range(STEPS):
        sim.step()
    second = _record(sim)
    for key in ("x", "v", "rho", "a", "force"):
        np.testing.assert_array_equal(second[key], first[key], err_msg=key)
    assert second["time"] == first["time"] and second["shear"] == first["shear"]


def test_evaluate_moves_nothing(sim):
    sim.reset()
    for _ in range(5):
        sim.step()
    before = _record(sim)
    dt = sim.evaluate()
    after = _record(sim)
    for key in ("x", "v", "rho"):
        np.testing.assert_array_equal(after[key], before[key], err_msg=key)
    assert after["time"] == before["time"] and dt == sim.time_step > 0
    # the rates are those of the current state: the step saw v(n+1/2), evaluate sees v(n+1),
    # so they differ only by the viscous and wall-damping response to that half kick
    assert np.allclose(after["a"], before["a"], rtol=0.05, atol=0.05 * 9.81)


def test_reset_keeps_parameters_set_at_runtime(sim):
    sim.reset()
    sim.set("fluid.viscosity", 2e-3)
    try:
        sim.reset()
        assert sim.params.value("mu") == pytest.approx(2e-3)
        assert sim.config.fluid.viscosity == 2e-3
    finally:
        sim.set("fluid.viscosity", 1e-3)
