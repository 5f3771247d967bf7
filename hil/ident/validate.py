r"""Validation of an identified unit against what the bench knows (issue: validation against the truth).

* ``truth``: the plant file's own linearization at the test's operating point
  (`hil.plant`: `linearize()` of a nonlinear unit at the mean gate of the
  isolated test, the coefficients of a linear one), its T_w, T_a, e_g and
  servomotor times, r_f = 2 f q0 (the linearized head loss), e_n = e_g - e_x.
* ``identified_state_space`` / ``true_state_space``: continuous (A, B, C, D)
  of both (`hil.plant.state_space`), for the Bode and step plots, the
  cross-validation simulation and the tuner.
* ``cross_validate``: the identified model driven by another run's recorded
  gate command (ZOH exact at the control period) against that run's
  measured stroke, head, power (grid) and speed (isolated):
  fit = 100 (1 - |y - y_model| / |y - mean(y)|) %.
* ``tuner_comparison``: `hil-bench tune`'s optimizer (hil/bench/tune.py) on the
  identified model and on the true one; the gains' relative distance and
  the identified gains' ITAE on the true plant against the true optimum.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal

from hil.ident.record import Segment
from hil.plant import LinearCoefficients, discretize_zoh, load_plant, state_space

__all__ = ["truth", "identified_state_space", "true_state_space", "cross_validate", "tuner_comparison",
           "TUNER_BOUND"]

TUNER_BOUND = 0.10   # stated distance: Kp and T_I within 10 % of the true model's optimum


def truth(plant_path, gate: float) -> dict:
    """The true physical parameters of the plant file at stroke `gate` (pu)."""
    plant = load_plant(plant_path)
    if plant.kind == "linear":
        c = plant.coefficients
        T_y, T_p, r_f = plant.T_y, plant.T_p, 0.0
        op = {"gate": plant.gate0}
    else:
        op = {"gate": float(gate)}
        c = plant.linearize(op)
        T_y, T_p = plant.gate_servo.T_y, plant.gate_servo.T_p
        q0, _ = plant.steady_flow_head(float(gate))
        r_f = 2.0 * plant.f * q0
    out = dict(c._asdict())
    out.update({"T_w": float(plant.T_w), "T_a": float(plant.T_a), "e_g": float(plant.e_g), "T_y": float(T_y),
                "T_p": float(T_p), "r_f": float(r_f), "e_n": float(plant.e_g - c.e_x), "K_s": 1.0,
                "model": plant.kind, "operating_point": op})
    return out


def identified_state_space(values: dict, bus: bool = False):
    """hil.plant StateSpace of the identified unit (values: name -> float)."""
    c = LinearCoefficients(values["e_y"], values["e_x"], values["e_h"], values["e_qy"], values.get("e_qx", 0.0),
                           values["e_qh"])
    return state_space(c, values["T_w"], values["T_a"], values["e_g"], values["T_y"], values.get("T_p", 0.0),
                       bus=bus, head_loss_slope=values.get("r_f", 0.0))


def true_state_space(t: dict, bus: bool = False):
    c = LinearCoefficients(*(t[k] for k in LinearCoefficients._fields))
    return state_space(c, t["T_w"], t["T_a"], t["e_g"], t["T_y"], t["T_p"], bus=bus, head_loss_slope=t["r_f"])


def simulate_segment(values: dict, seg: Segment) -> dict[str, np.ndarray]:
    """The identified model's stroke, head and power (grid) or speed (isolated) over a segment, driven by
    its recorded gate command, started at rest at the pre-test operating point."""
    bus = seg.phase == "grid"
    ss = identified_state_space(values, bus=bus)
    A, B = ss.A, ss.B[:, :1]
    Phi, Gam = discretize_zoh(A, B, seg.period)
    u = seg.signals["u"] - seg.before["u"]
    x = np.zeros(A.shape[0])
    outs = np.empty((u.size, ss.C.shape[0]))
    C, D = ss.C, ss.D[:, :1]
    for k in range(u.size):
        outs[k] = C @ x + D[:, 0] * u[k]
        x = Phi @ x + Gam[:, 0] * u[k]
    names = ss.outputs
    res = {"gate": outs[:, names.index("y")] + seg.before["gate"],
           "head": outs[:, names.index("h")] + seg.before["head"]}
    if bus:
        res["power"] = outs[:, names.index("m_t")] + seg.before["power"]
    else:
        res["speed"] = outs[:, names.index("x")] + seg.before["speed"]
    return res


def fit_percent(y: np.ndarray, yhat: np.ndarray) -> float:
    d = y - np.mean(y)
    den = float(np.linalg.norm(d))
    return float(100.0 * (1.0 - np.linalg.norm(y - yhat) / den)) if den > 0 else math.nan


def cross_validate(values: dict, segments: list[Segment]) -> list[dict]:
    """Per segment and signal: the identified model's fit (%) on that segment's measured signals."""
    out = []
    for seg in segments:
        sim = simulate_segment(values, seg)
        out.append({"segment": seg.index, "phase": seg.phase, "loop": seg.loop,
                    "fit_percent": {k: fit_percent(seg.signals[k], v) for k, v in sim.items()}})
    return out


def tuner_comparison(values: dict, t: dict, period: float = 0.02, criterion: str = "power", droop: float = 0.04,
                     zeta_min: float = 0.5, form: str = "pi") -> dict:
    """hil-bench tune's optimum on the identified and on the true model, and how far apart they are."""
    from hil.bench.tune import evaluate, loop_model, optimize_gains
    bus = criterion == "power"
    m_id = loop_model(identified_state_space(values, bus=bus), period, criterion, droop)
    m_tr = loop_model(true_state_space(t, bus=bus), period, criterion, droop)
    best_id = optimize_gains(m_id, values["T_w"], values["T_a"], zeta_min, form)
    best_tr = optimize_gains(m_tr, t["T_w"], t["T_a"], zeta_min, form)
    on_true = evaluate(m_tr, best_id["kp"], best_id["ti"], best_id["td"], best_tr["horizon_s"], zeta_min)
    d_kp = best_id["kp"] / best_tr["kp"] - 1.0
    d_ti = best_id["ti"] / best_tr["ti"] - 1.0
    return {"criterion": criterion, "form": form, "zeta_min": zeta_min, "droop": droop,
            "identified": {k: best_id[k] for k in ("kp", "ti", "td", "itae", "zeta")},
            "true": {k: best_tr[k] for k in ("kp", "ti", "td", "itae", "zeta")},
            "identified_gains_on_true_plant": {k: on_true[k] for k in ("itae", "zeta", "stable")},
            "kp_distance": d_kp, "ti_distance": d_ti,
            "itae_ratio": on_true["itae"] / best_tr["itae"] if best_tr["itae"] > 0 else math.nan,
            "bound": TUNER_BOUND, "within_bound": bool(abs(d_kp) <= TUNER_BOUND and abs(d_ti) <= TUNER_BOUND)}


def bode(ss, inp: int, out: int, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(magnitude, phase deg) of one channel of a continuous StateSpace."""
    num, den = signal.ss2tf(ss.A, ss.B, ss.C, ss.D, input=inp)
    _, H = signal.freqs(num[out], den, worN=w)
    return np.abs(H), np.unwrap(np.angle(H)) * 180.0 / np.pi
