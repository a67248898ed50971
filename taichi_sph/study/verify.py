"""``taichi-sph verify``: the shipped validation cases as one built-in study.

Every case of :data:`taichi_sph.validation.VALIDATION_CASES` runs (in parallel on the Dask
cluster), is compared with its reference as ``taichi-sph validate`` does (the same criteria)
and drawn against it (:mod:`taichi_sph.validation_plots`).  ``--full`` runs the shipped
cases as they are; ``--quick`` (the default) runs coarser or shorter versions, the
overrides below, that pass the same criteria in a few minutes on two cores.

    STUDY_DIR/report.html       the pass/fail table and one plot per comparison
    STUDY_DIR/checks.csv        case, check, measured, criterion, verdict, note
    STUDY_DIR/results.csv       run, status, wall_clock_s, message (one row per case)
    STUDY_DIR/plots/CASE.png    STUDY_DIR/runs/CASE/ (each run's files)
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

from ..output import atomic_write
from ..validation import VALIDATION_CASES
from .engine import run_tasks
from .report import write_verify_report
from .results import write_plan, write_results
from .task import RunTask, code_digest, inputs_digest

CASES_DIR = Path(__file__).resolve().parents[2] / "cases"

# --quick: the runs of the tests of the same comparisons, or coarser (each passes every check;
# minutes of one core: see the README's verification section)
QUICK = {
    "dam_break_2d": ["method.element_size=0.04", "case.end_time=0.7"],  # s0 = a/25, to T = 3.1
    "hydrostatic_tank_2d": ["method.element_size=0.04"],  # 25 x 25 elements, 3 s
    "poiseuille_2d": [],
    "couette_2d": [],
    "turbulent_channel_2d": ["fluid_blocks.0.initial_velocity=[0.435, 0.0]", "case.end_time=3.0"],  # a settled plug
    "heated_plate_2d": ["method.element_size=0.001", "domain.max=[0.01, 0.012]", "fluid_blocks.0.max=[0.01, 0.01]"],
    "heated_channel_2d": ["case.end_time=0.2", "case.output_interval=0.1", "case.history_interval=0.01"],
}
assert set(QUICK) == set(VALIDATION_CASES)


def verify_tasks(study_dir, quick: bool = True, arch: str = "auto", precision: str = "f32",
                 cases=None, threads: int | None = None, overrides=()) -> list[RunTask]:
    """overrides: ``section.key=value`` strings applied to every case after the quick ones."""
    study_dir = Path(study_dir).resolve()
    names = list(VALIDATION_CASES) if cases is None else list(cases)
    code = code_digest()
    tasks = []
    for n in names:
        keys = (list(QUICK[n]) if quick else []) + list(overrides)
        tasks.append(RunTask(name=n, case=str(CASES_DIR / f"{n}.toml"), overrides=keys,
                             run_dir=str(study_dir / "runs" / n), validate=True,
                             plot=str(study_dir / "plots" / f"{n}.png"), arch=arch, precision=precision,
                             threads=threads, code=code,
                             inputs=inputs_digest(CASES_DIR / f"{n}.toml", keys, [CASES_DIR / "data"])))
    return tasks


def write_checks(study_dir, tasks, results) -> Path:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["case", "check", "measured", "criterion", "verdict", "note"])
    for task, res in zip(tasks, results):
        if res is None:
            w.writerow([task.name, "", "", "", "pending", ""])
            continue
        for c in res.get("checks", []):
            w.writerow([task.name, c["name"], c["measured"], c["criterion"], c["verdict"], c["note"]])
        if res["status"] != "done":
            w.writerow([task.name, "(run)", "", "", "FAIL", res["message"]])
    path = Path(study_dir) / "checks.csv"
    atomic_write(path, buf.getvalue().encode())
    return path


def run_verify(out, quick: bool = True, client=None, scheduler=None, workers=None, arch: str = "auto",
               precision: str = "f32", progress=None, cases=None, threads: int | None = None,
               overrides=()) -> tuple[bool, list, Path]:
    """Run the verification study into `out`; (every case passed, results, report path).
    overrides: ``section.key=value`` strings applied to every case (:func:`verify_tasks`)."""
    study_dir = Path(out)
    study_dir.mkdir(parents=True, exist_ok=True)
    tasks = verify_tasks(study_dir, quick, arch, precision, cases, threads, overrides)
    mode = "quick" if quick else "full"
    settings = f" with {', '.join(overrides)}" if overrides else ""
    meta = {"kind": "verify", "name": f"verify-{mode}", "keys": [], "collect": [], "case": str(CASES_DIR),
            "title": f"taichi-sph verification ({mode}){settings}",
            "description": ("Coarser or shorter versions of the shipped validation cases (taichi-sph verify --quick)."
                            if quick else "The shipped validation cases at their resolution (taichi-sph verify "
                                          "--full).")}
    write_plan(study_dir, meta, tasks)

    def on_result(res, results):
        write_results(study_dir, meta, tasks, results)
        write_checks(study_dir, tasks, results)

    results = run_tasks(tasks, client=client, scheduler=scheduler, workers=workers, retry_failed=True,
                        on_result=on_result, progress=progress)
    write_results(study_dir, meta, tasks, results)
    write_checks(study_dir, tasks, results)
    report = write_verify_report(study_dir, meta, tasks, results)
    ok = all(r is not None and r["status"] == "done" and r.get("passed") for r in results)
    return ok, results, report
