r"""Linear hydro unit (seeds 000 and 001), discretized exactly.

Variables (relative deviations from the operating point, per-unit of rated):
x speed, y guide-vane stroke, h head, q flow, m_t turbine torque, m_g load
torque, m_g0 its frequency-independent part.

Equations (seed 001 turbine, seed 000 water column and rotor):

    m_t = e_y y + e_x x + e_h h                      (1)
    q   = e_qy y + e_qx x + e_qh h                   (2)
    h   = -T_w dq/dt                                 (3) rigid water column
    T_a dx/dt = m_t - m_g,   m_g = m_g0 + e_g x      (4)
    T_y dy/dt = u - y                                (5) main servomotor, linear range
    T_p du/dt = y_cmd - u                            (6) converter lag (only if T_p > 0;
                                                         otherwise u = y_cmd)

Derivation of the state equations. h appears algebraically in (1)-(3); with
e_qh > 0, (2) solves for it:  h = (q - e_qy y - e_qx x) / e_qh.  Taking the
flow q (not h) as the state avoids the derivative of the input that the head
form needs (dh/dt contains dy/dt and dx/dt, which is why seed 000's a_41..a_44
carry e_qy/T_y and e_qx/T_a terms). Substituting h into (1), (3) and (4):

    dx/dt = [(a_x - e_g) x + a_y y + a_q q - m_g0] / T_a
    dq/dt = -(q - e_qy y - e_qx x) / (e_qh T_w)   [- r_f q / T_w with a linearized
                                                    head loss h = -T_w dq/dt - r_f q]
    a_y = e_y - e_h e_qy / e_qh,  a_x = e_x - e_h e_qx / e_qh,  a_q = e_h / e_qh

plus (5), (6). State vector s = (x, q, y[, u]); inputs r = (y_cmd, m_g0).
Outputs (x, y, h, q, m_t) = C s + D r with h and m_t from the lines above.
For the ideal turbine (e_y = 1, e_h = 1.5, e_qy = 1, e_qh = 0.5, e_qx = 0) with
speed held and an instant gate step dy: q = dy (1 - e^{-t/(e_qh T_w)}) and
m_t = dy (1 - 3 e^{-2t/T_w}): the non-minimum-phase dip m_t(0+) = -2 dy.

`state_space(..., basis="head")` gives the same system over seed 000's
states (x, y, h[, u]) by the similarity transform h = (q - e_qy y - e_qx x)/e_qh.

Discretization. The inputs are held over a step (zero-order hold), so the
step is exact: with M = [[A, B], [0, 0]] * dt, e^M = [[Phi, Gamma], [0, I]] and
s[k+1] = Phi s[k] + Gamma r[k] (scipy.linalg.expm). This works when A is
singular (e.g. e_n = e_g - e_x = 0 with e_qx = 0, where the seed's
A^-1 (Phi - I) B does not exist).

Servomotor non-linearities (only with T_p = 0): inside a dead zone
|y_cmd - y| <= dead_zone the servomotor does not move; outside it the linear
range drives towards y_cmd -/+ dead_zone clipped to the stroke limits (so a
command beyond a limit seats the stroke on it); when the linear-range velocity would exceed the
opening (1/opening_time) or closing (1/closing_time) rate, the stroke moves
at that rate (ramp mode: dy/dt = rate is another linear system, discretized
the same way) until the remaining error is back in the linear range, at the
instant computed exactly; the rest of the step runs in the linear range.
The mode is decided from the state at the start of each step (the command is
constant over the step, so the error only shrinks and the sequence ramp ->
linear is the only transition). This keeps every step exact.

Grid: breaker open = isolated (load m_g0 = `load`, self-regulation e_g).
Breaker closed = infinite bus: x is set to grid_freq - 1 at the start of the
step and held (its row of A, B is zero): the speed follows the grid and the
turbine's torque goes to the grid.

The linear model is valid near its operating point only: reset("standstill")
is refused.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hil.plant.records import InputLatch, State


class StateSpace(NamedTuple):
    """Continuous-time dx/dt = A x + B u, y = C x + D u (numpy arrays)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple
    inputs: tuple
    outputs: tuple


class LinearCoefficients(NamedTuple):
    """Turbine transfer coefficients at an operating point (seed 001)."""

    e_y: float
    e_x: float
    e_h: float
    e_qy: float
    e_qx: float
    e_qh: float


def discretize_zoh(A, B, dt):
    """Exact zero-order-hold discretization: (Phi, Gamma) from expm([[A, B], [0, 0]] dt)."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n, m = A.shape[0], B.shape[1]
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A * dt
    M[:n, n:] = B * dt
    from scipy.linalg import expm   # here, not at the top: a node on the nonlinear model starts without scipy
    E = expm(M)
    return E[:n, :n], E[:n, n:]


def _matrices(c: LinearCoefficients, T_w, T_a, e_g, T_y, T_p, bus=False, ramp=False, r_f=0.0):
    """A, B over states (x, q[, y][, u]) and inputs (y_cmd_or_gate, m_g0, rate).
    r_f: linearized head-loss slope, h = -T_w dq/dt - r_f q."""
    has_y = T_y > 0
    has_u = T_p > 0
    n = 2 + has_y + has_u
    A = np.zeros((n, n))
    B = np.zeros((n, 3))
    a_y = c.e_y - c.e_h * c.e_qy / c.e_qh
    a_x = c.e_x - c.e_h * c.e_qx / c.e_qh
    a_q = c.e_h / c.e_qh
    X, Q, Y, U = 0, 1, 2, 3
    if not bus:
        A[X, X] = (a_x - e_g) / T_a
        A[X, Q] = a_q / T_a
        B[X, 1] = -1.0 / T_a
    A[Q, Q] = -(1.0 / c.e_qh + r_f) / T_w
    A[Q, X] = c.e_qx / (c.e_qh * T_w)
    if has_y:
        if not bus:
            A[X, Y] = a_y / T_a
        A[Q, Y] = c.e_qy / (c.e_qh * T_w)
        if ramp:
            B[Y, 2] = 1.0
        else:
            A[Y, Y] = -1.0 / T_y
            if has_u:
                A[Y, U] = 1.0 / T_y
                A[U, U] = -1.0 / T_p
                B[U, 0] = 1.0 / T_p
            else:
                B[Y, 0] = 1.0 / T_y
    else:  # ideal servomotor: the gate is the (held) input
        if not bus:
            B[X, 0] = a_y / T_a
        B[Q, 0] = c.e_qy / (c.e_qh * T_w)
    return A, B


def _outputs(c: LinearCoefficients, T_y, T_p):
    """C, D for outputs (x, y, h, q, m_t) over the states of `_matrices` and inputs (y_cmd, m_g0)."""
    has_y = T_y > 0
    n = 2 + has_y + (T_p > 0)
    C = np.zeros((5, n))
    D = np.zeros((5, 2))
    C[0, 0] = 1.0
    C[3, 1] = 1.0
    # h = (q - e_qy y - e_qx x) / e_qh ; m_t = e_y y + e_x x + e_h h
    C[2, 1] = 1.0 / c.e_qh
    C[2, 0] = -c.e_qx / c.e_qh
    C[4, 0] = c.e_x - c.e_h * c.e_qx / c.e_qh
    C[4, 1] = c.e_h / c.e_qh
    if has_y:
        C[1, 2] = 1.0
        C[2, 2] = -c.e_qy / c.e_qh
        C[4, 2] = c.e_y - c.e_h * c.e_qy / c.e_qh
    else:
        D[1, 0] = 1.0
        D[2, 0] = -c.e_qy / c.e_qh
        D[4, 0] = c.e_y - c.e_h * c.e_qy / c.e_qh
    return C, D


def state_space(coefficients, T_w, T_a, e_g=0.0, T_y=0.0, T_p=0.0, basis="flow", bus=False,
                head_loss_slope=0.0) -> StateSpace:
    """Continuous-time linear state space of the unit (servomotor in its linear range).

    coefficients: LinearCoefficients (or a dict with e_y, e_x, e_h, e_qy, e_qx, e_qh).
    T_w, T_a, T_y, T_p in s; e_g pu. Inputs (y_cmd, m_g0) pu; outputs
    (x, y, h, q, m_t) pu. head_loss_slope r_f (pu head / pu flow) adds the
    linearized penstock loss: h = -T_w dq/dt - r_f q (0 in the seed's model;
    2 f q0 for a nonlinear plant with head_loss f). States: basis "flow" -> (x, q, y[, u]); basis
    "head" -> (x, y, h[, u]) as in seed 000 (needs T_y > 0). With T_y = 0 the
    gate itself is the input. bus=True holds the speed (infinite bus).
    """
    c = coefficients if isinstance(coefficients, LinearCoefficients) else LinearCoefficients(**{k: float(coefficients[k]) for k in LinearCoefficients._fields})
    A, B3 = _matrices(c, T_w, T_a, e_g, T_y, T_p, bus=bus, r_f=head_loss_slope)
    B = B3[:, :2].copy()
    C, D = _outputs(c, T_y, T_p)
    states = ("x", "q") + (("y",) if T_y > 0 else ()) + (("u",) if T_p > 0 else ())
    inputs = ("y_cmd", "m_g0") if T_y > 0 else ("y", "m_g0")
    outputs = ("x", "y", "h", "q", "m_t")
    if basis == "flow":
        return StateSpace(A, B, C, D, states, inputs, outputs)
    if basis != "head":
        raise ValueError(f"basis must be 'flow' or 'head', got {basis!r}")
    if T_y <= 0:
        raise ValueError("basis 'head' needs a servomotor state (T_y > 0)")
    n = A.shape[0]
    # new = M old; new = (x, y, h[, u]), old = (x, q, y[, u])
    M = np.zeros((n, n))
    M[0, 0] = 1.0
    M[1, 2] = 1.0
    M[2, 0] = -c.e_qx / c.e_qh
    M[2, 1] = 1.0 / c.e_qh
    M[2, 2] = -c.e_qy / c.e_qh
    if n == 4:
        M[3, 3] = 1.0
    Mi = np.linalg.inv(M)
    return StateSpace(M @ A @ Mi, M @ B, C @ Mi, D, ("x", "y", "h") + (("u",) if n == 4 else ()), inputs, outputs)


class _Disc:
    __slots__ = ("n", "P", "G")

    def __init__(self, A, B, dt):
        Phi, Gam = discretize_zoh(A, B, dt)
        self.n = A.shape[0]
        self.P = tuple(tuple(float(v) for v in row) for row in Phi)
        self.G = tuple(tuple(float(v) for v in row) for row in Gam)


class LinearPlant:
    """The linear unit of a `model = "linear"` plant file. See the module docstring."""

    kind = "linear"

    def __init__(self, cfg, transducers):
        self.config = cfg
        s = cfg.sections
        lin = s["linear"]
        self.coefficients = LinearCoefficients(*(lin[k] for k in LinearCoefficients._fields))
        self.gate0 = lin["gate0"]
        self.torque0 = lin["torque0"]
        self.flow0 = lin["flow0"]
        self.T_w = s["penstock"]["T_w"]
        self.T_a = s["unit"]["T_a"]
        self.e_g = s["unit"]["e_g"]
        sv = s["servo"]
        self.T_y = sv["T_y"]
        self.T_p = sv["T_p"]
        self.dead_zone = sv["dead_zone"]
        self.rate_open = 1.0 / sv["opening_time"] if sv["opening_time"] > 0 else math.inf
        self.rate_close = 1.0 / sv["closing_time"] if sv["closing_time"] > 0 else math.inf
        self.stroke_min = sv["stroke_min"]
        self.stroke_max = sv["stroke_max"]
        self._servo_nonlinear = (self.T_y > 0 and (self.dead_zone > 0 or math.isfinite(self.rate_open)
                                                   or math.isfinite(self.rate_close)))
        self._n = 2 + (self.T_y > 0) + (self.T_p > 0)
        self._cache: dict = {}
        self._cts = {}
        for bus in (False, True):
            for ramp in (False, True):
                self._cts[(bus, ramp)] = _matrices(self.coefficients, self.T_w, self.T_a, self.e_g,
                                                   self.T_y, self.T_p, bus=bus, ramp=ramp)
        C, D = _outputs(self.coefficients, self.T_y, self.T_p)
        self._C = tuple(tuple(float(v) for v in r) for r in C)
        self._D = tuple(tuple(float(v) for v in r) for r in D)
        self.transducers = transducers
        self.inputs = InputLatch()
        self.reset("operating_point")

    # -- set-up -----------------------------------------------------------
    def _disc(self, dt, bus, ramp) -> _Disc:
        key = (dt, bus, ramp)
        d = self._cache.get(key)
        if d is None:
            if len(self._cache) > 256:
                self._cache.clear()
            A, B = self._cts[(bus, ramp)]
            d = self._cache[key] = _Disc(A, B, dt)
        return d

    def reset(self, operating_point="operating_point", t: float = 0.0) -> State:
        """Steady state at rated speed. "operating_point" (gate0, torque0),
        "no_load" (the gate with zero torque), or a dict with any of
        gate, speed, load, breaker, grid_freq, t. Returns the initial State."""
        c = self.coefficients
        gate = self.gate0
        speed = 1.0
        op = operating_point
        extra = {}
        if isinstance(op, str):
            if op == "no_load":
                gate = self.gate0 - self.torque0 / c.e_y if c.e_y != 0 else math.nan
                if not (self.stroke_min <= gate <= self.stroke_max):
                    raise ValueError(f"{self.config.path}: the linear model's no-load gate {gate:.4g} is outside the stroke limits")
            elif op == "standstill":
                raise ValueError(f"{self.config.path}: the linear model is valid near its operating point only; "
                                 "reset('standstill') needs a nonlinear plant file")
            elif op != "operating_point":
                raise ValueError(f"unknown operating point {op!r} (standstill, no_load, operating_point or a dict)")
        elif isinstance(op, dict):
            unknown = set(op) - {"gate", "speed", "load", "breaker", "grid_freq", "t"}
            if unknown:
                raise ValueError(f"reset: unknown field(s) {sorted(unknown)}")
            gate = float(op.get("gate", gate))
            speed = float(op.get("speed", speed))
            extra = op
            t = float(op.get("t", t))
        else:
            raise ValueError(f"operating point must be a string or a dict, got {op!r}")
        x = speed - 1.0
        y = gate - self.gate0
        # steady state: h = 0, q = e_qy y + e_qx x
        q = c.e_qy * y + c.e_qx * x
        s = [x, q]
        if self.T_y > 0:
            s.append(y)
        if self.T_p > 0:
            s.append(y)
        self._s = s
        self._y_in = y  # gate when T_y = 0
        self.t = t
        m_t = c.e_y * y + c.e_x * x
        latch = self.inputs
        latch.gate_cmd = gate
        latch.blade_cmd = 0.0
        latch.breaker = bool(extra.get("breaker", False))
        latch.grid_freq = float(extra.get("grid_freq", speed))
        latch.load = float(extra.get("load", self.torque0 + m_t - self.e_g * x))
        self.transducers.reset()
        self.state = self._make_state()
        return self.state

    # -- stepping ---------------------------------------------------------
    def _apply(self, d: _Disc, u0, u1, u2):
        s = self._s
        P = d.P
        G = d.G
        n = d.n
        new = [0.0] * n
        for i in range(n):
            row = P[i]
            acc = G[i][0] * u0 + G[i][1] * u1 + G[i][2] * u2
            for j in range(n):
                acc += row[j] * s[j]
            new[i] = acc
        self._s = new

    def step(self, dt: float, inputs=None) -> State:
        """Advance dt s with `inputs` held (see module docstring); returns the new State."""
        if not dt > 0 or not math.isfinite(dt):
            raise ValueError(f"step: dt must be a positive finite time, got {dt!r}")
        latch = self.inputs
        latch.update(inputs)
        cmd = latch.gate_cmd
        lo, hi = self.stroke_min, self.stroke_max
        target = (lo if cmd < lo else (hi if cmd > hi else cmd)) - self.gate0
        mg0 = latch.load - self.torque0
        bus = latch.breaker
        if bus:
            self._s[0] = latch.grid_freq - 1.0
        if not self._servo_nonlinear:
            if self.T_y <= 0:
                self._y_in = target
            self._apply(self._disc(dt, bus, False), target, mg0, 0.0)
        else:
            # dead zone on the (D/A-range) command error, effective target inside the stroke
            cmd = lo - 0.25 if cmd < lo - 0.25 else (hi + 0.25 if cmd > hi + 0.25 else cmd)
            y = self._s[2] + self.gate0
            e = cmd - y
            dz = self.dead_zone
            if abs(e) <= dz:
                self._apply(self._disc(dt, bus, True), 0.0, mg0, 0.0)
            else:
                sgn = 1.0 if e > 0 else -1.0
                u = cmd - sgn * dz
                u = lo if u < lo else (hi if u > hi else u)
                e_eff = abs(u - y)
                r = self.rate_open if e > 0 else self.rate_close
                u -= self.gate0
                if e_eff <= r * self.T_y:
                    self._apply(self._disc(dt, bus, False), u, mg0, 0.0)
                else:
                    t_ramp = (e_eff - r * self.T_y) / r
                    if t_ramp >= dt:
                        self._apply(self._disc(dt, bus, True), 0.0, mg0, sgn * r)
                    else:
                        self._apply(self._disc(t_ramp, bus, True), 0.0, mg0, sgn * r)
                        self._apply(self._disc(dt - t_ramp, bus, False), u, mg0, 0.0)
        self.t += dt
        self.state = self._make_state()
        return self.state

    def _make_state(self) -> State:
        s = self._s
        C = self._C
        D = self._D
        latch = self.inputs
        n = self._n
        out = []
        yin = self._y_in if self.T_y <= 0 else 0.0
        for i in range(5):
            row = C[i]
            acc = D[i][0] * yin
            for j in range(n):
                acc += row[j] * s[j]
            out.append(acc)
        x, y, h, q, m_t = out
        st = State()
        st.t = self.t
        speed = 1.0 + x
        st.speed = speed
        st.gate = self.gate0 + y
        st.blade = 0.0
        torque = self.torque0 + m_t
        st.torque = torque
        st.mech_power = torque * speed
        st.head = 1.0 + h
        st.flow = self.flow0 + q
        st.load = latch.load
        me = torque if latch.breaker else latch.load + self.e_g * x
        st.elec_torque = me
        st.power = me * speed
        st.breaker = latch.breaker
        st.grid_freq = latch.grid_freq
        st.gate_cmd = latch.gate_cmd
        st.blade_cmd = latch.blade_cmd
        st.efficiency = 1.0
        st.blade_cam = 0.0
        return st

    # -- analysis ---------------------------------------------------------
    def measure(self, state=None):
        """Transducer readings (pu) of `state` (default: the last state)."""
        return self.transducers.measure(self.state if state is None else state)

    def linearize(self, operating_point=None) -> LinearCoefficients:
        """The model's own coefficients (a linear model is the same everywhere)."""
        return self.coefficients

    def state_space(self, operating_point=None, basis="flow", bus=False) -> StateSpace:
        """Continuous-time (A, B, C, D) of this unit, see `state_space`."""
        return state_space(self.coefficients, self.T_w, self.T_a, self.e_g, self.T_y, self.T_p, basis=basis, bus=bus)
