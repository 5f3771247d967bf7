"""The tiny hydro unit of tests/support/unit_models.py checked on its own (steady state at
no load and at load, water hammer, servomotor rate limit), so the closed-loop law tests that
use it rest on something checked."""

from __future__ import annotations

import math

import pytest

from tests.support.unit_models import TinyUnit


def test_unit_steady_state_no_load_and_load():
    u = TinyUnit()
    u.n = 1.0
    u.gate = u.q = 0.12
    for _ in range(500):
        u.step(0.02, 0.12)
    assert u.n == pytest.approx(1.0, abs=1e-6)
    u.breaker = True
    for _ in range(3000):
        u.step(0.02, 0.95)
    assert u.power == pytest.approx(1.0, abs=1e-3)
    assert u.gate == pytest.approx(0.95, abs=1e-9)


def test_unit_water_hammer_and_rate_limit():
    u = TinyUnit()
    u.n = 1.0
    u.breaker = True
    u.gate = u.q = 0.5
    p0 = u.mech_power()
    u.step(0.02, 0.7)
    # opening the gate first lowers the power (non-minimum phase water column)
    assert u.mech_power() < p0
    assert u.gate == pytest.approx(0.5 + 0.1 * 0.02, abs=1e-12)
    assert math.isfinite(u.power)
