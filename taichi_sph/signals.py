"""Stop requests from outside: SIGTERM (a cluster's time limit, ``kill``) and SIGINT (Ctrl-C).

The run loop must not be torn out of a step half-way (the device state advanced, the host's
clock not yet), so while a :class:`StopSignals` is active the first of these signals is only
recorded; the runner checks it after every step, writes a checkpoint and stops.  A second
signal raises KeyboardInterrupt at once: stop now, without a checkpoint.
"""

from __future__ import annotations

import signal
import threading

SIGNALS = (signal.SIGTERM, signal.SIGINT)


class StopSignals:
    """Context manager; :attr:`received` is the name of the first signal ("SIGTERM",
    "SIGINT") or None.  Outside the main thread, where Python cannot install handlers, the
    signals keep their usual effect."""

    def __init__(self):
        self.received: str | None = None
        self._old: dict = {}

    def _handle(self, signum, frame) -> None:
        if self.received is not None:
            raise KeyboardInterrupt
        self.received = signal.Signals(signum).name

    def __enter__(self) -> "StopSignals":
        self.received = None
        if threading.current_thread() is threading.main_thread():
            for sig in SIGNALS:
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old = {}
