"""DIR/results.csv: one row per finished bench run, streamed as the runs end.

Columns: `point`, `sample` (with random axes), one per axis (named as in the sweep file,
e.g. `plant.penstock.T_w`), `verdict`, `reason`, then for every criterion (named as in
metrics.json) its value `<name>`, `<name>.margin`, `<name>.margin_rel` and `<name>.verdict`,
then `wall_time_s`, `worker`, `attempt` (1 = first try), `run_dir` (kept run directory,
relative to DIR, or empty).

Each row is flushed and fsync'ed when written, so a sweep stopped at any moment keeps
every finished row; a row cut short by the stop is dropped on restart (its point runs
again). DIR/sweep.json records the points and columns: a restart with the same --out
runs only the points without a row, and refuses a DIR made by another sweep.
DIR/results.parquet is written from the CSV where pyarrow is installed (not a dependency).
"""
from __future__ import annotations

import csv
import fcntl
import json
import os
from pathlib import Path
from typing import Any

from hil.bench.sweep.spec import Point, Sweep, SweepError

CSV_NAME = "results.csv"
PARQUET_NAME = "results.parquet"
MANIFEST_NAME = "sweep.json"
LOCK_NAME = "sweep.lock"
RESULT_TAIL = ("wall_time_s", "worker", "attempt", "run_dir")


def columns(sweep: Sweep, criteria: list[str]) -> list[str]:
    cols = ["point"] + (["sample"] if sweep.random_axes else []) + [a.key for a in sweep.axes] + ["verdict", "reason"]
    for name in criteria:
        cols += [name, f"{name}.margin", f"{name}.margin_rel", f"{name}.verdict"]
    cols += list(RESULT_TAIL)
    seen: set[str] = set()
    for c in cols:
        if c in seen:
            raise SweepError(f"{sweep.scenario}: criterion name {c!r} repeats a results.csv column; rename the criterion")
        seen.add(c)
    return cols


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return " | ".join(str(value).splitlines())  # one line per row: a cut row is then a cut line


def parse_cell(text: str) -> Any:
    """A CSV cell back to a number where it is one ('' = None)."""
    if text == "":
        return None
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def manifest(sweep: Sweep, points: list[Point], cols: list[str]) -> dict[str, Any]:
    return {"sweep": str(sweep.path), "name": sweep.name, "scenario": str(sweep.scenario), "columns": cols,
            "points": [{"point": p.index, "sample": p.sample, "inputs": p.inputs} for p in points]}


def prepare(out: Path, record: dict[str, Any]) -> None:
    """Create DIR with its manifest, or check that an existing DIR holds this very sweep."""
    path = out / MANIFEST_NAME
    if path.is_file():
        old = json.loads(path.read_text(encoding="utf-8"))
        if old.get("points") != record["points"]:
            differ = next((i for i, (a, b) in enumerate(zip(old.get("points", []), record["points"])) if a != b),
                          min(len(old.get("points", [])), len(record["points"])))
            raise SweepError(f"{out} holds another sweep ({old.get('sweep')}; its points differ from point {differ} "
                             "on): use another --out, or delete that folder to start again")
        if old.get("columns") != record["columns"]:
            raise SweepError(f"{out}: results.csv has other columns than this sweep gives (the base scenario's "
                             "criteria changed?): use another --out")
        return
    if out.exists() and any(out.iterdir()):
        raise SweepError(f"{out} is not empty and holds no {MANIFEST_NAME}: not a sweep folder; use another --out")
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")


def lock(out: Path):
    """Hold DIR/sweep.lock for this invocation: a second sweep on the same DIR is refused
    (it would run the same points and clean the first one's attempts)."""
    fh = open(out / LOCK_NAME, "a")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        fh.close()
        raise SweepError(f"{out}: another hil-bench sweep is running on this folder") from None
    return fh


class ResultsFile:
    """results.csv opened for appending; `done` holds the points that already have a row."""

    def __init__(self, out: Path, cols: list[str]) -> None:
        self.path = out / CSV_NAME
        self.columns = cols
        self.done: set[int] = set()
        if self.path.is_file():
            self._recover()
        fresh = not self.path.is_file() or self.path.stat().st_size == 0
        self._fh = open(self.path, "a", newline="", encoding="utf-8")
        self._writer = csv.writer(self._fh)
        if fresh:
            self._writer.writerow(cols)
            self._sync()

    def _recover(self) -> None:
        """Read the finished points; cut a last row left half-written by a stop."""
        raw = self.path.read_bytes()
        end = raw.rfind(b"\n") + 1
        if end != len(raw):
            with open(self.path, "r+b") as fh:
                fh.truncate(end)
        with open(self.path, newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                return
            if header != self.columns:
                raise SweepError(f"{self.path}: its columns are not this sweep's: use another --out")
            for row in reader:
                if len(row) == len(header) and row[0].isdigit():
                    self.done.add(int(row[0]))

    def _sync(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def append(self, row: dict[str, Any]) -> None:
        point = int(row["point"])
        if point in self.done:
            return  # exactly one row per point
        self._writer.writerow([_cell(row.get(c)) for c in self.columns])
        self._sync()
        self.done.add(point)

    def close(self) -> None:
        self._fh.close()


def read_rows(out: Path) -> list[dict[str, Any]]:
    """Every row of DIR/results.csv, numbers parsed, sorted by point."""
    path = out / CSV_NAME
    if not path.is_file():
        return []
    with open(path, newline="", encoding="utf-8") as fh:
        rows = [{k: parse_cell(v) for k, v in r.items()} for r in csv.DictReader(fh)]
    return sorted((r for r in rows if isinstance(r.get("point"), int)), key=lambda r: r["point"])


def write_parquet(out: Path) -> Path | None:
    """DIR/results.parquet from the CSV, where pyarrow is installed (else None)."""
    try:
        import pyarrow.csv as pcsv
        import pyarrow.parquet as pq
    except ImportError:
        return None
    table = pcsv.read_csv(out / CSV_NAME)
    path = out / PARQUET_NAME
    pq.write_table(table, path)
    return path
