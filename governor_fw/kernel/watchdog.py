"""Independent watchdog timer (WDT).

A task watchdog: the control task opens its supervised section with
``begin()`` and kicks with ``kick()`` when it is done. If the section lasts
longer than ``timeout`` wall seconds (a hung task, or an overrun longer than
the timeout) the watchdog's own timer thread raises ``IRQ_WATCHDOG`` on the
interrupt controller; the firmware's handler forces the safe state
(emergency shutdown output latched, fault raised) even while the control
task is still stuck. ``kick()`` performs the same test synchronously, so an
overrun is also caught where no timer thread runs (a fake wall clock in
tests). Time spent outside the section (the super-loop waiting for the
plant's frames, which has its own bounded timeouts) is not supervised.

Once tripped, the watchdog stays tripped (latched) until ``reset()``.
"""
from __future__ import annotations

import math
import threading

from .clock import Clock
from .pic import IRQ_WATCHDOG, InterruptController


class Watchdog:
    __slots__ = ("clock", "pic", "timeout", "tripped", "trips", "_last_kick",
                 "_armed", "_thread", "_stop", "_lock", "last_gap", "_in_task")

    def __init__(self, clock: Clock, pic: InterruptController, timeout: float) -> None:
        if not (math.isfinite(timeout) and timeout > 0.0):
            raise ValueError(f"watchdog timeout: must be a finite number > 0 s, got {timeout!r}")
        self.clock = clock
        self.pic = pic
        self.timeout = float(timeout)
        self.tripped = False
        self.trips = 0
        self.last_gap = 0.0
        self._last_kick = 0.0
        self._armed = False
        self._in_task = False
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()

    def start(self, thread: bool = True) -> None:
        """Arm the watchdog; with ``thread`` also start its timer thread."""
        self._last_kick = self.clock.wall()
        self._armed = True
        if thread and self._thread is None:
            self._thread = threading.Thread(target=self._run, name="watchdog", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        self._armed = False
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    def begin(self) -> None:
        """Open the supervised section (start of the control task)."""
        self._last_kick = self.clock.wall()
        self._in_task = True

    def kick(self) -> bool:
        """Close the section (end of the control task); trips if it overran.

        Returns True when the watchdog is (now or already) tripped."""
        now = self.clock.wall()
        self._in_task = False
        self.last_gap = now - self._last_kick
        self._last_kick = now
        if self._armed and self.last_gap > self.timeout:
            self._trip()
        return self.tripped

    def reset(self) -> None:
        """Clear the latched trip (operator reset)."""
        with self._lock:
            self.tripped = False
            self.last_gap = 0.0
            self._last_kick = self.clock.wall()

    def _trip(self) -> None:
        with self._lock:
            if self.tripped:
                return
            self.tripped = True
            self.trips += 1
        self.pic.request(IRQ_WATCHDOG, self.trips)

    def _run(self) -> None:
        period = self.timeout / 4.0
        while not self._stop.wait(period):
            if self._armed and self._in_task and not self.tripped \
                    and self.clock.wall() - self._last_kick > self.timeout:
                self._trip()
