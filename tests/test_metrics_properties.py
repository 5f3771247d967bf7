"""The metrics and the judge on random traces (hypothesis): random, constant, zero and NaN traces.

Every metric returns a number inside its range (or inf for "never"), or a ValueError that says
why it cannot be computed; the judge turns every criterion into a row and never raises, and a
NaN sample in a judged window is never a figure.
"""
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from hil.bench import criteria as C
from hil.bench import metrics as M
from hil.bench.report import _json_safe
from hil.scenario import load_scenario

T = 0.02
HYP = settings(max_examples=150, deadline=None)

values = st.floats(min_value=-5.0, max_value=5.0, allow_nan=False, allow_infinity=False)


@st.composite
def traces(draw, nan: bool = False):
    """(t, y): 2..400 samples at T; y random, constant, zero or a step, optionally with NaN samples."""
    n = draw(st.integers(min_value=2, max_value=400))
    t = np.arange(n) * T
    kind = draw(st.sampled_from(("random", "constant", "zero", "step")))
    if kind == "random":
        y = np.array(draw(st.lists(values, min_size=n, max_size=n)))
    elif kind == "constant":
        y = np.full(n, draw(values))
    elif kind == "zero":
        y = np.zeros(n)
    else:
        y = np.where(t >= draw(st.floats(0.0, n * T)), draw(values), draw(values))
    if nan:
        where = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=max(1, n // 4)))
        y = y.copy()
        y[where] = np.nan
    return t, y


def _in_range_or_never(v, lo, hi):
    assert isinstance(v, float)
    assert v == math.inf or lo - 1e-9 <= v <= hi + 1e-9, v


@HYP
@given(traces(), st.floats(0.0, 8.0), values, values, st.floats(0.0, 1.0))
def test_every_metric_on_a_finite_trace_is_in_its_range(tr, t0, a, b, band):
    t, y = tr
    end = float(t[-1])
    span = max(0.0, end - t0)
    for f in (lambda: M.swing(t, y, t0), lambda: M.max_deviation(t, y, a, t0), lambda: M.itae(t, y, t0, a)):
        v = f()
        assert math.isnan(v) or v >= 0.0       # nan only for an empty window
        if t0 <= end - T:
            assert not math.isnan(v)
    v = M.settling_time(t, y, t0, a, band)
    assert math.isnan(v) or v == math.inf or 0.0 <= v <= span + 1e-9
    v = M.time_of_max(t, y, t0)
    assert math.isnan(v) or 0.0 <= v <= span + 1e-9
    if band > 0:
        v = M.dead_time(t, y, t0, band)
        assert v == math.inf or 0.0 <= v <= span + 1e-9
        v = M.flag_delay(t, (np.abs(y) > band).astype(float), t0)
        assert v == math.inf or 0.0 <= v <= span + 1e-9
    assert M.count_peaks_above(t, y, t0, a, band) >= 0
    assert M.count_overshoots(t, y, t0, a, b, band) >= 0
    if a != b:
        v = M.overshoot(t, y, t0, a, b)
        assert math.isnan(v) or v >= 0.0
        v = M.rise_time(t, y, t0, a, b)
        assert v == math.inf or v >= 0.0
    else:
        with pytest.raises(ValueError, match="step size"):
            M.overshoot(t, y, t0, a, b)
    v = M.settle_time(t, y, t0, end, 0.2, band)
    _in_range_or_never(v, t0 + 0.2, end)


@HYP
@given(traces())
def test_a_trace_at_rest_has_no_movement(tr):
    t, y = tr
    c = float(y[0])
    y = np.full_like(y, c)   # constant (zero included)
    assert M.swing(t, y) == 0.0
    assert M.max_deviation(t, y, c) == 0.0
    assert M.settling_time(t, y, 0.0, c, 0.0) == 0.0
    assert M.dead_time(t, y, 0.0, 1e-6) == math.inf
    assert M.count_peaks_above(t, y, 0.0, c) == 0
    assert M.settle_time(t, y, 0.0, float(t[-1]), T, 0.0) == pytest.approx(T)
    with pytest.raises(ValueError, match="same on every plateau"):
        M.static_characteristic(np.linspace(0.99, 1.01, 5), np.full(5, c))


@HYP
@given(traces(nan=True), values, st.floats(0.001, 1.0))
def test_a_nan_sample_in_the_window_is_an_error_never_a_figure(tr, a, band):
    t, y = tr
    calls = {
        "swing": lambda: M.swing(t, y),
        "max_deviation": lambda: M.max_deviation(t, y, a),
        "settling_time": lambda: M.settling_time(t, y, 0.0, a, band),
        "overshoot": lambda: M.overshoot(t, y, 0.0, a, a + 1.0),
        "count_overshoots": lambda: M.count_overshoots(t, y, 0.0, a, a + 1.0, band),
        "count_peaks_above": lambda: M.count_peaks_above(t, y, 0.0, a),
        "rise_time": lambda: M.rise_time(t, y, 0.0, a, a + 1.0),
        "dead_time": lambda: M.dead_time(t, y, 0.0, band, reference=a),
        "time_of_max": lambda: M.time_of_max(t, y),
        "itae": lambda: M.itae(t, y, 0.0, a),
        "flag_delay": lambda: M.flag_delay(t, y, 0.0),
        "final_value": lambda: M.final_value(t, y, span=float(t[-1]) + 1.0),
        "settle_time": lambda: M.settle_time(t, y, 0.0, float(t[-1]), T, band),
    }
    for name, call in calls.items():
        with pytest.raises(ValueError, match="NaN"):
            call()
    # a NaN reference is an error too, on a clean trace
    clean = np.nan_to_num(y)
    with pytest.raises(ValueError, match="NaN"):
        M.settling_time(t, clean, 0.0, math.nan, band)
    with pytest.raises(ValueError, match="NaN"):
        M.max_deviation(t, clean, math.nan)


CRITERIA = '''
[[criterion]]
name = "rise"
metric = "max_deviation"
from = 2.0
reference = "initial"
direction = "up"
relative = true
unit = "%"
max = 35.0
[[criterion]]
name = "dev"
metric = "max_deviation"
from = 2.0
reference = "final"
max = 0.1
[[criterion]]
name = "final"
metric = "final_value"
min = 0.9
[[criterion]]
name = "over"
metric = "overshoot"
from = 2.0
final = 1.04
unit = "%"
max = 30.0
[[criterion]]
name = "overs"
metric = "overshoots"
from = 2.0
band = 0.0015
max = 2
[[criterion]]
name = "peaks"
metric = "peaks_above"
from = 2.0
level_rel = 0.03
max = 2
[[criterion]]
name = "settle"
metric = "settling_time"
from = 2.0
band_rel = 0.05
max = 5.0
[[criterion]]
name = "ratio"
metric = "settling_ratio"
from = 2.0
band = 0.01
max = 8.0
[[criterion]]
name = "rise_t"
metric = "rise_time"
from = 2.0
max = 3.0
[[criterion]]
name = "dead"
metric = "dead_time"
signal = "gate"
from = 2.0
threshold = 0.005
max = 0.2
[[criterion]]
name = "tmax"
metric = "time_of_max"
from = 2.0
max = 3.0
[[criterion]]
name = "droop"
metric = "droop_error"
from = 2.0
droop = 0.04
max = 0.001
[[criterion]]
name = "swing"
metric = "swing"
windows = [[0.0, 3.0], [3.0, 6.0]]
combine = "spread"
max = 0.5
[[criterion]]
name = "itae"
metric = "itae"
from = 2.0
reference = 1.0
max = 1.0
[[criterion]]
name = "flag"
metric = "flag_delay"
signal = "flag"
from = 2.0
bit = 1
max = 1.0
[[criterion]]
name = "bp"
metric = "permanent_droop"
from = 1.0
to = 8.0
hold = 0.5
min = 0.03
max = 0.05
[[criterion]]
name = "ix"
metric = "dead_band"
from = 1.0
to = 8.0
hold = 0.5
settle_window = 0.3
settle_drift = 0.001
max = 0.0002
'''
EVENTS = "".join(f'\n[[event]]\nt = {1.0 + 2 * i}\naction = "grid_freq"\nvalue = {v}\n'
                 for i, v in enumerate((0.998, 1.0, 1.002, 1.0)))


@pytest.fixture(scope="module")
def judged(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("props")
    (tmp / "plant.toml").write_text("")
    path = tmp / "s.toml"
    path.write_text(f'[scenario]\nname = "s"\nplant = "plant.toml"\nduration = 8.0\n{EVENTS}\n{CRITERIA}',
                    encoding="utf-8")
    s = load_scenario(path)
    return s, C.parse_criteria(s)


@HYP
@given(st.data())
def test_the_judge_never_raises_and_nan_is_never_a_figure(judged, data):
    s, crits = judged
    t = np.arange(0.0, 8.0 + T / 2, T)
    trace = {"t": t}
    has_nan = {}
    for col in ("speed", "gate", "flag", "fw_freq_setpoint"):
        _, y = data.draw(traces(nan=data.draw(st.booleans())).filter(lambda tr: tr[0].size >= 2))
        y = np.resize(y, t.size)       # a random trace stretched over the scenario's 8 s
        trace[col] = y
        has_nan[col] = bool(np.isnan(y).any())
    if data.draw(st.booleans()):
        del trace[data.draw(st.sampled_from(("gate", "flag", "fw_freq_setpoint")))]
    out = C.judge(crits, s, trace)
    json.dumps(_json_safe(out), allow_nan=False)
    assert out["verdict"] in ("pass", "fail", "error")
    assert [r["name"] for r in out["criteria"]] == [c.name for c in crits]
    for r in out["criteria"]:
        if r.get("error"):
            assert r["value"] is None and not r["passed"] and r["name"] in r["error"]
            assert out["verdict"] == "error" and r["error"] in out["reason"]
        else:
            assert r["value"] is None and r["note"] == "never reached (infinite)" or math.isfinite(r["value"])
    by = {r["name"]: r for r in out["criteria"]}
    if np.isnan(trace["speed"][t >= 2.0]).any():
        # a NaN after the disturbance: every speed criterion judged over it is an error row
        assert all(by[n].get("error") for n in ("rise", "dev", "over", "itae", "peaks", "settle"))
    if not any(has_nan.values()) and all(k in trace for k in ("gate", "flag", "fw_freq_setpoint")):
        # a clean, complete trace: only the figures that divide by a trace value may be errors
        assert {r["name"] for r in out["criteria"] if r.get("error")} <= {"rise", "over", "settle", "rise_t",
                                                                          "bp", "ix", "droop"}
