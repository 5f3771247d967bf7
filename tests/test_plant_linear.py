"""Linear plant: exact discretization, the ideal turbine's dip, droop, servo limits."""
from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.signal import cont2discrete

from hil.plant import discretize_zoh, load_plant, plant_from_dict, state_space

ROOT = Path(__file__).resolve().parents[1]
TEXTBOOK = ROOT / "configs/plants/textbook_linear.toml"
T = 0.02


def textbook_doc():
    return tomllib.loads(TEXTBOOK.read_text())


def plant_with(**changes):
    """Textbook plant with changes {"section.key": value}."""
    doc = textbook_doc()
    for k, v in changes.items():
        sec, key = k.split(".")
        doc[sec][key] = v
    return plant_from_dict(copy.deepcopy(doc), "textbook(modified)")


def seed_rhs(p):
    """Seed 000/001 equations in their own state (x, y, h): dh/dt from differentiating
    q = e_qy y + e_qx x + e_qh h and h = -T_w dq/dt (an independent route)."""
    c = p.coefficients
    Ta, Tw, eg, Ty = p.T_a, p.T_w, p.e_g, p.T_y

    def f(t, s, ycmd, mg0, bus):
        x, y, h = s
        m_t = c.e_y * y + c.e_x * x + c.e_h * h
        dx = 0.0 if bus else (m_t - mg0 - eg * x) / Ta
        dy = (ycmd - y) / Ty
        dh = (-h / Tw - c.e_qy * dy - c.e_qx * dx) / c.e_qh
        return [dx, dy, dh]

    return f


def run_against_ivp(p, inputs, bus=False):
    """Step the plant and integrate the seed ODE on each held interval; max abs error."""
    f = seed_rhs(p)
    st = p.state
    s = [st.speed - 1.0, st.gate - p.gate0, st.head - 1.0]
    err = 0.0
    for gate_cmd, load in inputs:
        st = p.step(T, {"gate_cmd": gate_cmd, "load": load, "breaker": bus})
        sol = solve_ivp(f, (0.0, T), s, args=(gate_cmd - p.gate0, load - p.torque0, bus),
                        method="DOP853", rtol=1e-13, atol=1e-15)
        s = list(sol.y[:, -1])
        err = max(err, abs(st.speed - 1.0 - s[0]), abs(st.gate - p.gate0 - s[1]), abs(st.head - 1.0 - s[2]))
    return err


def test_exact_discretization_matches_fine_integration():
    p = load_plant(TEXTBOOK)
    rng = np.random.default_rng(3)
    seq = []
    for _ in range(40):
        g = 0.8 + 0.1 * rng.uniform(-1, 1)
        ld = 0.8 + 0.05 * rng.uniform(-1, 1)
        seq += [(g, ld)] * int(rng.integers(1, 6))
    err = run_against_ivp(p, seq)
    assert err <= 1e-9, err


def test_singular_A_still_exact():
    # e_n = e_g - e_x = 0 and e_qx = 0: the speed column of A is zero.
    p = plant_with(**{"linear.e_x": 0.0, "unit.e_g": 0.0})
    ss = p.state_space()
    assert np.linalg.matrix_rank(ss.A) < ss.A.shape[0]
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.inv(ss.A)  # the seed's A^-1 (Phi - I) B does not exist
    err = run_against_ivp(p, [(0.85, 0.8)] * 20 + [(0.85, 0.82)] * 30)
    assert err <= 1e-9, err


def test_discretization_against_cont2discrete_dc_gain_and_eigenvalues():
    p = load_plant(TEXTBOOK)
    ss = p.state_space()
    Phi, Gam = discretize_zoh(ss.A, ss.B, T)
    Ad, Bd, *_ = cont2discrete((ss.A, ss.B, ss.C, ss.D), T, method="zoh")
    assert np.allclose(Phi, Ad, atol=1e-14) and np.allclose(Gam, Bd, atol=1e-14)
    # eigenvalues of Phi are e^{lambda T}
    lam = np.linalg.eigvals(ss.A)
    mu = np.linalg.eigvals(Phi)
    assert np.allclose(np.sort_complex(mu), np.sort_complex(np.exp(lam * T)), atol=1e-12)
    # DC gain: discrete (I - Phi)^-1 Gam equals continuous -A^-1 B
    dc_d = np.linalg.solve(np.eye(len(Phi)) - Phi, Gam)
    dc_c = -np.linalg.solve(ss.A, ss.B)
    assert np.allclose(dc_d, dc_c, rtol=1e-9, atol=1e-12)
    # and the physical static gains: a load step dm gives x = -dm / e_n (no governor, e_n = 1)
    assert dc_c[0, 1] == pytest.approx(-1.0 / (p.e_g - p.coefficients.e_x), rel=1e-12)


def test_ideal_turbine_gate_step_speed_held_dip():
    # instant gate (T_y = 0), speed held by the infinite bus
    p = plant_with(**{"servo.T_y": 0.0})
    p.reset({"breaker": True, "grid_freq": 1.0})
    dy = 0.05
    worst = 0.0
    for k in range(1, 301):
        st = p.step(T, {"gate_cmd": p.gate0 + dy})
        t = k * T
        expect = 1.0 - 3.0 * math.exp(-2.0 * t / p.T_w)
        worst = max(worst, abs((st.torque - p.torque0) / dy - expect))
        assert st.speed == 1.0
    assert worst < 1e-10, worst
    # the dip itself: just after the step the torque went the wrong way
    p.reset({"breaker": True})
    st = p.step(1e-6, {"gate_cmd": p.gate0 + dy})
    assert (st.torque - p.torque0) / dy == pytest.approx(-2.0, abs=1e-5)


@pytest.mark.parametrize("e_g,b_p", [(0.0, 0.04), (0.5, 0.05)])
def test_droop_steady_state(e_g, b_p):
    # governor (in the test): seed 000's PI dashpot governor, Euler at T:
    #   T_y* dy_g/dt = -x - b_p y_g - z,   T_d dz/dt + z = b_t T_d dy_g/dt,   y_cmd = y0 + y_g
    p = plant_with(**{"unit.e_g": e_g})
    Ty_g, bt, Td = 0.2, 0.6, 10.0  # b_t ~ 2.6 T_w/T_a... typical transient droop tuning
    yg = z = 0.0
    dm = 0.05
    st = p.state
    for _ in range(int(300 / T)):
        x = st.speed - 1.0
        dyg = (-x - b_p * yg - z) / Ty_g
        z += T * (bt * dyg - z / Td)
        yg += T * dyg
        st = p.step(T, {"gate_cmd": p.gate0 + yg, "load": p.torque0 + dm})
    c = p.coefficients
    e_n = e_g - c.e_x
    expect = -dm / (e_n + c.e_y / b_p)
    assert st.speed - 1.0 == pytest.approx(expect, rel=1e-6)
    assert st.gate - p.gate0 == pytest.approx(-expect / b_p, rel=1e-6)


def test_head_basis_matches_seed_000_matrix():
    """Close the plant with seed 000's PI governor and compare with its a_ij."""
    c = dict(e_y=1.1, e_x=-0.9, e_h=1.4, e_qy=0.95, e_qx=0.1, e_qh=0.45)
    Tw, Ta, eg, Ty, bp, bt, Td = 1.7, 7.5, 0.3, 0.25, 0.04, 0.4, 6.0
    ss = state_space(c, Tw, Ta, eg, Ty, basis="head")  # states (x, y, h), input (y_cmd, m_g0)
    assert ss.states == ("x", "y", "h")
    # governor: T_y dy/dt = -x - b_p y - z  <=>  y_cmd = y - x - b_p y - z ; T_d dz/dt + z = b_t T_d dy/dt
    A = np.zeros((4, 4))
    A[:3, :3] = ss.A
    # y_cmd feedback: B[:,0] * (y - x - bp y - z)
    b0 = ss.B[:, 0]
    A[:3, 0] += -b0
    A[:3, 1] += b0 * (1 - bp)
    A[:3, 3] += -b0
    # z row: dz/dt = b_t dy/dt - z/T_d, dy/dt = (-x - bp y - z)/T_y
    A[3, 0] = -bt / Ty
    A[3, 1] = -bp * bt / Ty
    A[3, 3] = -(bt / Ty + 1 / Td)
    # reorder to the seed's (x, y, z, h)
    order = [0, 1, 3, 2]
    A = A[np.ix_(order, order)]
    e = c
    seed = np.array([
        [(e["e_x"] - eg) / Ta, e["e_y"] / Ta, 0.0, e["e_h"] / Ta],
        [-1 / Ty, -bp / Ty, -1 / Ty, 0.0],
        [-bt / Ty, -bp * bt / Ty, -(bt / Ty + 1 / Td), 0.0],
        [((eg - e["e_x"]) * e["e_qx"] / Ta + e["e_qy"] / Ty) / e["e_qh"],
         (bp * e["e_qy"] / Ty - e["e_y"] * e["e_qx"] / Ta) / e["e_qh"],
         e["e_qy"] / (Ty * e["e_qh"]),
         -(1 / (Tw * e["e_qh"]) + e["e_h"] * e["e_qx"] / (Ta * e["e_qh"]))],
    ])
    assert np.allclose(A, seed, rtol=1e-12, atol=1e-12)
    Bm = ss.B[:, 1][[0, 1, 2]]
    assert Bm[0] == pytest.approx(-1 / Ta) and Bm[2] == pytest.approx(e["e_qx"] / (Ta * e["e_qh"]))


def test_rate_limit_exact_ramp_then_exponential():
    Topen, Ty = 10.0, 0.1
    p = plant_with(**{"servo.opening_time": Topen, "unit.e_g": 0.0})
    p.reset({"breaker": True})
    target = 0.95
    r = 1.0 / Topen
    y0 = p.gate0
    # ramp until the error is r*T_y, then exponential towards the target
    t_star = ((target - y0) - r * Ty) / r
    for k in range(1, 200):
        st = p.step(T, {"gate_cmd": target})
        t = k * T
        if t <= t_star:
            expect = y0 + r * t
        else:
            expect = target - r * Ty * math.exp(-(t - t_star) / Ty)
        assert st.gate == pytest.approx(expect, abs=1e-12), t


def test_dead_zone_and_stroke_limits():
    p = plant_with(**{"servo.dead_zone": 0.01, "servo.closing_time": 20.0})
    p.reset({"breaker": True})
    st = p.step(T, {"gate_cmd": p.gate0 + 0.009})
    assert st.gate == p.gate0  # inside the dead zone: no movement
    for _ in range(300):
        st = p.step(T, {"gate_cmd": p.gate0 + 0.05})
    assert st.gate == pytest.approx(p.gate0 + 0.04, abs=1e-9)  # stops dead_zone short
    for _ in range(2000):
        st = p.step(T, {"gate_cmd": 1.7})  # beyond the stroke: seated on the limit
    assert st.gate == pytest.approx(1.0, abs=1e-9) and st.gate <= 1.0
    g = st.gate
    st = p.step(1.0, {"gate_cmd": 0.0})  # closing at 1/20 pu/s
    assert st.gate == pytest.approx(g - 0.05, abs=1e-12)


def test_breaker_speed_follows_grid_and_rejection():
    p = load_plant(TEXTBOOK)
    p.reset({"breaker": True, "grid_freq": 1.0})
    for gf in (1.0, 1.002, 0.998):
        st = p.step(T, {"grid_freq": gf})
        assert st.speed == gf
        assert st.power == pytest.approx(st.mech_power)
    # load rejection: breaker opens, local load 0 -> the unit accelerates
    st = p.step(T, {"breaker": False, "load": 0.0, "grid_freq": 1.0})
    for _ in range(50):
        st = p.step(T)
    assert st.speed > 1.05 and st.power == 0.0


def test_reset_standstill_refused_for_linear():
    p = load_plant(TEXTBOOK)
    with pytest.raises(ValueError, match="operating point"):
        p.reset("standstill")
    with pytest.raises(ValueError):
        p.step(0.0, {})
    with pytest.raises(ValueError, match="non-finite"):
        p.step(T, {"gate_cmd": float("nan")})


from hypothesis import given, settings, strategies as st  # noqa: E402


@settings(max_examples=25, deadline=None)
@given(
    e_y=st.floats(0.5, 1.5), e_x=st.floats(-1.5, 0.0), e_h=st.floats(0.8, 1.8),
    e_qy=st.floats(0.5, 1.2), e_qx=st.floats(-0.3, 0.3), e_qh=st.floats(0.2, 0.8),
    T_w=st.floats(0.3, 4.0), T_a=st.floats(3.0, 12.0), e_g=st.floats(0.0, 1.5),
    T_y=st.floats(0.05, 1.0), T_p=st.sampled_from([0.0, 0.03, 0.2]), bus=st.booleans(),
)
def test_exactness_over_random_units(e_y, e_x, e_h, e_qy, e_qx, e_qh, T_w, T_a, e_g, T_y, T_p, bus):
    """Random units (singular ones included when e_x = e_g = e_qx = 0): the plant's
    steps equal a fine integration of the seed equations with the converter lag."""
    p = plant_with(**{"linear.e_y": e_y, "linear.e_x": e_x, "linear.e_h": e_h, "linear.e_qy": e_qy,
                      "linear.e_qx": e_qx, "linear.e_qh": e_qh, "penstock.T_w": T_w, "unit.T_a": T_a,
                      "unit.e_g": e_g, "servo.T_y": T_y, "servo.T_p": T_p})
    p.reset({"breaker": bus})
    c = p.coefficients

    def f(t, s, ycmd, mg0):
        x, y, h, u = s
        m_t = c.e_y * y + c.e_x * x + c.e_h * h
        dx = 0.0 if bus else (m_t - mg0 - e_g * x) / T_a
        drive = u if T_p > 0 else ycmd
        dy = (drive - y) / T_y
        du = (ycmd - u) / T_p if T_p > 0 else 0.0
        dh = (-h / T_w - c.e_qy * dy - c.e_qx * dx) / c.e_qh
        return [dx, dy, dh, du]

    s = [0.0, 0.0, 0.0, 0.0]
    worst = 0.0
    for k, (dg, dm) in enumerate([(0.05, 0.0)] * 15 + [(0.05, 0.03)] * 15):
        stt = p.step(T, {"gate_cmd": p.gate0 + dg, "load": p.torque0 + dm, "breaker": bus})
        s = solve_ivp(f, (0, T), s, args=(dg, dm), method="DOP853", rtol=1e-12, atol=1e-14).y[:, -1]
        worst = max(worst, abs(stt.speed - 1 - s[0]), abs(stt.gate - p.gate0 - s[1]), abs(stt.head - 1 - s[2]))
    assert worst <= 1e-9, worst


def test_variable_dt_is_exact_semigroup():
    """Two half steps equal one full step (exact discretization for any dt, as the realtime clock needs)."""
    a = plant_with(**{"servo.T_p": 0.05})
    b = plant_with(**{"servo.T_p": 0.05})
    for k in range(50):
        inp = {"gate_cmd": 0.85 if k < 25 else 0.75, "load": 0.82}
        sa = a.step(T, inp)
        b.step(0.007, inp)
        sb = b.step(T - 0.007, inp)
        assert (sa.speed, sa.gate, sa.head) == pytest.approx((sb.speed, sb.gate, sb.head), abs=1e-13)
