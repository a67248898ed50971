"""The study directory's files besides the runs: ``study.json`` (what the study is, written
before the runs, so ``--report`` can rebuild from it), ``results.csv`` (one row per run) and
``report.html`` with its PNGs (:mod:`taichi_sph.study.report`).

    STUDY_DIR/study.json        the runs: name, case, overrides, params; the collect entries
    STUDY_DIR/results.csv       run, <each varied key>, <each collected name>, status, wall_clock_s, message
    STUDY_DIR/runs/NAME/        each run's usual files and its study_result.json
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import asdict
from pathlib import Path

from ..config import toml_value
from ..output import atomic_write
from .spec import Collect, StudyError
from .task import RunTask, stored_result

STUDY_FILE = "study.json"
RESULTS_FILE = "results.csv"


def _relative(path, base: Path):
    return None if path is None else os.path.relpath(path, base)


def write_plan(study_dir: Path, meta: dict, tasks: list[RunTask]) -> None:
    """study.json: `meta` (name, kind "study" or "verify", keys, collect, ...) and the runs
    (their directories and plots relative to the study directory, so that it can move)."""
    base = Path(study_dir).resolve()
    runs = [{**asdict(t), "run_dir": _relative(t.run_dir, base), "plot": _relative(t.plot, base)} for t in tasks]
    data = {**meta, "runs": runs}
    atomic_write(Path(study_dir) / STUDY_FILE, (json.dumps(data, indent=2, default=_plain) + "\n").encode())


def _plain(obj):
    if isinstance(obj, Collect):
        return asdict(obj)
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"not JSON: {obj!r}")


def read_plan(study_dir) -> tuple[dict, list[RunTask]]:
    """(meta, tasks) of a study directory; StudyError when it is not one."""
    path = Path(study_dir) / STUDY_FILE
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise StudyError(f"{study_dir}: not a study directory (no {STUDY_FILE})") from None
    except ValueError as exc:
        raise StudyError(f"{path}: not valid JSON ({exc})") from None
    base = Path(study_dir).resolve()

    def coll(items):
        return [Collect(**{**c, "window": tuple(c["window"]) if c.get("window") else None}) for c in items]

    tasks = []
    try:
        for r in data.pop("runs"):
            r["collect"] = coll(r["collect"])
            r["run_dir"] = str(base / r["run_dir"])
            r["plot"] = None if r.get("plot") is None else str(base / r["plot"])
            tasks.append(RunTask(**r))
        data["collect"] = coll(data.get("collect", []))
        data["keys"], data["name"] = list(data["keys"]), str(data["name"])
    except (KeyError, TypeError, AttributeError) as exc:
        raise StudyError(f"{path}: not a study file of this version of taichi-sph ({type(exc).__name__}: "
                         f"{exc}); run the study again") from None
    return data, tasks


def finished_results(tasks: list[RunTask]) -> list:
    """The stored result of each task (None for a run that has none)."""
    return [stored_result(t) for t in tasks]


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return toml_value(v) if not isinstance(v, str) else v


def results_rows(meta: dict, tasks: list[RunTask], results: list) -> tuple[list, list]:
    """(header, rows) of results.csv; a run without a result has status "pending"."""
    keys, names = meta["keys"], [c.name for c in meta["collect"]]
    header = ["run", *keys, *names, "status", "wall_clock_s", "message"]
    rows = []
    for task, res in zip(tasks, results):
        row = [task.name, *(_cell(task.params.get(k)) for k in keys)]
        if res is None:
            row += [""] * len(names) + ["pending", "", ""]
        else:
            row += [_cell(res["outputs"].get(n)) for n in names]
            wall = res.get("wall_clock_s")
            row += [res["status"], "" if wall is None else f"{wall:.3f}", res.get("message", "")]
        rows.append(row)
    return header, rows


def write_results(study_dir, meta: dict, tasks: list[RunTask], results: list) -> Path:
    header, rows = results_rows(meta, tasks, results)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    path = Path(study_dir) / RESULTS_FILE
    atomic_write(path, buf.getvalue().encode())
    return path
