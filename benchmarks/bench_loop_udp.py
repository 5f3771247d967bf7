"""Lockstep throughput of the two-process closed loop over udp_multicast.

`governor-fw run --mode lockstep --speedup 0` and `hil-plant node` as two
processes in a private network namespace (created here), T = 20 ms, the
nonlinear Francis plant starting up from standstill. The figure is ticks per
second of wall time between the node's first and last SYNC (from the node's
--stats JSON, so process start-up is not counted). Each configuration runs
--repeat times; medians are printed. Goal: >= 5,000 ticks/s by default (no
options). Side by side, in the same run: the loop with the receive spin off on
both sides (``--rx-spin 0``: block in the socket at once; the default spins
adaptively, see ``governor-fw run --help``), and the bus's own floor: the same
frames per tick between two processes with no firmware and no plant behind
them (tests/support/bus_floor.py). The load average is printed with the figures.

    .venv/bin/python benchmarks/bench_loop_udp.py [--ticks 4000] [--repeat 3] [--bus SPEC]

``--bus socketcan:vcan0`` runs the same loop on a kernel vcan (benchmarks/vcan_vm_loop.py
does that in the vcan VM, against udp_multicast in the same VM).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests.support.loop_harness import run_loop  # noqa: E402
from hil import netns  # noqa: E402
from tests.support.node_harness import write_scenario  # noqa: E402

PLANT = ROOT / "configs" / "plants" / "francis_medium_head.toml"
GOAL = 5000.0


class IncompleteRun(RuntimeError):
    """A benchmark run that failed or lost ticks; `rate` is its ticks/s when the node saw SYNCs at all,
    `short` says what went wrong in a few words."""

    def __init__(self, message: str, short: str, rate: float | None = None) -> None:
        super().__init__(message)
        self.short = short
        self.rate = rate


def loop_rate(run_dir: Path, scenario: Path, ticks: int, *, bus: str = "udp_multicast", period: float = 0.02,
              record: bool = False, extra: tuple = (), node_extra: tuple = (), timeout: float = 600) -> float:
    """Ticks/s of one lockstep run of `ticks` ticks over `bus`, between the node's first and last SYNC.
    `extra`: options for both processes, `node_extra`: for the node only."""
    run = run_loop(run_dir, scenario, duration=ticks * period, period=period, bus=bus, trace=record, log=record,
                   timeout=timeout, fw_args=extra, node_args=extra + node_extra)
    if run.fw_rc != 0 or run.node_rc != 0:
        raise IncompleteRun(f"run failed: firmware {run.fw_rc}, node {run.node_rc}\n{run.fw_err}\n{run.node_err}",
                            f"firmware exit {run.fw_rc}, node exit {run.node_rc}")
    s = run.stats()
    rate = (s["sync_received"] - 1) / s["sync_wall_span"] if s.get("sync_wall_span") else None
    if s["sync_received"] != ticks or s["rpdo1_missing"]:
        short = f"{ticks - s['sync_received']} of {ticks} SYNCs and {s['rpdo1_missing']} RPDO1s missing"
        raise IncompleteRun(f"incomplete run: {short}: {s}", short, rate)
    return rate


def bus_floor(ticks: int, bus: str = "udp_multicast") -> float:
    """Ticks/s of the bare frame exchange of a tick between two processes (tests/support/bus_floor.py)."""
    script = [sys.executable, str(ROOT / "tests" / "support" / "bus_floor.py")]
    ns_ctx = netns.Namespace() if netns.needs_namespace(bus) else None
    ns = ns_ctx.open() if ns_ctx else None
    spawn = ns.popen if ns else subprocess.Popen
    try:
        node = spawn([*script, "node", bus, str(ticks)], stdout=subprocess.DEVNULL)
        master = spawn([*script, "master", bus, str(ticks)], stdout=subprocess.PIPE, text=True)
        out, _ = master.communicate(timeout=300)
        node.wait(60)
        if master.returncode != 0:
            raise IncompleteRun("bus floor failed", f"bus floor exit {master.returncode}")
        return float(out.strip())
    finally:
        if ns_ctx:
            ns_ctx.close()


def startup_scenario(tmp: Path, ticks: int, period: float = 0.02) -> Path:
    return write_scenario(tmp / "startup.toml", PLANT, ticks * period, [{"t": 0.5, "action": "start"}])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=4000, help="ticks per run (T = 20 ms)")
    ap.add_argument("--repeat", type=int, default=3, help="runs per configuration (median)")
    ap.add_argument("--bus", default="udp_multicast",
                    help="bus spec of both processes (default udp_multicast; socketcan:vcan0 needs a real vcan0)")
    args = ap.parse_args()
    period = 0.02
    results = {}
    with tempfile.TemporaryDirectory(prefix="bench_loop_udp_") as tmp:
        tmp = Path(tmp)
        scen = startup_scenario(tmp, args.ticks, period)
        nospin = ("--rx-spin", "0")
        configs = (("bare (no trace, no log)", False, ()), ("with traces + BLF logs", True, ()),
                   ("bare, --rx-spin 0", False, nospin), ("traces + BLF, --rx-spin 0", True, nospin))
        results["bus alone (floor)"] = []
        results.update((label, []) for label, _, _ in configs)
        for i in range(args.repeat):          # interleaved: each repeat sees the same load
            try:
                results["bus alone (floor)"].append(bus_floor(args.ticks, args.bus))
                for label, record, extra in configs:
                    results[label].append(loop_rate(tmp / f"{label[:4]}{record}{len(extra)}_{i}", scen, args.ticks,
                                                    bus=args.bus, period=period, record=record, extra=extra))
            except IncompleteRun as exc:
                print(exc, file=sys.stderr)
                return 1
    load = os.getloadavg()
    print(f"lockstep closed loop over {args.bus}, 2 processes, T = 20 ms, nonlinear plant, "
          f"{args.ticks} ticks x {args.repeat} runs, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    floor = statistics.median(results["bus alone (floor)"])
    for label, rates in results.items():
        med = statistics.median(rates)
        goal = "" if label.startswith("bus alone") else \
            f"  {100 * med / floor:3.0f} % of the floor   goal >= {GOAL:.0f}: {'met' if med >= GOAL else 'NOT met'}"
        print(f"  {label:27s} median {med:8.0f} ticks/s  ({med * period:5.1f}x real time)  "
              f"runs: {', '.join(f'{r:.0f}' for r in rates)}{goal}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
