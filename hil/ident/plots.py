"""Plots of an identification (matplotlib, Agg): pulse responses, Bode, step responses, residual
autocorrelation with its confidence band, the RLS trajectory.  Each function writes one PNG and
returns its path."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import signal  # noqa: E402

from hil.ident.validate import bode  # noqa: E402

__all__ = ["impulse_plot", "bode_plot", "step_plot", "residual_plot", "rls_plot", "CHANNELS"]

# (label, input index, output name, bus) over hil.plant's state space (inputs y_cmd, m_g0)
CHANNELS = (("gate command -> stroke (servo)", "y", False),
            ("gate command -> head (column)", "h", True),
            ("gate command -> power, grid (turbine)", "m_t", True),
            ("gate command -> speed, isolated (rotor)", "x", False))


def impulse_plot(cors: dict, models: dict, truths: dict, path: Path, title: str) -> Path:
    """cors: name -> CorResult; models / truths: name -> pulse response arrays (same clock)."""
    fig, axes = plt.subplots(len(cors), 1, figsize=(8, 2.4 * len(cors)), squeeze=False)
    for ax, (name, c) in zip(axes[:, 0], cors.items()):
        t = np.arange(c.g.size) * c.dt
        ax.plot(t, c.g, ".", ms=3, label="COR (M-sequence)")
        if np.all(np.isfinite(c.stderr)):
            ax.fill_between(t, c.g - 2 * c.stderr, c.g + 2 * c.stderr, alpha=0.25, label="COR +-2 s.e.")
        if name in models:
            ax.plot(t, models[name][:t.size], "-", lw=1.2, label="identified model")
        if name in truths:
            ax.plot(t, truths[name][:t.size], "--", lw=1.0, label="true linearization")
        ax.set_ylabel(f"g, {name}")
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("lag, s")
    axes[0, 0].legend(fontsize=7)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.1, top=0.92, hspace=0.35, wspace=0.3)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def _ss_pair(ss_id_fn, ss_tr_fn, bus):
    return ss_id_fn(bus), (ss_tr_fn(bus) if ss_tr_fn else None)


def bode_plot(ss_id_fn, ss_tr_fn, path: Path) -> Path:
    """ss_*_fn(bus) -> hil.plant StateSpace; identified against the true linearization."""
    w = np.logspace(-3, 1.5, 150)
    fig, axes = plt.subplots(2, len(CHANNELS), figsize=(14, 5.5))
    for j, (label, out, bus) in enumerate(CHANNELS):
        sid, stru = _ss_pair(ss_id_fn, ss_tr_fn, bus)
        for ss, style, lab in ((sid, "-", "identified"), (stru, "--", "true")):
            if ss is None:
                continue
            mag, ph = bode(ss, 0, ss.outputs.index(out), w)
            axes[0, j].loglog(w, mag, style, label=lab)
            axes[1, j].semilogx(w, ph, style, label=lab)
        top = max(line.get_ydata().max() for line in axes[0, j].get_lines())
        axes[0, j].set_ylim(top * 1e-4, top * 3.0)      # four decades: a zero at s = 0 would span many
        axes[0, j].set_title(label, fontsize=8)
        axes[1, j].set_xlabel("rad/s")
        for ax in axes[:, j]:
            ax.minorticks_off()
            ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("|G|")
    axes[1, 0].set_ylabel("phase, deg")
    axes[0, 0].legend(fontsize=7)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.1, top=0.92, hspace=0.35, wspace=0.3)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def step_plot(ss_id_fn, ss_tr_fn, path: Path, horizon: float = 40.0) -> Path:
    t = np.linspace(0.0, horizon, 400)
    fig, axes = plt.subplots(1, len(CHANNELS), figsize=(14, 3.2))
    for j, (label, out, bus) in enumerate(CHANNELS):
        sid, stru = _ss_pair(ss_id_fn, ss_tr_fn, bus)
        for ss, style, lab in ((sid, "-", "identified"), (stru, "--", "true")):
            if ss is None:
                continue
            k = ss.outputs.index(out)
            _, yv = signal.step((ss.A, ss.B[:, :1], ss.C[k:k + 1], ss.D[k:k + 1, :1]), T=t)
            axes[j].plot(t, yv, style, label=lab)
        axes[j].set_title(label.replace("gate command", "unit gate step"), fontsize=8)
        axes[j].set_xlabel("s")
        axes[j].grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.1, top=0.92, hspace=0.35, wspace=0.3)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def residual_plot(stages: list, path: Path) -> Path:
    """Normalized residual autocorrelation of each stage with its band."""
    n = len(stages)
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.7 * n), squeeze=False)
    for ax, s in zip(axes[:, 0], stages):
        w = s.white
        ax.vlines(w["lags"], 0.0, w["r"], lw=2.0)
        ax.axhline(w["band"], color="r", lw=0.8)
        ax.axhline(-w["band"], color="r", lw=0.8)
        ax.set_ylabel(f"{s.name}\n(test {s.segment + 1})", fontsize=7)
        ax.grid(alpha=0.3)
    axes[0, 0].set_title(f"residual autocorrelation, {int(100 * stages[0].white['confidence'])} % band")
    axes[-1, 0].set_xlabel("lag, ticks")
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.1, top=0.92, hspace=0.35, wspace=0.3)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def rls_plot(trajectory: np.ndarray, period: float, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 3))
    t = np.arange(trajectory.shape[0]) * period
    ax.plot(t, trajectory[:, 0], label="a_1")
    ax.plot(t, trajectory[:, 1], label="b_0")
    ax.set_ylim(-1.2, 1.2)
    ax.set_xlabel("s from the test start")
    ax.set_title("RLS (lambda = 1) of the servomotor regression")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.1, top=0.92, hspace=0.35, wspace=0.3)
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
