"""Studies: many runs of a case dispatched on Dask distributed, collected into one table and
a report with plots.

    from taichi_sph.study import run_study
    rows = run_study("cases/studies/paddle_speed.toml", workers=2)
    for r in rows:
        print(r["walls.paddle.motion.angular_velocity"], r["torque"], r["status"])

``taichi-sph study STUDY.toml`` does the same from the command line, ``taichi-sph study
--report STUDY_DIR`` rebuilds the report of finished runs, and ``taichi-sph verify`` is the
built-in study of the shipped validation cases (:mod:`taichi_sph.study.verify`).  The study
file is described in :mod:`taichi_sph.study.spec`, the files of a study directory in
:mod:`taichi_sph.study.results`.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from .engine import StudyProgress, default_workers, run_tasks
from .results import read_plan, write_plan, write_results
from .spec import Collect, Study, StudyError, load_study, parse_study
from .task import RunTask, code_digest, inputs_digest

__all__ = ["run_study", "rebuild_report", "load_study", "parse_study", "Study", "Collect", "StudyError",
           "default_workers", "study_tasks", "StudyProgress"]


def _run_name(i: int, point: dict) -> str:
    label = "_".join(f"{k.split('.')[-1]}={v}" for k, v in point.items())
    label = re.sub(r"[^A-Za-z0-9_.=\-]+", "", label)[:60]
    return f"{i:03d}_{label}" if label else f"{i:03d}"


def study_tasks(study: Study, study_dir, arch: str = "auto", precision: str = "f32",
                threads: int | None = None) -> list[RunTask]:
    """The runs of `study`, their directories under ``study_dir/runs``."""
    runs = Path(study_dir).resolve() / "runs"
    code = code_digest()
    tasks = []
    for i, point in enumerate(study.points()):
        name, overrides = _run_name(i, point), study.overrides(point)
        tasks.append(RunTask(name=name, case=str(study.case), overrides=overrides,
                             run_dir=str(runs / name), params=point, collect=list(study.collect), arch=arch,
                             precision=precision, threads=threads, code=code,
                             inputs=inputs_digest(study.case, overrides)))
    return tasks


def _meta(study: Study) -> dict:
    return {"kind": "study", "name": study.name, "source": study.source, "case": str(study.case),
            "fixed": study.fixed, "keys": study.keys, "collect": study.collect}


def _rows(meta, tasks, results) -> list[dict]:
    rows = []
    for task, res in zip(tasks, results):
        row = {"run": task.name, **task.params}
        row.update({c.name: res["outputs"].get(c.name) for c in meta["collect"]})
        row.update(status=res["status"], wall_clock_s=res.get("wall_clock_s"), message=res.get("message", ""),
                   run_dir=task.run_dir)
        rows.append(row)
    return rows


def run_study(spec, client=None, out=None, workers: int | None = None, scheduler: str | None = None,
              arch: str = "auto", precision: str = "f32", overrides=(), retry_failed: bool = False,
              progress=None, report: bool = True, threads: int | None = None) -> list[dict]:
    """Run a study and return one dict per run: ``run`` (its directory name), each varied key,
    each collected name (None where the run failed), ``status`` ("done" or "failed"),
    ``wall_clock_s``, ``message`` and ``run_dir``.

    spec: a study file path, a :class:`Study` or the parsed TOML dict.  client: a
    ``dask.distributed.Client`` (else `scheduler`'s address, else a LocalCluster of `workers`
    processes).  out: the study directory (default ``studies/<name>``): runs/, results.csv,
    report.html.  overrides: --set strings for every run.  threads: Taichi's CPU threads per
    run (default: cores / workers on a local cluster, Taichi's own default on a scheduler's).  Runs complete from an earlier call
    are not run again (failed ones neither, unless retry_failed).
    """
    if isinstance(spec, Study):
        study = dataclasses.replace(spec, fixed=[*spec.fixed, *overrides]) if overrides else spec
    elif isinstance(spec, dict):
        study = parse_study(spec, overrides=overrides)
    else:
        study = load_study(spec, overrides)
    study_dir = Path(out) if out is not None else Path("studies") / study.name
    study_dir.mkdir(parents=True, exist_ok=True)
    tasks = study_tasks(study, study_dir, arch, precision, threads)
    meta = _meta(study)
    write_plan(study_dir, meta, tasks)

    def on_result(res, results):
        write_results(study_dir, meta, tasks, results)

    results = run_tasks(tasks, client=client, scheduler=scheduler, workers=workers, retry_failed=retry_failed,
                        on_result=on_result, progress=progress)
    write_results(study_dir, meta, tasks, results)
    if report:
        from .report import write_study_report

        write_study_report(study_dir, meta, tasks, results)
    return _rows(meta, tasks, results)


def rebuild_report(study_dir) -> Path:
    """Write report.html (and results.csv) of a study directory again from its finished runs."""
    from .report import write_study_report, write_verify_report
    from .results import finished_results

    meta, tasks = read_plan(study_dir)
    results = finished_results(tasks)
    write_results(study_dir, meta, tasks, results)
    if meta.get("kind") == "verify":
        from .verify import write_checks

        write_checks(study_dir, tasks, results)
        return write_verify_report(study_dir, meta, tasks, results)
    return write_study_report(study_dir, meta, tasks, results)

