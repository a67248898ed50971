"""Run a built simulation to its end time, writing frames, history and the summary.

    sim = Simulation.from_file("cases/dam_break_2d.toml", arch="cpu")
    summary = run_case(sim, "runs/dam_break_2d", progress=ProgressBar())

The step is clipped so that the simulated time lands exactly on every history time
(``case.history_interval``), frame time (``case.output_interval``) and the end time.

Checkpoints (:mod:`taichi_sph.checkpoint`) go to ``out_dir/checkpoints/``: after the first
step at or past every multiple of ``[output] checkpoint_interval`` (the steps are not
clipped for them, so checkpointing changes nothing in the run), at the end time when that
interval is set, and on SIGTERM or SIGINT (:mod:`taichi_sph.signals`), after which the run
stops.  ``run_case(sim, out_dir, resume=True)`` with a simulation from
:meth:`Simulation.from_checkpoint` continues the files of the run in place.
"""

from __future__ import annotations

import collections
import math
import sys
import time as _time
from dataclasses import dataclass

from .checkpoint import CheckpointStore
from .errors import CheckpointError, OutputError
from .output import RunRecorder
from .signals import StopSignals
from .simulation import SimulationError


@dataclass(frozen=True)
class Progress:
    """What a progress callback gets after each step."""

    time: float  # simulated time [s]
    end_time: float  # [s]
    steps: int  # steps taken by the simulation so far
    wall_clock_s: float  # since run_case started [s]
    particle_steps_per_second: float | None  # after the first step; None until measurable
    eta_s: float | None  # wall-clock time still needed [s] (see _Meter), None until measurable


ETA_WINDOW_S = 30.0  # [s] of wall clock the ETA's pace is measured over
ETA_SAMPLE_S = 0.5  # [s] of wall clock between the samples of that window


class _Meter:
    """Wall-clock accounting of a run; the first step (kernel compilation) is left out of the rates.

    The ETA is the simulated time still to go at the pace of the last ETA_WINDOW_S of
    wall clock (simulated seconds per wall-clock second, frame writing included), so it
    follows a change of load on the machine or of the time step within half a minute;
    rendering after the run is not in it."""

    def __init__(self, end_time: float, progress):
        self.end_time = end_time
        self.progress = progress
        self.start = _time.perf_counter()
        self.first = None  # (wall clock [s], simulated time [s]) after the first step
        self.particle_steps = 0
        self.samples = collections.deque()  # (wall clock [s], simulated time [s]), oldest first

    def after_step(self, sim) -> None:
        now = _time.perf_counter()
        if self.first is None:
            self.first = (now, sim.time)
            self.samples.append(self.first)
        else:
            self.particle_steps += sim.n_particles
            if now - self.samples[-1][0] >= ETA_SAMPLE_S:
                self.samples.append((now, sim.time))
                while len(self.samples) > 2 and now - self.samples[1][0] >= ETA_WINDOW_S:
                    self.samples.popleft()
        if self.progress is not None:
            self.progress(self.report(sim))

    def report(self, sim) -> Progress:
        now = _time.perf_counter()
        rate = eta = None
        if self.first is not None and now > self.first[0]:
            rate = self.particle_steps / (now - self.first[0]) if self.particle_steps else None
            wall0, sim0 = self.samples[0]
            if sim.time > sim0:
                eta = max(0.0, self.end_time - sim.time) * (now - wall0) / (sim.time - sim0)
        return Progress(sim.time, self.end_time, sim.steps, now - self.start, rate, eta)


def _next_multiple(t: float, interval: float, tol: float) -> float:
    """The first multiple of `interval` later than `t` (t within `tol` of a multiple counts as on it)."""
    return (math.floor((t + tol) / interval) + 1) * interval


def _advance(sim, target: float, after_step) -> None:
    """Step until sim.time == target [s] (Simulation.run lands on it without slivers), or
    until after_step(sim) returns True; from where it stopped, the same call goes on with
    the same steps (Simulation.run keeps no state between calls)."""
    sim.run(until=target, callback=after_step)


def run_case(sim, out_dir, end_time: float | None = None, progress=None, resume: bool = False) -> dict:
    """Run `sim` from its current time to `end_time` [s] (default: the case's), writing into `out_dir`.

    Writes a frame and a history row at the start, then at every output / history
    interval and at the end time (see :mod:`taichi_sph.output` for the files), and the
    checkpoints (module text). progress: called with a :class:`Progress` after every step.
    resume: `sim` comes from :meth:`Simulation.from_checkpoint` of a checkpoint in
    ``out_dir/checkpoints``: the files continue where it stands (nothing is written at its
    time again; newer checkpoints are removed).

    Returns the summary (also written to ``summary.json``, with stopped = "running" while
    the run goes on); its ``stopped`` is "end_time", "nan" (non-finite values),
    "all_particles_lost", "body_left_domain" (a free body's centre of mass), "interrupted" (SIGINT or KeyboardInterrupt) or "terminated"
    (SIGTERM). Any other exception (OutputError: a file could not be written) is re-raised
    after the summary is written with stopped = "error", where it can be.
    """
    case, out_cfg = sim.config.case, sim.config.output
    end = case.end_time if end_time is None else float(end_time)
    out_int, hist_int, ck_int = case.output_interval, case.history_interval, out_cfg.checkpoint_interval
    tol = 1e-9 * min(out_int, hist_int, end, ck_int or math.inf)
    meter = _Meter(end, progress)
    store = CheckpointStore(out_dir, out_cfg.checkpoint_keep)
    saved = None  # the runner's part of the checkpoint resumed from
    last = None  # the last checkpoint written or resumed from: {"file", "time_s", "steps"}
    if resume:
        meta = sim.checkpoint_meta or {}
        if "output" not in meta:
            raise CheckpointError(f"{sim.checkpoint_path}: not a checkpoint of a run directory (no output "
                                  f"bookkeeping); continue it with Simulation.run")
        saved = meta["output"]
        store.discard_after(sim.checkpoint_path)
        last = {"file": f"{store.dir.name}/{sim.checkpoint_path.name}", "time_s": sim.time, "steps": sim.steps}
    else:
        store.clear()  # an earlier run's checkpoints would resume the wrong run
    recorder = RunRecorder(out_dir, sim, saved)
    sim.warnings += recorder.warnings
    wall_before = float(saved["wall_clock_s"]) if saved else 0.0
    stop = StopSignals()

    def wall_clock() -> float:
        return wall_before + _time.perf_counter() - meter.start

    def summary(stopped: str, message: str) -> dict:
        return recorder.write_summary(sim, stopped, message, wall_clock(),
                                      meter.report(sim).particle_steps_per_second, {"last_checkpoint": last})

    def write_checkpoint() -> None:
        nonlocal last
        if last is not None and last["steps"] == sim.steps:
            return  # this state is saved already
        recorder.sync()  # the rows the checkpoint counts are on the disk before it
        output = {**recorder.state(), "wall_clock_s": wall_clock()}
        path = store.write(sim.checkpoint_arrays(), sim.checkpoint_meta_data(output), sim.steps)
        last = {"file": f"{store.dir.name}/{path.name}", "time_s": float(sim.time), "steps": sim.steps}
        summary("running", _RUNNING)

    due = {"checkpoint": _next_multiple(sim.time, ck_int, tol) if ck_int else math.inf}

    def after_step(s) -> bool:
        meter.after_step(s)
        return stop.received is not None or s.time >= due["checkpoint"] - tol

    stopped, message = "end_time", f"reached the end time {end:g} s"
    try:
        with stop, recorder:
            if not resume:
                recorder.write_history(sim)
                recorder.write_frame(sim)
            summary("running", _RUNNING)
            t_hist, t_frame = _next_multiple(sim.time, hist_int, tol), _next_multiple(sim.time, out_int, tol)
            while end - sim.time > tol:
                _advance(sim, min(t_hist, t_frame, end), after_step)
                done = end - sim.time <= tol
                if done or sim.time >= t_hist - tol:
                    recorder.write_history(sim)
                    t_hist = _next_multiple(sim.time, hist_int, tol)
                if done or sim.time >= t_frame - tol:
                    recorder.write_frame(sim)
                    t_frame = _next_multiple(sim.time, out_int, tol)
                if stop.received is not None and not done:
                    write_checkpoint()
                    stopped = "terminated" if stop.received == "SIGTERM" else "interrupted"
                    message = (f"stopped by {stop.received} at t = {sim.time:.6g} s (step {sim.steps}); "
                               f"{last['file']} written: taichi-sph run --resume {out_dir} continues")
                    break
                if sim.time >= due["checkpoint"] - tol:
                    write_checkpoint()
                    due["checkpoint"] = _next_multiple(sim.time, ck_int, tol)
            if stopped == "end_time" and ck_int:
                write_checkpoint()  # a later --resume with a larger --end-time goes on from here
    except SimulationError as exc:
        stopped = getattr(exc, "stopped", None) or ("all_particles_lost" if sim.n_particles == 0 else "nan")
        message = str(exc)
    except KeyboardInterrupt:
        stopped, message = "interrupted", f"interrupted at t = {sim.time:.6g} s (step {sim.steps})"
    except Exception as exc:
        try:
            summary("error", f"{type(exc).__name__}: {exc}")
        except OutputError:
            pass  # the disk that failed the run may not take the summary either
        raise
    return summary(stopped, message)


_RUNNING = ("running, or killed before it could say why it stopped (then taichi-sph run --resume "
            "continues it from its last checkpoint)")


def _duration(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class ProgressBar:
    """A progress callback for :func:`run_case` that writes to a stream (default stderr).

    On a terminal one line is redrawn with ``\\r`` at most every `min_interval` seconds
    of wall clock; otherwise (a log file) a plain line is printed every 10 % of the run.
    Call :meth:`close` after the run to end the line.
    """

    BAR_WIDTH = 20

    def __init__(self, stream=None, min_interval: float = 0.5):
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()
        self.min_interval = min_interval
        self._last_draw = -math.inf
        self._next_tenth = 1
        self._width = 0

    def line(self, p: Progress, frac: float) -> str:
        """One status line: simulated / end time, percentage, steps, rate, ETA."""
        filled = int(self.BAR_WIDTH * frac)
        bar = f"[{'#' * filled}{'-' * (self.BAR_WIDTH - filled)}] " if self.tty else ""
        rate = "-" if p.particle_steps_per_second is None else f"{p.particle_steps_per_second:.3g}"
        eta = "-" if p.eta_s is None else _duration(p.eta_s)
        return (f"{bar}t = {p.time:.4g} / {p.end_time:.4g} s  {100 * frac:5.1f}%  step {p.steps}  "
                f"{rate} particle-steps/s  ETA {eta}")

    def __call__(self, p: Progress) -> None:
        frac = min(1.0, p.time / p.end_time) if p.end_time > 0 else 1.0
        finished = frac >= 1 - 1e-9
        if self.tty:
            now = _time.monotonic()
            if now - self._last_draw < self.min_interval and not finished:
                return
            self._last_draw = now
            text = self.line(p, frac)
            self.stream.write("\r" + text.ljust(self._width))
            self._width = len(text)
        elif frac >= self._next_tenth / 10 - 1e-9:
            self.stream.write(self.line(p, frac) + "\n")
            self._next_tenth = int(frac * 10 + 1e-9) + 1
        else:
            return
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0
