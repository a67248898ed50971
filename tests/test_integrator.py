"""Order of the time integration: a periodic Taylor-Green vortex at fixed steps.

The pressure and velocity at probes after t = 0.03 s are compared with a run at a much
smaller step; halving the step must cut the error by ~4 (second order; a first-order
scheme gives 2).  f64, so that rounding does not mask the truncation error.  The Verlet
integrator (docs/fluid.md (F-22b)) is first order: measured 1.8 and 2.3.
"""

import copy

import numpy as np
import pytest

from taichi_sph import Simulation, backend

pytestmark = pytest.mark.validation  # Taylor-Green runs at several steps: 66 s (baseline)

L, S0, U, T_END = 0.4, 0.02, 1.0, 0.03  # box [m], spacing [m], velocity scale [m/s], end [s]
STEPS = (4e-4, 2e-4, 1e-4)  # s
REFERENCE_STEP = 2.5e-5  # s
RNG = np.random.default_rng(1)
PROBES = [{"name": f"p{i}", "position": [float(a), float(b)], "quantity": "pressure"}
          for i, (a, b) in enumerate(RNG.uniform(0.05, 0.35, (8, 2)))]
PROBES += [{"name": f"u{i}", "position": [float(a), float(b)], "quantity": "velocity"}
           for i, (a, b) in enumerate(RNG.uniform(0.05, 0.35, (8, 2)))]
CASE = {
    "case": {"name": "taylor_green", "dimension": 2, "end_time": T_END, "output_interval": T_END},
    "domain": {"min": [0.0, 0.0], "max": [L, L], "periodic": [True, True]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 10.0, "gravity": [0.0, 0.0]},
    "method": {"element_size": S0, "delta_sph": 0.1},
    "fluid_blocks": [{"min": [0.0, 0.0], "max": [L, L], "hydrostatic": False}],
    "probes": PROBES,
}


def probe_state(sim, dt: float) -> np.ndarray:
    """Probe values at T_END of the vortex stepped at the fixed step dt [s] (one build, reset)."""
    sim.reset()
    sim.set("method.fixed_time_step", dt)
    x = sim.positions()
    k = 2 * np.pi / L
    sim.state.v.from_numpy(np.stack([U * np.sin(k * x[:, 0]) * np.cos(k * x[:, 1]),
                                     -U * np.cos(k * x[:, 0]) * np.sin(k * x[:, 1])], axis=1))
    sim.evaluate()
    sim.run(until=T_END)
    values = sim.probe_values()
    return np.array([values[c] for c in sorted(values)])


def errors_of(integrator: str) -> list:
    try:
        raw = copy.deepcopy(CASE)
        raw["method"].update(fixed_time_step=REFERENCE_STEP, time_integrator=integrator)
        sim = Simulation.from_dict(raw, arch="cpu", precision="f64")
        ref = probe_state(sim, REFERENCE_STEP)
        return [np.abs(probe_state(sim, dt) - ref).max() for dt in STEPS]
    finally:
        backend.init("cpu", "f32")


@pytest.fixture(scope="module")
def errors():
    return errors_of("midpoint")


def test_second_order_in_time(errors):
    ratios = [a / b for a, b in zip(errors, errors[1:])]
    assert all(r > 3.0 for r in ratios), (errors, ratios)


def test_the_verlet_integrator_is_first_order():
    """Halving the step at least ~halves its error (a scheme that did not converge, or an
    unstable one, would not; measured largest probe errors 2.37, 1.32, 0.577 (pressures, Pa)
    against the default integrator's 0.90, 0.21,
    0.051 at the same steps)."""
    verlet = errors_of("verlet")
    ratios = [a / b for a, b in zip(verlet, verlet[1:])]
    assert all(r > 1.6 for r in ratios), (verlet, ratios)
