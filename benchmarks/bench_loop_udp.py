"""Lockstep throughput of the two-process closed loop over udp_multicast.

`governor-fw run --mode lockstep --speedup 0` and `hil-plant node` as two
processes in a private network namespace (created here), T = 20 ms, the
nonlinear Francis plant starting up from standstill. The figure is ticks per
second of wall time between the node's first and last SYNC (from the node's
--stats JSON, so process start-up is not counted). Each configuration runs
--repeat times; medians are printed. Goal: >= 5,000 ticks/s. The last two
lines turn on the receive spin on both sides (``--rx-spin 100``: poll before
blocking in the socket), which pays when the loop has two free cores to
itself and costs when loops outnumber cores/2 (see ``governor-fw run --help``).

    .venv/bin/python benchmarks/bench_loop_udp.py [--ticks 4000] [--repeat 3]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests.test_loop_harness import run_loop  # noqa: E402
from tests.test_node_harness import write_scenario  # noqa: E402

PLANT = ROOT / "configs" / "plants" / "francis_medium_head.toml"
GOAL = 5000.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=4000, help="ticks per run (T = 20 ms)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per configuration (median)")
    args = ap.parse_args()
    period = 0.02
    duration = args.ticks * period
    results = {}
    with tempfile.TemporaryDirectory(prefix="bench_loop_udp_") as tmp:
        tmp = Path(tmp)
        scen = write_scenario(tmp / "startup.toml", PLANT, duration, [{"t": 0.5, "action": "start"}])
        spin = ("--rx-spin", "100")
        for label, record, extra in (("bare (no trace, no log)", False, ()),
                                     ("with traces + BLF logs", True, ()),
                                     ("bare, --rx-spin 100", False, spin),
                                     ("traces + BLF, --rx-spin 100", True, spin)):
            rates = []
            for i in range(args.repeat):
                run = run_loop(tmp / f"{label[:4]}{record}{len(extra)}_{i}", scen, duration=duration, period=period,
                               trace=record, log=record, timeout=600, fw_args=extra, node_args=extra)
                if run.fw_rc != 0 or run.node_rc != 0:
                    print(f"run failed: firmware {run.fw_rc}, node {run.node_rc}\n{run.fw_err}\n{run.node_err}",
                          file=sys.stderr)
                    return 1
                s = run.stats()
                if s["sync_received"] != args.ticks or s["rpdo1_missing"]:
                    print(f"incomplete run: {s}", file=sys.stderr)
                    return 1
                rates.append((s["sync_received"] - 1) / s["sync_wall_span"])
            results[label] = rates
    print(f"lockstep closed loop over udp_multicast, 2 processes, T = 20 ms, nonlinear plant, "
          f"{args.ticks} ticks x {args.repeat} runs")
    for label, rates in results.items():
        med = statistics.median(rates)
        print(f"  {label:27s} median {med:8.0f} ticks/s  ({med * period:5.1f}x real time)  "
              f"runs: {', '.join(f'{r:.0f}' for r in rates)}   goal >= {GOAL:.0f}: {'met' if med >= GOAL else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
