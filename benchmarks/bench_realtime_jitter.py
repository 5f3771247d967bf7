"""Realtime wake-up lateness of the firmware with the plant running, beside the operating system's
own floor measured in the same run, optionally under a CPU hog.

`hil-bench run --mode realtime` (the user's path: both processes hardened, SCHED_FIFO 80, on
different cores, over udp_multicast in a private namespace) on a scenario of --seconds s at
T = 10 ms (the unit at no load, started), while `cyclictest` (Debian rt-tests, SCHED_FIFO 80,
10 ms interval, one thread per core) runs for the same time. With --hog the benchmark starts one
busy process per core at normal priority before both and stops them after. The firmware's
figures are its own PIT statistics (run.json "timing": wake-up lateness against the absolute
deadline k*T, missed cycles), the plant's its SYNC arrivals; the run's verdict says whether the
bench kept time ("invalid" when it did not).

Goal (issue 13): with the hog, p99 <= 200 us and within 2x of cyclictest's p99, 0 missed, over
10 minutes. `--scenario configs/scenarios/default.toml` runs that scenario instead (T = 20 ms,
its own duration) and reports its verdict too.

    .venv/bin/python benchmarks/bench_realtime_jitter.py [--seconds 60] [--hog] [--scenario FILE]

Last line (fixed; parsed outside the suite): ``p50 N us p99 N us max N us missed N``.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PLANT = ROOT / "configs" / "plants" / "francis_medium_head.toml"
PARAMS = ROOT / "configs" / "params" / "default.parm"
CYCLICTEST_PRIORITY = 80
CYCLICTEST_INTERVAL_US = 10000
HISTOGRAM_US = 100000          # cyclictest histogram range; later wake-ups count as overflows

SCENARIO = """[scenario]
name = "realtime_jitter"
description = "realtime jitter benchmark: the unit started at no load, held for {seconds:g} s"
plant = "{plant}"
params = "{params}"
duration = {seconds!r}
period = {period!r}
initial = "no_load"

[[event]]
t = 0.0
action = "start"

[[criterion]]
name = "speed_held"
metric = "max_deviation"
signal = "speed"
from = 1.0
reference = 1.0
unit = "%"
max = 2.0
source = "design value: benchmark (the unit holds its no-load speed)"
"""


def ensure_cyclictest() -> str:
    """The cyclictest binary; installs Debian rt-tests when it is missing (root, apt-get)."""
    found = shutil.which("cyclictest")
    if found:
        return found
    if os.geteuid() == 0 and shutil.which("apt-get"):
        print("cyclictest missing: apt-get install rt-tests", file=sys.stderr)
        subprocess.run(["apt-get", "install", "-y", "--no-install-recommends", "rt-tests"], check=False,
                       stdout=subprocess.DEVNULL)
    found = shutil.which("cyclictest")
    if not found:
        raise SystemExit("cyclictest not found: install Debian rt-tests (apt-get install rt-tests)")
    return found


def start_hog() -> list[subprocess.Popen]:
    """One busy process per core at normal priority (SCHED_OTHER, nice 0)."""
    return [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 1)]


def stop_hog(hog: list[subprocess.Popen]) -> None:
    for p in hog:
        p.kill()
    for p in hog:
        p.wait()


def cyclictest_figures(text: str) -> dict[str, float]:
    """p50 / p99 / max (us) over all threads from cyclictest's histogram output (-h)."""
    counts: dict[int, int] = {}
    maxima = []
    overflows = 0
    for line in text.splitlines():
        if line.startswith("# Max Latencies:"):
            maxima = [int(x) for x in line.split(":")[1].split()]
        elif line.startswith("# Histogram Overflows:"):
            overflows = sum(int(x) for x in line.split(":")[1].split())
        elif line and line[0].isdigit():
            fields = line.split()
            counts[int(fields[0])] = counts.get(int(fields[0]), 0) + sum(int(x) for x in fields[1:])
    total = sum(counts.values()) + overflows

    def pct(q: float) -> float:
        need = q * total
        seen = 0
        for us in sorted(counts):
            seen += counts[us]
            if seen >= need:
                return float(us)
        return float(HISTOGRAM_US)
    return {"p50": pct(0.5), "p99": pct(0.99), "max": float(max(maxima) if maxima else 0), "samples": total}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", "--duration", dest="seconds", type=float, default=60.0,
                    help="s of wall time (600 for the goal; ignored with --scenario, which has its own)")
    ap.add_argument("--hog", action="store_true", help="one busy process per core at normal priority")
    ap.add_argument("--period", type=float, default=0.01, help="control period T of the generated scenario, s")
    ap.add_argument("--scenario", type=Path, default=None, help="run this scenario instead (e.g. the default one)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the run directory here")
    args = ap.parse_args()
    cyclictest = ensure_cyclictest()
    with tempfile.TemporaryDirectory(prefix="bench_rt_jitter_") as tmp:
        tmp = Path(tmp)
        if args.scenario is None:
            scenario = tmp / "realtime_jitter.toml"
            scenario.write_text(SCENARIO.format(seconds=args.seconds, period=args.period, plant=PLANT,
                                                params=PARAMS), encoding="utf-8")
        else:
            scenario = args.scenario.resolve()
        head = tomllib.loads(scenario.read_text(encoding="utf-8"))["scenario"]
        seconds, period = float(head["duration"]), float(head.get("period", 0.02))
        out = args.keep.resolve() if args.keep else tmp / "run"
        load0 = os.getloadavg()
        hog = start_hog() if args.hog else []
        try:
            # cyclictest covers the bench's whole run: its process start-up (~10 s) included
            cyc = subprocess.Popen([cyclictest, "-q", "-m", "-S", "-p", str(CYCLICTEST_PRIORITY),
                                    "-i", str(CYCLICTEST_INTERVAL_US), "-h", str(HISTOGRAM_US),
                                    "-D", f"{int(seconds + 15)}"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   text=True)
            done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "run", str(scenario), "--out", str(out),
                                   "--force", "--mode", "realtime", "--gcs", "none"], cwd=ROOT,
                                  capture_output=True, text=True)
            cyc_out, _ = cyc.communicate(timeout=seconds + 120)
        finally:
            stop_hog(hog)
        load1 = os.getloadavg()
        try:
            info = json.loads((out / "run.json").read_text(encoding="utf-8"))
            metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
            fw = info["timing"]["firmware"]
            plant = info["timing"].get("plant", {})
        except (OSError, KeyError, ValueError) as exc:
            print(f"run failed ({exc}): exit {done.returncode}\n{done.stdout}\n{done.stderr}", file=sys.stderr)
            return 1
    os_floor = cyclictest_figures(cyc_out)
    print(f"realtime loop, {scenario.name}, {seconds:g} s, T = {period * 1000:g} ms, "
          f"{'with' if args.hog else 'without'} the hog ({len(hog)} busy process(es)); "
          f"load average {load0[0]:.2f} before, {load1[0]:.2f} after (1 min)")
    print(f"  verdict: {metrics['verdict']}" + (f" ({metrics['reason']})" if metrics.get("reason") else ""))
    print(f"  hardening: {'; '.join(f'{k} {v}' for k, v in fw.get('realtime', {}).items())}")
    print(f"  firmware  lateness p50 {fw['lateness_p50_us']:7.0f} us  p99 {fw['lateness_p99_us']:7.0f} us  "
          f"max {fw['lateness_max_us']:7.0f} us  missed {fw['missed_cycles']}  late {fw['late_cycles']}  "
          f"overruns {fw['overruns']}")
    if "lateness_p50_us" in plant:
        print(f"  plant     lateness p50 {plant['lateness_p50_us']:7.0f} us  p99 {plant['lateness_p99_us']:7.0f} us  "
              f"max {plant['lateness_max_us']:7.0f} us  missed {plant['missed_cycles']}  late {plant['late_cycles']} "
              f"(SYNC arrival against its best, includes the firmware's lateness)")
    print(f"  cyclictest (SCHED_FIFO {CYCLICTEST_PRIORITY}, {CYCLICTEST_INTERVAL_US // 1000} ms, one thread per core, "
          f"same run): p50 {os_floor['p50']:7.0f} us  p99 {os_floor['p99']:7.0f} us  max {os_floor['max']:7.0f} us "
          f"({os_floor['samples']} samples)")
    ratio = fw["lateness_p99_us"] / os_floor["p99"] if os_floor["p99"] > 0 else float("inf")
    ok = fw["lateness_p99_us"] <= 200 and ratio <= 2.0 and fw["missed_cycles"] == 0
    print(f"  goal p99 <= 200 us, <= 2x the OS's p99 (ratio {ratio:.2f}), 0 missed: {'met' if ok else 'NOT met'}"
          + ("" if args.hog else " (goal is with --hog)"))
    print(f"p50 {fw['lateness_p50_us']:.0f} us p99 {fw['lateness_p99_us']:.0f} us max {fw['lateness_max_us']:.0f} us "
          f"missed {fw['missed_cycles']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
