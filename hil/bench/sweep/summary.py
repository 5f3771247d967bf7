"""DIR/summary.md: what a person reads after a sweep.

The pass rate, the axes, the worst case of every criterion with its inputs (and its kept
run directory, which `hil-bench report` opens), the failing points, and the figures
(figures.py), all from the rows of results.csv, so a restarted sweep summarizes every run.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from hil.bench.sweep import figures
from hil.bench.sweep.spec import Point, Sweep

FAILING_LISTED = 30


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _inputs(row: dict[str, Any], sweep: Sweep) -> str:
    return ", ".join(f"{a.key} = {_fmt(row.get(a.key))}" for a in sweep.axes)


def worst_rows(rows: list[dict[str, Any]], criteria: list[str]) -> dict[str, dict[str, Any]]:
    """criterion -> the row with its smallest margin (relative where given; a row that did not pass
    without a margin, e.g. an error, comes first; one that passed without one, last)."""
    out = {}
    for name in criteria:
        kind = figures.margin_kind(rows, name)

        def key(r: dict[str, Any]) -> float:
            m = figures.margin_of(r, name, kind)
            if m is None:
                return math.inf if figures.passed(r, name) else -math.inf
            return m

        if rows:
            out[name] = min(rows, key=key)
    return out


def write_summary(out: Path, sweep: Sweep, points: list[Point], rows: list[dict[str, Any]],
                  criteria: list[dict[str, Any]], run_note: str) -> Path:
    """Write DIR/summary.md and its figures; returns the summary's path."""
    names = [c["name"] for c in criteria]
    units = {c["name"]: c.get("unit", "") for c in criteria}
    by_point = {p.index: p for p in points}
    for r in rows:  # the exact inputs (the CSV holds their text)
        if r["point"] in by_point:
            r.update(by_point[r["point"]].inputs)
    counts = {v: sum(1 for r in rows if r.get("verdict") == v) for v in ("pass", "fail", "error")}
    total = len(points)
    done = len(rows)
    rate = f"{counts['pass'] / done * 100:.1f} %" if done else "—"
    lines = [f"# Sweep {sweep.name}", ""]
    if sweep.description:
        lines += [sweep.description, ""]
    lines += [f"Base scenario `{sweep.scenario.name}`; {total} points, mode {sweep.mode}"
              + (f", {sweep.samples} random draws per grid point (seed {sweep.seed})" if sweep.random_axes else "")
              + ".", "",
              f"**Pass rate: {counts['pass']} / {done} = {rate}** ({counts['fail']} fail, {counts['error']} error)"
              + ("" if done == total else f"; **{total - done} of {total} points have no result yet** "
                 "(run the same command again to run them)"), "", run_note, "",
              "## Axes", "", "| axis | values |", "|---|---|"]
    for a in sweep.axes:
        lines.append(f"| `{a.key}` | {a.describe()} |")
    lines += ["", "## Worst case per criterion", "",
              "| criterion | worst value | unit | margin | verdict | point | inputs | run |",
              "|---|---|---|---|---|---|---|---|"]
    for name, r in worst_rows(rows, names).items():
        rel = r.get(f"{name}.margin_rel")
        margin = _fmt(r.get(f"{name}.margin")) + (f" ({rel * 100:.0f} %)" if isinstance(rel, (int, float)) else "")
        run = f"`{r['run_dir']}`" if r.get("run_dir") else "not kept"
        lines.append(f"| {name} | {_fmt(r.get(name))} | {units[name]} | {margin} | {r.get(f'{name}.verdict')} "
                     f"| {r['point']} | {_inputs(r, sweep)} | {run} |")
    bad = [r for r in rows if r.get("verdict") != "pass"]
    lines += ["", f"## Failing points ({len(bad)})", ""]
    if bad:
        lines += ["| point | inputs | verdict | criteria not passed / reason | run |", "|---|---|---|---|---|"]
        for r in bad[:FAILING_LISTED]:
            which = ", ".join(n for n in names if r.get(f"{n}.verdict") != "pass")
            why = which or str(r.get("reason") or "")
            if r.get("verdict") == "error" and r.get("reason"):
                why = str(r["reason"])[:160]
            run = f"`{r['run_dir']}`" if r.get("run_dir") else "not kept"
            lines.append(f"| {r['point']} | {_inputs(r, sweep)} | {r['verdict'].upper()} | {why.replace('|', '/')} "
                         f"| {run} |")
        if len(bad) > FAILING_LISTED:
            lines.append(f"| … | {len(bad) - FAILING_LISTED} more in results.csv | | | |")
        lines += ["", "A kept run opens with `hil-bench report DIR/runs/<point>`."]
    else:
        lines.append("None.")
    pngs = figures.all_figures(out, sweep, rows, names, units) if rows else []
    if pngs:
        lines += ["", "## Figures", ""]
        for p in pngs:
            lines += [f"![{p.stem}]({p.name})", ""]
    path = out / "summary.md"
    path.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    return path
