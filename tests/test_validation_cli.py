"""`taichi-sph validate RUN_DIR`: a verdict per check, "N of M checks passed", and the exit
status 0 (all passed), 1 (one failed) or 2 (input that cannot be compared).

No simulation runs here: the run directories are written by hand, with exactly the files
the comparisons read (summary.json, case.toml, walls.csv; frames and particles.pvd through
the package's own VTP writer), with numbers chosen to pass or to fail.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from taichi_sph import validation
from taichi_sph.cli import main
from taichi_sph.output import write_pvd, write_vtp

pytestmark = pytest.mark.unit

ROOT = Path(__file__).resolve().parents[1]
CASES = ROOT / "cases"


def _validate(run_dir):
    """`taichi-sph validate run_dir` in-process -> (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["validate", str(run_dir)])
    return code, out.getvalue(), err.getvalue()


def _summary(run_dir: Path, case: str, particles: int, stopped: str = "end_time") -> None:
    (run_dir / "summary.json").write_text(json.dumps({
        "case": case, "dimension": 2, "particles": particles, "particles_final": particles,
        "stopped": stopped, "message": "reached the end time" if stopped == "end_time" else "non-finite values"}))


# --- the turbulent channel: walls.csv only ------------------------------------------------
# cases/turbulent_channel_2d.toml: 10 x 10 elements of s0 = 2 mm fill 2 delta x L = 20 x 20 mm,
# so the body force is 100 rho s0^2 g = 0.036 N/m, each wall carries half, and
# u_tau = sqrt(F / (2 rho L)) = sqrt(g delta) = 0.03 m/s.
CHANNEL_N, RHO, S0, G, DELTA, LENGTH = 100, 1000.0, 0.002, 0.09, 0.01, 0.02


def channel_run(run_dir: Path, u_tau: float = math.sqrt(G * DELTA), stopped: str = "end_time",
                columns=("fx", "u_tau", "y_plus")) -> Path:
    run_dir.mkdir(parents=True, exist_ok=True)
    shutil.copy(CASES / "turbulent_channel_2d.toml", run_dir / "case.toml")
    _summary(run_dir, "turbulent_channel_2d", CHANNEL_N, stopped)
    body = CHANNEL_N * RHO * S0 ** 2 * G
    values = {"fx": 0.5 * body, "u_tau": u_tau, "y_plus": RHO * u_tau * 0.5 * S0 / 1e-3}
    header = ["time"] + [f"{w}.{c}" for w in ("bottom", "top") for c in columns]
    rows = [",".join(header)]
    for t in np.round(np.arange(0.0, 3.01, 0.1), 3):
        rows.append(",".join([repr(float(t))] + [repr(values[c]) for _ in ("bottom", "top") for c in columns]))
    (run_dir / "walls.csv").write_text("\n".join(rows) + "\n")
    return run_dir


def test_channel_that_balances_passes(tmp_path):
    code, out, err = _validate(channel_run(tmp_path / "run"))
    assert code == 0, err
    assert err == ""
    lines = out.splitlines()
    assert lines[0].startswith("Turbulent channel, means over 2 s <= t <= 3 s (11 history rows)")
    check = next(ln for ln in lines if "mean u_tau vs sqrt(g delta)" in ln and ln.endswith("PASS"))
    assert check.split()[-4:] == ["within", "+-3", "%", "PASS"]
    assert check.split()[-5] == "%"  # the measured value (here ~0) is printed before the criterion
    assert "Re_tau = u_tau delta / nu" in out and "300.0" in out and "200 .. 500" in out
    assert lines[-1] == "7 of 7 checks passed"
    assert "FAIL" not in out


def test_channel_with_low_friction_velocity_fails(tmp_path):
    """u_tau 10 % low: the two u_tau checks fail, the force balance still passes."""
    code, out, err = _validate(channel_run(tmp_path / "run", u_tau=0.9 * math.sqrt(G * DELTA)))
    assert code == 1, err
    failed = [ln for ln in out.splitlines() if ln.endswith("FAIL")]
    assert len(failed) == 2
    assert all("u_tau" in ln and "-10 %" in ln for ln in failed)
    assert "walls' force along x vs body force" in out
    assert out.splitlines()[-1] == "5 of 7 checks passed"


def test_report_is_usable_from_python(tmp_path):
    """evaluate() returns the checks the command prints (the numbers for tests and docs)."""
    report = validation.evaluate(channel_run(tmp_path / "run"))
    assert report.case == "turbulent_channel_2d" and report.passed
    by_name = {c.name: c for c in report.checks}
    c = by_name["mean u_tau vs sqrt(g delta)"]
    assert c.passed and c.verdict == "PASS" and abs(c.value) < 1e-9
    assert report.result["u_tau_over_exact"] == pytest.approx(1.0)
    assert validation.main([str(tmp_path / "run")]) == 0


# --- the dam break: frames ----------------------------------------------------------------
A = 1.0  # m: the column width of cases/dam_break_2d.toml
MM = CASES / "data" / "martin_moyce_1952_surge_front_n2_2.csv"


def dam_break_run(run_dir: Path, shift: float = 0.2, scale: float = 1.0) -> Path:
    """Frames whose front is the experiment's, `shift` ahead in T (the gate-opening delay), times `scale`."""
    run_dir.mkdir(parents=True, exist_ok=True)
    shutil.copy(CASES / "dam_break_2d.toml", run_dir / "case.toml")
    _summary(run_dir, "dam_break_2d", 5000)
    t_exp, z_exp = validation.load_martin_moyce(MM)
    order = np.argsort(t_exp)  # the file lists the two column widths one after the other
    t_exp, z_exp = t_exp[order], z_exp[order]
    (run_dir / "frames").mkdir()
    entries = []
    for k, T in enumerate(np.arange(0.0, 3.6, 0.05)):
        z = scale * float(np.interp(T + shift, t_exp, z_exp, left=1.0))  # ahead of the experiment by `shift`
        t = T / math.sqrt(2 * 9.81 / A)
        name = f"frames/frame_{k:06d}.vtp"
        write_vtp(run_dir / name, np.array([[0.0, 0.0], [z * A, 0.0]]), {"velocity": np.zeros((2, 2))})
        entries.append((float(t), name))
    write_pvd(run_dir / "particles.pvd", entries)
    return run_dir


def test_dam_break_front_passes_with_the_delay_as_info(tmp_path):
    code, out, err = _validate(dam_break_run(tmp_path / "run"))
    assert code == 0, err
    assert "front speed dZ/dT vs experiment" in out and "<= 10 %" in out
    shifted = next(ln for ln in out.splitlines() if "front Z(T) shifted by dT" in ln)
    assert shifted.endswith("PASS") and "<= 5 %" in shifted
    unshifted = next(ln for ln in out.splitlines() if "front Z(T) unshifted" in ln)
    assert "info: the experiment's gate took time to open" in unshifted and "PASS" not in unshifted
    delay = next(ln for ln in out.splitlines() if "time shift dT" in ln)
    assert "0.200" in delay and "info:" in delay
    assert out.splitlines()[-1] == "2 of 2 checks passed"  # info lines are no checks


def test_dam_break_front_too_slow_fails(tmp_path):
    code, out, _ = _validate(dam_break_run(tmp_path / "run", scale=0.8))
    assert code == 1
    assert out.splitlines()[-1] == "0 of 2 checks passed"
    assert next(ln for ln in out.splitlines() if "front speed dZ/dT vs experiment" in ln).endswith("FAIL")


def test_plot_draws_the_comparison(tmp_path):
    """`validate RUN_DIR --plot [FILE]`: the verdicts as without it, then the PNG's path."""
    from PIL import Image

    run = dam_break_run(tmp_path / "run")
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["validate", str(run), "--plot"])
    assert code == 0, err.getvalue()
    png = run / "validation.png"
    assert out.getvalue().splitlines()[-1] == str(png)
    picture = np.asarray(Image.open(png).convert("L"), dtype=float)
    assert picture.shape == (420, 640) and picture.std() > 10.0
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["validate", str(run), "--plot", str(tmp_path / "elsewhere.png")]) == 0
    assert (tmp_path / "elsewhere.png").stat().st_size > 10_000


# --- input that cannot be compared: exit status 2 --------------------------------------------


def test_not_a_run_directory(tmp_path):
    code, out, err = _validate(tmp_path)
    assert code == 2 and out == ""
    assert err.startswith("taichi-sph: error:") and "not a run directory (no summary.json)" in err


def test_a_run_that_stopped_early(tmp_path):
    code, out, err = _validate(channel_run(tmp_path / "run", stopped="nan"))
    assert code == 2 and out == ""
    assert "stopped early" in err and "'nan'" in err and "end time" in err


def test_a_case_without_reference_data(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(CASES / "sloshing_2d.toml", run / "case.toml")
    _summary(run, "sloshing_2d", 100)
    code, out, err = _validate(run)
    assert code == 2 and out == ""
    assert "'sloshing_2d' is not a validation case" in err
    for name in validation.COMPARISONS:
        assert name in err


def test_missing_history_file(tmp_path):
    run = channel_run(tmp_path / "run")
    (run / "walls.csv").unlink()
    code, out, err = _validate(run)
    assert code == 2 and out == ""
    assert "walls.csv" in err and len(err.splitlines()) == 1


def test_history_without_the_compared_column(tmp_path):
    code, out, err = _validate(channel_run(tmp_path / "run", columns=("fx", "y_plus")))
    assert code == 2 and out == ""
    assert "bottom.u_tau" in err and len(err.splitlines()) == 1


def test_missing_frames(tmp_path):
    run = dam_break_run(tmp_path / "run")
    shutil.rmtree(run / "frames")
    (run / "particles.pvd").unlink()
    code, out, err = _validate(run)
    assert code == 2 and out == "" and "particles.pvd" in err


# --- the checks themselves ------------------------------------------------------------------


def test_check_criteria():
    assert validation.max_error("e", 0.05, 0.05).passed  # the bound itself passes
    assert not validation.max_error("e", 0.0501, 0.05).passed
    assert not validation.max_error("e", float("nan"), 0.05).passed  # NaN never passes
    r = validation.ratio("r", 0.975, 0.03)
    assert r.passed and r.measured == "-2.5 %" and r.criterion == "within +-3 %"
    assert not validation.ratio("r", 1.031, 0.03).passed
    i = validation.info("i", 0.2, "20 %", "why")
    assert i.passed is None and i.verdict == "info"
    report = validation.Report("c", "title", checks=[r, i, validation.max_error("e", 0.1, 0.05)])
    assert not report.passed and len(report.graded) == 2
    text = report.text().splitlines()
    assert text[-1] == "1 of 2 checks passed"
    assert any(ln.endswith("info: why") for ln in text)
