r"""Nonlinear hydro unit for large disturbances (IEEE 1992 hydro turbine form).

Reference: IEEE Working Group, "Hydraulic turbine and turbine control models
for system dynamic studies", IEEE Trans. Power Systems 7(1), 1992 (the
HYGOV form; also Kundur, Power System Stability and Control, 9.1-9.3).
All quantities per-unit: gate g (0..1 of full stroke), flow q (1 = flow at
full gate and rated head), head h (1 = rated static head), speed n (1 = rated).
The unit may operate at a static head h_0 other than rated (`penstock.static_head`,
default 1: reservoir level); A_t and q_NL are the turbine's, taken at rated head.

Turbine:   q = g sqrt(h)
           P = eta * A_t h (q - q_NL) - D g (n - 1)            (mechanical power)
           A_t = 1 / (h_FL (q_FL - q_NL)) so that P = 1 at the full-load gate
           in steady state at rated speed (= IEEE's 1/(g_FL - g_NL) without
           head loss); q_NL, q_FL = steady flows at the no-load / full-load gate.
           torque m_t = P / max(n, n_floor): the power formula is a near-rated-
           speed model; below n_floor (default 0.3 pu) the power is divided by
           n_floor instead of n, so the torque stays finite (a stall-torque-
           like value P/n_floor at standstill): no division by zero.
Rigid column:  T_w dq/dt = h_0 - h - f q|q|   (f = head_loss at q = 1, lumped)
Elastic penstock (method of characteristics, lossless line, reservoir at
constant head h_0, travel time T_e, surge impedance Z_p = T_w / T_e):
           h_p(t) + Z_p q(t) = W+(t),  W+(t) = 2 h_0 - W-(t - 2 T_e),
           W-(t) = h_p(t) - Z_p q(t),  h = h_p - f q|q|  (loss lumped at the turbine)
i.e. the wave leaving the turbine returns, reflected by the reservoir with a
sign change, after the round trip 2 T_e. Its transfer function is
H/Q = -Z_p tanh(T_e s) -> -T_w s as T_e -> 0 (the rigid column). With the
turbine law the boundary is solved in closed form for q >= 0:
           q = 2 g^2 W+ / (g^2 Z_p + sqrt(g^4 Z_p^2 + 4 (1 + f g^2) g^2 W+)).
W+ < 0 means the head at the turbine went negative (column separation): a
PlantDomainError. The delayed W- is kept on a uniform time grid (2 T_e / M,
M >= 8) and interpolated linearly; for the ideal turbine's first reflection
m_t(0+) = 1 - 1.5 Z_p / (1 + 0.5 Z_p) this is exact (tests).

Rotor:     isolated (breaker open): T_a dn/dt = m_t - m_g, m_g = m_g0 + e_g (n - 1)
           (m_g0 = `load`, the isolated-grid / local load; 0 after a load
           rejection leaves only the turbine's own losses, the q_NL and D
           terms). n >= 0: at standstill a decelerating torque does not turn
           the rotor backwards (static friction).
           infinite bus (breaker closed): n = grid_freq (held over the step),
           the turbine's power goes to the grid.

Servomotors (guide vanes, and runner blades for Kaplan units): converter /
servo-valve lag T_p dc/dt = y_cmd - c (skipped when T_p = 0), main servomotor
dy/dt = clip(dz(c - y) / T_y, -1/closing_time, +1/opening_time) with dz() the
dead zone; the stroke is held at its limits (a command beyond a limit, up to
the D/A range -0.25..1.25 pu, seats it there).

Kaplan units: blade b on its own servomotor; the on-cam blade is
b_cam = f(g, h) (bilinear in the cam table, clamped at its edges); off cam
the efficiency drops: eta = max(0, 1 - k (b - b_cam)^2) with k =
`kaplan.efficiency_loss` (a simple documented surrogate for the hill chart:
about 2 % at 0.1 pu off cam with k = 2). eta = 1 for Francis units.

Integration: classical fixed-step RK4 over N equal sub-steps of the control
step dt, N = ceil(dt / h_max), h_max = min(solver.max_substep, tau_min / 4,
T_e / 2, 1 / lambda_q), tau_min the smallest servo time constant and
lambda_q = 2 sqrt(h) / (g T_w) the flow equation's stiffness near closure
(computed for the smallest gate reachable in the step, floored at
G_SLAVED). With T_p = 0.05 s, max_substep = 0.01 s and dt = 0.02 s this is
N = 2 (h = 10 ms, h/T_p = 0.2, well inside RK4's stability interval). Measured
against solve_ivp (DOP853 / Radau, rtol 1e-12) on a gate step + load step of
the Francis file over 10 s: max error 1.0e-7 pu head (during the converter
transient just after the step) and 5e-10 pu speed (test_plant_nonlinear
asserts < 1e-7).
Below g = G_SLAVED (0.002 pu) the rigid-column flow is slaved to its
quasi-steady value q = g sqrt(h_0 / (1 + f g^2)) (its time constant g T_w / 2 is
then under 3 ms).
"""
from __future__ import annotations

import bisect
import math

from hil.plant.config import PlantDomainError
from hil.plant.linear import LinearCoefficients, state_space
from hil.plant.records import InputLatch, State

G_SLAVED = 0.002
_sqrt = math.sqrt


class _Servo:
    __slots__ = ("T_p", "T_y", "dz", "r_open", "r_close", "lo", "hi")

    def __init__(self, c):
        self.T_p = c["T_p"]
        self.T_y = c["T_y"]
        self.dz = c["dead_zone"]
        self.r_open = 1.0 / c["opening_time"] if c["opening_time"] > 0 else math.inf
        self.r_close = 1.0 / c["closing_time"] if c["closing_time"] > 0 else math.inf
        self.lo = c["stroke_min"]
        self.hi = c["stroke_max"]


def _servo_rates(sv: _Servo, cmd, c, y):
    """(dc/dt, dy/dt) of one servomotor (cmd within the D/A range -0.25..1.25 pu)."""
    if sv.T_p > 0.0:
        dc = (cmd - c) / sv.T_p
        e = c - y
    else:
        dc = 0.0
        e = cmd - y
    dz = sv.dz
    if dz > 0.0:
        if e > dz:
            e -= dz
        elif e < -dz:
            e += dz
        else:
            e = 0.0
    dy = e / sv.T_y
    if dy > sv.r_open:
        dy = sv.r_open
    elif dy < -sv.r_close:
        dy = -sv.r_close
    if (dy > 0.0 and y >= sv.hi) or (dy < 0.0 and y <= sv.lo):
        dy = 0.0
    return dc, dy


def _segment(xs, x):
    """(i, f): x lies in xs[i]..xs[i+1] at fraction f, clamped to the table's ends."""
    if x <= xs[0]:
        return 0, 0.0
    if x >= xs[-1]:
        return len(xs) - 2, 1.0
    i = bisect.bisect_right(xs, x) - 1
    return i, (x - xs[i]) / (xs[i + 1] - xs[i])


class Cam:
    """Kaplan cam b = f(gate, head): bilinear in the table, clamped at its edges."""

    def __init__(self, gates, heads, table):
        self.g = list(gates)
        self.h = list(heads)
        self.t = [list(r) for r in table]

    def __call__(self, g, h):
        t = self.t
        i, fg = _segment(self.g, g)
        j, fh = _segment(self.h, h)
        r0 = t[j]
        r1 = t[j + 1]
        a = r0[i] + fg * (r0[i + 1] - r0[i])
        b = r1[i] + fg * (r1[i + 1] - r1[i])
        return a + fh * (b - a)


class NonlinearPlant:
    """The nonlinear unit of a `model = "nonlinear"` plant file. See the module docstring."""

    kind = "nonlinear"

    def __init__(self, cfg, transducers):
        self.config = cfg
        s = cfg.sections
        tb = s["turbine"]
        pen = s["penstock"]
        self.elastic = pen["type"] == "elastic"
        self.T_w = pen["T_w"]
        self.f = pen["head_loss"]
        self.h0 = pen["static_head"]
        self.g_fl = tb["gate_full_load"]
        self.g_nl = tb["gate_no_load"]
        self.D = tb["damping"]
        self.n_floor = tb["torque_speed_floor"]
        self.q_nl, _ = self.steady_flow_head(self.g_nl, 1.0)  # turbine constants: at rated head
        q_fl, h_fl = self.steady_flow_head(self.g_fl, 1.0)
        self.A_t = 1.0 / (h_fl * (q_fl - self.q_nl))
        self.T_a = s["unit"]["T_a"]
        self.e_g = s["unit"]["e_g"]
        self.gate_servo = _Servo(s["servo"])
        self.kaplan = "kaplan" in s
        if self.kaplan:
            k = s["kaplan"]
            self.blade_servo = _Servo(s["blade_servo"])
            self.cam = Cam(k["cam_gate"], k["cam_head"], k["cam_blade"])
            self.k_eff = k["efficiency_loss"]
        else:
            self.blade_servo = None
            self.cam = None
            self.k_eff = 0.0
        taus = [v for sv in (self.gate_servo, self.blade_servo) if sv is not None for v in (sv.T_p, sv.T_y) if v > 0]
        self.h_max = min([s["solver"]["max_substep"]] + [t / 4.0 for t in taus])
        if self.elastic:
            self.T_e = pen["T_e"]
            self.Z = pen["Z_p"]
            self.h_max = min(self.h_max, self.T_e / 2.0)
            self._M = max(8, int(math.ceil(2.0 * self.T_e / min(self.h_max, 0.005))))
            self._hg = 2.0 * self.T_e / self._M
            self._L = self._M + 8
        self.transducers = transducers
        self.inputs = InputLatch()
        self.reset("no_load")

    def set_static_head(self, h0: float) -> None:
        """Change the static head h_0 (pu of rated head, in (0, 2]) from the next step on: the
        reservoir / tailwater levels of a scenario (`static_head` events); the column answers
        through its own dynamics."""
        if not (isinstance(h0, (int, float)) and math.isfinite(h0) and 0.0 < h0 <= 2.0):
            raise ValueError(f"static head: must be in (0, 2] pu, got {h0!r}")
        self.h0 = float(h0)

    # -- steady states ------------------------------------------------------
    def steady_flow_head(self, g, static_head=None):
        """Steady (q, h) at gate g: q = g sqrt(h), h = h_0 - f q^2 (h_0: the plant's static head
        unless given)."""
        h0 = self.h0 if static_head is None else static_head
        q = g * _sqrt(h0) / _sqrt(1.0 + self.f * g * g)  # sqrt(1) = 1: bit-identical at rated head
        return q, h0 - self.f * q * q

    def _power(self, g, h, q, n, b):
        """(P, eta, b_cam) of the turbine."""
        eta = 1.0
        bc = 0.0
        if self.kaplan:
            bc = self.cam(g, h)
            d = b - bc
            eta = 1.0 - self.k_eff * d * d
            if eta < 0.0:
                eta = 0.0
        return eta * self.A_t * h * (q - self.q_nl) - self.D * g * (n - 1.0), eta, bc

    def torque(self, g, h, q, n, b=None):
        """Turbine torque m_t (pu) at gate g, head h, flow q, speed n (blade on cam if None)."""
        if b is None:
            b = self.cam(g, h) if self.kaplan else 0.0
        P = self._power(g, h, q, n, b)[0]
        return P / (n if n > self.n_floor else self.n_floor)

    # -- reset ----------------------------------------------------------------
    def reset(self, operating_point="no_load", t: float = 0.0) -> State:
        """"standstill" (n = 0, gate 0, column at rest), "no_load" (rated speed,
        no-load gate), "full_load" or a dict with any of gate, speed, blade,
        load, breaker, grid_freq, t (the rest steady). Returns the initial State."""
        self.h0 = self.config.sections["penstock"]["static_head"]   # a run starts at the file's head
        op = operating_point
        extra = {}
        if isinstance(op, str):
            if op == "standstill":
                gate, speed = self.gate_servo.lo, 0.0
            elif op == "no_load":
                gate, speed = self.g_nl, 1.0
            elif op == "full_load":
                gate, speed = self.g_fl, 1.0
            else:
                raise ValueError(f"unknown operating point {op!r} (standstill, no_load, full_load or a dict)")
        elif isinstance(op, dict):
            unknown = set(op) - {"gate", "speed", "blade", "load", "breaker", "grid_freq", "t"}
            if unknown:
                raise ValueError(f"reset: unknown field(s) {sorted(unknown)}")
            gate = float(op.get("gate", self.g_nl))
            speed = float(op.get("speed", 1.0))
            t = float(op.get("t", t))
            extra = op
        else:
            raise ValueError(f"operating point must be a string or a dict, got {op!r}")
        sv = self.gate_servo
        if not (sv.lo <= gate <= sv.hi) or not (speed >= 0) or not math.isfinite(speed):
            raise ValueError(f"reset: gate {gate} outside [{sv.lo}, {sv.hi}] or speed {speed} < 0")
        q, h = self.steady_flow_head(gate)
        if self.kaplan:
            blade = float(extra.get("blade", self.cam(gate, h)))
        else:
            blade = 0.0
        self.t = t
        self.n = speed
        self.g = gate
        self.c = gate
        self.b = blade
        self.cb = blade
        self.q = q
        if self.elastic:
            wm = (self.h0 - self.Z * q)  # h_p = h_0 in steady state (lossless line)
            self._ring = [wm] * self._L
            self._k_last = int(math.floor(t / self._hg))  # grid points <= t hold the steady value
            self._t_last = t
            self._w_last = wm
        latch = self.inputs
        latch.gate_cmd = gate
        latch.blade_cmd = blade
        latch.breaker = bool(extra.get("breaker", False))
        latch.grid_freq = float(extra.get("grid_freq", speed if speed > 0 else 1.0))
        if "load" in extra:
            latch.load = float(extra["load"])
        else:  # the load that holds this speed: m_t - e_g (n - 1)
            latch.load = self.torque(gate, h, q, speed, blade) - self.e_g * (speed - 1.0) if speed > 0 else 0.0
        self.transducers.reset()
        self.state = self._make_state()
        return self.state

    # -- elastic penstock history --------------------------------------------------
    def _w_minus(self, tau):
        """W-(tau) at the turbine, tau <= the newest stored time."""
        kf = tau / self._hg
        k0 = math.floor(kf)
        fr = kf - k0
        k0 = int(k0)
        kl = self._k_last
        ring = self._ring
        L = self._L
        if k0 >= kl:  # between the newest grid point and the newest sub-step end
            a = ring[kl % L]
            tg = kl * self._hg
            dt = self._t_last - tg
            if dt <= 0.0:
                return a
            return a + (tau - tg) / dt * (self._w_last - a)
        if kl - k0 >= L - 1:
            raise RuntimeError("penstock history too short")  # cannot happen: h_sub <= T_e / 2
        a = ring[k0 % L]
        return a + fr * (ring[(k0 + 1) % L] - a)

    def _push(self, t1, w1):
        """Record W-(t1) at a sub-step end; fill the grid points passed since the last one."""
        hg = self._hg
        t0 = self._t_last
        w0 = self._w_last
        k = self._k_last + 1
        ring = self._ring
        L = self._L
        span = t1 - t0
        while k * hg <= t1:
            tg = k * hg
            ring[k % L] = w0 + (tg - t0) / span * (w1 - w0) if span > 0 else w1
            k += 1
        self._k_last = k - 1
        self._t_last = t1
        self._w_last = w1

    def _boundary(self, g, wp):
        """Turbine-end (q, h) from the incoming wave W+ and gate g (closed form)."""
        if wp < 0.0:
            raise PlantDomainError(self.t, "head", wp, "negative head at the turbine (water column separation)")
        g2 = g * g
        Z = self.Z
        if g2 == 0.0:
            return 0.0, wp
        q = 2.0 * g2 * wp / (g2 * Z + _sqrt(g2 * g2 * Z * Z + 4.0 * (1.0 + self.f * g2) * g2 * wp))
        return q, wp - Z * q - self.f * q * q

    # -- derivatives ---------------------------------------------------------------
    def _deriv(self, t, n, g, c, b, cb, q, gcmd, bcmd, load, bus):
        """Time derivatives of (n, g, c, b, cb, q) with the inputs held."""
        dc, dg = _servo_rates(self.gate_servo, gcmd, c, g)
        if self.kaplan:
            dcb, db = _servo_rates(self.blade_servo, bcmd, cb, b)
        else:
            dcb = db = 0.0
        if self.elastic:
            q, h = self._boundary(g, 2.0 * self.h0 - self._w_minus(t - 2.0 * self.T_e))
            dq = 0.0
        elif g > G_SLAVED:
            r = q / g
            h = r * r
            dq = (self.h0 - h - self.f * q * abs(q)) / self.T_w
        else:
            h = self.h0 - self.f * q * q
            dq = 0.0
        P = self._power(g, h, q, n, b)[0]
        if bus:
            dn = 0.0
        else:
            m_t = P / (n if n > self.n_floor else self.n_floor)
            dn = (m_t - load - self.e_g * (n - 1.0)) / self.T_a
            if n <= 0.0 and dn < 0.0:
                dn = 0.0
        return dn, dg, dc, db, dcb, dq

    def step(self, dt: float, inputs=None) -> State:
        """Advance dt s with `inputs` held; returns the new State. PlantDomainError
        if the head at the turbine goes negative or the flow reverses."""
        if not dt > 0 or not math.isfinite(dt):
            raise ValueError(f"step: dt must be a positive finite time, got {dt!r}")
        latch = self.inputs
        latch.update(inputs)
        sv = self.gate_servo
        # the D/A range (0..24 mA = -0.25..1.25 pu): a command beyond a stroke
        # limit seats the stroke on the limit despite the dead zone
        gcmd = min(max(latch.gate_cmd, sv.lo - 0.25), sv.hi + 0.25)
        if self.kaplan:
            bs = self.blade_servo
            bcmd = min(max(latch.blade_cmd, bs.lo - 0.25), bs.hi + 0.25)
        else:
            bcmd = 0.0
        load = latch.load
        bus = latch.breaker
        if bus:
            self.n = latch.grid_freq
        h_max = self.h_max
        if not self.elastic:
            g = self.g
            c = self.c if sv.T_p > 0 else gcmd
            if max(g, c, gcmd) > G_SLAVED:  # the flow is a state at some point in the step
                # the servo moves monotonically towards c / gcmd, at most r_close fast
                g_min = min(g, c, gcmd)
                if math.isfinite(sv.r_close) and g - dt * sv.r_close > g_min:
                    g_min = g - dt * sv.r_close
                if g_min < G_SLAVED:
                    g_min = G_SLAVED
                h_now = (self.q / g) ** 2 if g > G_SLAVED else self.h0
                lam = 2.0 * _sqrt(max(h_now, 1.0)) / (g_min * self.T_w)
                if 1.0 / lam < h_max:
                    h_max = 1.0 / lam
        N = int(math.ceil(dt / h_max - 1e-9))
        if N < 1:
            N = 1
        hs = dt / N
        t = self.t
        n, g, c, b, cb, q = self.n, self.g, self.c, self.b, self.cb, self.q
        d = self._deriv
        glo, ghi = sv.lo, sv.hi
        for _ in range(N):
            k1 = d(t, n, g, c, b, cb, q, gcmd, bcmd, load, bus)
            h2 = 0.5 * hs
            k2 = d(t + h2, n + h2 * k1[0], g + h2 * k1[1], c + h2 * k1[2], b + h2 * k1[3], cb + h2 * k1[4], q + h2 * k1[5], gcmd, bcmd, load, bus)
            k3 = d(t + h2, n + h2 * k2[0], g + h2 * k2[1], c + h2 * k2[2], b + h2 * k2[3], cb + h2 * k2[4], q + h2 * k2[5], gcmd, bcmd, load, bus)
            k4 = d(t + hs, n + hs * k3[0], g + hs * k3[1], c + hs * k3[2], b + hs * k3[3], cb + hs * k3[4], q + hs * k3[5], gcmd, bcmd, load, bus)
            w = hs / 6.0
            n += w * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0])
            g += w * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1])
            c += w * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2])
            b += w * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
            cb += w * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4])
            q += w * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5])
            t += hs
            if g < glo:
                g = glo
            elif g > ghi:
                g = ghi
            if self.kaplan:
                bs = self.blade_servo
                b = bs.lo if b < bs.lo else (bs.hi if b > bs.hi else b)
            if n < 0.0:
                n = 0.0
            if self.elastic:
                self.t = t
                qe, he = self._boundary(g, 2.0 * self.h0 - self._w_minus(t - 2.0 * self.T_e))
                self._push(t, he + self.f * qe * qe - self.Z * qe)
            elif g <= G_SLAVED:
                q = g * _sqrt(self.h0) / _sqrt(1.0 + self.f * g * g)
            elif q < 0.0:
                raise PlantDomainError(t, "flow", q, "reverse flow through the turbine")
        self.t = t
        self.n, self.g, self.c, self.b, self.cb, self.q = n, g, c, b, cb, q
        self.state = self._make_state()
        return self.state

    def _turbine_now(self):
        """(q, h) at the turbine now."""
        g = self.g
        if self.elastic:
            return self._boundary(g, 2.0 * self.h0 - self._w_minus(self.t - 2.0 * self.T_e))
        q = self.q
        if g > G_SLAVED:
            r = q / g
            return q, r * r
        return q, self.h0 - self.f * q * q

    def _make_state(self) -> State:
        latch = self.inputs
        q, h = self._turbine_now()
        n = self.n
        P, eta, bc = self._power(self.g, h, q, n, self.b)
        m_t = P / (n if n > self.n_floor else self.n_floor)
        st = State()
        st.t = self.t
        st.speed = n
        st.gate = self.g
        st.blade = self.b
        st.torque = m_t
        st.mech_power = m_t * n
        st.head = h
        st.flow = q
        st.load = latch.load
        me = m_t if latch.breaker else latch.load + self.e_g * (n - 1.0)
        st.elec_torque = me
        st.power = me * n
        st.breaker = latch.breaker
        st.grid_freq = latch.grid_freq
        st.gate_cmd = latch.gate_cmd
        st.blade_cmd = latch.blade_cmd
        st.efficiency = eta
        st.blade_cam = bc
        return st

    # -- analysis ----------------------------------------------------------------
    def measure(self, state=None):
        """Transducer readings (pu) of `state` (default: the last state)."""
        return self.transducers.measure(self.state if state is None else state)

    def _op(self, operating_point):
        op = operating_point
        if op is None or op == "no_load":
            return self.g_nl, 1.0, None
        if op == "full_load":
            return self.g_fl, 1.0, None
        if isinstance(op, dict):
            unknown = set(op) - {"gate", "speed", "head"}
            if unknown:
                raise ValueError(f"linearize: unknown field(s) {sorted(unknown)}")
            return float(op.get("gate", self.g_nl)), float(op.get("speed", 1.0)), op.get("head")
        raise ValueError(f"operating point must be 'no_load', 'full_load' or a dict, got {op!r}")

    def linearize(self, operating_point=None, step: float = 1e-6) -> LinearCoefficients:
        """e_y, e_x, e_h, e_qy, e_qx, e_qh at {gate, speed=1, head=steady} by central
        differences of m_t(g, n, h) (blade on cam) and q(g, n, h) = g sqrt(h)."""
        g, n, h = self._op(operating_point)
        if h is None:
            h = self.steady_flow_head(g)[1]
        h = float(h)

        def m(gg, nn, hh):
            return self.torque(gg, hh, gg * _sqrt(hh), nn)

        def qf(gg, nn, hh):
            return gg * _sqrt(hh)

        e = step
        return LinearCoefficients(
            e_y=(m(g + e, n, h) - m(g - e, n, h)) / (2 * e),
            e_x=(m(g, n + e, h) - m(g, n - e, h)) / (2 * e),
            e_h=(m(g, n, h + e) - m(g, n, h - e)) / (2 * e),
            e_qy=(qf(g + e, n, h) - qf(g - e, n, h)) / (2 * e),
            e_qx=(qf(g, n + e, h) - qf(g, n - e, h)) / (2 * e),  # 0: q = g sqrt(h) has no speed term
            e_qh=(qf(g, n, h + e) - qf(g, n, h - e)) / (2 * e),
        )

    def state_space(self, operating_point=None, basis="flow", bus=False):
        """Continuous-time (A, B, C, D) linearized at the operating point (rigid
        column with this plant's T_w and the linearized head loss 2 f q0,
        servomotor in its linear range; for an elastic penstock this is its
        rigid approximation)."""
        sv = self.gate_servo
        g, _, h = self._op(operating_point)
        q0 = self.steady_flow_head(g)[0] if h is None else g * _sqrt(float(h))
        return state_space(self.linearize(operating_point), self.T_w, self.T_a, self.e_g, sv.T_y, sv.T_p,
                           basis=basis, bus=bus, head_loss_slope=2.0 * self.f * q0)
