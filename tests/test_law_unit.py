"""A tiny hydro unit for closed-loop tests of the control law.

Firmware tests must not import hil/, so this is a deliberately small
nonlinear model written here: rigid water column (IEEE 1992 form,
T_w dq/dt = 1 - h, h = (q/G)^2, P_m = A_t h (q - q_nl) - D G dn), generator
T_a dn/dt = (P_m - P_load)/n on an isolated bus, or locked to an infinite
bus when the breaker is closed; guide-vane servomotor as a first-order lag
with opening/closing rate limits.  The tests in this file check the model
itself (steady state at no load and at load), so the closed-loop tests that
use it rest on something checked.
"""

from __future__ import annotations

import math

import pytest

from governor_fw.control.governor import GovernorInputs


class TinyUnit:
    __slots__ = ("n", "q", "gate", "breaker", "grid", "load", "T_w", "T_a", "T_y",
                 "open_rate", "close_rate", "q_nl", "A_t", "D", "power", "sync_armed",
                 "blade")

    def __init__(self, *, T_w: float = 1.5, T_a: float = 8.0, T_y: float = 0.2,
                 open_rate: float = 0.1, close_rate: float = 0.2,
                 no_load_gate: float = 0.12, full_load_gate: float = 0.95,
                 D: float = 0.5) -> None:
        self.T_w = T_w
        self.T_a = T_a
        self.T_y = T_y
        self.open_rate = open_rate
        self.close_rate = close_rate
        self.q_nl = no_load_gate
        self.A_t = 1.0 / (full_load_gate - no_load_gate)
        self.D = D
        self.n = 0.0
        self.q = 0.0
        self.gate = 0.0
        self.blade = 0.0
        self.breaker = False
        self.grid = 1.0
        self.load = 0.0          # isolated-bus load, pu
        self.power = 0.0
        self.sync_armed = False

    def mech_power(self) -> float:
        g = self.gate if self.gate > 1e-4 else 1e-4
        h = (self.q / g) ** 2
        pm = self.A_t * h * (self.q - self.q_nl) - self.D * g * (self.n - 1.0)
        return pm if pm > -0.1 else -0.1   # braking of a closed runner is small

    def step(self, dt: float, gate_cmd: float, blade_cmd: float = 0.0, sub: int = 4) -> None:
        h_dt = dt / sub
        for _ in range(sub):
            v = (gate_cmd - self.gate) / self.T_y
            if v > self.open_rate:
                v = self.open_rate
            elif v < -self.close_rate:
                v = -self.close_rate
            self.gate = min(1.0, max(0.0, self.gate + v * h_dt))
            g = self.gate if self.gate > 1e-4 else 1e-4
            h = (self.q / g) ** 2
            self.q += h_dt * (1.0 - h) / self.T_w
            if self.q < 0.0:
                self.q = 0.0
            pm = self.mech_power()
            if self.breaker:
                self.n = self.grid
                self.power = pm
            else:
                n = self.n if self.n > 0.1 else 0.1
                self.n += h_dt * (pm - self.load) / (self.T_a * n)
                if self.n < 0.0:
                    self.n = 0.0
                self.power = self.load
        self.blade = blade_cmd
        if self.sync_armed and not self.breaker and abs(self.n - self.grid) < 0.002:
            self.breaker = True
            self.sync_armed = False

    def fill(self, inp: GovernorInputs) -> GovernorInputs:
        inp.speed = self.n
        inp.grid_freq = self.grid
        inp.gate = self.gate
        inp.blade = self.blade
        inp.power = self.power if self.breaker else 0.0
        inp.breaker_closed = self.breaker
        return inp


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
