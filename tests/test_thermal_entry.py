"""The thermal entry between heated plates (cases/thermal_entry_2d.toml, 20 elements across):
the developed Nusselt number against 7.541 (Shah & London 1978) and the energy balance with
the open boundaries' enthalpy flows and patch conduction (taichi_sph.validation
compare_thermal_entry); the developed mode of graetz_mode against its closed forms, and
nusselt_of_decay against the mode's flux Nu."""

from pathlib import Path

import numpy as np
import pytest

from taichi_sph import Simulation
from taichi_sph.validation import (ENTRY_ENERGY_TOL, NUSSELT_T, NUSSELT_TOL, compare_thermal_entry, evaluate,
                                   graetz_mode, nusselt_of_decay)

ROOT = Path(__file__).resolve().parents[1]


def test_graetz_mode_without_flow_is_the_conduction_mode():
    # Pe = 0: f'' + lambda^2 f = 0, f(0) = f(H) = 0 gives f = sin(pi y / H), lambda H = pi, and
    # with f_b = sum u f / sum u = 24 / pi^3 the flux Nu = 2 pi / f_b = pi^4 / 12 = 8.117
    # (Shah & London's 8.118 for parallel plates at Pe -> 0); second-order grid: ~1e-5
    mode = graetz_mode(0.0)
    assert mode["lambda_h"] == pytest.approx(np.pi, rel=1e-4)
    assert mode["nusselt"] == pytest.approx(np.pi ** 4 / 12, rel=1e-3)
    assert mode["mean_over_bulk"] == pytest.approx((2 / np.pi) / (24 / np.pi ** 3), rel=1e-3)


@pytest.mark.parametrize("pe_h", [0.0, 5.0, 30.0, 1000.0])
def test_nusselt_of_the_decay_is_the_flux_nusselt_number(pe_h):
    # the slice balance (O-5) on the exact mode gives its wall-flux Nu at every Pe
    mode = graetz_mode(pe_h)
    assert nusselt_of_decay(mode["lambda_h"], pe_h, mode["mean_over_bulk"]) == pytest.approx(mode["nusselt"], rel=2e-3)


def test_graetz_mode_at_high_peclet_number_gives_7_541():
    # axial conduction vanishes as Pe grows: Nu -> 7.541 (the 400-point grid: ~1e-4)
    assert graetz_mode(1000.0)["nusselt"] == pytest.approx(NUSSELT_T, rel=1e-3)


@pytest.fixture(scope="module")
def thermal_entry(tmp_path_factory):
    out = tmp_path_factory.mktemp("thermal_entry")
    from taichi_sph.runner import run_case

    sim = Simulation.from_file(ROOT / "cases" / "thermal_entry_2d.toml", arch="cpu")
    summary = run_case(sim, out)
    return sim, summary, out


@pytest.mark.validation
def test_developed_nusselt_number(thermal_entry):
    sim, summary, out = thermal_entry
    assert summary["stopped"] == "end_time" and summary["particles_lost"] == 0
    r = compare_thermal_entry(out)
    assert r["frames"] >= 5
    assert abs(r["nusselt_ratio"] - 1.0) < NUSSELT_TOL, r["nusselt"]
    # the decay against the developed mode of the same flow, axial conduction included
    assert abs(r["lambda_ratio"] - 1.0) < NUSSELT_TOL, (r["lambda_h"], r["lambda_h_exact"])


@pytest.mark.validation
def test_energy_balance_closes_with_the_patch_conduction(thermal_entry):
    sim, summary, out = thermal_entry
    r = compare_thermal_entry(out)
    assert r["wall_heat"] > 0 and r["enthalpy_net"] < 0  # the walls heat what the outlet carries away
    assert r["patch_conduction"] < 0  # the fluid by the hot walls warms the cold inlet buffer
    assert abs(r["energy_error"]) < ENTRY_ENERGY_TOL, r
    assert abs(summary["mass_balance_error"]) < 0.005


@pytest.mark.validation
def test_validate_reports_the_thermal_entry(thermal_entry):
    sim, summary, out = thermal_entry
    rep = evaluate(out)
    assert [c.passed for c in rep.checks] == [True, None, True]
    assert rep.result["nusselt"] == pytest.approx(compare_thermal_entry(out)["nusselt"])


@pytest.mark.validation
def test_validation_plot_of_the_thermal_entry(thermal_entry, tmp_path):
    from taichi_sph.validation_plots import plot_run

    sim, summary, out = thermal_entry
    png = plot_run(out, tmp_path / "entry.png")
    assert png.stat().st_size > 10_000
