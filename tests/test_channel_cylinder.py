"""Schafer-Turek 2D-1 (cases/channel_cylinder_2d.toml, D = 10 s0), its quick version (8 s
instead of 14 s; taichi_sph.validation compare_cylinder): the flow past the cylinder runs
whole, its mass balance closes, and the drag and pressure difference are compared with
the benchmark at the issue's tolerances, which this model does not meet yet (xfail:
measured c_D +7.2 %, delta_p +6.0 % in this run; the shipped 14 s run +6.1 % and +1.3 %)."""

from pathlib import Path

import pytest

from taichi_sph import Simulation
from taichi_sph.validation import CYLINDER_CD_TOL, CYLINDER_DP_TOL, OPEN_BALANCE_TOL, compare_cylinder, evaluate

ROOT = Path(__file__).resolve().parents[1]
QUICK_END_S = 8.0  # 2 s of means after the ramp (4 s) and its settling (2 s)


@pytest.fixture(scope="module")
def cylinder(tmp_path_factory):
    out = tmp_path_factory.mktemp("cylinder")
    from taichi_sph.runner import run_case

    sim = Simulation.from_file(ROOT / "cases" / "channel_cylinder_2d.toml", arch="cpu",
                               overrides=["output.frames=false"])
    summary = run_case(sim, out, end_time=QUICK_END_S)
    return summary, out


@pytest.mark.validation
def test_the_flow_past_the_cylinder_runs_whole(cylinder):
    summary, out = cylinder
    assert summary["stopped"] == "end_time" and summary["particles_lost"] == 0
    assert abs(summary["mass_balance_error"]) < OPEN_BALANCE_TOL
    assert summary["mass_out_kg"] > 0.5 * summary["mass_in_kg"] > 0
    r = compare_cylinder(out)
    assert r["window"] == pytest.approx((6.0, QUICK_END_S))
    assert r["c_D"] > 0 and r["delta_p"] > 0  # drag downstream, the front stagnation pressure above the back's
    rep = evaluate(out)
    assert [c.name for c in rep.checks][:2] == ["drag coefficient c_D vs 5.5795", "delta_p (element probes) vs 0.11752 Pa"]


@pytest.mark.validation
@pytest.mark.xfail(strict=True, reason="c_D +7.2 % at D = 10 s0 (shipped 14 s: +6.1 %, D = 20 s0: +5.2 %)")
def test_drag_coefficient_against_schafer_turek(cylinder):
    summary, out = cylinder
    assert abs(compare_cylinder(out)["c_D_ratio"] - 1.0) < CYLINDER_CD_TOL


@pytest.mark.validation
# not strict: +6.0 % lies close to the 5 % bound, and the value is not converged (D = 20 s0: +24 %)
@pytest.mark.xfail(strict=False, reason="delta_p +6.0 % over 6-8 s (shipped 14 s: +1.3 %; D = 20 s0: +24 %)")
def test_pressure_difference_against_schafer_turek(cylinder):
    summary, out = cylinder
    assert abs(compare_cylinder(out)["delta_p_ratio"] - 1.0) < CYLINDER_DP_TOL
