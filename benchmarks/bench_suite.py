"""Wall time of the whole bench suite (configs/scenarios/) in lockstep, and each scenario's margins.

    python benchmarks/bench_suite.py [--jobs 2] [--repeat 1] [--out /tmp/bench_suite]

Prints the median wall time over the repeats (goal: <= 120 s on 2 cores with --jobs 2), the median
wall time per scenario, and for each scenario every criterion's value, limit and margin (the
relative margin is the distance to the limit over the limit, or over the half-width of a range).
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    walls: list[float] = []
    per: dict[str, list[float]] = {}
    summary = None
    status = 0
    for _ in range(args.repeat):
        out = args.out or Path(tempfile.mkdtemp(prefix="bench_suite_"))
        t0 = time.monotonic()
        done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "suite", str(REPO / "configs/scenarios"),
                               "--out", str(out), "--jobs", str(args.jobs)], cwd=REPO, capture_output=True, text=True)
        walls.append(time.monotonic() - t0)
        status = status or done.returncode
        summary = json.loads((out / "summary.json").read_text())
        for r in summary["runs"]:
            per.setdefault(r["scenario"], []).append(r["wall_time_s"])
    print(f"suite wall time (lockstep, --jobs {args.jobs}, {len(per)} scenarios): median {statistics.median(walls):.1f} s "
          f"over {len(walls)} run(s); goal <= 120 s")
    print(f"counts: {summary['counts']}")
    for r in summary["runs"]:
        print(f"\n{r['scenario']}: {r['verdict'].upper()}, median wall {statistics.median(per[r['scenario']]):.1f} s")
        for c in r["criteria"]:
            rel = c.get("margin_rel")
            v = c.get("value")
            print(f"  {c['name']:32s} {('—' if v is None else f'{v:.4g}'):>10s} {c.get('unit', ''):4s} "
                  f"limit {c.get('bound', '')} {c.get('limit')}  margin {c.get('margin')!s:.8s}"
                  f"{'' if rel is None else f' ({rel * 100:.0f} %)'}")
    return status


if __name__ == "__main__":
    sys.exit(main())
