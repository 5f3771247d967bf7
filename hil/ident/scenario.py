r"""The identification test as a bench scenario (what `hil-bench identify --plant` runs).

One run identifies the whole unit.  The turbine torque is measured only on
the infinite bus (the electrical power is then the turbine's), and the
rotor moves only when the unit is isolated, so the test has two phases at
the same operating point (seed 001 ch. 14: field test organization):

1. grid (breaker closed by the synchronizer once the unit, started and
   loaded on its isolated load ``power``, is steady): a fast PRBS (clock
   0.1 s, n = 8) -- servomotor T_y (T_p), water column T_w, turbine e_y, e_h;
2. isolated (breaker opened with the isolated load equal to the unit's
   power: a smooth transfer, the firmware's load-rejection mode hands over to
   no load): a slow PRBS (clock ~1 s, n = 6: 63 s per period, longer than
   the rotor's settling) -- rotor T_a, self-regulation e_n, load
   self-regulation e_g; servo and water column again.

``loop = "open"``: PRBS on the gate in opening control (IDENT_LOOP 0, the
regulator suspended); ``"closed"``: PRBS on the frequency set point in
isolated speed control and on the power set point in grid power control
(IDENT_LOOP 1, direct closed-loop identification).  Start and stop are the
firmware's own (MAVLink unit command 6, then IDENT_PERIODS whole periods).

The no-load / isolated gains are Kundur's temporary-droop rule for the
plant file's T_w and T_a (a PI: transducer noise on the speed makes a
derivative useless), the electronic gate slew is opened up (the PRBS steps
must reach the servomotor as steps) and the isolated opening limit is
raised so the unit can carry its load.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["TestDesign", "PhaseDesign", "design", "scenario_text", "REPO_ROOT"]

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFAULT_PARAMS = REPO_ROOT / "configs" / "params" / "default.parm"


@dataclass
class PhaseDesign:
    """One PRBS test: register length n, clock in ticks, amplitude (pu), whole periods."""

    name: str                # "isolated" or "grid"
    n: int
    clock: int
    amplitude: float
    periods: int
    start: float = 0.0       # s, when the start command is sent

    def duration(self, period: float) -> float:
        return ((1 << self.n) - 1) * self.clock * self.periods * period


TEST_SLACK = 15.0       # s after a test's planned end before the next plant-side event (a late start)
SETTINGS_AFTER = 10.0   # s after a test's planned end: the next test's settings (it has ended by then)


@dataclass
class TestDesign:
    plant: Path
    loop: str                # "open" | "closed"
    seed: int
    power: float | None      # operating point: isolated load = grid power set point, pu
    period: float = 0.02
    phases: list[PhaseDesign] = field(default_factory=list)
    params: dict[str, float] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)
    duration: float = 0.0
    speed_band: float = 0.1
    initial: str = "no_load"


def _kundur(T_w: float, T_a: float) -> tuple[float, float]:
    """Kundur's temporary droop R_T and reset time T_R (same rule as hil-bench tune)."""
    return (2.3 - (T_w - 1.0) * 0.15) * T_w / T_a, (5.0 - (T_w - 1.0) * 0.5) * T_w


def design(plant_path: Path, plant_doc: dict, loop: str, seed: int, power: float | None, *, period: float = 0.02,
           periods: int = 3) -> TestDesign:
    """The test plan for one plant file (ValueError on a bad loop, seed or power).

    A linear plant (valid near its operating point only) starts at that point, isolated, on the
    load that holds it (START_OPEN = its gate, so the start sequence keeps the gate where it is); a
    nonlinear one starts at no load and is loaded in 0.05 pu steps to `power`."""
    if loop not in ("open", "closed"):
        raise ValueError(f"--loop must be open or closed, got {loop!r}")
    if not 1 <= seed <= 63:
        raise ValueError(f"--seed {seed}: the PRBS seed is the 6-bit register of the isolated test, 1..63")
    linear = plant_doc.get("plant", {}).get("model") == "linear"
    if linear:
        lin = plant_doc["linear"]
        power = float(lin.get("torque0", 0.8)) if power is None else power
        if abs(power - float(lin.get("torque0", 0.8))) > 1e-9:
            raise ValueError(f"--power {power}: a linear plant is identified at its own operating point "
                             f"(torque0 = {lin.get('torque0', 0.8)}); leave --power out")
    power = 0.7 if power is None else power
    if not 0.05 <= power <= 1.0:
        raise ValueError(f"--power {power}: the operating point must be 0.05 .. 1.0 pu of rated power")
    if not 2 <= periods <= 20:
        raise ValueError(f"--periods {periods}: 2 .. 20 whole PRBS periods per test")
    T_w = float(plant_doc["penstock"]["T_w"])
    T_a = float(plant_doc["unit"]["T_a"])
    bt, td = _kundur(T_w, T_a)
    ticks_per_s = 1.0 / period
    # the gate steps 2a must stay in the servomotor's linear range: 2 a / T_y under its rate limit
    sv = plant_doc.get("servo", {})
    times = [float(sv.get(k, 0.0)) for k in ("opening_time", "closing_time")]
    slowest = max(times)
    a_max = 0.8 * float(sv.get("T_y", 0.0)) / slowest / 2.0 if slowest > 0 and sv.get("T_y", 0.0) > 0 else 0.05
    a_max = round(a_max, 4)
    a_gate = min(0.04, a_max)
    iso = PhaseDesign("isolated", 6, max(1, round(1.0 * ticks_per_s)),
                      min(0.05, a_max) if loop == "open" else 0.015, periods)
    grid = PhaseDesign("grid", 8, max(1, round(0.1 * ticks_per_s)), a_gate, max(2, periods - 1))
    d = TestDesign(Path(plant_path).resolve(), loop, seed, power, period, [grid, iso])
    d.initial = "operating_point" if linear else "no_load"
    d.params = {
        "NL_BT": round(bt, 4), "NL_TDASH": round(td, 3), "NL_TN": 0.0,   # PI (Kundur) at no load / isolated
        "NL_OPEN_LIMIT": 1.0, "GATE_RATE_MAX": 10.0,
        "CTRL_MODE": 1 if loop == "open" else 2,                        # opening / power control on the grid
        "IDENT_SEED": seed, "IDENT_SPD_BAND": d.speed_band,
        "IDENT_LOOP": 0 if loop == "open" else 1,
    }
    if linear:
        d.params["START_OPEN"] = float(plant_doc["linear"].get("gate0", 0.8))
    if "kaplan" in plant_doc:
        d.params.update(_cam_params(plant_doc["kaplan"]))
    if "turbine" in plant_doc:          # the firmware's gate line: this unit's no-load / full-load gates
        d.params["NL_GATE"] = float(plant_doc["turbine"]["gate_no_load"])
        d.params["FL_GATE"] = float(plant_doc["turbine"]["gate_full_load"])
    ev: list[dict] = [{"t": 0.0, "action": "start"},
                      {"t": 0.0, "action": "power_setpoint", "value": power}]
    if linear:
        t = 2.0
    else:
        steps = max(1, int(math.ceil(power / 0.05)))
        for i in range(steps):
            ev.append({"t": 2.0 + 2.5 * i, "action": "load", "value": round(power * (i + 1) / steps, 6)})
        t = 2.0 + 2.5 * steps + 30.0       # settle: the speed back on X0 before synchronizing
    # The firmware-side events land when the bench's link sees the firmware's time reach them, a
    # round trip late (in lockstep, more on a loaded machine): the first test's settings are in the
    # boot parameter table (exact), a later test's go out in the quiet gap after the previous test,
    # and each test gets TEST_SLACK s after its planned end before the next plant-side event.
    for index, ph in enumerate(d.phases):
        settings = {"IDENT_N": ph.n, "IDENT_CLOCK": ph.clock, "IDENT_AMP": ph.amplitude, "IDENT_PERIODS": ph.periods}
        if index == 0:
            d.params.update(settings)
        else:
            for name, v in settings.items():
                ev.append({"t": round(t - TEST_SLACK + SETTINGS_AFTER, 3), "action": "param", "name": name, "value": v})
        if ph.name == "grid":
            ev.append({"t": round(t, 3), "action": "breaker_close"})
            # synchronization: a linear unit starts steady on X0; a loaded nonlinear one (a Kaplan's slow
            # blades) may still be settling into the sync window
            t += 8.0 if linear else 30.0
        else:
            # breaker open with the isolated load equal to the unit's power: the firmware's load rejection
            # mode hands over to no load within seconds; the regulator then settles the speed
            ev.append({"t": round(t, 3), "action": "breaker_open"})
            t += 20.0
        ph.start = round(t, 3)
        ev.append({"t": ph.start, "action": "command", "name": "user_1", "value": 6})
        t += ph.duration(period) + TEST_SLACK
    d.events = ev
    d.duration = round(t, 3)
    return d


# the firmware's cam breakpoints (governor_fw/params/table.py CAM_GATES x CAM_HEADS)
CAM_GATES = (0.0, 0.25, 0.5, 0.75, 1.0)
CAM_HEADS = (0.8, 1.0, 1.2)


def _cam_params(k: dict) -> dict:
    """CAM_ENABLE and CAM_BL_GiHj: the plant's on-cam blade sampled at the firmware's breakpoints."""
    from hil.plant.nonlinear import Cam
    cam = Cam(k["cam_gate"], k["cam_head"], k["cam_blade"])
    out: dict = {"CAM_ENABLE": 1}
    for i, g in enumerate(CAM_GATES):
        for j, h in enumerate(CAM_HEADS):
            out[f"CAM_BL_G{i + 1}H{j + 1}"] = round(float(min(1.0, max(0.0, cam(g, h)))), 6)
    return out


def _toml_value(v) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    return repr(float(v))


def scenario_text(d: TestDesign, name: str) -> str:
    """The scenario file of the test (hil/scenario.py format)."""
    lines = [f"# Identification test of {d.plant.name} written by hil-bench identify",
             f"# ({d.loop} loop, PRBS seed {d.seed}, operating point {d.power:g} pu)", "",
             "[scenario]", f"name = {_toml_value(name)}",
             f"description = {_toml_value(f'identification test, {d.loop} loop, isolated then grid')}",
             f"plant = {_toml_value(str(d.plant))}", f"params = {_toml_value(str(DEFAULT_PARAMS))}",
             f"duration = {d.duration!r}", f"period = {d.period!r}", f"initial = {_toml_value(d.initial)}", "",
             "[param]"]
    for k, v in d.params.items():
        lines.append(f"{k} = {_toml_value(v)}")
    for e in d.events:
        lines += ["", "[[event]]"] + [f"{k} = {_toml_value(v)}" for k, v in e.items()]
    band = d.speed_band + 0.05
    lines += ["", "[[criterion]]", 'name = "speed_within_test_band"', 'metric = "max_deviation"',
              'signal = "speed"', "reference = 1.0", 'unit = "%"', f"max = {100 * band:g}",
              f'source = "identification test: IDENT_SPD_BAND {d.speed_band:g} pu plus the regulator\'s recovery"']
    return "\n".join(lines) + "\n"


def ticks(seconds: float, period: float) -> int:
    return int(math.ceil(seconds / period - 1e-9))
