"""`taichi-sph info` works out a case on the host (taichi_sph.plan): no Taichi start, no
kernels, no voxelising.  Every shipped case: its element count is the one the case seeds
(test_cases_smoke.ELEMENTS, which a build checks), the wall fields never store more grid
nodes than their grids have, and the numbers agree with the built simulation's
(test_cases_smoke compares them per case)."""

import subprocess
import sys
from pathlib import Path

import pytest

from test_cases_smoke import CASES, ELEMENTS
from taichi_sph.config import load
from taichi_sph.plan import case_info
from taichi_sph.walls import geometry as geo
from taichi_sph.walls.sdf import band_estimate, voxelise

ROOT = Path(__file__).resolve().parents[1]
BAND_ESTIMATE_TOL = 1.25  # estimated band nodes / stored band nodes, at most


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_info_of_every_shipped_case(path, tmp_path):
    info, _ = case_info(load(path), arch="cpu", wall_cache=tmp_path)  # an empty cache: nothing built before
    assert info["particles"] == ELEMENTS[path.stem]
    for name, f in info["wall_fields"].items():
        assert 0 < f["stored_nodes"] <= f["grid_nodes"], (name, f)
        assert f["estimated"] and "estimated" in f["source"]
    assert info["memory_bytes"]["walls"] > 0 and info["time_step_s"] > 0


def test_info_starts_no_taichi():
    code = ("import sys; from taichi_sph.cli import main; from taichi_sph import backend; "
            "rc = main(['info', sys.argv[1], '--arch', 'cpu']); "
            "sys.exit(rc if rc else (3 if backend.is_initialised() else 0))")
    done = subprocess.run([sys.executable, "-c", code, str(ROOT / "cases" / "dam_break_3d.toml")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "particles             32000\n" in done.stdout
    assert "of 2117888 grid nodes in the stored band" in done.stdout  # never more than the grid holds


@pytest.mark.parametrize("shape", [geo.Box([0.1, 0.1, 0.1], [0.6, 0.5, 0.4]), geo.Sphere([0.3, 0.3, 0.3], 0.17),
                                   geo.Plane([0.0, 0.0, 0.21], [0.2, 0.1, 1.0])], ids=["box", "sphere", "plane"])
def test_band_estimate_bounds_the_voxelised_band(shape):
    """One distance per brick over-counts the stored band, never under (measured: box +18 %,
    sphere +7 %, plane +10 %)."""
    lo, hi, voxel, band = [0.0, 0.0, 0.0], [0.7, 0.6, 0.5], 0.01, 0.035
    grid = voxelise(shape, lo, hi, voxel, band)
    est = band_estimate(lambda p: shape.closest(p)[1], lo, hi, voxel, band)
    assert est["grid_nodes"] == grid.n_grid_nodes and est["bricks"] == len(grid.slot)
    assert grid.n_band_nodes <= est["band_nodes"] <= BAND_ESTIMATE_TOL * grid.n_band_nodes
    assert grid.n_band_nodes <= min(grid.n_grid_nodes, grid.n_nodes)  # padding past the grid not counted


def test_a_mesh_too_big_to_measure_gives_an_upper_bound(tmp_path, monkeypatch):
    """Past the pair limit the funnel mesh's elements are not subtracted: the count is the
    lattice's, said so in the particles line and in a warning; under it, the exact count."""
    import taichi_sph.plan as plan

    cfg = load(ROOT / "cases" / "funnel_3d.toml")
    info, notes = case_info(cfg, arch="cpu", wall_cache=tmp_path)
    assert info["particles"] == ELEMENTS["funnel_3d"] and "exact triangle distances" in info["particles_note"]
    monkeypatch.setattr(plan, "EXACT_PAIR_LIMIT", 0)
    bound, notes = case_info(cfg, arch="cpu", wall_cache=tmp_path)
    assert bound["particles"] >= info["particles"] and bound["particles_note"].startswith("an upper bound")
    assert any("the count is an upper bound" in n for n in notes)
