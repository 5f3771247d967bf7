"""Benchmark of one whole control-law tick (GovernorLaw.step).

Prints the median time per tick (us) for each regulation structure in grid
power control with the adaptive table and the Kaplan cam on, and in no-load,
plus a tracemalloc check that a steady-state tick allocates nothing.
Goal: <= 50 us per tick in CPython 3.11.

Run: .venv/bin/python benchmarks/bench_law.py
"""

from __future__ import annotations

import statistics
import sys
import timeit
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from governor_fw.control.adaptive import AdaptiveGainTable  # noqa: E402
from governor_fw.control.cam import KaplanCam  # noqa: E402
from governor_fw.control.governor import (  # noqa: E402
    ALGORITHM_NAMES, GovernorConfig, GovernorInputs, GovernorLaw,
)
from governor_fw.control.modes import CONTROL_POWER, MODE_GRID_POWER, MODE_NO_LOAD  # noqa: E402
from tests.support.alloc import traced  # noqa: E402

GOAL_US = 50.0


def make_law(alg: int, grid: bool, extras: bool) -> tuple[GovernorLaw, GovernorInputs]:
    kw = {}
    if extras:
        heads = [0.8, 0.9, 1.0, 1.1, 1.2]
        powers = [0.0, 0.25, 0.5, 0.75, 1.0]
        kp = [[1.5 + 0.1 * i + 0.5 * j for j in range(5)] for i in range(5)]
        ki = [[0.3 + 0.02 * i for _ in range(5)] for i in range(5)]
        kd = [[0.0] * 5 for _ in range(5)]
        kw["adaptive_table"] = AdaptiveGainTable(heads, powers, kp, ki, kd)
        kw["adaptive_enabled"] = True
        kw["cam"] = KaplanCam([0.0, 0.5, 1.0], [0.8, 1.0, 1.2],
                              [[0.0, 0.0, 0.0], [0.4, 0.35, 0.3], [1.0, 0.9, 0.8]])
    law = GovernorLaw(GovernorConfig(algorithm=alg, **kw))
    inp = GovernorInputs(speed=0.0, power_setpoint=0.5, head=1.02)
    inp.start_request = True
    law.step(inp)
    inp.start_request = False
    inp.speed = 1.0
    for _ in range(100):
        inp.gate = law.step(inp).gate_cmd
    if grid:
        inp.control_mode_request = CONTROL_POWER
        inp.breaker_closed = True
        inp.power = 0.5
        for _ in range(200):
            inp.gate = law.step(inp).gate_cmd
        assert law.out.mode == MODE_GRID_POWER, law.out.mode
    else:
        assert law.out.mode == MODE_NO_LOAD, law.out.mode
    # a realistic, slightly moving operating point
    inp.speed = 1.0003
    inp.grid_freq = 1.0003
    return law, inp


def bench(alg: int, grid: bool, extras: bool, n: int = 2000, repeat: int = 15) -> float:
    law, inp = make_law(alg, grid, extras)
    step = law.step
    times = timeit.repeat(lambda: step(inp), number=n, repeat=repeat)
    return statistics.median(times) / n * 1e6


def _noop(inp):
    return inp


def allocations(alg: int | None) -> tuple[int, int]:
    """(bytes retained by governor_fw after 5000 ticks, transient peak bytes
    above the baseline during 5000 ticks).  alg None: an empty function, the
    loop's own baseline."""
    law, inp = make_law(alg or 0, True, True)
    step = law.step if alg is not None else _noop

    def ticks(n):
        for _ in range(n):
            step(inp)

    ticks(500)
    return traced(lambda: ticks(100), lambda: ticks(5000))


def main() -> int:
    print(f"python {sys.version.split()[0]}; one GovernorLaw.step, median of 15 x 2000 ticks")
    worst = 0.0
    for alg, name in enumerate(ALGORITHM_NAMES):
        t_nl = bench(alg, False, False)
        t_grid = bench(alg, True, False)
        t_full = bench(alg, True, True)
        worst = max(worst, t_nl, t_grid, t_full)
        print(f"  {name:<19s} no-load {t_nl:6.1f} us   grid power {t_grid:6.1f} us   "
              f"grid power + adaptive + cam {t_full:6.1f} us")
    ok = worst <= GOAL_US
    print(f"worst median {worst:.1f} us per tick (goal <= {GOAL_US:.0f} us): {'OK' if ok else 'OVER'}")
    alloc_ok = True
    _, loop_peak = allocations(None)
    print(f"  tracemalloc baseline: the measuring loop alone peaks at {loop_peak} bytes")
    for alg, name in enumerate(ALGORITHM_NAMES):
        grown, peak = allocations(alg)
        alloc_ok &= grown <= 0
        print(f"  tracemalloc, 5000 steady ticks, {name:<19s}: {grown:+d} bytes retained by "
              f"governor_fw, transient peak {peak} bytes")
    print(f"steady-state tick allocation: {'none' if alloc_ok else 'ALLOCATES'}")
    return 0 if alloc_ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
