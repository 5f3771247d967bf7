"""The 30 s default-run trace: the bench's `trace.csv` of the default scenario cut to its first
30 s, in lockstep, byte for byte (the behaviour-preservation reference of every refactor).

`python -m tests.golden.default_trace` (part of `make golden`) runs the bench exactly as a user
does and writes `tests/golden/default_run_30s_trace.csv.gz` (gzip without a time stamp, so the
file is deterministic); `tests/test_default_trace.py` runs the same command and compares.
Regenerate only on purpose: a change of behaviour, committed with the change that made it."""
from __future__ import annotations

import argparse
import gzip
import subprocess
import sys
from pathlib import Path

from tests.support.scenario_cut import cut_scenario

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
GOLDEN = HERE / "default_run_30s_trace.csv.gz"
DURATION = 30.0


def run_default(work: Path) -> bytes:
    """Run `hil-bench run` on the default scenario cut to DURATION s in ``work``; the trace bytes."""
    work.mkdir(parents=True, exist_ok=True)
    scen = cut_scenario(ROOT / "configs" / "scenarios" / "default.toml", DURATION, work / "default_30s.toml")
    out = work / "run"
    done = subprocess.run([str(Path(sys.executable).parent / "hil-bench"), "run", str(scen), "--out", str(out),
                           "--force", "--mode", "lockstep", "--gcs", "none"],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    if done.returncode != 0:
        raise RuntimeError(f"hil-bench run failed (exit {done.returncode}):\n{done.stdout}{done.stderr}")
    return (out / "trace.csv").read_bytes()


def first_difference(got: bytes, want: bytes) -> str:
    """Where two traces part: the line, and each column that differs there."""
    a, b = got.decode().splitlines(), want.decode().splitlines()
    if len(a) != len(b):
        head = f"{len(a)} lines, the golden trace has {len(b)}; "
    else:
        head = ""
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            names = b[0].split(",")
            cols = [f"{n}: {p!r} != {q!r}" for n, p, q in zip(names, x.split(","), y.split(",")) if p != q]
            return f"{head}first difference at line {i + 1}: " + "; ".join(cols[:8])
    return head + "one trace is a prefix of the other"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", type=Path, default=ROOT / "runs" / "golden_default_trace",
                    help="where the bench run goes (default: runs/golden_default_trace)")
    ns = ap.parse_args(argv)
    data = run_default(ns.work)
    GOLDEN.write_bytes(gzip.compress(data, compresslevel=9, mtime=0))
    print(f"wrote {GOLDEN} ({len(data)} bytes of trace, {GOLDEN.stat().st_size} compressed)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
