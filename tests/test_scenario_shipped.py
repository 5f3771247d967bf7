"""The shipped scenarios (configs/scenarios/): every file validates (scenario + criteria) without starting a
process, every limit names its source, and every scenario issue 5 asks for is there with the criteria it names.
(The runs themselves: tests/test_bench_suite.py runs a subset in CI, benchmarks/bench_suite.py the whole folder.)"""
from pathlib import Path

import pytest

from hil.bench.report import load_checked
from hil.scenario import ScenarioError, load_scenario

SCEN = Path(__file__).resolve().parent.parent / "configs" / "scenarios"
FILES = sorted(SCEN.glob("*.toml"))

# issue 5, item 3 (+ item 5: default.toml) -> file stem, [(metric, signal)] the scenario must judge
REQUIRED = {
    "default": [("max_deviation", "speed"), ("flag_delay", "breaker"), ("final_value", "power"),
                ("dead_time", "gate"), ("max_deviation", "head"), ("peaks_above", "speed"),
                ("settling_ratio", "speed")],
    "startup_sync": [("flag_delay", "breaker")],
    "no_load_stability": [("swing", "speed")],
    "no_load_freq_step": [("overshoot", "speed"), ("overshoots", "speed"), ("settling_time", "speed")],
    "isolated_load_steps": [("max_deviation", "speed"), ("settling_time", "speed"), ("droop_error", "speed")],
    # issue 14, item 7: an isolated unit picks up load beyond the no-load opening limit
    "isolated_load_80": [("final_value", "power"), ("final_value", "gate"), ("max_deviation", "speed"),
                         ("settling_time", "speed"), ("droop_error", "speed")],
    "grid_power_step": [("overshoot", "power"), ("settling_time", "power")],
    "static_characteristic": [("permanent_droop", "speed"), ("dead_band", "speed")],
    "algorithm_comparison": [],
    "adaptive_vs_fixed": [],
    "kaplan_cam": [],
    "sensor_fault_gate": [],
    "sensor_fault_freq": [],
    **{f"load_rejection_{p}": [("dead_time", "gate"), ("max_deviation", "speed"), ("max_deviation", "head"),
                               ("peaks_above", "speed"), ("settling_time", "speed")] for p in (25, 50, 75, 100)},
}


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_shipped_scenario_validates_and_sources_every_limit(path):
    scenario, crits = load_checked(path)
    assert scenario.name == path.stem
    for c in crits:
        assert c.source.strip(), f"{path.name}: criterion {c.name} has no source for its limit"
        assert c.max is not None or c.min is not None


def test_every_required_scenario_is_shipped_with_its_criteria():
    stems = {p.stem for p in FILES}
    assert set(REQUIRED) <= stems, sorted(set(REQUIRED) - stems)
    for stem, needed in REQUIRED.items():
        _, crits = load_checked(SCEN / f"{stem}.toml")
        have = {(c.metric, c.signal) for c in crits}
        for item in needed:
            assert item in have, f"{stem}: no {item[0]} criterion on {item[1]}"


def test_no_load_stability_covers_three_minutes():
    _, crits = load_checked(SCEN / "no_load_stability.toml")
    swing = [c for c in crits if c.metric == "swing"]
    assert swing and max(c.t1 - c.t0 for c in swing) >= 180.0


def test_comparison_scenarios_compare_windows():
    for stem in ("algorithm_comparison", "adaptive_vs_fixed"):
        _, crits = load_checked(SCEN / f"{stem}.toml")
        assert any(len(c.windows) >= 2 for c in crits), stem
    algo = load_scenario(SCEN / "algorithm_comparison.toml")
    used = {algo.param_overrides.get("GOV_ALGO", 0.0)}     # the boot value, then each switch over MAVLink
    used |= {e.value for e in algo.firmware_events() if e.fields.get("name") in ("GOV_ALGO", "user_4")}
    assert used == {0.0, 1.0, 2.0}    # the same load step with each of the three algorithms
    _, crits = load_checked(SCEN / "algorithm_comparison.toml")
    assert all(len(c.windows) == 3 for c in crits if c.windows)


def test_initial_operating_point_header(tmp_path):
    assert load_scenario(SCEN / "default.toml").initial == "standstill"
    text = (SCEN / "startup_sync.toml").read_text(encoding="utf-8")
    text = text.replace('"../plants/', f'"{SCEN.parent}/plants/').replace('"../params/', f'"{SCEN.parent}/params/')
    bad = tmp_path / "bad.toml"
    lines = text.splitlines()
    at = lines.index("[scenario]") + 1
    lines = [ln for ln in lines if not ln.startswith("initial")]
    lines.insert(at, 'initial = "half_load"')
    bad.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match=rf"{bad}:{at + 1}: \[scenario\].initial: must be one of standstill"):
        load_scenario(bad)
