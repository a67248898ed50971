"""The ``taichi-sph`` command.

    taichi-sph run CASE.toml [--out DIR] [--arch auto|cpu|gpu] [--precision f32|f64]
                             [--end-time T] [--set section.key=value]... [--quiet]
                             [--render [FILE|DIR]] [--gui [FIELD]]
    taichi-sph run --resume RUN_DIR [--end-time T] [--set section.key=value]... [--arch ...]
                                    # on from the newest checkpoint, in place
    taichi-sph info CASE.toml [--arch ...] [--precision ...] [--set section.key=value]...
    taichi-sph validate RUN_DIR [--plot [FILE]]   # checks with PASS/FAIL: exit 0 all passed, 1 one failed
    taichi-sph study STUDY.toml [--out DIR] [--workers N] [--scheduler ADDRESS] [--set ...]...
    taichi-sph study --report STUDY_DIR   # rebuild results.csv and report.html from finished runs
    taichi-sph verify [--quick|--full] [--out DIR] [--workers N] [--scheduler ADDRESS]
    taichi-sph render RUN_DIR [--field F] [--out FILE|DIR] [--fps N] [--size WxH] [--camera C]
                              [--clim LO,HI] [--frame N | --time T] [--walls-field pressure|shear] [--quiet]
    taichi-sph schema

Exit status: 0 success; 2 bad input (the case file, an override or the command line, a
run directory without a usable checkpoint, a study file), with one line ``taichi-sph:
error: ...`` on stderr; 1 a run that failed (non-finite values, every particle lost,
interrupted or terminated, a file that could not be written, any other error), with a
one-line reason on stderr and the files written so far kept; for ``study``, a run of the
study that failed (the others complete; each reason is in results.csv); for ``verify`` and
``validate``, a check that failed.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings
from pathlib import Path

from . import fields
from .config import load
from .errors import BackendUnavailable, CaseError, CheckpointError, OutputError

PROG = "taichi-sph"
MACH_LIMIT = 0.1  # weakly compressible SPH keeps density errors ~Mach^2 below 1 %


def _error(message: str) -> None:
    print(f"{PROG}: error: {message}", file=sys.stderr)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description="Weakly compressible SPH in Taichi.")
    sub = parser.add_subparsers(dest="command", required=True)

    def case_args(p, optional=False):
        p.add_argument("case", metavar="CASE.toml", help="case file", **({"nargs": "?"} if optional else {}))
        p.add_argument("--arch", choices=("auto", "cpu", "gpu"), default="auto",
                       help="Taichi backend (default auto: a GPU when there is one)")
        p.add_argument("--precision", choices=("f32", "f64"), default=None,
                       help="real type (default f32; a resumed run keeps its checkpoint's)")
        p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                       help="override a case value (repeatable), e.g. method.element_size=0.01 or "
                            "walls.tank.damping_factor=0.1")

    run = sub.add_parser("run", help="run a case, or resume a run from its newest checkpoint")
    case_args(run, optional=True)
    run.add_argument("--resume", metavar="RUN_DIR",
                     help="continue the run in RUN_DIR from its newest checkpoint that reads back whole, in place "
                          "(instead of CASE.toml; --set may change only what Simulation.set allows)")
    run.add_argument("--out", metavar="DIR", help="output directory (default runs/<case name>)")
    run.add_argument("--end-time", type=float, metavar="T", help="simulated end time [s] (overrides case.end_time)")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no summary on stdout")
    run.add_argument("--render", nargs="?", const="", metavar="FILE|DIR",
                     help="when the run ends, render its animation (default OUT/animation.mp4; see render)")
    run.add_argument("--render-field", default="speed", metavar="FIELD",
                     help=f"field of --render: {', '.join(fields.FIELD_ORDER)} or any other point array of the "
                          f"frames (default speed)")
    run.add_argument("--gui", nargs="?", const="speed", metavar="FIELD",
                     help="watch the run live in a Taichi window instead of writing files (2D: ti.GUI, 3D: GGUI); "
                          "keys: space pause, s step, f next field, p screenshot, Esc quit; FIELD shown first: "
                          f"{', '.join(fields.FIELD_ORDER)} as the case has them (default speed); needs a display")
    run.set_defaults(func=_cmd_run)

    info = sub.add_parser("info", help="print the derived numbers of a case in about a second, without "
                                       "compiling or voxelising anything")
    case_args(info)
    info.set_defaults(func=_cmd_info)

    validate = sub.add_parser("validate", help="compare a finished validation run with its reference data: each "
                                               "check's criterion and PASS or FAIL; exit status 0 when all passed, "
                                               "1 when one failed, 2 for a run that cannot be compared")
    validate.add_argument("run_dir", metavar="RUN_DIR", help="output directory of a run")
    validate.add_argument("--plot", nargs="?", const="", metavar="FILE",
                          help="also draw the comparison against the reference data (default RUN_DIR/validation.png)")
    validate.set_defaults(func=_cmd_validate)

    def cluster_args(p):
        p.add_argument("--workers", type=int, metavar="N",
                       help="run slots of the local Dask cluster, one worker process each (default: one per core); "
                            "Taichi gets cores / N threads per run")
        p.add_argument("--scheduler", metavar="ADDRESS",
                       help="a running dask.distributed scheduler (tcp://host:8786) instead of the local cluster; "
                            "its workers need taichi-sph, must see the output directory and run one case per process "
                            "(dask worker --nthreads 1)")
        p.add_argument("--threads", type=int, metavar="N",
                       help="Taichi's CPU threads per run (default: cores / workers on the local cluster)")
        p.add_argument("--arch", choices=("auto", "cpu", "gpu"), default="auto", help="Taichi backend of the runs")
        p.add_argument("--precision", choices=("f32", "f64"), default="f32", help="real type of the runs")
        p.add_argument("--quiet", action="store_true", help="no progress line and no summary")

    study = sub.add_parser("study", help="many runs of a case on a Dask cluster (local by default), collected "
                                         "into results.csv and report.html")
    study.add_argument("study", metavar="STUDY.toml", nargs="?", help="study file (see the README's Studies)")
    study.add_argument("--report", metavar="STUDY_DIR", help="rebuild results.csv and report.html of a study "
                                                             "directory from its finished runs (runs nothing)")
    study.add_argument("--out", metavar="DIR", help="study directory (default studies/<name>)")
    study.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                       help="override a case value in every run (repeatable), after the study's own [study] set")
    study.add_argument("--retry-failed", action="store_true",
                       help="run again the runs that failed before (else a stored failure counts as complete)")
    cluster_args(study)
    study.set_defaults(func=_cmd_study)

    verify = sub.add_parser("verify", help="run every shipped validation case on a Dask cluster and write a "
                                           "report: each check's criterion, measured value and verdict, one plot "
                                           "per comparison; exit 0 when all passed, 1 when one failed")
    mode = verify.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="coarse or short versions (default): about a minute on two cores")
    mode.add_argument("--full", action="store_true", help="the shipped cases at their resolution: minutes (2.5 on two cores)")
    verify.add_argument("--out", metavar="DIR", help="study directory (default studies/verify-quick or -full)")
    verify.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="override a case key in every run, after the quick settings (repeatable), e.g. "
                             "--set method.time_integrator=verlet")
    cluster_args(verify)
    verify.set_defaults(func=_cmd_verify)

    render = sub.add_parser("render", help="draw a finished run: a video, a GIF, PNGs or a still (offscreen)")
    render.add_argument("run_dir", metavar="RUN_DIR", help="output directory of a run")
    render.add_argument("--field", default="speed",
                        help=f"colour by {fields.help_text()} or any other point array of the frames "
                             f"(default speed)")
    render.add_argument("--out", metavar="FILE|DIR",
                        help="FILE.mp4 (default RUN_DIR/animation.mp4), FILE.gif, FILE.png (one still, see "
                             "--frame) or a directory for frame_NNNNNN.png")
    render.add_argument("--fps", type=float, help="frames per second (default: real time, clamped to 5..30)")
    render.add_argument("--size", default="1280x720", metavar="WxH", help="picture size in pixels (default 1280x720)")
    render.add_argument("--camera", help="xy, xz, yz or iso (3D default; 2D: xy only), or "
                                         "'px,py,pz;fx,fy,fz;ux,uy,uz' (position; focal point; view up)")
    render.add_argument("--clim", metavar="LO,HI",
                        help="fixed colour range in the field's unit (default: 1st-99th percentile of all frames)")
    render.add_argument("--frame", type=int, metavar="N",
                        help="the frame of a .png still (negative counts from the end; default -1)")
    render.add_argument("--time", type=float, metavar="T",
                        help="the frame of a .png still nearest the simulated time T [s] (instead of --frame)")
    render.add_argument("--walls-field", choices=fields.wall_field_names(),
                        help="colour the walls by their loads: "
                             + ", ".join(f"{n} [{fields.WALL_UNITS[n]}]" for n in fields.wall_field_names())
                             + " (a run with [output] wall_loads = true)")
    render.add_argument("--quiet", action="store_true", help="no progress bar and no output path on stdout")
    render.set_defaults(func=_cmd_render)

    schema = sub.add_parser("schema", help="print the case-file reference (Markdown)")
    schema.set_defaults(func=_cmd_schema)
    return parser


def _build(config, args, resume_dir=None, overrides=()):
    """Build the Simulation (from the newest checkpoint of `resume_dir` when given); Taichi's
    start-up line goes to stderr (or nowhere with --quiet)."""
    from .simulation import Simulation  # imported outside the redirection: Taichi checks sys.stdout

    quiet = getattr(args, "quiet", False)
    with open(os.devnull, "w") as null, contextlib.redirect_stdout(null if quiet else sys.stderr):
        if resume_dir is not None:
            sim = Simulation.from_checkpoint(resume_dir, overrides, arch=args.arch, precision=args.precision)
        else:
            sim = Simulation(config, arch=args.arch, precision=args.precision or "f32")
    _print_warnings(sim)
    if not quiet:
        for w in sim.wall_geometry:
            rep = w.field_report()
            if rep["source"] == "voxelised mesh":
                print(f"{PROG}: wall '{w.name}': mesh voxelised in {rep['seconds']:.2g} s "
                      f"({rep['stored_nodes']} nodes in the band), cached for the next run", file=sys.stderr)
            elif rep["source"] == "cache":
                print(f"{PROG}: wall '{w.name}': distance field read from the cache in {rep['seconds']:.2g} s",
                      file=sys.stderr)
    if resume_dir is not None and not quiet:
        meta = sim.checkpoint_meta
        print(f"{PROG}: resuming from {sim.checkpoint_path} (t = {meta['time_s']:.6g} s, step {meta['steps']})",
              file=sys.stderr)
    return sim


def _print_warnings(sim) -> None:
    """Print the simulation's warnings not printed yet (the build's, then the run's)."""
    done = getattr(sim, "_warnings_printed", 0)
    for text in sim.warnings[done:]:
        print(f"{PROG}: warning: {text}", file=sys.stderr)
    sim._warnings_printed = len(sim.warnings)


def _check_writable(out: Path) -> str | None:
    """Why the output directory cannot be written (None: it can), found before compiling."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        return f"{out}: cannot write the output directory: {exc.strerror or exc}"
    return None


def _bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.3g} {unit}"
        n /= 1000


def _dims(v) -> str:
    """A grid shape [nx, ny(, nz)] as "nx x ny"; a plain count as it is."""
    return " x ".join(map(str, v)) if isinstance(v, (list, tuple)) else str(v)


def format_info(info: dict, end_time: float) -> str:
    """The text of ``taichi-sph info`` from :meth:`Simulation.info` (end_time [s] for the step count)."""
    d = dict(info)
    per_depth = d["dimension"] == 2
    rows = [
        ("case", f"{d.pop('case')} ({d.pop('dimension')}D), backend {d.pop('backend')}, "
                 f"precision {d.pop('precision')}"),
        ("particles", f"{d.pop('particles')}" + (f" ({note})" if (note := d.pop("particles_note", None)) else "")),
        ("element size", f"{d.pop('element_size_m'):.6g} m, mass {d.pop('element_mass_kg'):.6g} "
                         f"{'kg/m (per m depth)' if per_depth else 'kg'}"),
        ("kernel", f"{d.pop('kernel')}, h = {d.pop('smoothing_length_m'):.6g} m, "
                   f"radius = {d.pop('kernel_radius_m'):.6g} m"),
        ("cell grid", _dims(d.pop("cells"))),
    ]
    dt = d.pop("time_step_s")
    fixed = d.pop("fixed_time_step")
    rows.append(("time step", f"{dt:.6g} s ({'fixed' if fixed else 'adaptive, at rest'}), "
                              f"~{end_time / dt:.0f} steps to t = {end_time:g} s"))
    for name, limit in d.pop("time_step_limits_s").items():
        rows.append((f"  limit {name}", f"{limit:.6g} s"))
    stiffness, fields, laws = d.pop("wall_stiffness"), d.pop("wall_fields"), d.pop("wall_laws")
    for name, k in stiffness.items():
        f = fields[name]
        about = "~" if f.get("estimated") else ""
        rows.append((f"wall {name}", f"K = {k:.6g} {'N/m per m depth' if per_depth else 'N/m'}, "
                                     f"field {about}{f['stored_nodes']} of {f['grid_nodes']} grid nodes in the "
                                     f"stored band ({f['source']})"))
        rows.append(("", laws[name]))
    for name, b in d.pop("free_bodies").items():
        inertia = b["inertia_kg_m2"]
        rows.append((f"free body {name}", f"mass {b['mass_kg']:.6g} kg{'/m' if per_depth else ''} "
                                          f"({b['density_ratio']:.4g} of the fluid's density), centre of mass "
                                          f"{[round(c, 6) for c in b['center_of_mass_m']]} m, inertia "
                                          + (f"{float(inertia):.6g} kg m2/m" if per_depth else
                                             f"diag {[round(inertia[i][i], 9) for i in range(3)]} kg m2")))
    thermal = d.pop("thermal")
    if thermal is not None:
        rows.append(("thermal", f"Pr = {thermal['prandtl']:.4g}, alpha = {thermal['diffusivity_m2_s']:.4g} m2/s"))
    ob = d.pop("open_boundaries", None)
    if ob is not None:
        rows.append(("capacity", f"{ob['capacity']} elements ({ob['capacity_source']})"))
        for name, b in ob["boundaries"].items():
            area = f"{b['area']:.4g} {'m' if per_depth else 'm2'}"
            rows.append((f"{b['kind']} {name}", f"{b['shape']}, {area}, buffer of {b['lattice_points']} x "
                                                f"{b['layers']} elements, {b['buffer_length_m']:.4g} m deep"))
    mem = d.pop("memory_bytes")
    held = "" if ob is None else f" for {ob['capacity']}"
    rows.append(("memory", f"particles{held} {_bytes(mem['particles'])} ({mem['per_particle']} B each), "
                           f"cells {_bytes(mem['cells'])}, walls {_bytes(mem['walls'])}"))
    est = d.pop("output", None)
    if est is not None:
        ck = (f"{est['checkpoints']} checkpoints kept x {_bytes(est['checkpoint_each_bytes'])}" if est["checkpoints"]
              else f"no checkpoints (one of {_bytes(est['checkpoint_each_bytes'])} on SIGTERM or Ctrl-C)")
        rows.append(("output", f"~{_bytes(est['total_bytes'])} on disk: {est['frames']} frames x "
                               f"{_bytes(est['frame_bytes'])}, CSV histories {_bytes(est['history_bytes'])}, {ck}"))
    rows += [(k, str(v)) for k, v in d.items()]  # keys added to info() after this was written
    width = max(len(k) for k, _ in rows) + 2
    return "\n".join(f"{k:<{width}}{v}" for k, v in rows)


def format_summary(summary: dict, out_dir) -> str:
    """The block printed after a run, from the summary dict of :func:`run_case`."""
    s = summary
    rate = s["particle_steps_per_second"]
    rows = [
        ("case", f"{s['case']} ({s['dimension']}D), backend {s['backend']}, precision {s['precision']}"),
        ("stopped", f"{s['stopped']}: {s['message']}"),
        ("simulated", f"{s['simulated_time_s']:.6g} s in {s['steps']} steps"),
        ("particles", f"{s['particles']} -> {s['particles_final']} ({s['particles_lost']} lost, "
                      f"mass change {s['mass_change']:.3g})"),
        *([("open bounds", f"mass in {s['mass_in_kg']:.6g} kg, out {s['mass_out_kg']:.6g} kg, fluid mass change "
                           f"{s['fluid_mass_change_kg']:.6g} kg, balance error {s['mass_balance_error']:.3g}")]
          if "mass_in_kg" in s else []),
        ("wall clock", f"{s['wall_clock_s']:.3g} s"
                       + ("" if rate is None else f", {rate:.3g} particle-steps/s after the first step")),
        ("output", f"{out_dir} ({s['frames']} frames)"),
    ]
    width = max(len(k) for k, _ in rows) + 2
    return "\n".join(f"{k:<{width}}{v}" for k, v in rows)


def _cmd_run(args) -> int:
    from .runner import ProgressBar, run_case

    overrides = list(args.set)
    if args.end_time is not None:
        overrides.append(f"case.end_time={args.end_time!r}")
    resume = args.resume is not None
    if resume:
        for given, flag in ((args.case, "CASE.toml"), (args.out, "--out"), (args.gui, "--gui")):
            if given is not None:
                raise CaseError(f"--resume {args.resume}: {flag} cannot go with it (the run continues in place, "
                                f"with the case its checkpoint holds)")
        out = Path(args.resume)
        if not out.is_dir():
            raise CheckpointError(f"--resume {out}: no such run directory")
        config = None
    else:
        if args.case is None:
            raise CaseError("run: expected CASE.toml, or --resume RUN_DIR")
        config = load(args.case, overrides)
        out = Path(args.out) if args.out else Path("runs") / config.case.name
    if args.gui is not None:
        from .viewer import ViewerUnavailable, check_display

        names = fields.field_names(config)
        if args.gui not in names:
            raise CaseError(f"--gui {args.gui}: no such field for this case{fields.suggestion(args.gui, names)} "
                            f"(fields: {', '.join(names)})")
        try:
            check_display()  # before the kernels compile: no display, no point building
        except ViewerUnavailable as exc:
            _error(str(exc))
            return 2
    elif (why := _check_writable(out)) is not None:  # before the kernels compile
        _error(why)
        return 1
    sim = _build(config, args, resume_dir=out if resume else None, overrides=overrides)
    if args.gui is not None:
        return _gui(sim, args.gui, out, args.quiet)
    bar = None if args.quiet else ProgressBar()
    try:
        summary = run_case(sim, out, progress=bar, resume=resume)
    except (CheckpointError, CaseError):
        raise  # bad input: exit 2
    except OutputError as exc:
        _error(f"{exc} (the files written before it are intact in {out})")
        return 1
    except Exception as exc:
        _error(f"run failed: {type(exc).__name__}: {exc} (files so far in {out})")
        return 1
    finally:
        if bar is not None:
            bar.close()
    _print_warnings(sim)
    if not args.quiet:
        print(format_summary(summary, out))
    if summary["stopped"] != "nan" and summary.get("max_mach", 0.0) > MACH_LIMIT:
        print(f"{PROG}: warning: the fastest element reached Mach {summary['max_mach']:.2f} (> {MACH_LIMIT}): "
              f"density errors grow with Mach^2; raise [fluid] sound_speed", file=sys.stderr)
    if summary["stopped"] != "end_time":
        _error(f"run stopped ({summary['stopped']}): {summary['message']} (files so far in {out})")
        return 1
    if args.render is not None:
        return _render(out, field=args.render_field, out=args.render or None, quiet=args.quiet)
    return 0


def _cmd_info(args) -> int:
    from .plan import case_info  # host only: no Taichi fields, no kernels, no voxelising

    config = load(args.case, args.set)
    info, notes = case_info(config, arch=args.arch, precision=args.precision or "f32")
    for text in notes:
        print(f"{PROG}: warning: {text}", file=sys.stderr)
    print(format_info(info, config.case.end_time))
    return 0


def _cmd_validate(args) -> int:
    from .validation import report_or_error

    run_dir = Path(args.run_dir)
    report = report_or_error(run_dir)  # "not a run directory", ... on stderr
    if report is None:
        return 2
    print(report.text())
    if args.plot is not None:
        from .validation_plots import plot_run

        print(plot_run(run_dir, args.plot or None, report))
    return 0 if report.passed else 1


def _study_summary(rows: list, out: Path) -> str:
    done = sum(r["status"] == "done" for r in rows)
    lines = [f"{done} of {len(rows)} runs done; results {out / 'results.csv'}, report {out / 'report.html'}"]
    for r in rows:
        if r["status"] != "done":
            lines.append(f"  failed {r['run']}: {r['message']}")
    return "\n".join(lines)


def _study_interrupted(out: Path) -> int:
    """Ctrl-C in a study: the finished runs' results are on disk; the next call runs the rest."""
    from .study.results import finished_results, read_plan

    try:
        results = finished_results(read_plan(out)[1])
        what = f"{sum(r is not None for r in results)} of {len(results)} runs complete"
    except (ValueError, OSError):
        what = "the finished runs are kept"
    _error(f"study interrupted: {what} in {out}; run the same command again to run the rest")
    return 1


def _cluster_checks(args) -> None:
    for flag, value in (("--workers", args.workers), ("--threads", args.threads)):
        if value is not None and value < 1:
            raise CaseError(f"{flag} {value}: expected a whole number >= 1")


def _end_progress_line(progress) -> None:
    if progress is not None and progress.tty:
        progress.stream.write("\n")


def _cmd_study(args) -> int:
    from . import study as st

    _cluster_checks(args)
    if (args.study is None) == (args.report is None):
        raise CaseError("study: expected STUDY.toml, or --report STUDY_DIR")
    if args.report is not None:
        print(st.rebuild_report(args.report))
        return 0
    spec = st.load_study(args.study, args.set)
    out = Path(args.out) if args.out else Path("studies") / spec.name
    if (why := _check_writable(out)) is not None:
        _error(why)
        return 1
    progress = None if args.quiet else st.StudyProgress(spec.name)
    try:
        rows = st.run_study(spec, out=out, workers=args.workers, scheduler=args.scheduler, arch=args.arch,
                            precision=args.precision, retry_failed=args.retry_failed, progress=progress,
                            threads=args.threads)
    except KeyboardInterrupt:
        _end_progress_line(progress)
        return _study_interrupted(out)
    if not args.quiet:
        print(_study_summary(rows, out))
    if any(r["status"] != "done" for r in rows):
        _error(f"{sum(r['status'] != 'done' for r in rows)} of {len(rows)} runs failed (reasons in "
               f"{out / 'results.csv'})")
        return 1
    return 0


def _cmd_verify(args) -> int:
    from .study import StudyProgress
    from .study.verify import run_verify

    _cluster_checks(args)
    mode = "full" if args.full else "quick"
    out = Path(args.out) if args.out else Path("studies") / f"verify-{mode}"
    if (why := _check_writable(out)) is not None:
        _error(why)
        return 1
    progress = None if args.quiet else StudyProgress(f"verify-{mode}")
    try:
        ok, results, report = run_verify(out, quick=not args.full, scheduler=args.scheduler, workers=args.workers,
                                         arch=args.arch, precision=args.precision, threads=args.threads,
                                         progress=progress, overrides=args.set)
    except KeyboardInterrupt:
        _end_progress_line(progress)
        return _study_interrupted(out)
    if not args.quiet:
        for res in results:
            checks = res.get("checks", [])
            graded = [c for c in checks if c["verdict"] != "info"]
            n_pass = sum(c["verdict"] == "PASS" for c in graded)
            verdict = "PASS" if res["status"] == "done" and res.get("passed") else "FAIL"
            why = "" if res["status"] == "done" else f" ({res['message']})"
            print(f"  {res['name']:<22} {n_pass} of {len(graded)} checks passed   {verdict}{why}")
        print(f"report {report}")
    return 0 if ok else 1


def _gui(sim, field: str, out: Path, quiet: bool = False) -> int:
    """The live viewer (taichi_sph.viewer); 2 when it cannot open, 1 when the run failed."""
    from .viewer import ViewerUnavailable, run_viewer

    try:
        result = run_viewer(sim, field=field, out_dir=out, quiet=quiet)
    except ViewerUnavailable as exc:
        _error(str(exc))
        return 2
    except ValueError as exc:  # an unknown field
        _error(f"--gui {field}: {exc}")
        return 2
    if not quiet:
        print(f"viewer: {result['stopped']}: {result['message']} ({result['frames']} frames, {result['steps']} steps)")
    if result["stopped"] in ("nan", "all_particles_lost", "body_left_domain", "capacity_full", "interrupted"):
        _error(f"run stopped ({result['stopped']}): {result['message']}")
        return 1
    return 0


def _render_progress(stream=None):
    """A callback(done, total) for render_run: one redrawn line on a terminal, else every 10 %."""
    stream = stream if stream is not None else sys.stderr
    tty = stream.isatty()

    def bar(done: int, total: int) -> None:
        if tty:
            filled = 20 * done // total
            stream.write(f"\r[{'#' * filled}{'-' * (20 - filled)}] frame {done} / {total}"
                         + ("\n" if done == total else ""))
        elif done == total or 10 * done // total != 10 * (done - 1) // total:
            stream.write(f"rendered {done} / {total} frames\n")
        stream.flush()

    return bar


def _render(run_dir, quiet=False, **kw) -> int:
    """Render a run directory (taichi_sph.render.render_run); 2 on bad arguments."""
    from .render import RenderError, RenderWarning, render_run  # pyvista: imported only for this command

    def show(message, category, *rest, **kwargs):
        print(f"{PROG}: warning: {message}", file=sys.stderr)

    with warnings.catch_warnings():
        warnings.simplefilter("always", RenderWarning)
        warnings.showwarning = show
        try:
            path = render_run(run_dir, progress=None if quiet else _render_progress(), **kw)
        except RenderError as exc:
            _error(str(exc))
            return 2
    if not quiet:
        print(path)
    return 0


def _cmd_render(args) -> int:
    return _render(args.run_dir, quiet=args.quiet, field=args.field, out=args.out, fps=args.fps, size=args.size,
                   camera=args.camera, clim=args.clim, frame=args.frame, walls_field=args.walls_field,
                   time=args.time)


def _cmd_schema(args) -> int:
    from .schema import markdown

    print(markdown())
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``taichi-sph``; returns the exit status (never raises SystemExit)."""
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "0")  # Taichi's banner would go to stdout
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or a bad command line (2), already reported
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return args.func(args)
    except (CaseError, BackendUnavailable, CheckpointError) as exc:
        _error(str(exc))
        return 2
    except OutputError as exc:
        _error(str(exc))
        return 1
    except KeyboardInterrupt:
        _error("interrupted")
        return 1
    except BrokenPipeError:  # stdout closed early (piped into head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except Exception as exc:  # building the simulation failed: no traceback, one line
        _error(f"{type(exc).__name__}: {exc}")
        return 1
