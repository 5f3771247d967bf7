"""The firmware's only clock.

Simulated time is t = k * T in both PIT modes (lockstep and realtime): the
control law and the trace never see wall time. Wall time is read here and
only here (``wall()``, ``wall_epoch()``), for the PIT deadlines, the input
window, the watchdog and log timestamps; the source is injectable so that
kernel tests can drive a fake wall clock.
"""
from __future__ import annotations

import math
import time


class Clock:
    """Tick counter k (uint32 on the bus) and the control period T (s)."""

    __slots__ = ("period", "tick", "_wall", "_epoch", "log_epoch")

    def __init__(self, period: float, wall=time.perf_counter, epoch=time.time) -> None:
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0.0):
            raise ValueError(f"control period: must be a finite number > 0 s, got {period!r}")
        self.period = float(period)
        self.tick = 0
        self._wall = wall
        self._epoch = epoch
        # bus-log time base: None = wall time (realtime); else the run's epoch (Unix s) to
        # which simulated time is added (lockstep: the log reads like the run, at any speed)
        self.log_epoch: float | None = None

    def now(self) -> float:
        """Simulated time t = k * T, s."""
        return self.tick * self.period

    def time_of(self, tick: int) -> float:
        """Simulated time of tick ``tick``, s."""
        return tick * self.period

    def wall(self) -> float:
        """Monotonic wall time, s (kernel-internal: deadlines, windows, watchdog)."""
        return self._wall()

    def wall_epoch(self) -> float:
        """Wall time since the Unix epoch, s (only for bus-log timestamps)."""
        return self._epoch()

    def log_time(self) -> float:
        """Time stamp of a bus-log record, s since the Unix epoch: ``log_epoch`` + t when a
        run epoch is set (lockstep), else wall time."""
        if self.log_epoch is None:
            return self._epoch()
        return self.log_epoch + self.tick * self.period


class SoftTimer:
    """Software timer on the kernel's wall clock (heartbeat consumer, plant
    timeout). ``restart()`` may be called from an ISR; ``expired()`` from
    the control task. Not started = never expires."""

    __slots__ = ("clock", "timeout", "_start", "running")

    def __init__(self, clock: Clock, timeout: float) -> None:
        if not (math.isfinite(timeout) and timeout >= 0.0):
            raise ValueError(f"timer timeout: must be a finite number >= 0 s, got {timeout!r}")
        self.clock = clock
        self.timeout = float(timeout)
        self._start = 0.0
        self.running = False

    def restart(self) -> None:
        self._start = self.clock.wall()
        self.running = True

    def stop(self) -> None:
        self.running = False

    def expired(self) -> bool:
        """True when running, timeout > 0 and more than timeout s since restart()."""
        return self.running and self.timeout > 0.0 and self.clock.wall() - self._start > self.timeout

    def elapsed(self) -> float:
        return self.clock.wall() - self._start if self.running else 0.0
