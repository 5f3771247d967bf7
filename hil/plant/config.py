"""Plant files: TOML loader and validator.

A plant file describes one hydro unit (turbine, penstock, servomotors,
generator and grid, transducers). Every problem -- unreadable file, TOML
syntax, missing, unknown, non-numeric, non-finite or physically impossible
parameter -- is a `PlantConfigError` (a `ValueError`) whose message names the
file and the dotted key, raised by `load_plant` before anything runs.

The schema (section -> key -> rule) is the table `SCHEMA` below; the meaning
and units of every key are documented in hil/plant/README.md and in the
comments of configs/plants/*.toml.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


class PlantConfigError(ValueError):
    """A plant file that cannot be used; the message names the file and the key."""


class PlantDomainError(ArithmeticError):
    """The simulated state left the model's domain (e.g. negative head).

    Attributes: `t` (s, simulated time), `variable` (name), `value`.
    """

    def __init__(self, t: float, variable: str, value: float, detail: str = ""):
        self.t = t
        self.variable = variable
        self.value = value
        msg = f"t = {t:.6f} s: {variable} = {value:.6g} left the model's domain"
        if detail:
            msg += f" ({detail})"
        super().__init__(msg)


# A rule: (kind, required, default, check, text of the check).
# kind: "float", "int", "bool", "str", "floats" (list of numbers), "table" (list of lists).
def _pos(v): return v > 0
def _nonneg(v): return v >= 0
def _frac(v): return 0 <= v <= 1
def _any(v): return True


F = "float"
R = True   # required
O = False  # optional

# Section "servo" (guide vanes) and "blade_servo" share this rule set.
_SERVO = {
    "T_p": (F, O, 0.0, _nonneg, ">= 0 s"),            # electro-hydraulic converter / pilot valve lag
    "T_y": (F, R, None, _nonneg, ">= 0 s"),           # main servomotor time constant
    "opening_time": (F, O, 0.0, _nonneg, ">= 0 s (0 = no rate limit)"),   # full-stroke opening time
    "closing_time": (F, O, 0.0, _nonneg, ">= 0 s (0 = no rate limit)"),   # full-stroke closing time
    "dead_zone": (F, O, 0.0, lambda v: 0 <= v < 0.5, "in [0, 0.5) pu"),
    "stroke_min": (F, O, 0.0, _frac, "in [0, 1] pu"),
    "stroke_max": (F, O, 1.0, _frac, "in [0, 1] pu"),
}

_CHANNEL = {
    "range": ("floats2", R, None, None, "[pu at 4 mA, pu at 20 mA], distinct"),
    "resolution": (F, O, 0.0, _nonneg, ">= 0 pu"),
    "offset": (F, O, 0.0, _any, "finite pu"),
    "noise_std": (F, O, 0.0, _nonneg, ">= 0 pu"),
}
_FREQ_CHANNEL = {
    "resolution": (F, O, 0.0, _nonneg, ">= 0 pu"),
    "offset": (F, O, 0.0, _any, "finite pu"),
    "noise_std": (F, O, 0.0, _nonneg, ">= 0 pu"),
}

SCHEMA: dict[str, dict[str, tuple]] = {
    "plant": {
        "name": ("str", R, None, None, ""),
        "model": ("str", R, None, lambda v: v in ("linear", "nonlinear"), "'linear' or 'nonlinear'"),
        "description": ("str", O, "", None, ""),
    },
    "linear": {  # seed 001: m_t = e_y y + e_x x + e_h h, q = e_qy y + e_qx x + e_qh h
        "e_y": (F, R, None, _any, "finite"),
        "e_x": (F, R, None, _any, "finite"),
        "e_h": (F, R, None, _any, "finite"),
        "e_qy": (F, R, None, _any, "finite"),
        "e_qx": (F, R, None, _any, "finite"),
        "e_qh": (F, R, None, _pos, "> 0 (e_qh = 0 makes the rigid column improper)"),
        "gate0": (F, O, 0.8, _frac, "in [0, 1] pu"),
        "torque0": (F, O, 0.8, _any, "finite pu"),
        "flow0": (F, O, 0.8, _any, "finite pu"),
    },
    "turbine": {  # IEEE 1992 / HYGOV: q = g sqrt(h), P = A_t h (q - q_NL) - D g dn
        "gate_full_load": (F, R, None, lambda v: 0 < v <= 1, "in (0, 1] pu"),
        "gate_no_load": (F, R, None, lambda v: 0 <= v < 1, "in [0, 1) pu"),
        "damping": (F, O, 0.5, _nonneg, ">= 0 pu"),
        "torque_speed_floor": (F, O, 0.3, lambda v: 0 < v <= 1, "in (0, 1] pu"),
    },
    "penstock": {
        "type": ("str", R, None, lambda v: v in ("rigid", "elastic"), "'rigid' or 'elastic'"),
        "T_w": (F, O, None, _pos, "> 0 s"),
        "T_e": (F, O, None, _pos, "> 0 s"),
        "Z_p": (F, O, None, _pos, "> 0 pu"),
        "head_loss": (F, O, 0.0, lambda v: 0 <= v < 0.5, "in [0, 0.5) pu at q = 1"),
        # h_0: the operating (reservoir - tailwater) head; the turbine's A_t and q_NL stay at rated head
        "static_head": (F, O, 1.0, lambda v: 0 < v <= 2.0, "in (0, 2] pu of rated head (nonlinear model only)"),
        # H_r in m: what the judge looks limits up by (hil/bench/limits.py); the models are per-unit
        "rated_head_m": (F, O, None, _pos, "> 0 m, the rated head H_r"),
    },
    "unit": {
        "T_a": (F, R, None, _pos, "> 0 s"),
        "e_g": (F, O, 0.0, _any, "finite pu"),
        "rated_speed_rpm": (F, O, 300.0, _pos, "> 0 rpm"),
    },
    "servo": _SERVO,
    "blade_servo": _SERVO,
    "kaplan": {
        "efficiency_loss": (F, R, None, _nonneg, ">= 0 (eta = 1 - k (blade - cam)^2)"),
        "cam_gate": ("floats", R, None, None, "increasing pu"),
        "cam_head": ("floats", R, None, None, "increasing pu"),
        "cam_blade": ("table", R, None, None, "one row per head, one column per gate, pu in [0, 1]"),
    },
    "grid": {
        "rated_frequency_hz": (F, O, 50.0, _pos, "> 0 Hz"),
    },
    "solver": {
        "max_substep": (F, O, 0.01, _pos, "> 0 s"),
    },
    "io": {
        "seed": ("int", O, 0, lambda v: v >= 0, ">= 0"),
        "counter_clock_hz": (F, O, 10e6, _pos, "> 0 Hz"),
    },
    "io.gate": _CHANNEL,
    "io.blade": _CHANNEL,
    "io.power": _CHANNEL,
    "io.head": _CHANNEL,
    "io.unit_freq": {**_FREQ_CHANNEL,
                     "pulses_per_revolution": ("int", R, None, lambda v: v > 0, "> 0")},
    "io.grid_freq": {**_FREQ_CHANNEL,
                     "pulses_per_cycle": ("int", O, 1, lambda v: v > 0, "> 0")},
}

REQUIRED_SECTIONS = {
    "linear": ("plant", "linear", "penstock", "unit", "servo", "io"),
    "nonlinear": ("plant", "turbine", "penstock", "unit", "servo", "io"),
}


@dataclass
class PlantConfig:
    """The validated content of a plant file (plain dicts of floats)."""

    path: str
    name: str
    model: str
    sections: dict[str, dict[str, Any]] = field(default_factory=dict)

    def get(self, section: str) -> dict[str, Any] | None:
        return self.sections.get(section)


def _err(path, key, msg):
    return PlantConfigError(f"{path}: {key}: {msg}")


def _number(path, key, v, kind):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _err(path, key, f"expected a number, got {v!r}")
    if not math.isfinite(v):
        raise _err(path, key, f"must be finite, got {v!r}")
    if kind == "int":
        if not isinstance(v, int):
            raise _err(path, key, f"expected an integer, got {v!r}")
        return int(v)
    return float(v)


def _read_section(path, name, raw, rules):
    if not isinstance(raw, dict):
        raise _err(path, f"[{name}]", "must be a table")
    out: dict[str, Any] = {}
    nested = {k for k in raw if isinstance(raw[k], dict) and f"{name}.{k}" in SCHEMA}
    unknown = set(raw) - set(rules) - nested
    if unknown:
        raise _err(path, f"{name}.{sorted(unknown)[0]}", f"unknown key (known: {', '.join(sorted(rules))})")
    for key, (kind, required, default, check, text) in rules.items():
        dotted = f"{name}.{key}"
        if key not in raw:
            if required:
                raise _err(path, dotted, "missing")
            out[key] = default
            continue
        v = raw[key]
        if kind == "str":
            if not isinstance(v, str):
                raise _err(path, dotted, f"expected a string, got {v!r}")
        elif kind == "bool":
            if not isinstance(v, bool):
                raise _err(path, dotted, f"expected true/false, got {v!r}")
        elif kind in ("float", "int"):
            v = _number(path, dotted, v, kind)
        elif kind in ("floats", "floats2"):
            if not isinstance(v, list) or not v:
                raise _err(path, dotted, f"expected a list of numbers, got {v!r}")
            v = [_number(path, f"{dotted}[{i}]", e, "float") for i, e in enumerate(v)]
            if kind == "floats2" and (len(v) != 2 or v[0] == v[1]):
                raise _err(path, dotted, f"expected {text}, got {v!r}")
        elif kind == "table":
            if not isinstance(v, list) or not v or not all(isinstance(r, list) for r in v):
                raise _err(path, dotted, f"expected a list of rows, got {v!r}")
            v = [[_number(path, f"{dotted}[{i}][{j}]", e, "float") for j, e in enumerate(r)] for i, r in enumerate(v)]
        if check is not None and not check(v):
            raise _err(path, dotted, f"must be {text}, got {v!r}")
        out[key] = v
    return out


def _increasing(seq):
    return all(b > a for a, b in zip(seq, seq[1:]))


def load_config(path: str | Path) -> PlantConfig:
    """Read and validate a plant file. Raises PlantConfigError."""
    p = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise PlantConfigError(f"{p}: the plant file is not UTF-8 text (byte {exc.start})") from exc
    except OSError as exc:
        raise PlantConfigError(f"{p}: cannot read plant file: {exc.strerror or exc}") from exc
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise PlantConfigError(f"{p}: TOML syntax error: {exc}") from exc
    return config_from_dict(doc, p)


def config_from_dict(doc: dict, path: str = "<dict>") -> PlantConfig:
    """Validate an already-parsed plant document (same rules as a file)."""
    if "plant" not in doc:
        raise _err(path, "[plant]", "missing")
    head = _read_section(path, "plant", doc["plant"], SCHEMA["plant"])
    model = head["model"]
    allowed_top = {"plant", "linear", "turbine", "penstock", "unit", "servo", "blade_servo",
                   "kaplan", "grid", "solver", "io"}
    for top in doc:
        if top not in allowed_top:
            raise _err(path, f"[{top}]", f"unknown section (known: {', '.join(sorted(allowed_top))})")
    if model == "linear":
        for bad in ("turbine", "kaplan", "blade_servo"):
            if bad in doc:
                raise _err(path, f"[{bad}]", "not used by model = 'linear' (remove it)")
    else:
        if "linear" in doc:
            raise _err(path, "[linear]", "not used by model = 'nonlinear' (remove it)")
    for req in REQUIRED_SECTIONS[model]:
        if req not in doc:
            raise _err(path, f"[{req}]", "missing")
    sections: dict[str, dict[str, Any]] = {"plant": head}
    for name in ("linear", "turbine", "penstock", "unit", "servo", "blade_servo", "kaplan", "grid", "solver", "io"):
        if name in doc:
            sections[name] = _read_section(path, name, doc[name], SCHEMA[name])
        elif name in ("grid", "solver"):
            sections[name] = _read_section(path, name, {}, SCHEMA[name])
    io_raw = doc["io"]
    channels = ("gate", "power", "head", "unit_freq", "grid_freq") + (("blade",) if "kaplan" in doc else ())
    for ch in channels:
        if ch not in io_raw:
            raise _err(path, f"[io.{ch}]", "missing")
        sections[f"io.{ch}"] = _read_section(path, f"io.{ch}", io_raw[ch], SCHEMA[f"io.{ch}"])
    if "blade" in io_raw and "kaplan" not in doc:
        raise _err(path, "[io.blade]", "a blade transducer needs a [kaplan] section")
    if ("kaplan" in doc) != ("blade_servo" in doc):
        raise _err(path, "[blade_servo]" if "kaplan" in doc else "[kaplan]",
                   "[kaplan] and [blade_servo] go together")
    _physical_checks(path, model, sections)
    return PlantConfig(path=path, name=head["name"], model=model, sections=sections)


# Smallest time constants the plant integrates (nonlinear: fixed-step RK4 with sub-steps of at
# most tau/4, T_e/2 and the flow stiffness near closure, so smaller constants mean unbounded
# sub-steps per tick, i.e. a plant that hangs; linear: an exact discretization, but a unit with
# a mechanical starting time of microseconds has no physical meaning and overflows). Far below
# any hydro unit (T_a 2..15 s, T_w 0.5..4 s, servo lags 20 ms..1 s), so no real file meets them.
MIN_TAU_S = 1e-3            # servo / converter lags T_y, T_p (when not 0), travel time T_e
MIN_T_A_S = 0.1             # mechanical starting time
MIN_T_W_S = 0.05            # water starting time
MIN_SUBSTEP_S = 1e-4        # solver.max_substep (at most 200 sub-steps per 20 ms tick)


def _physical_checks(path, model, s):
    if s["unit"]["T_a"] < MIN_T_A_S:
        raise _err(path, "unit.T_a", f"must be >= {MIN_T_A_S:g} s (a hydro unit's mechanical starting time is "
                   f"2..15 s; below {MIN_T_A_S:g} s the speed equation cannot be integrated), got {s['unit']['T_a']:g}")
    if "solver" in s and s["solver"]["max_substep"] < MIN_SUBSTEP_S:
        raise _err(path, "solver.max_substep", f"must be >= {MIN_SUBSTEP_S:g} s (more sub-steps per tick would "
                   f"stall the plant), got {s['solver']['max_substep']:g}")
    for sv in ("servo", "blade_servo"):
        if sv not in s:
            continue
        for k in ("T_p", "T_y"):
            v = s[sv][k]
            if 0 < v < MIN_TAU_S:
                raise _err(path, f"{sv}.{k}", f"must be 0 or >= {MIN_TAU_S:g} s (the integrator takes sub-steps of "
                           f"{k}/4: a smaller lag would stall the plant), got {v:g}")
    for sv in ("servo", "blade_servo"):
        if sv not in s:
            continue
        c = s[sv]
        if c["stroke_min"] >= c["stroke_max"]:
            raise _err(path, f"{sv}.stroke_min", f"stroke limits reversed or empty: stroke_min = {c['stroke_min']} >= stroke_max = {c['stroke_max']}")
        if model == "nonlinear" and c["T_y"] <= 0:
            raise _err(path, f"{sv}.T_y", "must be > 0 s in the nonlinear model")
    pen = s["penstock"]
    if pen["type"] == "rigid":
        if pen["T_w"] is None:
            raise _err(path, "penstock.T_w", "missing (required for a rigid column)")
        for k in ("T_e", "Z_p"):
            if pen[k] is not None:
                raise _err(path, f"penstock.{k}", "only for type = 'elastic'")
    else:
        if model == "linear":
            raise _err(path, "penstock.type", "the linear model has a rigid column only; use model = 'nonlinear' for 'elastic'")
        if pen["T_e"] is None:
            raise _err(path, "penstock.T_e", "missing (required for an elastic penstock)")
        if (pen["T_w"] is None) == (pen["Z_p"] is None):
            raise _err(path, "penstock.Z_p", "give exactly one of T_w and Z_p (Z_p = T_w / T_e)")
        if pen["T_w"] is None:
            pen["T_w"] = pen["Z_p"] * pen["T_e"]
        else:
            pen["Z_p"] = pen["T_w"] / pen["T_e"]
        if pen["T_e"] < MIN_TAU_S:
            raise _err(path, "penstock.T_e", f"must be >= {MIN_TAU_S:g} s (sub-steps of T_e/2), got {pen['T_e']:g}")
    if pen["T_w"] is not None and pen["T_w"] < MIN_T_W_S:
        raise _err(path, "penstock.T_w", f"must be >= {MIN_T_W_S:g} s (water starting times are 0.5..4 s; the flow "
                   f"equation's stiffness near closure grows as 1/T_w), got {pen['T_w']:g}")
    if model == "linear":
        if pen["static_head"] != 1.0:
            raise _err(path, "penstock.static_head", "the linear model is linearized at its operating point; "
                       "a static head other than 1 needs model = 'nonlinear'")
        sv = s["servo"]
        nonlinear_servo = sv["opening_time"] > 0 or sv["closing_time"] > 0 or sv["dead_zone"] > 0
        if sv["T_p"] > 0 and nonlinear_servo:
            raise _err(path, "servo.T_p", "the linear model supports the converter lag T_p only with a linear servomotor (no rate limits, no dead zone)")
        if sv["T_y"] == 0 and (nonlinear_servo or sv["T_p"] > 0):
            raise _err(path, "servo.T_y", "T_y = 0 (ideal servomotor) allows no rate limit, dead zone or T_p")
        lin = s["linear"]
        if not (sv["stroke_min"] <= lin["gate0"] <= sv["stroke_max"]):
            raise _err(path, "linear.gate0", f"outside the stroke limits [{sv['stroke_min']}, {sv['stroke_max']}]")
    else:
        t = s["turbine"]
        if t["gate_no_load"] >= t["gate_full_load"]:
            raise _err(path, "turbine.gate_no_load", f"must be < turbine.gate_full_load = {t['gate_full_load']}, got {t['gate_no_load']}")
        sv = s["servo"]
        for k in ("gate_no_load", "gate_full_load"):
            if not (sv["stroke_min"] <= t[k] <= sv["stroke_max"]):
                raise _err(path, f"turbine.{k}", f"{t[k]} is outside the stroke limits [{sv['stroke_min']}, {sv['stroke_max']}]")
        if "kaplan" in s:
            k = s["kaplan"]
            if not _increasing(k["cam_gate"]) or len(k["cam_gate"]) < 2:
                raise _err(path, "kaplan.cam_gate", "must be >= 2 strictly increasing values")
            if not _increasing(k["cam_head"]) or len(k["cam_head"]) < 2:
                raise _err(path, "kaplan.cam_head", "must be >= 2 strictly increasing values")
            tab = k["cam_blade"]
            if len(tab) != len(k["cam_head"]) or any(len(r) != len(k["cam_gate"]) for r in tab):
                raise _err(path, "kaplan.cam_blade", f"must have {len(k['cam_head'])} rows (heads) of {len(k['cam_gate'])} values (gates)")
            if any(not (0 <= v <= 1) for r in tab for v in r):
                raise _err(path, "kaplan.cam_blade", "values must be in [0, 1] pu")
