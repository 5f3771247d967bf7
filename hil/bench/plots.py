"""Plots of a bench run (PNG, matplotlib's Agg backend: no display needed).

* ``timeseries.png``: speed, gate stroke (+ command), power, head against
  time (and any other signal a criterion judges), with the scenario's events
  marked, each criterion's window shaded and its limit drawn on its signal
  (artists with ``gid`` ``window:<name>`` / ``limit:<name>``), and under the
  time series a strip of the governor mode and of the faults (the firmware's
  fault word, and each fault the scenario injects); no axis uses offset
  notation (speed 1.0004 reads as 1.0004, not as 0.0004 + 1);
* ``static_characteristic.png``: speed against stroke at each plateau of a
  static-characteristic test, rising and falling branch and the fitted droop
  line (when the scenario measures one);
* ``compare_<criterion>.png``: the windows of a multi-window criterion
  overlaid on a common time axis (e.g. the same load step with each of the
  three algorithms).
"""
from __future__ import annotations

import functools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from hil import bus_names  # noqa: E402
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


def _criterion_windows(crit: Criterion, t_end: float) -> list[tuple[float, float]]:
    wins = crit.windows or ((crit.t0, crit.t1),)
    return [(max(a, 0.0), min(b, t_end)) for a, b in wins]


def _limit_artists(ax, crit: Criterion, t: np.ndarray, y: np.ndarray, a: float, b: float, label: bool) -> None:
    """The limit of ``crit`` on its signal's axes for the window a..b (s): a level line where the
    limit is a level of the signal, a time line where it is a time, else its value as text."""
    gid = f"limit:{crit.name}"
    o = crit.options
    scale = crit.scale if crit.kind == "pu" else 1.0
    bounds = [v for v in (crit.min, crit.max) if v is not None]
    span = o.get("final_span", 5.0)

    def level(spec) -> float:
        """The reference level, NaN (nothing drawn) where the trace gives none: the judge names
        that criterion's error, the plot still shows the signal."""
        try:
            if spec == "final":
                return M.final_value(t, y, b, span)
            if spec is None or spec == "initial":
                return M.value_at(t, y, a)
            return float(spec)
        except (ValueError, TypeError):
            return np.nan

    def hline(v: float, x0: float = a, x1: float = b) -> None:
        if np.isfinite(v):
            ax.hlines(v, x0, x1, colors="tab:red", linestyles="--", lw=0.9, gid=gid)

    m = crit.metric
    levels = False
    if m == "final_value":
        for v in bounds:
            hline(v / scale, max(a, b - span), b)
        levels = True
    elif m in ("max_deviation", "swing", "overshoot", "peaks_above", "settling_time", "settling_ratio"):
        initial, final = level(o.get("initial", "initial")), level(o.get("final", "final"))
        if m == "max_deviation":
            ref = level(o.get("reference"))
            for v in bounds:
                dev = v / scale * (abs(ref) if o.get("relative") else 1.0)
                if o.get("direction", "both") in ("both", "up"):
                    hline(ref + dev)
                if o.get("direction", "both") in ("both", "down"):
                    hline(ref - dev)
        elif m == "swing":
            mid = float(np.nanmean(M.window(t, y, a, b)[1])) if np.any((t >= a) & (t <= b)) else np.nan
            for v in bounds:
                hline(mid + v / scale / 2.0)
                hline(mid - v / scale / 2.0)
        elif m == "overshoot":
            for v in bounds:
                hline(final + v / scale * (final - initial))
        elif m == "peaks_above":
            hline(o["level"] if "level" in o else final * (1.0 + o["level_rel"]))
        else:                                   # the band the settling time is measured to
            band = o["band"] if "band" in o else o["band_rel"] * abs(final - initial)
            hline(final + band)
            hline(final - band)
            if m == "settling_time":
                for v in bounds:
                    ax.axvline(a + v, color="tab:red", ls="-.", lw=0.9, gid=gid)
        levels = True
    elif m in ("dead_time", "flag_delay", "rise_time", "time_of_max"):
        for v in bounds:
            ax.axvline(a + v, color="tab:red", ls="-.", lw=0.9, gid=gid)
        levels = True
    if levels and not label:
        return
    lim = " .. ".join(f"{v:g}" for v in bounds) if len(bounds) == 2 else \
        (f"<= {crit.max:g}" if crit.max is not None else f">= {crit.min:g}")
    ax.annotate(f"{crit.name} {lim} {crit.unit or ''}".rstrip(), (a, 0.98), xycoords=("data", "axes fraction"),
                fontsize=5.5, va="top", ha="left", color="tab:red", gid=None if levels else gid)


def _intervals(mask: np.ndarray, t: np.ndarray) -> list[tuple[float, float]]:
    """(start, end) s of each run of True in ``mask``."""
    out = []
    edges = np.flatnonzero(np.diff(np.concatenate(([0], mask.astype(np.int8), [0]))))
    for i0, i1 in zip(edges[::2], edges[1::2]):
        out.append((float(t[i0]), float(t[min(i1, t.size - 1)])))
    return out


def injected_faults(scenario: Scenario, t_end: float) -> list[tuple[float, float, str]]:
    """(start, end, label) of each fault the scenario injects (``fault`` events; kind ``ok`` ends one)."""
    out, open_ = [], {}
    for e in sorted((e for e in scenario.events if e.action == "fault"), key=lambda e: e.tick):
        te = e.tick * scenario.period
        sig, kind = e.fields.get("signal"), e.fields.get("kind")
        if sig in open_:
            t0, label = open_.pop(sig)
            out.append((t0, te, label))
        if kind != "ok":
            open_[sig] = (te, f"injected: {sig} {kind}")
    out += [(t0, t_end, label) for t0, label in open_.values()]
    return out


def _mode_and_fault_strip(ax, trace: dict[str, np.ndarray], scenario: Scenario) -> None:
    t = trace["t"]
    t_end = float(t[-1]) if t.size else 0.0
    names = bus_names.value_names("FW_RPDO2_DigitalOut", "GovernorMode")
    mode = np.asarray(trace["mode"], dtype=float) if "mode" in trace else np.full(t.size, np.nan)
    colours = plt.get_cmap("tab10")
    changes = np.flatnonzero(np.diff(mode) != 0) + 1 if mode.size else np.array([], dtype=int)
    starts = np.concatenate(([0], changes)) if mode.size else np.array([], dtype=int)
    for i, i0 in enumerate(starts):
        i1 = starts[i + 1] if i + 1 < len(starts) else mode.size - 1
        code = mode[i0]
        if not np.isfinite(code):
            continue
        x0, x1 = float(t[i0]), float(t[i1])
        ax.broken_barh([(x0, max(x1 - x0, 1e-9))], (1.05, 0.9), facecolors=colours(int(code) % 10), gid="mode_strip")
        if x1 - x0 > 0.04 * max(t_end, 1e-9):
            ax.text(x0, 1.5, names.get(int(code), f"mode {int(code)}"), fontsize=6, va="center", ha="left")
    fw = next((c for c in ("faults", "fw_fault_mask") if c in trace), None)
    if fw is not None:
        word = np.nan_to_num(np.asarray(trace[fw], dtype=float))
        for x0, x1 in _intervals(word != 0, t):
            ax.broken_barh([(x0, max(x1 - x0, scenario.period))], (0.05, 0.4), facecolors="tab:red",
                           gid="fault_strip")
    for x0, x1, label in injected_faults(scenario, t_end):
        ax.broken_barh([(x0, max(x1 - x0, scenario.period))], (0.55, 0.4), facecolors="tab:purple",
                       gid="injected_fault")
        ax.text(x0, 0.75, label, fontsize=6, va="center", ha="left", color="white")
    ax.set_ylim(0.0, 2.0)
    ax.set_yticks([0.25, 0.75, 1.5], [f"fault word ({fw or 'n/a'})", "injected", "mode"], fontsize=6)
    ax.grid(True, axis="x", lw=0.3)


def _plain_axes(fn):
    """Axes made inside ``fn`` write every tick label in full: no offset notation."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with plt.rc_context({"axes.formatter.useoffset": False}):
            return fn(*args, **kwargs)
    return wrapper


@_plain_axes
def timeseries_figure(trace: dict[str, np.ndarray], scenario: Scenario, criteria=()) -> plt.Figure:
    """The time-series figure (the caller saves and closes it): panels, criteria, mode/fault strip."""
    criteria = list(criteria)
    t = trace["t"]
    panels = [p for p in PANELS if p[0] in trace
              and (p[0] != "blade" or float(np.nanmax(trace["blade"]) - np.nanmin(trace["blade"])) > 1e-6)]
    judged = [p[0] for p in panels]
    for c in criteria:                      # a judged signal without a panel of its own gets one
        if c.signal in trace and c.signal not in judged and c.metric not in STATIC_METRICS \
                and trace[c.signal].dtype != object:
            panels.append((c.signal, c.signal, ()))
            judged.append(c.signal)
    n = len(panels)
    fig, axes = plt.subplots(n + 1, 1, sharex=True, figsize=(9, 2.0 * n + 1.3), squeeze=False,
                             gridspec_kw={"height_ratios": [1.0] * n + [0.45]})
    for ax, (col, label, extra) in zip(axes[:n, 0], panels):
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
    t_end = float(t[-1]) if t.size else 0.0
    for c in criteria:
        if c.signal not in judged or c.metric in STATIC_METRICS:
            continue
        ax = axes[judged.index(c.signal), 0]
        y = np.asarray(trace[c.signal], dtype=float)
        for i, (a, b) in enumerate(_criterion_windows(c, t_end)):
            ax.axvspan(a, b, color="tab:olive", alpha=0.08, lw=0, gid=f"window:{c.name}")
            _limit_artists(ax, c, t, y, a, b, label=i == 0)     # its name and limit once
    strip = axes[n, 0]
    _mode_and_fault_strip(strip, trace, scenario)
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
    return fig


def timeseries(trace: dict[str, np.ndarray], scenario: Scenario, out: Path, criteria=()) -> Path:
    fig = timeseries_figure(trace, scenario, criteria)
    path = out / "timeseries.png"
    files.atomic_savefig(fig, path, dpi=DPI)
    plt.close(fig)
    return path


@_plain_axes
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


@_plain_axes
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
    paths = [timeseries(trace, scenario, out, criteria)]
    done_static = False
    for c in criteria:
        if c.metric in STATIC_METRICS and not done_static:
            paths.append(static_characteristic(trace, scenario, c, out))
            done_static = True
        if c.windows and len(c.windows) >= 2 and c.signal in trace:
            paths.append(comparison(trace, scenario, c, out, window_labels(scenario, c)))
    return paths
