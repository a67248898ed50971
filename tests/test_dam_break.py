"""2D dam break (cases/dam_break_2d.toml at s0 = a/40) against Martin & Moyce (1952).

Surge front Z = x_front / a against T = t sqrt(2 g / a), n^2 = 2.  The experiment's
gate needs time to open, so the simulated curve is compared after one time shift
dT in [0, 0.3] (the one that fits best), as the literature does.
"""

from pathlib import Path

import numpy as np
import pytest

from taichi_sph import Simulation
from taichi_sph.validation import FRONT_SPEED_TOL, FRONT_TOL, front_fit, load_martin_moyce

pytestmark = pytest.mark.validation  # the 2D dam break to T = 3.2: 49 s (baseline)

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "dam_break_2d.toml"
A, G = 1.0, 9.81  # column width [m], gravity [m/s2]
T_SAMPLES = np.round(np.arange(0.1, 3.21, 0.05), 3)


@pytest.fixture(scope="module")
def front():
    sim = Simulation.from_file(CASE, overrides=["method.element_size=0.025"], arch="cpu")
    z = []
    inside = True
    for T in T_SAMPLES:
        sim.run(until=T / np.sqrt(2 * G / A))
        x = sim.positions()
        z.append(x[:, 0].max() / A)
        inside &= bool(np.all((x >= 0.0) & (x <= [6.0, 3.0])))
    return {"sim": sim, "Z": np.array(z), "inside": inside}


def test_front_tracks_martin_moyce(front):
    exp = load_martin_moyce(ROOT / "cases" / "data" / "martin_moyce_1952_surge_front_n2_2.csv")
    fit = front_fit(T_SAMPLES, front["Z"], exp)  # searches shifts 0..0.3 only
    assert fit["max_rel_error"] < FRONT_TOL, fit  # 5 %
    assert fit["speed_rel_error"] < FRONT_SPEED_TOL, fit  # 10 %


def test_no_element_passes_a_wall(front):
    assert front["inside"]
    assert front["sim"].n_lost == 0
