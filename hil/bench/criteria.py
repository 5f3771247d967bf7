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
    source = "GB/T 9652.1 ... "     # where the limit comes from ("CHECK: ..." if unverified)

Metric options are listed in METRICS. `windows = [[t0, t1], ...]` with
`combine = "max" | "min" | "spread" | "ratio"` evaluates the metric on each
window and combines the values (worst case, relative spread
(max - min) / max, or values[1] / values[0]).

Errors are `ScenarioError` naming the file and the criterion's line.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from hil.bench import metrics as M
from hil.scenario import Scenario, ScenarioError

# metric -> (kind of value, default signal, allowed options)
#   kind "pu": dimensionless / per-unit (unit "%" scales by 100); "s": seconds; "count"; "pus2": pu*s^2
COMMON = ("name", "metric", "signal", "from", "to", "max", "min", "unit", "source", "windows", "combine")
METRICS: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "max_deviation": ("pu", "speed", ("reference", "direction", "relative", "final_span")),
    "final_value": ("pu", "speed", ("final_span",)),
    "overshoot": ("pu", "speed", ("initial", "final", "final_span")),
    "overshoots": ("count", "speed", ("initial", "final", "final_span", "band")),
    "peaks_above": ("count", "speed", ("final", "final_span", "level", "level_rel", "hysteresis")),
    "settling_time": ("s", "speed", ("final", "final_span", "band", "band_rel", "initial")),
    "settling_ratio": ("pu", "speed", ("final", "final_span", "band")),
    "rise_time": ("s", "speed", ("initial", "final", "final_span")),
    "dead_time": ("s", "gate", ("threshold",)),
    "time_of_max": ("s", "speed", ()),
    "droop_error": ("pu", "speed", ("droop", "droop_signal", "final_span")),
    "swing": ("pu", "speed", ()),
    "itae": ("pus2", "speed", ("reference",)),
    "flag_delay": ("s", "governor_fault", ("bit",)),
    "permanent_droop": ("pu", "speed", ("stroke", "event", "hold")),
    "dead_band": ("pu", "speed", ("stroke", "event", "hold")),
    "nonlinearity": ("pu", "speed", ("stroke", "event", "hold")),
}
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
                    if v not in ("initial", "final"):
                        raise ScenarioError(f"{at}: '{key}' must be a number, 'initial' or 'final', got {v!r}")
                else:
                    v = _num(raw, key, at)
            elif key == "direction":
                if v not in ("both", "up", "down"):
                    raise ScenarioError(f"{at}: direction must be both, up or down, got {v!r}")
            elif key == "relative":
                if not isinstance(v, bool):
                    raise ScenarioError(f"{at}: 'relative' must be true or false")
            elif key in ("droop_signal", "stroke", "event"):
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
                if key in ("band", "band_rel", "threshold", "hold", "final_span", "hysteresis") and v < 0:
                    raise ScenarioError(f"{at}: '{key}' must be >= 0")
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
        if metric in STATIC_METRICS:
            ev = opts.get("event", "grid_freq")
            n = sum(1 for e in scenario.events if e.action == ev and t0 <= e.t <= t1)
            if n < 3:
                raise ScenarioError(f"{at}: a static characteristic needs >= 3 '{ev}' events within {t0}..{t1} s, found {n}")
        out.append(Criterion(name=name, metric=metric, signal=signal, t0=t0, t1=t1, max=hi, min=lo, unit=unit,
                             source=source, options=opts, windows=tuple(windows), combine=combine, line=line))
    return out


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
    t = trace["t"]
    ev = crit.options.get("event", "grid_freq")
    times = [e.tick * scenario.period for e in scenario.events if e.action == ev and crit.t0 <= e.t <= crit.t1]
    edges = np.array(times + [crit.t1])
    hold = crit.options.get("hold", 5.0)
    x = M.plateau_means(t, _col(trace, crit.signal, crit), edges, hold)
    y = M.plateau_means(t, _col(trace, crit.options.get("stroke", "gate"), crit), edges, hold)
    return x, y


def _evaluate_window(crit: Criterion, scenario: Scenario, trace: dict[str, np.ndarray], t0: float, t1: float) -> float:
    t = trace["t"]
    o = crit.options
    span = o.get("final_span", 5.0)
    m = crit.metric
    if m in STATIC_METRICS:
        x, y = static_levels(crit, scenario, trace)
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
        if "bit" in o:
            fw = (fw.astype(np.int64) >> int(o["bit"])) & 1
        return M.flag_delay(tw, fw, t0)
    tw, yw = M.window(t, y, -math.inf, t1)
    initial = _ref(o.get("initial", "initial"), t, y, t0, t1, span)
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


def evaluate(crit: Criterion, scenario: Scenario, trace: dict[str, np.ndarray]) -> dict[str, Any]:
    """Judge one criterion on a trace: {name, value, limit, unit, passed, ...}."""
    per_window: list[float] = []
    if crit.windows:
        per_window = [_evaluate_window(crit, scenario, trace, a, b) for a, b in crit.windows]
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
        value = _evaluate_window(crit, scenario, trace, crit.t0, crit.t1)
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
    if not finite:
        out["note"] = "never reached (infinite)" if value == math.inf or math.isinf(value) else "no samples in the window"
    if binary:
        out["note"] = "on/off state: no margin"
    if per_window:
        out["values"] = [v * scale if math.isfinite(v) else None for v in per_window]
    return out


def judge(criteria: list[Criterion], scenario: Scenario, trace: dict[str, np.ndarray]) -> dict[str, Any]:
    """All criteria -> metrics.json content with the overall verdict."""
    results = []
    errors = []
    for c in criteria:
        try:
            results.append(evaluate(c, scenario, trace))
        except (TraceError, ValueError, ArithmeticError) as exc:   # an error row, never a crash
            errors.append(str(exc) if not isinstance(exc, ArithmeticError) else f"criterion {c.name!r}: {exc}")
            results.append({"name": c.name, "metric": c.metric, "value": None, "limit": c.max if c.max is not None else c.min,
                            "unit": c.unit, "passed": False, "error": str(exc), "source": c.source})
    if errors:
        verdict, reason = "error", "; ".join(errors)
    elif not results:
        verdict, reason = "error", "the scenario has no criteria"
    else:
        verdict = "pass" if all(r["passed"] for r in results) else "fail"
        reason = "" if verdict == "pass" else "failed: " + ", ".join(r["name"] for r in results if not r["passed"])
    return {"scenario": scenario.name, "verdict": verdict, "reason": reason, "criteria": results}
