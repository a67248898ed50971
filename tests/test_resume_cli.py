"""`taichi-sph run --resume`, output that survives a crash, a full disk and an unwritable
directory, through the command line (in-process, and in subprocesses where a process must
die or run under a file-size limit)."""

import contextlib
import copy
import io
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import ROOT, TINY_CASE, write_case
from taichi_sph import checkpoint
from taichi_sph.cli import main

COARSE = "method.element_size=0.025"  # 32 elements
CHILD = ROOT / "tests" / "cli_child.py"  # the command, with faults for these tests


def _main(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT), "ENABLE_TAICHI_HEADER_PRINT": "0"}


def _rows(path):
    lines = path.read_text().split("\n")
    assert lines[-1] == "", f"{path}: a partial last line"
    return [line.split(",") for line in lines[1:-1]]


@pytest.fixture(scope="module")
def case_file(tmp_path_factory):
    return write_case(tmp_path_factory.mktemp("case") / "tiny.toml", TINY_CASE)


# --- bad input: exit 2 before anything is built ---------------------------------------------------
def test_no_checkpoint_at_all_exits_2(tmp_path):
    (tmp_path / "run").mkdir()
    code, _, err = _main(["run", "--resume", str(tmp_path / "run")])
    assert code == 2 and err.count("\n") == 1
    assert f"{tmp_path / 'run'}: no checkpoint to resume from" in err
    code, _, err = _main(["run", "--resume", str(tmp_path / "none")])
    assert code == 2 and "no such run directory" in err


@pytest.mark.parametrize("argv, text", [
    (["run"], "expected CASE.toml, or --resume RUN_DIR"),
    (["run", "CASE", "--resume", "DIR"], "CASE.toml cannot go with it"),
    (["run", "--resume", "DIR", "--out", "X"], "--out cannot go with it"),
])
def test_resume_command_line_errors(argv, text):
    code, _, err = _main(argv)
    assert code == 2 and text in err and err.count("\n") == 1


def test_resume_refuses_a_set_that_set_cannot_change(tmp_path):
    """The checkpoint's case, with --set only for the keys Simulation.set may change; the
    message names the key (checked before the build: the state here is a stand-in)."""
    store = checkpoint.CheckpointStore(tmp_path)
    from taichi_sph.config import to_toml

    meta = {"format": checkpoint.FORMAT, "format_version": 1, "package_version": "0.1.0", "time_s": 0.0,
            "steps": 0, "precision": "f32", "case_toml": to_toml(TINY_CASE)}
    store.write({"clock/steps": np.int64(0)}, meta, 0)
    code, _, err = _main(["run", "--resume", str(tmp_path), "--set", "fluid.viscosity=2e-3",
                          "--set", "walls.tank.max=[0.5, 0.5]"])
    assert code == 2 and err.count("\n") == 1
    assert "--set walls.tank.max: cannot change when resuming" in err and "fluid.viscosity" in err


def test_an_unwritable_output_directory_exits_1_before_building(tmp_path, case_file):
    (tmp_path / "file").write_text("not a folder")
    t0 = time.perf_counter()
    code, _, err = _main(["run", case_file, "--arch", "cpu", "--out", str(tmp_path / "file" / "run")])
    assert code == 1 and err.count("\n") == 1
    assert f"{tmp_path / 'file' / 'run'}: cannot write the output directory" in err
    assert time.perf_counter() - t0 < 5  # nothing compiled


def test_info_estimates_the_output(case_file):
    code, out, _ = _main(["info", case_file, "--set", "output.checkpoint_interval=0.01"])
    line = next(line for line in out.splitlines() if line.startswith("output"))
    assert code == 0 and "3 frames x" in line and "2 checkpoints kept x" in line and "CSV histories" in line
    _, out, _ = _main(["info", case_file])
    assert "no checkpoints (one of" in out


# --- resume in place ------------------------------------------------------------------------------
def test_resume_extends_a_finished_run(case_file, tmp_path):
    """A run with checkpoints ends with one; --resume with a later --end-time goes on from the
    newest that reads back (here the one before the end: the newest is damaged), the frames,
    CSV rows and summary continuing where it stood."""
    run = str(tmp_path / "run")
    code, _, err = _main(["run", case_file, "--arch", "cpu", "--quiet", "--out", run, "--set", COARSE,
                          "--set", "output.checkpoint_interval=0.004", "--end-time", "0.01"])
    assert code == 0, err
    first = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert first["last_checkpoint"]["time_s"] == 0.01 and first["frames"] == 2
    older, newest = checkpoint.CheckpointStore(run).paths()
    newest.write_bytes(newest.read_bytes()[:1000])  # damaged: the one before is used, with a warning
    case_toml = tmp_path / "run" / "case.toml"
    case_toml.write_text(case_toml.read_text().replace("viscosity = 0.001", "viscosity = 0.002"))  # not read
    code, _, err = _main(["run", "--resume", run, "--arch", "cpu", "--end-time", "0.02",
                          "--set", "output.checkpoint_keep=1"])
    assert code == 0, err
    assert f"warning: {newest}: unreadable" in err and f"resuming from {older.name}" in err
    assert f"resuming from {older}" in err
    assert f"warning: {case_toml}: fluid.viscosity differs from the case in the checkpoint" in err
    assert "viscosity = 0.001" in case_toml.read_text()  # rewritten: the case as run
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["stopped"] == "end_time" and summary["frames"] == 3 and summary["steps"] > first["steps"]
    assert summary["wall_clock_s"] > first["wall_clock_s"]
    times = [float(r[0]) for r in _rows(tmp_path / "run" / "probes.csv")]
    np.testing.assert_allclose(times, np.arange(5) * 0.005, atol=1e-9)  # once each, in order
    assert len(checkpoint.CheckpointStore(run).paths()) == 1


# --- disk full ------------------------------------------------------------------------------------
def test_a_full_disk_exits_1_with_the_files_so_far_intact(case_file, tmp_path):
    """Under a file-size limit walls.csv fills up half-way: exit 1, one line naming the file;
    every file written before is whole, and the CSV ends with its last complete row."""
    run = tmp_path / "run"
    proc = subprocess.run([sys.executable, str(CHILD), "run", case_file, "--arch", "cpu", "--quiet",
                           "--out", str(run), "--set", COARSE, "--set", "case.history_interval=0.0002"],
                          env={**_env(), "FILE_SIZE_LIMIT": "6000"}, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "error" in line]
    assert len(errors) == 1 and f"{run / 'walls.csv'}: cannot write a row: File too large" in errors[0]
    rows = _rows(run / "walls.csv")
    assert 10 < len(rows) and all(len(r) == len(rows[0]) for r in rows)
    assert (run / "walls.csv").stat().st_size <= 6000
    assert _rows(run / "probes.csv") and (run / "frames" / "frame_000000.vtp").is_file()
    summary = json.loads((run / "summary.json").read_text())
    assert summary["stopped"] == "error" and "File too large" in summary["message"]
    assert not list(run.rglob("*.tmp"))


# --- killed at random moments ---------------------------------------------------------------------
KILL_CASE = copy.deepcopy(TINY_CASE)
KILL_CASE["case"].update(end_time=0.3, output_interval=0.002, history_interval=0.001)
KILL_CASE["output"] = {"checkpoint_interval": 0.004}
RANDOM_KILLS = 16
FAULTS = ["frame:3", "row:7", "checkpoint:2", "frame:1"]  # a kill inside a write, at a fixed point
KILL_SEED = 14


def _child(argv, fault=None):
    env = _env()
    if fault:
        env["KILL_AT"] = fault
    return subprocess.Popen([sys.executable, str(CHILD), *argv], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _newest_step(run):
    paths = checkpoint.CheckpointStore(run).paths()
    return int(paths[-1].stem.split("_")[1]) if paths else -1


@pytest.mark.validation  # 21+ processes of 3-4 s each: about 90 s on two cores
def test_sigkill_at_random_moments_then_resume_gives_the_uninterrupted_run(tmp_path):
    """SIGKILL at seeded random delays after each new checkpoint, and inside frame, row and
    checkpoint writes (cli_child.py): after every kill summary.json parses and the CSV files
    hold whole rows but for at most a partial last line, and the run resumed to its end
    equals, file for file and bit for bit, one that was never killed; its CSV files hold
    every row once."""
    case = write_case(tmp_path / "kill.toml", KILL_CASE)
    ref, run = tmp_path / "ref", tmp_path / "run"
    args = ["--arch", "cpu", "--quiet"]
    subprocess.run([sys.executable, str(CHILD), "run", case, "--out", str(ref), *args],
                   env=_env(), check=True, timeout=300, capture_output=True)
    straight = json.loads((ref / "summary.json").read_text())
    # kill within 0..1.5 checkpoint intervals of a new checkpoint, at this machine's pace
    step_s = straight["particles"] / straight["particle_steps_per_second"]
    late = 1.5 * KILL_CASE["output"]["checkpoint_interval"] / (straight["simulated_time_s"] / straight["steps"])
    rng = np.random.default_rng(KILL_SEED)
    plan = [None] * RANDOM_KILLS
    for k, fault in enumerate(FAULTS):
        plan.insert(3 + 4 * k, fault)
    kills, in_writes = 0, 0
    argv = ["run", case, "--out", str(run), *args]
    for fault in plan:
        start = _newest_step(run)
        child = _child(argv, fault)
        deadline = time.monotonic() + 120
        while child.poll() is None and fault is None and _newest_step(run) <= start:
            assert time.monotonic() < deadline, "no progress"
            time.sleep(0.01)
        if fault is None:
            time.sleep(rng.uniform(0.0, late * step_s))
            if child.poll() is None:
                child.send_signal(signal.SIGKILL)
        code = child.wait(timeout=120)
        assert code in (-signal.SIGKILL, 0), child.stderr.read()
        if code == -signal.SIGKILL:
            kills += 1
            assert json.loads((run / "summary.json").read_text())["stopped"] in ("running", "end_time")
            partial = False
            for csv in ("probes.csv", "walls.csv", "wall_poses.csv"):
                lines = (run / csv).read_text().split("\n")  # whole rows, and at most one being written
                assert all(len(line.split(",")) == len(lines[0].split(",")) for line in lines[1:-1]), csv
                partial |= lines[-1] != ""
            in_writes += partial or bool(list(run.rglob("*.tmp")))
        argv = ["run", "--resume", str(run), *args]
        if code == 0:
            break
    assert kills >= 20 and in_writes >= len(FAULTS), (kills, in_writes)
    resumed_at = _newest_step(run)
    final = _child(argv)
    assert final.wait(timeout=300) == 0, final.stderr.read()
    summary = json.loads((run / "summary.json").read_text())
    for key in ("stopped", "steps", "simulated_time_s", "frames", "max_mach"):
        assert summary[key] == straight[key], key
    for path in sorted(ref.rglob("*")):
        rel = path.relative_to(ref)
        if path.is_file() and path.name != "summary.json" and "checkpoints" not in rel.parts:
            assert (run / rel).read_bytes() == path.read_bytes(), rel
    assert sorted(p.relative_to(run) for p in run.rglob("*") if "checkpoints" not in p.parts) == \
        sorted(p.relative_to(ref) for p in ref.rglob("*") if "checkpoints" not in p.parts)
    times = [float(r[0]) for r in _rows(run / "walls.csv")]
    assert len(times) == len(set(times)) == 301 and times == sorted(times)
    a = checkpoint.read(checkpoint.CheckpointStore(run).paths()[-1])[0]
    b = checkpoint.read(checkpoint.CheckpointStore(ref).paths()[-1])[0]
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)
    print(f"{kills} kills, {in_writes} inside a write; the last resume went on from step {resumed_at} "
          f"of {summary['steps']}")
