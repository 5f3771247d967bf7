"""Nonlinear plant at a static head h_0 other than rated (`penstock.static_head`): the steady
state sits at h = h_0 - f q^2 and stays there (rigid and elastic column), the turbine's
A_t and q_NL stay the rated-head constants, the linear model refuses it, and a head step
reaches the turbine through the column."""
from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import pytest

from hil.plant import PlantConfigError, plant_from_dict

PLANTS = Path(__file__).resolve().parents[1] / "configs/plants"
T = 0.02


def plant(name: str, static_head: float | None):
    doc = copy.deepcopy(tomllib.loads((PLANTS / f"{name}.toml").read_text()))
    if static_head is not None:
        doc["penstock"]["static_head"] = static_head
    return plant_from_dict(doc, name)


@pytest.mark.parametrize("name", ["francis_medium_head", "high_head_elastic"])
@pytest.mark.parametrize("h0", [0.8, 1.15])
def test_steady_state_at_static_head_holds(name, h0):
    p = plant(name, h0)
    s0 = p.reset("full_load")
    f = p.f
    g = s0.gate
    q = g * math.sqrt(h0 / (1.0 + f * g * g))
    assert s0.flow == pytest.approx(q, rel=1e-12)
    assert s0.head == pytest.approx(h0 - f * q * q, rel=1e-12)
    for _ in range(int(5.0 / T)):  # 5 s with every input held: nothing moves
        s = p.step(T)
    assert s.head == pytest.approx(s0.head, abs=1e-9)
    assert s.flow == pytest.approx(s0.flow, abs=1e-9)
    assert s.speed == pytest.approx(1.0, abs=1e-9)


def test_turbine_constants_stay_at_rated_head():
    rated, low = plant("francis_medium_head", None), plant("francis_medium_head", 0.8)
    assert low.A_t == rated.A_t and low.q_nl == rated.q_nl
    s = low.reset("full_load")
    # P = A_t h (q - q_NL) at rated speed: about h^1.5 of the rated-head power
    assert s.mech_power == pytest.approx(low.A_t * s.head * (s.flow - low.q_nl), rel=1e-12)
    assert 0.6 < s.mech_power < 0.75


def test_default_static_head_is_rated():
    assert plant("francis_medium_head", None).h0 == 1.0
    assert plant("francis_medium_head", None).reset("full_load").head == plant("francis_medium_head", 1.0).reset("full_load").head


@pytest.mark.parametrize("bad", [0.0, -0.5, 2.5])
def test_static_head_out_of_range_is_refused(bad):
    with pytest.raises(PlantConfigError, match=r"penstock\.static_head"):
        plant("francis_medium_head", bad)


def test_linear_model_refuses_a_static_head():
    with pytest.raises(PlantConfigError, match=r"penstock\.static_head.*nonlinear"):
        plant("textbook_linear", 0.9)


def test_lower_head_gives_a_smaller_power_step():
    """Opening the gate by 0.1 pu from the same stroke: the power gained scales with h_0^1.5."""
    gains = {}
    for h0 in (0.8, 1.0):
        p = plant("francis_medium_head", h0)
        p.reset({"gate": 0.6, "breaker": True, "grid_freq": 1.0})
        before = p.state.mech_power
        for _ in range(int(20.0 / T)):
            s = p.step(T, {"gate_cmd": 0.7})
        gains[h0] = s.mech_power - before
    assert gains[0.8] / gains[1.0] == pytest.approx(0.8 ** 1.5, rel=0.03)
