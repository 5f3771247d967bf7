"""The sweep on dask.distributed: one task per point, each a whole `hil-bench run`.

Worker side, `run_point(job)`: writes the point's files into a fresh attempt folder
DIR/work/<point>-<random>/, runs `python -m hil.bench.cli run inputs/scenario.toml --out
run --bus udp_multicast --gcs none --mode M [--wall-timeout S] [--ready-timeout S]` (the
command a user types: both processes, a private network namespace of the run, record,
judge, report), reads its metrics.json and returns the row's result fields. The run is started under `setpriv --pdeathsig TERM`:
if the worker dies, the run gets SIGTERM and stops its processes and its namespace itself
(its documented SIGTERM path). A run that ends with a verdict (pass, fail, or error such as
a plant leaving its domain) is a result; a run that did not end (killed, interrupted, no
metrics.json, or stopped by a wall-clock limit of `hil-bench run`: --wall-timeout,
--ready-timeout, which say the worker was slow, not how the point behaves) raises, and Dask
retries the task (`retries`), also on another worker; a task whose worker dies is
rescheduled by the scheduler (`distributed.scheduler.allowed-failures`).
Run directories are kept under DIR/runs/<point> by the `--keep` rule, else deleted.

Client side, `Sweeper`: a LocalCluster of N single-threaded worker processes bound to
127.0.0.1 (or the scheduler at --scheduler; then DIR must be on a filesystem the workers
share, at the same path), the tasks submitted in point order, each result handed to a
callback as it completes.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import dask
from distributed import Client, LocalCluster, as_completed

from hil.bench.sweep.derive import write_files

KEEP = ("none", "failed", "all")
RETRIES = 2            # a task that raised (the run did not end) runs again, up to twice
ALLOWED_FAILURES = 3   # a task whose worker died is rescheduled up to 3 times (LocalCluster)
WORKER_WAIT = 60.0     # s to wait for the first worker of an existing cluster
# a run stopped by a wall-clock limit of `hil-bench run` (its error names the option): retried
WALL_CLOCK_LIMITS = ("--wall-timeout", "--ready-timeout")


class PointError(RuntimeError):
    """The bench run of a point did not end with a verdict; Dask retries the task."""


def dir_name(point: int, width: int) -> str:
    return f"{point:0{width}d}"


def _pdeathsig() -> list[str]:
    """`setpriv --pdeathsig TERM --` (util-linux): the run is told when the worker dies."""
    return ["setpriv", "--pdeathsig", "TERM", "--"] if shutil.which("setpriv") else []


def _worker_address() -> str:
    from distributed import get_worker
    try:
        return get_worker().address
    except ValueError:  # called outside a worker (direct use)
        return f"local:{os.getpid()}"


def _tail(path: Path, lines: int = 5) -> str:
    try:
        return " | ".join(path.read_text(encoding="utf-8", errors="replace").strip().splitlines()[-lines:])
    except OSError:
        return ""


def criterion_fields(metrics: dict[str, Any]) -> dict[str, Any]:
    """name, name.margin, name.margin_rel, name.verdict of every criterion of a metrics.json."""
    out: dict[str, Any] = {}
    for c in metrics.get("criteria", []):
        name = c["name"]
        out[name] = c.get("value")
        out[f"{name}.margin"] = c.get("margin")
        out[f"{name}.margin_rel"] = c.get("margin_rel")
        out[f"{name}.verdict"] = "pass" if c.get("passed") else ("error" if c.get("error") else "fail")
    return out


def run_point(job: dict[str, Any]) -> dict[str, Any]:
    """Run one point through `hil-bench run` here; returns its result fields (see module doc)."""
    out = Path(job["out"])
    name = dir_name(job["point"], job["width"])
    work = out / "work"
    work.mkdir(parents=True, exist_ok=True)
    attempt = 1 + sum(1 for _ in work.glob(f"{name}-*"))  # earlier attempts of this sweep left theirs
    folder = Path(tempfile.mkdtemp(prefix=f"{name}-", dir=work))
    scenario = write_files(job["files"], folder / "inputs")
    run_dir = folder / "run"
    argv = [*_pdeathsig(), sys.executable, "-m", "hil.bench.cli", "run", str(scenario), "--out", str(run_dir),
            *job["options"], "--bus", "udp_multicast", "--gcs", "none"]
    t0 = time.monotonic()
    with open(folder / "bench.log", "wb") as log:
        code = subprocess.run(argv, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL).returncode
    wall = time.monotonic() - t0
    try:
        metrics = json.loads((run_dir / "metrics.json").read_text(encoding="utf-8"))
        info = json.loads((run_dir / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise PointError(f"point {job['point']}: hil-bench run exited {code} without a verdict ({exc}); "
                         f"{_tail(folder / 'bench.log')}") from None
    error = str(info.get("error", ""))
    if code not in (0, 1, 2) or error.startswith("interrupted by"):
        raise PointError(f"point {job['point']}: the run did not end (exit {code}): "
                         f"{error or _tail(folder / 'bench.log')}")
    if any(limit in error for limit in WALL_CLOCK_LIMITS):
        # the worker was too slow for the bench's wall-clock limits: not a result of the point
        raise PointError(f"point {job['point']}: {error} (a slow or loaded worker: raise wall_timeout / "
                         "ready_timeout in the [sweep] table)")
    verdict = metrics.get("verdict", "error")
    kept = ""
    dest = out / "runs" / name
    if dest.exists():
        shutil.rmtree(dest)  # left by an earlier invocation that stopped before this point's row
    if job["keep"] == "all" or (job["keep"] == "failed" and verdict != "pass"):
        dest.parent.mkdir(parents=True, exist_ok=True)
        os.replace(run_dir, dest)
        kept = f"runs/{name}"
    shutil.rmtree(folder, ignore_errors=True)
    return {"verdict": verdict, "reason": metrics.get("reason", ""), **criterion_fields(metrics),
            "wall_time_s": round(wall, 3), "worker": _worker_address(), "attempt": attempt, "run_dir": kept}


class Sweeper:
    """The Dask side of a sweep: `with Sweeper(scheduler=..., workers=N) as s: s.run(jobs, ...)`."""

    def __init__(self, scheduler: str | None = None, workers: int = 1) -> None:
        self.scheduler = scheduler
        self.workers = workers
        self.cluster: LocalCluster | None = None
        self.client: Client | None = None

    def __enter__(self) -> "Sweeper":
        try:
            if self.scheduler:
                self.client = Client(self.scheduler, timeout="30s")
                self.client.wait_for_workers(1, timeout=WORKER_WAIT)
            else:
                with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
                    self.cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                                host="127.0.0.1", dashboard_address=None)
                self.client = Client(self.cluster)
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def describe(self) -> str:
        if self.cluster is not None:
            return f"LocalCluster, {self.workers} worker process(es)"
        n = len(self.client.scheduler_info().get("workers", {})) if self.client is not None else 0
        return f"scheduler {self.scheduler}, {n} worker(s)"

    def run(self, jobs: list[dict[str, Any]], on_result: Callable[[dict, dict], None],
            on_failure: Callable[[dict, BaseException], None]) -> None:
        """Submit every job; call on_result(job, fields) / on_failure(job, exc) as each completes."""
        token = uuid.uuid4().hex[:8]
        futures = {}
        for job in jobs:
            fut = self.client.submit(run_point, job, key=f"hil-sweep-{token}-{job['point']}", retries=RETRIES,
                                     pure=False)
            futures[fut] = job
        for fut in as_completed(list(futures)):
            job = futures.pop(fut)
            try:
                fields = fut.result()
            except Exception as exc:  # the task failed on every try, or its workers kept dying
                on_failure(job, exc)
            else:
                on_result(job, fields)
            fut.release()
