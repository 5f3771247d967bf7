"""A periodic timer: a thread that calls ``fn()`` every ``period`` wall s until stopped (on an MCU,
a hardware timer's interrupt). The watchdog's timer (watchdog.py) and the ctypes core's watchdog
timer (core_c/board.py, which raises the C application's timer entry as an interrupt) run on it."""
from __future__ import annotations

import math
import threading


class PeriodicTimer:
    """``start()`` the thread, ``stop()`` it (waits up to 1 s for a call in progress)."""

    __slots__ = ("period", "fn", "name", "_stop", "_thread")

    def __init__(self, period: float, fn, name: str) -> None:
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"{name}: timer period must be a finite number > 0 s, got {period!r}")
        self.period = float(period)
        self.fn = fn
        self.name = name
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def running(self) -> bool:
        return self._thread is not None

    def start(self) -> None:
        if self._thread is None:
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
            self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            self.fn()
