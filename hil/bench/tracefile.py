"""Trace tables of a run: read the plant and firmware traces, merge them on tick k.

Both processes write CSV with a header row and a tick column `k`. The merged
`trace.csv` has one row per tick k present in both (an inner join: a tick
one side never recorded is a gap, reported, never filled in), the time
t = k*T, and the columns the bench needs under fixed names (REQUIRED), in
per-unit; every other column of either trace follows, a firmware column
whose name clashes with a plant column prefixed `fw_` (the firmware's supervision
word `fw_events` is `supervision_events`: FIRMWARE_RENAMES).
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from hil.bench import files

REQUIRED = ("t", "k", "speed", "gate", "gate_cmd", "power", "head", "load", "mode")

# Firmware columns renamed in the merge: the firmware's own `fw_events` (supervision.py) would
# become `fw_fw_events` once its law's `events` has taken the name `fw_events` (a plant column
# `events` exists), so it keeps the name of what it is.
FIRMWARE_RENAMES = {"fw_events": "supervision_events"}

# Source column names -> bench names, tried in order (first present wins).
# Plant side: the unit's true state; firmware side: what it commanded and decided.
ALIASES: dict[str, tuple[str, ...]] = {
    "speed": ("speed", "n", "unit_speed"),
    "gate": ("gate", "gate_stroke", "y"),
    "power": ("power", "p", "active_power", "electrical_power"),
    "head": ("head", "h"),
    "load": ("load", "m_g0", "load_setpoint"),
    "gate_cmd": ("gate_cmd", "fw_gate_cmd", "gate_command"),
    "mode": ("mode", "fw_mode"),
}


class TraceFileError(ValueError):
    """A trace file that cannot be read (names the file and the line)."""


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """CSV with header -> {column: float array}; non-numeric cells become NaN (columns kept as text: `mode_name`)."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except UnicodeDecodeError as exc:
        raise TraceFileError(f"{path}: not a trace: not UTF-8 text (byte {exc.start})") from exc
    except csv.Error as exc:
        raise TraceFileError(f"{path}: not a trace: {exc}") from exc
    except OSError as exc:
        raise TraceFileError(f"{path}: cannot read: {exc.strerror}") from exc
    if not rows:
        raise TraceFileError(f"{path}: empty trace (no header)")
    header = [h.strip() for h in rows[0]]
    body = [r for r in rows[1:] if r]
    # A process killed mid-write leaves a short last line: drop it, keep everything before.
    if body and len(body[-1]) != len(header):
        body = body[:-1]
    for i, r in enumerate(body):
        if len(r) != len(header):
            raise TraceFileError(f"{path}:{i + 2}: {len(r)} cells, header has {len(header)}")
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        col = [r[j] for r in body]
        try:
            out[name] = np.array([float(c) if c != "" else math.nan for c in col], dtype=float)
        except ValueError:
            out[name] = np.array(col, dtype=object)
    return out


def write_csv(path: str | Path, table: dict[str, np.ndarray]) -> None:
    """Write the table as CSV, atomically (temporary file + rename, hil.bench.files)."""
    names = list(table)
    n = len(next(iter(table.values()))) if table else 0
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(names)
    cols = [table[c] for c in names]
    for i in range(n):
        w.writerow([_fmt(c[i]) for c in cols])
    files.atomic_write_text(Path(path), buf.getvalue())


def _fmt(v) -> str:
    if isinstance(v, (float, np.floating)):
        if math.isnan(v):
            return ""
        if float(v).is_integer() and abs(v) < 1e15:
            return str(int(v))
        return repr(float(v))
    return str(v)


def _pick(table: dict[str, np.ndarray], names: tuple[str, ...]) -> str | None:
    return next((n for n in names if n in table), None)


def merge(plant: dict[str, np.ndarray], firmware: dict[str, np.ndarray], period: float) -> tuple[dict[str, np.ndarray], list[str]]:
    """Inner join on k. Returns (merged table, notes about gaps and missing columns)."""
    notes: list[str] = []
    if "k" not in plant:
        raise TraceFileError("plant trace has no tick column 'k'")
    kp = plant["k"].astype(np.int64)
    if firmware and "k" in firmware:
        kf = firmware["k"].astype(np.int64)
        common, ip, jf = np.intersect1d(kp, kf, assume_unique=False, return_indices=True)
        only_p = np.setdiff1d(kp, kf).size
        only_f = np.setdiff1d(kf, kp).size
        if only_p or only_f:
            notes.append(f"{only_p} tick(s) only in the plant trace, {only_f} only in the firmware trace (dropped from trace.csv)")
    else:
        if firmware:
            notes.append("firmware trace has no tick column 'k': firmware columns left out")
        else:
            notes.append("no firmware trace: firmware columns left out")
        common, ip, jf = kp, np.arange(kp.size), None
    merged: dict[str, np.ndarray] = {"t": common * period, "k": common.astype(float)}
    p = {name: col[ip] for name, col in plant.items() if name not in ("k", "t")}
    f = {name: col[jf] for name, col in firmware.items() if name not in ("k", "t")} if jf is not None else {}
    merged.update(p)  # plant truth under its own names
    used: set[str] = set()
    for bench, names in ALIASES.items():
        if bench in ("gate_cmd", "mode"):
            # what the firmware decided is the reference; the plant's copy (as applied) is kept as plant_*
            src = _pick(f, names)
            if src is not None:
                if bench in merged:
                    merged[f"plant_{bench}"] = merged[bench]
                merged[bench] = f[src]
                used.add(src)
                continue
        if bench not in merged:
            src = _pick(p, names) or _pick(f, names)
            if src is not None:
                merged[bench] = p[src] if src in p else f[src]
            else:
                notes.append(f"no column for '{bench}' in either trace")
    for name, col in f.items():
        if name in used:
            continue
        key = FIRMWARE_RENAMES.get(name, name)
        while key in merged:
            key = f"fw_{key}"
        merged[key] = col
    return merged, notes


def add_cam_reference(table: dict[str, np.ndarray], plant_doc: dict) -> bool:
    """Kaplan units: add `blade_cam` (the plant file's cam b = f(gate, head), bilinear, clamped at
    the table edges) and `blade_cam_error` = blade - blade_cam. The cam is the plant's own
    on-cam relation (best efficiency), so the error says how far the firmware's cam and the blade
    servomotor keep the runner off its best blade angle. Returns True when added."""
    k = plant_doc.get("kaplan")
    if not isinstance(k, dict) or not all(n in k for n in ("cam_gate", "cam_head", "cam_blade")):
        return False
    if not all(n in table for n in ("gate", "head", "blade")):
        return False
    gates = np.asarray(k["cam_gate"], dtype=float)
    heads = np.asarray(k["cam_head"], dtype=float)
    blades = np.asarray(k["cam_blade"], dtype=float)  # one row per head
    g, h = table["gate"], np.clip(table["head"], heads[0], heads[-1])
    rows = np.array([np.interp(g, gates, blades[j]) for j in range(heads.size)])  # (heads, samples)
    j = np.clip(np.searchsorted(heads, h, side="right") - 1, 0, heads.size - 2)
    f = (h - heads[j]) / (heads[j + 1] - heads[j])
    idx = np.arange(g.size)
    cam = rows[j, idx] + f * (rows[j + 1, idx] - rows[j, idx])
    table["blade_cam"] = cam
    table["blade_cam_error"] = table["blade"] - cam
    return True


def numeric(table: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Only the numeric columns (what metrics and plots use)."""
    return {k: v for k, v in table.items() if v.dtype != object}
