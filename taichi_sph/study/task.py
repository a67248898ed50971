"""One run of a study: what a worker is given (:class:`RunTask`) and does (:func:`execute`).

A worker builds the case with the task's overrides, runs it with :func:`taichi_sph.runner.run_case`
into the task's run directory (the usual files), collects the outputs and, for the
verification study, validates the run and draws its plot.  The outcome is written to
``RUN_DIR/study_result.json`` last, so a run directory without that file is unfinished
(an interrupted study runs it again).  Nothing raises: a run that fails is a result with
``status = "failed"`` and the reason in ``message`` (stored, so that the next call of the
study does not run it again).  A Dask worker runs a task in a thread of its own, where the
runner installs no signal handlers, and its process ignores SIGINT: a study is stopped from
the process that dispatches it (:mod:`taichi_sph.study.engine`).

A stored result counts only for the same run of the same code: :meth:`RunTask.identity`
holds the case file, the overrides, the backend, the outputs asked for, a digest of the
package's source (:func:`code_digest`) and one of the case's input files (the case file, the
wall files it names, and for verification the reference data: :func:`inputs_digest`).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import shutil
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from .spec import Collect

RESULT_FILE = "study_result.json"


@dataclass
class RunTask:
    """What one run needs; picklable (it travels to a Dask worker)."""

    name: str  # the run's directory name under the study's runs/
    case: str  # case file, absolute
    overrides: list  # --set strings
    run_dir: str  # absolute
    params: dict = field(default_factory=dict)  # the varied keys' values (for the table)
    collect: list = field(default_factory=list)  # Collect entries
    validate: bool = False  # verification: evaluate the run and draw its plot
    plot: str | None = None  # PNG path of the validation plot
    arch: str = "cpu"
    precision: str = "f32"
    threads: int | None = None  # Taichi's CPU threads for this run (None: Taichi's default)
    code: str = ""  # code_digest() where the task was made
    inputs: str = ""  # inputs_digest() of the case where the task was made

    def identity(self) -> dict:
        """What must match for a stored result to count as this run's."""
        return {"case": self.case, "overrides": list(self.overrides), "arch": self.arch, "precision": self.precision,
                "collect": [asdict(c) for c in self.collect], "validate": self.validate, "code": self.code,
                "inputs": self.inputs}


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 of the package's Python source: a result of other code is not reused."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def inputs_digest(case, overrides=(), extra_dirs=()) -> str:
    """SHA-256 of a case file, every file the case with its overrides names (a wall's mesh, a
    motion table: :func:`taichi_sph.config.input_files`) and every file
    under `extra_dirs` (the reference data of a validation): an edited input makes the runs
    that read it run again.  A case that does not load counts with its own text only (its
    run fails before reading anything)."""
    from ..config import input_files, load
    from ..errors import CaseError

    case = Path(case)
    files = [case]
    try:
        files += input_files(load(case, list(overrides)))
    except CaseError:
        pass
    for d in extra_dirs:
        files += sorted(p for p in Path(d).rglob("*") if p.is_file())
    h = hashlib.sha256()
    for f in files:
        try:
            data = f.read_bytes()
        except OSError:
            data = b"(missing)"
        h.update(str(f).encode() + b"\0" + data + b"\0")
    return h.hexdigest()


_TAICHI = threading.Lock()  # one Taichi runtime per process: runs of one worker go one at a time


def stored_result(task: RunTask) -> dict | None:
    """The result a previous study wrote for exactly this run, or None.  A finished run whose
    identity differs only in the outputs asked for (a [[collect]] entry added or changed) has
    them collected again from its files, without running it, and stored."""
    path = Path(task.run_dir) / RESULT_FILE
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    have, want = data.get("identity"), json.loads(json.dumps(task.identity()))
    if have == want:
        return data
    if not isinstance(have, dict) or data.get("status") != "done" or task.validate:
        return None
    if {k: v for k, v in have.items() if k != "collect"} != {k: v for k, v in want.items() if k != "collect"}:
        return None
    result = _finish(task, Path(task.run_dir), time.perf_counter())
    result["wall_clock_s"] = data.get("wall_clock_s")  # the run's, not the collecting's
    if result["status"] == "done":
        result["message"] = "reached the end time (outputs collected again)"
    _write_result(task, result)
    return {**result, "identity": want}


def _write_result(task: RunTask, result: dict) -> None:
    from ..output import atomic_write

    data = {**result, "identity": task.identity()}
    atomic_write(Path(task.run_dir) / RESULT_FILE, (json.dumps(data, indent=2) + "\n").encode())


def outcome(task: RunTask, status: str, message: str, start: float | None, outputs=None, **extra) -> dict:
    """A result dict (see :func:`execute`); start: perf_counter at the run's start, None when
    its wall clock is unknown (the worker died)."""
    wall = None if start is None else time.perf_counter() - start
    return {"name": task.name, "params": task.params, "status": status, "message": message,
            "outputs": outputs or {c.name: None for c in task.collect}, "wall_clock_s": wall,
            "run_dir": task.run_dir, **extra}


def execute(task: RunTask) -> dict:
    """Run `task` to its end and return (and store) its result dict: name, params, status
    ("done" or "failed"), message, outputs {name: value or None}, wall_clock_s, run_dir and,
    for a validation run, checks (list of dicts), passed and plot."""
    with _TAICHI:  # a worker with several threads (a scheduler's) still runs one case at a time
        return _execute(task)


def _execute(task: RunTask) -> dict:
    start = time.perf_counter()
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")
    if task.threads:
        os.environ["TAICHI_SPH_CPU_THREADS"] = str(task.threads)  # read by backend.init
    run_dir = Path(task.run_dir)
    if run_dir.exists():
        shutil.rmtree(run_dir)  # an unfinished or outdated run: start it again from nothing
    run_dir.mkdir(parents=True)
    result = _run(task, run_dir, start)
    try:
        _write_result(task, result)
    except Exception as exc:  # noqa: BLE001 - a full disk is this run's failure, not the study's
        result = outcome(task, "failed", f"could not write {RESULT_FILE}: {exc}", start)
    return result


def _run(task: RunTask, run_dir: Path, start: float) -> dict:
    from ..config import load
    from ..errors import CaseError

    try:
        config = load(task.case, task.overrides)
    except CaseError as exc:
        return outcome(task, "failed", str(exc), start)
    try:
        from ..runner import run_case
        from ..simulation import Simulation

        with open(os.devnull, "w") as null, contextlib.redirect_stdout(null):
            sim = Simulation(config, arch=task.arch, precision=task.precision)
        summary = run_case(sim, run_dir)
    except Exception as exc:  # noqa: BLE001 - the study goes on; the reason is the result
        return outcome(task, "failed", f"{type(exc).__name__}: {exc}", start)
    if summary["stopped"] != "end_time":
        return outcome(task, "failed", f"run stopped ({summary['stopped']}): {summary['message']}", start)
    return _finish(task, run_dir, start)


def _finish(task: RunTask, run_dir: Path, start: float) -> dict:
    from .collect import CollectError, collect

    extra, validation_result = {}, None
    if task.validate:
        from ..validation import evaluate

        try:
            report = evaluate(run_dir)
        except Exception as exc:  # noqa: BLE001 - stored as this run's failure
            return outcome(task, "failed", f"validation: {type(exc).__name__}: {exc}", start)
        validation_result = report.result
        extra = {"checks": [{"name": c.name, "measured": c.measured, "criterion": c.criterion, "verdict": c.verdict,
                             "value": c.value, "note": c.note} for c in report.checks],
                 "passed": report.passed, "report": report.text()}
        if task.plot:
            try:
                from ..validation_plots import plot_run

                extra["plot"] = str(plot_run(run_dir, task.plot, report))
            except Exception as exc:  # noqa: BLE001 - a plot that fails is a failed verification
                return outcome(task, "failed", f"plot: {type(exc).__name__}: {exc}", start, **extra)
    outputs = {}
    for item in task.collect:
        try:
            outputs[item.name] = collect(run_dir, item if isinstance(item, Collect) else Collect(**item),
                                         validation_result)
        except CollectError as exc:
            return outcome(task, "failed", str(exc), start, **extra)
        except Exception as exc:  # noqa: BLE001 - stored as this run's failure
            return outcome(task, "failed", f"[[collect]] '{item.name}': {type(exc).__name__}: {exc}", start, **extra)
    return outcome(task, "done", "reached the end time", start, outputs, **extra)
