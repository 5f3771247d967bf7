"""Wall time of `hil-bench sweep` with 1 and 2 workers, and the ratio (how the sweep scales).

    python benchmarks/bench_sweep.py [--sweep configs/sweeps/robustness_francis.toml] [--first K]
                                     [--workers 1 2] [--out /tmp/bench_sweep]

By default it sweeps a slice of the shipped example: its first axis (the static head) cut
to its first K = 1 value, every other axis whole (12 runs of the example's base scenario
and criteria), so that `make bench` stays short; `--first 0` runs the whole example (48 runs
of 95 s simulated). The first axis must be written on the line after [axes]. Prints, per
worker count, the wall time of the sweep, the median wall time of one run, the pass count,
and the ratio of the 1-worker to the n-worker wall time.
"""
from __future__ import annotations

import argparse
import csv
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def sliced(sweep: Path, first: int, folder: Path) -> Path:
    """The sweep with its first axis cut to its first `first` values (0 = the whole sweep)."""
    if first <= 0:
        return sweep
    text = sweep.read_text(encoding="utf-8")
    doc = tomllib.loads(text)
    lines = text.splitlines()
    start = lines.index("[axes]")
    key, _, values = lines[start + 1].partition("=")
    cut = tomllib.loads(f"v = {values.strip()}")["v"][:first]
    lines[start + 1] = f"{key.strip()} = {cut!r}"
    base = (sweep.parent / doc["sweep"]["scenario"]).resolve()
    lines = [f'scenario = "{base}"' if line.startswith("scenario =") else line for line in lines]
    path = folder / f"{sweep.stem}_first{first}.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweep", type=Path, default=REPO / "configs/sweeps/robustness_francis.toml")
    ap.add_argument("--first", type=int, default=1, help="values of the first axis kept (0 = the whole sweep)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    out.mkdir(parents=True, exist_ok=True)
    path = sliced(args.sweep.resolve(), args.first, out)
    walls: dict[int, float] = {}
    status = 0
    for n in args.workers:
        target = out / f"workers{n}"
        t0 = time.monotonic()
        done = subprocess.run([sys.executable, "-m", "hil.bench.cli", "sweep", str(path), "--out", str(target),
                               "--workers", str(n), "--keep", "none"], cwd=REPO, capture_output=True, text=True)
        walls[n] = time.monotonic() - t0
        status = status or (done.returncode if done.returncode == 2 else 0)
        with open(target / "results.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        runs = [float(r["wall_time_s"]) for r in rows]
        passed = sum(r["verdict"] == "pass" for r in rows)
        print(f"{path.name}: {len(rows)} runs with {n} worker(s): wall {walls[n]:.1f} s, "
              f"median run {statistics.median(runs):.1f} s, {passed} pass")
        print("   " + done.stdout.strip().splitlines()[0])
    if 1 in walls:
        for n, w in walls.items():
            if n != 1:
                print(f"speed-up 1 -> {n} workers: {walls[1] / w:.2f}x")
    return status


if __name__ == "__main__":
    sys.exit(main())
