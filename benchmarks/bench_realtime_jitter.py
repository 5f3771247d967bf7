"""Realtime period jitter of the firmware with the plant running, T = 10 ms.

`governor-fw run --mode realtime --period 0.01` and `hil-plant node` as two
processes over udp_multicast in a private namespace (created here), for
--duration s of wall time (default 60). The figures are the firmware's own
PIT statistics (wake-up lateness against the absolute deadline k*T, missed
cycles, control-task overruns) printed by `governor-fw run` at exit; the
plant side is checked for ticks without fresh outputs. Goal: p99 <= 0.5 ms,
no missed cycle.

    .venv/bin/python benchmarks/bench_realtime_jitter.py [--duration 60] [--repeat 1]
"""
from __future__ import annotations

import argparse
import re
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests.support.loop_harness import run_loop  # noqa: E402
from tests.support.node_harness import write_scenario  # noqa: E402

PLANT = ROOT / "configs" / "plants" / "francis_medium_head.toml"
LINE = re.compile(r"jitter p50 (?P<p50>\d+) us p99 (?P<p99>\d+) us max (?P<max>\d+) us, "
                  r"missed (?P<missed>\d+), overruns (?P<overruns>\d+)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=60.0, help="s of wall time per run (>= 60 for the goal)")
    ap.add_argument("--period", type=float, default=0.01)
    ap.add_argument("--repeat", type=int, default=1, help="runs (medians over runs)")
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench_rt_jitter_") as tmp:
        tmp = Path(tmp)
        scen = write_scenario(tmp / "rt.toml", PLANT, args.duration, [{"t": 0.5, "action": "start"},
                                                                       {"t": args.duration / 2, "action": "stop"}],
                              period=args.period)
        for i in range(args.repeat):
            run = run_loop(tmp / f"r{i}", scen, mode="realtime", duration=args.duration, period=args.period,
                           trace=True, log=False, timeout=args.duration + 120)
            m = LINE.search(run.fw_err)
            if run.fw_rc != 0 or m is None:
                print(f"run failed: firmware {run.fw_rc}, node {run.node_rc}\n{run.fw_err}\n{run.node_err}",
                      file=sys.stderr)
                return 1
            s = run.stats()
            figures = {k: int(v) for k, v in m.groupdict().items()}
            figures["plant_ticks_without_outputs"] = s["rpdo1_missing"]
            figures["plant_sync_missed"] = s["sync_missed"]
            runs.append(figures)
    med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    print(f"realtime PIT, T = {args.period * 1e3:.0f} ms, {args.duration:.0f} s x {args.repeat} run(s), "
          f"firmware + plant over udp_multicast")
    print(f"  wake-up jitter  median p50 {med['p50']:6.0f} us   p99 {med['p99']:6.0f} us   max {med['max']:6.0f} us")
    print(f"  missed cycles   {med['missed']:.0f}   overruns {med['overruns']:.0f}   "
          f"plant: ticks without fresh outputs {med['plant_ticks_without_outputs']:.0f}, "
          f"SYNC missed {med['plant_sync_missed']:.0f}")
    ok = med["p99"] <= 500 and med["missed"] == 0
    print(f"  goal p99 <= 500 us and no missed cycle: {'met' if ok else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
