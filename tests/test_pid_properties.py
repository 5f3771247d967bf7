"""Property tests of the double PID kernels: form equivalence, anti-windup,
bumpless set_gains / track, fault holding."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control.pid import IncrementalPID, PositionalPID, PseudoIncrementalPID

T = 0.02

kp_s = st.floats(0.1, 10.0)
ti_s = st.one_of(st.just(math.inf), st.floats(0.5, 20.0))
td_s = st.one_of(st.just(0.0), st.floats(0.0, 1.0))
sig_s = st.lists(st.floats(-0.1, 0.1), min_size=2, max_size=250)


def _slots(obj) -> dict:
    return {s: getattr(obj, s) for c in type(obj).__mro__ for s in getattr(c, "__slots__", ())}


# ---------------------------------------------------------------- equivalence

@settings(max_examples=150, deadline=None)
@given(kp_s, ti_s, td_s, sig_s, st.floats(0.2, 3.0))
def test_positional_equals_summed_incremental_while_unsaturated(kp, ti, td, es, lim):
    pos = PositionalPID(kp, ti, td, T, out_min=-lim, out_max=lim)
    inc = IncrementalPID(kp, ti, td, T, out_min=-lim, out_max=lim)
    free = PositionalPID(kp, ti, td, T)
    scale = 0.0
    for e in es:
        u = free.step(e)
        if abs(u) >= lim:
            break                      # from here on each form has its own anti-windup
        y = pos.step(e)
        inc.step(e)
        scale += abs(kp * e) + abs(pos.kd * e) + abs(u)
        assert y == u
        assert inc.accumulator == pytest.approx(y, abs=1e-13 * (1.0 + scale))


# ---------------------------------------------------------------- anti-windup

def _closed_loop(make, sat_time: float, ta: float = 2.0, setpoint: float = 0.5,
                 dist: float = 0.9, servo_stop: float = math.inf, pseudo: bool = False) -> float:
    """First-order plant x' = (y - d - x)/ta under PI(D) control with y in [0, 1].

    A disturbance d drives the output into its limit for sat_time seconds;
    returns (peak, area) of x above the set point after d is removed (pu, pu s).
    For the pseudo form y is the stroke of a servomotor (gain 10/s, 0.5 pu/s)
    with an end stop at servo_stop.
    """
    pid = make()
    x = setpoint
    stroke = setpoint
    pid.track(setpoint)
    n_pre = int(5.0 / T)
    n_sat = int(sat_time / T)
    n_post = int(60.0 / T)
    over = -math.inf
    area = 0.0
    for k in range(n_pre + n_sat + n_post):
        d = dist if n_pre <= k < n_pre + n_sat else 0.0
        e = setpoint - x
        if pseudo:
            dy = pid.step(e, stroke)
            v = max(-0.5, min(0.5, 10.0 * dy))
            stroke = min(max(stroke + v * T, 0.0), servo_stop)
            y = stroke
        elif isinstance(pid, IncrementalPID):
            pid.step(e)
            y = pid.accumulator
        else:
            y = pid.step(e)
        x = x + T * (y - d - x) / ta
        if k >= n_pre + n_sat:
            over = max(over, x - setpoint)
            area += max(x - setpoint, 0.0) * T
    return over, area


def _no_growth(long_, short, tol=1e-6):
    return long_[0] <= short[0] + tol and long_[1] <= short[1] + tol


gains_aw = st.tuples(st.floats(0.5, 3.0), st.floats(1.0, 6.0), st.floats(0.0, 0.2))


@settings(max_examples=40, deadline=None)
@given(gains_aw)
def test_positional_overshoot_does_not_grow_with_saturation_time(g):
    kp, ti, td = g
    make = lambda: PositionalPID(kp, ti, td, T, out_min=0.0, out_max=1.0)  # noqa: E731
    short = _closed_loop(make, 50.0)       # plant settled at the limit (25 time constants)
    long_ = _closed_loop(make, 200.0)
    assert _no_growth(long_, short), (short, long_)


@settings(max_examples=40, deadline=None)
@given(gains_aw, st.one_of(st.just(math.inf), st.floats(0.2, 2.0)))
def test_positional_with_slew_limit_does_not_wind_up(g, rate):
    kp, ti, td = g
    make = lambda: PositionalPID(kp, ti, td, T, out_min=0.0, out_max=1.0, rate_max=rate)  # noqa: E731
    assert _no_growth(_closed_loop(make, 200.0), _closed_loop(make, 50.0))


@settings(max_examples=40, deadline=None)
@given(gains_aw, st.one_of(st.just(math.inf), st.floats(0.2, 2.0)))
def test_incremental_overshoot_does_not_grow_with_saturation_time(g, rate):
    kp, ti, td = g
    make = lambda: IncrementalPID(kp, ti, td, T, out_min=0.0, out_max=1.0, rate_max=rate)  # noqa: E731
    assert _no_growth(_closed_loop(make, 200.0), _closed_loop(make, 50.0))


@settings(max_examples=40, deadline=None)
@given(gains_aw)
def test_pseudo_overshoot_does_not_grow_when_the_stroke_is_stopped(g):
    kp, ti, td = g
    make = lambda: PseudoIncrementalPID(kp, ti, td, T, out_min=0.0, out_max=1.0,  # noqa: E731
                                        follow_band=0.05)
    short = _closed_loop(make, 50.0, servo_stop=0.9, pseudo=True)
    long_ = _closed_loop(make, 200.0, servo_stop=0.9, pseudo=True)
    assert _no_growth(long_, short), (short, long_)


def test_the_windup_check_can_fail():
    """Without anti-windup (clamped outside the kernel) the overshoot does grow."""

    class Naive:
        def __init__(self):
            self.pid = PositionalPID(2.0, 2.0, 0.0, T)

        def track(self, y):
            self.pid.track(y)

        def step(self, e):
            return min(max(self.pid.step(e), 0.0), 1.0)

    short = _closed_loop(Naive, 50.0)
    long_ = _closed_loop(Naive, 200.0)
    assert not _no_growth(long_, short)
    assert long_[1] > short[1] + 1.0
    fixed = lambda: PositionalPID(2.0, 2.0, 0.0, T, out_min=0.0, out_max=1.0)  # noqa: E731
    assert _no_growth(_closed_loop(fixed, 200.0), _closed_loop(fixed, 50.0))
    assert _closed_loop(fixed, 200.0)[0] < long_[0] - 0.05


def test_pseudo_follow_band_limits_windup_against_an_end_stop():
    mk = lambda band: (lambda: PseudoIncrementalPID(2.0, 2.0, 0.0, T, out_min=0.0,  # noqa: E731
                                                    out_max=1.0, follow_band=band))
    with_band = _closed_loop(mk(0.05), 120.0, servo_stop=0.8, pseudo=True)
    without = _closed_loop(mk(math.inf), 120.0, servo_stop=0.8, pseudo=True)
    assert with_band[0] < without[0] - 0.01
    assert with_band[1] < without[1]
    # and the integral stops while the stroke lags by more than the band
    pid = mk(0.05)()
    pid.track(0.8)
    for _ in range(500):
        pid.step(0.2, 0.8)
    # it integrates until the command leads the stroke by the band, then stops
    assert 0.8 + 0.05 < pid.command <= 0.8 + 0.05 + 2 * pid.ki * 0.2 + 1e-12


def test_incremental_increment_trimmed_at_the_limit():
    inc = IncrementalPID(2.0, 1.0, 0.0, T, out_min=0.0, out_max=1.0, rate_max=0.5)
    total = 0.0
    for _ in range(2000):
        d = inc.step(0.3)
        total += d
        assert 0.0 <= inc.accumulator <= 1.0
        assert d <= 0.5 * T + 1e-15
    assert inc.accumulator == 1.0
    assert total == pytest.approx(1.0, abs=1e-12)
    # reversal leaves the limit on the very next step: nothing wound up
    d = inc.step(-0.3)
    assert d < 0.0 and inc.accumulator < 1.0


def test_slew_limit_positional():
    p = PositionalPID(5.0, 1.0, 0.0, T, rate_max=0.1)
    prev = p.output
    for _ in range(100):
        y = p.step(0.5)
        assert abs(y - prev) <= 0.1 * T * (1 + 1e-12)
        prev = y


# ---------------------------------------------------------------- bumpless

ALLF = ["positional", "incremental", "pseudo"]


def _make(form, kp, ti, td, **kw):
    cls = {"positional": PositionalPID, "incremental": IncrementalPID,
           "pseudo": PseudoIncrementalPID}[form]
    return cls(kp, ti, td, T, **kw)


def _out(form, pid, e, y=0.3):
    if form == "pseudo":
        pid.step(e, y)
        return pid.command
    if form == "incremental":
        pid.step(e)
        return pid.accumulator
    return pid.step(e)


@settings(max_examples=100, deadline=None)
@given(st.sampled_from(ALLF), kp_s, ti_s, td_s, kp_s, ti_s, td_s, sig_s, st.floats(-0.1, 0.1))
def test_set_gains_is_bumpless(form, kp, ti, td, kp2, ti2, td2, es, e_next):
    pid = _make(form, kp, ti, td)
    for e in es:
        y_prev = _out(form, pid, e)
    e1 = es[-1]
    de1 = es[-1] - es[-2]
    pid.set_gains(kp2, ti2, td2)
    y = _out(form, pid, e_next)
    # the first output with the new gains moves by exactly the incremental law
    de = e_next - e1
    want = kp2 * de + pid.ki * (e_next + e1) + pid.kd * (de - de1)
    scale = (1.0 + abs(y_prev) + abs(kp * e1) + abs(kp2 * e1) + abs(pid.kd * de1)
             + abs(kp * td / T * de1) + 10 * abs(es[-1]) * (kp + kp2))
    assert y - y_prev == pytest.approx(want, abs=1e-12 * scale * (1 + len(es)))


@pytest.mark.parametrize("form", ALLF)
def test_set_gains_constant_error_no_proportional_kick(form):
    pid = _make(form, 1.0, 5.0, 0.0)
    for _ in range(50):
        y0 = _out(form, pid, 0.05)
    pid.set_gains(8.0, 5.0, 0.0)          # Kp x8 with e = 0.05: a naive re-evaluation jumps by 0.35
    y1 = _out(form, pid, 0.05)
    assert abs(y1 - y0) <= 2 * pid.ki * 0.05 + 1e-12


@settings(max_examples=100, deadline=None)
@given(st.sampled_from(ALLF), kp_s, ti_s, td_s, sig_s, st.floats(0.0, 1.0), st.floats(-0.1, 0.1))
def test_track_continues_from_the_stroke(form, kp, ti, td, es, y, e):
    pid = _make(form, kp, ti, td, out_min=0.0, out_max=1.0)
    for x in es:
        _out(form, pid, x)
    pid.track(y)
    got = _out(form, pid, e, y)
    want = min(max(y + pid.ki * (e + e), 0.0), 1.0)
    assert got == pytest.approx(want, abs=1e-14)


@pytest.mark.parametrize("src,dst", [(a, b) for a in ALLF for b in ALLF if a != b])
def test_form_switch_is_bumpless(src, dst):
    a = _make(src, 2.0, 3.0, 0.3, out_min=0.0, out_max=1.0)
    b = _make(dst, 2.0, 3.0, 0.3, out_min=0.0, out_max=1.0)
    for k in range(10):
        b_junk = _out(dst, b, 0.3 * (-1) ** k)   # the other form ran with unrelated history
    del b_junk
    for k in range(200):
        y = _out(src, a, 0.05 + 0.01 * math.sin(0.1 * k), 0.5)
    b.track(y)
    y2 = _out(dst, b, 0.05 + 0.01 * math.sin(0.1 * 200), y)
    assert abs(y2 - y) <= 2 * b.ki * 0.07 + 1e-12


def test_track_clamps_and_sets_rate_reference():
    p = PositionalPID(2.0, 5.0, 0.0, T, out_min=0.1, out_max=0.9, rate_max=0.5)
    p.track(1.5)
    assert p.output == 0.9
    assert p.step(0.0) == 0.9                 # continues from the (clamped) stroke
    assert p.step(-1.0) == pytest.approx(0.9 - 0.5 * T, abs=1e-15)   # slew from there


# ---------------------------------------------------------------- faults

@settings(max_examples=100, deadline=None)
@given(st.sampled_from(ALLF), sig_s, st.integers(1, 20), st.sampled_from([math.nan, math.inf, -math.inf]),
       st.floats(-0.1, 0.1))
def test_fault_holds_output_and_keeps_state(form, es, n_bad, bad, e_after):
    pid = _make(form, 2.0, 4.0, 0.2, out_min=-1.0, out_max=1.0)
    for e in es:
        _out(form, pid, e, 0.3)
    held = _slots(pid)
    for _ in range(n_bad):
        if form == "pseudo":
            assert pid.step(bad, 0.3) == held["command"] - 0.3     # servo keeps the held command
            assert pid.step(0.01, bad) == 0.0                       # no stroke: valve at null
        elif form == "incremental":
            assert pid.step(bad) == 0.0                             # accumulator holds
        else:
            assert pid.step(bad) == held["output"]
        assert pid.fault
        assert _slots(pid) == {**held, "fault": True}
    # recovery: flag clears, output continues bumplessly from the held command
    before = held.get("output", held.get("command", held.get("accumulator")))
    after = _out(form, pid, e_after, 0.3)
    assert not pid.fault
    assert after == pytest.approx(min(max(before + pid.ki * 2 * e_after, -1.0), 1.0), abs=1e-14)
    for v in _slots(pid).values():
        assert not (isinstance(v, float) and math.isnan(v))


@pytest.mark.parametrize("form", ALLF)
def test_track_with_nan_sets_fault_only(form):
    pid = _make(form, 2.0, 4.0, 0.2)
    _out(form, pid, 0.02)
    before = _slots(pid)
    pid.track(math.nan)
    assert pid.fault
    assert _slots(pid) == {**before, "fault": True}


@pytest.mark.parametrize("form", ALLF)
def test_reset_returns_to_the_seed_initial_state(form):
    a = _make(form, 2.0, 4.0, 0.2)
    b = _make(form, 2.0, 4.0, 0.2)
    for k in range(30):
        _out(form, a, 0.01 * k)
    a.step(math.nan) if form != "pseudo" else a.step(math.nan, 0.1)
    a.reset()
    assert _slots(a) == _slots(b)
