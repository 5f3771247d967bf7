"""Nonlinear (IEEE 1992) plant: linearization, RK4 accuracy, elastic penstock,
servomotor limits, start-up, breaker and load rejection, Kaplan efficiency, domain."""
from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.signal import cont2discrete

from hil.plant import PlantDomainError, load_plant, plant_from_dict

ROOT = Path(__file__).resolve().parents[1]
PLANTS = ROOT / "configs/plants"
T = 0.02


def doc_of(name):
    return tomllib.loads((PLANTS / f"{name}.toml").read_text())


def plant_with(name, **changes):
    doc = copy.deepcopy(doc_of(name))
    for k, v in changes.items():
        sec, key = k.split(".")
        if v is None:
            doc[sec].pop(key, None)
        else:
            doc[sec][key] = v
    return plant_from_dict(doc, f"{name}(modified)")


def ieee_constants(doc):
    """A_t and q_NL from the plant file, computed here from the IEEE definitions."""
    f = doc["penstock"].get("head_loss", 0.0)
    gnl, gfl = doc["turbine"]["gate_no_load"], doc["turbine"]["gate_full_load"]
    qnl = gnl / math.sqrt(1 + f * gnl ** 2)
    qfl = gfl / math.sqrt(1 + f * gfl ** 2)
    hfl = 1 - f * qfl ** 2
    return 1.0 / (hfl * (qfl - qnl)), qnl, f


@pytest.mark.parametrize("name", ["francis_medium_head", "high_head_elastic", "kaplan_low_head"])
@pytest.mark.parametrize("gate", [0.3, 0.6, 0.85])
def test_linearize_matches_analytic_ieee_partials(name, gate):
    doc = doc_of(name)
    p = load_plant(PLANTS / f"{name}.toml")
    At, qnl, f = ieee_constants(doc)
    D = doc["turbine"]["damping"]
    q = gate / math.sqrt(1 + f * gate ** 2)
    h = 1 - f * q ** 2
    P0 = At * h * (q - qnl)
    # torque m_t = P/n at n = 1, q = g sqrt(h); on cam (eta = 1, no first-order blade effect)
    expect = dict(
        e_y=At * h ** 1.5,
        e_x=-D * gate - P0,
        e_h=At * (1.5 * gate * math.sqrt(h) - qnl),
        e_qy=math.sqrt(h),
        e_qx=0.0,
        e_qh=gate / (2 * math.sqrt(h)),
    )
    got = p.linearize({"gate": gate})._asdict()
    for k, v in expect.items():
        assert got[k] == pytest.approx(v, rel=1e-7, abs=1e-8), k


def test_small_signal_matches_linear_model():
    """A small gate step on the infinite bus: nonlinear torque vs the linear model
    built from plant.state_space (the tuner's path)."""
    p = plant_with("francis_medium_head", **{"servo.dead_zone": 0.0})
    g0, dg = 0.6, 0.002
    p.reset({"gate": g0, "breaker": True})
    m0 = p.state.torque
    ss = p.state_space({"gate": g0}, bus=True)
    Ad, Bd, Cd, Dd, _ = cont2discrete((ss.A, ss.B, ss.C, ss.D), T, method="zoh")
    s = np.zeros(ss.A.shape[0])
    worst = 0.0
    for _ in range(250):
        st = p.step(T, {"gate_cmd": g0 + dg})
        s = Ad @ s + Bd @ np.array([dg, 0.0])
        m_lin = (Cd @ s)[4]
        worst = max(worst, abs((st.torque - m0) - m_lin) / dg)
    assert worst < 0.02, worst  # second-order terms ~ dg


def ieee_rhs(doc, gcmd, load):
    """Independent IEEE-1992 rigid-column RHS over (n, g, c, q) (no dead zone, in the linear servo range)."""
    At, qnl, f = ieee_constants(doc)
    D = doc["turbine"]["damping"]
    Tw, Ta = doc["penstock"]["T_w"], doc["unit"]["T_a"]
    Tp, Ty = doc["servo"]["T_p"], doc["servo"]["T_y"]

    def rhs(t, s):
        n, g, c, q = s
        h = (q / g) ** 2
        P = At * h * (q - qnl) - D * g * (n - 1)
        return [(P / n - load) / Ta, (c - g) / Ty, (gcmd - c) / Tp, (1 - h - f * q * abs(q)) / Tw]

    return rhs


def test_rk4_against_solve_ivp():
    doc = doc_of("francis_medium_head")
    doc["servo"]["dead_zone"] = 0.0
    p = plant_from_dict(copy.deepcopy(doc), "francis(no dead zone)")
    g0 = 0.6
    p.reset({"gate": g0})
    load = p.state.load + 0.02
    gcmd = g0 + 0.04  # 0.04 / T_y = 0.08 pu/s < 0.2 pu/s rate limit: linear range
    q0 = p.state.flow
    sol = solve_ivp(ieee_rhs(doc, gcmd, load), (0, 10.0), [1.0, g0, g0, q0], method="Radau",
                    rtol=1e-11, atol=1e-13, t_eval=np.arange(1, 501) * T, dense_output=False)
    err_n = err_h = 0.0
    for k in range(500):
        st = p.step(T, {"gate_cmd": gcmd, "load": load})
        n, g, c, q = sol.y[:, k]
        err_n = max(err_n, abs(st.speed - n))
        err_h = max(err_h, abs(st.head - (q / g) ** 2))
    assert err_n < 1e-7 and err_h < 1e-7, (err_n, err_h)


def ideal_elastic(T_e, Z_p, **more):
    """Elastic penstock with the ideal turbine P = g h^1.5, q = g h^0.5 (seed coefficients at g = 1)."""
    doc = copy.deepcopy(doc_of("high_head_elastic"))
    doc["turbine"].update(gate_full_load=1.0, gate_no_load=0.0, damping=0.0)
    doc["penstock"].update(T_e=T_e, Z_p=Z_p, head_loss=0.0)
    doc["servo"].update(T_p=0.0, T_y=0.001, opening_time=0.0, closing_time=0.0, dead_zone=0.0)
    for k, v in more.items():
        sec, key = k.split(".")
        doc[sec][key] = v
    return plant_from_dict(doc, "ideal elastic")


@pytest.mark.parametrize("Z_p", [0.8, 1.5, 3.0])
def test_elastic_first_reflection(Z_p):
    T_e = 0.5
    p = ideal_elastic(T_e, Z_p)
    p.reset({"gate": 1.0, "breaker": True})
    g1 = 0.99
    st = None
    for _ in range(int(0.2 / T)):  # servo settled (T_y = 1 ms), before the reflection at 2 T_e
        st = p.step(T, {"gate_cmd": g1})
    # exact nonlinear first wave: h + Z q = 1 + Z q0 (q0 = 1), q = g1 sqrt(h)
    h = brentq(lambda hh: hh + Z_p * g1 * math.sqrt(hh) - (1 + Z_p), 1e-9, 4)
    assert st.head == pytest.approx(h, abs=1e-12)
    assert st.mech_power == pytest.approx(g1 * h ** 1.5, abs=1e-12)
    # small-signal: m_t(0+) / dy = 1 - 1.5 Z_p / (1 + 0.5 Z_p)
    ratio = (st.torque - 1.0) / (g1 - 1.0)
    small = 1 - 1.5 * Z_p / (1 + 0.5 * Z_p)
    assert ratio == pytest.approx(small, abs=0.02)
    # ... and the small-signal limit itself: the ratio error shrinks with the step (~0.5 |dy|)
    q = ideal_elastic(T_e, Z_p)
    q.reset({"gate": 1.0, "breaker": True})
    for _ in range(int(0.2 / T)):
        sq = q.step(T, {"gate_cmd": 1.0 - 1e-4})
    assert (sq.torque - 1.0) / -1e-4 == pytest.approx(small, abs=1e-4)
    # ... and it is the first reflection: after 2 T_e the head moves again
    for _ in range(int((2 * T_e + 0.1) / T)):
        st2 = p.step(T, {"gate_cmd": g1})
    assert abs(st2.head - h) > 1e-3


def test_elastic_converges_to_rigid():
    T_w = 1.25
    rigid = plant_with("francis_medium_head", **{"servo.dead_zone": 0.0})
    errs = []
    for T_e in (0.2, 0.05, 0.0125):
        el = plant_with("high_head_elastic", **{"penstock.T_e": T_e, "penstock.Z_p": None, "penstock.T_w": T_w,
                                                "penstock.head_loss": 0.02, "servo.dead_zone": 0.0,
                                                "turbine.gate_full_load": 0.913, "turbine.gate_no_load": 0.08,
                                                "unit.T_a": 7.0, "servo.T_y": 0.5, "servo.opening_time": 5.0,
                                                "servo.closing_time": 5.0})
        worst = 0.0
        for p in (rigid, el):
            p.reset({"gate": 0.6})
        load = rigid.state.load
        for _ in range(250):
            a = rigid.step(T, {"gate_cmd": 0.7, "load": load})
            b = el.step(T, {"gate_cmd": 0.7, "load": load})
            worst = max(worst, abs(a.head - b.head), abs(a.speed - b.speed))
        errs.append(worst)
    # measured: 1.1e-2, 9.8e-4, 5.3e-5 (faster than first order in T_e)
    assert errs[1] < errs[0] / 4 and errs[2] < errs[1] / 4, errs
    assert errs[2] < 2e-4, errs


def test_servo_rate_limits_and_dead_zone():
    p = plant_with("francis_medium_head", **{"servo.opening_time": 10.0, "servo.closing_time": 4.0})
    p.reset({"gate": 0.3, "breaker": True})
    gates = [p.step(T, {"gate_cmd": 0.9}).gate for _ in range(400)]
    slope = (gates[250] - gates[50]) / (200 * T)  # 0.3 -> 0.9 at 0.1 pu/s takes 6 s
    assert slope == pytest.approx(0.1, rel=1e-6)
    gates = [p.step(T, {"gate_cmd": 0.1}).gate for _ in range(200)]
    slope = (gates[120] - gates[20]) / (100 * T)  # 0.9 -> 0.1 at 0.25 pu/s takes 3.2 s
    assert slope == pytest.approx(-0.25, rel=1e-6)
    for _ in range(500):
        st = p.step(T, {"gate_cmd": 0.2})
    dz = 0.0005
    assert st.gate == pytest.approx(0.2 - dz, abs=1e-6)  # approached from above... stops dz short
    st = p.step(T, {"gate_cmd": 0.2 - dz + 0.0004})
    g = st.gate
    for _ in range(100):
        st = p.step(T, {"gate_cmd": 0.2 - dz + 0.0004})  # inside the dead zone: no motion
    assert abs(st.gate - g) < 1e-7
    for _ in range(500):
        st = p.step(T, {"gate_cmd": -0.5})
    assert st.gate == 0.0  # stroke limit


def test_startup_from_standstill_reaches_speed():
    p = load_plant(PLANTS / "francis_medium_head.toml")
    st = p.reset("standstill")
    assert st.speed == 0.0 and st.gate == 0.0 and st.head == pytest.approx(1.0)
    # simple speed loop in the test: gate = g_NL + 1.0 (1 - n), start limit 0.25
    speeds = []
    for _ in range(int(120 / T)):
        g = min(0.25, max(0.0, p.g_nl + 1.0 * (1.0 - st.speed)))
        st = p.step(T, {"gate_cmd": g})
        assert math.isfinite(st.speed) and math.isfinite(st.torque)
        speeds.append(st.speed)
    assert speeds[0] == 0.0 and speeds[200] > 0.05  # it breaks away once the gate passes ~q_NL
    assert max(speeds) < 1.1
    assert st.speed == pytest.approx(1.0, abs=0.01)


def test_standstill_closed_gate_does_not_turn_backwards():
    p = load_plant(PLANTS / "francis_medium_head.toml")
    p.reset("standstill")
    for _ in range(100):
        st = p.step(T, {"gate_cmd": 0.0, "load": 0.1})
    assert st.speed == 0.0


def test_infinite_bus_and_load_rejection():
    p = load_plant(PLANTS / "francis_medium_head.toml")
    p.reset({"gate": 0.85, "breaker": True, "grid_freq": 1.0})
    p0 = p.state.power
    assert p0 == pytest.approx(p.state.mech_power)
    for gf in (1.0, 1.001, 1.002):
        st = p.step(T, {"grid_freq": gf})
        assert st.speed == gf
    st = p.step(T, {"grid_freq": 1.0})
    # breaker trips: local load 0, governor (in the test) closes towards no-load gate
    peak = 0.0
    for _ in range(int(20 / T)):
        st = p.step(T, {"breaker": False, "load": 0.0, "gate_cmd": p.g_nl})
        peak = max(peak, st.speed)
        assert st.power == 0.0
    assert 1.05 < peak < 1.6
    assert st.gate == pytest.approx(p.g_nl, abs=1e-3)


def test_kaplan_off_cam_efficiency():
    p = load_plant(PLANTS / "kaplan_low_head.toml")
    p.reset({"gate": 0.6, "breaker": True})
    on = p.state
    assert on.efficiency == 1.0 and on.blade == pytest.approx(on.blade_cam)
    off = p.reset({"gate": 0.6, "breaker": True, "blade": on.blade_cam - 0.1})
    assert off.efficiency == pytest.approx(1 - 2.0 * 0.01)
    assert off.mech_power == pytest.approx(0.98 * on.mech_power, rel=1e-12)  # P_NL loss scales too (D term 0 at n = 1)
    # the blade servomotor follows its command
    for _ in range(int(30 / T)):
        st = p.step(T, {"blade_cmd": on.blade_cam})
    assert st.blade == pytest.approx(on.blade_cam, abs=0.0015)
    assert st.efficiency > 0.9999


def test_negative_head_is_a_domain_error():
    # instant full closure of a long elastic penstock: the returning wave drives the head below zero
    p = ideal_elastic(0.5, 1.5)
    p.reset({"gate": 1.0, "breaker": True})
    with pytest.raises(PlantDomainError) as ei:
        for _ in range(100):
            p.step(T, {"gate_cmd": 0.0})
    assert ei.value.variable == "head" and 0.9 < ei.value.t < 1.2  # after the round trip 2 T_e
    assert "head" in str(ei.value) and "t =" in str(ei.value)


def test_bad_inputs_rejected():
    p = load_plant(PLANTS / "francis_medium_head.toml")
    with pytest.raises(ValueError, match="non-finite"):
        p.step(T, {"gate_cmd": math.inf})
    with pytest.raises(ValueError, match="unknown"):
        p.step(T, {"gate": 0.5})
    with pytest.raises(ValueError):
        p.reset("warp_speed")


def test_variable_dt_elastic_close_to_fixed_dt():
    """Wall-clock stepping (irregular dt) of the elastic penstock tracks fixed-T stepping."""
    a = load_plant(PLANTS / "high_head_elastic.toml")
    b = load_plant(PLANTS / "high_head_elastic.toml")
    for p in (a, b):
        p.reset({"gate": 0.5})
    load = a.state.load
    rng = np.random.default_rng(7)
    tb = 0.0
    worst = 0.0
    for k in range(1, 301):
        inp = {"gate_cmd": 0.7, "load": load}
        sa = a.step(T, inp)
        while tb < k * T - 1e-12:
            dt = min(float(rng.uniform(0.003, 0.03)), k * T - tb)
            sb = b.step(dt, inp)
            tb += dt
        worst = max(worst, abs(sa.head - sb.head), abs(sa.speed - sb.speed))
    assert worst < 1e-5, worst  # measured 1.6e-6 (RK4 sub-steps and the W- grid interpolation)


def test_nonlinear_ideal_rigid_turbine_small_step_dip():
    """IEEE form with A_t = 1, q_NL = 0, D = 0, no loss is the ideal turbine: a small
    gate step with speed held follows m_t/dy = 1 - 3 e^{-2t/T_w} to O(dy)."""
    p = plant_with("francis_medium_head", **{"turbine.gate_full_load": 1.0, "turbine.gate_no_load": 0.0,
                                             "turbine.damping": 0.0, "penstock.head_loss": 0.0,
                                             "servo.T_p": 0.0, "servo.T_y": 0.002, "servo.opening_time": 0.0,
                                             "servo.closing_time": 0.0, "servo.dead_zone": 0.0})
    p.reset({"gate": 1.0, "breaker": True})
    dy = -0.004
    worst = 0.0
    for k in range(1, 151):
        st = p.step(T, {"gate_cmd": 1.0 + dy})
        t = k * T
        worst = max(worst, abs((st.torque - 1.0) / dy - (1 - 3 * math.exp(-2 * t / p.T_w))))
    assert worst < 0.03, worst  # servo lag 2 ms and the second-order terms ~ 3 |dy|


def test_kaplan_cam_is_bilinear_and_clamped():
    """The plant's cam against scipy's regular-grid interpolation of the plant file's table."""
    from scipy.interpolate import RegularGridInterpolator

    p = load_plant(PLANTS / "kaplan_low_head.toml")
    k = p.config.sections["kaplan"]
    ref = RegularGridInterpolator((k["cam_head"], k["cam_gate"]), np.array(k["cam_blade"]))
    gs, hs = k["cam_gate"], k["cam_head"]
    rng = np.random.default_rng(5)
    pts = [(g, h) for g in gs for h in hs]                                  # the nodes
    pts += [(float(g), float(h)) for g, h in zip(rng.uniform(gs[0] - 0.2, gs[-1] + 0.2, 300),
                                                 rng.uniform(hs[0] - 0.2, hs[-1] + 0.2, 300))]
    for g, h in pts:
        gc = min(max(g, gs[0]), gs[-1])                                     # clamped at the edges
        hc = min(max(h, hs[0]), hs[-1])
        assert p.cam(g, h) == pytest.approx(float(ref([hc, gc])[0]), abs=1e-12), (g, h)
