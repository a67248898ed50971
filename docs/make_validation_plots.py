"""The plots of docs/validation.md: the shipped validation cases against their references.

    python docs/make_validation_plots.py [--runs DIR] [--cases NAME ...] [--arch cpu|gpu|auto]
                                         [--out docs/images]

Runs each shipped validation case (cases/NAME.toml) through the command line, one after
the other, as ``taichi-sph run cases/NAME.toml --out DIR/NAME --quiet --arch ARCH``; with
``--runs DIR`` a DIR/NAME that already holds a finished run (summary.json, stopped at the
end time) is reused instead (without it the runs go into a temporary directory).  Then
prints ``taichi-sph validate`` of each run (exit status 1 when a check failed) and draws
docs/images/validation_*.png (640 x 420 px: dam_break, hydrostatic_tank, poiseuille, couette,
turbulent_channel, heated_plate, heated_channel; with ``--cases spheric2_3d`` also
spheric2_3d, 12 min, and ``thermal_entry_2d`` thermal_entry, 1 min; ``poiseuille_open_2d``
and ``channel_cylinder_2d`` have no plot, only their reports) against the references in cases/data/.
The plots are :mod:`taichi_sph.validation_plots`' (``taichi-sph validate RUN_DIR --plot``
draws the same for one run; ``taichi-sph verify --full`` runs all the cases on a Dask cluster
and writes them into its report).  The runs take 6 s to
2.5 min each on two CPU cores, 4.5 to 6 min together (docs/validation.md).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")  # as the CLI: no Taichi banner between the reports

from taichi_sph import validation as V  # noqa: E402
from taichi_sph.validation_plots import PLOTS, plot_run  # noqa: E402

CASES = ("dam_break_2d", "hydrostatic_tank_2d", "poiseuille_2d", "couette_2d", "turbulent_channel_2d",
         "heated_plate_2d", "heated_channel_2d")
LONG = tuple(V.LONG_CASES)  # validation cases of many minutes: run and drawn only when named


def finished(run_dir: Path) -> bool:
    try:
        return json.loads((run_dir / "summary.json").read_text()).get("stopped") == "end_time"
    except (OSError, ValueError):
        return False


def run(case: str, run_dir: Path, arch: str) -> None:
    cmd = [sys.executable, "-m", "taichi_sph", "run", str(ROOT / "cases" / f"{case}.toml"), "--out", str(run_dir),
           "--quiet", "--arch", arch]
    print("$", " ".join(cmd[1:]), flush=True)
    start = time.perf_counter()
    subprocess.run(cmd, check=True, cwd=ROOT)
    print(f"  {time.perf_counter() - start:.0f} s", flush=True)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=Path, help="run directories DIR/NAME: reused when finished, else run there")
    parser.add_argument("--cases", nargs="+", choices=CASES + LONG, default=list(CASES), metavar="NAME")
    parser.add_argument("--arch", default="cpu", choices=("cpu", "gpu", "auto"), help="for the runs (default cpu)")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images", help="where the PNGs go")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    runs = args.runs if args.runs is not None else Path(tempfile.mkdtemp(prefix="validation_runs_"))
    status = 0
    for case in args.cases:
        run_dir = runs / case
        if finished(run_dir):
            print(f"reusing {run_dir}", flush=True)
        else:
            run(case, run_dir, args.arch)
        summary = json.loads((run_dir / "summary.json").read_text())
        print(f"== {case}: {summary['steps']} steps, {summary['simulated_time_s']:g} s simulated in "
              f"{summary['wall_clock_s']:.0f} s wall clock ({summary['backend']}, {summary['precision']})")
        report = V.evaluate(run_dir)
        print(report.text())
        status |= 0 if report.passed else 1
        if case not in PLOTS:
            continue
        path = plot_run(run_dir, args.out / f"validation_{case.removesuffix('_2d')}.png", report)
        print(f"  wrote {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path} ({path.stat().st_size // 1024} kB)")
    return status


if __name__ == "__main__":
    raise SystemExit(main())
