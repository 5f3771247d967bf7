"""Lockstep throughput over a kernel vcan against udp_multicast, in the vcan VM (`make bench-vcan`).

The two-process loop of benchmarks/bench_loop_udp.py (`governor-fw run --mode
lockstep --speedup 0` + `hil-plant node`, T = 20 ms, the nonlinear Francis plant
starting up; ticks/s between the node's first and last SYNC, bare: no traces, no
BLF logs) runs once over `socketcan:vcan0` and once over `udp_multicast` (private
network namespace) in the same machine: the VM of scripts/vcan_vm.py on a kernel
without CAN, natively where vcan0 exists. Prints both figures, their ratio, the
VM's boot time and the wall times. A run that lost ticks is shown with its figure,
marked INCOMPLETE, and the exit status is 1. Not a bench_*.py: `make bench` does
not boot a VM.

    .venv/bin/python benchmarks/vcan_vm_loop.py [--ticks 500] [--timeout S]
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

BUSES = ("socketcan:vcan0", "udp_multicast")
VM_READY_TIMEOUT = 300.0  # s for either process's start-up in the VM


def _vcan_vm():
    spec = importlib.util.spec_from_file_location("vcan_vm", ROOT / "scripts" / "vcan_vm.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["vcan_vm"] = mod
    spec.loader.exec_module(mod)
    return mod


def inside(ticks: int, out: Path) -> int:
    """The measurement itself (runs where vcan0 is up: in the VM or natively)."""
    from benchmarks.bench_loop_udp import IncompleteRun, loop_rate, startup_scenario
    node_extra: tuple = ()
    if os.environ.get("HIL_IN_VM") == "1":
        # Start-up limits made for a native machine: the harness waits 30 s for the node's first
        # heartbeat (udp_multicast), the node exits 3 when no firmware frame came within 30 s of its
        # start. Under emulation on a busy host the start-up of either process alone took 40-110 s.
        import functools

        import tests.support.loop_harness as harness
        harness.wait_for_heartbeat = functools.partial(harness.wait_for_heartbeat, timeout=VM_READY_TIMEOUT)
        node_extra = ("--exit-after", f"{VM_READY_TIMEOUT:g}")
    results = {}
    with tempfile.TemporaryDirectory(prefix="vcan_vm_loop_") as tmp:
        tmp = Path(tmp)
        scen = startup_scenario(tmp, ticks)
        for bus in BUSES:
            t0 = time.monotonic()
            incomplete = ""
            try:
                rate = loop_rate(tmp / bus.split(":")[0], scen, ticks, bus=bus, node_extra=node_extra,
                                 timeout=1800)
            except IncompleteRun as exc:  # the figure is kept (marked) when the node saw SYNCs at all
                print(f"{bus}: {exc}", file=sys.stderr)
                rate, incomplete = exc.rate, exc.short
            except RuntimeError as exc:  # the harness gave up during start-up (e.g. no node heartbeat in time)
                print(f"{bus}: {exc}", file=sys.stderr)
                rate, incomplete = None, str(exc)
            results[bus] = {"ticks_per_s": rate, "wall_s": time.monotonic() - t0, "incomplete": incomplete}
            shown = f"{rate:8.1f} ticks/s" if rate is not None else "no figure"
            note = f"  INCOMPLETE ({incomplete})" if incomplete else ""
            print(f"  {bus:16s} {shown}  (run wall {results[bus]['wall_s']:.1f} s){note}", flush=True)
    out.write_text(json.dumps({"ticks": ticks, "in_vm": os.environ.get("HIL_IN_VM") == "1", "results": results}))
    return 1 if any(r["incomplete"] for r in results.values()) else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=500, help="ticks per run (T = 20 ms), one run per bus")
    ap.add_argument("--timeout", type=float, default=1500.0, help="s for the whole VM run")
    ap.add_argument("--inside", type=Path, metavar="JSON", help=argparse.SUPPRESS)  # the part that runs on vcan0
    args = ap.parse_args()
    if args.inside:
        return inside(args.ticks, args.inside)
    vcan_vm = _vcan_vm()
    vcan_vm.BUILD_DIR.mkdir(parents=True, exist_ok=True)
    result_file = vcan_vm.BUILD_DIR / f"bench-{os.getpid()}.json"
    python = ROOT / ".venv" / "bin" / "python"
    cmd = [str(python if python.exists() else sys.executable), str(Path(__file__).resolve()),
           "--ticks", str(args.ticks), "--inside", str(result_file)]
    try:
        res = vcan_vm.run(cmd, timeout=args.timeout)
    except vcan_vm.VcanVmError as exc:
        print(f"vcan_vm_loop: error: {exc}", file=sys.stderr)
        return 2
    try:
        data = json.loads(result_file.read_text()) if result_file.exists() else None
    finally:
        result_file.unlink(missing_ok=True)
    if data is None:
        print(f"vcan_vm_loop: no figures: the run ended with exit status {res.code} {res.error}", file=sys.stderr)
        return res.code or 1
    where = f"VM (kernel {res.kernel}, QEMU TCG, 2 vCPUs)" if res.path == "vm" else "native vcan0"
    print(f"lockstep closed loop, 2 processes, T = 20 ms, nonlinear plant, bare, {data['ticks']} ticks, one run "
          f"per bus, in the {where}")
    rates = {}
    for bus in BUSES:
        r = data["results"][bus]
        rates[bus] = r["ticks_per_s"]
        shown = f"{r['ticks_per_s']:8.1f} ticks/s" if r["ticks_per_s"] is not None else "     no figure"
        print(f"  {bus:16s} {shown}   run wall {r['wall_s']:6.1f} s"
              + (f"   INCOMPLETE ({r['incomplete']})" if r["incomplete"] else ""))
    sc, udp = rates[BUSES[0]], rates[BUSES[1]]
    if sc and udp:
        print(f"  ratio socketcan:vcan0 / udp_multicast: {sc / udp:.2f}")
    if res.path == "vm":
        print(f"  VM boot {res.boot_s:.1f} s, in-VM run {res.cmd_s:.1f} s, wall {res.wall_s:.1f} s")
    else:
        print(f"  wall {res.wall_s:.1f} s")
    return res.code


if __name__ == "__main__":
    sys.exit(main())
