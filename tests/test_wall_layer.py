"""The element file at the left wall of the 2D dam break (cases/dam_break_2d.toml, s0 = 0.02 m,
docs/wall_layer.md) with the wall pressure correction and particle shifting A = 24: the
layer moves with the bulk, does not climb the wall, and the surge front still follows Martin
& Moyce.  Measured with benchmarks/wall_layer.py's analysis (2-core CPU, f32):

| model | layer / bulk speed, 0.3 < t < 0.6 s | most above the surface, t > 0.45 s | front after dT |
|---|---|---|---|
| plain (shipped case) | 0.41 | 26 s0 (0.52 m) | 3.7 % (dT 0.25) |
| pressure correction | 0.41 | 22.2 s0 | 3.89 % (dT 0.235) |
| + shifting A = 2 | 0.72 | 4.9 s0 | 3.47 % (dT 0.23) |
| + shifting A = 6 | 0.81 | 2.9 s0 | 3.66 % (dT 0.23) |
| + shifting A = 12 | 0.84 | 0.8 s0 | 3.55 % (dT 0.23) |
| + shifting A = 24 (tested) | 0.94 | 1.3 s0 | 3.49 % (dT 0.23) |

(A = 2, 6, 12: the code before its review, see docs/wall_layer.md.)
"""

import sys
from pathlib import Path

import pytest

from taichi_sph import Simulation, validation as V
from taichi_sph.runner import run_case

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import wall_layer  # noqa: E402  (benchmarks/wall_layer.py: the layer's measures)

pytestmark = pytest.mark.validation  # one 0.9 s run of 5 000 elements: ~75 s on two cores

SPEED_TOL = 0.10  # the criterion: the layer's mean speed within 10 % of the bulk's
CLIMB_S0 = 2.0  # no element higher than the surface beside it + 2 s0


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("layer") / "shifted"
    sim = Simulation.from_file(ROOT / "cases" / "dam_break_2d.toml", arch="cpu",
                               overrides=["method.wall_pressure_correction=true", "method.particle_shifting=24"])
    assert run_case(sim, out)["stopped"] == "end_time"
    return out, wall_layer.analyse(out)


def test_layer_moves_with_the_bulk(run):
    w = run[1]["window"]
    assert abs(w["layer_speed"] / w["bulk_speed"] - 1.0) <= SPEED_TOL, w


def test_layer_does_not_climb(run):
    c, s0 = run[1]["climb"], run[1]["s0"]
    assert c["max_above_surface"] <= CLIMB_S0 * s0, c


def test_front_still_follows_martin_moyce(run):
    report = V.evaluate(run[0])
    assert report.passed, report.text()
    assert report.result["max_rel_error"] <= 0.037  # not worse than the plain model's 3.7 %
