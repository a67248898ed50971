"""The tiny 2D case of the output and CLI tests (builds and runs in a few seconds on the CPU),
the test tiers, and the simulations that tests of several modules share."""

import copy
from pathlib import Path

import pytest

from taichi_sph.config import to_toml

ROOT = Path(__file__).resolve().parents[1]

TINY_CASE = {
    "case": {"name": "tiny", "dimension": 2, "end_time": 0.02, "output_interval": 0.01,
             "history_interval": 0.005},
    "domain": {"min": [-0.05, -0.05], "max": [0.45, 0.45]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 20.0, "gravity": [0.0, -9.81]},
    "method": {"element_size": 0.02},
    "fluid_blocks": [{"min": [0.0, 0.0], "max": [0.1, 0.2]}],
    "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [0.4, 0.4]}],
    "probes": [
        {"name": "p_low", "position": [0.05, 0.05], "quantity": "pressure"},
        {"name": "u_air", "position": [0.3, 0.3], "quantity": "velocity"},  # above the fluid: NaN
    ],
}
TINY_PARTICLES = 5 * 10  # 0.1 x 0.2 m block at s0 = 0.02 m

CASE_3D = {  # a 3D case for validation tests (no walls; tests add what they need)
    "case": {"name": "c3", "dimension": 3, "end_time": 0.1, "output_interval": 0.05},
    "domain": {"min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 20.0, "gravity": [0.0, 0.0, -9.81]},
    "method": {"element_size": 0.05},
    "fluid_blocks": [{"min": [0.0, 0.0, 0.0], "max": [0.2, 0.2, 0.2]}],
}


def write_case(path, raw) -> str:
    """Write a raw case dict as TOML; return the path as a string."""
    path.write_text(to_toml(raw))
    return str(path)


# --- test tiers (markers registered in pyproject.toml) -----------------------------------
TIERS = ("unit", "smoke", "validation")


@pytest.hookimpl(tryfirst=True)  # before `-m` deselects, so that `-m unit` sees the marks
def pytest_collection_modifyitems(config, items):
    """Every test has exactly one tier: `smoke` and `validation` are marked where they are
    written, everything else is `unit`."""
    for item in items:
        tiers = [t for t in TIERS if item.get_closest_marker(t) is not None]
        if not tiers:
            item.add_marker(pytest.mark.unit)
        elif len(tiers) > 1:
            raise pytest.UsageError(f"{item.nodeid}: expected exactly one tier marker, got {', '.join(tiers)}")


# --- simulations shared between test modules ---------------------------------------------
PADDLE_2D = ROOT / "cases" / "rotating_paddle_2d.toml"


def paddle_2d(omega: float = 2.0):
    """cases/rotating_paddle_2d.toml coarsened to s0 = 0.02 m, turning at `omega` [rad/s]
    (the shipped +2 by default)."""
    from taichi_sph import Simulation

    return Simulation.from_file(PADDLE_2D, overrides=["method.element_size=0.02",
                                                      f"walls.paddle.motion.angular_velocity={omega}"], arch="cpu")


def tiny_2d():
    """TINY_CASE as it is."""
    from taichi_sph import Simulation

    return Simulation.from_dict(copy.deepcopy(TINY_CASE), arch="cpu")


@pytest.fixture(scope="session")
def shared_simulation():
    """get(key, build) -> {"sim", "x0"}: one build of a simulation for the tests of several
    modules (compiling one costs ~5-20 s), handed out at t = 0: a stepped one is reset (its
    parameters must be the case's: tests that call set() on it put them back).  A new one is
    built when Taichi was re-initialised since (test_backend, test_kernels and the f64 tests
    do).  "x0": its positions at t = 0, for the tests that only look at the seeding."""
    from taichi_sph import backend

    store = {}

    def get(key, build):
        entry = store.get(key)
        if entry is None or entry["generation"] != backend.generation():
            sim = build()
            entry = {"sim": sim, "generation": backend.generation(), "x0": sim.positions().copy()}
            store[key] = entry
        elif entry["sim"].steps != 0:
            entry["sim"].reset()
        return entry

    return get
