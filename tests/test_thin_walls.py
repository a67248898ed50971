"""Thin walls (docs/walls.md "Thin walls"): by default elements interact through a
wall; with `cut_interactions = true` pairs across it are dropped.

Set-up: no gravity, a viscous fluid (1 Pa s) in two blocks either side of an open vertical
wall (a polyline, fluid on both sides).  The left block slides up along the wall at 0.5 m/s,
the right one starts at rest.  After 0.04 s:
- default: viscosity across the wall drags the right block upwards: its mean upward velocity
  is asserted > 2e-3 m/s (measured 9.8e-3 m/s, the fastest right element 0.098 m/s);
- cut: nothing reaches the right block: its mean upward velocity stays below 1e-5 m/s
  (measured 3.9e-13 m/s; the fastest right element 2.7e-5 m/s: what is left is float32 noise: the wall spring holds the near-wall
  layer at d = h_n only to round-off, a push of ~1e-8 m that sets off tiny pressure waves).
Both runs keep every element on its own side of the wall.
"""

import copy

import numpy as np
import pytest

from conftest import TINY_CASE
from taichi_sph import Simulation

pytestmark = pytest.mark.validation  # thin-wall runs and builds, 23-41 s each (baseline)

WALL_X = 0.2  # [m]


def _case(cut: bool) -> dict:
    raw = copy.deepcopy(TINY_CASE)
    raw["case"].update(end_time=0.04, output_interval=0.02)
    raw["fluid"].update(viscosity=1.0, gravity=[0.0, 0.0])
    raw["probes"] = []
    raw["fluid_blocks"] = [
        {"min": [0.1, 0.1], "max": [WALL_X, 0.3], "initial_velocity": [0.0, 0.5], "hydrostatic": False},
        {"min": [WALL_X, 0.1], "max": [0.3, 0.3], "hydrostatic": False},
    ]
    raw["walls"] = [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [0.4, 0.4]},
                    {"name": "plate", "shape": "polyline", "points": [[WALL_X, 0.0], [WALL_X, 0.4]],
                     "cut_interactions": cut}]
    return raw


@pytest.fixture(scope="module", params=[False, True], ids=["through", "cut"])
def run(request):
    sim = Simulation.from_dict(_case(request.param), arch="cpu")
    n_right = int(np.sum(sim.positions()[:, 0] > WALL_X))
    sim.run(0.04)
    return request.param, sim, n_right


def test_right_block_feels_the_left_one_only_through_an_uncut_wall(run):
    cut, sim, _ = run
    x, v = sim.positions(), sim.velocities()
    right = x[:, 0] > WALL_X
    mean_up = float(np.mean(v[right, 1]))
    if cut:
        assert abs(mean_up) < 1e-5, mean_up
    else:
        assert mean_up > 2e-3, mean_up


def test_no_element_crosses_the_thin_wall(run):
    _, sim, n_right = run
    assert int(np.sum(sim.positions()[:, 0] > WALL_X)) == n_right
    assert sim.n_lost == 0


def test_elements_across_a_channel_between_cutting_walls_still_interact():
    """Two cutting walls 3 s0 apart with fluid between them: elements near opposite walls face
    each other (each is in front of the other's wall), so no pair is cut and the first
    accelerations equal those with cut_interactions off (1e-6 relative, float32)."""
    acc = {}
    for cut in (False, True):
        raw = copy.deepcopy(TINY_CASE)
        raw["probes"] = []
        raw["fluid"]["gravity"] = [0.0, -9.81]
        raw["fluid_blocks"] = [{"min": [0.0, 0.1], "max": [0.4, 0.16]}]  # 3 layers between the walls
        raw["walls"] = [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [0.4, 0.4]}] + [
            {"name": f"w{k}", "shape": "polyline", "points": [[-0.1, y], [0.5, y]], "cut_interactions": cut}
            for k, y in enumerate((0.1, 0.16))]
        sim = Simulation.from_dict(raw, arch="cpu")
        sim.step()
        order = np.lexsort(sim.positions().T)
        acc[cut] = sim.accelerations()[order]
    np.testing.assert_allclose(acc[True], acc[False], rtol=1e-6, atol=1e-6 * np.abs(acc[False]).max())
