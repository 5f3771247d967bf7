"""Adaptive gain table (seed 000, "自适应采样调节器").

Offline, optimal regulating parameters are computed per operating
sub-region and stored as a table over a head x power grid; on line the
measured operating point is located in its sub-region and the parameters
are interpolated from the surrounding grid values (bilinear here), clamped
at the table edges, and handed to the PID kernel through its bumpless
``set_gains``.

As in the seed the table holds (Kp, Ki, Kd) -- Ki = Kp/T_I [1/s],
Kd = Kp T_D [s] -- which interpolate more evenly than the time constants
(Ki = 0 means no integral action, T_I = inf).  :meth:`AdaptiveGainTable.
from_time_constants` builds one from (Kp, T_I, T_D) tables.
"""

from __future__ import annotations

import math
from bisect import bisect_right

import numpy as np

__all__ = ["BilinearTable", "AdaptiveGainTable"]


def _axis(name: str, values) -> tuple[float, ...]:
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: axis must be a sequence of numbers") from None
    if a.ndim != 1 or a.size < 2:
        raise ValueError(f"{name}: axis must be 1-D with at least 2 points, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: axis values must be finite")
    with np.errstate(over="ignore"):
        steps = np.diff(a)
    if not np.all(steps > 0.0):
        raise ValueError(f"{name}: axis must be strictly increasing")
    if not np.all(np.isfinite(steps)):      # a step beyond the doubles: the fractions would be NaN
        raise ValueError(f"{name}: axis steps must be finite")
    return tuple(float(v) for v in a)


def _grid(name: str, values, n0: int, n1: int, lo: float | None = None) -> tuple[tuple[float, ...], ...]:
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: table must be a 2-D array of numbers") from None
    if a.shape != (n0, n1):
        raise ValueError(f"{name}: table shape must be ({n0}, {n1}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: table values must be finite")
    if lo is not None and np.any(a < lo):
        raise ValueError(f"{name}: table values must be >= {lo}")
    return tuple(tuple(float(v) for v in row) for row in a)


class BilinearTable:
    """z = f(u, v) on a rectangular grid; bilinear; clamped at the edges.

    ``values[i][j]`` is f(u_axis[i], v_axis[j]).  ``lookup(u, v)`` returns
    the value and sets ``clamped`` when (u, v) lay outside the grid.  The
    index search uses ``bisect`` on stored tuples: nothing is allocated.
    """

    __slots__ = ("u_axis", "v_axis", "values", "clamped", "_i", "_j", "_fu", "_fv")

    def __init__(self, u_axis, v_axis, values, *, name: str = "table",
                 u_name: str = "u", v_name: str = "v", lo: float | None = None) -> None:
        self.u_axis = _axis(f"{name}.{u_name}", u_axis)
        self.v_axis = _axis(f"{name}.{v_name}", v_axis)
        self.values = _grid(name, values, len(self.u_axis), len(self.v_axis), lo)
        self.clamped = False
        self._i = 0
        self._j = 0
        self._fu = 0.0
        self._fv = 0.0

    def locate(self, u: float, v: float) -> None:
        """Find the cell and the fractions for (u, v) (finite inputs)."""
        ua = self.u_axis
        va = self.v_axis
        clamped = False
        if u <= ua[0]:
            clamped = u < ua[0]
            u = ua[0]
        elif u >= ua[-1]:
            clamped = u > ua[-1]
            u = ua[-1]
        if v <= va[0]:
            clamped = clamped or v < va[0]
            v = va[0]
        elif v >= va[-1]:
            clamped = clamped or v > va[-1]
            v = va[-1]
        i = bisect_right(ua, u) - 1
        if i > len(ua) - 2:
            i = len(ua) - 2
        j = bisect_right(va, v) - 1
        if j > len(va) - 2:
            j = len(va) - 2
        self._i = i
        self._j = j
        self._fu = (u - ua[i]) / (ua[i + 1] - ua[i])
        self._fv = (v - va[j]) / (va[j + 1] - va[j])
        self.clamped = clamped

    def interp(self, values) -> float:
        """Interpolate a grid of the same shape at the last located point."""
        i = self._i
        j = self._j
        fu = self._fu
        fv = self._fv
        r0 = values[i]
        r1 = values[i + 1]
        a = r0[j] + fv * (r0[j + 1] - r0[j])
        b = r1[j] + fv * (r1[j + 1] - r1[j])
        return a + fu * (b - a)

    def lookup(self, u: float, v: float) -> float:
        self.locate(u, v)
        return self.interp(self.values)


class AdaptiveGainTable:
    """Optimal (Kp, Ki, Kd) over head x power, interpolated on line.

    ``heads`` (pu of rated head) and ``powers`` (pu of rated power) are
    strictly increasing axes; ``kp``, ``ki`` [1/s], ``kd`` [s] are tables of
    shape (len(heads), len(powers)) with kp > 0, ki >= 0, kd >= 0.
    ValueError (naming the table) on anything else.

    ``update(head, power)`` interpolates at the operating point and stores
    the result in ``kp``/``ti``/``td`` (the PID kernel's parameters, T_I =
    Kp/Ki, T_D = Kd/Kp); it returns False and keeps the last values when an
    input is not finite or the interpolated gains are not a kernel's (Kp
    outside (0, inf), T_I = 0, T_D = inf: rounding in an extreme table).  ``clamped`` tells the point was outside the grid.
    """

    __slots__ = ("_grid", "_kp", "_ki", "_kd", "kp", "ti", "td", "clamped")

    def __init__(self, heads, powers, kp, ki, kd) -> None:
        self._grid = BilinearTable(heads, powers, kp, name="adaptive.kp",
                                   u_name="heads", v_name="powers")
        n0 = len(self._grid.u_axis)
        n1 = len(self._grid.v_axis)
        if min(min(r) for r in self._grid.values) <= 0.0:
            raise ValueError("adaptive.kp: table values must be > 0")
        # working copies (rows allocated here once): the self-tuning governor retunes cells
        self._kp = [list(r) for r in self._grid.values]
        self._ki = [list(r) for r in _grid("adaptive.ki", ki, n0, n1, 0.0)]
        self._kd = [list(r) for r in _grid("adaptive.kd", kd, n0, n1, 0.0)]
        self.clamped = False
        self.kp = 0.0
        self.ti = math.inf
        self.td = 0.0
        self.update(self._grid.u_axis[0], self._grid.v_axis[0])

    @classmethod
    def from_time_constants(cls, heads, powers, kp, ti, td) -> "AdaptiveGainTable":
        """Build from Kp, T_I [s] (inf = no integral), T_D [s] tables."""
        kp_a = np.asarray(kp, dtype=float)
        ti_a = np.asarray(ti, dtype=float)
        td_a = np.asarray(td, dtype=float)
        if kp_a.shape != ti_a.shape or kp_a.shape != td_a.shape:
            raise ValueError(f"adaptive: kp, ti, td tables must have one shape, got "
                             f"{kp_a.shape}, {ti_a.shape}, {td_a.shape}")
        if np.any(np.isnan(ti_a)) or np.any(ti_a <= 0.0):
            raise ValueError("adaptive.ti: table values must be > 0 (inf = no integral)")
        with np.errstate(divide="ignore"):
            ki = np.where(np.isinf(ti_a), 0.0, kp_a / ti_a)
        return cls(heads, powers, kp_a, ki, kp_a * td_a)

    @property
    def heads(self) -> tuple[float, ...]:
        return self._grid.u_axis

    @property
    def powers(self) -> tuple[float, ...]:
        return self._grid.v_axis

    def update(self, head: float, power: float) -> bool:
        if head != head or power != power or head in (math.inf, -math.inf) \
                or power in (math.inf, -math.inf):
            return False
        g = self._grid
        g.locate(head, power)
        kp = g.interp(self._kp)
        ki = g.interp(self._ki)
        kd = g.interp(self._kd)
        # kernel gains only: rounding in an extreme (valid) table can give Kp = 0, T_I = 0 or
        # T_D = inf, and a retuned NaN corner a NaN; those keep the last gains
        if not 0.0 < kp < math.inf:
            return False
        ti = kp / ki if ki > 0.0 else math.inf
        td = kd / kp
        if not (ti > 0.0 and td < math.inf):
            return False
        self.kp = kp
        self.ti = ti
        self.td = td
        self.clamped = g.clamped
        return True

    def cell_value(self, key: str, i: int, j: int) -> float:
        """The value of grid point (head i, power j) of table ``key`` ("kp", "ki", "kd")."""
        return {"kp": self._kp, "ki": self._ki, "kd": self._kd}[key][i][j]

    def retune(self, head: float, power: float, kp: float, ki: float, step_max: float,
               kp_lo: float, kp_hi: float, ki_lo: float, ki_hi: float) -> None:
        """Move the cell of the operating point (head, power) towards the gains (kp, ki).

        The cell is the grid rectangle the point lies in (clamped at the edges).
        Its four corners move by the minimum-norm correction that makes the
        interpolated gain at the point equal the target, corner c by w_c /
        sum(w^2) of it (w the bilinear weights), the correction first limited to
        step_max of the interpolated value and each corner then kept inside
        [lo, hi].  Kd is left as it is.  Finite inputs (the caller checks);
        nothing is allocated.
        """
        g = self._grid
        g.locate(head, power)
        i = g._i
        j = g._j
        fu = g._fu
        fv = g._fv
        w00 = (1.0 - fu) * (1.0 - fv)
        w01 = (1.0 - fu) * fv
        w10 = fu * (1.0 - fv)
        w11 = fu * fv
        inv = 1.0 / (w00 * w00 + w01 * w01 + w10 * w10 + w11 * w11)
        _retune_cell(self._kp, i, j, w00, w01, w10, w11, inv, g.interp(self._kp), kp, step_max, kp_lo, kp_hi)
        _retune_cell(self._ki, i, j, w00, w01, w10, w11, inv, g.interp(self._ki), ki, step_max, ki_lo, ki_hi)


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else (hi if x > hi else x)


def _retune_cell(t, i: int, j: int, w00: float, w01: float, w10: float, w11: float, inv: float,
                 now: float, target: float, step_max: float, lo: float, hi: float) -> None:
    d = target - now
    lim = step_max * now
    if d > lim:
        d = lim
    elif d < -lim:
        d = -lim
    d *= inv
    r0 = t[i]
    r1 = t[i + 1]
    r0[j] = _clamp(r0[j] + w00 * d, lo, hi)
    r0[j + 1] = _clamp(r0[j + 1] + w01 * d, lo, hi)
    r1[j] = _clamp(r1[j] + w10 * d, lo, hi)
    r1[j + 1] = _clamp(r1[j + 1] + w11 * d, lo, hi)
