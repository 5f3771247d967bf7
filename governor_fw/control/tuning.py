"""Tuning rule of the grid-connected power loop: from the unit's model to PI gains.

Pure formulas, shared by the firmware's self-tuning governor (selftune.py, on
the model its RLS estimates on line) and the offline tuner (``hil-bench
tune`` reports the rule's gains beside its optimum at every table point), so
the rule lives in one place.

Model (seed 001 ch. 1: linear turbine and rigid water column, m_t = e_h h +
e_y y, q = e_qh h + e_qy y, h = -T_w dq/dt), from the guide-vane stroke y to
the power P on the infinite bus (speed held):

    P(s) / y(s) = K (1 - T_z s) / (1 + tau s)
    K   = e_y                                                  (static gain, pu/pu)
    tau = e_qh T_w                                             (column time constant, s)
    T_z = (e_h e_qy / e_y - e_qh) T_w                         (water-hammer zero, s)

with the servomotor lag 1/(1 + T_y s) before it and the power-control error
e = e_p (Pc - P).  The rule puts the PI zero on the column pole (T_I = tau)
and chooses the loop gain k = e_p K Kp / tau so that the remaining loop
k (1 - T_z s) / (s (1 + T_y s)) closes with the damping ratio zeta:

    T_y s^2 + (1 - k T_z) s + k = 0,   zeta = (1 - k T_z) / (2 sqrt(k T_y))
    sqrt(k) = (sqrt(zeta^2 T_y + T_z) - zeta sqrt(T_y)) / T_z      (T_z > 0)
    k = 1 / (4 zeta^2 T_y)                                         (T_z = 0)

    Kp = k tau / (e_p K),   Ki = Kp / T_I = k / (e_p K)

C equivalent: ``double power_loop_gain(double T_z, double T_y, double zeta)``;
no allocation, no exception (the caller checks its inputs).  The C port:
governor_fw/c/gfw_tuning.{h,c}.
"""

from __future__ import annotations

import math

__all__ = ["power_loop_gain", "power_pi_gains", "power_model_of_linearization"]

_sqrt = math.sqrt
_INF = math.inf


def power_loop_gain(zero_time: float, servo_time: float, zeta: float) -> float:
    """Loop gain k [1/s] of the power loop for the damping ratio zeta.

    zero_time: T_z >= 0 s (water-hammer zero); servo_time: T_y > 0 s (servomotor
    and the loop's other lags); zeta in (0, 1].  Inputs are the caller's to check;
    4 zeta^2 T_y underflowing to 0 (a subnormal zeta or T_y) gives inf, not an exception.
    """
    if zero_time <= 1e-9:
        d = 4.0 * zeta * zeta * servo_time
        return 1.0 / d if d > 0.0 else _INF
    r = (_sqrt(zeta * zeta * servo_time + zero_time) - zeta * _sqrt(servo_time)) / zero_time
    return r * r


def power_pi_gains(gain: float, column_time: float, zero_time: float, servo_time: float,
                   power_droop: float, zeta: float) -> tuple[float, float]:
    """(Kp, Ki [1/s]) of the rule for P/y = K (1 - T_z s)/(1 + tau s) (not for the tick: allocates a tuple).

    gain K > 0 pu/pu, column_time tau > 0 s, zero_time T_z >= 0 s, servo_time T_y > 0 s,
    power_droop e_p > 0, zeta in (0, 1].  ValueError names a bad argument.
    """
    for name, v, lo in (("gain", gain, 0.0), ("column_time", column_time, 0.0),
                        ("servo_time", servo_time, 0.0), ("power_droop", power_droop, 0.0)):
        if not (math.isfinite(v) and v > lo):
            raise ValueError(f"power_pi_gains {name}: must be finite and > {lo}, got {v!r}")
    if not (math.isfinite(zero_time) and zero_time >= 0.0):
        raise ValueError(f"power_pi_gains zero_time: must be finite and >= 0, got {zero_time!r}")
    if not (math.isfinite(zeta) and 0.0 < zeta <= 1.0):
        raise ValueError(f"power_pi_gains zeta: must be in (0, 1], got {zeta!r}")
    droop_gain = power_droop * gain
    if not droop_gain > 0.0:
        raise ValueError(f"power_pi_gains power_droop: e_p K = {power_droop!r} * {gain!r} underflows to 0")
    k = power_loop_gain(zero_time, servo_time, zeta)
    ki = k / droop_gain
    return ki * column_time, ki


def power_model_of_linearization(e_y: float, e_h: float, e_qy: float, e_qh: float,
                                 T_w: float) -> tuple[float, float, float]:
    """(K, tau, T_z) of the stroke -> power model from the linear coefficients and T_w (s)."""
    return e_y, e_qh * T_w, (e_h * e_qy / e_y - e_qh) * T_w
