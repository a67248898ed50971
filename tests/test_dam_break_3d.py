"""The shipped 3D dam break (cases/dam_break_3d.toml at s0 = a/10) against Martin &
Moyce (1952): its column is a = 0.3 m wide and 0.6 m high (n^2 = 2), extruded across
the tank, so the surge front follows the same Z(T) as the 2D case.

Measured: best shift dT = 0.095, then within 3.5 % for 1 < T < 3 (9.2 % unshifted);
front speed 1.295 vs 1.355 (4.5 %).
"""

from pathlib import Path

import numpy as np
import pytest

from taichi_sph import Simulation
from taichi_sph.validation import FRONT_SPEED_TOL, FRONT_TOL, front_fit, load_martin_moyce

pytestmark = pytest.mark.validation  # the 3D dam break to T = 3.2: 84 s (baseline)

ROOT = Path(__file__).resolve().parents[1]
A, G = 0.3, 9.81  # column width [m], gravity [m/s2]
T_SAMPLES = np.round(np.arange(0.1, 3.21, 0.1), 3)


@pytest.fixture(scope="module")
def run():
    sim = Simulation.from_file(ROOT / "cases" / "dam_break_3d.toml", overrides=["method.element_size=0.03"],
                               arch="cpu")
    z, inside = [], True
    for T in T_SAMPLES:
        sim.run(until=T / np.sqrt(2 * G / A))
        x = sim.positions()
        z.append(x[:, 0].max() / A)
        inside &= bool(np.all((x >= 0.0) & (x <= [1.6, 0.6, 0.9])))
    return sim, np.array(z), inside


def test_front_tracks_martin_moyce(run):
    _, z, _ = run
    fit = front_fit(T_SAMPLES, z, load_martin_moyce(ROOT / "cases" / "data" / "martin_moyce_1952_surge_front_n2_2.csv"))
    assert fit["max_rel_error"] < FRONT_TOL, fit  # 5 %
    assert fit["speed_rel_error"] < FRONT_SPEED_TOL, fit  # 10 %


def test_no_element_passes_a_wall(run):
    sim, _, inside = run
    assert inside and sim.n_lost == 0
