"""Adaptive gain table (seed 000): bilinear interpolation against hand
values, edge clamping, validation, and bumpless application in the law."""

from __future__ import annotations

import math

import numpy as np
import pytest

from governor_fw.control import modes as M
from governor_fw.control.adaptive import AdaptiveGainTable, BilinearTable
from governor_fw.control.governor import (
    CMD_ADAPTIVE_OFF, CMD_ADAPTIVE_ON, EV_COMMAND_REJECTED, EV_GAINS_CHANGED, GovernorConfig,
)

from tests.support.law_rig import Rig

HEADS = [0.8, 1.0, 1.2]
POWERS = [0.0, 0.5, 1.0]
KP = [[1.0, 2.0, 3.0],
      [2.0, 3.0, 4.0],
      [4.0, 5.0, 8.0]]
KI = [[0.1, 0.2, 0.3],
      [0.2, 0.3, 0.4],
      [0.4, 0.5, 0.6]]
KD = [[0.0, 0.5, 1.0],
      [0.0, 0.5, 1.0],
      [0.0, 1.0, 2.0]]


def table():
    return AdaptiveGainTable(HEADS, POWERS, KP, KI, KD)


def test_interpolation_hand_values():
    t = table()
    assert t.update(0.9, 0.25)
    # cell (0.8..1.0) x (0.0..0.5), fractions 0.5, 0.5: mean of the 4 corners
    assert t.kp == pytest.approx((1.0 + 2.0 + 2.0 + 3.0) / 4)
    ki = (0.1 + 0.2 + 0.2 + 0.3) / 4
    kd = (0.0 + 0.5 + 0.0 + 0.5) / 4
    assert t.ti == pytest.approx(t.kp / ki)
    assert t.td == pytest.approx(kd / t.kp)
    assert not t.clamped
    # (1.1, 0.9): fu = 0.5 in (1.0, 1.2), fv = 0.8 in (0.5, 1.0)
    t.update(1.1, 0.9)
    a = 3.0 + 0.8 * (4.0 - 3.0)
    b = 5.0 + 0.8 * (8.0 - 5.0)
    assert t.kp == pytest.approx(a + 0.5 * (b - a))
    # grid points are reproduced exactly
    t.update(1.2, 1.0)
    assert t.kp == 8.0 and t.ti == pytest.approx(8.0 / 0.6) and t.td == pytest.approx(2.0 / 8.0)


def test_edge_clamping():
    t = table()
    t.update(2.0, 5.0)
    assert t.clamped and t.kp == 8.0
    t.update(0.1, -1.0)
    assert t.clamped and t.kp == 1.0
    t.update(0.5, 0.5)                    # one axis out
    assert t.clamped and t.kp == pytest.approx(2.0)
    t.update(1.0, 0.5)
    assert not t.clamped


def test_nan_operating_point_keeps_last_gains():
    t = table()
    t.update(1.0, 0.5)
    kp = t.kp
    assert not t.update(math.nan, 0.5)
    assert not t.update(1.0, math.inf)
    assert t.kp == kp


def test_zero_ki_means_no_integral_and_from_time_constants():
    t = AdaptiveGainTable(HEADS, POWERS, KP, np.zeros((3, 3)), KD)
    t.update(1.0, 0.5)
    assert t.ti == math.inf
    ti = np.full((3, 3), 5.0)
    ti[0, 0] = math.inf
    t2 = AdaptiveGainTable.from_time_constants(HEADS, POWERS, KP, ti, np.full((3, 3), 0.2))
    t2.update(1.0, 0.5)
    assert t2.kp == 3.0 and t2.ti == pytest.approx(5.0) and t2.td == pytest.approx(0.2)


@pytest.mark.parametrize("heads, powers, kp, ki, kd, word", [
    ([1.0, 0.8, 1.2], POWERS, KP, KI, KD, "increasing"),
    ([0.8, 0.8, 1.2], POWERS, KP, KI, KD, "increasing"),
    (HEADS, [0.0, math.nan, 1.0], KP, KI, KD, "finite"),
    ([1.0], POWERS, [[1, 2, 3]], [[1, 2, 3]], [[1, 2, 3]], "at least 2"),
    (HEADS, POWERS, [[1.0, 2.0], [1.0, 2.0], [1.0, 2.0]], KI, KD, "shape"),
    (HEADS, POWERS, KP, [[0.1] * 3] * 2, KD, "shape"),
    (HEADS, POWERS, [[1.0, 2.0, math.inf]] * 3, KI, KD, "finite"),
    (HEADS, POWERS, [[1.0, 0.0, 1.0]] * 3, KI, KD, "> 0"),
    (HEADS, POWERS, KP, [[0.1, -0.1, 0.1]] * 3, KD, ">= 0"),
    (HEADS, POWERS, KP, KI, [[0.0, math.nan, 0.0]] * 3, "finite"),
    (HEADS, POWERS, KP, KI, "abc", "numbers"),
])
def test_table_validation(heads, powers, kp, ki, kd, word):
    with pytest.raises(ValueError, match=word):
        AdaptiveGainTable(heads, powers, kp, ki, kd)


def test_bilinear_table_generic():
    b = BilinearTable([0.0, 1.0], [0.0, 2.0], [[0.0, 2.0], [1.0, 3.0]])
    assert b.lookup(0.5, 1.0) == pytest.approx(1.5)
    assert b.lookup(0.25, 0.5) == pytest.approx(0.25 + 0.5)


def test_law_applies_table_bumplessly_in_grid_and_reverts():
    tab = AdaptiveGainTable.from_time_constants(
        HEADS, POWERS, [[1.5] * 3, [2.5] * 3, [3.0] * 3], [[6.0] * 3] * 3, [[0.0] * 3] * 3)
    r = Rig(adaptive_table=tab)
    r.grid(M.CONTROL_POWER, power=0.5)
    r.inp.power_setpoint = 0.6
    r.step(100, head=1.0)
    kp_grid = r.out.kp
    g_before = r.out.gate_cmd
    out = r.step(command=CMD_ADAPTIVE_ON)
    assert out.kp == pytest.approx(2.5) and out.ti == pytest.approx(6.0)
    assert out.kp != kp_grid and out.events & EV_GAINS_CHANGED
    assert abs(out.gate_cmd - g_before) <= r.cfg.gate_rate_max * r.cfg.period
    # the head moves: gains follow the table, gate stays continuous
    for h in np.linspace(1.0, 1.2, 200):
        r.step(head=float(h))
    assert r.out.kp == pytest.approx(3.0)
    out = r.step(command=CMD_ADAPTIVE_OFF)
    assert out.kp == pytest.approx(kp_grid) and out.events & EV_GAINS_CHANGED
    assert r.max_gate_jump() <= r.cfg.gate_rate_max * r.cfg.period + 1e-9


def test_law_adaptive_needs_a_table():
    r = Rig()
    out = r.step(command=CMD_ADAPTIVE_ON)
    assert out.events & EV_COMMAND_REJECTED
    with pytest.raises(ValueError, match="adaptive_enabled"):
        GovernorConfig(adaptive_enabled=True).validate()
