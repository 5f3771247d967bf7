"""Plots of a bench run (PNG, matplotlib's Agg backend: no display needed).

* ``timeseries.png``: speed, gate stroke (+ command), power, head against
  time, with the scenario's events marked;
* ``static_characteristic.png``: speed against stroke at each plateau of a
  static-characteristic test, rising and falling branch and the fitted droop
  line (when the scenario measures one);
* ``compare_<criterion>.png``: the windows of a multi-window criterion
  overlaid on a common time axis (e.g. the same load step with each of the
  three algorithms).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hil.bench import files  # noqa: E402
from hil.bench import metrics as M  # noqa: E402
from hil.bench.criteria import STATIC_METRICS, Criterion, static_levels  # noqa: E402
from hil.scenario import Scenario  # noqa: E402

PANELS = (
    ("speed", "speed n [pu]", ()),
    ("gate", "gate stroke y [pu]", ("gate_cmd",)),
    ("blade", "blade stroke [pu]", ("blade_cmd", "blade_cam")),  # Kaplan units only (see timeseries)
    ("power", "active power p [pu]", ("load",)),
    ("head", "head h [pu]", ()),
)
EVENT_COLOURS = {"breaker_open": "tab:red", "load": "tab:green", "fault": "tab:purple", "param": "tab:gray",
                 "command": "tab:gray", "start": "tab:blue", "breaker_close": "tab:blue"}
DPI = 80


def _event_label(e) -> str:
    if e.action in ("param", "command"):
        return f"{e.fields.get('name')}={e.value}" if e.value is not None else str(e.fields.get("name"))
    if e.action == "fault":
        return f"fault {e.fields.get('signal')} {e.fields.get('kind')}"
    return e.action if e.value is None else f"{e.action} {e.value}"


def timeseries(trace: dict[str, np.ndarray], scenario: Scenario, out: Path) -> Path:
    t = trace["t"]
    panels = [p for p in PANELS if p[0] in trace
              and (p[0] != "blade" or float(np.nanmax(trace["blade"]) - np.nanmin(trace["blade"])) > 1e-6)]
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(9, 2.0 * len(panels) + 0.6), squeeze=False)
    for ax, (col, label, extra) in zip(axes[:, 0], panels):
        ax.plot(t, trace[col], lw=1.0, label=col)
        for e in extra:
            if e in trace:
                ax.plot(t, trace[e], lw=0.8, ls="--", label=e)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(True, lw=0.3)
        if len(extra) and any(e in trace for e in extra):
            ax.legend(fontsize=7, loc="best")
        for e in scenario.events:
            ax.axvline(e.tick * scenario.period, color=EVENT_COLOURS.get(e.action, "tab:orange"), lw=0.6, ls=":")
    top = axes[0, 0]
    shown: set[float] = set()
    for e in scenario.events:
        te = e.tick * scenario.period
        if round(te, 1) in shown:
            continue
        shown.add(round(te, 1))
        top.annotate(_event_label(e), (te, 1.0), xycoords=("data", "axes fraction"), rotation=90, fontsize=6,
                     va="top", ha="right", color=EVENT_COLOURS.get(e.action, "tab:orange"))
    axes[-1, 0].set_xlabel("t [s] (simulated)")
    fig.suptitle(f"{scenario.name}", fontsize=10)
    fig.tight_layout()
    path = out / "timeseries.png"
    files.atomic_savefig(fig, path, dpi=DPI)
    plt.close(fig)
    return path


def static_characteristic(trace: dict[str, np.ndarray], scenario: Scenario, crit: Criterion, out: Path) -> Path:
    x, y = static_levels(crit, scenario, trace)
    sc = M.static_characteristic(x, y)
    turn = int(np.argmax(x)) if x[1] > x[0] else int(np.argmin(x))
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.plot(y[: turn + 1], x[: turn + 1], "o-", label="frequency rising")
    ax.plot(y[turn:], x[turn:], "s--", label="frequency falling")
    yy = np.linspace(y.min(), y.max(), 10)
    c = np.mean(x + sc["b_p"] * y)
    ax.plot(yy, c - sc["b_p"] * yy, "k:", lw=0.8, label=f"fit: b_p = {sc['b_p'] * 100:.3f} %")
    ax.set_xlabel("servomotor stroke y [pu]")
    ax.set_ylabel("speed / frequency [pu]")
    ax.set_title(f"{scenario.name}: static characteristic (i_x = {sc['i_x'] * 100:.4f} %)", fontsize=9)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "static_characteristic.png"
    files.atomic_savefig(fig, path, dpi=DPI)
    plt.close(fig)
    return path


def comparison(trace: dict[str, np.ndarray], scenario: Scenario, crit: Criterion, out: Path,
               labels: list[str] | None = None) -> Path:
    t = trace["t"]
    cols = [c for c in (crit.signal, "gate") if c in trace]
    fig, axes = plt.subplots(len(cols), 1, sharex=True, figsize=(8, 2.6 * len(cols)), squeeze=False)
    for i, (a, b) in enumerate(crit.windows):
        label = labels[i] if labels and i < len(labels) else f"window {i + 1} ({a:g}..{b:g} s)"
        for ax, col in zip(axes[:, 0], cols):
            tw, yw = M.window(t, trace[col], a, b)
            ax.plot(tw - a, yw, lw=1.0, label=label)
    for ax, col in zip(axes[:, 0], cols):
        ax.set_ylabel(col, fontsize=8)
        ax.grid(True, lw=0.3)
    axes[0, 0].legend(fontsize=7)
    axes[-1, 0].set_xlabel("t from window start [s]")
    fig.suptitle(f"{scenario.name}: {crit.name}", fontsize=10)
    fig.tight_layout()
    path = out / f"compare_{crit.name}.png"
    files.atomic_savefig(fig, path, dpi=DPI)
    plt.close(fig)
    return path


def window_labels(scenario: Scenario, crit: Criterion) -> list[str]:
    """Label each window by the firmware-side events (param changes) in force at its start."""
    labels = []
    for a, b in crit.windows:
        active = {}
        for e in scenario.events:
            if e.action == "param" and e.t <= a:
                active[e.fields["name"]] = e.value
        label = ", ".join(f"{k}={v:g}" for k, v in active.items())
        labels.append(f"{label or 'defaults'} ({a:g}..{b:g} s)")
    return labels


def all_plots(trace: dict[str, np.ndarray], scenario: Scenario, criteria: list[Criterion], out: Path) -> list[Path]:
    """Every plot the run needs; returns the paths written."""
    paths = [timeseries(trace, scenario, out)]
    done_static = False
    for c in criteria:
        if c.metric in STATIC_METRICS and not done_static:
            paths.append(static_characteristic(trace, scenario, c, out))
            done_static = True
        if c.windows and len(c.windows) >= 2 and c.signal in trace:
            paths.append(comparison(trace, scenario, c, out, window_labels(scenario, c)))
    return paths
