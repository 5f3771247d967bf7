"""Where each lockstep tick's wall time goes, across both processes (medians per tick).

One two-process lockstep run over udp_multicast (private namespace, T = 20 ms, the nonlinear
Francis plant from standstill, no trace, no log), each process under the time-stamp probe of
tests/support/tick_probe.py (CLOCK_MONOTONIC, one clock for both processes). The tick from
SYNC(k) to SYNC(k+1), as the firmware sends them, is split into the steps the two processes
take in turn:

* ``SYNC hand-off``: firmware sends SYNC(k) -> the node's SYNC handler starts (wake-up of the
  node's receive thread, and whatever it handles first: its own echoes, RPDOs);
* ``node: plant + TPDOs``: SYNC(k) handled -> TPDO1..4 of k sent (integration, sampling, encode, send);
* ``TPDO hand-off``: the node's last TPDO sent -> the firmware has the whole set of k;
* ``firmware: control task``: latch -> RPDO1/2 of k sent;
* ``firmware: to SYNC(k+1)``: RPDO2 of k sent -> SYNC(k+1) sent (with SYNC sent ahead of the
  background, only the input drain; otherwise the background work too);

and the time each process spends per tick inside the bus's receive (``_recv_internal``: frames,
udp_multicast's echoes of its own frames included / empty polls) and send.
The probe's wrappers cost a few us per tick; ticks/s here are below bench_loop_udp.py's.

    .venv/bin/python benchmarks/bench_loop_profile.py [--ticks 3000] [--bus SPEC] [--rx-spin N]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from tests.support.loop_harness import run_loop  # noqa: E402
from tests.support.node_harness import write_scenario  # noqa: E402

PLANT = ROOT / "configs" / "plants" / "francis_medium_head.toml"
PROBE = str(ROOT / "tests" / "support" / "tick_probe.py")


def _us(x) -> str:
    return f"{np.median(x) / 1e3:8.1f} us" if len(x) else "     - us"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=3000)
    ap.add_argument("--bus", default="udp_multicast")
    ap.add_argument("--rx-spin", type=int, default=None, help="--rx-spin of both processes (default: theirs)")
    args = ap.parse_args()
    period = 0.02
    extra = () if args.rx_spin is None else ("--rx-spin", str(args.rx_spin))
    with tempfile.TemporaryDirectory(prefix="bench_loop_profile_") as tmp:
        tmp = Path(tmp)
        scen = write_scenario(tmp / "startup.toml", PLANT, args.ticks * period, [{"t": 0.5, "action": "start"}])
        fw_out, node_out = tmp / "fw.npz", tmp / "node.npz"
        run = run_loop(tmp / "run", scen, duration=args.ticks * period, period=period, bus=args.bus,
                       trace=False, log=False, timeout=600, fw_args=extra, node_args=extra,
                       fw_cmd=(sys.executable, PROBE, str(fw_out), "fw"),
                       node_cmd=(sys.executable, PROBE, str(node_out), "node"))
        if run.fw_rc != 0 or run.node_rc != 0:
            print(f"run failed: firmware {run.fw_rc}, node {run.node_rc}\n{run.fw_err}\n{run.node_err}",
                  file=sys.stderr)
            return 1
        fw, node = dict(np.load(fw_out)), dict(np.load(node_out))
    n = min(args.ticks, len(fw["sync_sent"]))
    ks = np.arange(10, n - 1)                # steady ticks: not the first ones, not the last
    f = {k: v[ks] for k, v in fw.items() if k != "last"}
    d = {k: v[ks] for k, v in node.items() if k != "last"}
    tick = fw["sync_sent"][ks + 1] - f["sync_sent"]
    steps = (("SYNC hand-off", d["sync_in"] - f["sync_sent"]),
             ("node: plant + TPDOs", d["tpdo_sent"] - d["sync_in"]),
             ("TPDO hand-off", f["inputs_in"] - d["tpdo_sent"]),
             ("firmware: control task", f["outputs_sent"] - f["control_begin"]),
             ("firmware: to SYNC(k+1)", fw["sync_sent"][ks + 1] - f["outputs_sent"]))
    load = os.getloadavg()
    print(f"lockstep tick profile over {args.bus}, 2 processes, T = 20 ms, nonlinear plant, {n} ticks, "
          f"load average {load[0]:.2f}")
    print(f"  tick (SYNC to SYNC)        median {_us(tick)}  ({1e9 / np.median(tick):.0f} ticks/s under the probe)")
    for name, x in steps:
        print(f"  {name:26s} median {_us(x)}")
    print(f"  firmware: background       median {_us(f['background_end'] - f['background_begin'])}"
          f"  (overlaps the node's work when SYNC(k+1) went out first)")
    print(f"  node: SYNC handler total   median {_us(d['sync_done'] - d['sync_in'])}  (TPDOs, then the trace row)")
    for who, s in (("firmware", f), ("node", d)):
        print(f"  {who:8s} bus per tick: recv {np.median(s['recv_frames']):.0f} frames in {_us(s['recv_frame_ns'])}, "
              f"{np.median(s['recv_none']):.0f} empty in {_us(s['recv_none_ns'])}; "
              f"send {np.median(s['sends']):.0f} in {_us(s['send_ns'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
