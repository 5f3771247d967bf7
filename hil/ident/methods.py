r"""The seed's other estimators on the same test segments, for comparison (seed 001 ch. 2-4).

For an open-loop segment (the PRBS itself drives the gate):

* COR: pulse responses u -> stroke, u -> head and u -> power (grid) or
  speed (isolated) at the PRBS clock, from the M-sequence's known
  autocorrelation (correlation.py);
* Hankel realization (seed eqs. 1-2-26/27) of the stroke and head pulse
  responses and COR-LS on the same correlation functions, each converted by
  the ZOH inverse: the servo time constant and the column's time constant
  e_qh T_w / (1 + e_qh r_f) as the non-parametric route sees them.

For every segment:

* LS on the water-column regression (the IV stage without instruments):
  the bias the stroke's measurement noise puts into plain least squares;
* RLS (lambda = 1) on the servomotor regression: its trajectory (plotted)
  ends on the batch LS estimate.

In a closed-loop segment the gate command is not the PRBS, so COR on it
would identify the closed loop; COR is then run from the set-point PRBS to
the outputs and labelled as the closed-loop response.
"""
from __future__ import annotations

import numpy as np

from hil.ident.convert import NonPhysicalFit, hankel_realization, zoh_to_continuous
from hil.ident.correlation import CorResult, cor_impulse, cor_ls
from hil.ident.least_squares import ls, regression, rls
from hil.ident.prbs import bits
from hil.ident.record import Segment

__all__ = ["cor_channels", "compare_methods"]


def _sample_bits(seg: Segment, name: str) -> np.ndarray:
    """The signal at each bit boundary: the plant acts on the command of tick k from tick k + 1, so
    the sample at the start of bit b reflects the bits before b exactly (a ZOH at the clock rate)."""
    v = seg.signals[name]
    return v[np.arange(0, min(seg.ticks, v.size), seg.clock)]


def cor_channels(seg: Segment) -> dict[str, CorResult]:
    """COR pulse responses of the segment's outputs to its PRBS (clock rate)."""
    nbits = seg.ticks // seg.clock
    u = bits(seg.n, seg.seed, nbits) * seg.amplitude
    outs = ["gate", "head"] + (["power"] if seg.phase == "grid" else ["speed"])
    res = {}
    for name in outs:
        y = _sample_bits(seg, name)
        m = min(u.size, y.size)
        res[name] = cor_impulse(u[:m], y[:m], seg.n, seg.amplitude, seg.clock * seg.period)
    return res


def _time_constants(a, b, T) -> list[float]:
    num, den, _ = zoh_to_continuous(a, b, T)
    poles = np.roots(den)
    return sorted((float(-1.0 / p.real) for p in poles if abs(p.imag) < 1e-9 and p.real < 0), reverse=True)


def compare_methods(seg: Segment, cor: dict[str, CorResult] | None) -> dict:
    """Estimates of the servo and column time constants by the other methods (see the module doc)."""
    out: dict = {"segment": seg.index, "phase": seg.phase, "loop": seg.loop}
    T = seg.period
    if cor is not None:
        dt = seg.clock * T
        for name, order in (("gate", 1), ("head", 2)):
            g = cor[name].g
            entry = {}
            try:
                a, b = hankel_realization(g, order)
                entry["hankel_time_constants_s"] = _time_constants(a, b, dt)
            except (NonPhysicalFit, np.linalg.LinAlgError, ValueError) as exc:
                entry["hankel_time_constants_s"] = f"no physical realization: {exc}"
            try:
                a, b = cor_ls(cor[name], seg.n, seg.amplitude, order, order)
                entry["cor_ls_time_constants_s"] = _time_constants(a, b, dt)
            except (NonPhysicalFit, np.linalg.LinAlgError, ValueError) as exc:
                entry["cor_ls_time_constants_s"] = f"no physical realization: {exc}"
            entry["step_gain"] = float(np.sum(g[: len(g) * 3 // 4]))
            out[f"cor_{name}"] = entry
    u, y, h = seg.signals["u"], seg.signals["gate"], seg.signals["head"]
    reg = regression(y, [u], 1, 1, 1, offset=True)
    r = rls(reg)
    f = ls(reg)
    out["servo_ls_T_y_s"] = float(-T / np.log(-f.theta[0])) if -1 < f.theta[0] < 0 else None
    out["servo_rls_T_y_s"] = float(-T / np.log(-r.theta[0])) if -1 < r.theta[0] < 0 else None
    out["servo_rls_trajectory"] = r.extra["trajectory"][:, :2]
    creg = regression(h, [y], 1, 2, 0, offset=True)
    c = ls(creg)
    out["column_ls_pole_z"] = float(-c.theta[0])
    out["column_ls_time_constant_s"] = float(-T / np.log(-c.theta[0])) if -1 < c.theta[0] < 0 else None
    return out
