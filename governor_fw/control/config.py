"""The control law's configuration record and its validation (docs/DESIGN.md, "Control law").

    cfg = GovernorConfig(period=0.02, ...).validate()   # ConfigFieldError(ValueError) .field

``GovernorConfig`` is a plain record built from the parameter table
(``params.mapping.governor_config``); ``RECONFIGURABLE_FIELDS`` are the
fields a running law takes over at its next tick (``GovernorLaw.reconfigure``),
``BOOT_FIELDS`` the ones it keeps until the next boot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from governor_fw.control.adaptive import AdaptiveGainTable
from governor_fw.control.analog import AnalogParameterError, analog_to_pid
from governor_fw.control.cam import KaplanCam
from governor_fw.control.codes import (ALGORITHM_ANALOG, ALGORITHM_INCREMENTAL, ALGORITHM_NAMES,
                                       ALGORITHM_POSITIONAL, ALGORITHM_PSEUDO_INCREMENTAL,
                                       CONTROL_FREQUENCY, CONTROL_OPENING, CONTROL_POWER)
from governor_fw.control.pid import pid_coefficients

__all__ = ["GovernorConfig", "ConfigFieldError", "RECONFIGURABLE_FIELDS", "BOOT_FIELDS",
           "SELFTUNE_FIELDS"]

_INF = math.inf
# (b_t, T_d, T_n) fields of each gain set, in the order validate checks them. Literal names, not
# prefix + name: a name built per call is a new string each time, and CPython's type attribute
# cache keeps the last one looked up in each slot, so validation would keep a few bytes that
# depend on what ran before (the law's reconfiguration memory test saw 70).
_GAIN_SET_FIELDS = (("temporary_droop", "dashpot_time", "acceleration_time"),
                    ("power_temporary_droop", "power_dashpot_time", "power_acceleration_time"),
                    ("no_load_temporary_droop", "no_load_dashpot_time", "no_load_acceleration_time"))


class ConfigFieldError(ValueError):
    """A GovernorConfig value the law refuses: ``field`` names it, the message
    ("GovernorConfig.<field>: <reason>") says why."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"GovernorConfig.{field}: {reason}")
        self.field = field

# the self-tuning governor's settings (selftune.py), in SelfTuner.configure's order after
# ``enabled`` and ``period``
SELFTUNE_FIELDS = (
    "selftune_enabled", "selftune_forgetting", "selftune_decimation", "selftune_excitation_min",
    "selftune_covariance_max", "selftune_min_updates", "selftune_zeta", "selftune_servo_time",
    "selftune_kp_min", "selftune_kp_max", "selftune_ki_min", "selftune_ki_max", "selftune_step_max",
    "selftune_prbs_amplitude", "selftune_prbs_clock",
)

# GovernorLaw.reconfigure(): the fields a running law takes over at its next
# tick (limits, thresholds, droops, dead bands, gain sets, the adaptive table).
RECONFIGURABLE_FIELDS = (
    "temporary_droop", "dashpot_time", "acceleration_time",
    "power_temporary_droop", "power_dashpot_time", "power_acceleration_time",
    "no_load_temporary_droop", "no_load_dashpot_time", "no_load_acceleration_time",
    "servo_time", "permanent_droop", "power_droop", "frequency_dead_band", "artificial_dead_band",
    "opening_limit", "no_load_opening_limit", "follow_band", "start_opening",
    "start_release_speed", "stopped_speed", "speed_relay_high", "speed_relay_low", "overspeed_trip",
    "freq_setpoint_default", "frequency_tracking", "tracking_range", "sync_window",
    "load_rejection_power", "load_rejection_gate", "load_rejection_band",
    "signal_loss_time", "adaptive_table",
    "ident_register_length", "ident_clock_ticks", "ident_amplitude", "ident_seed", "ident_loop",
    "ident_periods", "ident_speed_band",
) + SELFTUNE_FIELDS
# ... and the ones it keeps until the next boot (a new GovernorLaw): the period,
# the rates and output limits built into the kernels and ramps at init, the
# mode machine's timeouts, the gate line and the cam; ``algorithm``,
# ``adaptive_enabled`` and ``control_mode`` are the boot selections (a running
# law changes them by command, CMD_ALGORITHM_* / CMD_ADAPTIVE_* / LCU request).
BOOT_FIELDS = (
    "period", "algorithm", "control_mode", "adaptive_enabled", "gate_min", "gate_max",
    "gate_rate_max", "opening_limit_rate", "start_opening_rate", "start_timeout",
    "normal_stop_rate", "no_load_gate", "full_load_gate", "freq_setpoint_rate",
    "power_setpoint_rate", "load_rejection_settle_time", "cam",
    "derivative_on_measurement", "derivative_filter",
)


@dataclass(slots=True)
class GovernorConfig:
    """Control-law configuration.  Units: s, pu, pu/s.  Defaults: the parameter
    table's (governor_fw/params/table.py, where each tuned value says its source),
    tuned on the reference medium-head Francis unit (T_w 1.25 s, T_a 7 s), T = 20 ms.

    Gains are set the way a commissioning engineer sets an analog PID
    governor (b_t, T_d, T_n); all four structures derive from them
    (Kp = (T_d+T_n)/(b_t T_d), T_I = T_d + T_n, T_D = T_n T_d/(T_d+T_n)).
    """

    period: float = 0.02                       # T, s
    algorithm: int = ALGORITHM_POSITIONAL      # ALGORITHM_* (codes.py)
    # grid-connected gain set
    temporary_droop: float = 0.5               # b_t
    dashpot_time: float = 5.0                  # T_d, s
    acceleration_time: float = 0.0             # T_n (derivative / acceleration time), s; PI in grid
    # power-control gain set (grid, power control: e = [X0 - X] + e_p [Pc - P];
    # the small e_p needs a stiffer set than opening control)
    power_temporary_droop: float = 0.125
    power_dashpot_time: float = 1.0
    power_acceleration_time: float = 0.0
    # no-load / load-rejection gain set
    no_load_temporary_droop: float = 0.5
    no_load_dashpot_time: float = 5.0
    no_load_acceleration_time: float = 0.5
    servo_time: float = 0.1                    # T_AL = b_lambda T_y, analog structure, s
    # derivative of the digital forms: on e(k) (False, the seed's equations) or on the speed
    # measurement -X through a filter T_f = T_D / N (True; no derivative on the stroke droop)
    derivative_on_measurement: bool = False
    derivative_filter: float = 8.0             # N
    permanent_droop: float = 0.04              # b_p, on stroke
    power_droop: float = 0.04                  # e_p, on power
    frequency_dead_band: float = 0.0           # measurement dead band, pu
    artificial_dead_band: float = 0.0          # 人工失灵区 on the frequency error, pu (grid modes)
    # output and limits
    gate_min: float = 0.0
    gate_max: float = 1.0
    gate_rate_max: float = 1.0                 # command slew, pu/s
    opening_limit: float = 1.0                 # grid operation, pu
    no_load_opening_limit: float = 0.35        # no-load / load rejection, pu
    opening_limit_rate: float = 0.1            # pu/s
    follow_band: float = 0.05                  # servomotor follow band, pu
    # start / stop
    start_opening: float = 0.25                # start opening limit, pu
    start_opening_rate: float = 0.05           # gate opening rate while starting, pu/s
    start_release_speed: float = 0.9
    start_timeout: float = 120.0               # s
    normal_stop_rate: float = 0.05             # controlled closing, pu/s
    stopped_speed: float = 0.05
    speed_relay_high: float = 0.95             # speed_relay_95 threshold
    speed_relay_low: float = 0.05              # speed_relay_5 threshold
    overspeed_trip: float = 1.45               # electrical overspeed -> emergency stop
    # gate line used for the opening set point
    no_load_gate: float = 0.12
    full_load_gate: float = 0.95
    # set points
    freq_setpoint_default: float = 1.0         # X0 until the LCU sends one
    freq_setpoint_rate: float = 0.01           # X0 ramp (tracking / LCU changes), pu/s
    power_setpoint_rate: float = 0.02          # Pc ramp, pu/s
    frequency_tracking: bool = True            # no-load X0 follows the grid frequency
    tracking_range: float = 0.05               # grid frequency accepted for tracking, |fg - 1|
    sync_window: float = 0.002                 # |speed - grid| for the sync permit, pu
    control_mode: int = CONTROL_OPENING        # grid control mode at breaker closing
    # load rejection
    load_rejection_power: float = 0.05
    load_rejection_gate: float = 0.2
    load_rejection_band: float = 0.01
    load_rejection_settle_time: float = 2.0
    # input validation
    signal_loss_time: float = 0.1              # hold last good value this long, s
    # adaptive table and Kaplan cam
    adaptive_enabled: bool = False
    adaptive_table: AdaptiveGainTable | None = None
    cam: KaplanCam | None = None               # None: Francis, blade_cmd = 0
    # identification test (ident_test.py, prbs.py): M-sequence of n bits, each held clock ticks
    ident_register_length: int = 7             # n: period 2^n - 1 bits
    ident_clock_ticks: int = 5                 # ticks per bit
    ident_amplitude: float = 0.02              # a, pu of the gate / set point
    ident_seed: int = 1                        # initial register, 1 .. 2^n - 1
    ident_loop: int = 0                        # 0 gate (open loop), 1 set point (closed loop)
    ident_periods: int = 3                     # whole periods, then the test ends (0: until stopped)
    ident_speed_band: float = 0.05             # open loop: abort when |speed - X0| > band, pu
    # self-tuning governor (selftune.py, rls.py, tuning.py): power control with the adaptive table
    selftune_enabled: bool = False
    selftune_forgetting: float = 0.98          # RLS forgetting factor lambda (per sample)
    selftune_decimation: int = 5               # control periods per RLS sample (block average)
    selftune_excitation_min: float = 1e-6      # EW mean square of the stroke increments below which nothing is learnt, pu^2
    selftune_covariance_max: float = 0.01      # confident when sigma^2 trace(P) <= this
    selftune_min_updates: int = 20             # ... and at least this many RLS steps since the reset
    selftune_zeta: float = 0.8                 # damping ratio the retuned power loop is given
    selftune_servo_time: float = 0.55          # T_y (+ pilot valve and sampling lags) in the rule, s
    selftune_kp_min: float = 0.2               # bounds of the retuned gains (Kp; Ki 1/s)
    selftune_kp_max: float = 20.0
    selftune_ki_min: float = 0.2
    selftune_ki_max: float = 40.0
    selftune_step_max: float = 0.05            # largest relative move of the table per retune
    selftune_prbs_amplitude: float = 0.0       # optional PRBS on Pc while self-tuning, pu (0: none)
    selftune_prbs_clock: int = 25              # ... ticks per bit

    def validate(self) -> "GovernorConfig":
        """Raise ConfigFieldError (a ValueError) naming the first bad field; returns self."""
        def num(name: str, lo: float = -_INF, hi: float = _INF, *, open_lo: bool = False) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ConfigFieldError(name, f"must be a number, got {v!r}")
            if not math.isfinite(v):
                raise ConfigFieldError(name, f"must be finite, got {v!r}")
            if (v <= lo if open_lo else v < lo) or v > hi:
                b = "(" if open_lo else "["
                raise ConfigFieldError(name, f"{v!r} outside {b}{lo}, {hi}]")

        def gain_set(droop: str, dashpot: str, acceleration: str) -> None:
            bt = getattr(self, droop)
            td = getattr(self, dashpot)
            tn = getattr(self, acceleration)
            try:
                kp, ti, t_d = analog_to_pid(bt, td, tn)
            except AnalogParameterError as exc:   # b_t T_d underflows, Kp or T_D overflows
                raise ConfigFieldError(acceleration if exc.parameter == "derivative_time" else droop,
                                       str(exc)) from None
            ki, kd = pid_coefficients(kp, ti, t_d, self.period)[1:]
            if not math.isfinite(kp) or not math.isfinite(ki):
                raise ConfigFieldError(droop, f"Kp = {kp!r} (KI = {ki!r}) overflows")
            if not (math.isfinite(ti) and math.isfinite(t_d) and math.isfinite(kd)):
                raise ConfigFieldError(acceleration, f"T_I = {ti!r}, T_D = {t_d!r}, KD = {kd!r}: overflows")

        num("period", 0.0, 1.0, open_lo=True)
        if self.algorithm not in (ALGORITHM_POSITIONAL, ALGORITHM_INCREMENTAL,
                                  ALGORITHM_PSEUDO_INCREMENTAL, ALGORITHM_ANALOG) \
                or isinstance(self.algorithm, bool):
            raise ConfigFieldError("algorithm", f"must be 0..3 "
                                                f"({', '.join(ALGORITHM_NAMES)}), got {self.algorithm!r}")
        for n in ("temporary_droop", "no_load_temporary_droop", "dashpot_time",
                  "no_load_dashpot_time", "power_temporary_droop", "power_dashpot_time",
                  "servo_time", "gate_rate_max",
                  "opening_limit_rate", "follow_band", "start_opening_rate",
                  "start_timeout", "normal_stop_rate", "freq_setpoint_rate",
                  "power_setpoint_rate", "load_rejection_band", "signal_loss_time"):
            num(n, 0.0, open_lo=True)
        for n in ("acceleration_time", "no_load_acceleration_time", "power_acceleration_time"):
            num(n, 0.0)
        for n in ("permanent_droop", "power_droop"):
            num(n, 0.0, 0.5)
        for n in ("frequency_dead_band", "artificial_dead_band", "tracking_range",
                  "sync_window"):
            num(n, 0.0, 0.1)
        for n in ("gate_min", "gate_max", "opening_limit", "no_load_opening_limit",
                  "start_opening", "no_load_gate", "full_load_gate",
                  "load_rejection_gate"):
            num(n, 0.0, 1.0)
        if self.gate_min >= self.gate_max:
            raise ConfigFieldError("gate_max", f"{self.gate_max!r} must be > gate_min {self.gate_min!r}")
        if self.no_load_gate >= self.full_load_gate:
            raise ConfigFieldError("full_load_gate", f"{self.full_load_gate!r} must be > no_load_gate {self.no_load_gate!r}")
        for n in ("start_release_speed", "stopped_speed", "speed_relay_high",
                  "speed_relay_low", "load_rejection_power"):
            num(n, 0.0, 1.5)
        num("overspeed_trip", 1.0, 2.0, open_lo=True)
        num("freq_setpoint_default", 0.8, 1.2)
        num("load_rejection_settle_time", 0.0)
        # Each gain set must give the kernels finite gains and coefficients at this period:
        # else it would be refused only when first applied, inside the tick.
        for names in _GAIN_SET_FIELDS:
            gain_set(*names)
        # The stroke droop uses the previous gate command, so the derivative of
        # a digital kernel sees b_p * dY: the loop y(k) ~ -a [y(k-1) - y(k-2)],
        # a = b_p Kp T_D / T, is unstable for a >= 1/2.  (The analog structure
        # carries b_p on its servomotor and has no such loop, and neither has a derivative
        # on the speed measurement, which never sees the droop term.)
        kp, _ti, t_d = analog_to_pid(self.temporary_droop, self.dashpot_time,
                                     self.acceleration_time)
        a = self.permanent_droop * kp * t_d / self.period
        if a >= 0.5 and not self.derivative_on_measurement:
            raise ConfigFieldError(
                "acceleration_time",
                f"b_p Kp T_D / T = {a:.3g} >= 0.5 with "
                f"permanent_droop {self.permanent_droop!r}: the derivative on the stroke droop "
                f"would oscillate; lower T_n (grid set) or b_p, or take the derivative on the "
                f"measurement (PID_D_INPUT MEASUREMENT)")
        if self.start_release_speed <= self.stopped_speed:
            raise ConfigFieldError("start_release_speed", "must be > stopped_speed")
        if self.control_mode not in (CONTROL_OPENING, CONTROL_POWER, CONTROL_FREQUENCY) \
                or isinstance(self.control_mode, bool):
            raise ConfigFieldError("control_mode", f"must be 1 (opening), 2 (power) "
                                                   f"or 3 (frequency), got {self.control_mode!r}")
        num("derivative_filter", 1.0, 100.0)
        for n in ("frequency_tracking", "adaptive_enabled", "derivative_on_measurement"):
            if not isinstance(getattr(self, n), bool):
                raise ConfigFieldError(n, f"must be a bool, got {getattr(self, n)!r}")
        if self.adaptive_table is not None and not isinstance(self.adaptive_table, AdaptiveGainTable):
            raise ConfigFieldError("adaptive_table", "must be an AdaptiveGainTable or None")
        if self.adaptive_enabled and self.adaptive_table is None:
            raise ConfigFieldError("adaptive_enabled", "True needs an adaptive_table")
        if self.cam is not None and not isinstance(self.cam, KaplanCam):
            raise ConfigFieldError("cam", "must be a KaplanCam or None")
        for n, lo, hi in (("ident_register_length", 3, 16), ("ident_clock_ticks", 1, 10000),
                          ("ident_seed", 1, (1 << 16) - 1), ("ident_loop", 0, 1), ("ident_periods", 0, 10000)):
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ConfigFieldError(n, f"must be an integer {lo}..{hi}, got {v!r}")
        if self.ident_seed >= 1 << self.ident_register_length:
            raise ConfigFieldError("ident_seed", f"{self.ident_seed} does not fit a "
                                                 f"{self.ident_register_length}-bit register (1..{(1 << self.ident_register_length) - 1})")
        num("ident_amplitude", 0.0, 0.2, open_lo=True)
        num("ident_speed_band", 0.0, 0.5, open_lo=True)
        if not isinstance(self.selftune_enabled, bool):
            raise ConfigFieldError("selftune_enabled", f"must be a bool, got {self.selftune_enabled!r}")
        for n, lo, hi in (("selftune_decimation", 1, 100), ("selftune_min_updates", 1, 100000),
                          ("selftune_prbs_clock", 1, 10000)):
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise ConfigFieldError(n, f"must be an integer {lo}..{hi}, got {v!r}")
        num("selftune_forgetting", 0.9, 1.0)
        num("selftune_excitation_min", 0.0, 1.0, open_lo=True)
        num("selftune_covariance_max", 0.0, 100.0, open_lo=True)
        num("selftune_zeta", 0.0, 1.0, open_lo=True)
        num("selftune_servo_time", 0.0, 10.0, open_lo=True)
        for n in ("selftune_kp_min", "selftune_kp_max", "selftune_ki_min", "selftune_ki_max"):
            num(n, 0.0, 100.0, open_lo=True)
        if self.selftune_kp_max < self.selftune_kp_min:
            raise ConfigFieldError("selftune_kp_max", "must be >= selftune_kp_min")
        if self.selftune_ki_max < self.selftune_ki_min:
            raise ConfigFieldError("selftune_ki_max", "must be >= selftune_ki_min")
        num("selftune_step_max", 0.0, 1.0, open_lo=True)
        num("selftune_prbs_amplitude", 0.0, 0.1)
        return self
