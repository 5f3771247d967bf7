"""`hil-bench sweep SWEEP.toml --out DIR [--scheduler ADDRESS | --workers N] [--keep none|failed|all]`.

1. The sweep file and every point (its scenario, plant file and firmware parameters) are
   validated before anything starts: a problem is `file:line: ...` and exit status 2.
2. Each point is one `hil-bench run` (both processes, a private network namespace of its
   own) executed as a task on dask.distributed: a LocalCluster of N worker processes
   (default: the CPU count) or the cluster whose scheduler is at ADDRESS. A progress bar
   on stderr counts the runs.
3. DIR/results.csv gets one row per run as it ends (results.py); DIR/results.parquet too
   where pyarrow is installed. The same command again with the same --out runs only the
   points without a row. A worker that dies mid-run has its task run again elsewhere.
4. --keep decides which run directories stay under DIR/runs/<point> (default: failed, so
   `hil-bench report DIR/runs/<point>` opens a failure); DIR/summary.md and its figures
   summarize every row.

Exit status: 0 every point passes, 1 some fail, 2 some error or have no result (or bad input).
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from hil.bench import report as R
from hil.bench.sweep import results
from hil.bench.sweep.check import check_sweep
from hil.bench.sweep.execute import KEEP, Sweeper
from hil.bench.sweep.spec import SweepError, load_sweep
from hil.bench.sweep.summary import write_summary


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt(f"stopped by {signal.Signals(signum).name}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hil-bench sweep", description="run a scenario over a grid and/or random "
                                 "draws of its inputs on dask.distributed, one bench run per point",
                                 epilog="exit status: 0 every point passes, 1 some fail, 2 some error or have no "
                                        "result (or bad input: file:line, nothing started)")
    ap.add_argument("sweep", type=Path, help="sweep file (configs/sweeps/*.toml)")
    ap.add_argument("--out", type=Path, required=True, help="sweep folder: results.csv, summary.md, runs/ "
                    "(the same folder again resumes the sweep)")
    where = ap.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", help="address of a running dask scheduler, e.g. "
                       "tcp://10.0.0.5:8786 (its workers must see DIR at the same path)")
    where.add_argument("--workers", type=int, default=None, help="worker processes of the local cluster "
                       "(default: the CPU count)")
    ap.add_argument("--keep", choices=KEEP, default="failed", help="run directories kept under DIR/runs "
                    "(default: failed = fail or error)")
    args = ap.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        ap.error("--workers must be >= 1")
    workers = args.workers or os.cpu_count() or 1
    out = args.out.resolve()

    try:
        sweep = load_sweep(args.sweep)
        points = sweep.points()
        files = check_sweep(sweep, points)
        _, crits = R.load_checked(sweep.scenario)
        criteria = [{"name": c.name, "unit": c.unit} for c in crits]
        cols = results.columns(sweep, [c["name"] for c in criteria])
        results.prepare(out, results.manifest(sweep, points, cols))
        held = results.lock(out)
        table = results.ResultsFile(out, cols)
    except SweepError as exc:
        print(f"hil-bench sweep: {exc}", file=sys.stderr)
        return 2
    shutil.copyfile(sweep.path, out / "sweep.toml")  # as run last (only non-point settings may differ)
    shutil.rmtree(out / "work", ignore_errors=True)  # attempts of an invocation that was stopped
    todo = [p for p in points if p.index not in table.done]
    width = max(4, len(str(len(points) - 1)))
    failures: list[tuple[int, str]] = []
    counts = {"pass": 0, "fail": 0, "error": 0}
    t0 = time.monotonic()
    where_text = f"scheduler {args.scheduler}" if args.scheduler else f"LocalCluster, {workers} worker process(es)"
    interrupted = ""
    if todo:
        jobs = [{"point": p.index, "width": width, "out": str(out), "files": files.build(p),
                 "options": sweep.run_options(), "keep": args.keep} for p in todo]
        by_point = {p.index: p for p in todo}
        previous = signal.getsignal(signal.SIGTERM)
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, _terminate)
        print(f"hil-bench sweep: {sweep.name}: {len(points)} points, {len(points) - len(todo)} already finished, "
              f"running {len(todo)}", file=sys.stderr)
        try:
            with Sweeper(scheduler=args.scheduler, workers=workers) as sweeper, \
                    tqdm(total=len(points), initial=len(points) - len(todo), unit="run", desc="hil-bench sweep",
                         file=sys.stderr) as bar:
                where_text = sweeper.describe()

                def on_result(job: dict[str, Any], fields: dict[str, Any]) -> None:
                    p = by_point[job["point"]]
                    table.append({"point": p.index, "sample": p.sample, **p.inputs, **fields})
                    counts[fields["verdict"]] = counts.get(fields["verdict"], 0) + 1
                    bar.set_postfix_str(f"pass {counts['pass']} fail {counts['fail']} error {counts['error']}")
                    bar.update(1)

                def on_failure(job: dict[str, Any], exc: BaseException) -> None:
                    failures.append((job["point"], f"{type(exc).__name__}: {exc}"))
                    bar.update(1)

                sweeper.run(jobs, on_result, on_failure)
        except KeyboardInterrupt as exc:
            interrupted = str(exc) or "interrupted"
        except OSError as exc:  # no scheduler at ADDRESS, no worker in time, DIR not writable
            interrupted = f"stopped: {type(exc).__name__}: {exc}"
        finally:
            if threading.current_thread() is threading.main_thread():
                signal.signal(signal.SIGTERM, previous)
    table.close()
    wall = time.monotonic() - t0
    shutil.rmtree(out / "work", ignore_errors=True)
    rows = results.read_rows(out)
    parquet = results.write_parquet(out) if rows else None
    note = (f"This invocation: {len(todo)} point(s) run on {where_text}, {len(points) - len(todo)} already "
            f"finished and skipped; wall time {wall:.1f} s." if todo else
            "This invocation: every point already had its row; nothing was run.")
    retried = sum(1 for r in rows if isinstance(r.get("attempt"), int) and r["attempt"] > 1)
    if retried:
        note += f" {retried} run(s) were retried after their worker or run died (column `attempt`)."
    summary = write_summary(out, sweep, points, rows, criteria, note)
    held.close()
    total = {v: sum(1 for r in rows if r.get("verdict") == v) for v in ("pass", "fail", "error")}
    print(f"{len(rows)} of {len(points)} points: {total['pass']} pass, {total['fail']} fail, {total['error']} error; "
          + (f"wall time {wall:.1f} s on {where_text}" if todo else "nothing to run (every point has its row)"))
    retried = [r["point"] for r in rows if isinstance(r.get("attempt"), int) and r["attempt"] > 1]
    if retried:
        print(f"  retried after a worker or its run died: point(s) {', '.join(map(str, retried))}")
    for point, why in failures:
        print(f"  point {point}: no result: {why}")
    if interrupted:
        print(f"hil-bench sweep: {interrupted}: {len(rows)} rows kept; the same command resumes the sweep",
              file=sys.stderr)
    print(f"results: {out / results.CSV_NAME}" + (f" (+ {parquet.name})" if parquet else ""))
    print(f"summary: {summary}")
    if interrupted or failures or total["error"] or len(rows) < len(points):
        return 2
    return 1 if total["fail"] else 0


if __name__ == "__main__":
    sys.exit(main())
