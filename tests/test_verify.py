"""`taichi-sph verify --quick`: the shipped validation cases as one study on a LocalCluster of
two workers; every check passes within the criteria of `taichi-sph validate`, and the report
has one plot per comparison (a PNG that exists, is not blank and is linked from the page)."""

from __future__ import annotations

import contextlib
import csv
import io

import numpy as np
import pytest
from PIL import Image

from taichi_sph.cli import main
from taichi_sph.validation import VALIDATION_CASES

GRADED = {"dam_break_2d": 2, "hydrostatic_tank_2d": 6, "poiseuille_2d": 7, "couette_2d": 6,
          "turbulent_channel_2d": 7, "heated_plate_2d": 4, "heated_channel_2d": 2}  # 34 checks

pytestmark = pytest.mark.validation  # seven coarse or short runs on two workers: ~80 s on two cores


@pytest.fixture(scope="module")
def verified(tmp_path_factory):
    out = tmp_path_factory.mktemp("verify")
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["verify", "--quick", "--out", str(out), "--workers", "2", "--arch", "cpu"])
    return {"code": code, "out": out, "stdout": stdout.getvalue(), "stderr": stderr.getvalue()}


def test_every_check_passes(verified):
    assert verified["code"] == 0, verified["stdout"] + verified["stderr"]
    with open(verified["out"] / "checks.csv") as f:
        rows = list(csv.DictReader(f))
    assert {r["case"] for r in rows} == set(VALIDATION_CASES)
    graded = [r for r in rows if r["verdict"] != "info"]
    assert all(r["verdict"] == "PASS" for r in graded), [r for r in graded if r["verdict"] != "PASS"]
    per_case = {name: sum(r["case"] == name for r in graded) for name in VALIDATION_CASES}
    assert per_case == GRADED, per_case  # no check quietly turned into an info line
    lines = verified["stdout"].splitlines()
    for name in VALIDATION_CASES:
        (line,) = [ln for ln in lines if ln.strip().startswith(name + " ")]
        assert line.endswith("PASS"), line


@pytest.mark.parametrize("name", list(VALIDATION_CASES))
def test_one_plot_per_comparison(verified, name):
    out = verified["out"]
    png = out / "plots" / f"{name}.png"
    assert png.is_file()
    picture = np.asarray(Image.open(png).convert("L"), dtype=float)
    assert picture.shape == (420, 640)
    assert picture.std() > 10.0 and len(np.unique(picture)) > 50  # drawn on, not a blank canvas
    assert (picture < 128).mean() > 0.01  # lines and labels
    page = (out / "report.html").read_text()
    assert f'<img src="plots/{name}.png"' in page


def test_report_has_the_pass_fail_table(verified):
    page = (verified["out"] / "report.html").read_text()
    assert "7 of 7 cases passed every check" in page
    assert '<tr class="FAIL">' not in page and page.count('<tr class="PASS">') >= 20


def test_a_failed_check_exits_1_and_again_runs_nothing(verified, tmp_path):
    """The same command again reuses every stored result (same code, same inputs): with one
    case's stored verdict turned to a failure it exits 1 and the report and table say FAIL;
    `study --report` rebuilds the same from the run directories."""
    import json
    import shutil

    out = tmp_path / "verify"
    shutil.copytree(verified["out"], out)
    result = out / "runs" / "dam_break_2d" / "study_result.json"
    data = json.loads(result.read_text())
    data["passed"] = False
    data["checks"][2]["verdict"] = "FAIL"
    result.write_text(json.dumps(data))
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["verify", "--quick", "--out", str(out), "--workers", "2", "--arch", "cpu"])
    assert code == 1
    assert "7 complete before" in stderr.getvalue() and "0 done" in stderr.getvalue()  # nothing ran
    (line,) = [ln for ln in stdout.getvalue().splitlines() if ln.strip().startswith("dam_break_2d ")]
    assert line.endswith("FAIL")
    page = (out / "report.html").read_text()
    assert "6 of 7 cases passed every check" in page and '<tr class="FAIL">' in page
    (out / "report.html").unlink()
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["study", "--report", str(out)]) == 0
    assert "6 of 7 cases passed every check" in (out / "report.html").read_text()

