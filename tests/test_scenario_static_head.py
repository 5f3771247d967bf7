"""The `static_head` scenario event: validated with the file and line, refused on a linear
plant before the bus opens, applied by the nonlinear plant (the head follows the reservoir)."""
import pytest

from hil.node import NodeConfigError, _check_plant_events, _ramp_toward
from hil.plant import load_plant
from hil.scenario import ScenarioError, load_scenario

HEAD = '''[scenario]
name = "head"
plant = "{plant}"
duration = 10.0
[[event]]
t = 1.0
action = "static_head"
value = {value}
ramp = 0.01
'''


def _write(tmp_path, value, plant="/work/configs/plants/francis_medium_head.toml"):
    from pathlib import Path
    root = Path(__file__).resolve().parent.parent
    p = tmp_path / "s.toml"
    p.write_text(HEAD.format(plant=plant.replace("/work", str(root)), value=value))
    return p


def test_bad_static_head_is_refused_with_its_line(tmp_path):
    with pytest.raises(ScenarioError, match=r"s.toml:8: event #1 \(static_head\): value = 2.5 pu is outside"):
        load_scenario(_write(tmp_path, 2.5))
    with pytest.raises(ScenarioError, match="static_head"):
        load_scenario(_write(tmp_path, 0.0))
    sc = load_scenario(_write(tmp_path, 0.6))
    assert sc.plant_events()[0].fields["ramp"] == 0.01


def test_linear_plant_refuses_a_head_event_and_the_nonlinear_one_follows_it(tmp_path):
    sc = load_scenario(_write(tmp_path, 0.6, "/work/configs/plants/textbook_linear.toml"))
    with pytest.raises(NodeConfigError, match=r"s.toml:5: static_head needs a nonlinear plant"):
        _check_plant_events(sc, load_plant(sc.plant))
    plant = load_plant(load_scenario(_write(tmp_path, 0.6)).plant)
    s = plant.reset("full_load")
    h_rated = s.head
    plant.set_static_head(0.6)
    for _ in range(1500):                       # 30 s at a fixed gate: the column settles
        s = plant.step(0.02, {})
    assert s.head == pytest.approx(0.6 * h_rated, rel=1e-3)     # h = h_0 / (1 + f g^2) at a fixed gate
    with pytest.raises(ValueError, match="static head"):
        plant.set_static_head(0.0)
    assert plant.reset("full_load").head == pytest.approx(h_rated)   # a reset is back at the file's head


def test_ramp_steps_exactly_to_its_target():
    v = 1.0
    for _ in range(39):
        v = _ramp_toward(v, 0.6, 0.01)
    assert v == pytest.approx(0.61)
    assert _ramp_toward(v, 0.6, 0.01) == 0.6 and _ramp_toward(0.6, 0.6, 0.01) == 0.6
