"""Median time per control-period step (T = 0.02 s) of the plant models.

Goals: linear model <= 10 us, nonlinear model with elastic penstock <= 100 us
(the lockstep loop aims at >= 5000 ticks/s). Prints one line per model.
Run: .venv/bin/python benchmarks/bench_plant.py
"""
from __future__ import annotations

import math
import statistics
import time
from pathlib import Path

from hil.plant import load_plant

ROOT = Path(__file__).resolve().parents[1]
T = 0.02
CASES = [
    ("linear (textbook_linear)", "textbook_linear.toml", 10.0),
    ("nonlinear rigid (francis_medium_head)", "francis_medium_head.toml", None),
    ("nonlinear elastic (high_head_elastic)", "high_head_elastic.toml", 100.0),
    ("nonlinear Kaplan (kaplan_low_head)", "kaplan_low_head.toml", None),
]


def bench(file, batches=31, per_batch=500):
    p = load_plant(ROOT / "configs/plants" / file)
    p.reset({"gate": 0.6} if p.kind == "nonlinear" else "operating_point")
    load = p.state.load
    # a governed-looking input: gate command wanders, load steps now and then
    k = 0
    meds = []
    meas = []
    for _ in range(batches):
        inputs = [{"gate_cmd": 0.6 + 0.05 * math.sin(0.01 * (k + i)), "load": load + (0.02 if (k + i) % 2000 > 1000 else 0.0)}
                  for i in range(per_batch)]
        t0 = time.perf_counter()
        for inp in inputs:
            st = p.step(T, inp)
        t1 = time.perf_counter()
        for _ in range(per_batch):
            p.measure(st)
        t2 = time.perf_counter()
        k += per_batch
        meds.append((t1 - t0) / per_batch * 1e6)
        meas.append((t2 - t1) / per_batch * 1e6)
    return statistics.median(meds), statistics.median(meas)


def main() -> int:
    for name, file, goal in CASES:
        step_us, meas_us = bench(file)
        g = f" (goal <= {goal:.0f} us: {'ok' if step_us <= goal else 'MISSED'})" if goal else ""
        print(f"{name:42s} step {step_us:7.2f} us median{g}; measure {meas_us:5.2f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
