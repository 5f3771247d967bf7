"""PID kernel step() cost and allocation, double and Q2.29 fixed point.

    .venv/bin/python benchmarks/bench_pid.py [--repeat N] [--number N]

Prints the median (and min, p90) microseconds per step() call for each form,
measured with timeit over many repeats, and a tracemalloc check of a
steady-state step: bytes held by the kernel source files after n and after
3n steps (tracemalloc snapshots filtered to pid.py / pid_fixed.py; the
growth per step must be 0: nothing is kept, no state grows) and the
transient allocation peak of a single step() call (measuring overhead,
calibrated with a no-op call, subtracted)
(CPython floats come from a free list and never reach the allocator; the
fixed-point kernels' int32 values above 256 are heap ints created and freed
inside the step).  Goal: <= 2 us median per step in CPython 3.11.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import timeit
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from governor_fw.control.pid import IncrementalPID, PositionalPID, PseudoIncrementalPID  # noqa: E402
from governor_fw.control.pid_fixed import (  # noqa: E402
    IncrementalPIDFixed,
    PositionalPIDFixed,
    PseudoIncrementalPIDFixed,
    to_q,
)

GAINS = (2.0, 5.0, 0.5, 0.02)              # Kp, T_I s, T_D s, T s
LIMITS = dict(out_min=0.0, out_max=1.0, rate_max=0.5)
GOAL_US = 2.0


def kernels():
    """(label, kernel, call) with call() doing one steady-state step."""
    e, y = 0.001, 0.5
    eq, yq = to_q(e), to_q(y)
    out = []
    for label, k, args in [
        ("positional  double", PositionalPID(*GAINS, **LIMITS), (e,)),
        ("incremental double", IncrementalPID(*GAINS, **LIMITS), (e,)),
        ("pseudo      double", PseudoIncrementalPID(*GAINS, follow_band=0.05, **LIMITS), (e, y)),
        ("positional  fixed ", PositionalPIDFixed(*GAINS, **LIMITS), (eq,)),
        ("incremental fixed ", IncrementalPIDFixed(*GAINS, **LIMITS), (eq,)),
        ("pseudo      fixed ", PseudoIncrementalPIDFixed(*GAINS, follow_band=0.05, **LIMITS), (eq, yq)),
    ]:
        k.track(y if "double" in label else yq)
        out.append((label, k, args))
    return out


def time_step(k, args, repeat: int, number: int) -> list[float]:
    step = k.step
    if len(args) == 1:
        a = args[0]
        t = timeit.Timer("step(a)", globals={"step": step, "a": a})
    else:
        a, b = args
        t = timeit.Timer("step(a, b)", globals={"step": step, "a": a, "b": b})
    return [x / number * 1e6 for x in t.repeat(repeat=repeat, number=number)]


KERNEL_FILES = [str(Path(__file__).resolve().parents[1] / "governor_fw" / "control" / f)
                for f in ("pid.py", "pid_fixed.py")]


def alloc_check(k, args, n: int = 20000) -> tuple[int, int, int]:
    """(bytes held by kernel code after n steps, after 3n steps, worst single-step peak).

    Held bytes come from tracemalloc snapshots filtered to the kernel source
    files, relative to a snapshot taken in steady state: a step that keeps
    anything grows them with n.  (The fixed kernels' state fields are int
    objects that the step replaces, so a constant few dozen bytes can show;
    growth is what matters.)  The single-step peak is the transient
    allocation of one step() call: tracemalloc peak above the level just
    before the call, worst of 200 steady-state calls, minus the same for a no-op call.
    """
    step = k.step
    for _ in range(1000):
        step(*args)
    filt = [tracemalloc.Filter(True, f) for f in KERNEL_FILES]
    tracemalloc.start()
    try:
        snap0 = tracemalloc.take_snapshot().filter_traces(filt)
        held = []
        for rounds in (1, 2):
            for _ in range(rounds * n):
                step(*args)
            snap = tracemalloc.take_snapshot().filter_traces(filt)
            held.append(sum(d.size_diff for d in snap.compare_to(snap0, "filename")))
        del snap, snap0
        worst = _one_call_peak(step, args) - _one_call_peak(_noop, args)
    finally:
        tracemalloc.stop()
    return held[0], held[1], worst


def _noop(*_args):
    return 0.0


def _one_call_peak(fn, args) -> int:
    """Worst tracemalloc peak of one fn(*args) call over 200 steady-state calls (includes the
    measuring overhead, which the caller subtracts with a no-op function)."""
    worst = 0
    for i in range(300):
        base, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        fn(*args)
        _, peak = tracemalloc.get_traced_memory()
        if i >= 100:          # the first calls refill CPython's float free list after the snapshots
            worst = max(worst, peak - base)
    return worst


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="PID step() benchmark")
    ap.add_argument("--repeat", type=int, default=51, help="timeit repeats (median over these)")
    ap.add_argument("--number", type=int, default=20000, help="step() calls per repeat")
    ns = ap.parse_args(argv)
    print(f"Python {sys.version.split()[0]}; timeit {ns.repeat} repeats x {ns.number} calls; "
          f"goal <= {GOAL_US} us/step")
    print(f"{'kernel':20s} {'median us':>10s} {'min us':>8s} {'p90 us':>8s}  "
          f"{'held B n':>8s} {'held B 3n':>9s} {'growth B/step':>13s} {'1-step peak B':>13s}")
    worst = 0.0
    leaks = 0
    for label, k, args in kernels():
        ts = sorted(time_step(k, args, ns.repeat, ns.number))
        med = statistics.median(ts)
        p90 = ts[min(len(ts) - 1, int(0.9 * len(ts)))]
        n = 20000
        held1, held3, peak = alloc_check(k, args, n)
        growth = (held3 - held1) / (2 * n)
        worst = max(worst, med)
        leaks += held3 != held1
        print(f"{label:20s} {med:10.3f} {ts[0]:8.3f} {p90:8.3f}  {held1:8d} {held3:9d} "
              f"{growth:13.4f} {peak:13d}")
    print(f"worst median {worst:.3f} us/step: {'within' if worst <= GOAL_US else 'ABOVE'} the {GOAL_US} us goal; "
          f"steady-state memory growth: "
          f"{'0 bytes/step for every kernel' if leaks == 0 else f'{leaks} kernel(s) GROW'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
