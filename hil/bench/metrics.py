"""Acceptance metrics of governor tests, as pure functions over numpy arrays.

The definitions follow the governor test practice of GB/T 9652.1/.2,
IEC 60308 and IEC 61362 (seed 002, ch. 10 "调速器的调整与试验"):

* overshoot (超调量) of a step, as a fraction of the step size;
* number of overshoots (超调次数): excursions beyond a band around the final
  value, alternating sides, after the response first crosses the final value;
* number of peaks above a level (e.g. speed above 3 % over the final speed
  after a load rejection, "超过稳态转速3%以上的波峰");
* settling time (调节时间): from the disturbance until the signal enters a
  band around its final value and stays in it;
* rise time (10 % -> 90 % of the step);
* servomotor dead time (接力器不动时间): from the disturbance until the
  servomotor stroke has moved by more than a threshold;
* maximum deviation from a reference;
* steady-state error against the droop line;
* swing (摆动值): peak-to-peak over a window;
* permanent droop b_p (永态转差系数) and speed dead band i_x (转速死区)
  measured from a static characteristic.

Every function takes time `t` in s and a signal `y` (per-unit unless said
otherwise) as 1-D arrays of equal length, sorted in time, and returns a float
(or an int for counts). `math.inf` means "never happened" (e.g. never
settled); `math.nan` means the window held no samples. A NaN sample in the
evaluated window, or a NaN reference, is a ValueError naming the metric: a
measurement that is not a number is never turned into a figure (a comparison
with NaN is always false, so it would read as "never exceeded"). No function
mutates its inputs.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = [
    "window",
    "value_at",
    "final_value",
    "overshoot",
    "count_overshoots",
    "count_peaks_above",
    "settling_time",
    "rise_time",
    "dead_time",
    "max_deviation",
    "time_of_max",
    "steady_state_droop_error",
    "swing",
    "itae",
    "flag_delay",
    "plateau_means",
    "settle_time",
    "settled_plateau_means",
    "static_characteristic",
    "permanent_droop",
    "dead_band",
]


def _arrays(t, y) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape:
        raise ValueError(f"t and y must be 1-D arrays of equal length, got {t.shape} and {y.shape}")
    return t, y


def window(t, y, t0: float = -math.inf, t1: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
    """The samples with t0 <= t <= t1."""
    t, y = _arrays(t, y)
    keep = (t >= t0) & (t <= t1)
    return t[keep], y[keep]


def _numbers(what: str, yw: np.ndarray, *refs: float) -> np.ndarray:
    """`yw` unchanged; ValueError when a sample in it (or a reference value) is NaN."""
    bad = int(np.count_nonzero(np.isnan(yw)))
    if bad:
        raise ValueError(f"{what}: {bad} of {yw.size} samples in the window are NaN (not a number)")
    if any(math.isnan(r) for r in refs):
        raise ValueError(f"{what}: the reference value is NaN (its own window held no number)")
    return yw


def _checked(what: str, t, y, t0: float = -math.inf, t1: float = math.inf,
             *refs: float) -> tuple[np.ndarray, np.ndarray]:
    """window() with the NaN check of _numbers."""
    tw, yw = window(t, y, t0, t1)
    return tw, _numbers(what, yw, *refs)


def value_at(t, y, at: float) -> float:
    """Last sample at or before `at` (the value just before a disturbance applied at `at`)."""
    t, y = _arrays(t, y)
    if not y.size:
        return math.nan
    v = float(y[max(0, int(np.searchsorted(t, at, side="right")) - 1)])
    if math.isnan(v):
        raise ValueError(f"value_at: the sample at t = {at:g} s is NaN (not a number)")
    return v


def final_value(t, y, t1: float = math.inf, span: float = 5.0) -> float:
    """Mean over the last `span` s up to t1 (the steady value the response settles to)."""
    t, y = _arrays(t, y)
    end = min(t1, float(t[-1])) if t.size else t1
    _, yw = _checked("final_value", t, y, end - span, end)
    return float(np.mean(yw)) if yw.size else math.nan


def overshoot(t, y, t0: float, initial: float, final: float) -> float:
    """Overshoot of a step from `initial` to `final` after t0, as a fraction of |final - initial|.

    0 when the response never passes the final value.
    """
    step = final - initial
    if step == 0.0:
        raise ValueError("overshoot: the step size (final - initial) is zero")
    _, yw = _checked("overshoot", t, y, t0, math.inf, initial, final)
    if yw.size == 0:
        return math.nan
    beyond = (yw - final) / step  # > 0 means past the final value in the step direction
    return float(max(0.0, np.max(beyond)))


def _excursions(dev: np.ndarray, band: float) -> list[tuple[int, float]]:
    """Excursions of `dev` beyond +-band, merged per side: [(side, peak |dev|), ...].

    A new excursion starts only when the signal leaves the band on the side
    opposite to the previous excursion (re-entering and leaving on the same
    side, as noise does, is the same excursion).
    """
    out: list[tuple[int, float]] = []
    side_of = np.where(dev > band, 1, np.where(dev < -band, -1, 0))
    for i in np.flatnonzero(side_of):
        side = int(side_of[i])
        mag = abs(float(dev[i]))
        if out and out[-1][0] == side:
            if mag > out[-1][1]:
                out[-1] = (side, mag)
        else:
            out.append((side, mag))
    return out


def count_overshoots(t, y, t0: float, initial: float, final: float, band: float) -> int:
    """Number of overshoots (超调次数) after t0 beyond +-band around `final`.

    The response approaches `final` from the `initial` side; every excursion
    beyond the band after it first crosses `final` counts once, alternate
    sides counting separately (an up-swing and the following down-swing are
    two overshoots).
    """
    if band < 0:
        raise ValueError("count_overshoots: band must be >= 0")
    _, yw = _checked("count_overshoots", t, y, t0, math.inf, initial, final)
    dev = yw - final
    start_side = 1.0 if initial > final else -1.0
    crossed = np.flatnonzero(dev * start_side <= 0.0)
    if crossed.size == 0:
        return 0
    return len(_excursions(dev[crossed[0]:], band))


def count_peaks_above(t, y, t0: float, level: float, hysteresis: float = 0.0) -> int:
    """Number of separate excursions of y above `level` after t0 (each peak counts once).

    An excursion ends when y falls below level - hysteresis (noise riding on
    the level is one peak, not many).
    """
    _, yw = _checked("count_peaks_above", t, y, t0, math.inf, level)
    count = 0
    above = False
    for v in yw:
        if not above and v > level:
            above = True
            count += 1
        elif above and v < level - hysteresis:
            above = False
    return count


def settling_time(t, y, t0: float, final: float, band: float, t1: float = math.inf) -> float:
    """Time from t0 until |y - final| <= band for good (up to t1), in s.

    0 if y is in the band for the whole window; inf if it is outside at the end.
    """
    if band < 0:
        raise ValueError("settling_time: band must be >= 0")
    tw, yw = _checked("settling_time", t, y, t0, t1, final)
    if tw.size == 0:
        return math.nan
    outside = np.flatnonzero(np.abs(yw - final) > band)
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == tw.size - 1:
        return math.inf
    return float(tw[last + 1] - t0)


def rise_time(t, y, t0: float, initial: float, final: float, low: float = 0.1, high: float = 0.9) -> float:
    """Time for y to go from low to high fraction of the step (first crossings), in s."""
    step = final - initial
    if step == 0.0:
        raise ValueError("rise_time: the step size (final - initial) is zero")
    tw, yw = _checked("rise_time", t, y, t0, math.inf, initial, final)
    frac = (yw - initial) / step
    i_low = np.flatnonzero(frac >= low)
    i_high = np.flatnonzero(frac >= high)
    if i_low.size == 0 or i_high.size == 0:
        return math.inf
    return float(tw[i_high[0]] - tw[i_low[0]])


def dead_time(t, y, t0: float, threshold: float, reference: float | None = None) -> float:
    """Servomotor dead time (接力器不动时间): from t0 until |y - reference| > threshold, in s.

    `reference` defaults to the value just before t0. inf if y never moves.
    """
    if threshold <= 0:
        raise ValueError("dead_time: threshold must be > 0")
    ref = value_at(t, y, t0) if reference is None else reference
    tw, yw = _checked("dead_time", t, y, t0, math.inf, ref)
    moved = np.flatnonzero(np.abs(yw - ref) > threshold)
    if moved.size == 0:
        return math.inf
    return float(tw[moved[0]] - t0)


def max_deviation(t, y, reference: float, t0: float = -math.inf, t1: float = math.inf,
                  direction: str = "both") -> float:
    """Largest deviation of y from `reference` in [t0, t1].

    direction: "both" -> max |y - ref|; "up" -> max(y - ref); "down" -> max(ref - y).
    """
    _, yw = _checked("max_deviation", t, y, t0, t1, reference)
    if yw.size == 0:
        return math.nan
    dev = yw - reference
    if direction == "both":
        return float(np.max(np.abs(dev)))
    if direction == "up":
        return float(np.max(dev))
    if direction == "down":
        return float(np.max(-dev))
    raise ValueError(f"max_deviation: direction must be both, up or down, got {direction!r}")


def time_of_max(t, y, t0: float = -math.inf, t1: float = math.inf) -> float:
    """Time from t0 to the (first) maximum of y in [t0, t1], in s."""
    tw, yw = _checked("time_of_max", t, y, t0, t1)
    if tw.size == 0:
        return math.nan
    return float(tw[int(np.argmax(yw))] - (t0 if math.isfinite(t0) else tw[0]))


def steady_state_droop_error(x_before: float, x_after: float, s_before: float, s_after: float,
                             droop: float) -> float:
    """Steady-state speed error against the droop line, pu (signed).

    With permanent droop b_p (on stroke) or e_p (on power), a change of the
    droop signal by ds moves the steady speed by dx = -droop * ds. Returns
    measured dx minus expected dx.
    """
    expected = -droop * (s_after - s_before)
    return float((x_after - x_before) - expected)


def swing(t, y, t0: float = -math.inf, t1: float = math.inf) -> float:
    """Peak-to-peak value of y in [t0, t1] (摆动值; ±a swing is 2a peak-to-peak)."""
    _, yw = _checked("swing", t, y, t0, t1)
    if yw.size == 0:
        return math.nan
    return float(np.max(yw) - np.min(yw))


def itae(t, y, t0: float, reference: float, t1: float = math.inf) -> float:
    """Integral of time-weighted absolute error, ∫ (t - t0) |y - ref| dt over [t0, t1] (pu·s²)."""
    tw, yw = _checked("itae", t, y, t0, t1, reference)
    if tw.size < 2:
        return math.nan
    f = (tw - t0) * np.abs(yw - reference)
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(tw)))


def flag_delay(t, flag, t0: float) -> float:
    """Time from t0 until `flag` first becomes nonzero (a fault or status bit), in s; inf if never."""
    tw, fw = _checked("flag_delay", t, flag, t0)
    on = np.flatnonzero(fw != 0)
    if on.size == 0:
        return math.inf
    return float(tw[on[0]] - t0)


def plateau_means(t, y, edges, hold: float) -> np.ndarray:
    """Mean of y over the last `hold` s before each of edges[1:] (steady value of each plateau).

    `edges` are the times where a stepped input changes, plus the end time;
    plateau i lies between edges[i] and edges[i+1].
    """
    t, y = _arrays(t, y)
    edges = np.asarray(edges, dtype=float)
    out = np.empty(max(0, edges.size - 1))
    for i in range(out.size):
        lo = max(edges[i], edges[i + 1] - hold)
        _, yw = _checked(f"plateau_means (plateau {i + 1} of {out.size})", t, y, lo, edges[i + 1] - 1e-9)
        out[i] = float(np.mean(yw)) if yw.size else math.nan
    return out


def settle_time(t, y, t0: float, t1: float, span: float, drift: float) -> float:
    """First time s in [t0 + span, t1] at which y has settled: peak to peak over [s - span, s] <= drift.

    The settle criterion of a stepped steady-state test: the signal is steady when it moves by
    no more than `drift` within `span` s (on a noisy measurement `drift` must exceed the noise's
    own peak to peak). inf when y does not settle within the window; NaN samples are a ValueError.
    """
    if span <= 0 or drift < 0:
        raise ValueError(f"settle_time: span must be > 0 s and drift >= 0, got {span!r}, {drift!r}")
    tw, yw = _checked("settle_time", t, y, t0, t1)
    if tw.size < 2:
        return math.inf
    dt = float(np.median(np.diff(tw)))
    n = int(round(span / dt)) + 1 if dt > 0 else tw.size + 1   # samples covering span s
    if n > tw.size:
        return math.inf
    windows = np.lib.stride_tricks.sliding_window_view(yw, n)
    calm = np.flatnonzero(windows.max(axis=1) - windows.min(axis=1) <= drift)
    if calm.size == 0:
        return math.inf
    return float(tw[calm[0] + n - 1])


def settled_plateau_means(t, x, y, edges, hold: float, span: float, drift: float,
                          timeout: float = math.inf) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plateau means of a stepped test sampled once each plateau has settled.

    Plateau i lies between edges[i] and edges[i+1] (the times the stepped input changes, plus
    the end time). It is sampled over [s_i, s_i + hold], s_i = settle_time of the response `y`
    (the servomotor stroke) with `span`/`drift`, looked for from edges[i]; a plateau whose
    response does not settle within `timeout` s of its step, or too late to be held for `hold`
    s before the next step, is a ValueError naming it (the test then waited in vain: lengthen
    the plateau, or the unit does not come to rest). Returns (x means, y means, s_i).
    """
    t, x = _arrays(t, x)
    _, y = _arrays(t, y)
    edges = np.asarray(edges, dtype=float)
    n = max(0, edges.size - 1)
    xm, ym, settled = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        start, end = float(edges[i]), float(edges[i + 1])
        latest = min(end - hold, start + timeout)
        s_i = settle_time(t, y, start, latest, span, drift) if latest > start else math.inf
        if not math.isfinite(s_i):
            raise ValueError(f"settled_plateau_means: plateau {i + 1} of {n} (step at t = {start:g} s) did not settle "
                             f"(stroke peak to peak <= {drift:g} over {span:g} s) by t = {latest:g} s (the timeout: {timeout:g} s "
                             f"after its step, or its end less the {hold:g} s hold)")
        _, xw = _checked(f"settled_plateau_means (plateau {i + 1})", t, x, s_i, s_i + hold)
        _, yw = _checked(f"settled_plateau_means (plateau {i + 1})", t, y, s_i, s_i + hold)
        xm[i], ym[i], settled[i] = float(np.mean(xw)), float(np.mean(yw)), s_i
    return xm, ym, settled


def static_characteristic(x_levels, y_levels) -> dict[str, float]:
    """Fit the static characteristic y = y0 - (x - x0)/b_p from plateau means.

    x_levels: steady speed (frequency) of each plateau, pu; y_levels: steady
    servomotor stroke, pu. The input must go up then down (or down then up)
    through the same levels. Returns b_p (permanent droop, = -dx/dy of the
    least-squares line), i_x (speed dead band: the largest gap in frequency
    between the rising and the falling branch at the same stroke,
    = b_p * max |y_up - y_down| at equal x), and epsilon (the nonlinearity:
    largest distance of a point from the fitted line in stroke, as a fraction
    of the stroke range covered).
    """
    x = np.asarray(x_levels, dtype=float)
    y = np.asarray(y_levels, dtype=float)
    if x.size < 3 or x.shape != y.shape:
        raise ValueError("static_characteristic: need >= 3 plateaus of (speed, stroke)")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("static_characteristic: a plateau has no samples")
    if np.ptp(x) <= 1e-12 * max(1.0, float(np.max(np.abs(x)))):
        raise ValueError(f"static_characteristic: the speed is the same on every plateau ({x[0]:g}): "
                         "the stepped input did not reach the unit")
    if np.ptp(y) <= 1e-12:
        raise ValueError(f"static_characteristic: the stroke is the same on every plateau ({y[0]:g}): "
                         "the governor did not respond (tripped, or not regulating)")
    slope, intercept = np.polyfit(y, x, 1)  # x = slope*y + c, b_p = -slope
    b_p = float(-slope)
    # Branches: split at the turning point of x.
    turn = int(np.argmax(x)) if x[1] > x[0] else int(np.argmin(x))
    up_x, up_y = x[: turn + 1], y[: turn + 1]
    dn_x, dn_y = x[turn:], y[turn:]
    gap = 0.0
    for xi, yi in zip(dn_x, dn_y):
        # the rising-branch stroke at the same speed (linear interpolation)
        order = np.argsort(up_x)
        if up_x.size >= 2 and up_x.min() <= xi <= up_x.max():
            gap = max(gap, abs(float(np.interp(xi, up_x[order], up_y[order])) - yi))
    span = float(np.max(y) - np.min(y))
    resid = y - (x - intercept) / slope if slope != 0 else np.zeros_like(y)
    eps = float(np.max(np.abs(resid)) / span) if span > 0 else math.nan
    return {"b_p": b_p, "i_x": abs(b_p) * gap, "epsilon": eps}


def permanent_droop(x_levels, y_levels) -> float:
    """Measured permanent droop b_p from a static characteristic (see static_characteristic)."""
    return static_characteristic(x_levels, y_levels)["b_p"]


def dead_band(x_levels, y_levels) -> float:
    """Measured speed dead band i_x, pu, from a static characteristic (see static_characteristic)."""
    return static_characteristic(x_levels, y_levels)["i_x"]
