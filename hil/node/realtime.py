"""Realtime hardening and wake-up timing of the plant node (``hil-plant node --mode realtime``).

The node is a SYNC consumer: its cycle starts when SYNC(k) reaches its receive thread. Each step
below is optional where the system refuses it and reported (the exit summary's "timing", which
the bench copies into run.json): ``SCHED_FIFO`` at ``--rt-priority N`` (set before the receive
thread starts, which inherits it), ``mlockall``, CPU affinity ``--cpu N``, and the garbage
collector frozen once the node is built and kept out of the cycle.

Wake-up lateness: the arrival of SYNC(k) against the node's own grid k*T + c, with c the
earliest arrival offset of the run (what the bus and both processes can do at best), so it
includes the firmware's own lateness; a SYNC later than ``--late-limit`` is a late cycle, and
SYNCs that never came (the firmware skipped the tick, or the bus lost it) are missed cycles.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os

import numpy as np

TIMING_DEPTH = 1 << 16   # arrivals kept for the percentiles (ring)


def harden(priority: int, cpu: int | None) -> dict[str, str]:
    """{step: "ok ..." | "refused: why" | "not asked"}; a refusal never raises."""
    report: dict[str, str] = {}
    if priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            report["sched_fifo"] = f"ok, priority {priority}"
        except (OSError, ValueError) as exc:
            report["sched_fifo"] = f"refused: {getattr(exc, 'strerror', None) or exc}"
    else:
        report["sched_fifo"] = "not asked (--rt-priority 0)"
    libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
    report["mlockall"] = "ok" if libc.mlockall(1 | 2) == 0 else f"refused: {os.strerror(ctypes.get_errno())}"
    if cpu is None:
        report["cpu_affinity"] = "not asked"
    else:
        try:
            os.sched_setaffinity(0, {cpu})
            report["cpu_affinity"] = f"ok, cpu {cpu}"
        except (OSError, ValueError) as exc:
            report["cpu_affinity"] = f"refused: {getattr(exc, 'strerror', None) or exc}"
    gc.collect()
    gc.freeze()
    gc.disable()
    report["gc"] = f"frozen after start ({gc.get_freeze_count()} objects), collector off"
    return report


class SyncTiming:
    """Arrival offsets of SYNC(k) (wall s - k*T) in a fixed ring; percentiles at exit."""

    __slots__ = ("period", "late_limit", "offsets", "n", "best", "late")

    def __init__(self, period: float, late_limit: float) -> None:
        self.period = period
        self.late_limit = late_limit
        self.offsets = np.zeros(TIMING_DEPTH)
        self.n = 0
        self.best = float("inf")   # earliest offset so far (the grid's origin c)
        self.late = 0

    def arrived(self, k: int, wall: float) -> None:
        x = wall - k * self.period
        self.offsets[self.n % TIMING_DEPTH] = x
        self.n += 1
        if x < self.best:
            self.best = x
        elif x - self.best > self.late_limit:
            self.late += 1     # judged against the origin known so far

    def record(self, missed: int, report: dict[str, str] | None) -> dict:
        """run.json "timing.plant": lateness p50 / p99 / max (us), missed and late cycles."""
        out: dict = {"mode": "realtime", "syncs": self.n, "missed_cycles": missed, "late_cycles": self.late,
                     "late_limit_us": round(self.late_limit * 1e6, 1)}
        m = min(self.n, TIMING_DEPTH)
        if m:
            lat = self.offsets[:m] - self.best
            out.update({"lateness_p50_us": round(float(np.percentile(lat, 50)) * 1e6, 1),
                        "lateness_p99_us": round(float(np.percentile(lat, 99)) * 1e6, 1),
                        "lateness_max_us": round(float(lat.max()) * 1e6, 1)})
        if report is not None:
            out["realtime"] = report
            out["gc_objects_at_exit"] = sum(gc.get_count())
        return out
