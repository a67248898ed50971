"""The taichi-sph command, run in-process (one build per test that needs one) on the tiny 2D case."""

import contextlib
import copy
import io
import json
import os
import subprocess
import sys

import pytest

from conftest import TINY_CASE, TINY_PARTICLES, write_case
from taichi_sph.cli import main
from taichi_sph.runner import Progress, ProgressBar
from taichi_sph.simulation import Simulation, SimulationError

COARSE = "method.element_size=0.025"  # 4 x 8 = 32 particles instead of 50
COARSE_PARTICLES = 32


def _main(argv):
    """main(argv) -> (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def case_file(tmp_path_factory):
    return write_case(tmp_path_factory.mktemp("case") / "tiny.toml", TINY_CASE)


@pytest.fixture(scope="module")
def cli_run(case_file, tmp_path_factory):
    """`taichi-sph run` once, from a fresh directory so that the default output is ./runs/tiny."""
    cwd = tmp_path_factory.mktemp("cwd")
    old = os.getcwd()
    os.chdir(cwd)
    try:
        code, out, err = _main(["run", case_file, "--arch", "cpu", "--set", COARSE])
    finally:
        os.chdir(old)
    return code, out, err, cwd / "runs" / "tiny"


@pytest.mark.validation  # reads the module's `taichi-sph run`: 13 s to run it (baseline)
def test_run_succeeds_into_the_default_directory(cli_run):
    code, out, err, run_dir = cli_run
    assert code == 0, err
    for name in ("summary.json", "case.toml", "probes.csv", "walls.csv", "particles.pvd",
                 "frames/frame_000002.vtp"):
        assert (run_dir / name).is_file(), name
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["stopped"] == "end_time" and summary["particle_steps_per_second"] > 0
    assert "stopped" in out and "end_time" in out and "runs/tiny (3 frames)" in out  # the summary block


@pytest.mark.validation  # reads the module's `taichi-sph run`: 13 s to run it (baseline)
def test_set_takes_effect_and_is_recorded(cli_run):
    *_, run_dir = cli_run
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["particles"] == COARSE_PARTICLES != TINY_PARTICLES
    assert "element_size = 0.025" in (run_dir / "case.toml").read_text()


@pytest.mark.validation  # reads the module's `taichi-sph run`: 13 s to run it (baseline)
def test_progress_goes_to_stderr(cli_run):
    _, out, err, _ = cli_run
    lines = [line for line in err.splitlines() if "particle-steps/s" in line]
    assert 5 <= len(lines) <= 11 and "100.0%" in lines[-1]  # not a terminal: a line every ~10 %
    assert "ETA" not in out


def test_info(case_file):
    code, out, err = _main(["info", case_file, "--arch", "cpu", "--set", COARSE])
    assert code == 0, err
    assert f"particles             {COARSE_PARTICLES}\n" in out
    for text in ("h = 0.0325 m", "radius = 0.065 m", "time step", "limit acoustic", "wall tank", "K = ", "memory"):
        assert text in out, text


@pytest.mark.validation  # a build: 11 s (baseline)
def test_a_failing_run_exits_1_and_keeps_its_files(case_file, tmp_path, monkeypatch):
    def step(self, max_dt=None):
        raise SimulationError("non-finite velocity, acceleration or density in 1 element(s)")

    monkeypatch.setattr(Simulation, "step", step)
    code, out, err = _main(["run", case_file, "--arch", "cpu", "--set", COARSE, "--out", str(tmp_path), "--quiet"])
    assert code == 1 and out == ""
    assert err.count("\n") == 1 and "run stopped (nan): non-finite" in err
    assert json.loads((tmp_path / "summary.json").read_text())["stopped"] == "nan"
    assert (tmp_path / "frames" / "frame_000000.vtp").is_file()


# --- bad input: exit 2, one line, no traceback -----------------------------------------------------
def _one_line_error(code, err):
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("taichi-sph: error: ") and "Traceback" not in err
    return err


def test_a_bad_value_names_the_key(tmp_path):
    raw = copy.deepcopy(TINY_CASE)
    raw["method"]["element_size"] = -1
    code, _, err = _main(["run", write_case(tmp_path / "bad.toml", raw), "--arch", "cpu"])
    assert "element_size" in _one_line_error(code, err)
    assert not (tmp_path / "runs").exists()


def test_a_missing_case_file(tmp_path):
    code, _, err = _main(["info", str(tmp_path / "nope.toml"), "--arch", "cpu"])
    assert "no such case file" in _one_line_error(code, err)


@pytest.mark.parametrize("argv, key", [
    (["--set", "fluid.nonsense=1"], "nonsense"),
    (["--set", "method.element_size"], "element_size"),
    (["--end-time", "-1"], "end_time"),
])
def test_a_bad_override(case_file, argv, key):
    code, _, err = _main(["run", case_file, "--arch", "cpu", *argv])
    assert key in _one_line_error(code, err)


@pytest.mark.parametrize("argv", [[], ["run"], ["frobnicate"], ["run", "x.toml", "--arch", "tpu"]])
def test_a_bad_command_line(argv):
    assert _main(argv)[0] == 2


def test_schema_as_a_module():
    res = subprocess.run([sys.executable, "-m", "taichi_sph", "schema"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("#### `[case]`") and "| `element_size` |" in res.stdout


# --- the progress bar ------------------------------------------------------------------------------
class _Terminal(io.StringIO):
    def isatty(self):
        return True


def _feed(bar, n=100):
    for k in range(1, n + 1):
        bar(Progress(time=k * 0.01, end_time=n * 0.01, steps=k, wall_clock_s=k * 0.1,
                     particle_steps_per_second=1e6, eta_s=(n - k) * 0.1))
    bar.close()


def test_progress_bar_in_a_log_prints_every_tenth():
    stream = io.StringIO()
    _feed(ProgressBar(stream))
    lines = stream.getvalue().splitlines()
    assert len(lines) == 10 and "\r" not in stream.getvalue()
    assert " 10.0%" in lines[0] and "100.0%" in lines[-1] and "1e+06 particle-steps/s" in lines[-1]


def test_progress_bar_on_a_terminal_redraws_in_place():
    stream = _Terminal()
    _feed(ProgressBar(stream, min_interval=3600))  # throttled: the first and the final state only
    text = stream.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n") and "100.0%" in text and "ETA 0:00:00" in text
    assert "[####################]" in text


def test_gui_without_a_display_exits_2(case_file, monkeypatch, capsys):
    """`run --gui` needs a display: without one it says so in one line, before compiling."""
    monkeypatch.delenv("DISPLAY", raising=False)
    assert main(["run", case_file, "--gui"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("taichi-sph: error: --gui needs a display (DISPLAY is not set); run without --gui, "
                   "or under xvfb-run")


def test_eta_follows_the_pace_of_the_last_half_minute(monkeypatch):
    """A run at 0.01 simulated s per wall-clock s that slows to half that pace (another job
    takes the cores): the ETA is the remaining time at the new pace once the window has
    passed, not the run's average (which would promise 2/3 of it)."""
    from taichi_sph import runner

    clock = {"t": 100.0}
    monkeypatch.setattr(runner._time, "perf_counter", lambda: clock["t"])
    sim = type("S", (), {"time": 0.0, "steps": 0, "n_particles": 1000})()
    meter = runner._Meter(end_time=10.0, progress=None)
    for pace, seconds in ((0.01, 120), (0.005, 60)):
        for _ in range(int(seconds / 0.1)):
            clock["t"] += 0.1
            sim.time += pace * 0.1
            sim.steps += 1
            meter.after_step(sim)
    eta = meter.report(sim).eta_s
    exact = (10.0 - sim.time) / 0.005
    assert eta == pytest.approx(exact, rel=0.02), (eta, exact)
    assert meter.report(sim).particle_steps_per_second == pytest.approx(1000 * 1799 / 179.9, rel=1e-6)
