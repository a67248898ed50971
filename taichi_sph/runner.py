"""Run a built simulation to its end time, writing frames, history and the summary.

    sim = Simulation.from_file("cases/dam_break_2d.toml", arch="cpu")
    summary = run_case(sim, "runs/dam_break_2d", progress=ProgressBar())

The step is clipped so that the simulated time lands exactly on every history time
(``case.history_interval``), frame time (``case.output_interval``) and the end time.
"""

from __future__ import annotations

import collections
import math
import sys
import time as _time
from dataclasses import dataclass

from .output import RunRecorder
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


def _advance(sim, target: float, meter: _Meter) -> None:
    """Step until sim.time == target [s] (Simulation.run lands on it without slivers)."""
    sim.run(until=target, callback=meter.after_step)


def run_case(sim, out_dir, end_time: float | None = None, progress=None) -> dict:
    """Run `sim` from its current time to `end_time` [s] (default: the case's), writing into `out_dir`.

    Writes a frame and a history row at the start, then at every output / history
    interval and at the end time (see :mod:`taichi_sph.output` for the files).
    progress: called with a :class:`Progress` after every step.

    Returns the summary (also written to ``summary.json``); its ``stopped`` is
    "end_time", "nan" (non-finite values), "all_particles_lost" or "interrupted"
    (KeyboardInterrupt). Any other exception is re-raised after the summary is
    written with stopped = "error".
    """
    case = sim.config.case
    end = case.end_time if end_time is None else float(end_time)
    out_int, hist_int = case.output_interval, case.history_interval
    tol = 1e-9 * min(out_int, hist_int, end)
    meter = _Meter(end, progress)
    recorder = RunRecorder(out_dir, sim)

    def summary(stopped: str, message: str) -> dict:
        return recorder.write_summary(sim, stopped, message, _time.perf_counter() - meter.start,
                                      meter.report(sim).particle_steps_per_second)

    stopped, message = "end_time", f"reached the end time {end:g} s"
    try:
        with recorder:
            recorder.write_history(sim)
            recorder.write_frame(sim)
            t_hist, t_frame = _next_multiple(sim.time, hist_int, tol), _next_multiple(sim.time, out_int, tol)
            while end - sim.time > tol:
                _advance(sim, min(t_hist, t_frame, end), meter)
                done = end - sim.time <= tol
                if done or sim.time >= t_hist - tol:
                    recorder.write_history(sim)
                    t_hist = _next_multiple(sim.time, hist_int, tol)
                if done or sim.time >= t_frame - tol:
                    recorder.write_frame(sim)
                    t_frame = _next_multiple(sim.time, out_int, tol)
    except SimulationError as exc:
        stopped = "all_particles_lost" if sim.n_particles == 0 else "nan"
        message = str(exc)
    except KeyboardInterrupt:
        stopped, message = "interrupted", f"interrupted at t = {sim.time:.6g} s (step {sim.steps})"
    except Exception as exc:
        summary("error", f"{type(exc).__name__}: {exc}")
        raise
    return summary(stopped, message)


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
