"""Criteria that measure what the standard means, each on a hand-made trace: the static
characteristic read once each level has settled, t_E/t_M to the steady-state speed, the
servomotor dead time at the 25 % rejection, the head rise over the static head with its limit
looked up by the rated head in m, the no-load disturbance test at 8 %, and limits labelled
"standard" or "design value"."""
import math
from pathlib import Path

import numpy as np
import pytest

from hil.bench import criteria as C
from hil.bench import limits as L
from hil.bench import metrics as M
from hil.bench import report as R
from hil.scenario import ScenarioError, load_scenario

REPO = Path(__file__).resolve().parent.parent
SCEN = REPO / "configs/scenarios"
PLANT = REPO / "configs/plants/francis_medium_head.toml"
T = 0.02


def scenario(tmp_path, body: str, plant: str = f'"{PLANT}"', duration: float = 100.0):
    path = tmp_path / "s.toml"
    path.write_text(f'[scenario]\nname = "s"\nplant = {plant}\nduration = {duration}\n{body}', encoding="utf-8")
    s = load_scenario(path)
    return s, C.parse_criteria(s)


# -- static characteristic: each level read once the stroke has settled ------------------------

LEVELS = (0.996, 0.998, 1.0, 1.002, 1.004, 1.002, 1.0, 0.998, 0.996)
B_P, TAU, I_X = 0.04, 2.25, 0.00003     # droop, the droop loop's time constant (s), true dead band 0.003 %


def static_test(plateau: float):
    """Frequency levels every `plateau` s from 10 s; the stroke follows the droop line with a
    first-order lag TAU and a true dead band I_X (half of it on each branch)."""
    t = np.arange(0.0, 10.0 + plateau * len(LEVELS) + T / 2, T)
    x = np.ones_like(t)
    y = np.full_like(t, 0.5)
    for i, v in enumerate(LEVELS):
        x[t >= 10.0 + plateau * i] = v
    rising = 1.0
    target, level = 0.5, 0.5
    for k in range(1, t.size):
        i = int((t[k] - 10.0) // plateau) if t[k] >= 10.0 else -1
        if i >= 0:
            rising = 1.0 if i <= 4 else -1.0
            target = 0.5 - (x[k] - 1.0 - rising * I_X / 2) / B_P
        level += (target - level) * (1.0 - math.exp(-T / TAU))
        y[k] = level
    return t, x, y


def static_criteria(tmp_path, plateau: float, settle: bool, timeout: float = 25.0):
    events = "".join(f'\n[[event]]\nt = {10.0 + plateau * i}\naction = "grid_freq"\nvalue = {v}\n'
                     for i, v in enumerate(LEVELS))
    end = 10.0 + plateau * len(LEVELS)
    opts = f"settle_window = 5.0\nsettle_drift = 0.0005\nsettle_timeout = {timeout}\n" if settle else ""
    return scenario(tmp_path, events + f'''
[[criterion]]
name = "ix"
metric = "dead_band"
from = 10.0
to = {end}
hold = 4.0
{opts}unit = "%"
max = 0.02
''', duration=end)


def test_fixed_time_levels_measure_the_unsettled_response_as_dead_band(tmp_path):
    t, x, y = static_test(10.0)
    s, crits = static_criteria(tmp_path, 10.0, settle=False)
    row = C.judge(crits, s, {"t": t, "speed": x, "gate": y})["criteria"][0]
    assert row["value"] > 3 * I_X * 100      # most of the "dead band" is the lag
    assert row["passed"]                     # and still under the limit: the test measured something else


def test_levels_that_do_not_settle_in_time_are_an_error_not_a_figure(tmp_path):
    t, x, y = static_test(10.0)
    s, crits = static_criteria(tmp_path, 10.0, settle=True)
    out = C.judge(crits, s, {"t": t, "speed": x, "gate": y})
    row = out["criteria"][0]
    assert out["verdict"] == "error" and row["value"] is None
    assert "plateau 1 of 9 (step at t = 10 s) did not settle" in row["error"]


def test_settled_levels_measure_the_true_dead_band(tmp_path):
    t, x, y = static_test(30.0)
    s, crits = static_criteria(tmp_path, 30.0, settle=True)
    row = C.judge(crits, s, {"t": t, "speed": x, "gate": y})["criteria"][0]
    # within 0.0003 % of the true 0.003 % (what is left of the lag once calm: ~1.5 % of the 0.02 % limit)
    assert row["value"] == pytest.approx(I_X * 100, abs=0.0003) and row["passed"]
    # each level sampled once settled: about 15 s after its step (the 5 s window calm to 0.0005)
    after_step = np.array(row["sampled_from"]) - (10.0 + 30.0 * np.arange(len(LEVELS)))
    assert np.all((after_step > 8.0) & (after_step < 20.0)), after_step
    # a timeout shorter than the settling is an error
    s, crits = static_criteria(tmp_path, 30.0, settle=True, timeout=8.0)
    assert "did not settle" in C.judge(crits, s, {"t": t, "speed": x, "gate": y})["criteria"][0]["error"]


def test_settle_time_of_a_first_order_step():
    t = np.arange(0.0, 40.0, T)
    y = 1.0 - np.exp(-t / TAU)
    # peak to peak over [s - 5, s] is e^{-(s-5)/tau} (1 - e^{-5/tau}) <= 0.001
    expected = 5.0 - TAU * math.log(0.001 / (1.0 - math.exp(-5.0 / TAU)))
    assert M.settle_time(t, y, 0.0, 40.0, 5.0, 0.001) == pytest.approx(expected, abs=2 * T)
    assert M.settle_time(t, y, 0.0, 10.0, 5.0, 0.001) == math.inf


def test_static_characteristic_settle_options_come_together(tmp_path):
    events = "".join(f'\n[[event]]\nt = {10.0 + 10 * i}\naction = "grid_freq"\nvalue = {v}\n' for i, v in enumerate(LEVELS[:3]))
    with pytest.raises(ScenarioError, match="settle_window"):
        scenario(tmp_path, events + '[[criterion]]\nname = "ix"\nmetric = "dead_band"\nfrom = 10.0\nsettle_drift = 0.001\n'
                 'max = 0.02\n')


def test_the_shipped_static_characteristic_waits_for_each_level():
    _, crits = R.load_checked(SCEN / "static_characteristic.toml")
    for c in crits:
        assert {"settle_window", "settle_drift", "settle_timeout"} <= set(c.options), c.name


# -- settling ratio t_E/t_M to the steady-state speed ---------------------------------------------

def rejection(t0: float = 10.0, end: float = 55.0):
    """A 100 % rejection at t0: speed up to 1.34 at t0 + 4 s, coasting down at 0.011 pu/s to 0.99,
    then recovering slowly from below toward the set point 1.0 (still 0.1 % low at the end)."""
    t = np.arange(0.0, end + T / 2, T)
    tau = t - t0
    down_at = 4.0 + 0.35 / 0.011            # when the coast-down reaches 0.99
    speed = np.where(tau < 0, 1.0, np.where(tau < 4.0, 1.0 + 0.34 * tau / 4.0,
                     np.where(tau < down_at, 1.34 - 0.011 * (tau - 4.0),
                              1.0 - 0.01 * np.exp(-(tau - down_at) / 4.5))))
    return {"t": t, "speed": speed, "fw_freq_setpoint": np.ones_like(t)}


RATIO = '''
[[criterion]]
name = "ratio"
metric = "settling_ratio"
from = 10.0
band = 0.01
max = 9.0
'''


def test_settling_ratio_measures_t_E_to_the_steady_state_speed(tmp_path):
    s, crits = scenario(tmp_path, RATIO, duration=55.0)
    trace = rejection()
    row = C.judge(crits, s, trace)["criteria"][0]
    # |n - 1.0| <= 1 % from the moment the coast-down passes 1.01: 4 + 0.33/0.011 = 34 s; t_M = 4 s
    assert row["value"] == pytest.approx(34.0 / 4.0, abs=2 * T / 4.0)
    # the mean over the record's last 5 s (the old "final") is still recovering, and moves t_E
    tail = M.final_value(trace["t"], trace["speed"], 55.0, 5.0)
    assert tail < 0.9995
    t_e_tail = M.settling_time(trace["t"], trace["speed"], 10.0, tail, 0.01)
    assert abs(t_e_tail / 4.0 - row["value"]) > 0.01


def test_settling_ratio_without_the_set_point_column_says_what_to_give(tmp_path):
    s, crits = scenario(tmp_path, RATIO, duration=55.0)
    trace = rejection()
    del trace["fw_freq_setpoint"]
    row = C.judge(crits, s, trace)["criteria"][0]
    assert "'fw_freq_setpoint'" in row["error"] and "give 'final'" in row["error"]
    s, crits = scenario(tmp_path, RATIO.replace("band = 0.01", "band = 0.01\nfinal = 1.0"), duration=55.0)
    assert C.judge(crits, s, trace)["criteria"][0]["value"] == pytest.approx(8.5, abs=0.01)


# -- servomotor dead time at the 25 % rejection ---------------------------------------------------

def test_the_dead_time_standard_is_judged_at_25_percent_and_the_100_figure_has_its_own_name():
    s25, c25 = R.load_checked(SCEN / "load_rejection_25.toml")
    dead = {c.name: c for c in c25 if c.metric == "dead_time"}
    assert list(dead) == ["servomotor_dead_time"] and dead["servomotor_dead_time"].limit_kind == "standard"
    assert "25 % load rejection" in dead["servomotor_dead_time"].source
    for stem, name in (("load_rejection_100", "servomotor_dead_time_100"), ("default", "rejection_dead_time_100"),
                       ("load_rejection_50", "servomotor_dead_time_50"), ("load_rejection_75", "servomotor_dead_time_75")):
        _, crits = R.load_checked(SCEN / f"{stem}.toml")
        d = [c for c in crits if c.metric == "dead_time"]
        assert [c.name for c in d] == [name] and d[0].limit_kind == "design value", stem
    # judged on a hand-made 25 % rejection: the stroke leaves 0.16 s after the breaker opened (30 s)
    t = np.arange(0.0, s25.duration + T / 2, T)
    for delay, passed in ((0.16, True), (0.24, False)):
        gate = np.where(t < 30.0 + delay - 1e-9, 0.3, 0.29 - 0.2 * (t - 30.0 - delay))   # leaves by 1 % at once
        row = C.evaluate(dead["servomotor_dead_time"], s25, {"t": t, "gate": gate})
        assert row["value"] == pytest.approx(delay, abs=1e-9) and row["passed"] is passed


# -- head rise over the static head, its limit looked up by the rated head in m ------------------

@pytest.mark.parametrize("head_m, limit", [(10.0, 70.0), (20.0, 70.0), (30.0, 60.0), (40.0, 50.0), (90.0, 100 / 3),
                                           (100.0, 30.0), (200.0, 27.5), (300.0, 25.0), (500.0, 25.0)])
def test_head_rise_band_by_rated_head(head_m, limit):
    assert L.head_rise_band(head_m) == pytest.approx(limit)


HEAD = '''
[[criterion]]
name = "head_rise"
metric = "max_deviation"
signal = "head"
from = 30.0
reference = "static_head"
direction = "up"
relative = true
unit = "%"
max = "head_rise_band"
source = "standard: DL/T 5186 band"
'''


def head_trace(peak: float = 1.30):
    t = np.arange(0.0, 80.0 + T / 2, T)
    head = np.where(t < 30.0, 0.98, 1.0 + (peak - 1.0) * np.exp(-((t - 32.0) / 1.5) ** 2))
    head = np.where((t >= 30.0) & (t < 32.0), 0.98 + (peak - 0.98) * (t - 30.0) / 2.0, head)
    return {"t": t, "head": head}


def test_head_rise_is_over_the_static_head_with_the_looked_up_limit(tmp_path):
    s, crits = scenario(tmp_path, HEAD, duration=80.0)
    assert crits[0].max == pytest.approx(100 / 3) and "rated_head_m = 90" in crits[0].limit_from
    row = C.judge(crits, s, head_trace())["criteria"][0]
    assert row["value"] == pytest.approx(30.0, abs=1e-9)          # (1.30 - 1.0) / 1.0, not (1.30 - 0.98) / 0.98
    assert row["passed"] and row["limit"] == pytest.approx(100 / 3) and "DL/T 5186" in row["limit_from"]
    assert not C.judge(crits, s, head_trace(1.34))["criteria"][0]["passed"]


def test_static_head_follows_the_scenario_and_needs_the_head_in_m(tmp_path):
    ev = '\n[[event]]\nt = 5.0\naction = "static_head"\nvalue = 0.9\n'
    s, crits = scenario(tmp_path, ev + HEAD, duration=80.0)
    assert crits[0].options["reference"] == 0.9
    with pytest.raises(ScenarioError, match="still moving at t = 30 s"):
        scenario(tmp_path, ev.replace("value = 0.9", "value = 0.9\nramp = 0.001") + HEAD, duration=80.0)
    plant = tmp_path / "plant.toml"
    plant.write_text(PLANT.read_text().replace("rated_head_m = 90.0", ""), encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"needs \[penstock\] rated_head_m in the plant file .*plant.toml"):
        scenario(tmp_path, HEAD, plant='"plant.toml"', duration=80.0)
    with pytest.raises(ScenarioError, match="a limit is a number or one of head_rise_band"):
        scenario(tmp_path, HEAD.replace('max = "head_rise_band"', 'max = "head_band"'), duration=80.0)


def test_the_shipped_rejections_judge_the_head_over_the_static_head():
    for stem in ("load_rejection_25", "load_rejection_50", "load_rejection_75", "load_rejection_100", "default"):
        _, crits = R.load_checked(SCEN / f"{stem}.toml")
        (head,) = [c for c in crits if c.signal == "head"]
        assert head.options["reference"] == 1.0 and head.limit_from and head.limit_kind == "standard", stem


# -- no-load disturbance test at the standard's amplitude -----------------------------------------

def test_the_no_load_step_is_8_percent_48_to_52_hz_each_way():
    s, crits = R.load_checked(SCEN / "no_load_freq_step.toml")
    judged = {c.name: c for c in crits if c.metric == "overshoot"}
    assert set(judged) == {"overshoot_up", "overshoot_down"}
    for c in judged.values():
        assert abs(c.options["final"] - c.options["initial"]) == pytest.approx(0.08)
        assert {c.options["final"], c.options["initial"]} == {0.96, 1.04}     # 48 and 52 Hz
        sp = [e.value for e in s.events if e.action == "freq_setpoint" and e.t <= c.t0]
        assert sp[-1] == c.options["final"] and sp[-2] == c.options["initial"]
    text = (SCEN / "no_load_freq_step.toml").read_text()
    assert "48 <-> 52 Hz" in text and "CHECK it against the text of\n# GB/T 9652.2" in text


def test_the_no_load_step_judged_on_a_hand_made_response():
    s, crits = R.load_checked(SCEN / "no_load_freq_step.toml")
    t = np.arange(0.0, s.duration + T / 2, T)
    speed = np.full_like(t, 0.96)
    for t0, a, b in ((40.0, 0.96, 1.04), (80.0, 1.04, 0.96)):
        tau = t[t >= t0] - t0
        # zeta 0.5: overshoot exp(-pi 0.5 / sqrt(0.75)) = 16.3 % of the 8 % step
        wd = 0.6 * math.sqrt(0.75)
        resp = 1 - np.exp(-0.3 * tau) * (np.cos(wd * tau) + 0.5 / math.sqrt(0.75) * np.sin(wd * tau))
        speed[t >= t0] = a + (b - a) * resp
    by = {r["name"]: r for r in C.judge(crits, s, {"t": t, "speed": speed})["criteria"]}
    for d in ("up", "down"):
        assert by[f"overshoot_{d}"]["value"] == pytest.approx(16.3, abs=0.1) and by[f"overshoot_{d}"]["passed"]
        assert by[f"overshoots_{d}"]["value"] == 2     # +16 % then -2.7 % of the step beyond the 0.15 % band
    assert by["steady_at_48hz_before_step"]["passed"]


# -- limits labelled "standard" or "design value", never both -------------------------------------

@pytest.mark.parametrize("source, error", [
    ("standard: the governor code", "cite the standard by number"),
    ("standard: GB/T 9652.1, a design value of the unit", "says both 'standard' and 'design value'"),
    ("design value: 0.2 s; standard: GB/T 9652.1", "says both 'design value' and 'standard'"),
    ("standard: IEC 61362 settling time", "IEC 61362 is a guide to the specification"),
])
def test_a_source_is_one_kind_of_limit(tmp_path, source, error):
    with pytest.raises(ScenarioError, match=error):
        scenario(tmp_path, f'[[criterion]]\nname = "c"\nmetric = "swing"\nmax = 1.0\nsource = "{source}"\n')


def test_every_shipped_limit_is_labelled_and_the_row_says_which(tmp_path):
    for path in sorted(SCEN.glob("*.toml")):
        _, crits = R.load_checked(path)
        for c in crits:
            assert c.limit_kind in ("standard", "design value"), f"{path.name}: {c.name}: {c.source!r}"
            if "IEC 61362" in c.source:
                assert c.limit_kind == "design value", f"{path.name}: {c.name}"
    s, crits = scenario(tmp_path, '[[criterion]]\nname = "c"\nmetric = "swing"\nmax = 1.0\n'
                        'source = "design value: a swing"\n')
    row = C.judge(crits, s, {"t": np.arange(0, 100.0, T), "speed": np.ones(5000)})["criteria"][0]
    assert row["limit_kind"] == "design value"
