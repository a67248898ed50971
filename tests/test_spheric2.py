"""SPHERIC Test 2 (cases/spheric2_3d.toml, Kleefsman et al. 2005) at s0 = 0.05 m (5 500
elements, the shipped case is 0.025 m): the gauge P1 on the box's front face against the
experiment through `taichi-sph validate`'s comparison (taichi_sph/validation.py).

Measured (2-core CPU, f32), wall probe P1 (impact: the first sample above 0.25 rho g H;
plateau: the mean of the samples); the case runs with the wall pressure correction and
particle shifting A = 24, "plain" is both off:

| s0 | model | impact t* (experiment 1.67) | plateau, rho g H (experiment 0.62) | element probe plateau |
|---|---|---|---|---|
| 0.05 m (this test) | as shipped | 1.939 | 0.556 (-10.3 %) | 0.922 |
| 0.05 m | plain | 1.917 | 0.772 (+24.6 %) | 0.403 |
| 0.025 m (shipped, docs/validation.md) | as shipped | 1.824 | 0.615 (-0.8 %) | 0.704 |
| 0.025 m | plain | 1.803 | 0.826 (+33 %) | 0.475 |

Both resolutions meet the plateau; neither the impact time (the shipped one by 0.004; here
xfail: the front is slow on 11 elements of column height).
"""

import contextlib
import io
from pathlib import Path

import pytest

from taichi_sph import validation as V
from taichi_sph.cli import main

pytestmark = pytest.mark.validation  # one 1.1 s run of 5 500 elements in 3D, kernel field included: ~110 s

CASE = Path(__file__).resolve().parents[1] / "cases" / "spheric2_3d.toml"
S0 = 0.05  # m: 11 elements up the column, 20 across the tank, 25 along (1.25 m against 1.228)
COARSE = [f"method.element_size={S0}", "fluid_blocks.0.max=[1.25, 1.0, 0.55]",
          f"probes.0.position=[{2.3955 - S0 / 2}, 0.5, 0.021]", f"probes.1.position=[{2.3955 - S0 / 2}, 0.5, 0.101]"]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("spheric2") / "run"
    args = ["run", str(CASE), "--quiet", "--arch", "cpu", "--out", str(out)]
    for s in COARSE:
        args += ["--set", s]
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main(args) == 0
    return V.evaluate(out)


def test_both_probes_see_the_impact(report):
    wall, element = report.result["wall_p1"], report.result["p1"]
    assert 1.67 < wall["impact"] < 2.0  # the front arrives (late, see the xfail below)
    assert abs(wall["impact"] - element["impact"]) < 0.05  # both probes see the same front
    assert wall["peak_mean"] > 1.5 and element["peak_mean"] > 1.5  # an impact, 2.1 and 4.2 rho g H measured


@pytest.mark.xfail(strict=True, reason="at s0 = 0.05 m the front is slow: impact at t* = 1.939 against the "
                                       "experiment's 1.67 (1.824 at the shipped 0.025 m, 0.004 beyond the criterion)")
def test_impact_time(report):
    assert abs(report.result["wall_p1"]["impact_error"]) <= V.IMPACT_TOL


def test_plateau(report):
    assert abs(report.result["wall_p1"]["plateau_error"]) <= V.PLATEAU_TOL
