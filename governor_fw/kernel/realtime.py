"""Realtime hardening of the firmware process (``governor-fw run --mode realtime``): what an RTOS
gives an MCU for free, asked of Linux step by step, each step optional where the system
refuses it and reported (``governor-fw run`` prints the report at boot and in its exit summary;
the bench copies it into run.json).

* ``SCHED_FIFO`` at ``priority`` (``--rt-priority N``, 1..99): set before the receive ISR and
  watchdog threads start, which inherit it (Linux: a new thread takes its creator's policy);
* ``mlockall(MCL_CURRENT | MCL_FUTURE)``: no page fault on the periodic path;
* CPU affinity (``--cpu N``): firmware and plant on different cores where there are two;
* the garbage collector frozen after boot (``gc.freeze()``: everything built at boot leaves the
  collector's generations) and disabled, so that no collection runs inside a tick; the tick
  allocates nothing that lives on, and ``gc_objects`` in the exit report shows what did.

Absolute deadlines with a short busy-wait tail are the PIT's (pit.py ``SPIN_TAIL_S``).
"""
from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os

MCL_CURRENT = 1
MCL_FUTURE = 2


def _mlockall() -> str:
    libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        return f"refused: {os.strerror(ctypes.get_errno())}"
    return "ok"


def harden(priority: int, cpu: int | None, lock_memory: bool = True) -> dict[str, str]:
    """Apply the steps (module doc) to the calling thread / process; {step: "ok ..." or
    "refused: why" or "not asked"}. Never raises for a refusal (a refused step is reported)."""
    report: dict[str, str] = {}
    if priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            report["sched_fifo"] = f"ok, priority {priority}"
        except (OSError, ValueError) as exc:
            report["sched_fifo"] = f"refused: {getattr(exc, 'strerror', None) or exc}"
    else:
        report["sched_fifo"] = "not asked (--rt-priority 0)"
    report["mlockall"] = _mlockall() if lock_memory else "not asked"
    if cpu is not None:
        try:
            os.sched_setaffinity(0, {cpu})
            report["cpu_affinity"] = f"ok, cpu {cpu}"
        except (OSError, ValueError) as exc:
            report["cpu_affinity"] = f"refused: {getattr(exc, 'strerror', None) or exc}"
    else:
        report["cpu_affinity"] = "not asked"
    return report


def freeze_gc(report: dict[str, str]) -> None:
    """After boot: collect once, move every object to the permanent generation, stop the
    automatic collector (the tick must not pay for a collection)."""
    gc.collect()
    gc.freeze()
    gc.disable()
    report["gc"] = f"frozen after boot ({gc.get_freeze_count()} objects), collector off"


def gc_objects() -> int:
    """Objects the collector tracks outside the frozen set (grows if the loop leaks cycles)."""
    return sum(gc.get_count())


def summary(report: dict[str, str]) -> str:
    """One line: 'sched_fifo ok, priority 80; mlockall ok; ...'."""
    return "; ".join(f"{k} {v}" for k, v in report.items())
