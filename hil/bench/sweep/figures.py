"""Figures of a sweep (PNG, matplotlib's Agg backend), read from the rows of results.csv.

* ``margin_worst.png`` and ``margin_<criterion>.png``: the margin over a 2-D grid (the
  first two numeric grid axes with two or more values), one panel per value of the next
  grid axis; a cell is the worst case over every other axis and sample; failing cells are
  hatched and the margin's zero contour drawn (the failing region's edge);
* ``margins_<axis>.png``: the margin of each criterion along the only numeric grid axis;
* ``hist_inputs.png``: each random axis's drawn values, stacked by verdict;
* ``hist_margins.png``: each criterion's margin over all runs, stacked by its verdict.

Margins are relative (`margin_rel`, in % of the limit) where metrics.json gives one, else
absolute in the criterion's unit.
"""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import TwoSlopeNorm  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from hil.bench.sweep.spec import Axis, Sweep  # noqa: E402

DPI = 90
WORST = "worst"
VERDICT_COLOURS = {"pass": "tab:green", "fail": "tab:red", "error": "tab:gray"}
MAX_FACETS = 8
REL_CLIP = 100.0  # %, colour range of relative margins


def safe_name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text)


def _numeric(values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def margin_kind(rows: list[dict[str, Any]], name: str) -> str:
    """'rel' when any row has a relative margin for this criterion, else 'abs'."""
    return "rel" if any(_is_number(r.get(f"{name}.margin_rel")) for r in rows) else "abs"


def margin_of(row: dict[str, Any], name: str, kind: str) -> float | None:
    """The criterion's margin in a row (% of the limit for 'rel'); worst over criteria for WORST."""
    if name == WORST:
        return row.get("_worst")
    v = row.get(f"{name}.margin_rel") if kind == "rel" else row.get(f"{name}.margin")
    if not _is_number(v):
        return None
    return v * 100.0 if kind == "rel" else float(v)


def passed(row: dict[str, Any], name: str) -> bool:
    return row.get("verdict" if name == WORST else f"{name}.verdict") == "pass"


def add_worst(rows: list[dict[str, Any]], criteria: list[str]) -> None:
    """row['_worst']: the smallest relative margin (%) over the criteria that have one."""
    for r in rows:
        vals = [r.get(f"{c}.margin_rel") for c in criteria]
        vals = [v * 100.0 for v in vals if _is_number(v)]
        r["_worst"] = min(vals) if vals else None


def _label(name: str, kind: str, unit: str) -> str:
    if name == WORST:
        return "worst relative margin [%]"
    return f"{name}: margin [% of limit]" if kind == "rel" else f"{name}: margin [{unit or '-'}]"


def heatmaps(out: Path, sweep: Sweep, rows: list[dict[str, Any]], criteria: list[str],
             units: dict[str, str]) -> list[Path]:
    grid = [a for a in sweep.grid_axes if len(a.values) >= 2]
    num = [a for a in grid if _numeric(a.values)]
    if len(num) < 2:
        return []
    ax_x, ax_y = num[0], num[1]
    rest = [a for a in grid if a is not ax_x and a is not ax_y]
    facet: Axis | None = rest[0] if rest and len(rest[0].values) <= MAX_FACETS else None
    facets = list(facet.values) if facet else [None]
    xs, ys = sorted(ax_x.values), sorted(ax_y.values)
    paths = []
    for name in [WORST] + criteria:
        kind = "rel" if name == WORST else margin_kind(rows, name)
        value = np.full((len(facets), len(ys), len(xs)), np.nan)
        failing = np.zeros(value.shape, dtype=bool)
        error = np.zeros(value.shape, dtype=bool)
        seen = np.zeros(value.shape, dtype=bool)
        for r in rows:
            idx = (facets.index(r[facet.key]) if facet else 0, ys.index(r[ax_y.key]), xs.index(r[ax_x.key]))
            seen[idx] = True
            m = margin_of(r, name, kind)
            if m is None:
                error[idx] = True
            elif not m >= np.nan_to_num(value[idx], nan=np.inf):
                value[idx] = m
            if not passed(r, name):
                failing[idx] = True
        finite = value[np.isfinite(value)]
        if finite.size == 0:
            continue
        lo, hi = float(finite.min()), float(finite.max())
        if kind == "rel":  # beyond -100 % the value is past twice its limit: all the same deep red
            lo, hi = max(lo, -REL_CLIP), min(hi, REL_CLIP)
        span = max(abs(lo), abs(hi), 1e-9)
        norm = TwoSlopeNorm(vcenter=0.0, vmin=min(lo, -0.05 * span), vmax=max(hi, 0.05 * span))
        fig, axs = plt.subplots(1, len(facets), figsize=(2.0 + 3.0 * len(facets), 3.8), squeeze=False,
                                sharey=True, dpi=DPI, layout="constrained")
        mesh = None
        for f, ax in enumerate(axs[0]):
            shown = np.clip(value[f], -REL_CLIP, REL_CLIP) if kind == "rel" else value[f]
            mesh = ax.pcolormesh(np.arange(len(xs) + 1) - 0.5, np.arange(len(ys) + 1) - 0.5,
                                 np.ma.masked_invalid(shown), cmap="RdYlGn", norm=norm, shading="flat")
            for yi in range(len(ys)):
                for xi in range(len(xs)):
                    if not seen[f, yi, xi]:
                        text = ""
                    elif error[f, yi, xi] and not np.isfinite(value[f, yi, xi]):
                        text = "err"
                    else:
                        v = value[f, yi, xi]
                        if kind != "rel":
                            text = f"{v:.3g}"
                        else:
                            text = f"{v:.1f}" if abs(v) < 10 else (f"{v:.0f}" if abs(v) < 1000 else f"{v:.0e}")
                    if text:
                        ax.text(xi, yi, text, ha="center", va="center", fontsize=7,
                                bbox=dict(facecolor="white", alpha=0.75, linewidth=0, pad=1.0))
                    if seen[f, yi, xi] and (failing[f, yi, xi] or error[f, yi, xi]):
                        ax.add_patch(Rectangle((xi - 0.5, yi - 0.5), 1, 1, fill=False, hatch="///",
                                               edgecolor="black", linewidth=1.2))
            block = value[f]
            if np.isfinite(block).sum() >= 4 and min(block.shape) >= 2 and np.nanmin(block) < 0 < np.nanmax(block):
                ax.contour(np.arange(len(xs)), np.arange(len(ys)), np.ma.masked_invalid(block), levels=[0.0],
                           colors="black", linewidths=2.0)
            ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
            ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
            ax.set_xlabel(ax_x.key)
            if f == 0:
                ax.set_ylabel(ax_y.key)
            if facet is not None:
                ax.set_title(f"{facet.key} = {facets[f]}", fontsize=9)
        fig.colorbar(mesh, ax=axs[0].tolist(), label=_label(name, kind, units.get(name, "")))
        fig.suptitle(f"{sweep.name}: {'worst case over the criteria' if name == WORST else name} "
                     "(hatched: fails; line: margin 0)", fontsize=10)
        path = out / f"margin_{safe_name(name)}.png"
        fig.savefig(path)
        plt.close(fig)
        paths.append(path)
    return paths


def line_plots(out: Path, sweep: Sweep, rows: list[dict[str, Any]], criteria: list[str]) -> list[Path]:
    num = [a for a in sweep.grid_axes if len(a.values) >= 2 and _numeric(a.values)]
    if len(num) != 1:
        return []
    axis = num[0]
    xs = sorted(axis.values)
    fig, ax = plt.subplots(figsize=(6.5, 3.6), dpi=DPI)
    for name in criteria:
        kind = margin_kind(rows, name)
        worst = []
        bad = []
        for x in xs:
            ms = [margin_of(r, name, kind) for r in rows if r[axis.key] == x]
            ms = [m for m in ms if m is not None]
            worst.append(min(ms) if ms else np.nan)
            bad.append(any(not passed(r, name) for r in rows if r[axis.key] == x))
        line, = ax.plot(xs, worst, marker="o", label=f"{name} [{'%' if kind == 'rel' else 'abs'}]")
        ax.plot([x for x, b in zip(xs, bad) if b], [w for w, b in zip(worst, bad) if b], "x", color="red", ms=10)
    ax.axhline(0.0, color="black", lw=1)
    ax.set_xlabel(axis.key)
    ax.set_ylabel("worst margin")
    ax.set_title(f"{sweep.name}: margin along {axis.key} (x: fails)", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = out / f"margins_{safe_name(axis.key)}.png"
    fig.savefig(path)
    plt.close(fig)
    return [path]


def _stacked(ax, groups: dict[str, list[float]], bins) -> None:
    labels = [k for k in VERDICT_COLOURS if groups.get(k)]
    ax.hist([groups[k] for k in labels], bins=bins, stacked=True, color=[VERDICT_COLOURS[k] for k in labels],
            label=labels)
    ax.legend(fontsize=7)


def histograms(out: Path, sweep: Sweep, rows: list[dict[str, Any]], criteria: list[str],
               units: dict[str, str]) -> list[Path]:
    axes = sweep.random_axes
    if not axes or not rows:
        return []
    paths = []
    bins = max(5, min(30, int(math.sqrt(len(rows))) + 1))
    fig, axs = plt.subplots(1, len(axes), figsize=(1.0 + 3.4 * len(axes), 3.2), squeeze=False, dpi=DPI)
    for axis, ax in zip(axes, axs[0]):
        values = [r[axis.key] for r in rows]
        if _numeric(values):
            edges = np.histogram_bin_edges(np.asarray(values, dtype=float), bins=bins)
            _stacked(ax, {v: [r[axis.key] for r in rows if r["verdict"] == v] for v in VERDICT_COLOURS}, edges)
        else:
            cats = sorted({str(v) for v in values})
            bottom = np.zeros(len(cats))
            for verdict, colour in VERDICT_COLOURS.items():
                counts = np.array([sum(1 for r in rows if str(r[axis.key]) == c and r["verdict"] == verdict)
                                   for c in cats], dtype=float)
                ax.bar(cats, counts, bottom=bottom, color=colour, label=verdict)
                bottom += counts
            ax.legend(fontsize=7)
        ax.set_xlabel(f"{axis.key}\n{axis.dist.describe()}", fontsize=8)
        ax.set_ylabel("runs")
    fig.suptitle(f"{sweep.name}: random inputs by verdict", fontsize=10)
    fig.tight_layout()
    path = out / "hist_inputs.png"
    fig.savefig(path)
    plt.close(fig)
    paths.append(path)
    fig, axs = plt.subplots(1, len(criteria), figsize=(1.0 + 3.2 * len(criteria), 3.2), squeeze=False, dpi=DPI)
    for name, ax in zip(criteria, axs[0]):
        kind = margin_kind(rows, name)
        groups = {v: [] for v in VERDICT_COLOURS}
        for r in rows:
            m = margin_of(r, name, kind)
            if m is not None:
                groups.setdefault(r.get(f"{name}.verdict") or "error", []).append(m)
        everything = [m for g in groups.values() for m in g]
        if everything:
            _stacked(ax, groups, np.histogram_bin_edges(np.asarray(everything), bins=bins))
        ax.axvline(0.0, color="black", lw=1)
        ax.set_xlabel(_label(name, kind, units.get(name, "")), fontsize=8)
    axs[0][0].set_ylabel("runs")
    fig.suptitle(f"{sweep.name}: margin of each criterion over every run", fontsize=10)
    fig.tight_layout()
    path = out / "hist_margins.png"
    fig.savefig(path)
    plt.close(fig)
    paths.append(path)
    return paths


def all_figures(out: Path, sweep: Sweep, rows: list[dict[str, Any]], criteria: list[str],
                units: dict[str, str]) -> list[Path]:
    add_worst(rows, criteria)
    return (heatmaps(out, sweep, rows, criteria, units) + line_plots(out, sweep, rows, criteria)
            + histograms(out, sweep, rows, criteria, units))
