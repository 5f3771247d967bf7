"""Independent watchdog timer (WDT).

A task watchdog: the control task opens its supervised section with
``begin()`` and kicks with ``kick()`` when it is done. If the section lasts
longer than ``timeout`` wall seconds (a hung task, or an overrun longer than
the timeout) the watchdog's own timer thread raises ``IRQ_WATCHDOG`` on the
interrupt controller; the firmware's handler forces the safe state
(emergency shutdown output latched, fault raised) even while the control
task is still stuck. ``kick()`` performs the same test synchronously, so an
overrun is also caught where no timer thread runs (a fake wall clock in
tests). The firmware supervises two sections per cycle: the control task
(armed when it starts, kicked when it completes) and the super-loop's
background work. Time spent outside them - the PIT waiting for its tick and,
in lockstep, the wait for the plant's frames (judged by the plant timer) - is
not supervised: a slow or paused plant is not a hung task.

Debug freeze (like an MCU's watchdog frozen while the core is halted,
DBG_IWDG_STOP): with its timer thread, the watchdog counts supervised time
in the thread's own wake-ups, each worth at most one poll period
(timeout / 4). A process stopped by SIGSTOP (or not scheduled at all) halts
the thread too: the gap is not counted, so pausing the firmware does not
trip it, while a task that hangs or runs long with the process alive does.
Without a thread the check is the wall-clock gap at ``kick()``.

Once tripped, the watchdog stays tripped (latched) until ``reset()``.
"""
from __future__ import annotations

import math
import threading

from .clock import Clock
from .periodic import PeriodicTimer
from .pic import IRQ_WATCHDOG, InterruptController


class Watchdog:
    __slots__ = ("clock", "pic", "timeout", "tripped", "trips", "_last_kick",
                 "_armed", "_thread", "_stop", "_lock", "last_gap", "_in_task", "_counted",
                 "_last_wake", "_poll")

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
        self._counted = 0.0      # supervised time counted by the timer thread (debug freeze)
        self._last_wake = 0.0
        self._poll = self.timeout / 4.0
        self._thread: PeriodicTimer | None = None
        self._lock = threading.Lock()

    def start(self, thread: bool = True) -> None:
        """Arm the watchdog; with ``thread`` also start its timer thread."""
        self._last_kick = self.clock.wall()
        self._armed = True
        if thread and self._thread is None:
            self._thread = PeriodicTimer(self._poll, self.timer_tick, "watchdog")
            self._thread.start()

    def stop(self) -> None:
        self._armed = False
        if self._thread is not None:
            self._thread.stop()
            self._thread = None

    def begin(self) -> None:
        """Open a supervised section (start of the control task / background)."""
        now = self.clock.wall()
        self._last_kick = now
        with self._lock:
            self._counted = 0.0
            self._last_wake = now
        self._in_task = True

    def kick(self) -> bool:
        """Close the section; trips if it overran.

        Returns True when the watchdog is (now or already) tripped."""
        now = self.clock.wall()
        self._in_task = False
        if self._thread is not None:
            with self._lock:     # counted time + the part since the thread's last wake-up
                self.last_gap = self._counted + min(now - self._last_wake, self._poll)
        else:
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

    def timer_tick(self) -> None:
        """One wake-up of the watchdog's timer (its thread calls it every timeout / 4 wall s; on
        an MCU, the watchdog timer's own interrupt): counts the supervised time, trips on excess."""
        now = self.clock.wall()
        with self._lock:
            if self._in_task:
                self._counted += min(now - self._last_wake, self._poll)   # a halted process: not counted
            self._last_wake = now
            over = self._in_task and self._counted > self.timeout
        if self._armed and over and not self.tripped:
            self._trip()
