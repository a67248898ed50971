"""Checkpoint and restart are exact on the CPU: a run stopped at a checkpoint and resumed
equals the run that never stopped, array for array and bit for bit (2D with the thermal
model, a no-slip tank and an oscillating heated plate; 3D with an oscillating sphere), and
the run directory's files continue as if nothing had happened (taichi_sph.checkpoint,
Simulation.from_checkpoint / restore_checkpoint, run_case(resume=True))."""

import copy
import json
import os
import signal

import numpy as np
import pytest

from conftest import CASE_3D, TINY_CASE
from taichi_sph import Simulation, checkpoint
from taichi_sph.errors import CaseError, CheckpointError
from taichi_sph.runner import run_case

STEPS = 40  # per half of a restart test

RESTART_2D = copy.deepcopy(TINY_CASE)
RESTART_2D["thermal"] = {"enabled": True}
RESTART_2D["fluid"].update(specific_heat=4000.0, thermal_conductivity=0.6, initial_temperature=300.0)
RESTART_2D["walls"][0]["boundary_type"] = "no_slip_laminar"  # y+ and the wall shear take part
RESTART_2D["walls"].append({"name": "plate", "shape": "box", "min": [0.12, 0.02], "max": [0.16, 0.1],
                            "fluid_side": "outside", "thermal_boundary_type": "fixed_temperature",
                            "temperature": 350.0,
                            "motion": {"type": "oscillation", "amplitude": 0.01, "frequency": 10.0,
                                       "direction": [1.0, 0.0]}})
RESTART_2D["output"] = {"checkpoint_interval": 0.004, "checkpoint_keep": 3, "wall_loads": True}

RESTART_3D = copy.deepcopy(CASE_3D)
RESTART_3D["walls"] = [
    {"name": "tank", "shape": "box", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0]},
    {"name": "ball", "shape": "sphere", "center": [0.3, 0.1, 0.1], "radius": 0.06,
     "motion": {"type": "oscillation", "amplitude": 0.05, "frequency": 5.0, "direction": [-1.0, 0.0, 0.0]}},
]


@pytest.fixture(scope="module")
def sim2d():
    return Simulation.from_dict(copy.deepcopy(RESTART_2D), arch="cpu")


def _steps(sim, n):
    for _ in range(n):
        sim.step()


def _assert_same_state(a: dict, b: dict):
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k], equal_nan=True), k


def test_ids_follow_the_elements(sim2d):
    """Each element keeps its id through the reordering: after a step the elements, put back
    in id order, are where they were seeded give or take one step's travel."""
    sim2d.reset()  # sorts the elements into cell order: the ids say where each was seeded
    assert not np.array_equal(sim2d.ids(), np.arange(sim2d.n_initial))  # the sort did move elements
    x0 = sim2d.positions()[np.argsort(sim2d.ids())]
    np.testing.assert_array_equal(x0, sim2d._initial.x.astype(x0.dtype))  # the seeding's own order
    _steps(sim2d, 3)
    ids = sim2d.ids()
    assert sorted(ids) == list(range(sim2d.n_initial))
    moved = np.linalg.norm(sim2d.positions()[np.argsort(ids)] - x0, axis=1)
    assert moved.max() < 0.1 * sim2d.element_size


def test_a_restart_from_a_file_is_bit_identical_2d(sim2d, tmp_path):
    sim2d.reset()
    _steps(sim2d, STEPS)
    sim2d.save_checkpoint(tmp_path / "half.npz")
    _steps(sim2d, STEPS)
    straight = sim2d.checkpoint_arrays()
    assert straight["walls/trans"][1, 0] != 0  # the plate moved
    resumed = Simulation.from_checkpoint(tmp_path / "half.npz", arch="cpu")  # a fresh build
    assert resumed.steps == STEPS and resumed.checkpoint_path == tmp_path / "half.npz"
    _steps(resumed, STEPS)
    _assert_same_state(resumed.checkpoint_arrays(), straight)
    assert resumed.max_mach() == sim2d.max_mach() and resumed.temperatures().max() > 300.0


def test_the_restored_rates_matter(sim2d, tmp_path):
    """The check above can fail: a restart that re-evaluates the rates instead of restoring
    those of the last step (the density rate at the drift's midpoint) is not the same run."""
    sim2d.reset()
    _steps(sim2d, STEPS)
    saved = sim2d.checkpoint_arrays()
    _steps(sim2d, STEPS)
    straight = sim2d.checkpoint_arrays()
    sim2d.restore_arrays(saved)
    sim2d.evaluate()
    _steps(sim2d, STEPS)
    assert not np.array_equal(sim2d.positions(), straight["particles/x"])


def test_a_restore_in_place_is_bit_identical_3d(tmp_path):
    sim = Simulation.from_dict(copy.deepcopy(RESTART_3D), arch="cpu")
    _steps(sim, STEPS // 2)
    saved = sim.checkpoint_arrays()
    _steps(sim, STEPS // 2)
    straight = sim.checkpoint_arrays()
    assert not np.array_equal(straight["walls/trans"], saved["walls/trans"])  # the ball moved
    sim.restore_arrays(saved)  # from a later state: anything left unrestored would show
    assert sim.steps == STEPS // 2
    _steps(sim, STEPS // 2)
    _assert_same_state(sim.checkpoint_arrays(), straight)
    sim.register_state("extra", checkpoint.FieldState())  # e.g. an inlet, added after the checkpoint
    with pytest.raises(CheckpointError, match="the checkpoint has no state of 'extra'"):
        sim.restore_arrays(saved)


FREE_BODY_2D = copy.deepcopy(TINY_CASE)
FREE_BODY_2D["walls"].append({"name": "crate", "shape": "box", "min": [0.02, 0.2], "max": [0.08, 0.24],
                              "fluid_side": "outside",
                              "motion": {"type": "free", "density": 600.0, "velocity": [0.2, -0.5],
                                         "angular_velocity": 3.0,
                                         "spring": {"anchor": [0.05, 0.38], "stiffness": 50.0, "damping": 1.0}}})


def test_a_restart_with_a_free_body_is_bit_identical(tmp_path):
    """A free body (falling onto the water on a spring, turning) restarts exactly: its state,
    the loads of its next half kick and the walls' contact loads are in the checkpoint."""
    sim = Simulation.from_dict(copy.deepcopy(FREE_BODY_2D), arch="cpu")
    _steps(sim, STEPS)
    sim.save_checkpoint(tmp_path / "half.npz")
    _steps(sim, STEPS)
    straight = sim.checkpoint_arrays()
    assert straight["bodies/crate.angle"] != 0.0 and straight["bodies/crate.v"][0] != 0.0
    resumed = Simulation.from_checkpoint(tmp_path / "half.npz", arch="cpu")
    _steps(resumed, STEPS)
    _assert_same_state(resumed.checkpoint_arrays(), straight)
    assert resumed.wall_forces()["crate"].tolist() == sim.wall_forces()["crate"].tolist()


def _sigterm_at(step):
    def progress(p):
        if p.steps == step:
            os.kill(os.getpid(), signal.SIGTERM)
    return progress


def _run_files(run_dir):
    """{relative path: bytes} of every file but summary.json and the checkpoints."""
    return {p.relative_to(run_dir).as_posix(): p.read_bytes() for p in sorted(run_dir.rglob("*"))
            if p.is_file() and p.name != "summary.json" and "checkpoints" not in p.parts}


def _final_state(run_dir):
    store = checkpoint.CheckpointStore(run_dir)
    return checkpoint.read(store.paths()[-1])[0]


def test_sigterm_checkpoint_corrupt_fallback_resume_and_extension(sim2d, tmp_path):
    """SIGTERM writes a checkpoint and stops; that newest checkpoint is then damaged, so the
    resume warns and goes on from the one before, dropping the rows and frames written after
    it; resumed to the end and then extended by --end-time, the run directory equals, file
    for file and bit for bit, that of a run straight to the later end time."""
    end, later = RESTART_2D["case"]["end_time"], 0.03
    sim2d.reset()
    ref = tmp_path / "ref"
    assert run_case(sim2d, ref, end_time=later)["stopped"] == "end_time"

    sim2d.reset()
    part = tmp_path / "part"
    summary = run_case(sim2d, part, progress=_sigterm_at(35))
    assert summary["stopped"] == "terminated" and summary["steps"] == 35
    assert "SIGTERM" in summary["message"] and f"--resume {part}" in summary["message"]
    newest = checkpoint.CheckpointStore(part).paths()[-1]
    assert newest.name == "checkpoint_0000000035.npz"
    assert json.loads((part / "summary.json").read_text())["last_checkpoint"]["steps"] == 35
    data = newest.read_bytes()
    newest.write_bytes(data[: len(data) // 2])  # truncated, as by a failing disk

    sim2d.restore_checkpoint(part)  # the newest usable one
    assert sim2d.warnings[-1].startswith(f"{newest}: unreadable") and "resuming from" in sim2d.warnings[-1]
    assert 0 < sim2d.steps < 35
    summary = run_case(sim2d, part, resume=True)
    assert summary["stopped"] == "end_time" and summary["simulated_time_s"] == end
    assert not newest.exists()  # the damaged file went with the future it held

    sim2d.restore_checkpoint(part)  # the checkpoint at the end time
    summary = run_case(sim2d, part, end_time=later, resume=True)
    straight = json.loads((ref / "summary.json").read_text())
    for key in ("steps", "simulated_time_s", "frames", "particles_final", "max_mach", "stopped"):
        assert summary[key] == straight[key], key
    files, ref_files = _run_files(part), _run_files(ref)
    assert files.keys() == ref_files.keys()
    for name in ref_files:
        assert files[name] == ref_files[name], name
    _assert_same_state(_final_state(part), _final_state(ref))


def test_sigint_writes_a_checkpoint_and_stops(sim2d, tmp_path):
    """Ctrl-C is recorded, not raised: the step ends, a checkpoint of it is written, the run
    stops as "interrupted"; the handlers are put back afterwards."""
    sim2d.reset()
    before = signal.getsignal(signal.SIGINT)

    def ctrl_c(p):
        if p.steps == 5:
            os.kill(os.getpid(), signal.SIGINT)

    summary = run_case(sim2d, tmp_path, progress=ctrl_c)
    assert summary["stopped"] == "interrupted" and summary["steps"] == 5 and "SIGINT" in summary["message"]
    assert checkpoint.read(checkpoint.CheckpointStore(tmp_path).paths()[-1])[1]["steps"] == 5
    assert signal.getsignal(signal.SIGINT) is before


def test_resume_refuses_what_it_cannot_change(sim2d, tmp_path):
    sim2d.reset()
    _steps(sim2d, 2)
    path = sim2d.save_checkpoint(tmp_path / "c.npz")
    with pytest.raises(CaseError, match=r"--set method\.element_size: cannot change when resuming"):
        Simulation.from_checkpoint(path, ["fluid.viscosity=2e-3", "method.element_size=0.01"], arch="cpu")
    with pytest.raises(CheckpointError, match=r"--precision f64: .*c\.npz was written in f32"):
        Simulation.from_checkpoint(path, precision="f64", arch="cpu")
    other = copy.deepcopy(RESTART_2D)
    other["fluid"]["density"] = 998.0
    checkpoint.write(tmp_path / "other.npz", sim2d.checkpoint_arrays(),
                     {**sim2d.checkpoint_meta_data(), "case_toml": _toml(other)})
    with pytest.raises(CheckpointError, match=r"other\.npz: a checkpoint of another case \(fluid\.density differs\)"):
        sim2d.restore_checkpoint(tmp_path / "other.npz")
    sim2d.restore_checkpoint(path)
    with pytest.raises(CheckpointError, match=r"c\.npz: not a checkpoint of a run directory"):
        run_case(sim2d, tmp_path / "run", resume=True)


def _toml(raw):
    from taichi_sph.config import to_toml

    return to_toml(raw)
