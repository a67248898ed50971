"""`taichi-sph study`: the study file's checks, the collected outputs, and one real study on
a LocalCluster of two workers: interrupted with Ctrl-C, run again (only what was missing
runs), compared bit for bit with the same runs made one by one, a bad value recorded as a
failed run while the others complete.
"""

from __future__ import annotations

import contextlib
import csv
import glob
import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from taichi_sph.cli import main
from taichi_sph.study import Collect, StudyError, parse_study, run_study
from taichi_sph.study.collect import CollectError, collect, reduce_column

# unmarked tests are `unit` (tests/conftest.py); the study on a cluster is `validation`

ROOT = Path(__file__).resolve().parents[1]
PADDLE = ROOT / "cases" / "rotating_paddle_2d.toml"
KEY = "walls.paddle.motion.angular_velocity"


def _cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _study(**tables) -> dict:
    raw = {"study": {"name": "s", "case": str(PADDLE)},
           "vary": {KEY: [1.0, 2.0]},
           "collect": [{"name": "torque", "file": "walls.csv", "column": "paddle.tz", "reduce": "mean"}]}
    raw.update(tables)
    return raw


# --- the study file --------------------------------------------------------------------


def test_grid_zip_and_ranges():
    study = parse_study(_study(vary={KEY: [1.0, 2.0], "method.element_size": {"start": 0.04, "stop": 0.02,
                                                                             "num": 3}},
                               zip={"case.end_time": [0.1, 0.2], "fluid.sound_speed": {"start": 20.0, "stop": 30.0,
                                                                                       "step": 10.0}}))
    points = study.points()
    assert len(points) == 2 * 3 * 2
    assert points[0] == {KEY: 1.0, "method.element_size": 0.04, "case.end_time": 0.1, "fluid.sound_speed": 20.0}
    assert points[1] == {KEY: 1.0, "method.element_size": 0.04, "case.end_time": 0.2, "fluid.sound_speed": 30.0}
    assert [p["method.element_size"] for p in points[::2][:3]] == [0.04, 0.03, 0.02]  # no float noise
    assert study.overrides(points[0])[-1] == "fluid.sound_speed=20.0"


def test_ranges_keep_whole_numbers_and_drop_float_noise():
    def values(rng):
        return [p["output.checkpoint_keep"] for p in parse_study(_study(vary={"output.checkpoint_keep": rng})).points()]

    assert values({"start": 1, "stop": 3, "step": 1}) == [1, 2, 3] and isinstance(values({"start": 1, "stop": 3,
                                                                                       "step": 1})[0], int)
    assert values({"start": 1, "stop": 5, "num": 3}) == [1, 3, 5]
    assert values({"start": 0.1, "stop": 0.3, "step": 0.1}) == [0.1, 0.2, 0.3]  # not 0.30000000000000004


def test_dotted_keys_without_quotes():
    """`method.element_size = [...]` unquoted is a nested table in TOML: read as the dotted key."""
    study = parse_study(_study(vary={"method": {"element_size": [0.04, 0.02]},
                                     "walls": {"paddle": {"motion": {"angular_velocity": {"start": 1.0, "stop": 2.0,
                                                                                          "num": 2}}}}}))
    assert study.keys == ["method.element_size", KEY] and len(study.points()) == 4


BAD = {  # a broken study file: (what to change, a piece of the message that names the key)
    "unknown key": ({"vary": {"method.element_sise": [0.01]}}, "[vary] \"method.element_sise\": no key 'element_sise' "
                                                              "in [method]; did you mean 'element_size'?"),
    "unknown wall": ({"vary": {"walls.padle.motion.angular_velocity": [1.0]}}, "no walls entry named or numbered "
                                                                             "'padle'; did you mean 'paddle'?"),
    "unknown section": ({"vari": {}}, "[vari]: unknown section; did you mean 'vary'?"),
    "no case": ({"study": {"name": "s", "case": "nowhere.toml"}}, "[study] case: no such case file"),
    "empty list": ({"vary": {KEY: []}}, f"[vary] \"{KEY}\": expected a non-empty list"),
    "zip lengths": ({"vary": {}, "zip": {KEY: [1.0, 2.0], "case.end_time": [0.1]}}, "[zip]: expected lists of equal "
                                                                                  "length"),
    "bad file": ({"collect": [{"name": "t", "file": "wall.csv", "column": "paddle.tz"}]},
                 "[[collect]] #1 file: expected one of walls.csv, probes.csv, summary.json, validation, got "
                 "'wall.csv'; did you mean 'walls.csv'?"),
    "bad column": ({"collect": [{"name": "t", "file": "walls.csv", "column": "padle.tz"}]},
                   "[[collect]] #1 column: no wall 'padle' in rotating_paddle_2d; did you mean 'paddle'?"),
    "bad reduce": ({"collect": [{"name": "t", "file": "walls.csv", "column": "paddle.tz", "reduce": "average"}]},
                   "[[collect]] #1 reduce: expected one of last, mean, max, min, got 'average'"),
    "bad window": ({"collect": [{"name": "t", "file": "walls.csv", "column": "paddle.tz", "window": [2.0, 1.0]}]},
                   "[[collect]] #1 window: expected [t0, t1] in s with t0 < t1"),
    "window on json": ({"collect": [{"name": "t", "file": "summary.json", "column": "steps", "window": [0, 1]}]},
                       "[[collect]] #1 window: applies to walls.csv and probes.csv only"),
    "bad range": ({"vary": {KEY: {"start": 1.0, "stop": 2.0}}}, "a range needs start, stop and exactly one of num"),
    "huge range": ({"vary": {KEY: {"start": 0.0, "stop": 1.0, "step": 1e-6}}}, "expected at most 10000 values"),
    "reserved name": ({"collect": [{"name": "run_dir", "file": "summary.json", "column": "steps"}]},
                      "[[collect]] #1 name: expected a unique name"),
    "validation of another case": ({"collect": [{"name": "e", "file": "validation", "column": "max_rel_error"}]},
                                   "[[collect]] #1 file: 'validation' needs a validation case"),
}


def _toml(raw: dict) -> str:
    from taichi_sph.config import toml_value

    lines = []
    for sec, body in raw.items():
        if isinstance(body, list):
            for item in body:
                lines += [f"[[{sec}]]", *(f"{k} = {toml_value(v)}" for k, v in item.items())]
        else:
            lines += [f"[{sec}]", *(f"{toml_value(k) if '.' in k else k} = {toml_value(v)}" for k, v in body.items())]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("what", list(BAD))
def test_invalid_study_file_exits_2_naming_the_key(tmp_path, what):
    change, message = BAD[what]
    path = tmp_path / "study.toml"
    path.write_text(_toml(_study(**change)))
    code, out, err = _cli(["study", str(path), "--out", str(tmp_path / "out")])
    assert code == 2, (out, err)
    assert err.startswith(f"taichi-sph: error: {path}: ") and message in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()  # nothing ran


@pytest.mark.parametrize("flag", ["--workers", "--threads"])
def test_cluster_sizes_below_one_exit_2(tmp_path, flag):
    path = tmp_path / "study.toml"
    path.write_text(_toml(_study()))
    code, _, err = _cli(["study", str(path), "--out", str(tmp_path / "out"), flag, "0"])
    assert code == 2 and f"{flag} 0: expected a whole number >= 1" in err


def test_study_needs_a_file_or_a_report_directory(tmp_path):
    assert _cli(["study"])[0] == 2
    code, _, err = _cli(["study", "--report", str(tmp_path)])
    assert code == 2 and "not a study directory (no study.json)" in err


def test_shipped_studies_are_valid():
    from taichi_sph.study import load_study

    files = sorted((ROOT / "cases" / "studies").glob("*.toml"))
    assert {f.stem for f in files} >= {"paddle_speed", "resolution_dam_break"}
    for f in files:
        study = load_study(f)
        assert study.points() and study.collect


# --- collecting ------------------------------------------------------------------------


def test_reduce_column_over_a_window(tmp_path):
    path = tmp_path / "walls.csv"
    path.write_text("time,w.fx\n0,1\n0.5,2\n1.0,4\n1.5,8\n")
    assert reduce_column(path, "w.fx", "last") == 8.0
    assert reduce_column(path, "w.fx", "mean", (0.5, 1.0)) == 3.0
    assert reduce_column(path, "w.fx", "max", (0.0, 1.2)) == 4.0
    assert reduce_column(path, "w.fx", "min", (0.4, 2.0)) == 2.0
    with pytest.raises(CollectError, match="has no column 'w.fy' \\(columns: w.fx\\)"):
        reduce_column(path, "w.fy", "last")
    with pytest.raises(CollectError, match="has no rows in 2 s <= t <= 3 s"):
        reduce_column(path, "w.fx", "mean", (2.0, 3.0))


def test_collect_a_summary_value_names_the_entry(tmp_path):
    (tmp_path / "summary.json").write_text(json.dumps({"steps": 12, "nested": {"a": 1.5}, "case": "x"}))
    assert collect(tmp_path, Collect("n", "summary.json", "steps")) == 12.0
    assert collect(tmp_path, Collect("a", "summary.json", "nested.a")) == 1.5
    with pytest.raises(CollectError, match="'c': summary.json key 'case' is not a number"):
        collect(tmp_path, Collect("c", "summary.json", "case"))
    with pytest.raises(CollectError, match="'m': the run has no walls.csv"):
        collect(tmp_path, Collect("m", "walls.csv", "w.fx"))


# --- one study on a local cluster ------------------------------------------------------

SPEEDS = [1.0, 2.0, 3.0, 4.0]  # rad/s: the four runs that complete
BAD_VALUE = "fast"  # the fifth: a value the case rejects


def _write_study(path: Path) -> Path:
    path.write_text(textwrap.dedent(f"""\
        [study]
        name = "paddle_small"
        case = "{PADDLE}"
        set = ["method.element_size=0.04", "case.end_time=0.6", "case.output_interval=0.3"]
        [vary]
        "{KEY}" = [1.0, 2.0, "{BAD_VALUE}", 3.0, 4.0]
        [[collect]]
        name = "torque"
        file = "walls.csv"
        column = "paddle.tz"
        reduce = "mean"
        window = [0.2, 0.6]
        [[collect]]
        name = "tip_speed"
        file = "probes.csv"
        column = "u_tip.x"
        reduce = "max"
        [[collect]]
        name = "steps"
        file = "summary.json"
        column = "steps"
        """))
    return path


def _one_by_one(spec, out: Path) -> dict:
    """The good runs with `taichi-sph run`, one after the other in one process, Taichi on one
    thread as in the study's workers; {speed: {name: value}}."""
    code = textwrap.dedent(f"""\
        import sys
        from taichi_sph.cli import main
        for i, speed in enumerate({SPEEDS!r}):
            args = ["run", {str(PADDLE)!r}, "--out", {str(out)!r} + f"/{{i}}", "--quiet", "--arch", "cpu"]
            for o in {spec.fixed!r} + [f"{KEY}={{speed}}"]:
                args += ["--set", o]
            assert main(args) == 0
        """)
    env = {**os.environ, "TAICHI_SPH_CPU_THREADS": "1"}
    subprocess.run([sys.executable, "-c", code], check=True, env=env, cwd=ROOT, timeout=300)
    return {s: {c.name: collect(out / str(i), c) for c in spec.collect} for i, s in enumerate(SPEEDS)}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    from taichi_sph.study import load_study

    base = tmp_path_factory.mktemp("study")
    path = _write_study(base / "paddle_small.toml")
    out = base / "out"
    # 1. the command, interrupted (SIGINT to its process group, as Ctrl-C) after the first run
    child = subprocess.Popen([sys.executable, "-m", "taichi_sph", "study", str(path), "--out", str(out),
                              "--workers", "2", "--threads", "1", "--arch", "cpu"], cwd=ROOT,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    # Ctrl-C once the study reports its first finished run (its dispatch loop is running)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(iter(child.stderr.readline, "")), daemon=True)
    reader.start()
    deadline = time.monotonic() + 240
    while not any(" 1 done" in ln or " 1 failed" in ln for ln in lines) and time.monotonic() < deadline:
        time.sleep(0.1)
    os.killpg(child.pid, signal.SIGINT)
    child.wait(timeout=120)
    reader.join(timeout=10)
    stdout, stderr = child.stdout.read(), "".join(lines)
    before = {Path(p).parent.name: os.stat(p).st_mtime_ns for p in glob.glob(str(out / "runs/*/study_result.json"))}
    # 2. the same study again, from Python: only the missing runs
    tallies = []
    rows = run_study(path, out=out, workers=2, threads=1, arch="cpu", progress=lambda t, final=False: tallies.append(
        (t.skipped, t.done, t.failed)))
    after = {Path(p).parent.name: os.stat(p).st_mtime_ns for p in glob.glob(str(out / "runs/*/study_result.json"))}
    spec = load_study(path)
    return {"interrupted": (child.returncode, stdout, stderr), "before": before, "after": after, "rows": rows,
            "tallies": tallies, "out": out, "spec": spec, "single": _one_by_one(spec, base / "single"),
            "path": path}


@pytest.mark.validation  # one study of five short runs, interrupted and resumed, and four runs one by one: ~80 s
def test_interrupted_study_keeps_its_finished_runs(study):
    code, stdout, stderr = study["interrupted"]
    assert code == 1
    assert "study interrupted:" in stderr and "run the same command again to run the rest" in stderr, stderr
    assert "Traceback" not in stderr + stdout
    assert 1 <= len(study["before"]) < 5


@pytest.mark.validation
def test_running_it_again_runs_only_what_was_missing(study):
    before, after = study["before"], study["after"]
    assert study["tallies"][-1][0] == len(before)  # counted as complete before
    assert study["tallies"][-1][0] + study["tallies"][-1][1] + study["tallies"][-1][2] == 5
    for name, mtime in before.items():
        assert after[name] == mtime, name  # not run (nor written) again
    assert len(after) == 5


@pytest.mark.validation
def test_study_gives_the_numbers_of_the_runs_made_one_by_one(study):
    rows = [r for r in study["rows"] if r["status"] == "done"]
    assert [r[KEY] for r in rows] == SPEEDS
    for r in rows:
        single = study["single"][r[KEY]]
        for name, value in single.items():
            assert r[name] == value, (r["run"], name, r[name], value)  # bit for bit
    torques = [r["torque"] for r in rows]
    assert all(t < 0 for t in torques)  # the torque opposes the rotation


@pytest.mark.validation
def test_a_bad_value_fails_its_run_only(study):
    bad = [r for r in study["rows"] if r[KEY] == BAD_VALUE]
    assert len(bad) == 1 and bad[0]["status"] == "failed"
    assert f"--set {KEY}=\"{BAD_VALUE}\"" in bad[0]["message"] and "expected a number" in bad[0]["message"]
    assert bad[0]["torque"] is None
    assert sum(r["status"] == "done" for r in study["rows"]) == 4


@pytest.mark.validation
def test_results_table_and_report(study):
    out = study["out"]
    with open(out / "results.csv") as f:
        table = list(csv.reader(f))
    assert table[0] == ["run", KEY, "torque", "tip_speed", "steps", "status", "wall_clock_s", "message"]
    assert [row[5] for row in table[1:]] == ["done", "done", "failed", "done", "done"]
    assert [float(row[2]) for row in table[1:] if row[5] == "done"] == [r["torque"] for r in study["rows"]
                                                                      if r["status"] == "done"]
    page = (out / "report.html").read_text()
    plots = sorted((out / "plots").glob("*.png"))
    assert len(plots) == 3  # one per collected output against the one varied key
    for p in plots:
        assert f'src="plots/{p.name}"' in page and p.stat().st_size > 10_000
    assert "<td>failed</td>" in page
    # rebuilt from the finished runs: the same table
    (out / "report.html").unlink()
    (out / "results.csv").unlink()
    code, stdout, _ = _cli(["study", "--report", str(out)])
    assert code == 0 and (out / "report.html").is_file()
    with open(out / "results.csv") as f:
        assert list(csv.reader(f)) == table


@pytest.mark.validation
def test_a_new_output_is_collected_from_the_finished_runs(study):
    """A [[collect]] entry added to a finished study: the finished runs are not run again,
    the new output is read from their files."""
    import dataclasses

    from taichi_sph.study import study_tasks
    from taichi_sph.study.task import stored_result

    spec = study["spec"]
    extra = Collect("p_max_steps", "summary.json", "particles_final")
    wider = dataclasses.replace(spec, collect=[*spec.collect, extra])
    tasks = [t for t in study_tasks(wider, study["out"], arch="cpu") if BAD_VALUE not in t.name]
    summaries = {t.name: os.stat(Path(t.run_dir) / "summary.json").st_mtime_ns for t in tasks}
    for task in tasks:
        res = stored_result(task)
        assert res is not None and res["status"] == "done", res
        assert res["outputs"]["p_max_steps"] > 0 and "collected again" in res["message"]
        before = next(r for r in study["rows"] if r["run"] == task.name)
        assert res["outputs"]["torque"] == before["torque"] and res["wall_clock_s"] == before["wall_clock_s"]
        assert os.stat(Path(task.run_dir) / "summary.json").st_mtime_ns == summaries[task.name]  # not run
        stored = json.loads((Path(task.run_dir) / "study_result.json").read_text())
        assert stored["identity"] == json.loads(json.dumps(task.identity()))  # stored with the new outputs
        assert stored["outputs"]["p_max_steps"] == res["outputs"]["p_max_steps"]


def test_study_error_is_a_case_error():
    with pytest.raises(StudyError, match="expected at least one key to vary"):
        parse_study(_study(vary={}))


@pytest.mark.validation  # a cluster of one worker and one short run: ~20 s
def test_a_running_scheduler_takes_the_runs(tmp_path):
    """--scheduler ADDRESS: the runs go to that cluster's workers, which stay up afterwards."""
    import logging

    from dask.distributed import Client, LocalCluster

    path = tmp_path / "one.toml"
    path.write_text(textwrap.dedent(f"""\
        [study]
        name = "one"
        case = "{PADDLE}"
        set = ["method.element_size=0.04", "case.end_time=0.05"]
        [vary]
        "{KEY}" = [2.0]
        [[collect]]
        name = "steps"
        file = "summary.json"
        column = "steps"
        """))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster:
        code, out, err = _cli(["study", str(path), "--out", str(tmp_path / "out"), "--scheduler",
                               cluster.scheduler_address, "--arch", "cpu", "--quiet"])
        assert code == 0, err
        with Client(cluster) as client:
            assert len(client.nthreads()) == 1  # not closed by the study
            logs = client.run(lambda: __import__("os").environ.get("TAICHI_SPH_CPU_THREADS"))
    with open(tmp_path / "out" / "results.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert row["status"] == "done" and float(row["steps"]) > 0
    assert list(logs.values()) == [None]  # a scheduler's workers keep Taichi's own thread count
