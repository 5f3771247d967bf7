"""The firmware's parameter table: the ONE declarative list of every tunable.

Everything else derives from :data:`PARAMS`: the MAVLink parameter protocol
(index = position in the list, names <= 16 chars, MAV_PARAM_TYPE from the
type), the ``.parm`` defaults files, the EEPROM records, the generated
reference ``docs/PARAMETERS.md`` and the mapping onto ``GovernorConfig``
(``field`` / ``index`` of each entry, see :mod:`governor_fw.params.mapping`).

Types: ``FLOAT`` (float32, MAV_PARAM_TYPE_REAL32), ``INT`` (int32,
MAV_PARAM_TYPE_INT32) and ``ENUM`` (int32 with named values,
MAV_PARAM_TYPE_INT32).  Values travel as float32 (ints C-cast, the ArduPilot
convention), so int ranges stay within +-2^24 where float32 is exact.

Tables (adaptive gain table, Kaplan cam) are indexed parameters
(``ADT_KP_H2P3`` = Kp at head point 2, power point 3) so that a ground
station tunes them like any other value and they live in the same EEPROM.
"""

from __future__ import annotations

import math
import struct

__all__ = [
    "FLOAT", "INT", "ENUM", "ParamDef", "PARAMS", "INDEX", "COUNT",
    "TABLE_VERSION", "ADT_HEADS", "ADT_POWERS", "CAM_GATES", "CAM_HEADS",
    "ALGORITHMS", "find", "f32", "CONSTRAINTS",
]

FLOAT = "float32"
INT = "int32"
ENUM = "enum"

NAME_MAX = 16          # MAVLink param_id is char[16]
INT_LIMIT = 1 << 24    # float32 is exact for |int| <= 2^24

# bumped when a name is renamed or its meaning changes (EEPROM header field)
TABLE_VERSION = 1

_F32 = struct.Struct("<f")
_F32_MAX = 3.4028234663852886e38


def f32(x: float) -> float:
    """Round a Python float to the nearest float32 (what MAVLink carries)."""
    return _F32.unpack(_F32.pack(x))[0]


class ParamDef:
    """One parameter: name, type, default, limits, unit, description.

    ``field`` names the GovernorConfig attribute (or a link/kernel setting,
    see ``target``), ``index`` the (i, j) cell when the field is a table.
    """

    __slots__ = ("name", "ptype", "default", "min", "max", "unit", "description",
                 "field", "index", "target", "options", "group")

    def __init__(self, name: str, ptype: str, default: float, lo: float, hi: float,
                 unit: str, description: str, field: str | None, *, target: str = "governor",
                 index: tuple[int, ...] | None = None, options: dict[int, str] | None = None,
                 group: str = "") -> None:
        if not (0 < len(name) <= NAME_MAX) or not name.isascii() or name != name.upper():
            raise ValueError(f"parameter name {name!r}: 1..{NAME_MAX} upper-case ASCII characters")
        self.name = name
        self.ptype = ptype
        if ptype == FLOAT:
            self.default, self.min, self.max = f32(default), f32(lo), f32(hi)
        else:
            self.default, self.min, self.max = int(default), int(lo), int(hi)
            if not (-INT_LIMIT <= self.min <= self.max <= INT_LIMIT):
                raise ValueError(f"{name}: int range must stay within +-2^24")
        if not (self.min <= self.default <= self.max):
            raise ValueError(f"{name}: default {default} outside [{lo}, {hi}]")
        if options is not None and self.default not in options:
            raise ValueError(f"{name}: default {default} is not one of {options}")
        self.unit = unit
        self.description = description
        self.field = field
        self.index = index
        self.target = target
        self.options = options
        self.group = group

    def check(self, value: float) -> tuple[float | int | None, str]:
        """Validate a candidate value: (converted value, "") or (None, reason)."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return None, f"{self.name}: not a number"
        value = float(value)
        if not math.isfinite(value):
            return None, f"{self.name}: value must be finite"
        if self.ptype == FLOAT:
            if abs(value) > _F32_MAX:
                return None, f"{self.name}: {value:g} outside {self.min:g}..{self.max:g}"
            v = f32(value)
        else:
            if value != math.floor(value):
                return None, f"{self.name}: {value:g} is not an integer"
            v = int(value)
        if v < self.min or v > self.max:
            return None, f"{self.name}: {value:g} outside {self.min:g}..{self.max:g}"
        if self.options is not None and v not in self.options:
            return None, f"{self.name}: {v} is not one of {sorted(self.options)}"
        return v, ""


def _f(name, default, lo, hi, unit, description, field, **kw) -> ParamDef:
    return ParamDef(name, FLOAT, default, lo, hi, unit, description, field, **kw)


def _i(name, default, lo, hi, unit, description, field, **kw) -> ParamDef:
    return ParamDef(name, INT, default, lo, hi, unit, description, field, **kw)


def _e(name, default, options: dict[int, str], description, field, **kw) -> ParamDef:
    return ParamDef(name, ENUM, default, min(options), max(options), "", description, field,
                    options=options, **kw)


ALGORITHMS = {0: "POSITIONAL", 1: "INCREMENTAL", 2: "PSEUDO_INCR", 3: "ANALOG_EQUIV"}
OFF_ON = {0: "OFF", 1: "ON"}

# adaptive gain table grid (head x power) and Kaplan cam grid (gate x head)
ADT_HEADS = (0.8, 1.0, 1.2)
ADT_POWERS = (0.2, 0.6, 1.0)
CAM_GATES = (0.0, 0.25, 0.5, 0.75, 1.0)
CAM_HEADS = (0.8, 1.0, 1.2)

_GC_KP, _GC_TI, _GC_TD = 1.5, 4.0, 0.3


def _adaptive() -> list[ParamDef]:
    out = [_e("ADT_ENABLE", 0, OFF_ON, "Adaptive gain table: grid-connected PID gains interpolated "
              "(bilinear, clamped) over head x power; replaces PID_GC_* when ON", "adaptive_enable",
              group="Adaptive gain table")]
    for i, h in enumerate(ADT_HEADS):
        out.append(_f(f"ADT_HEAD_{i + 1}", h, 0.0, 2.0, "pu", f"Adaptive table head breakpoint {i + 1} "
                      "(strictly increasing)", "adaptive_heads", index=(i,), group="Adaptive gain table"))
    for j, p in enumerate(ADT_POWERS):
        out.append(_f(f"ADT_PWR_{j + 1}", p, 0.0, 1.5, "pu", f"Adaptive table power breakpoint {j + 1} "
                      "(strictly increasing)", "adaptive_powers", index=(j,), group="Adaptive gain table"))
    for key, default, lo, hi, unit, what in (
            ("KP", _GC_KP, 0.0, 50.0, "", "proportional gain Kp"),
            ("KI", _GC_KP / _GC_TI, 0.0, 50.0, "1/s", "integral gain Ki = Kp/T_I"),
            ("KD", _GC_KP * _GC_TD, 0.0, 50.0, "s", "derivative gain Kd = Kp*T_D")):
        for i in range(len(ADT_HEADS)):
            for j in range(len(ADT_POWERS)):
                out.append(_f(f"ADT_{key}_H{i + 1}P{j + 1}", default, lo, hi, unit,
                              f"Adaptive table {what} at head point {i + 1}, power point {j + 1}",
                              f"adaptive_{key.lower()}", index=(i, j), group="Adaptive gain table"))
    return out


def _cam() -> list[ParamDef]:
    g = "Kaplan cam"
    out = [_e("CAM_ENABLE", 0, OFF_ON, "Kaplan cam: blade command = f(gate, head) when ON; "
              "OFF (Francis unit): blade command held at 0", "cam_enable", group=g)]
    for i, v in enumerate(CAM_GATES):
        out.append(_f(f"CAM_GATE_{i + 1}", v, 0.0, 1.0, "pu", f"Cam gate-stroke breakpoint {i + 1} "
                      "(strictly increasing)", "cam_gates", index=(i,), group=g))
    for j, v in enumerate(CAM_HEADS):
        out.append(_f(f"CAM_HEAD_{j + 1}", v, 0.0, 2.0, "pu", f"Cam head breakpoint {j + 1} "
                      "(strictly increasing)", "cam_heads", index=(j,), group=g))
    for i, gv in enumerate(CAM_GATES):
        for j, hv in enumerate(CAM_HEADS):
            # on-cam default: blade follows gate, a little more open at low head
            b = min(1.0, max(0.0, gv * (1.0 + 0.5 * (1.0 - hv))))
            out.append(_f(f"CAM_BL_G{i + 1}H{j + 1}", round(b, 4), 0.0, 1.0, "pu",
                          f"Cam blade stroke at gate point {i + 1}, head point {j + 1}",
                          "cam_blade", index=(i, j), group=g))
    return out


def _scaling() -> list[ParamDef]:
    g = "I/O scaling"
    out = []
    for chan, lo_pu, hi_pu, what in (("GATE", 0.0, 1.0, "guide-vane stroke"),
                                     ("BLADE", 0.0, 1.0, "runner-blade stroke"),
                                     ("POWER", 0.0, 1.25, "active power"),
                                     ("HEAD", 0.0, 1.5, "head")):
        key = chan.lower()
        out.append(_f(f"AI_{chan}_4MA", lo_pu, -5.0, 5.0, "pu", f"A/D input {what}: value at 4 mA",
                      f"ai_{key}_4ma", target="hal", group=g))
        out.append(_f(f"AI_{chan}_20MA", hi_pu, -5.0, 5.0, "pu", f"A/D input {what}: value at 20 mA",
                      f"ai_{key}_20ma", target="hal", group=g))
    for chan, what in (("GATE", "guide-vane stroke command"), ("BLADE", "runner-blade stroke command")):
        key = chan.lower()
        out.append(_f(f"AO_{chan}_4MA", 0.0, -5.0, 5.0, "pu", f"D/A output {what}: value at 4 mA",
                      f"ao_{key}_4ma", target="hal", group=g))
        out.append(_f(f"AO_{chan}_20MA", 1.0, -5.0, 5.0, "pu", f"D/A output {what}: value at 20 mA",
                      f"ao_{key}_20ma", target="hal", group=g))
    out.append(_i("FCAP_CLK_HZ", 10_000_000, 1_000_000, 16_000_000, "Hz",
                  "Frequency-capture counter clock (counts per second gated by one signal period)",
                  "fcap_clock_hz", target="hal", group=g))
    out.append(_f("FREQ_RATED", 50.0, 10.0, 100.0, "Hz", "Rated electrical frequency (1.0 pu)",
                  "rated_frequency_hz", target="hal", group=g))
    return out


def _build() -> tuple[ParamDef, ...]:
    ga, gn, gg, gd, gl, gs, gt, gm = ("Algorithm", "No-load gains", "Grid-connected gains", "Droop and dead bands",
                                      "Limits", "Set points and synchronization", "Timeouts", "Telemetry")
    p: list[ParamDef] = [
        _e("GOV_ALGO", 1, ALGORITHMS, "Regulation algorithm: positional Y0(k), incremental dY0(k) with "
           "accumulator, pseudo-incremental Y0(k)-Y(k), or analog-equivalent (b_t/T_d/T_n) structure",
           "algorithm", group=ga),
        # -- PID forms (positional / incremental / pseudo-incremental) ----------
        _f("PID_NL_KP", 2.0, 0.0, 50.0, "", "No-load (speed control, breaker open) proportional gain Kp",
           "no_load_kp", group=gn),
        _f("PID_NL_TI", 5.0, 0.05, 1000.0, "s", "No-load integral time T_I (KI = Kp T / (2 T_I))",
           "no_load_ti", group=gn),
        _f("PID_NL_TD", 0.5, 0.0, 20.0, "s", "No-load derivative time T_D (KD = Kp T_D / T)",
           "no_load_td", group=gn),
        # -- analog-equivalent form --------------------------------------------
        _f("ANA_NL_BT", 0.4, 0.01, 2.0, "pu", "No-load temporary droop b_t (analog-equivalent form)",
           "no_load_temporary_droop", group=gn),
        _f("ANA_NL_TDASH", 5.0, 0.1, 60.0, "s", "No-load dashpot time T_d (analog-equivalent form)",
           "no_load_dashpot_time", group=gn),
        _f("ANA_NL_TN", 0.5, 0.0, 10.0, "s", "No-load derivative (acceleration) time T_n "
           "(analog-equivalent form)", "no_load_derivative_time", group=gn),
        _f("PID_GC_KP", _GC_KP, 0.0, 50.0, "", "Grid-connected proportional gain Kp",
           "grid_kp", group=gg),
        _f("PID_GC_TI", _GC_TI, 0.05, 1000.0, "s", "Grid-connected integral time T_I", "grid_ti", group=gg),
        _f("PID_GC_TD", _GC_TD, 0.0, 20.0, "s", "Grid-connected derivative time T_D", "grid_td", group=gg),
        _f("ANA_GC_BT", 0.6, 0.01, 2.0, "pu", "Grid-connected temporary droop b_t",
           "grid_temporary_droop", group=gg),
        _f("ANA_GC_TDASH", 4.0, 0.1, 60.0, "s", "Grid-connected dashpot time T_d", "grid_dashpot_time", group=gg),
        _f("ANA_GC_TN", 0.0, 0.0, 10.0, "s", "Grid-connected derivative time T_n",
           "grid_derivative_time", group=gg),
        _f("ANA_SERVO_T", 0.1, 0.0, 5.0, "s", "Analog-equivalent structure: servo (main servomotor) time "
           "constant T_y", "servo_time", group=ga),
        # -- droop, dead bands ---------------------------------------------------
        _f("GOV_BP", 0.04, 0.0, 0.2, "pu", "Permanent droop b_p on the stroke (opening control): "
           "e = [X0 - X] + b_p [Yc - Y]", "permanent_droop", group=gd),
        _f("GOV_EP", 0.04, 0.0, 0.2, "pu", "Power droop e_p (power control): e = [X0 - X] + e_p [Pc - P]",
           "power_droop", group=gd),
        _f("FDB_WIDTH", 0.0002, 0.0, 0.02, "pu", "Frequency measurement dead band: |X - X0| <= width "
           "reads as X0", "frequency_dead_band", group=gd),
        _f("ADB_WIDTH", 0.0, 0.0, 0.02, "pu", "Artificial dead band on the frequency error in grid "
           "operation (e' = e -/+ width outside the band)", "artificial_dead_band", group=gd),
        # -- limits -------------------------------------------------------------
        _f("OPEN_LIMIT", 1.0, 0.0, 1.0, "pu", "Opening limit: upper bound on the gate command",
           "opening_limit", group=gl),
        _f("OPEN_LIM_RATE", 0.05, 0.001, 10.0, "pu/s", "Rate at which the opening limit follows a new value",
           "opening_limit_rate", group=gl),
        _f("START_OPEN", 0.25, 0.0, 1.0, "pu", "Start opening: gate command during start-up acceleration",
           "start_opening", group=gl),
        _f("GATE_MIN", 0.0, 0.0, 1.0, "pu", "Gate command lower limit", "gate_min", group=gl),
        _f("GATE_MAX", 1.0, 0.0, 1.0, "pu", "Gate command upper limit", "gate_max", group=gl),
        _f("GATE_T_OPEN", 20.0, 0.5, 300.0, "s", "Gate opening time (full stroke): opening rate limit "
           "1/T pu/s", "gate_opening_time", group=gl),
        _f("GATE_T_CLOSE", 10.0, 0.5, 300.0, "s", "Gate closing time (full stroke): closing rate limit "
           "1/T pu/s", "gate_closing_time", group=gl),
        _f("BLADE_T_OPEN", 30.0, 0.5, 300.0, "s", "Runner-blade opening time (full stroke)",
           "blade_opening_time", group=gl),
        _f("BLADE_T_CLOSE", 30.0, 0.5, 300.0, "s", "Runner-blade closing time (full stroke)",
           "blade_closing_time", group=gl),
        _f("OVSPD_TRIP", 1.15, 1.02, 1.6, "pu", "Overspeed trip: emergency shutdown above this speed",
           "overspeed_trip", group=gl),
        _f("SPD_RLY_HI", 0.95, 0.5, 1.0, "pu", "Speed relay n > 95 %: threshold", "speed_relay_high", group=gl),
        _f("SPD_RLY_LO", 0.05, 0.0, 0.5, "pu", "Speed relay n < 5 %: threshold", "speed_relay_low", group=gl),
        # -- set points, tracking, sync ----------------------------------------
        _f("PSP_RAMP", 0.01, 0.0001, 1.0, "pu/s", "Power set point ramp rate Pc", "power_setpoint_rate", group=gs),
        _f("FSP_RAMP", 0.002, 0.0001, 1.0, "pu/s", "Frequency set point ramp rate X0", "freq_setpoint_rate",
           group=gs),
        _e("FTRK_ENABLE", 1, OFF_ON, "Frequency tracking at no load: X0 follows the grid frequency for "
           "synchronization", "freq_tracking", group=gs),
        _f("SYNC_WINDOW", 0.002, 0.0001, 0.02, "pu", "Synchronization window: sync permit when "
           "|n - f_grid| <= window", "sync_window", group=gs),
        # -- timeouts (kernel / hal) --------------------------------------------
        _f("IN_WINDOW_MS", 10.0, 0.1, 1000.0, "ms", "Input window: wall time the control task waits for "
           "the input frames of tick k after SYNC (realtime mode)", "input_window_ms", target="kernel", group=gt),
        _i("IN_MISS_MAX", 3, 1, 1000, "ticks", "Consecutive incomplete input sets before an input fault",
           "input_miss_max", target="kernel", group=gt),
        _f("PEER_HB_MS", 1500.0, 50.0, 60000.0, "ms", "I/O node heartbeat timeout", "peer_heartbeat_ms",
           target="kernel", group=gt),
        # -- telemetry (MAVLink link) -------------------------------------------
        _f("TLM_RATE_HZ", 10.0, 0.0, 50.0, "Hz", "Telemetry rate (NAMED_VALUE_FLOAT / DEBUG_FLOAT_ARRAY); "
           "0 = off", "rate_hz", target="link", group=gm),
        _e("TLM_FORMAT", 2, {0: "NAMED_VALUE", 1: "DEBUG_ARRAY", 2: "BOTH"}, "Telemetry messages: "
           "NAMED_VALUE_FLOAT per signal, one DEBUG_FLOAT_ARRAY, or both", "format", target="link", group=gm),
        _i("MAV_SYSID", 1, 1, 255, "", "MAVLink system id of the governor", "sysid", target="link", group=gm),
        _i("MAV_GCS_SYSID", 255, 0, 255, "", "Ground station system id accepted for PARAM_SET / "
           "COMMAND_LONG (0 = any)", "gcs_sysid", target="link", group=gm),
        _f("PARAM_SAVE_S", 1.0, 0.0, 60.0, "s", "EEPROM write debounce: save when no parameter changed "
           "for this long", "save_debounce", target="params", group=gm),
    ]
    p += _scaling()
    p += _adaptive()
    p += _cam()
    return tuple(p)


PARAMS: tuple[ParamDef, ...] = _build()
INDEX: dict[str, int] = {d.name: i for i, d in enumerate(PARAMS)}
COUNT = len(PARAMS)

if len(INDEX) != COUNT:  # pragma: no cover - table sanity at import
    raise RuntimeError("duplicate parameter names in the table")


def find(name: str) -> ParamDef | None:
    i = INDEX.get(name)
    return None if i is None else PARAMS[i]


def _increasing(names):
    def check(v):
        xs = [v[n] for n in names]
        return all(a < b for a, b in zip(xs, xs[1:]))
    return check


# cross-parameter rules: (names involved, predicate over a name->value map, message)
CONSTRAINTS: tuple[tuple[tuple[str, ...], object, str], ...] = (
    (("GATE_MIN", "GATE_MAX"), lambda v: v["GATE_MIN"] < v["GATE_MAX"], "GATE_MIN must be < GATE_MAX"),
    (("AI_GATE_4MA", "AI_GATE_20MA"), lambda v: v["AI_GATE_4MA"] != v["AI_GATE_20MA"], "AI_GATE span is zero"),
    (("AI_BLADE_4MA", "AI_BLADE_20MA"), lambda v: v["AI_BLADE_4MA"] != v["AI_BLADE_20MA"], "AI_BLADE span is zero"),
    (("AI_POWER_4MA", "AI_POWER_20MA"), lambda v: v["AI_POWER_4MA"] != v["AI_POWER_20MA"], "AI_POWER span is zero"),
    (("AI_HEAD_4MA", "AI_HEAD_20MA"), lambda v: v["AI_HEAD_4MA"] != v["AI_HEAD_20MA"], "AI_HEAD span is zero"),
    (("AO_GATE_4MA", "AO_GATE_20MA"), lambda v: v["AO_GATE_4MA"] != v["AO_GATE_20MA"], "AO_GATE span is zero"),
    (("AO_BLADE_4MA", "AO_BLADE_20MA"), lambda v: v["AO_BLADE_4MA"] != v["AO_BLADE_20MA"], "AO_BLADE span is zero"),
    (("SPD_RLY_LO", "SPD_RLY_HI"), lambda v: v["SPD_RLY_LO"] < v["SPD_RLY_HI"], "SPD_RLY_LO must be < SPD_RLY_HI"),
) + tuple(
    (names, _increasing(names), f"{names[0][:-2]}_* breakpoints must be strictly increasing")
    for names in (tuple(f"ADT_HEAD_{i + 1}" for i in range(len(ADT_HEADS))),
                  tuple(f"ADT_PWR_{i + 1}" for i in range(len(ADT_POWERS))),
                  tuple(f"CAM_GATE_{i + 1}" for i in range(len(CAM_GATES))),
                  tuple(f"CAM_HEAD_{i + 1}" for i in range(len(CAM_HEADS))))
)
