"""Programmable interval timer (PIT, 可编程间隔定时器): the scan clock.

Two clocks drive the same firmware:

* ``LOCKSTEP``: tick k+1 fires as soon as cycle k is complete (the super-loop
  calls ``wait_tick()`` only after the inputs of tick k were used and the
  outputs sent). With ``speedup`` > 0 the ticks are additionally paced at
  absolute wall deadlines t0 + k*T/speedup (no drift); ``speedup = 0`` runs
  as fast as the plant answers. Simulated time is k*T whatever the pace, so
  results do not depend on the speed-up.
* ``REALTIME``: tick k fires at the absolute wall deadline t0 + k*T. A tick
  whose deadline passed by a whole period or more is skipped (``missed``
  cycles) so that k*T keeps tracking wall time. The wait sleeps to ``spin_tail`` s before
  the deadline and busy-waits the rest (a sleeping thread's wake-up costs tens to hundreds of
  us; the firmware sets the tail in realtime, kernel/realtime.py). A wake-up later than
  ``late_limit`` is a late cycle. Wake-up lateness (jitter)
  and control-task execution time are recorded in preallocated rings for the
  p50 / p99 / max statistics; an execution time above T is an overrun.

The PIT knows ticks only: the wait for a tick's inputs is the input side's
(governor_fw/hal/input_wait.py).
"""
from __future__ import annotations

import math
import threading

import numpy as np

from .clock import Clock

LOCKSTEP = 0
REALTIME = 1
MODE_NAMES = {"lockstep": LOCKSTEP, "realtime": REALTIME}

STATS_DEPTH = 1 << 16   # samples kept for the percentiles (ring)
SPIN_TAIL_S = 200e-6    # s: busy-wait before a realtime deadline (firmware default)


class TimingStats:
    """Jitter and execution-time samples (s) in fixed rings, plus counters."""

    __slots__ = ("jitter", "exec_time", "n", "missed", "overruns", "late", "max_jitter", "max_exec")

    def __init__(self, depth: int = STATS_DEPTH) -> None:
        self.jitter = np.zeros(depth)
        self.exec_time = np.zeros(depth)
        self.n = 0
        self.missed = 0
        self.overruns = 0
        self.late = 0           # wake-ups later than the PIT's late_limit
        self.max_jitter = 0.0
        self.max_exec = 0.0

    def summary(self) -> dict:
        """p50 / p99 / max of wake-up jitter and execution time (s), counters."""
        m = min(self.n, self.jitter.shape[0])
        out = {"ticks": self.n, "missed_cycles": self.missed, "late_cycles": self.late, "overruns": self.overruns,
               "jitter_max": self.max_jitter, "exec_max": self.max_exec}
        if m:
            j = self.jitter[:m]
            e = self.exec_time[:m]
            out["jitter_p50"] = float(np.percentile(j, 50))
            out["jitter_p99"] = float(np.percentile(j, 99))
            out["exec_p50"] = float(np.percentile(e, 50))
            out["exec_p99"] = float(np.percentile(e, 99))
        return out


class IntervalTimer:
    """The PIT. ``wait_tick()`` blocks until tick k is due and returns k."""

    __slots__ = ("clock", "mode", "speedup", "stats", "_t0", "_started", "_next",
                 "_fire_wall", "_stop", "_slot", "spin_tail", "late_limit")

    def __init__(self, clock: Clock, mode: int = LOCKSTEP, speedup: float = 0.0) -> None:
        if mode not in (LOCKSTEP, REALTIME):
            raise ValueError(f"PIT mode: must be lockstep or realtime, got {mode!r}")
        if not (math.isfinite(speedup) and speedup >= 0.0):
            raise ValueError(f"speedup: must be a finite number >= 0, got {speedup!r}")
        self.clock = clock
        self.mode = mode
        self.speedup = float(speedup)
        self.stats = TimingStats()
        self._t0 = 0.0
        self._started = False
        self._next = 0          # tick that fires next
        self._fire_wall = 0.0   # wall time at which the current tick fired
        self._stop = threading.Event()
        self._slot = 0
        self.spin_tail = 0.0          # s of busy-wait before a deadline (0: sleep all the way)
        self.late_limit = math.inf    # s: a later wake-up counts in stats.late

    def start(self, first_tick: int = 0) -> None:
        self._next = first_tick
        self._t0 = self.clock.wall() - self._interval() * first_tick
        self._started = True

    def stop(self) -> None:
        """Wake a wait_tick() in progress (signal handler, shutdown)."""
        self._stop.set()

    @property
    def stopped(self) -> bool:
        return self._stop.is_set()

    def idle(self, seconds: float) -> bool:
        """Wait ``seconds`` of wall time between ticks (a lockstep hold, kernel/hold.py); False
        when stop() cut it short."""
        return not self._stop.wait(seconds)

    @property
    def fired_at(self) -> float:
        """Wall time (s) at which the current tick fired (the realtime input window counts from it)."""
        return self._fire_wall

    def _interval(self) -> float:
        """Wall seconds per tick: T in realtime, T/speedup when paced, 0 otherwise."""
        if self.mode == REALTIME:
            return self.clock.period
        return self.clock.period / self.speedup if self.speedup > 0.0 else 0.0

    def deadline(self, tick: int) -> float:
        """Absolute wall deadline of ``tick`` (t0 + tick * interval)."""
        return self._t0 + tick * self._interval()

    def wait_tick(self) -> int:
        """Block until the next tick is due; set clock.tick and return it (-1 if stopped)."""
        if not self._started:
            self.start(self.clock.tick)
        interval = self._interval()
        k = self._next
        if interval > 0.0:
            now = self.clock.wall()
            if self.mode == REALTIME and now - self.deadline(k) >= interval:
                skip = int((now - self.deadline(k)) / interval)
                self.stats.missed += skip
                k += skip
            due = self.deadline(k)
            tail = self.spin_tail
            while now < due:
                if due - now > tail:
                    if self._stop.wait(due - now - tail):
                        return -1
                elif self._stop.is_set():
                    return -1
                now = self.clock.wall()
            late = now - due
        else:
            if self._stop.is_set():
                return -1
            now = self.clock.wall()
            late = 0.0
        self._fire_wall = now
        st = self.stats
        st.jitter[self._slot] = late
        if late > st.max_jitter:
            st.max_jitter = late
        if late > self.late_limit:
            st.late += 1
        self.clock.tick = k
        self._next = k + 1
        return k

    def cycle_done(self) -> float:
        """Mark the end of the current cycle; returns its execution time (wall s)."""
        st = self.stats
        dt = self.clock.wall() - self._fire_wall
        st.exec_time[self._slot] = dt
        if dt > st.max_exec:
            st.max_exec = dt
        if self.mode == REALTIME and dt > self.clock.period:
            st.overruns += 1
        st.n += 1
        self._slot = (self._slot + 1) % st.jitter.shape[0]
        return dt
