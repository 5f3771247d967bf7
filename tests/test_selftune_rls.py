"""The self-tuning governor's estimator and rule: RLS with forgetting (control/rls.py), the
on-line identification and its safeguards (control/selftune.py), the table cell retune
(control/adaptive.py) and the tuning rule (control/tuning.py)."""
import math

import numpy as np
import pytest

from governor_fw.control.adaptive import AdaptiveGainTable
from governor_fw.control.rls import RLS_N_MAX, RlsState, rls_init, rls_reset, rls_step, rls_trace
from governor_fw.control.selftune import STUNE_CONFIDENT, STUNE_ESTIMATING, SelfTuner
from governor_fw.control.tuning import power_loop_gain, power_model_of_linearization, power_pi_gains
from tests.support.alloc import assert_no_alloc
from tests.support.unit_models import LinearUnit


def _arx(theta, n, rng, noise=0.01, u=None):
    """y(k) = a y(k-1) + b0 u(k) + b1 u(k-1) + c + e, a PRBS-like input."""
    a, b0, b1, c = theta
    u = rng.choice([-1.0, 1.0], size=n) if u is None else u
    y = np.zeros(n)
    for k in range(1, n):
        y[k] = a * y[k - 1] + b0 * u[k] + b1 * u[k - 1] + c + noise * rng.standard_normal()
    return u, y


def _run(st, u, y, k0=1, k1=None):
    for k in range(k0, len(y) if k1 is None else k1):
        st.phi[0] = y[k - 1]
        st.phi[1] = u[k]
        st.phi[2] = u[k - 1]
        st.phi[3] = 1.0
        rls_step(st, y[k])


def test_rls_converges_to_a_known_arx_model():
    rng = np.random.default_rng(3)
    truth = (0.8, -0.5, 1.2, 0.05)
    u, y = _arx(truth, 2000, rng)
    st = RlsState()
    rls_init(st, 4, 1.0, 1e4, 4e4)
    _run(st, u, y)
    assert st.theta[:4] == pytest.approx(truth, abs=0.01)
    assert st.updates == 1999
    # the covariance shrinks with the data: sigma^2 P is the estimate's covariance
    assert rls_trace(st) < 1e-2
    ew = RlsState()                   # sigma2, once the start is forgotten: the noise variance
    rls_init(ew, 4, 0.99, 1e4, 4e4)
    _run(ew, u, y)
    assert ew.sigma2 == pytest.approx(0.01 ** 2, rel=0.25)


def test_forgetting_tracks_a_change_that_plain_least_squares_averages():
    rng = np.random.default_rng(4)
    before, after = (0.8, -0.5, 1.2, 0.0), (0.6, -0.2, 0.9, 0.0)
    u1, y1 = _arx(before, 1000, rng)
    u2, y2 = _arx(after, 1000, rng)
    u, y = np.concatenate([u1, u2]), np.concatenate([y1, y2])
    forgetting, plain = RlsState(), RlsState()
    rls_init(forgetting, 4, 0.97, 1e4, 4e4)
    rls_init(plain, 4, 1.0, 1e4, 4e4)
    _run(forgetting, u, y)
    _run(plain, u, y)
    assert forgetting.theta[:3] == pytest.approx(after[:3], abs=0.03)
    assert abs(plain.theta[0] - after[0]) > 0.05     # lambda = 1 still remembers the old unit


def test_covariance_bounded_without_excitation_and_a_bad_step_changes_nothing():
    st = RlsState()
    rls_init(st, 3, 0.9, 10.0, 30.0)
    for _ in range(500):              # the same regressor: one direction informed, two not
        st.phi[0], st.phi[1], st.phi[2] = 1.0, 1.0, 1.0
        rls_step(st, 2.0)
    assert rls_trace(st) <= 30.0 * (1 + 1e-12)
    theta, P, n = list(st.theta), [list(r) for r in st.P], st.updates
    st.phi[0] = math.nan
    assert rls_step(st, 1.0) == 0
    st.phi[0] = 1.0
    assert rls_step(st, math.inf) == 0
    assert st.theta == theta and st.P == P and st.updates == n


def test_rls_init_refuses_bad_settings():
    st = RlsState()
    for kw, word in ((dict(n=0), "n"), (dict(n=RLS_N_MAX + 1), "n"), (dict(forgetting=0.3), "forgetting"),
                     (dict(forgetting=math.nan), "forgetting"), (dict(p0=0.0), "p0"),
                     (dict(trace_max=1.0), "trace_max")):
        args = dict(n=3, forgetting=0.98, p0=10.0, trace_max=30.0) | kw
        with pytest.raises(ValueError, match=word):
            rls_init(st, args["n"], args["forgetting"], args["p0"], args["trace_max"])


def test_rls_step_allocates_nothing():
    rng = np.random.default_rng(5)
    u, y = _arx((0.8, -0.5, 1.2, 0.05), 3000, rng)
    st = RlsState()
    rls_init(st, 4, 0.98, 1e4, 4e4)
    rls_reset(st, (0.5, 0.0, 0.5, 0.0))
    u, y = u.tolist(), y.tolist()
    _run(st, u, y, 1, 600)       # counters past the small-int cache
    assert_no_alloc(lambda: _run(st, u, y, 600, 800), lambda: _run(st, u, y, 800, 3000))


# --- the on-line identification of the unit ----------------------------------------------------

def _tuner(**kw):
    st = SelfTuner()
    args = dict(enabled=True, period=0.02, forgetting=0.98, decimation=5, excitation_min=1e-6,
                covariance_max=0.01, min_updates=20, zeta=0.8, servo_time=0.55, kp_min=0.2, kp_max=20.0,
                ki_min=0.2, ki_max=40.0, step_max=0.05, prbs_amplitude=0.0, prbs_clock=25) | kw
    st.configure(**args)
    return st


def _prbs_cmd(unit, seconds, st, amp=0.02, clock=25, seed=7):
    """Open-loop test: the servomotor command is y0 + a PRBS-like telegraph; feed the tuner."""
    rng = np.random.default_rng(seed)
    level, confident = 0.0, 0
    for k in range(int(seconds / 0.02)):
        if k % clock == 0:
            level = amp * (1.0 if rng.random() < 0.5 else -1.0)
        y, h, p = unit.step(unit.y0 + level)
        confident += st.tick(y, h, p, 0.04)
    return confident


def test_identifies_the_unit_and_gives_the_rules_gains():
    unit = LinearUnit()
    st = _tuner()
    assert _prbs_cmd(unit, 60.0, st) > 0
    K, tau, tz = unit.truth()
    assert st.state == STUNE_CONFIDENT
    assert st.gain == pytest.approx(K, rel=0.05)
    assert st.column_time == pytest.approx(tau, rel=0.05)
    assert st.zero_time == pytest.approx(tz, rel=0.05)
    kp, ki = power_pi_gains(K, tau, tz, 0.55, 0.04, 0.8)
    assert st.kp_target == pytest.approx(kp, rel=0.1)
    assert st.ki_target == pytest.approx(ki, rel=0.1)


def test_forgetting_follows_the_unit_to_another_head():
    unit = LinearUnit()
    st = _tuner()
    _prbs_cmd(unit, 60.0, st)
    k_before = st.gain
    unit.u.update(e_y=1.226, e_h=0.501, e_qy=1.0, e_qh=0.1624)     # about rated head, 0.3 pu
    _prbs_cmd(unit, 60.0, st, seed=8)
    K, tau, tz = unit.truth()
    assert k_before == pytest.approx(0.565, rel=0.05)
    assert st.gain == pytest.approx(K, rel=0.05)
    assert st.column_time == pytest.approx(tau, rel=0.1)


def test_no_update_without_excitation_nor_retune_without_confidence():
    unit = LinearUnit()
    st = _tuner()
    for _ in range(3000):                         # the unit sits still: only transducer noise
        y, h, p = unit.step(unit.y0)
        assert not st.tick(y, h, p, 0.04)
    assert st.turbine.updates == 0 and st.column.updates == 0
    assert st.state == STUNE_ESTIMATING
    strict = _tuner(covariance_max=1e-9)          # excited, but never confident enough
    assert _prbs_cmd(LinearUnit(), 40.0, strict) == 0
    assert strict.turbine.updates > 100 and strict.kp_target == 0.0


def test_retuned_gains_and_the_table_stay_inside_their_bounds():
    st = _tuner(kp_max=3.0, ki_min=18.0)
    assert _prbs_cmd(LinearUnit(), 60.0, st) > 0
    assert st.kp_target == 3.0 and st.ki_target == 18.0
    tab = AdaptiveGainTable((0.8, 1.0, 1.2), (0.2, 0.6, 1.0), [[10.0] * 3] * 3, [[20.0] * 3] * 3, [[0.0] * 3] * 3)
    tab.update(0.9, 0.4)
    kp0 = tab.kp
    tab.retune(0.9, 0.4, 1.0, 20.0, 0.05, 0.2, 50.0, 0.2, 50.0)     # one retune: at most 5 %
    tab.update(0.9, 0.4)
    assert tab.kp == pytest.approx(kp0 * 0.95)
    for _ in range(200):                                             # many: down to the bound
        tab.retune(0.9, 0.4, 1.0, 20.0, 0.05, 9.8, 50.0, 0.2, 50.0)
    cells = [tab.cell_value("kp", i, j) for i in range(3) for j in range(3)]
    assert min(cells) == pytest.approx(9.8) and max(cells) == 10.0   # only the cell's corners moved
    assert tab.cell_value("kp", 2, 2) == 10.0 and tab.cell_value("kp", 0, 0) == pytest.approx(9.8)
    assert tab.cell_value("kp", 0, 2) == 10.0 and tab.cell_value("kp", 1, 1) == pytest.approx(9.8)


def test_retune_makes_the_interpolated_gain_the_target_at_the_operating_point():
    tab = AdaptiveGainTable((0.8, 1.0, 1.2), (0.2, 0.6, 1.0), [[10.0] * 3] * 3, [[20.0] * 3] * 3, [[0.0] * 3] * 3)
    for _ in range(100):
        tab.retune(1.13, 0.31, 8.0, 15.0, 0.05, 0.2, 50.0, 0.2, 50.0)
    tab.update(1.13, 0.31)
    assert tab.kp == pytest.approx(8.0) and tab.kp / tab.ti == pytest.approx(15.0)
    tab.update(0.6, 0.1)              # clamped: the corner cell (0.8, 0.2) was not in it
    assert tab.kp == 10.0


def test_selftuner_tick_allocates_nothing():
    unit = LinearUnit()
    st = _tuner(prbs_amplitude=0.02)
    samples = [unit.step(unit.y0 + (0.02 if (k // 25) % 3 else -0.02)) for k in range(6000)]

    def ticks(part):
        for y, h, p in part:
            st.tick(y, h, p, 0.04)

    ticks(samples[:1500])
    assert_no_alloc(lambda: ticks(samples[1500:2000]), lambda: ticks(samples[2000:]))
    assert st.retunes > 0


def test_selftuner_refuses_bad_settings():
    for kw, word in ((dict(decimation=0), "decimation"), (dict(zeta=1.5), "zeta"),
                     (dict(kp_max=0.1), "kp_max"), (dict(prbs_amplitude=0.5), "prbs_amplitude"),
                     (dict(forgetting=0.2), "forgetting"), (dict(servo_time=-1.0), "servo_time"),
                     (dict(enabled=1), "enabled")):
        with pytest.raises(ValueError, match=word):
            _tuner(**kw)


# --- the rule, on the true model through the offline tuner's own closed loop -------------------

def test_rule_gives_the_damping_it_is_asked_for_on_the_unit():
    from hil.bench.tune import evaluate, loop_model, operating_gate
    from hil.plant import load_plant
    plant = load_plant("configs/plants/francis_medium_head.toml")
    for head, power in ((1.0, 0.3), (0.8, 0.6), (0.6, 0.3)):
        g, _ = operating_gate(plant, head, power)
        op = {"gate": g, "speed": 1.0, "head": head}
        c = plant.linearize(op)
        K, tau, tz = power_model_of_linearization(c.e_y, c.e_h, c.e_qy, c.e_qh, plant.T_w)
        for zeta in (0.7, 0.85):
            kp, ki = power_pi_gains(K, tau, tz, 0.55, 0.04, zeta)
            m = loop_model(plant.state_space(op, bus=True), 0.02, "power", 0.04)
            assert evaluate(m, kp, kp / ki, 0.0, 40.0, 0.5)["zeta"] == pytest.approx(zeta, abs=0.04)


def test_loop_gain_formula():
    # the closed loop T_y s^2 + (1 - k T_z) s + k has the damping zeta
    for tz, ty, zeta in ((0.0, 0.5, 0.7), (0.4, 0.55, 0.8), (1.2, 0.3, 0.5)):
        k = power_loop_gain(tz, ty, zeta)
        assert (1 - k * tz) / (2 * math.sqrt(k * ty)) == pytest.approx(zeta)
    with pytest.raises(ValueError, match="gain"):
        power_pi_gains(-1.0, 0.2, 0.3, 0.5, 0.04, 0.8)
