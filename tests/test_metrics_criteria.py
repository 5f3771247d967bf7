"""Criteria judged on hand-made traces; trace merge on tick k."""
import json
import math

import numpy as np
import pytest

from hil.bench import criteria as C
from hil.bench.report import _json_safe
from hil.bench.tracefile import add_cam_reference, merge
from hil.scenario import load_scenario

T = 0.02


def scenario(tmp_path, criteria: str, events: str = ""):
    plant = tmp_path / "plant.toml"
    plant.write_text("")  # the parser only checks that it exists
    path = tmp_path / "s.toml"
    path.write_text(f'[scenario]\nname = "s"\nplant = "plant.toml"\nduration = 40.0\n{events}\n{criteria}', encoding="utf-8")
    s = load_scenario(path)
    return s, C.parse_criteria(s)


def trace():
    t = np.arange(0, 40.0 + T / 2, T)
    speed = np.ones_like(t)
    # a load rejection at 10 s: speed rises to 1.3 at 14 s, then decays, one overshoot below
    tau = np.clip(t - 10.0, 0, None)
    speed += np.where(t >= 10.0, 0.3 * np.sin(np.pi * np.minimum(tau, 8.0) / 8.0), 0.0)
    speed[(t > 18.0) & (t < 22.0)] = 0.995
    gate = np.where(t < 10.2, 0.9, np.maximum(0.0, 0.9 - 0.2 * (t - 10.2)))
    return {"t": t, "speed": speed, "gate": gate, "flag": (t >= 10.5).astype(float)}


def test_judge_load_rejection_figures(tmp_path):
    s, crits = scenario(tmp_path, '''
[[criterion]]
name = "rise"
metric = "max_deviation"
from = 10.0
reference = "initial"
direction = "up"
relative = true
unit = "%"
max = 35.0
[[criterion]]
name = "dead"
metric = "dead_time"
signal = "gate"
from = 10.0
threshold = 0.005
max = 0.2
[[criterion]]
name = "peaks"
metric = "peaks_above"
from = 10.0
level_rel = 0.03
max = 2
[[criterion]]
name = "flag"
metric = "flag_delay"
signal = "flag"
from = 10.0
max = 0.4
''')
    out = C.judge(crits, s, trace())
    by = {c["name"]: c for c in out["criteria"]}
    assert by["rise"]["value"] == pytest.approx(30.0, abs=0.01) and by["rise"]["passed"]
    assert by["rise"]["margin"] == pytest.approx(5.0, abs=0.01)
    assert by["dead"]["value"] == pytest.approx(0.24, abs=1e-6) and not by["dead"]["passed"]
    assert by["peaks"]["value"] == 1 and by["peaks"]["passed"]
    assert by["flag"]["value"] == pytest.approx(0.5) and not by["flag"]["passed"]
    assert out["verdict"] == "fail" and "dead" in out["reason"] and "flag" in out["reason"]


def test_never_settles_is_null_and_fails(tmp_path):
    s, crits = scenario(tmp_path, '''
[[criterion]]
name = "settle"
metric = "settling_time"
from = 10.0
final = 2.0
band = 0.01
max = 30.0
''')
    out = C.judge(crits, s, trace())
    c = out["criteria"][0]
    assert c["value"] is None and not c["passed"] and "never" in c["note"]
    json.dumps(_json_safe(out), allow_nan=False)  # metrics.json stays strict JSON


def test_windows_combine_and_missing_column(tmp_path):
    s, crits = scenario(tmp_path, '''
[[criterion]]
name = "spread"
metric = "max_deviation"
windows = [[0.0, 9.0], [10.0, 20.0]]
combine = "ratio"
reference = 1.0
max = 1.0
[[criterion]]
name = "nope"
metric = "swing"
signal = "no_such_column"
max = 1.0
''')
    tr = trace()
    tr["speed"][100] = 1.03  # a 0.03 blip in window 1; window 2 peaks at 0.3
    out = C.judge(crits, s, tr)
    c = out["criteria"][0]
    assert c["values"] == pytest.approx([0.03, 0.3], abs=1e-6)
    assert c["value"] == pytest.approx(10.0, rel=1e-6) and not c["passed"]
    assert out["verdict"] == "error" and "no_such_column" in out["reason"]


def test_static_characteristic_criteria(tmp_path):
    levels = [0.996, 0.998, 1.0, 1.002, 1.004, 1.002, 1.0, 0.998, 0.996]
    events = "".join(f'\n[[event]]\nt = {10.0 + 3 * i}\naction = "grid_freq"\nvalue = {v}\n' for i, v in enumerate(levels))
    s, crits = scenario(tmp_path, '''
[[criterion]]
name = "bp"
metric = "permanent_droop"
from = 10.0
to = 37.0
hold = 1.0
unit = "%"
min = 3.8
max = 4.2
[[criterion]]
name = "ix"
metric = "dead_band"
from = 10.0
to = 37.0
hold = 1.0
unit = "%"
max = 0.02
''', events)
    t = np.arange(0, 40.0 + T / 2, T)
    x = np.ones_like(t)
    up = np.ones_like(t)
    for i, v in enumerate(levels):
        x[t >= 10.0 + 3 * i] = v
        up[t >= 10.0 + 3 * i] = 1.0 if i <= 4 else -1.0
    gate = 0.5 - (x - 1.0 - up * 0.00005) / 0.04  # a 0.01 % dead band
    out = C.judge(crits, s, {"t": t, "speed": x, "gate": gate})
    by = {c["name"]: c for c in out["criteria"]}
    assert by["bp"]["value"] == pytest.approx(4.0, abs=0.05) and by["bp"]["passed"]
    assert by["ix"]["value"] == pytest.approx(0.01, abs=0.003) and by["ix"]["passed"]


def test_merge_inner_join_names_and_gaps():
    plant = {"k": np.array([0, 1, 2, 3.0]), "t": np.array([0, .02, .04, .06]), "speed": np.array([1, 1, 1, 1.0]),
             "gate": np.zeros(4), "gate_cmd": np.full(4, 0.5), "power": np.zeros(4), "head": np.ones(4),
             "load": np.zeros(4), "fw_mode": np.full(4, 2.0), "events": np.array(["", "", "", ""], dtype=object)}
    fw = {"k": np.array([1, 2, 3, 4.0]), "t": np.array([.02, .04, .06, .08]), "speed": np.full(4, 0.999),
          "gate_cmd": np.full(4, 0.6), "mode": np.full(4, 3.0), "events": np.zeros(4)}
    m, notes = merge(plant, fw, 0.02)
    assert list(m["k"]) == [1, 2, 3] and m["t"] == pytest.approx([0.02, 0.04, 0.06])
    assert list(m["gate_cmd"]) == [0.6] * 3 and list(m["plant_gate_cmd"]) == [0.5] * 3
    assert list(m["mode"]) == [3.0] * 3
    assert list(m["speed"]) == [1.0] * 3 and list(m["fw_speed"]) == [0.999] * 3
    assert "fw_events" in m and "events" in m
    assert any("1 tick(s) only in the plant trace, 1 only in the firmware trace" in n for n in notes)


def test_cam_reference():
    doc = {"kaplan": {"cam_gate": [0.0, 1.0], "cam_head": [0.8, 1.2], "cam_blade": [[0.0, 1.0], [0.0, 0.6]]}}
    tab = {"gate": np.array([0.5, 0.5, 1.0]), "head": np.array([0.8, 1.0, 2.0]), "blade": np.array([0.5, 0.4, 0.6])}
    assert add_cam_reference(tab, doc)
    assert tab["blade_cam"] == pytest.approx([0.5, 0.4, 0.6])
    assert tab["blade_cam_error"] == pytest.approx([0, 0, 0], abs=1e-12)
    assert not add_cam_reference({"gate": np.zeros(1)}, {})


def test_an_on_off_state_has_no_relative_margin(tmp_path):
    s, crits = scenario(tmp_path, '''
[[criterion]]
name = "on_line"
metric = "final_value"
signal = "flag"
min = 1.0
[[criterion]]
name = "speed_final"
metric = "final_value"
min = 0.99
''')
    res = C.judge(crits, s, trace())
    on, sp = res["criteria"]
    assert on["passed"] and on["value"] == 1.0 and on["margin"] == 0.0
    assert on["margin_rel"] is None and on["note"] == "on/off state: no margin"
    assert sp["margin_rel"] == pytest.approx((sp["value"] - 0.99) / 0.99) and "note" not in sp
