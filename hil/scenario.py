"""Scenario files: a timed script of events for one bench run.

One parser serves the plant node (which applies the plant-side events at
tick boundaries, so lockstep runs are repeatable) and the bench (which sends
the firmware-side events over MAVLink and judges the criteria). The format
is documented in docs/DESIGN.md ("Scenario files"). Every problem is a
`ScenarioError` naming the file and, where it can be found, the line, raised
before any process starts.
"""
from __future__ import annotations

import difflib
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

# Action -> (required fields, optional fields). `t` and `action` are implied.
PLANT_ACTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "start": ((), ()),
    "stop": ((), ()),
    "estop": ((), ()),
    "estop_reset": ((), ()),
    "breaker_close": ((), ()),
    "breaker_open": ((), ()),
    "load": (("value",), ()),
    "grid_freq": (("value",), ("ramp",)),
    "static_head": (("value",), ("ramp",)),
    "power_setpoint": (("value",), ()),
    "freq_setpoint": (("value",), ()),
    "control_mode": (("value",), ()),
    "fault": (("signal", "kind"), ("value",)),
}
FIRMWARE_ACTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "param": (("name", "value"), ()),
    "command": (("name",), ("value",)),
}
ACTIONS = {**PLANT_ACTIONS, **FIRMWARE_ACTIONS}

CONTROL_MODES = ("opening", "power", "frequency")
FAULT_SIGNALS = ("gate", "blade", "power", "head", "unit_freq", "grid_freq", "input_frames")
FAULT_KINDS = ("ok", "off", "stuck", "open_circuit", "garbage", "bias", "noise", "drop", "delay")
# Faults whose `value` is required (bias in pu, noise std in pu, delay in ticks).
FAULT_KINDS_WITH_VALUE = ("bias", "noise", "delay")

HEADER_REQUIRED = ("name", "plant", "duration")
HEADER_OPTIONAL = ("description", "params", "period", "seed", "speedup", "initial", "realtime_late_limit")
# `initial`: the plant's initial operating point (`hil-plant node --initial`), passed by the bench.
MAX_DURATION_S = 86400.0   # one day of simulated time (4.3 million ticks at 20 ms): a longer run is a typo
INITIAL_POINTS = ("standstill", "no_load", "full_load", "operating_point")


class ScenarioError(ValueError):
    """A scenario file that cannot be run; the message names file and line."""


@dataclass(frozen=True)
class Event:
    """One scripted event. `t` in s of simulated time; `tick` = first k with k*T >= t."""

    t: float
    tick: int
    action: str
    value: Any = None
    fields: dict[str, Any] = field(default_factory=dict)
    line: int = 0

    @property
    def is_plant_side(self) -> bool:
        return self.action in PLANT_ACTIONS


@dataclass(frozen=True)
class Scenario:
    path: Path
    name: str
    plant: Path
    duration: float
    period: float
    events: tuple[Event, ...]
    criteria: tuple[dict[str, Any], ...]
    params: Path | None = None
    param_overrides: dict[str, float] = field(default_factory=dict)
    param_lines: dict[str, int] = field(default_factory=dict)   # [param] NAME -> its line (1-based)
    description: str = ""
    seed: int = 0
    speedup: float = 0.0  # 0: as fast as possible (lockstep)
    criterion_lines: tuple[int, ...] = ()
    initial: str = "standstill"
    # realtime: wall s of wake-up lateness beyond which the run is invalid (the bench could not
    # keep time: hil/bench/timing.py); None: a quarter period
    realtime_late_limit: float | None = None

    @property
    def late_limit(self) -> float:
        """The realtime lateness bound, wall s (``realtime_late_limit``, default T/4)."""
        return self.realtime_late_limit if self.realtime_late_limit is not None else 0.25 * self.period

    @property
    def ticks(self) -> int:
        """Number of control periods in the run."""
        return int(math.ceil(self.duration / self.period - 1e-9))

    def plant_events(self) -> tuple[Event, ...]:
        return tuple(e for e in self.events if e.is_plant_side)

    def firmware_events(self) -> tuple[Event, ...]:
        return tuple(e for e in self.events if not e.is_plant_side)


def _table_lines(text: str, header: str) -> list[int]:
    """1-based line numbers of each `[[header]]` array-of-tables entry."""
    pattern = re.compile(r"^\s*\[\[\s*" + re.escape(header) + r"\s*\]\]")
    return [i + 1 for i, line in enumerate(text.splitlines()) if pattern.match(line)]


def did_you_mean(word: str, known) -> str:
    """' (did you mean 'x'?)' for the names in ``known`` closest to a misspelled ``word`` ('' if none)."""
    close = difflib.get_close_matches(str(word), list(known), n=2, cutoff=0.7)
    return f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""


def table_line(text: str, header: str) -> int:
    """1-based line of the table header ``[header]`` (0 when absent)."""
    pattern = re.compile(r"^\s*\[\s*" + re.escape(header) + r"\s*\]\s*(#.*)?$")
    return next((i + 1 for i, line in enumerate(text.splitlines()) if pattern.match(line)), 0)


def key_line(text: str, start: int, key: str) -> int:
    """Line of `key =` at or after `start` (1-based), within the same table; else `start`."""
    return _key_line(text, start, key)


def _key_line(text: str, start: int, key: str) -> int:
    """Line of `key =` at or after `start` (1-based), within the same table; else `start`."""
    lines = text.splitlines()
    pattern = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
    for i in range(start, len(lines)):
        if lines[i].lstrip().startswith("["):
            break
        if pattern.match(lines[i]):
            return i + 1
    return start


def _finite(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


MAX_FAULT_DELAY_TICKS = 10_000


def _check_fault_value(where: str, signal: str, kind: str, value: float | None) -> None:
    """The value rules of the node's fault injection (hil/node/faults.py), checked here so that the bench
    refuses a bad value before any process starts (it used to surface as "see plant.log")."""
    if signal == "input_frames" and kind in ("bias", "noise", "open_circuit"):
        raise ScenarioError(f"{where}: kind {kind!r} does not apply to frames (use off, drop, delay, stuck, garbage, ok)")
    if kind == "delay" and (value != int(value) or not 0 <= value <= MAX_FAULT_DELAY_TICKS):
        raise ScenarioError(f"{where}: delay value must be a whole number of ticks in 0..{MAX_FAULT_DELAY_TICKS}, "
                            f"got {value}")
    if kind == "drop" and value is not None and not 0 <= value <= 1:
        raise ScenarioError(f"{where}: drop value is a probability in 0..1, got {value}")
    if kind == "noise" and value < 0:
        raise ScenarioError(f"{where}: noise std must be >= 0, got {value}")


def load_scenario(path: str | Path) -> Scenario:
    """Parse and validate a scenario file. Raises ScenarioError."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: the scenario file is not UTF-8 text (byte {exc.start})") from exc
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read scenario file: {exc.strerror}") from exc
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from exc

    tables = ("scenario", "event", "criterion", "param")
    for name in doc:
        if name not in tables:
            line = table_line(text, name) or next(iter(_table_lines(text, name)), 0) or _key_line(text, 0, name) or 1
            raise ScenarioError(f"{path}:{line}: unknown table {name!r}{did_you_mean(name, tables)}; expected "
                                "[scenario], [[event]], [[criterion]], [param]")
    head = doc.get("scenario")
    if not isinstance(head, dict):
        raise ScenarioError(f"{path}: missing [scenario] table")
    head_line = table_line(text, "scenario") or 1
    # unknown keys first: `durration = 160` is a misspelled key, not a missing `duration`
    for key in head:
        if key not in HEADER_REQUIRED + HEADER_OPTIONAL:
            raise ScenarioError(f"{path}:{_key_line(text, head_line, key)}: [scenario] has an unknown field '{key}'"
                                f"{did_you_mean(key, HEADER_REQUIRED + HEADER_OPTIONAL)}")
    for key in HEADER_REQUIRED:
        if key not in head:
            raise ScenarioError(f"{path}:{head_line}: [scenario] is missing the field '{key}'")

    def where(key: str) -> str:
        return f"{path}:{_key_line(text, head_line, key)}: [scenario].{key}"

    if not isinstance(head["name"], str) or not head["name"]:
        raise ScenarioError(f"{where('name')}: expected a non-empty string")
    duration = _finite(head["duration"], where("duration"))
    period = _finite(head.get("period", 0.02), where("period"))
    if duration <= 0:
        raise ScenarioError(f"{where('duration')}: must be > 0 s, got {duration}")
    if duration > MAX_DURATION_S:
        raise ScenarioError(f"{where('duration')}: at most {MAX_DURATION_S:g} s (one day of simulated time), "
                            f"got {duration:g}")
    if not 0.001 <= period <= 0.1:
        raise ScenarioError(f"{where('period')}: control period must be within 1..100 ms, got {period} s")
    plant = (path.parent / str(head["plant"])).resolve()
    if not plant.is_file():
        raise ScenarioError(f"{where('plant')}: plant file {plant} "
                            f"{'is not a regular file' if plant.exists() else 'does not exist'}")
    params = None
    if "params" in head:
        params = (path.parent / str(head["params"])).resolve()
        if not params.is_file():
            raise ScenarioError(f"{where('params')}: parameter defaults file {params} "
                                f"{'is not a regular file' if params.exists() else 'does not exist'}")
    seed = head.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"{where('seed')}: expected a non-negative integer")
    speedup = _finite(head.get("speedup", 0.0), where("speedup"))
    if speedup < 0:
        raise ScenarioError(f"{where('speedup')}: must be >= 0 (0 = as fast as possible)")

    late_limit = None
    if "realtime_late_limit" in head:
        late_limit = _finite(head["realtime_late_limit"], where("realtime_late_limit"))
        if not 0 < late_limit <= period:
            raise ScenarioError(f"{where('realtime_late_limit')}: must be > 0 and at most the period "
                                f"({period:g} s), got {late_limit:g}")
    initial = head.get("initial", "standstill")
    if initial not in INITIAL_POINTS:
        raise ScenarioError(f"{where('initial')}: must be one of {', '.join(INITIAL_POINTS)}, got {initial!r}")

    overrides: dict[str, float] = {}
    param_lines: dict[str, int] = {}
    if not isinstance(doc.get("param", {}), dict):
        raise ScenarioError(f"{path}: 'param' must be a table ([param] with NAME = number lines)")
    param_line = table_line(text, "param")
    for name, value in (doc.get("param") or {}).items():
        # names and values against the parameter table: hil/bench/inputs.py (the firmware's own check)
        line = _key_line(text, param_line, name) if param_line else 1
        overrides[name] = _finite(value, f"{path}:{line}: [param].{name}")
        param_lines[name] = line

    raw_events = doc.get("event", [])
    if not isinstance(raw_events, list) or not all(isinstance(e, dict) for e in raw_events):
        raise ScenarioError(f"{path}: 'event' must be an array of tables ([[event]])")
    lines = _table_lines(text, "event")
    events: list[Event] = []
    last_t = -math.inf
    for index, raw in enumerate(raw_events):
        line = lines[index] if index < len(lines) else 0
        at = f"{path}:{line}: event #{index + 1}"
        if "action" not in raw:
            raise ScenarioError(f"{at}: missing the field 'action'")
        action = raw["action"]
        if not isinstance(action, str) or action not in ACTIONS:
            raise ScenarioError(f"{at}: unknown action {action!r}{did_you_mean(action, ACTIONS)}; "
                                f"known: {', '.join(sorted(ACTIONS))}")
        if "t" not in raw:
            raise ScenarioError(f"{at} ({action}): missing the field 't'")
        t = _finite(raw["t"], f"{at} ({action}).t")
        if t < 0 or t > duration:
            raise ScenarioError(f"{path}:{_key_line(text, line, 't')}: event #{index + 1} ({action}): t = {t} s is outside 0..{duration} s")
        if t < last_t:
            raise ScenarioError(f"{path}:{_key_line(text, line, 't')}: event #{index + 1} ({action}): t = {t} s is before the previous event (t = {last_t} s); events must be in time order")
        last_t = t
        required, optional = ACTIONS[action]
        for key in raw:
            if key not in ("t", "action") + required + optional:
                raise ScenarioError(f"{path}:{_key_line(text, line, key)}: event #{index + 1} ({action}): unknown field "
                                    f"'{key}'{did_you_mean(key, ('t',) + required + optional)}")
        for key in required:
            if key not in raw:
                raise ScenarioError(f"{at} ({action}): missing the field '{key}'")
        extra = {k: raw[k] for k in raw if k not in ("t", "action", "value")}
        value = raw.get("value")
        if action == "control_mode":
            if value not in CONTROL_MODES:
                raise ScenarioError(f"{at} (control_mode): value must be one of {CONTROL_MODES}, got {value!r}")
        elif action == "fault":
            if extra["signal"] not in FAULT_SIGNALS:
                raise ScenarioError(f"{at} (fault): unknown signal {extra['signal']!r}; known: {', '.join(FAULT_SIGNALS)}")
            if extra["kind"] not in FAULT_KINDS:
                raise ScenarioError(f"{at} (fault): unknown kind {extra['kind']!r}; known: {', '.join(FAULT_KINDS)}")
            if extra["kind"] in FAULT_KINDS_WITH_VALUE:
                if value is None:
                    raise ScenarioError(f"{at} (fault {extra['kind']}): needs a 'value'")
                value = _finite(value, f"{at} (fault).value")
            elif value is not None:
                value = _finite(value, f"{at} (fault).value")
            _check_fault_value(f"{path}:{line}: fault on {extra['signal']}", extra["signal"], extra["kind"], value)
        elif action in ("param", "command"):
            if not isinstance(extra["name"], str) or not extra["name"]:
                raise ScenarioError(f"{at} ({action}): 'name' must be a non-empty string")
            if value is not None:
                value = _finite(value, f"{at} ({action}).value")
        elif value is not None:
            value = _finite(value, f"{at} ({action}).value")
        if "ramp" in extra:
            extra["ramp"] = _finite(extra["ramp"], f"{at} ({action}).ramp")
        if action == "static_head" and not 0.0 < value <= 2.0:
            raise ScenarioError(f"{path}:{_key_line(text, line, 'value')}: event #{index + 1} (static_head): "
                                f"value = {value} pu is outside (0, 2] (pu of rated head)")
        tick = int(math.ceil(t / period - 1e-9))
        events.append(Event(t=t, tick=tick, action=action, value=value, fields=extra, line=line))

    raw_criteria = doc.get("criterion", [])
    if not isinstance(raw_criteria, list) or not all(isinstance(c, dict) for c in raw_criteria):
        raise ScenarioError(f"{path}: 'criterion' must be an array of tables ([[criterion]])")
    return Scenario(
        path=path,
        name=head["name"],
        plant=plant,
        duration=duration,
        period=period,
        events=tuple(events),
        criteria=tuple(raw_criteria),
        params=params,
        param_overrides=overrides,
        param_lines=param_lines,
        description=str(head.get("description", "")),
        seed=seed,
        speedup=speedup,
        criterion_lines=tuple(_table_lines(text, "criterion")),
        initial=initial,
        realtime_late_limit=late_limit,
    )
