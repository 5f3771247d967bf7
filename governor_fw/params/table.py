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
    "ALGORITHMS", "CONTROL_MODES", "find", "f32", "canon", "CONSTRAINTS", "Rule",
]

FLOAT = "float32"
INT = "int32"
ENUM = "enum"

NAME_MAX = 16          # MAVLink param_id is char[16]
INT_LIMIT = 1 << 24    # float32 is exact for |int| <= 2^24

# bumped when a name is renamed or its meaning changes (EEPROM header field)
TABLE_VERSION = 2    # 2: IN_MISS_MAX (ticks) became IN_MISS_S (s)

_F32 = struct.Struct("<f")
_F32_MAX = 3.4028234663852886e38


def f32(x: float) -> float:
    """Round a Python float to the nearest float32 (what MAVLink carries)."""
    return _F32.unpack(_F32.pack(x))[0]


def canon(x: float) -> float:
    """The value a float parameter holds: the shortest decimal of float32(x), as a double.

    A float parameter is float32 on the wire and in the EEPROM; the firmware
    uses the decimal that float32 denotes (0.04 stays the double 0.04), so a
    value survives PARAM_SET / PARAM_VALUE / EEPROM / .parm round trips
    exactly and equals the same decimal written in Python.
    """
    v = f32(x)
    for digits in range(6, 10):
        t = float(f"{v:.{digits}g}")
        if f32(t) == v:
            return t
    return v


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
            self.default, self.min, self.max = canon(default), canon(lo), canon(hi)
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
            v = canon(value)
        else:
            if value != math.floor(value):
                return None, f"{self.name}: {value:g} is not an integer"
            v = int(value)
        if v < self.min or v > self.max:
            return None, f"{self.name}: {value:g} outside {self.min:g}..{self.max:g}"
        if self.options is not None and v not in self.options:
            named = ", ".join(f"{k} ({label})" for k, label in sorted(self.options.items()))
            return None, f"{self.name}: {v} is not one of {named}"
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
CONTROL_MODES = {1: "OPENING", 2: "POWER", 3: "FREQUENCY"}

# adaptive gain table grid (head x power) and Kaplan cam grid (gate x head)
ADT_HEADS = (0.8, 1.0, 1.2)
ADT_POWERS = (0.2, 0.6, 1.0)
CAM_GATES = (0.0, 0.25, 0.5, 0.75, 1.0)
CAM_HEADS = (0.8, 1.0, 1.2)

# grid-connected defaults b_t = 0.5, T_d = 5 s, T_n = 0 -> Kp = 2.0, Ki = 0.4 1/s, Kd = 0
_GC_KP, _GC_KI, _GC_KD = 2.0, 0.4, 0.0


def _adaptive() -> list[ParamDef]:
    out = [_e("ADT_ENABLE", 0, OFF_ON, "Adaptive gain table: grid-connected PID gains interpolated "
              "(bilinear, clamped) over head x power; replaces the GC_* gain set when ON", "adaptive_enabled",
              group="Adaptive gain table")]
    for i, h in enumerate(ADT_HEADS):
        out.append(_f(f"ADT_HEAD_{i + 1}", h, 0.0, 2.0, "pu", f"Adaptive table head breakpoint {i + 1} "
                      "(strictly increasing)", "adaptive_table.heads", index=(i,), group="Adaptive gain table"))
    for j, p in enumerate(ADT_POWERS):
        out.append(_f(f"ADT_PWR_{j + 1}", p, 0.0, 1.5, "pu", f"Adaptive table power breakpoint {j + 1} "
                      "(strictly increasing)", "adaptive_table.powers", index=(j,), group="Adaptive gain table"))
    for key, default, lo, hi, unit, what in (
            ("KP", _GC_KP, 0.01, 50.0, "", "proportional gain Kp"),
            ("KI", _GC_KI, 0.0, 50.0, "1/s", "integral gain Ki = Kp/T_I"),
            ("KD", _GC_KD, 0.0, 50.0, "s", "derivative gain Kd = Kp*T_D")):
        for i in range(len(ADT_HEADS)):
            for j in range(len(ADT_POWERS)):
                out.append(_f(f"ADT_{key}_H{i + 1}P{j + 1}", default, lo, hi, unit,
                              f"Adaptive table {what} at head point {i + 1}, power point {j + 1}",
                              f"adaptive_table.{key.lower()}", index=(i, j), group="Adaptive gain table"))
    return out


def _cam() -> list[ParamDef]:
    g = "Kaplan cam"
    out = [_e("CAM_ENABLE", 0, OFF_ON, "Kaplan cam: blade command = f(gate, head) when ON; "
              "OFF (Francis unit): blade command held at 0", "cam", group=g)]
    for i, v in enumerate(CAM_GATES):
        out.append(_f(f"CAM_GATE_{i + 1}", v, 0.0, 1.0, "pu", f"Cam gate-stroke breakpoint {i + 1} "
                      "(strictly increasing)", "cam.gates", index=(i,), group=g))
    for j, v in enumerate(CAM_HEADS):
        out.append(_f(f"CAM_HEAD_{j + 1}", v, 0.0, 2.0, "pu", f"Cam head breakpoint {j + 1} "
                      "(strictly increasing)", "cam.heads", index=(j,), group=g))
    for i, gv in enumerate(CAM_GATES):
        for j, hv in enumerate(CAM_HEADS):
            # on-cam default: blade follows gate, a little more open at low head
            b = min(1.0, max(0.0, gv * (1.0 + 0.5 * (1.0 - hv))))
            out.append(_f(f"CAM_BL_G{i + 1}H{j + 1}", round(b, 4), 0.0, 1.0, "pu",
                          f"Cam blade stroke at gate point {i + 1}, head point {j + 1}",
                          "cam.blade", index=(i, j), group=g))
    return out


def _ident() -> list[ParamDef]:
    g = "Identification test"
    return [
        _i("IDENT_N", 7, 3, 16, "bits", "PRBS (M-sequence) register length n: period 2^n - 1 bits",
           "ident_register_length", group=g),
        _i("IDENT_CLOCK", 5, 1, 10000, "ticks", "PRBS clock: control periods each bit is held",
           "ident_clock_ticks", group=g),
        _f("IDENT_AMP", 0.02, 0.001, 0.2, "pu", "PRBS amplitude a (+-a on the gate command, or on the "
           "set point: pu of speed for X0, of rated power for Pc)", "ident_amplitude", group=g),
        _i("IDENT_SEED", 1, 1, 65535, "", "PRBS initial register, 1 .. 2^n - 1 (a different seed shifts "
           "the sequence)", "ident_seed", group=g),
        _e("IDENT_LOOP", 0, {0: "GATE_OPEN_LOOP", 1: "SETPOINT_CLOSED_LOOP"}, "Identification test: PRBS on "
           "the gate command with the regulator suspended (open loop, opening control), or on the "
           "speed / power set point with the regulator running (closed loop)", "ident_loop", group=g),
        _i("IDENT_PERIODS", 3, 0, 10000, "", "Whole PRBS periods the test runs (0: until stopped)",
           "ident_periods", group=g),
        _f("IDENT_SPD_BAND", 0.05, 0.001, 0.5, "pu", "Open-loop test aborts when |speed - X0| exceeds "
           "this band", "ident_speed_band", group=g),
    ]


def _selftune() -> list[ParamDef]:
    g = "Self-tuning governor"
    src = " Source: ASSUMED engineering default (docs/IDENTIFICATION.md, \"Self-tuning governor\")."
    return [
        _e("STUNE_ENABLE", 0, OFF_ON, "Self-tuning governor: in power control with the adaptive gain table ON, "
           "RLS identification of the stroke -> power model and retuning of the table cell of the operating "
           "point when the estimate is confident" + src, "selftune_enabled", group=g),
        _f("STUNE_LAMBDA", 0.98, 0.9, 1.0, "", "RLS forgetting factor lambda per sample (memory about "
           "1/(1 - lambda) samples)" + src, "selftune_forgetting", group=g),
        _i("STUNE_DECIM", 5, 1, 100, "ticks", "Control periods per RLS sample (block average of stroke "
           "and power)" + src, "selftune_decimation", group=g),
        _f("STUNE_EXC_MIN", 1e-6, 1e-9, 1.0, "pu^2", "Excitation check: no RLS step and no retune while "
           "the EW variance of the stroke samples is below this" + src, "selftune_excitation_min", group=g),
        _f("STUNE_COV_MAX", 0.01, 1e-6, 100.0, "", "Confidence: retune only when sigma^2 trace(P), the "
           "estimate's covariance trace, is at most this" + src, "selftune_covariance_max", group=g),
        _i("STUNE_MIN_UPD", 20, 1, 100000, "", "Confidence: RLS steps needed since the estimator's "
           "reset before the first retune" + src, "selftune_min_updates", group=g),
        _f("STUNE_ZETA", 0.8, 0.05, 1.0, "", "Damping ratio the retuned power loop is given "
           "(governor_fw/control/tuning.py)" + src, "selftune_zeta", group=g),
        _f("STUNE_TY", 0.55, 0.01, 10.0, "s", "Servomotor time constant T_y plus the other loop lags "
           "in the retuning rule (source: the plant's commissioning data, T_y + T_p)", "selftune_servo_time",
           group=g),
        _f("STUNE_KP_MIN", 0.2, 0.01, 100.0, "", "Lower bound of a retuned Kp" + src, "selftune_kp_min", group=g),
        _f("STUNE_KP_MAX", 20.0, 0.01, 100.0, "", "Upper bound of a retuned Kp" + src, "selftune_kp_max", group=g),
        _f("STUNE_KI_MIN", 0.2, 0.01, 100.0, "1/s", "Lower bound of a retuned Ki" + src, "selftune_ki_min",
           group=g),
        _f("STUNE_KI_MAX", 40.0, 0.01, 100.0, "1/s", "Upper bound of a retuned Ki" + src, "selftune_ki_max",
           group=g),
        _f("STUNE_STEP_MAX", 0.05, 0.001, 1.0, "", "Largest relative move of the table's gains per retune "
           "(one retune per RLS sample at most)" + src, "selftune_step_max", group=g),
        _f("STUNE_PRBS_AMP", 0.0, 0.0, 0.1, "pu", "Optional PRBS (7-bit M-sequence) on the power set point "
           "while self-tuning runs, pu of rated power (0: none)" + src, "selftune_prbs_amplitude", group=g),
        _i("STUNE_PRBS_CLK", 25, 1, 10000, "ticks", "Self-tuning PRBS clock: control periods each bit is "
           "held" + src, "selftune_prbs_clock", group=g),
    ]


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
    ga, gn, gg, gd, gl, gst, gs, glr, gt, gm = (
        "Algorithm", "No-load gains", "Grid-connected gains", "Droop and dead bands", "Limits",
        "Start and stop", "Set points and synchronization", "Load rejection", "Timeouts and signal loss",
        "Telemetry and storage")
    p: list[ParamDef] = [
        _e("GOV_ALGO", 0, ALGORITHMS, "Regulation algorithm: positional Y0(k), incremental dY0(k) with "
           "accumulator, pseudo-incremental Y0(k)-Y(k), or analog-equivalent (b_t/T_d/T_n) structure",
           "algorithm", group=ga),
        _f("SERVO_T", 0.1, 0.001, 5.0, "s", "Analog-equivalent structure: T_AL = b_lambda T_y",
           "servo_time", group=ga),
        _e("CTRL_MODE", 1, CONTROL_MODES, "Grid control mode at breaker closing (the LCU may request "
           "another)", "control_mode", group=ga),
        # gains as a commissioning engineer sets them; every form derives Kp, T_I, T_D:
        # Kp = (T_d+T_n)/(b_t T_d), T_I = T_d+T_n, T_D = T_n T_d/(T_d+T_n)
        # no-load set b_t 0.5, T_d 5 s, T_n 0.5 s: tuned on the reference Francis unit and proved by the
        # shipped scenarios (no-load stability, isolated steps, load rejections 25..100 %; Kundur's rule
        # for T_w 1.25 s, T_a 7 s gives b_t 0.40, T_d 6.1 s; T_n 1.0 put t_E/t_M at 8.005 > 8)
        _f("NL_BT", 0.5, 0.01, 5.0, "pu", "No-load / load-rejection temporary droop b_t",
           "no_load_temporary_droop", group=gn),
        _f("NL_TDASH", 5.0, 0.1, 100.0, "s", "No-load / load-rejection dashpot time T_d",
           "no_load_dashpot_time", group=gn),
        _f("NL_TN", 0.5, 0.0, 20.0, "s", "No-load / load-rejection acceleration (derivative) time T_n",
           "no_load_acceleration_time", group=gn),
        _f("GC_BT", 0.5, 0.01, 5.0, "pu", "Grid-connected temporary droop b_t", "temporary_droop", group=gg),
        _f("GC_TDASH", 5.0, 0.1, 100.0, "s", "Grid-connected dashpot time T_d", "dashpot_time", group=gg),
        _f("GC_TN", 0.0, 0.0, 20.0, "s", "Grid-connected acceleration (derivative) time T_n (0: PI)",
           "acceleration_time", group=gg),
        # power set b_t 0.125, T_d 1 s (Kp 8, T_I 1 s): hil-bench tune --criterion power on the reference
        # Francis unit gives Kp 7..8, T_I 0.8..0.9 s at full load; proved by the grid scenarios
        _f("PW_BT", 0.125, 0.01, 5.0, "pu", "Power-control gain set (grid, power control) temporary droop b_t",
           "power_temporary_droop", group=gg),
        _f("PW_TDASH", 1.0, 0.1, 100.0, "s", "Power-control gain set dashpot time T_d", "power_dashpot_time",
           group=gg),
        _f("PW_TN", 0.0, 0.0, 20.0, "s", "Power-control gain set acceleration time T_n",
           "power_acceleration_time", group=gg),
        # droop, dead bands
        _f("GOV_BP", 0.04, 0.0, 0.5, "pu", "Permanent droop b_p on the stroke (opening / frequency control): "
           "e = [X0 - X] + b_p [Yc - Y]", "permanent_droop", group=gd),
        _f("GOV_EP", 0.04, 0.0, 0.5, "pu", "Power droop e_p (power control): e = [X0 - X] + e_p [Pc - P]",
           "power_droop", group=gd),
        _f("FDB_WIDTH", 0.0, 0.0, 0.1, "pu", "Frequency measurement dead band: |X - X0| <= width "
           "reads as X0", "frequency_dead_band", group=gd),
        _f("ADB_WIDTH", 0.0, 0.0, 0.1, "pu", "Artificial dead band on the frequency error in grid "
           "operation (e' = e -/+ width outside the band)", "artificial_dead_band", group=gd),
        # limits
        _f("GATE_MIN", 0.0, 0.0, 1.0, "pu", "Gate command lower limit", "gate_min", group=gl),
        _f("GATE_MAX", 1.0, 0.0, 1.0, "pu", "Gate command upper limit", "gate_max", group=gl),
        # 1 pu/s: the electronic slew stays above the servomotor's hydraulic rate (5 s closing time =
        # 0.2 pu/s on the reference unit), so the servomotor, not the firmware, sets the closing law
        _f("GATE_RATE_MAX", 1.0, 0.001, 10.0, "pu/s", "Gate command slew limit, opening and closing "
           "(full-stroke time = 1/rate)", "gate_rate_max", group=gl),
        _f("OPEN_LIMIT", 1.0, 0.0, 1.0, "pu", "Opening limit in grid and isolated operation", "opening_limit", group=gl),
        _f("NL_OPEN_LIMIT", 0.35, 0.0, 1.0, "pu", "Opening limit at no load (breaker open, power below LR_POWER) and in "
           "load rejection; an isolated unit (breaker open, power at or above LR_POWER) takes OPEN_LIMIT",
           "no_load_opening_limit", group=gl),
        _f("OPEN_LIM_RATE", 0.1, 0.001, 10.0, "pu/s", "Rate at which the opening limit follows a new value",
           "opening_limit_rate", group=gl),
        _f("FOLLOW_BAND", 0.05, 0.001, 1.0, "pu", "Servomotor follow band: take over from the measured "
           "stroke when it differs more from the command", "follow_band", group=gl),
        _f("NL_GATE", 0.12, 0.0, 1.0, "pu", "No-load gate opening (gate line: Yc = NL_GATE + Pc "
           "(FL_GATE - NL_GATE))", "no_load_gate", group=gl),
        _f("FL_GATE", 0.95, 0.0, 1.0, "pu", "Full-load gate opening (gate line)", "full_load_gate", group=gl),
        _f("OVSPD_TRIP", 1.45, 1.01, 2.0, "pu", "Electrical overspeed: emergency stop above this speed",
           "overspeed_trip", group=gl),
        _f("SPD_RLY_HI", 0.95, 0.0, 1.5, "pu", "Speed relay n > 95 % threshold", "speed_relay_high", group=gl),
        _f("SPD_RLY_LO", 0.05, 0.0, 1.5, "pu", "Speed relay n < 5 % threshold", "speed_relay_low", group=gl),
        # start / stop
        _f("START_OPEN", 0.25, 0.0, 1.0, "pu", "Start opening: gate limit during start-up acceleration",
           "start_opening", group=gst),
        _f("START_RATE", 0.05, 0.001, 10.0, "pu/s", "Gate opening rate while starting",
           "start_opening_rate", group=gst),
        _f("START_REL_SPD", 0.9, 0.0, 1.5, "pu", "Speed at which the start sequence hands over to the "
           "regulator (no load)", "start_release_speed", group=gst),
        _f("START_TIMEOUT", 120.0, 1.0, 3600.0, "s", "Start failure when the release speed is not reached "
           "in this time", "start_timeout", group=gst),
        _f("STOP_RATE", 0.05, 0.001, 10.0, "pu/s", "Controlled closing rate of a normal stop",
           "normal_stop_rate", group=gst),
        _f("STOPPED_SPD", 0.05, 0.0, 1.5, "pu", "Speed below which the unit counts as stopped",
           "stopped_speed", group=gst),
        # set points, tracking, sync
        _f("FSP_DEFAULT", 1.0, 0.8, 1.2, "pu", "Frequency set point X0 until the LCU sends one",
           "freq_setpoint_default", group=gs),
        _f("FSP_RAMP", 0.01, 0.0001, 10.0, "pu/s", "Frequency set point X0 ramp (tracking / LCU changes)",
           "freq_setpoint_rate", group=gs),
        _f("PSP_RAMP", 0.02, 0.0001, 10.0, "pu/s", "Power set point Pc ramp", "power_setpoint_rate", group=gs),
        _e("FTRK_ENABLE", 1, OFF_ON, "Frequency tracking at no load: X0 follows the grid frequency for "
           "synchronization", "frequency_tracking", group=gs),
        _f("FTRK_RANGE", 0.05, 0.0, 0.1, "pu", "Grid frequency accepted for tracking: |f_grid - 1| <= range",
           "tracking_range", group=gs),
        _f("SYNC_WINDOW", 0.002, 0.0, 0.1, "pu", "Synchronization window: sync permit when "
           "|n - f_grid| <= window", "sync_window", group=gs),
        # load rejection
        _f("LR_POWER", 0.05, 0.0, 1.5, "pu", "The unit carries load above this power: load rejection when the breaker "
           "opens above it; with the breaker open, isolated operation (OPEN_LIMIT applies, not NL_OPEN_LIMIT)",
           "load_rejection_power", group=glr),
        _f("LR_GATE", 0.2, 0.0, 1.0, "pu", "... or above this gate opening", "load_rejection_gate", group=glr),
        _f("LR_BAND", 0.01, 0.0001, 0.5, "pu", "Speed band around X0 that ends the load rejection",
           "load_rejection_band", group=glr),
        _f("LR_SETTLE_S", 2.0, 0.0, 600.0, "s", "Time inside the band before returning to no load",
           "load_rejection_settle_time", group=glr),
        # timeouts (law / kernel)
        _f("SIG_LOSS_S", 0.1, 0.001, 10.0, "s", "Analog input: hold the last good value this long, then "
           "the signal is lost", "signal_loss_time", group=gt),
        _f("IN_WINDOW_MS", 10.0, 0.1, 1000.0, "ms", "Input window: wall time the control task waits for "
           "the input frames of tick k after SYNC (realtime mode)", "input_window_ms", target="kernel", group=gt),
        _f("IN_MISS_S", 0.06, 0.001, 10.0, "s", "Input fault (input_missing) when the input sets stay "
           "incomplete this long: one late set is a late input, not a lost sensor (the signals of the missing "
           "frames are passed invalid at once and the law holds them for SIG_LOSS_S). Counted in the ticks "
           "the firmware ran, rounded up (T = 20 ms: 3 sets). Design value: 3 scans of the 20 ms reference "
           "period, below SIG_LOSS_S so that the input fault is raised before a held signal is lost",
           "input_miss_time", target="kernel", group=gt),
        _f("PEER_HB_MS", 1500.0, 50.0, 60000.0, "ms", "I/O node heartbeat timeout", "peer_heartbeat_ms",
           target="kernel", group=gt),
        # telemetry (MAVLink link) and the store
        _f("TLM_RATE_HZ", 10.0, 0.0, 50.0, "Hz", "Telemetry rate (NAMED_VALUE_FLOAT / DEBUG_FLOAT_ARRAY); "
           "0 = off", "rate_hz", target="link", group=gm),
        _e("TLM_FORMAT", 2, {0: "NAMED_VALUE", 1: "DEBUG_ARRAY", 2: "BOTH"}, "Telemetry messages: "
           "NAMED_VALUE_FLOAT per signal, one DEBUG_FLOAT_ARRAY, or both", "format", target="link", group=gm),
        _i("MAV_SYSID", 1, 1, 255, "", "MAVLink system id of the governor (applies at the next boot)",
           "sysid", target="link", group=gm),
        _i("MAV_GCS_SYSID", 255, 0, 255, "", "Ground station system id accepted for PARAM_SET / "
           "COMMAND_LONG (0 = any)", "gcs_sysid", target="link", group=gm),
        _f("PARAM_SAVE_S", 1.0, 0.0, 60.0, "s", "EEPROM write debounce: save when no parameter changed "
           "for this long (firmware time)", "save_debounce", target="params", group=gm),
    ]
    p += _scaling()
    p += _adaptive()
    p += _cam()
    p += _ident()
    p += _selftune()
    p += _derivative()
    return tuple(p)


def _derivative() -> list[ParamDef]:
    # appended last so that every earlier param_index stays where it was
    g = "PID derivative"
    return [
        _e("PID_D_INPUT", 0, {0: "ERROR", 1: "MEASUREMENT"}, "Derivative of the digital forms "
           "(positional, incremental, pseudo-incremental): on the error e(k) (the seed's equations), or "
           "on the speed measurement -X through a filter T_f = T_D / PID_D_FILT_N, which never sees the "
           "stroke droop b_p [Yc - Y] nor a set-point step, so gain sets with b_p Kp T_D / T >= 1/2 "
           "(refused with ERROR) are accepted. The analog-equivalent form has its own structure",
           "derivative_on_measurement", group=g),
        _f("PID_D_FILT_N", 8.0, 1.0, 100.0, "", "Derivative filter N of PID_D_INPUT MEASUREMENT: "
           "T_f = T_D / N (high-frequency gain of the derivative limited to N Kp; 8..20 usual, "
           "Astrom & Hagglund, Advanced PID Control, 3.3)", "derivative_filter", group=g),
    ]


PARAMS: tuple[ParamDef, ...] = _build()
INDEX: dict[str, int] = {d.name: i for i, d in enumerate(PARAMS)}
COUNT = len(PARAMS)

if len(INDEX) != COUNT:  # pragma: no cover - table sanity at import
    raise RuntimeError("duplicate parameter names in the table")


def find(name: str) -> ParamDef | None:
    i = INDEX.get(name)
    return None if i is None else PARAMS[i]


class Rule:
    """A cross-parameter rule over the values of ``names`` (a name -> value map): ``op`` is
    ``"<"``, ``"<="`` or ``"!="`` between the two values, or ``"increasing"`` (each value below
    the next). Declarative, so the C port's table is generated from it (scripts/gen_c_params.py)."""

    __slots__ = ("op", "names")

    OPS = ("<", "<=", "!=", "increasing")

    def __init__(self, op: str, names: tuple[str, ...]) -> None:
        if op not in self.OPS or (op != "increasing" and len(names) != 2):
            raise ValueError(f"rule {op!r} over {names}")
        self.op = op
        self.names = names

    def __call__(self, v) -> bool:
        xs = [v[n] for n in self.names]
        if self.op == "<":
            return xs[0] < xs[1]
        if self.op == "<=":
            return xs[0] <= xs[1]
        if self.op == "!=":
            return xs[0] != xs[1]
        return all(a < b for a, b in zip(xs, xs[1:]))


def _rule(a: str, op: str, b: str, message: str) -> tuple[tuple[str, ...], Rule, str]:
    return (a, b), Rule(op, (a, b)), message


# cross-parameter rules: (names involved, predicate over a name->value map (a Rule), message)
CONSTRAINTS: tuple[tuple[tuple[str, ...], Rule, str], ...] = (
    _rule("GATE_MIN", "<", "GATE_MAX", "GATE_MIN must be < GATE_MAX"),
    _rule("AI_GATE_4MA", "!=", "AI_GATE_20MA", "AI_GATE span is zero"),
    _rule("AI_BLADE_4MA", "!=", "AI_BLADE_20MA", "AI_BLADE span is zero"),
    _rule("AI_POWER_4MA", "!=", "AI_POWER_20MA", "AI_POWER span is zero"),
    _rule("AI_HEAD_4MA", "!=", "AI_HEAD_20MA", "AI_HEAD span is zero"),
    _rule("AO_GATE_4MA", "!=", "AO_GATE_20MA", "AO_GATE span is zero"),
    _rule("AO_BLADE_4MA", "!=", "AO_BLADE_20MA", "AO_BLADE span is zero"),
    _rule("NL_GATE", "<", "FL_GATE", "NL_GATE must be < FL_GATE"),
    _rule("STUNE_KP_MIN", "<=", "STUNE_KP_MAX", "STUNE_KP_MIN must be <= STUNE_KP_MAX"),
    _rule("STUNE_KI_MIN", "<=", "STUNE_KI_MAX", "STUNE_KI_MIN must be <= STUNE_KI_MAX"),
    _rule("STOPPED_SPD", "<", "START_REL_SPD", "STOPPED_SPD must be < START_REL_SPD"),
) + tuple(
    (names, Rule("increasing", names), f"{names[0][:-2]}_* breakpoints must be strictly increasing")
    for names in (tuple(f"ADT_HEAD_{i + 1}" for i in range(len(ADT_HEADS))),
                  tuple(f"ADT_PWR_{i + 1}" for i in range(len(ADT_POWERS))),
                  tuple(f"CAM_GATE_{i + 1}" for i in range(len(CAM_GATES))),
                  tuple(f"CAM_HEAD_{i + 1}" for i in range(len(CAM_HEADS))))
)
