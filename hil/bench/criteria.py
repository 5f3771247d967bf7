"""Acceptance criteria of a scenario: validation (before any process starts) and judging.

A criterion is one `[[criterion]]` table of the scenario file::

    [[criterion]]
    name = "max_speed_rise"         # unique label, shown in metrics.json and report.md
    metric = "max_deviation"        # one of METRICS below
    signal = "speed"                # trace column (default per metric)
    from = 60.0                     # s, start of the evaluated window (usually the event time)
    to = 120.0                      # s, end of the window (default: end of run)
    max = 0.30                      # pass if value <= max   (and/or `min`: value >= min)
    unit = "pu"                     # "%" scales a per-unit value by 100
    source = "standard: GB/T 9652.1 ..."  # where the limit comes from: "standard: <number> ..." or
                                    # "design value: ..." (never both; "CHECK: ..." if unverified)

Metric options are listed in METRICS. `windows = [[t0, t1], ...]` with
`combine = "max" | "min" | "spread" | "ratio"` evaluates the metric on each
window and combines the values (worst case, relative spread
(max - min) / max, or values[1] / values[0]).

`max = "head_rise_band"` (a name of hil/bench/limits.py LOOKUPS instead of a
number) looks the limit up from the plant file.

Errors are `ScenarioError` naming the file and the criterion's line. Judging
never raises: a criterion that cannot be computed (a zero or NaN reference,
an empty window, a missing column, NaN samples, a plateau that never
settles) is an error row with its reason, and the verdict is "error".
"""
from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from hil.bench import limits as L
from hil.bench import metrics as M
from hil.scenario import Scenario, ScenarioError

# metric -> (kind of value, default signal, allowed options)
#   kind "pu": dimensionless / per-unit (unit "%" scales by 100); "s": seconds; "count"; "pus2": pu*s^2
COMMON = ("name", "metric", "signal", "from", "to", "max", "min", "unit", "source", "windows", "combine")
METRICS: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "max_deviation": ("pu", "speed", ("reference", "direction", "relative", "final_span")),
    # reference = "static_head": the plant's static head at `from` (plant file, static_head events)
    "final_value": ("pu", "speed", ("final_span",)),
    "overshoot": ("pu", "speed", ("initial", "final", "final_span")),
    "overshoots": ("count", "speed", ("initial", "final", "final_span", "band")),
    "peaks_above": ("count", "speed", ("final", "final_signal", "final_span", "level", "level_rel", "hysteresis")),
    "settling_time": ("s", "speed", ("final", "final_signal", "final_span", "band", "band_rel", "initial")),
    "settling_ratio": ("pu", "speed", ("final", "final_signal", "band")),
    "rise_time": ("s", "speed", ("initial", "final", "final_span")),
    "dead_time": ("s", "gate", ("threshold",)),
    "time_of_max": ("s", "speed", ()),
    "droop_error": ("pu", "speed", ("droop", "droop_signal", "final_span")),
    "swing": ("pu", "speed", ()),
    "itae": ("pus2", "speed", ("reference",)),
    "flag_delay": ("s", "governor_fault", ("bit",)),
    "permanent_droop": ("pu", "speed", ("stroke", "event", "hold", "settle_window", "settle_drift", "settle_timeout")),
    "dead_band": ("pu", "speed", ("stroke", "event", "hold", "settle_window", "settle_drift", "settle_timeout")),
    "nonlinearity": ("pu", "speed", ("stroke", "event", "hold", "settle_window", "settle_drift", "settle_timeout")),
}
# settling_ratio's final value when the criterion gives none: the steady-state speed of the
# standard (稳态转速), the speed set point the governor holds once the transient is over
# (settling_ratio_final below)
STEADY_SPEED_SIGNAL = "fw_freq_setpoint"
SETTLE = ("settle_window", "settle_drift", "settle_timeout")
LIMIT_KINDS = ("standard", "design value")
# a "standard:" source cites one by number
STANDARD_NUMBER = re.compile(r"\b(GB/T|GB|DL/T|NB/T|IEC|IEEE|ISO|EN)\s?\d")
COMBINE = ("max", "min", "spread", "ratio")
STATIC_METRICS = ("permanent_droop", "dead_band", "nonlinearity")


@dataclass(frozen=True)
class Criterion:
    name: str
    metric: str
    signal: str
    t0: float
    t1: float
    max: float | None
    min: float | None
    unit: str
    source: str
    options: dict[str, Any]
    windows: tuple[tuple[float, float], ...]
    combine: str
    line: int
    limit_kind: str = ""          # "standard" | "design value" | "" (unlabelled source)
    limit_from: str = ""          # a looked-up limit: what it was looked up from

    @property
    def kind(self) -> str:
        return METRICS[self.metric][0]

    @property
    def scale(self) -> float:
        return 100.0 if self.unit == "%" else 1.0


def _num(raw: dict, key: str, at: str, default: float | None = None) -> float | None:
    if key not in raw:
        return default
    v = raw[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(f"{at}: '{key}' must be a finite number, got {v!r}")
    return float(v)


def parse_criteria(scenario: Scenario, param_values: dict[str, float] | None = None) -> list[Criterion]:
    """Validate every [[criterion]] of a scenario. Raises ScenarioError (file:line)."""
    out: list[Criterion] = []
    seen: set[str] = set()
    for index, raw in enumerate(scenario.criteria):
        line = scenario.criterion_lines[index] if index < len(scenario.criterion_lines) else 0
        at = f"{scenario.path}:{line}: criterion #{index + 1}"
        name = raw.get("name")
        if not isinstance(name, str) or not name:
            raise ScenarioError(f"{at}: missing the field 'name' (a non-empty string)")
        at = f"{at} ({name})"
        if name in seen:
            raise ScenarioError(f"{at}: duplicate criterion name")
        seen.add(name)
        metric = raw.get("metric")
        if not isinstance(metric, str) or metric not in METRICS:
            raise ScenarioError(f"{at}: unknown or missing metric {metric!r}; known: {', '.join(sorted(METRICS))}")
        kind, default_signal, options = METRICS[metric]
        for key in raw:
            if key not in COMMON + options:
                raise ScenarioError(f"{at}: unknown field '{key}' for metric {metric}; allowed: {', '.join(COMMON + options)}")
        signal = raw.get("signal", default_signal)
        if not isinstance(signal, str) or not signal:
            raise ScenarioError(f"{at}: 'signal' must be a trace column name")
        t0 = _num(raw, "from", at, 0.0)
        t1 = _num(raw, "to", at, scenario.duration)
        if not 0.0 <= t0 < t1 <= scenario.duration + 1e-9:
            raise ScenarioError(f"{at}: window from = {t0} s .. to = {t1} s must lie within 0..{scenario.duration} s with from < to")
        limit_from = ""
        if isinstance(raw.get("max"), str):
            hi, limit_from = _looked_up(raw["max"], scenario, at)
        else:
            hi = _num(raw, "max", at)
        lo = _num(raw, "min", at)
        if hi is None and lo is None:
            raise ScenarioError(f"{at}: needs a limit: 'max' and/or 'min'")
        if hi is not None and lo is not None and lo > hi:
            raise ScenarioError(f"{at}: min = {lo} > max = {hi}")
        unit = raw.get("unit", "" if metric in ("settling_ratio", "nonlinearity") else
                       {"pu": "pu", "s": "s", "count": "", "pus2": "pu*s^2"}[kind])
        if not isinstance(unit, str):
            raise ScenarioError(f"{at}: 'unit' must be a string")
        if unit == "%" and kind != "pu":
            raise ScenarioError(f"{at}: unit '%' only applies to per-unit metrics, {metric} is in {kind}")
        source = raw.get("source", "")
        if not isinstance(source, str):
            raise ScenarioError(f"{at}: 'source' must be a string")
        limit_kind = _limit_kind(source, at)
        windows: list[tuple[float, float]] = []
        if "windows" in raw:
            w = raw["windows"]
            if not isinstance(w, list) or len(w) < 2 or not all(isinstance(p, list) and len(p) == 2 for p in w):
                raise ScenarioError(f"{at}: 'windows' must be a list of >= 2 [from, to] pairs")
            for a, b in w:
                a = _num({"v": a}, "v", f"{at} windows")
                b = _num({"v": b}, "v", f"{at} windows")
                if not 0.0 <= a < b <= scenario.duration + 1e-9:
                    raise ScenarioError(f"{at}: window [{a}, {b}] must lie within 0..{scenario.duration} s")
                windows.append((a, b))
        combine = raw.get("combine", "max")
        if combine not in COMBINE:
            raise ScenarioError(f"{at}: combine must be one of {COMBINE}, got {combine!r}")
        if "combine" in raw and not windows:
            raise ScenarioError(f"{at}: 'combine' needs 'windows'")
        if combine == "ratio" and len(windows) != 2:
            raise ScenarioError(f"{at}: combine = 'ratio' needs exactly two windows")
        opts: dict[str, Any] = {}
        for key in options:
            if key not in raw:
                continue
            v = raw[key]
            if key in ("reference", "initial", "final"):
                if isinstance(v, str):
                    named = ("initial", "final", "static_head") if key == "reference" else ("initial", "final")
                    if v not in named:
                        raise ScenarioError(f"{at}: '{key}' must be a number or one of {', '.join(map(repr, named))}, "
                                            f"got {v!r}")
                    if v == "static_head":
                        if signal != "head":
                            raise ScenarioError(f"{at}: reference = 'static_head' is for signal = 'head', not {signal!r}")
                        v = _static_head(scenario, t0, at)
                else:
                    v = _num(raw, key, at)
            elif key == "direction":
                if v not in ("both", "up", "down"):
                    raise ScenarioError(f"{at}: direction must be both, up or down, got {v!r}")
            elif key == "relative":
                if not isinstance(v, bool):
                    raise ScenarioError(f"{at}: 'relative' must be true or false")
            elif key in ("droop_signal", "stroke", "event", "final_signal"):
                if not isinstance(v, str) or not v:
                    raise ScenarioError(f"{at}: '{key}' must be a non-empty string")
            elif key == "droop":
                if isinstance(v, str):
                    table = param_values or {}
                    if v not in table:
                        raise ScenarioError(f"{at}: droop = {v!r} names no parameter in [param] or the params file")
                    v = float(table[v])
                else:
                    v = _num(raw, key, at)
            elif key == "bit":
                if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                    raise ScenarioError(f"{at}: 'bit' must be a non-negative integer (bit number)")
            else:
                v = _num(raw, key, at)
                if key in ("band", "band_rel", "threshold", "hold", "final_span", "hysteresis", "settle_drift") and v < 0:
                    raise ScenarioError(f"{at}: '{key}' must be >= 0")
                if key in ("settle_window", "settle_timeout") and v <= 0:
                    raise ScenarioError(f"{at}: '{key}' must be > 0 s")
            opts[key] = v
        if metric == "droop_error" and "droop" not in opts:
            raise ScenarioError(f"{at}: droop_error needs 'droop' (a number or a parameter name)")
        if metric in ("settling_time",) and "band" not in opts and "band_rel" not in opts:
            raise ScenarioError(f"{at}: settling_time needs 'band' (pu) or 'band_rel' (fraction of the step)")
        if metric in ("settling_ratio", "overshoots") and "band" not in opts:
            raise ScenarioError(f"{at}: {metric} needs 'band' (pu)")
        if metric == "dead_time" and "threshold" not in opts:
            raise ScenarioError(f"{at}: dead_time needs 'threshold' (pu of stroke)")
        if metric == "peaks_above" and "level" not in opts and "level_rel" not in opts:
            raise ScenarioError(f"{at}: peaks_above needs 'level' (pu) or 'level_rel' (fraction over the final value)")
        if "final" in opts and "final_signal" in opts:
            raise ScenarioError(f"{at}: give 'final' or 'final_signal', not both")
        if any(k in opts for k in SETTLE) and not all(k in opts for k in SETTLE[:2]):
            raise ScenarioError(f"{at}: the settle procedure needs 'settle_window' (s) and 'settle_drift' "
                                "(pu of the stroke, peak to peak over the window)")
        if metric in STATIC_METRICS:
            ev = opts.get("event", "grid_freq")
            n = sum(1 for e in scenario.events if e.action == ev and t0 <= e.t <= t1)
            if n < 3:
                raise ScenarioError(f"{at}: a static characteristic needs >= 3 '{ev}' events within {t0}..{t1} s, found {n}")
        out.append(Criterion(name=name, metric=metric, signal=signal, t0=t0, t1=t1, max=hi, min=lo, unit=unit,
                             source=source, options=opts, windows=tuple(windows), combine=combine, line=line,
                             limit_kind=limit_kind, limit_from=limit_from))
    return out


def _limit_kind(source: str, at: str) -> str:
    """The label a source starts with: "standard" (then it cites one by number) or "design value"."""
    head = source.lstrip().lower()
    kinds = [k for k in LIMIT_KINDS if head.startswith(k + ":")]
    if not kinds:
        return ""
    kind = kinds[0]
    other = [k for k in LIMIT_KINDS if k != kind and (k + ":") in head]
    if other or (kind == "standard" and "design value" in head):
        raise ScenarioError(f"{at}: the source says both {kind!r} and {(other or ['design value'])[0]!r}: a limit is "
                            "either a standard's figure or a design value")
    if kind == "standard" and not STANDARD_NUMBER.search(source):
        raise ScenarioError(f"{at}: a 'standard:' source must cite the standard by number (GB/T 9652.1, IEC 60308, ...)")
    if kind == "standard" and re.search(r"IEC\s?61362", source):
        raise ScenarioError(f"{at}: IEC 61362 is a guide to the specification of governing systems and sets no "
                            "limits: a figure it lists is a 'design value:' the purchaser specifies")
    return kind


def _plant_section(scenario: Scenario, section: str, at: str) -> dict[str, Any]:
    from hil.plant.config import PlantConfigError, load_config
    try:
        sec = load_config(scenario.plant).get(section)
    except (PlantConfigError, OSError) as exc:
        raise ScenarioError(f"{at}: the plant file {scenario.plant}: {exc}") from exc
    return sec or {}


def _looked_up(name: str, scenario: Scenario, at: str) -> tuple[float, str]:
    """A limit named instead of given: (value, what it was looked up from)."""
    if name not in L.LOOKUPS:
        raise ScenarioError(f"{at}: max = {name!r}: a limit is a number or one of {', '.join(sorted(L.LOOKUPS))}")
    section, key, lookup, what = L.LOOKUPS[name]
    value = _plant_section(scenario, section, at).get(key)
    if value is None:
        raise ScenarioError(f"{at}: max = {name!r} needs [{section}] {key} in the plant file {scenario.plant}")
    return float(lookup(value)), f"{what}, {key} = {value:g}"


def _static_head(scenario: Scenario, at_t: float, at: str) -> float:
    """The static head (pu of rated) the plant has at t: the plant file's, or the last static_head event's."""
    head = float(_plant_section(scenario, "penstock", at).get("static_head", 1.0))
    for e in scenario.events:
        if e.action == "static_head" and e.t <= at_t:
            ramp = float(e.fields.get("ramp", 0.0) or 0.0)
            if ramp > 0 and e.t + abs(float(e.value) - head) / ramp > at_t:
                raise ScenarioError(f"{at}: reference = 'static_head': the static_head ramp of line {e.line} is "
                                    f"still moving at t = {at_t:g} s")
            head = float(e.value)
    return head


class TraceError(ValueError):
    """The trace lacks what a criterion needs."""


def _col(trace: dict[str, np.ndarray], name: str, crit: Criterion) -> np.ndarray:
    if name not in trace:
        raise TraceError(f"criterion {crit.name}: the trace has no column '{name}' (has: {', '.join(sorted(trace))})")
    return trace[name]


def _ref(spec: Any, t, y, t0: float, t1: float, span: float) -> float:
    if spec is None or spec == "initial":
        return M.value_at(t, y, t0)
    if spec == "final":
        return M.final_value(t, y, t1, span)
    return float(spec)


def static_levels(crit: Criterion, scenario: Scenario, trace: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Plateau means (speed, stroke) of a stepped static-characteristic test."""
    x, y, _ = static_plateaus(crit, scenario, trace)
    return x, y


def static_plateaus(crit: Criterion, scenario: Scenario,
                    trace: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(speed, stroke, sampled-from times) of each plateau of a stepped static-characteristic test.

    With `settle_window`/`settle_drift` each plateau is sampled only once the stroke has settled
    (metrics.settled_plateau_means; a plateau that does not settle within `settle_timeout` s of
    its step, or before the next step, is a ValueError); without them, over the plateau's last
    `hold` s (the sampled-from times are then None).
    """
    t = trace["t"]
    o = crit.options
    ev = o.get("event", "grid_freq")
    times = [e.tick * scenario.period for e in scenario.events if e.action == ev and crit.t0 <= e.t <= crit.t1]
    edges = np.array(times + [crit.t1])
    hold = o.get("hold", 5.0)
    speed = _col(trace, crit.signal, crit)
    stroke = _col(trace, o.get("stroke", "gate"), crit)
    if "settle_drift" in o:
        return M.settled_plateau_means(t, speed, stroke, edges, hold, o["settle_window"], o["settle_drift"],
                                       o.get("settle_timeout", math.inf))
    return M.plateau_means(t, speed, edges, hold), M.plateau_means(t, stroke, edges, hold), None


def settling_ratio_final(crit: Criterion, trace: dict[str, np.ndarray], t1: float) -> float:
    """The final value t_E is measured to: the steady-state speed (稳态转速) of GB/T 9652.1.

    GB/T 9652.1 and IEC 60308 measure the settling time t_E of a load rejection to the unit's
    steady-state speed after the rejection: the speed the governor holds at no load once the
    transient is over. With integral action and no droop acting at no load (the firmware's
    no-load and load-rejection modes run with b_p = 0) that is the speed set point X0, taken
    here from the trace column `final_signal` (default fw_freq_setpoint, the set point the
    firmware regulates to) at the window's end; `final = <number>` gives it directly. A mean
    over the record's last seconds is not that value while the speed is still recovering.
    """
    o = crit.options
    if "final" in o:   # a number; or "final" (the old mean over the last final_span s), "initial"
        return _ref(o["final"], trace["t"], _col(trace, crit.signal, crit), crit.t0, t1, o.get("final_span", 5.0))
    name = o.get("final_signal", STEADY_SPEED_SIGNAL)
    if name not in trace:
        raise TraceError(f"criterion {crit.name!r}: the steady-state speed is read from the column {name!r}, which the "
                         f"trace does not have; give 'final' (pu) or 'final_signal' (a column)")
    return M.value_at(trace["t"], trace[name], t1)


def _evaluate_window(crit: Criterion, scenario: Scenario, trace: dict[str, np.ndarray], t0: float, t1: float) -> float:
    t = trace["t"]
    o = crit.options
    span = o.get("final_span", 5.0)
    m = crit.metric
    if m in STATIC_METRICS:
        x, y, _ = static_plateaus(crit, scenario, trace)
        sc = M.static_characteristic(x, y)
        return {"permanent_droop": sc["b_p"], "dead_band": sc["i_x"], "nonlinearity": sc["epsilon"]}[m]
    y = _col(trace, crit.signal, crit)
    if m == "max_deviation":
        ref = _ref(o.get("reference"), t, y, t0, t1, span)
        v = M.max_deviation(t, y, ref, t0, t1, o.get("direction", "both"))
        if o.get("relative"):
            if not (math.isfinite(ref) and ref != 0.0):
                raise TraceError(f"criterion {crit.name!r}: relative to a reference of {ref!r} {crit.signal}: "
                                 "cannot be computed (did the unit trip, or never start?)")
            return v / abs(ref)
        return v
    if m == "final_value":
        return M.final_value(t, y, t1, span)
    if m == "swing":
        return M.swing(t, y, t0, t1)
    if m == "time_of_max":
        return M.time_of_max(t, y, t0, t1)
    if m == "itae":
        return M.itae(t, y, t0, _ref(o.get("reference"), t, y, t0, t1, span), t1)
    if m == "dead_time":
        tw, yw = M.window(t, y, -math.inf, t1)
        return M.dead_time(tw, yw, t0, o["threshold"])
    if m == "flag_delay":
        tw, fw = M.window(t, y, -math.inf, t1)
        M.flag_delay(tw, fw, t0)   # NaN samples: a ValueError before the bit is cut out of them
        if "bit" in o:
            fw = (fw.astype(np.int64) >> int(o["bit"])) & 1
        return M.flag_delay(tw, fw, t0)
    tw, yw = M.window(t, y, -math.inf, t1)
    initial = _ref(o.get("initial", "initial"), t, y, t0, t1, span)
    if m == "settling_ratio":
        final = settling_ratio_final(crit, trace, t1)
    elif "final_signal" in o:
        final = M.value_at(t, _col(trace, o["final_signal"], crit), t1)
    else:
        final = _ref(o.get("final", "final"), t, y, t0, t1, span)
    if m == "overshoot":
        return M.overshoot(tw, yw, t0, initial, final)
    if m == "overshoots":
        return M.count_overshoots(tw, yw, t0, initial, final, o["band"])
    if m == "peaks_above":
        level = o["level"] if "level" in o else final * (1.0 + o["level_rel"])
        return M.count_peaks_above(tw, yw, t0, level, o.get("hysteresis", 0.0))
    if m == "settling_time":
        band = o["band"] if "band" in o else o["band_rel"] * abs(final - initial)
        return M.settling_time(tw, yw, t0, final, band)
    if m == "settling_ratio":
        t_e = M.settling_time(tw, yw, t0, final, o["band"])
        t_m = M.time_of_max(tw, yw, t0, t1)
        return t_e / t_m if t_m > 0 else math.inf
    if m == "rise_time":
        return M.rise_time(tw, yw, t0, initial, final)
    if m == "droop_error":
        s = _col(trace, o.get("droop_signal", "gate"), crit)
        # the pre-step level, averaged over the same span as the final value
        x0 = M.final_value(t, y, t0, span)
        s0 = M.final_value(t, s, t0, span)
        x1, s1 = M.final_value(t, y, t1, span), M.final_value(t, s, t1, span)
        return abs(M.steady_state_droop_error(x0, x1, s0, s1, o["droop"]))
    raise AssertionError(m)


def _computed(crit: Criterion, scenario: Scenario, trace: dict[str, np.ndarray], t0: float, t1: float) -> float:
    """_evaluate_window, with a NaN value (a window without samples) a TraceError."""
    v = float(_evaluate_window(crit, scenario, trace, t0, t1))
    if math.isnan(v):
        raise TraceError(f"criterion {crit.name!r}: no samples of {crit.signal!r} in the window {t0:g} .. {t1:g} s")
    return v


def evaluate(crit: Criterion, scenario: Scenario, trace: dict[str, np.ndarray]) -> dict[str, Any]:
    """Judge one criterion on a trace: {name, value, limit, unit, passed, ...}.

    Raises (TraceError, ValueError, ArithmeticError) when it cannot be computed; judge() turns
    that into an error row."""
    per_window: list[float] = []
    if crit.windows:
        per_window = [_computed(crit, scenario, trace, a, b) for a, b in crit.windows]
        if crit.combine == "max":
            value = max(per_window)
        elif crit.combine == "min":
            value = min(per_window)
        elif crit.combine == "spread":
            hi = max(per_window)
            value = (hi - min(per_window)) / abs(hi) if hi else math.inf
        else:
            value = per_window[1] / per_window[0] if per_window[0] else math.inf
    else:
        value = _computed(crit, scenario, trace, crit.t0, crit.t1)
    scale = crit.scale if crit.kind == "pu" else 1.0
    value = float(value) * scale
    finite = math.isfinite(value)
    passed = finite
    margins = []
    if crit.max is not None:
        passed = passed and value <= crit.max
        margins.append(crit.max - value if finite else -math.inf)
    if crit.min is not None:
        passed = passed and value >= crit.min
        margins.append(value - crit.min if finite else -math.inf)
    margin = min(margins)
    limit: Any
    if crit.max is not None and crit.min is not None:
        limit = [crit.min, crit.max]
        bound = "range"
    elif crit.max is not None:
        limit, bound = crit.max, "max"
    else:
        limit, bound = crit.min, "min"
    # relative margin: against the limit (one-sided) or against the half-width (a range)
    ref = (crit.max - crit.min) / 2.0 if bound == "range" else (crit.max if crit.max is not None else crit.min)
    rel = margin / abs(ref) if (ref and math.isfinite(margin)) else None
    binary = False
    if crit.metric == "final_value" and crit.signal in trace:
        # the level of an on/off state (breaker, a DO bit): passed or not, no distance to a limit
        col = np.asarray(trace[crit.signal], dtype=float)
        binary = bool(col.size) and bool(np.all((col == 0.0) | (col == 1.0)))
        if binary:
            rel = None
    out = {
        "name": crit.name,
        "metric": crit.metric,
        "signal": crit.signal,
        "value": value if finite else None,
        "limit": limit,
        "bound": bound,
        "unit": crit.unit,
        "passed": bool(passed),
        "margin": margin if math.isfinite(margin) else None,
        "margin_rel": rel,
        "source": crit.source,
    }
    if crit.limit_kind:
        out["limit_kind"] = crit.limit_kind
    if crit.limit_from:
        out["limit_from"] = crit.limit_from
    if not finite:
        out["note"] = "never reached (infinite)"
    if binary:
        out["note"] = "on/off state: no margin"
    if per_window:
        out["values"] = [v * scale if math.isfinite(v) else None for v in per_window]
    if crit.metric in STATIC_METRICS and "settle_drift" in crit.options:
        out["sampled_from"] = [round(float(v), 6) for v in static_plateaus(crit, scenario, trace)[2]]
    return out


def error_row(crit: Criterion, reason: str) -> dict[str, Any]:
    """The row of a criterion that could not be computed: no value, not passed, the reason."""
    row = {"name": crit.name, "metric": crit.metric, "signal": crit.signal, "value": None,
           "limit": [crit.min, crit.max] if crit.max is not None and crit.min is not None else
           (crit.max if crit.max is not None else crit.min),
           "bound": "range" if crit.max is not None and crit.min is not None else ("max" if crit.max is not None else "min"),
           "unit": crit.unit, "passed": False, "margin": None, "margin_rel": None, "error": reason,
           "source": crit.source}
    if crit.limit_kind:
        row["limit_kind"] = crit.limit_kind
    return row


def judge(criteria: list[Criterion], scenario: Scenario, trace: dict[str, np.ndarray]) -> dict[str, Any]:
    """All criteria -> metrics.json content with the overall verdict."""
    results = []
    errors = []
    for c in criteria:
        try:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")   # a degenerate trace is judged below, not warned about
                results.append(evaluate(c, scenario, trace))
        except Exception as exc:   # noqa: BLE001 -- whatever it is, an error row, never a crash
            text = str(exc) if isinstance(exc, (TraceError, ValueError)) else f"{type(exc).__name__}: {exc}"
            if c.name not in text:
                text = f"criterion {c.name!r}: {text}"
            errors.append(text)
            results.append(error_row(c, text))
    if errors:
        verdict, reason = "error", "; ".join(errors)
    elif not results:
        verdict, reason = "error", "the scenario has no criteria"
    else:
        verdict = "pass" if all(r["passed"] for r in results) else "fail"
        reason = "" if verdict == "pass" else "failed: " + ", ".join(r["name"] for r in results if not r["passed"])
    return {"scenario": scenario.name, "verdict": verdict, "reason": reason, "criteria": results}
