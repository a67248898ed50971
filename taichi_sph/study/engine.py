"""Dispatching runs on Dask distributed: a given client, a scheduler's address, or a
``LocalCluster`` of single-threaded worker processes, one per run slot.

Runs whose stored result is complete (:func:`taichi_sph.study.task.stored_result`) are not
sent; the rest go to the workers as independent tasks, and each result is passed to
`on_result` as it arrives, so the caller can write its table after every run.  On the local
cluster a run that kills its worker (a crash, the machine's memory) is not tried again
(``distributed.scheduler.allowed-failures`` = 0) and the workers have no memory limit of
Dask's own; it is recorded as failed, not stored, and runs again with the next call.  A
scheduler of your own applies its own settings (Dask's default retries a task 3 times).
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass

from ..errors import CaseError
from .task import RunTask, execute, outcome, stored_result


def default_workers() -> int:
    """Run slots of a local cluster: one per core (each run's Taichi then gets one thread;
    several small runs side by side use the cores better than one run on all of them: see
    the README's study timings)."""
    return max(1, os.cpu_count() or 1)


@dataclass
class Tally:
    """Where a study stands, for the progress line."""

    total: int
    skipped: int = 0
    done: int = 0
    failed: int = 0
    slots: int = 0  # runs that can go at once
    started: float = 0.0  # perf_counter of the first dispatch

    @property
    def remaining(self) -> int:
        return self.total - self.skipped - self.done - self.failed

    @property
    def running(self) -> int:
        return min(self.slots, self.remaining)

    def eta_s(self, now: float) -> float | None:
        """Wall-clock time still needed [s] at the pace of the runs finished in this call."""
        finished_here = self.done + self.failed  # the skipped ones took no time now
        if not finished_here:
            return None
        return (now - self.started) / finished_here * self.remaining


def _hms(s: float) -> str:
    """1h02m, 3m05s, 42s (runner._duration's h:mm:ss would import Taichi into this process)."""
    s = int(round(s))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else (f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s")


class StudyProgress:
    """One line for the study: runs done / failed / running / skipped and an ETA; redrawn on
    a terminal, else printed when a run finishes."""

    BAR_WIDTH = 20

    def __init__(self, label: str, stream=None):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty()

    def __call__(self, tally: Tally, final: bool = False) -> None:
        eta = tally.eta_s(time.perf_counter())
        parts = [f"{tally.done + tally.failed + tally.skipped}/{tally.total} runs", f"{tally.done} done",
                 f"{tally.failed} failed", f"{tally.running} running"]
        if tally.skipped:
            parts.append(f"{tally.skipped} complete before")
        if eta is not None and not final:
            parts.append(f"ETA {_hms(eta)}")
        finished = tally.done + tally.failed + tally.skipped
        filled = self.BAR_WIDTH * finished // max(1, tally.total)
        bar = "#" * filled + "-" * (self.BAR_WIDTH - filled)
        line = f"study {self.label} [{bar}] " + ", ".join(parts)
        self.stream.write(("\r" + line + "\x1b[K" + ("\n" if final else "")) if self.tty else line + "\n")
        self.stream.flush()


def _client(client, scheduler: str | None, workers: int | None):
    """(client, what to close after the runs: [client, cluster] made here, threads per run or
    None, local run slots or None)."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - a dependency of the package
        raise CaseError("studies need dask.distributed: pip install 'dask[distributed]'") from None
    if client is not None:
        return client, [], None, None
    if scheduler is not None:
        try:
            c = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise CaseError(f"--scheduler {scheduler}: cannot reach the Dask scheduler ({exc})") from None
        return c, [c], None, None
    n = default_workers() if workers is None else workers
    if n < 1:
        raise CaseError(f"--workers {n}: expected at least 1")
    threads = max(1, (os.cpu_count() or 1) // n)
    # dashboard_address ":0": a free port (the scheduler serves HTTP even without the dashboard,
    # on 8787 unless told: a second study on the machine would warn that it is taken).
    # The worker processes start with SIGINT ignored (inherited): Ctrl-C at a terminal reaches
    # the whole process group, and only this process should answer it (by closing the cluster)
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        import dask

        with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                                   memory_limit=0, silence_logs=logging.ERROR)
    finally:
        if main:  # Ctrl-C stops the study even where it was started with SIGINT ignored (cmd &)
            signal.signal(signal.SIGINT, signal.default_int_handler if old == signal.SIG_IGN else old)
    c = Client(cluster)
    return c, [c, cluster], threads, n


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """SIGTERM (kill, a batch system's time limit) stops the study as Ctrl-C does: the cluster
    is closed and the finished runs' results stay."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def run_tasks(tasks: list[RunTask], client=None, scheduler: str | None = None, workers: int | None = None,
              retry_failed: bool = False, on_result=None, progress=None) -> list[dict]:
    """Run every task not complete yet and return all results, in the order of `tasks`.

    client: a ``dask.distributed.Client`` to use (kept open); else scheduler: the address
    of a running scheduler (its workers must see the run directories and have this package);
    else a LocalCluster of `workers` processes (default :func:`default_workers`) with one
    thread each for Dask and cores / workers for Taichi.  retry_failed: run again the runs
    whose stored result is a failure (else they count as complete).  on_result(result,
    results): after each run (results so far, None for runs still to come); progress: a
    callable(Tally, final=False), e.g. :class:`StudyProgress`.
    """
    results: list = [None] * len(tasks)
    tally = Tally(len(tasks))
    todo = []
    for i, task in enumerate(tasks):
        old = stored_result(task)
        if old is not None and (old["status"] == "done" or not retry_failed):
            results[i] = old
            tally.skipped += 1
        else:
            todo.append(i)
    if not todo:
        if progress:
            progress(tally, final=True)
        return results

    with _sigterm_as_interrupt():
        return _dispatch(tasks, todo, results, tally, client, scheduler, workers, on_result, progress)


def _dispatch(tasks, todo, results, tally, client, scheduler, workers, on_result, progress) -> list:
    from dask.distributed import as_completed

    client, owned, threads, n_local = _client(client, scheduler, workers)
    try:
        slots = n_local or max(1, len(client.nthreads()))  # a process runs one case at a time (task._TAICHI)
        futures = {}
        for i in todo:
            task = tasks[i]
            if threads is not None and task.threads is None:
                task.threads = threads
            futures[client.submit(execute, task, key=f"taichi-sph-{task.name}-{time.time_ns()}", pure=False,
                                  retries=0)] = i
        tally.started, tally.slots = time.perf_counter(), slots
        if progress:
            progress(tally)
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                res = fut.result()
            except Exception as exc:  # noqa: BLE001 - the worker died (KilledWorker) or could not run it
                res = outcome(tasks[i], "failed", f"the worker failed: {type(exc).__name__}: {exc}", None)
            results[i] = res
            tally.done += res["status"] == "done"
            tally.failed += res["status"] != "done"
            if on_result:
                on_result(res, results)
            if progress:
                progress(tally)
    finally:
        for thing in owned:  # the client, then the local cluster: a user's client stays open
            thing.close()
    if progress:
        progress(tally, final=True)
    return results
