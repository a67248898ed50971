"""The run's files (taichi_sph.output) and the run loop (taichi_sph.runner), on one tiny 2D simulation."""

import copy
import json
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import pyvista as pv

from conftest import TINY_CASE, TINY_PARTICLES
from taichi_sph.config import load, validate
from taichi_sph.output import write_pvd, write_vtp
from taichi_sph.runner import run_case
from taichi_sph.simulation import Simulation, SimulationError


@pytest.fixture(scope="module")
def sim():
    return Simulation.from_dict(copy.deepcopy(TINY_CASE), arch="cpu")


@pytest.fixture(scope="module")
def run(sim, tmp_path_factory):
    """Run the shared simulation to its end time once: (out_dir, summary, progress reports, wall state).

    Tests that step `sim` further take this fixture too, so that the run comes first.
    """
    out = tmp_path_factory.mktemp("run")
    reports = []
    summary = run_case(sim, out, progress=reports.append)
    return out, summary, reports, (sim.wall_forces(), sim.wall_contacts(), sim.steps)


def _csv(path):
    lines = path.read_text().splitlines()
    return lines[0].split(","), [line.split(",") for line in lines[1:]]


# --- the VTK writer on its own ---------------------------------------------------------------------
@pytest.mark.parametrize("dim, dtype", [(2, np.float32), (3, np.float64)])
def test_vtp_round_trip(tmp_path, dim, dtype):
    rng = np.random.default_rng(1)
    n = 17
    x = rng.random((n, dim)).astype(dtype)
    v = rng.random((n, dim)).astype(dtype)
    p = rng.random(n).astype(dtype)
    temperature = rng.random(n)  # an extra array, float64 whatever the precision
    write_vtp(tmp_path / "a.vtp", x, {"velocity": v, "pressure": p, "temperature": temperature})
    mesh = pv.read(tmp_path / "a.vtp")
    assert mesh.n_points == n and mesh.n_cells == n and mesh.n_verts == n
    assert mesh.points.dtype == dtype
    np.testing.assert_array_equal(mesh.points[:, :dim], x)
    np.testing.assert_array_equal(mesh.point_data["velocity"][:, :dim], v)
    if dim == 2:
        assert not mesh.points[:, 2].any() and not mesh.point_data["velocity"][:, 2].any()
    np.testing.assert_array_equal(mesh.point_data["pressure"], p)
    assert mesh.point_data["pressure"].dtype == dtype
    np.testing.assert_array_equal(mesh.point_data["temperature"], temperature)
    assert not list(tmp_path.glob("*.tmp"))


def test_vtp_with_no_points(tmp_path):
    write_vtp(tmp_path / "empty.vtp", np.zeros((0, 2), np.float32), {"pressure": np.zeros(0, np.float32)})
    assert pv.read(tmp_path / "empty.vtp").n_points == 0


def test_pvd_is_a_collection_pyvista_reads(tmp_path):
    write_vtp(tmp_path / "f.vtp", np.zeros((3, 2)), {})
    write_pvd(tmp_path / "c.pvd", [(0.0, "f.vtp"), (0.5, "f.vtp")])
    assert pv.get_reader(tmp_path / "c.pvd").time_values == [0.0, 0.5]


# --- a run -----------------------------------------------------------------------------------------
@pytest.mark.validation  # reads the module's run (or steps its simulation on): 29 s to run it (baseline)
def test_frames_read_back(run):
    out, summary, *_ = run
    files = sorted((out / "frames").glob("*.vtp"))
    assert [f.name for f in files] == ["frame_000000.vtp", "frame_000001.vtp", "frame_000002.vtp"]
    for f in files:
        mesh = pv.read(f)
        assert mesh.n_points == mesh.n_verts == summary["particles_final"] == TINY_PARTICLES
        assert mesh.point_data["velocity"].shape == (TINY_PARTICLES, 3)
        assert mesh.point_data["pressure"].shape == mesh.point_data["density"].shape == (TINY_PARTICLES,)
        assert mesh.points.dtype == np.float32  # the default precision
        assert not mesh.points[:, 2].any()
        assert np.all(mesh.point_data["density"] > 900)


@pytest.mark.validation  # reads the module's run (or steps its simulation on): 29 s to run it (baseline)
def test_pvd_lists_every_frame_in_time_order(run):
    out, *_ = run
    sets = ET.parse(out / "particles.pvd").getroot().find("Collection").findall("DataSet")
    times = [float(d.get("timestep")) for d in sets]
    assert [d.get("file") for d in sets] == [f"frames/frame_{k:06d}.vtp" for k in range(3)]
    np.testing.assert_allclose(times, [0.0, 0.01, 0.02], rtol=0, atol=1e-12)
    assert all(b > a for a, b in zip(times, times[1:]))
    assert pv.get_reader(out / "particles.pvd").number_time_points == 3


@pytest.mark.validation  # reads the module's run (or steps its simulation on): 29 s to run it (baseline)
def test_probe_history(run):
    out, *_ = run
    header, rows = _csv(out / "probes.csv")
    assert header == ["time", "p_low", "u_air.x", "u_air.y"]
    np.testing.assert_allclose([float(r[0]) for r in rows], [0, 0.005, 0.01, 0.015, 0.02], atol=1e-12)
    assert all(len(r) == 4 for r in rows)
    assert all(r[2] == r[3] == "nan" for r in rows)  # no fluid around the probe in the air
    assert float(rows[0][1]) > 0  # hydrostatic pressure near the bottom at the start


@pytest.mark.validation  # reads the module's run (or steps its simulation on): 29 s to run it (baseline)
def test_wall_history(run):
    out, _, _, (forces, contacts, _) = run
    header, rows = _csv(out / "walls.csv")
    assert header == ["time", "tank.fx", "tank.fy", "tank.tx", "tank.ty", "tank.tz", "tank.contacts",
                      "tank.heat", "tank.shear", "tank.u_tau", "tank.y_plus"]
    assert len(rows) == 5
    last = rows[-1]
    np.testing.assert_allclose([float(last[1]), float(last[2])], forces["tank"], rtol=1e-6, atol=1e-6)
    assert float(last[3]) == float(last[4]) == 0.0  # in-plane forces: torque about z only
    assert int(last[6]) == contacts["tank"]
    # a free-slip wall without the thermal model: no heat, no shear, no friction velocity
    assert float(last[7]) == 0.0 and float(last[8]) == 0.0 and last[9] == last[10] == "nan"


@pytest.mark.validation  # reads the module's run (or steps its simulation on): 29 s to run it (baseline)
def test_summary(run):
    out, summary, _, (_, _, steps) = run
    assert json.loads((out / "summary.json").read_text()) == summary
    assert summary["stopped"] == "end_time"
    assert summary["case"] == "tiny" and summary["dimension"] == 2
    assert summary["particles"] == summary["particles_final"] == TINY_PARTICLES
    assert summary["particles_lost"] == 0 and summary["mass_change"] == 0
    assert summary["simulated_time_s"] == pytest.approx(0.02, abs=1e-12)
    assert summary["steps"] == steps > 10
    assert summary["particle_steps_per_second"] > 0
    assert summary["wall_clock_s"] > 0
    assert summary["frames"] == 3
    assert summary["backend"] == "x64" and summary["precision"] == "f32"
    # the largest speed of any step over c; at least that of the last frame
    pv = pytest.importorskip("pyvista")
    last = pv.read(sorted((out / "frames").glob("*.vtp"))[-1])
    c = TINY_CASE["fluid"]["sound_speed"]
    assert summary["max_mach"] >= np.linalg.norm(last["velocity"], axis=1).max() / c * (1 - 1e-6)


@pytest.mark.validation  # reads the module's run (or steps its simulation on): 29 s to run it (baseline)
def test_case_toml_is_the_effective_case(run):
    out, *_ = run
    assert load(out / "case.toml").raw == TINY_CASE


@pytest.mark.validation  # reads the module's run (or steps its simulation on): 29 s to run it (baseline)
def test_progress_reports(run):
    _, summary, reports, _ = run
    assert len(reports) == summary["steps"]
    assert [r.steps for r in reports] == list(range(1, summary["steps"] + 1))
    assert all(b.time > a.time for a, b in zip(reports, reports[1:]))
    assert reports[-1].time == pytest.approx(0.02, abs=1e-12) and reports[-1].end_time == 0.02
    assert reports[0].particle_steps_per_second is None  # the first step (compilation) is not timed
    assert reports[-1].particle_steps_per_second > 0 and reports[-1].eta_s == pytest.approx(0, abs=1e-6)


# --- how a run stops -------------------------------------------------------------------------------
def _failing_step(exc):
    def step(max_dt=None):
        raise exc
    return step


@pytest.mark.parametrize("exc, stopped", [
    (SimulationError("non-finite velocity, acceleration or density in 3 element(s)"), "nan"),
    (KeyboardInterrupt(), "interrupted"),
])
@pytest.mark.validation  # reads the module's run (or steps its simulation on): 29 s to run it (baseline)
def test_a_stopped_run_still_writes_its_summary(run, sim, monkeypatch, tmp_path, exc, stopped):
    monkeypatch.setattr(sim, "step", _failing_step(exc))
    summary = run_case(sim, tmp_path, end_time=sim.time + 0.01)
    assert summary["stopped"] == stopped
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    assert summary["frames"] == 1 and len(_csv(tmp_path / "probes.csv")[1]) == 1
    if stopped == "nan":
        assert "non-finite" in summary["message"]


@pytest.mark.validation  # reads the module's run (or steps its simulation on): 29 s to run it (baseline)
def test_every_particle_lost(run, sim, monkeypatch, tmp_path):
    monkeypatch.setattr(sim, "step", _failing_step(SimulationError("every element has left the domain")))
    monkeypatch.setattr(Simulation, "n_particles", property(lambda self: 0))
    summary = run_case(sim, tmp_path, end_time=sim.time + 0.01)
    assert summary["stopped"] == "all_particles_lost" and summary["particles_lost"] == TINY_PARTICLES


@pytest.mark.validation  # reads the module's run (or steps its simulation on): 29 s to run it (baseline)
def test_an_unexpected_error_is_raised_after_the_summary(run, sim, monkeypatch, tmp_path):
    monkeypatch.setattr(sim, "step", _failing_step(RuntimeError("boom")))
    with pytest.raises(RuntimeError, match="boom"):
        run_case(sim, tmp_path, end_time=sim.time + 0.01)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["stopped"] == "error" and "boom" in summary["message"]


@pytest.mark.validation  # reads the module's run (or steps its simulation on): 29 s to run it (baseline)
def test_frames_off_and_stale_frames_removed(run, sim, monkeypatch, tmp_path):
    (tmp_path / "frames").mkdir()
    (tmp_path / "frames" / "frame_000099.vtp").write_text("stale")
    (tmp_path / "frames" / "frame_000100.vtp.tmp").write_text("half")  # a write a kill interrupted
    (tmp_path / "particles.pvd").write_text("stale")
    raw = copy.deepcopy(TINY_CASE)
    raw["output"] = {"frames": False}
    monkeypatch.setattr(sim, "config", validate(raw))
    summary = run_case(sim, tmp_path, end_time=sim.time + 0.005)
    assert summary["stopped"] == "end_time" and summary["frames"] == 0
    assert not list((tmp_path / "frames").iterdir()) and not (tmp_path / "particles.pvd").exists()
    assert len(_csv(tmp_path / "probes.csv")[1]) == 2  # start and end


@pytest.mark.validation  # reads the module's run (or steps its simulation on): 29 s to run it (baseline)
def test_wall_geometry_and_poses_for_renderers(run):
    """geometry/walls.json lists each wall with its surface file; the tank's outline is its
    four sides (2D segments); wall_poses.csv has one row per frame, the identity for a wall
    that stands still."""
    out, *_ = run
    meta = json.loads((out / "geometry" / "walls.json").read_text())
    assert meta["dimension"] == 2
    assert meta["walls"] == [{"name": "tank", "file": "geometry/tank.vtp", "shape": "box", "fluid_side": "inside",
                              "closed_container": True, "moving": False}]
    surf = pv.read(out / "geometry" / "tank.vtp")
    assert surf.n_lines == 4
    np.testing.assert_allclose(surf.bounds[:4], [0.0, 0.4, 0.0, 0.4], atol=1e-12)
    header, rows = _csv(out / "wall_poses.csv")
    assert header[:2] == ["frame", "time"] and len(header) == 2 + 12
    frames = list(ET.parse(out / "particles.pvd").getroot().iter("DataSet"))
    assert [int(r[0]) for r in rows] == list(range(len(frames)))
    np.testing.assert_allclose([float(r[1]) for r in rows], [float(f.get("timestep")) for f in frames], atol=1e-9)
    np.testing.assert_array_equal(np.array(rows, float)[:, 2:], np.tile(np.r_[np.eye(3).ravel(), 0, 0, 0], (len(rows), 1)))
