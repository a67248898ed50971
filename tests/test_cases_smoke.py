"""Smoke tier: every shipped case (cases/*.toml) builds as shipped and runs a few steps.

Per case, after STEPS steps on the CPU: the simulated time is the sum of the steps taken
(each > 0 and finite), no element was lost and the count is the one the case seeds (pinned
in ELEMENTS, most of them the counts its comments give), positions, velocities and
densities are finite, positions inside the domain, densities within DENSITY_TOL of the
case's fluid density (the hydrostatic columns start compressed by rho g H / c^2, about
0.2-0.9 %), and temperatures finite when the thermal model is on.

Building (compiling the kernels, voxelising mesh walls) is most of the cost; the steps are
few.  A new case file without an entry in ELEMENTS fails until its count is added.
"""

from pathlib import Path

import numpy as np
import pytest

from taichi_sph import Simulation
from taichi_sph.plan import case_info

pytestmark = pytest.mark.smoke

ROOT = Path(__file__).resolve().parents[1]
CASES = sorted((ROOT / "cases").glob("*.toml"))
STEPS = 3
DENSITY_TOL = 0.02  # relative to fluid.density (measured worst: 0.9 %, hydrostatic_tank_2d)

BAND_ESTIMATE_TOL = 1.25  # `taichi-sph info`'s band estimate / the voxelised band (tests/test_info.py)
ELEMENTS = {  # elements each shipped case seeds (measured; the counts its comments give)
    "couette_2d": 200,  # 20 across the gap x 10 along the periodic x
    "dam_break_2d": 5000,  # 50 x 100
    "poiseuille_open_2d": 2520,  # 120 x 20 fluid + two buffers of 20 x 3
    "thermal_entry_2d": 3320,  # 160 x 20 fluid + two buffers of 20 x 3
    "channel_cylinder_2d": 9178,  # the 220 x 41 channel less the cylinder, and two buffers of 41 x 3
    "jet_cooling_3d": 444,  # a 12 x 12 x 2 film + the nozzle's buffer of 52 x 3 (the drain's starts empty)
    "box_drop_3d": 25600,  # 40 x 40 x 16 (the crate starts above the water)
    "dam_break_3d": 32000,  # 20 x 40 x 40
    "flap_2d": 6932,  # layer 200 x 20 + column 50 x 60, less the 68 where the flap stands
    "floating_box_2d": 6000,  # 120 x 50 (the box starts above the water)
    "funnel_3d": 1728,  # 12^3
    "heated_channel_2d": 100,  # 10 across x 10 along x
    "heated_plate_2d": 200,  # 20 across the gap x 10 along x
    "hydrostatic_tank_2d": 2500,  # 50 x 50
    "hydrostatic_tank_3d": 2160,  # 12 x 12 x 15
    "poiseuille_2d": 200,  # 20 across the gap x 10 along x
    "rotating_paddle_2d": 4880,  # 100 x 50 minus the paddle
    "sloshing_2d": 3000,  # 100 x 30
    "spheric2_3d": 43120,  # 49 x 40 x 22
    "turbulent_channel_2d": 100,  # 10 across x 10 along x
}


def test_every_case_is_covered():
    assert len(CASES) >= 11
    assert sorted(ELEMENTS) == sorted(p.stem for p in CASES)


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_case_runs_a_few_steps(path, tmp_path):
    sim = Simulation.from_file(path, arch="cpu")
    cfg = sim.config
    _info_agrees_with_the_build(sim, case_info(cfg, arch="cpu", wall_cache=tmp_path)[0])
    n0 = sim.n_particles
    assert n0 == sim.n_initial == ELEMENTS.get(path.stem), (path.stem, n0)
    assert sim.time == 0.0

    dts = [sim.step() for _ in range(STEPS)]

    assert all(np.isfinite(dt) and dt > 0.0 for dt in dts), dts
    assert sim.steps == STEPS
    assert sim.time == pytest.approx(sum(dts), rel=1e-12)
    assert sim.n_particles == n0 and sim.n_lost == 0
    x, v, rho = sim.positions(), sim.velocities(), sim.densities()
    assert x.shape == (n0, sim.dim) and v.shape == (n0, sim.dim) and rho.shape == (n0,)
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(v))
    assert np.all((x >= np.asarray(cfg.domain.min)) & (x <= np.asarray(cfg.domain.max)))
    assert not np.any(np.isnan(rho))
    dev = np.abs(rho / cfg.fluid.density - 1.0)
    assert dev.max() < DENSITY_TOL, (path.stem, float(dev.max()))
    if sim.thermal:
        assert np.all(np.isfinite(sim.temperatures()))


def _info_agrees_with_the_build(sim, planned):
    """`taichi-sph info` (host only, fields estimated) against the built simulation's numbers."""
    built = sim.info()
    for key in ("particles", "cells", "wall_laws", "thermal"):
        assert planned[key] == built[key], key
    for key in ("time_step_s", "kernel_radius_m", "wall_stiffness"):
        assert planned[key] == pytest.approx(built[key], rel=1e-12), key
    assert planned["time_step_limits_s"] == pytest.approx(built["time_step_limits_s"], rel=1e-12)
    for key in ("particles", "per_particle", "cells"):
        assert planned["memory_bytes"][key] == built["memory_bytes"][key], key
    for name, f in built["wall_fields"].items():
        est = planned["wall_fields"][name]
        assert est["grid_nodes"] == f["grid_nodes"] and f["stored_nodes"] <= f["grid_nodes"], name
        assert f["stored_nodes"] <= est["stored_nodes"] <= BAND_ESTIMATE_TOL * f["stored_nodes"], (name, est, f)
