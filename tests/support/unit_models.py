"""Small turbine-unit models the control-law tests close the loop around (firmware tests must
not import hil/, so they are written here).

TinyUnit: a deliberately small nonlinear model: rigid water column (IEEE 1992 form,
T_w dq/dt = 1 - h, h = (q/G)^2, P_m = A_t h (q - q_nl) - D G dn), generator
T_a dn/dt = (P_m - P_load)/n on an isolated bus, or locked to an infinite
bus when the breaker is closed; guide-vane servomotor as a first-order lag
with opening/closing rate limits.
Checked on its own in tests/test_law_unit.py.

LinearUnit: the Francis unit linearized at one operating point, for the self-tuner tests.
"""

from __future__ import annotations

import math

import numpy as np

from governor_fw.control.governor import GovernorInputs
from governor_fw.control.tuning import power_model_of_linearization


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


# the Francis unit of configs/plants/francis_medium_head.toml linearized at 0.6 pu head, 0.3 pu power
UNIT = dict(e_y=0.565, e_h=0.806, e_qy=math.sqrt(0.6), e_qh=0.411, T_w=1.25, T_y=0.55)


class LinearUnit:
    """Servomotor 1/(1 + T_y s), rigid column q = e_qh h + e_qy y, h = -T_w dq/dt, turbine
    P = P0 + e_y dy + e_h h (deviations from y0, P0; head 0.6 + h); seeded transducer noise."""

    def __init__(self, y0=0.634, p0=0.3, noise=0.001, seed=1, **unit):
        self.u = dict(UNIT) | unit
        self.y0, self.p0 = y0, p0
        self.y, self.q = y0, self.u["e_qy"] * y0
        self.rng = np.random.default_rng(seed)
        self.noise = noise

    def head(self):
        u = self.u
        return (self.q - u["e_qy"] * self.y) / u["e_qh"]

    def step(self, cmd, dt=0.02, sub=8):
        u = self.u
        h = dt / sub
        for _ in range(sub):
            self.y += h * (cmd - self.y) / u["T_y"]
            self.q += h * (-self.head() / u["T_w"])
        n = self.noise
        hd = self.head()
        return (self.y + n * 0.5 * self.rng.standard_normal(), 0.6 + hd + n * self.rng.standard_normal(),
                self.p0 + u["e_y"] * (self.y - self.y0) + u["e_h"] * hd + n * 2 * self.rng.standard_normal())

    def truth(self):
        u = self.u
        return power_model_of_linearization(u["e_y"], u["e_h"], u["e_qy"], u["e_qh"], u["T_w"])
