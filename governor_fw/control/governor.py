"""One whole control-law tick of the governor (docs/DESIGN.md, "Control law").

    law = GovernorLaw(GovernorConfig())
    out = law.step(inp)        # inp: GovernorInputs; out: the same GovernorOutputs every tick

Per tick, ``step`` calls its phases in order; they hand each other what they
found through the tick record ``_Tick`` (allocated at init):

1. ``_read_inputs``          last-good hold of each analog, input fault bits
2. ``_select_speed``         unit speed, else the grid frequency, else none
3. ``_decode_command``       the pending command and the DI requests
4. ``_step_modes``           protections and the mode machine (modes.py)
5. ``_take_over_on_change``  on a mode change: gain set, ramps, bumpless take-over
6. ``_set_points``           X0 (tracking, ramp), Pc (ramp), the opening limit
   ``_ident_and_selftune``   identification test PRBS, self-tuning (ident_test.py, selftune.py)
7. ``_error_signal``         e(k) with droop and dead bands (signal.py)
   ``_gains``                adaptive table or the mode's named set (one path: ``_apply_gains``)
8. ``_gate_command``         the mode's gate command or the regulation kernel's
9. ``_limit_output``         opening limit and stroke limits
10. ``_kaplan_cam``          runner-blade command
11. ``_publish``             DO bits, faults, events into the output record

The numbers (modes, commands, faults, events, gain sets) are in codes.py,
the configuration record in config.py.

Regulation structures (``algorithm``, ALGORITHM_*): positional, incremental,
pseudo-incremental (pid.py), analog-equivalent (analog.py).  All four
kernels are allocated at init; only the active one is stepped; a switch
makes the new one take over from the current gate command (``track``).

Droop: opening and frequency control and the no-load modes use the
permanent droop on stroke, e = [X0 - X] + b_p [Yc - Y], with Y the law's own
gate command of the previous tick (noise-free, always available; the analog
structure carries b_p inside, on its servomotor stroke), Yc the opening set
point; power control uses e = [X0 - X] + e_p [Pc - P].  No-load and load
rejection run without droop (b_p = 0: the speed settles on X0 exactly).  The
opening set point in opening/frequency control comes from the LCU power set
point through the no-load/full-load gate line:
Yc = no_load_gate + Pc (full_load_gate - no_load_gate).

Invalid-input policy (``*_valid`` false, or a non-finite value, which also
sets FAULT_NAN_INPUT):

* any analog: the last good value is held for ``signal_loss_time``; after
  that the signal is *lost* and its fault bit is set.
* unit speed lost: with the breaker closed and the grid frequency valid the
  grid frequency is used instead (the unit runs synchronous with the grid;
  FAULT_SPEED_SIGNAL and EV_SPEED_SOURCE_GRID); with the breaker closed and
  no grid frequency either, the frequency term is taken as zero (the unit
  holds its droop/power loop, the grid holds its speed); with the breaker
  open in STARTING, NO_LOAD or LOAD_REJECTION the speed cannot be governed:
  emergency stop (trip).  A start is not allowed without speed.
* gate feedback lost: in NO_LOAD and the grid modes the gate command is
  held (frozen) and governor_fault is raised; stopping modes still close;
  the pseudo-incremental form and take-overs use the gate command instead
  of the measurement; the kernel takes over bumplessly when it returns.
* power lost: power control falls back to opening control; load rejection
  is then judged on the gate command.
* head lost: the adaptive table and the cam use the last good head.
* set points invalid: the last good value is held (FAULT_SETPOINT).
* overspeed (speed > overspeed_trip): emergency stop.
No NaN ever reaches a kernel state or an output.

Take-over on a mode change: the kernel continues from the previous gate
command (so gate_cmd is continuous), or from the measured stroke when the
two differ by more than ``follow_band`` (the servomotor did not follow).
The opening limit is applied outside the kernel; while it clips, the kernel
is made to track the limited command (no wind-up behind the limit).

Reconfiguration of a running law (live parameters): ``law.reconfigure(cfg)``
from the background work validates ``cfg`` (ValueError naming the field, law
untouched) and stages its RECONFIGURABLE_FIELDS; the next ``step`` takes them
over before it reads anything (gain sets through the kernels' bumpless
``set_gains``, event EV_RECONFIGURED).  BOOT_FIELDS wait for the next boot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from governor_fw.control.analog import AnalogPID, analog_to_pid
from governor_fw.control.codes import (  # the numbers live in codes.py; re-exported here
    ALGORITHM_ANALOG, ALGORITHM_INCREMENTAL, ALGORITHM_NAMES, ALGORITHM_POSITIONAL,
    ALGORITHM_PSEUDO_INCREMENTAL,
    CMD_ADAPTIVE_OFF, CMD_ADAPTIVE_ON, CMD_ALGORITHM_ANALOG, CMD_ALGORITHM_INCREMENTAL,
    CMD_ALGORITHM_POSITIONAL, CMD_ALGORITHM_PSEUDO_INCREMENTAL, CMD_CONTROL_FREQUENCY,
    CMD_CONTROL_OPENING, CMD_CONTROL_POWER, CMD_ESTOP, CMD_ESTOP_RESET, CMD_FAULT_RESET,
    CMD_IDENT_START, CMD_IDENT_STOP, CMD_NONE, CMD_START, CMD_STOP,
    CONTROL_NONE, CONTROL_OPENING,
    EV_ALGORITHM_SWITCH, EV_COMMAND_ACCEPTED, EV_COMMAND_REJECTED, EV_FAULT_CLEARED,
    EV_FAULT_RAISED, EV_GAINS_CHANGED, EV_IDENT_ABORTED, EV_IDENT_DONE, EV_IDENT_STARTED,
    EV_OPENING_LIMIT, EV_RECONFIGURED, EV_SPEED_SOURCE_GRID, EV_START_FAILED, EV_STUNE_RETUNED,
    EV_SYNC_PERMIT,
    GAINS_ADAPTIVE, GAINS_GRID, GAINS_NO_LOAD, GAINS_POWER,
    FAULT_BLADE_FEEDBACK, FAULT_GATE_FEEDBACK, FAULT_GRID_FREQ, FAULT_HEAD_SIGNAL, FAULT_IO,
    FAULT_KERNEL, FAULT_NAN_INPUT, FAULT_OVERSPEED, FAULT_POWER_SIGNAL, FAULT_SETPOINT,
    FAULT_SPEED_LOST, FAULT_SPEED_SIGNAL, FAULT_START_FAILURE, GOVERNOR_FAULT_MASK,
    IDENT_OFF, IDENT_OPEN_LOOP,
    MODE_EMERGENCY_STOP, MODE_GRID_FREQUENCY, MODE_GRID_OPENING, MODE_GRID_POWER,
    MODE_LOAD_REJECTION, MODE_NO_LOAD, MODE_NORMAL_STOP, MODE_STARTING, MODE_STOPPED,
)
from governor_fw.control.config import (  # re-exported for old importers
    BOOT_FIELDS, RECONFIGURABLE_FIELDS, SELFTUNE_FIELDS, ConfigFieldError, GovernorConfig,
)
from governor_fw.control.ident_test import IdentTest
from governor_fw.control.modes import ModeMachine, is_grid_mode
from governor_fw.control.pid import IncrementalPID, PositionalPID, PseudoIncrementalPID
from governor_fw.control.selftune import SelfTuner
from governor_fw.control.signal import (ArtificialDeadBand, FrequencyDeadBand, Limiter, OpeningLimit,
                                        RateLimiter, SignalHold)

__all__ = [
    "GovernorConfig", "ConfigFieldError", "GovernorInputs", "GovernorOutputs", "GovernorLaw",
    "ALGORITHM_POSITIONAL", "ALGORITHM_INCREMENTAL", "ALGORITHM_PSEUDO_INCREMENTAL",
    "ALGORITHM_ANALOG", "ALGORITHM_NAMES",
    "CMD_NONE", "CMD_START", "CMD_STOP", "CMD_ESTOP", "CMD_ESTOP_RESET",
    "CMD_CONTROL_OPENING", "CMD_CONTROL_POWER", "CMD_CONTROL_FREQUENCY",
    "CMD_ALGORITHM_POSITIONAL", "CMD_ALGORITHM_INCREMENTAL",
    "CMD_ALGORITHM_PSEUDO_INCREMENTAL", "CMD_ALGORITHM_ANALOG",
    "CMD_ADAPTIVE_ON", "CMD_ADAPTIVE_OFF", "CMD_FAULT_RESET", "CMD_IDENT_START", "CMD_IDENT_STOP",
    "FAULT_SPEED_SIGNAL", "FAULT_GRID_FREQ", "FAULT_GATE_FEEDBACK",
    "FAULT_BLADE_FEEDBACK", "FAULT_POWER_SIGNAL", "FAULT_HEAD_SIGNAL",
    "FAULT_SETPOINT", "FAULT_NAN_INPUT", "FAULT_KERNEL", "FAULT_START_FAILURE",
    "FAULT_OVERSPEED", "FAULT_IO", "FAULT_SPEED_LOST", "GOVERNOR_FAULT_MASK",
    "EV_ALGORITHM_SWITCH", "EV_GAINS_CHANGED", "EV_SPEED_SOURCE_GRID",
    "EV_COMMAND_REJECTED", "EV_FAULT_RAISED", "EV_FAULT_CLEARED",
    "EV_SYNC_PERMIT", "EV_OPENING_LIMIT", "EV_COMMAND_ACCEPTED", "EV_RECONFIGURED",
    "EV_IDENT_STARTED", "EV_IDENT_DONE", "EV_IDENT_ABORTED", "EV_STUNE_RETUNED",
    "RECONFIGURABLE_FIELDS", "BOOT_FIELDS", "SELFTUNE_FIELDS",
]

_INF = math.inf


@dataclass(slots=True)
class GovernorInputs:
    """One tick of inputs (pu; each analog with its ``*_valid`` flag from the HAL)."""

    speed: float = 0.0             # unit frequency / rated
    speed_valid: bool = True
    grid_freq: float = 1.0         # grid frequency / rated
    grid_freq_valid: bool = True
    gate: float = 0.0              # measured guide-vane stroke 0..1
    gate_valid: bool = True
    blade: float = 0.0             # measured runner-blade stroke 0..1
    blade_valid: bool = True
    power: float = 0.0             # active power, pu of rated
    power_valid: bool = True
    head: float = 1.0              # pu of rated head
    head_valid: bool = True
    power_setpoint: float = 0.0    # Pc from the LCU, pu
    power_setpoint_valid: bool = True
    freq_setpoint: float = 1.0     # X0 from the LCU, pu
    freq_setpoint_valid: bool = True
    breaker_closed: bool = False
    start_request: bool = False
    stop_request: bool = False
    estop_request: bool = False
    estop_reset_request: bool = False
    control_mode_request: int = CONTROL_NONE   # CONTROL_* (codes.py), CONTROL_NONE = no request
    command: int = CMD_NONE        # pending command code (CMD_*), 0 = none
    io_faults: int = 0             # bit mask from the HAL


@dataclass(slots=True)
class GovernorOutputs:
    """One tick of outputs (pu, DO bits, codes)."""

    gate_cmd: float = 0.0
    blade_cmd: float = 0.0
    emergency_shutdown: bool = False
    speed_relay_95: bool = False
    speed_relay_5: bool = False
    governor_fault: bool = False
    ready: bool = False
    sync_permit: bool = False
    mode: int = MODE_STOPPED
    control_mode: int = CONTROL_OPENING
    algorithm: int = ALGORITHM_POSITIONAL
    error: float = 0.0             # e(k) fed to the kernel, pu
    speed: float = 0.0             # speed measurement used (pu), NaN-free
    freq_setpoint: float = 1.0     # active X0 (after tracking / ramp), pu
    power_setpoint: float = 0.0    # active Pc (after ramp), pu
    opening_limit: float = 0.0     # active opening limit, pu
    kp: float = 0.0                # active gains (Kp, T_I s, T_D s)
    ti: float = 0.0
    td: float = 0.0
    faults: int = 0
    events: int = 0
    ident_test: int = IDENT_OFF    # identification test state IDENT_* (codes.py)


class _Tick:
    """What one tick's phases hand each other (allocated once, overwritten every tick)."""

    __slots__ = ("events", "faults", "breaker", "speed", "speed_known", "freq_term", "start",
                 "stop", "estop", "reset", "control_request", "y_prev", "grid_mode", "running",
                 "regulated", "x0", "pc", "limit", "error", "d_input", "hold", "gate_cmd", "blade_cmd")

    def __init__(self) -> None:
        self.events = 0                # event word of this tick (EV_*)
        self.faults = 0                # fault word of this tick (FAULT_*)
        self.breaker = False           # generator breaker closed (DI)
        self.speed = 0.0               # X, the speed measurement used, pu
        self.speed_known = False       # a usable speed measurement exists
        self.freq_term = False         # the error has a frequency term
        self.start = False             # requests of this tick (DI or command)
        self.stop = False
        self.estop = False
        self.reset = False
        self.control_request = CONTROL_NONE
        self.y_prev = 0.0              # gate command the kernel continues from, pu
        self.grid_mode = False
        self.running = False           # the opening limit acts
        self.regulated = False         # the regulation kernel runs (no load, grid, load rejection)
        self.x0 = 0.0                  # active X0, pu (after tracking, ramp and test offsets)
        self.pc = 0.0                  # active Pc, pu
        self.limit = 0.0               # active opening limit, pu
        self.error = 0.0               # e(k), pu
        self.d_input = 0.0             # m(k) = -X, the derivative on measurement's input, pu
        self.hold = False              # gate held (gate feedback lost)
        self.gate_cmd = 0.0            # Y before the output limits, pu
        self.blade_cmd = 0.0           # runner-blade command, pu


class GovernorLaw:
    """The control law; see the module docstring for the tick and policies."""

    __slots__ = (
        "config", "out", "modes", "T",
        "_kernels", "_pos", "_inc", "_pseudo", "_analog", "_alg",
        "_grid_gains", "_nl_gains", "_power_gains", "_gains_src", "_kp", "_ti", "_td",
        "_speed", "_grid", "_gate", "_blade", "_power", "_head", "_pc_in", "_x0_in",
        "_fdb", "_adb", "_x0_ramp", "_pc_ramp", "_start_ramp", "_stop_ramp",
        "_opening_limit", "_stroke_limit",
        "_gate_cmd", "_faults", "_latched", "_speed_from_grid", "_sync",
        "_lim_active", "_adaptive_on", "_cmd_start", "_cmd_stop", "_cmd_estop",
        "_cmd_reset", "_cmd_ctrl", "_dy_max", "_ylc", "_ynl", "_yfl",
        "_staged", "_staged_gains", "_staged_hold", "_reconf_pending", "_ident", "_stune",
        "_tick",
    )

    def __init__(self, config: GovernorConfig) -> None:
        cfg = config.validate()
        self.config = cfg
        T = cfg.period
        self.T = T
        self.out = GovernorOutputs()
        lim = dict(out_min=cfg.gate_min, out_max=cfg.gate_max, rate_max=cfg.gate_rate_max)
        self._grid_gains = analog_to_pid(cfg.temporary_droop, cfg.dashpot_time, cfg.acceleration_time)
        self._nl_gains = analog_to_pid(cfg.no_load_temporary_droop, cfg.no_load_dashpot_time,
                                       cfg.no_load_acceleration_time)
        self._power_gains = analog_to_pid(cfg.power_temporary_droop, cfg.power_dashpot_time,
                                          cfg.power_acceleration_time)
        kp, ti, td = self._nl_gains
        # derivative on the speed measurement (filtered, T_f = T_D/N) or, by default, on e(k)
        dfilt = cfg.derivative_filter if cfg.derivative_on_measurement else None
        self._pos = PositionalPID(kp, ti, td, T, derivative_filter=dfilt, **lim)
        self._inc = IncrementalPID(kp, ti, td, T, derivative_filter=dfilt, **lim)
        self._pseudo = PseudoIncrementalPID(kp, ti, td, T, follow_band=cfg.follow_band,
                                            derivative_filter=dfilt, **lim)
        self._analog = AnalogPID(0.0, cfg.no_load_temporary_droop, cfg.no_load_dashpot_time,
                                 cfg.no_load_acceleration_time, cfg.servo_time, T, **lim)
        self._kernels = (self._pos, self._inc, self._pseudo, self._analog)
        self._alg = cfg.algorithm
        self._gains_src = GAINS_NO_LOAD      # GAINS_* (codes.py): the set the kernel runs with
        self._kp, self._ti, self._td = kp, ti, td
        hold = int(round(cfg.signal_loss_time / T))
        self._speed = SignalHold(0.0, hold)
        self._grid = SignalHold(1.0, hold)
        self._gate = SignalHold(0.0, hold)
        self._blade = SignalHold(0.0, hold)
        self._power = SignalHold(0.0, hold)
        self._head = SignalHold(1.0, hold)
        self._pc_in = SignalHold(0.0, 0)
        self._x0_in = SignalHold(cfg.freq_setpoint_default, 0)
        self._pc_in.value = 0.0
        self._x0_in.value = cfg.freq_setpoint_default
        self._fdb = FrequencyDeadBand(cfg.frequency_dead_band)
        self._adb = ArtificialDeadBand(cfg.artificial_dead_band)
        self._x0_ramp = RateLimiter(cfg.freq_setpoint_rate, cfg.freq_setpoint_rate, T,
                                    cfg.freq_setpoint_default)
        self._pc_ramp = RateLimiter(cfg.power_setpoint_rate, cfg.power_setpoint_rate, T, 0.0)
        self._opening_limit = OpeningLimit(0.0, cfg.opening_limit_rate, T)
        self._stroke_limit = Limiter(cfg.gate_min, cfg.gate_max)
        self._start_ramp = RateLimiter(cfg.start_opening_rate, _INF, T, 0.0)
        self._stop_ramp = RateLimiter(_INF, cfg.normal_stop_rate, T, 0.0)
        self.modes = ModeMachine(T, start_release_speed=cfg.start_release_speed,
                                 start_timeout=cfg.start_timeout, stopped_speed=cfg.stopped_speed,
                                 load_rejection_power=cfg.load_rejection_power,
                                 load_rejection_gate=cfg.load_rejection_gate,
                                 load_rejection_band=cfg.load_rejection_band,
                                 load_rejection_settle_time=cfg.load_rejection_settle_time,
                                 control_mode=cfg.control_mode)
        self._dy_max = cfg.gate_rate_max * T
        self._ynl = cfg.no_load_gate
        self._yfl = cfg.full_load_gate
        self._ylc = 0.0
        self._adaptive_on = cfg.adaptive_enabled
        self._ident = IdentTest()
        self._ident.configure(cfg.ident_register_length, cfg.ident_clock_ticks, cfg.ident_amplitude,
                              cfg.ident_seed, cfg.ident_loop, cfg.ident_periods, cfg.ident_speed_band,
                              GOVERNOR_FAULT_MASK, hold)
        self._stune = SelfTuner()
        self._configure_selftune(cfg)
        # reconfigure(): staging record and flag, allocated here once
        self._staged = GovernorConfig()
        self._staged_gains = (self._nl_gains, self._grid_gains, self._power_gains)
        self._staged_hold = hold
        self._reconf_pending = False
        self._tick = _Tick()
        self.reset()

    # ------------------------------------------------------------------
    def reset(self) -> None:
        """Back to STOPPED, gate closed, all kernels at 0."""
        for k in self._kernels:
            k.reset()
        self.modes.reset()
        self._gate_cmd = self.config.gate_min
        for k in self._kernels:
            k.track(self._gate_cmd)
        self._faults = 0
        self._latched = 0
        self._speed_from_grid = False
        self._sync = False
        self._lim_active = False
        self._cmd_start = self._cmd_stop = self._cmd_estop = self._cmd_reset = False
        self._cmd_ctrl = 0
        self._opening_limit.reset(0.0)
        self._x0_ramp.reset(self.config.freq_setpoint_default)
        self._pc_ramp.reset(0.0)
        self._ident.reset()
        self._stune.reset()
        self._set_gain_set(GAINS_NO_LOAD)

    # ------------------------------------------------------------------
    def reconfigure(self, config: GovernorConfig) -> None:
        """Stage a new configuration; the next :meth:`step` takes it over, bumplessly.

        Call from the background work, between ticks (never from inside a
        tick).  ``config`` is validated first (:meth:`GovernorConfig.validate`
        plus the rules of a running law: the same ``period``, an adaptive
        table while the adaptive gains are in use); a ValueError naming the
        field leaves the law exactly as it was, including an earlier staged
        configuration.  Accepted, its RECONFIGURABLE_FIELDS are copied into
        the law's staging record (allocated at init; the derived gain sets
        and the signal-hold count are computed here, outside the tick) and
        the next step, before anything else, copies them into ``config``,
        pushes the dead bands, follow band, hold times and mode thresholds into
        their blocks and re-applies the active gain set through the kernel's
        bumpless ``set_gains`` (the gate command stays continuous); that tick
        reports EV_RECONFIGURED.  BOOT_FIELDS keep their running values
        (``config`` says what runs); they take effect when the firmware
        builds a new law at the next boot.  A second call before the next
        tick replaces the staged configuration.

        C equivalent: ``int gov_reconfigure(gov_law_t *law, const gov_config_t *cfg)``
        returning 0 or the number of the refused field, the staged record
        and a pending flag inside ``gov_law_t``.
        """
        cfg = config.validate()
        if cfg.period != self.T:
            raise ConfigFieldError("period", f"{cfg.period!r} s differs from the running "
                                             f"law's {self.T!r} s (the period is fixed at boot)")
        if cfg.adaptive_table is None and (self._adaptive_on or self.config.adaptive_enabled):
            raise ConfigFieldError("adaptive_table", "None while the adaptive gain table "
                                                     "is in use (switch it off first)")
        gains = (analog_to_pid(cfg.no_load_temporary_droop, cfg.no_load_dashpot_time,
                               cfg.no_load_acceleration_time),
                 analog_to_pid(cfg.temporary_droop, cfg.dashpot_time, cfg.acceleration_time),
                 analog_to_pid(cfg.power_temporary_droop, cfg.power_dashpot_time,
                               cfg.power_acceleration_time))
        self._reconf_pending = False        # the staging record is being written
        st = self._staged
        for name in RECONFIGURABLE_FIELDS:
            setattr(st, name, getattr(cfg, name))
        self._staged_gains = gains
        self._staged_hold = int(round(cfg.signal_loss_time / self.T))
        self._reconf_pending = True         # last: the next tick takes the whole record

    @property
    def reconfigure_pending(self) -> bool:
        """True between an accepted :meth:`reconfigure` and the tick that applies it."""
        return self._reconf_pending

    def _take_staged(self) -> None:
        """Start of a tick: the staged configuration becomes the running one."""
        self._reconf_pending = False
        cfg = self.config
        st = self._staged
        for name in RECONFIGURABLE_FIELDS:
            setattr(cfg, name, getattr(st, name))
        self._nl_gains, self._grid_gains, self._power_gains = self._staged_gains
        self._fdb.width = cfg.frequency_dead_band
        self._adb.width = cfg.artificial_dead_band
        self._pseudo.follow_band = cfg.follow_band
        hold = self._staged_hold
        self._speed.hold_ticks = hold
        self._grid.hold_ticks = hold
        self._gate.hold_ticks = hold
        self._blade.hold_ticks = hold
        self._power.hold_ticks = hold
        self._head.hold_ticks = hold
        mm = self.modes
        mm.start_release_speed = cfg.start_release_speed
        mm.stopped_speed = cfg.stopped_speed
        mm.load_rejection_power = cfg.load_rejection_power
        mm.load_rejection_gate = cfg.load_rejection_gate
        mm.load_rejection_band = cfg.load_rejection_band
        if self._gains_src != GAINS_ADAPTIVE:   # the adaptive table sets its own gains
            self._set_gain_set(self._gains_src)
        # identification test: settings for the next start (validated with the config)
        self._ident.configure(cfg.ident_register_length, cfg.ident_clock_ticks, cfg.ident_amplitude,
                              cfg.ident_seed, cfg.ident_loop, cfg.ident_periods, cfg.ident_speed_band,
                              GOVERNOR_FAULT_MASK, hold)
        # self-tuning: new settings restart the estimator; unchanged ones keep it running
        stn = self._stune
        if stn.enabled != cfg.selftune_enabled or stn.turbine.forgetting != cfg.selftune_forgetting \
                or stn.decimation != cfg.selftune_decimation \
                or stn.excitation_min != cfg.selftune_excitation_min \
                or stn.covariance_max != cfg.selftune_covariance_max \
                or stn.min_updates != cfg.selftune_min_updates or stn.zeta != cfg.selftune_zeta \
                or stn.servo_time != cfg.selftune_servo_time or stn.kp_min != cfg.selftune_kp_min \
                or stn.kp_max != cfg.selftune_kp_max or stn.ki_min != cfg.selftune_ki_min \
                or stn.ki_max != cfg.selftune_ki_max or stn.step_max != cfg.selftune_step_max:
            self._configure_selftune(cfg)
        elif stn.prbs_amplitude != cfg.selftune_prbs_amplitude \
                or stn.prbs.clock_ticks != cfg.selftune_prbs_clock:
            stn.configure_prbs(cfg.selftune_prbs_amplitude, cfg.selftune_prbs_clock)

    def _configure_selftune(self, cfg: GovernorConfig) -> None:
        self._stune.configure(cfg.selftune_enabled, cfg.period, cfg.selftune_forgetting,
                              cfg.selftune_decimation, cfg.selftune_excitation_min,
                              cfg.selftune_covariance_max, cfg.selftune_min_updates, cfg.selftune_zeta,
                              cfg.selftune_servo_time, cfg.selftune_kp_min, cfg.selftune_kp_max,
                              cfg.selftune_ki_min, cfg.selftune_ki_max, cfg.selftune_step_max,
                              cfg.selftune_prbs_amplitude, cfg.selftune_prbs_clock)

    @property
    def selftuner(self) -> SelfTuner:
        """The self-tuning governor's state record (read-only use: telemetry, trace)."""
        return self._stune

    # ------------------------------------------------------------------
    @staticmethod
    def _mode_gain_set(mode: int) -> int:
        """The named gain set (GAINS_*) of a mode."""
        if mode == MODE_GRID_POWER:
            return GAINS_POWER
        if mode == MODE_GRID_OPENING or mode == MODE_GRID_FREQUENCY:
            return GAINS_GRID
        return GAINS_NO_LOAD

    def _set_gain_set(self, src: int) -> None:
        """Apply the named set GAINS_NO_LOAD, GAINS_GRID or GAINS_POWER (its Kp, T_I, T_D)."""
        if src == GAINS_NO_LOAD:
            kp, ti, td = self._nl_gains
        elif src == GAINS_POWER:
            kp, ti, td = self._power_gains
        else:
            kp, ti, td = self._grid_gains
        self._apply_gains(src, kp, ti, td)

    def _apply_gains(self, src: int, kp: float, ti: float, td: float) -> None:
        """The one path by which gains reach the active kernel (bumpless): set ``src``
        (GAINS_*) with Kp, T_I s, T_D s.  The analog structure takes a named set as its
        own b_t, T_d, T_n and the adaptive table's gains through pid_to_analog; gains
        with no analog realisation leave it as it was (source still GAINS_ADAPTIVE)."""
        self._gains_src = src
        alg = self._alg
        if alg == ALGORITHM_ANALOG:
            an = self._analog
            cfg = self.config
            if src == GAINS_NO_LOAD:
                an.set_analog(cfg.no_load_temporary_droop, cfg.no_load_dashpot_time,
                              cfg.no_load_acceleration_time, servo_time=cfg.servo_time)
            elif src == GAINS_POWER:
                an.set_analog(cfg.power_temporary_droop, cfg.power_dashpot_time,
                              cfg.power_acceleration_time, servo_time=cfg.servo_time)
            elif src == GAINS_GRID:
                an.set_analog(cfg.temporary_droop, cfg.dashpot_time,
                              cfg.acceleration_time, servo_time=cfg.servo_time)
            elif not an.set_gains(kp, ti, td):
                return
        else:
            self._kernels[alg].set_gains(kp, ti, td)
        self._kp = kp
        self._ti = ti
        self._td = td

    def _take_over(self, y: float) -> None:
        k = self._kernels[self._alg]
        k.track(y)

    def _switch_algorithm(self, alg: int) -> None:
        if alg == self._alg:
            return
        self._alg = alg
        src = self._gains_src
        if src == GAINS_ADAPTIVE:
            # the mode's set first, then kept as the table's (its next update re-applies it)
            self._set_gain_set(self._mode_gain_set(self.modes.mode))
            self._apply_gains(GAINS_ADAPTIVE, self._kp, self._ti, self._td)
        else:
            self._set_gain_set(src)
        self._take_over(self._gate_cmd)

    # ------------------------------------------------------------------
    def step(self, inp: GovernorInputs) -> GovernorOutputs:
        """One control-law tick: the phases in order, over the tick record ``_tick``."""
        tk = self._tick
        tk.events = 0
        if self._reconf_pending:
            self._take_staged()
            tk.events = EV_RECONFIGURED
        self._read_inputs(inp)
        self._select_speed()
        self._decode_command(inp)
        self._step_modes()
        if self.modes.changed:
            self._take_over_on_change()
        self._set_points()
        self._ident_and_selftune()
        self._error_signal()
        self._gains()
        self._gate_command()
        self._limit_output()
        self._kaplan_cam()
        return self._publish()

    def _read_inputs(self, inp: GovernorInputs) -> None:
        """1. Inputs: last-good hold of each analog and set point; the input fault bits;
        the previous gate command."""
        tk = self._tick
        sp = self._speed
        sp.update(inp.speed, inp.speed_valid)
        gr = self._grid
        gr.update(inp.grid_freq, inp.grid_freq_valid)
        ga = self._gate
        ga.update(inp.gate, inp.gate_valid)
        bl = self._blade
        bl.update(inp.blade, inp.blade_valid)
        pw = self._power
        pw.update(inp.power, inp.power_valid)
        hd = self._head
        hd.update(inp.head, inp.head_valid)
        pci = self._pc_in
        pci.update(inp.power_setpoint, inp.power_setpoint_valid)
        x0i = self._x0_in
        x0i.update(inp.freq_setpoint, inp.freq_setpoint_valid)
        faults = 0
        if sp.nan or gr.nan or ga.nan or bl.nan or pw.nan or hd.nan or pci.nan or x0i.nan:
            faults |= FAULT_NAN_INPUT
        if sp.lost:
            faults |= FAULT_SPEED_SIGNAL
        if gr.lost:
            faults |= FAULT_GRID_FREQ
        if ga.lost:
            faults |= FAULT_GATE_FEEDBACK
        if bl.lost and self.config.cam is not None:
            faults |= FAULT_BLADE_FEEDBACK
        if pw.lost:
            faults |= FAULT_POWER_SIGNAL
        if hd.lost:
            faults |= FAULT_HEAD_SIGNAL
        if not (pci.ok and x0i.ok):
            faults |= FAULT_SETPOINT
        if inp.io_faults:
            faults |= FAULT_IO
        tk.faults = faults
        tk.breaker = bool(inp.breaker_closed)
        tk.y_prev = self._gate_cmd          # Y(k-1): the law's own gate command, noise-free

    def _select_speed(self) -> None:
        """2. Speed measurement X: the unit's, else the grid frequency (breaker closed), else none."""
        tk = self._tick
        sp = self._speed
        gr = self._grid
        tk.speed_known = True
        tk.freq_term = True
        if not sp.lost:
            tk.speed = sp.value
            self._speed_from_grid = False
        elif tk.breaker and not gr.lost:
            tk.speed = gr.value
            if not self._speed_from_grid:
                self._speed_from_grid = True
                tk.events |= EV_SPEED_SOURCE_GRID
        else:
            self._speed_from_grid = False
            tk.speed = sp.value
            tk.speed_known = False
            tk.faults |= FAULT_SPEED_LOST
            tk.freq_term = False            # no frequency term: the droop / power loop holds

    def _decode_command(self, inp: GovernorInputs) -> None:
        """3. The pending command (CMD_*) and the DI requests -> this tick's requests."""
        tk = self._tick
        cmd = inp.command
        # command pulses become one-tick levels so the machine sees an edge
        self._cmd_start = self._cmd_stop = self._cmd_reset = False
        if cmd != CMD_NONE:
            if cmd == CMD_START:
                self._cmd_start = True
            elif cmd == CMD_STOP:
                self._cmd_stop = True
            elif cmd == CMD_ESTOP:
                self._cmd_estop = True          # latched until a reset
            elif cmd == CMD_ESTOP_RESET:
                self._cmd_reset = True
                self._cmd_estop = False
            elif CMD_CONTROL_OPENING <= cmd <= CMD_CONTROL_FREQUENCY:
                self._cmd_ctrl = cmd - CMD_CONTROL_OPENING + CONTROL_OPENING
            elif CMD_ALGORITHM_POSITIONAL <= cmd <= CMD_ALGORITHM_ANALOG:
                alg = cmd - CMD_ALGORITHM_POSITIONAL
                if alg != self._alg:
                    self._switch_algorithm(alg)
                    tk.events |= EV_ALGORITHM_SWITCH
            elif cmd == CMD_ADAPTIVE_ON:
                if self.config.adaptive_table is None:
                    cmd = -1
                else:
                    self._adaptive_on = True
            elif cmd == CMD_ADAPTIVE_OFF:
                self._adaptive_on = False
            elif cmd == CMD_FAULT_RESET:
                self._latched = 0
            elif cmd == CMD_IDENT_START or cmd == CMD_IDENT_STOP:
                if not self._ident.command(cmd == CMD_IDENT_START, self.modes.mode):
                    cmd = -1
            else:
                cmd = -1
            tk.events |= EV_COMMAND_REJECTED if cmd == -1 else EV_COMMAND_ACCEPTED
        reset = inp.estop_reset_request
        if reset:
            self._cmd_estop = False             # a DI reset also clears a commanded estop
        tk.start = inp.start_request or self._cmd_start
        tk.stop = inp.stop_request or self._cmd_stop
        tk.estop = inp.estop_request or self._cmd_estop
        tk.reset = reset or self._cmd_reset
        ctrl_req = inp.control_mode_request
        if ctrl_req == CONTROL_NONE and self._cmd_ctrl:
            ctrl_req = self._cmd_ctrl
        tk.control_request = ctrl_req
        self._cmd_ctrl = 0

    def _step_modes(self) -> None:
        """4. Protections (overspeed, speed lost with the breaker open) and the mode machine."""
        tk = self._tick
        cfg = self.config
        mm = self.modes
        mode = mm.mode
        x = tk.speed
        speed_known = tk.speed_known
        if speed_known and x > cfg.overspeed_trip:
            self._latched |= FAULT_OVERSPEED
        running_open = (mode == MODE_STARTING or mode == MODE_NO_LOAD
                        or mode == MODE_LOAD_REJECTION) and not tk.breaker
        trip = (not speed_known and running_open) or \
            (speed_known and x > cfg.overspeed_trip)
        start_allowed = speed_known and not (tk.faults & (FAULT_GATE_FEEDBACK | FAULT_IO)) \
            and not self._latched
        pw = self._power
        mm.step(breaker_closed=tk.breaker, start=tk.start, stop=tk.stop, estop=tk.estop,
                estop_reset=tk.reset, control_mode_request=tk.control_request, speed=x,
                speed_known=speed_known, power=pw.value, power_known=not pw.lost,
                gate_cmd=self._gate_cmd, freq_setpoint=self._x0_ramp.value,
                trip=trip, start_allowed=start_allowed)
        if mm.events & EV_START_FAILED:
            self._latched |= FAULT_START_FAILURE
        tk.events |= mm.events
        tk.faults |= self._latched

    def _take_over_on_change(self) -> None:
        """5. A mode change: the new mode's gain set, ramps started from where the unit is,
        the kernel continuing from the previous gate command (or the measured stroke when
        the servomotor did not follow)."""
        tk = self._tick
        cfg = self.config
        mode = self.modes.mode
        y_prev = tk.y_prev
        ga = self._gate
        gate = ga.value
        y0 = y_prev
        if ga.ok and (gate - y_prev > cfg.follow_band or y_prev - gate > cfg.follow_band):
            y0 = gate
        gset = self._mode_gain_set(mode)
        if self._gains_src != gset and not (self._gains_src == GAINS_ADAPTIVE
                                            and gset != GAINS_NO_LOAD):
            self._set_gain_set(gset)
            tk.events |= EV_GAINS_CHANGED
        if is_grid_mode(mode):
            # set points start from where the unit is
            if mode == MODE_GRID_POWER:
                self._pc_ramp.reset(self._power.value)
            else:
                self._pc_ramp.reset((y0 - self._ynl) / (self._yfl - self._ynl))
        elif mode == MODE_NORMAL_STOP:
            self._stop_ramp.reset(y0)
        if mode == MODE_STARTING:
            self._start_ramp.reset(y0)
            self._opening_limit.reset(cfg.start_opening)
        elif mode == MODE_STOPPED or mode == MODE_EMERGENCY_STOP:
            self._opening_limit.reset(cfg.gate_min)
        self._take_over(y0)
        tk.y_prev = y0

    def _set_points(self) -> None:
        """6. Set points: X0 (frequency tracking at no load, ramp), Pc (ramp, grid modes) and
        the opening limit moving toward the mode's target."""
        tk = self._tick
        cfg = self.config
        mode = self.modes.mode
        gr = self._grid
        grid_mode = is_grid_mode(mode)
        if mode == MODE_NO_LOAD and cfg.frequency_tracking and not gr.lost \
                and -cfg.tracking_range <= gr.value - 1.0 <= cfg.tracking_range:
            x0_target = gr.value
        elif mode == MODE_LOAD_REJECTION:
            x0_target = cfg.freq_setpoint_default
        else:
            x0_target = self._x0_in.value
        tk.x0 = self._x0_ramp.step(x0_target)
        tk.pc = self._pc_ramp.step(self._pc_in.value) if grid_mode else self._pc_ramp.value
        # opening limit: moves toward the mode's target, acts in the running modes. The no-load
        # limit belongs to no-load operation only: with the breaker open a unit carrying load
        # (power, or its last good value, at or above the load-rejection threshold) is an
        # isolated unit and takes the grid limit, so it can pick up load beyond the no-load opening
        running = mode == MODE_STARTING or mode == MODE_NO_LOAD or grid_mode \
            or mode == MODE_LOAD_REJECTION
        isolated = mode == MODE_NO_LOAD and self._power.value >= cfg.load_rejection_power
        ol = self._opening_limit
        if mode == MODE_STARTING:
            tk.limit = ol.step(cfg.start_opening)
        elif grid_mode or isolated:
            tk.limit = ol.step(cfg.opening_limit)
        elif running:
            tk.limit = ol.step(cfg.no_load_opening_limit)
        else:
            tk.limit = ol.value
        tk.grid_mode = grid_mode
        tk.running = running

    def _ident_and_selftune(self) -> None:
        """6b. Identification test (ident_test.py: start / stop / abort, the PRBS of this tick)
        and the self-tuning governor (selftune.py: in power control with the adaptive table on
        and every signal it uses good; its optional PRBS goes on Pc)."""
        tk = self._tick
        mode = self.modes.mode
        idt = self._ident
        if idt.busy:
            tk.events |= idt.tick(mode, tk.faults, tk.speed, tk.x0, tk.y_prev)
            tk.x0 += idt.x0_offset
            tk.pc += idt.pc_offset
        stn = self._stune
        if stn.enabled:
            ga = self._gate
            pw = self._power
            hd = self._head
            if mode == MODE_GRID_POWER and self._adaptive_on and ga.ok and pw.ok and hd.ok \
                    and not (tk.faults & GOVERNOR_FAULT_MASK) and not idt.busy:
                cfg = self.config
                head = hd.value
                power = pw.value
                if stn.tick(ga.value, head, power, cfg.power_droop):
                    cfg.adaptive_table.retune(head, power, stn.kp_target, stn.ki_target, stn.step_max,
                                              stn.kp_min, stn.kp_max, stn.ki_min, stn.ki_max)
                    tk.events |= EV_STUNE_RETUNED
                tk.pc += stn.pc_offset
            else:
                stn.idle()

    def _error_signal(self) -> None:
        """7. Error e(k) in the regulated modes: frequency term through the two dead bands,
        plus the power droop e_p [Pc - P] or the stroke droop b_p [Yc - Y]."""
        tk = self._tick
        cfg = self.config
        mode = self.modes.mode
        grid_mode = tk.grid_mode
        e = 0.0
        m = 0.0
        hold = False
        regulated = mode == MODE_NO_LOAD or mode == MODE_LOAD_REJECTION or grid_mode
        if regulated:
            x0 = tk.x0
            pc = tk.pc
            xm = self._fdb.apply(x0, tk.speed)
            ef = x0 - xm if tk.freq_term else 0.0
            m = -xm if tk.freq_term else 0.0
            bp = 0.0
            droop = 0.0
            if mode == MODE_GRID_POWER:
                ef = self._adb.apply(ef)
                droop = cfg.power_droop * (pc - self._power.value)
            elif mode == MODE_GRID_OPENING:
                ef = self._adb.apply(ef)
                bp = cfg.permanent_droop
            elif mode == MODE_GRID_FREQUENCY:
                bp = cfg.permanent_droop
            ylc = self._ynl + pc * (self._yfl - self._ynl)
            self._ylc = ylc
            if self._alg == ALGORITHM_ANALOG:
                an = self._analog
                if an.permanent_droop != bp:
                    an.set_analog(an.temporary_droop, an.dashpot_time, an.derivative_time,
                                  permanent_droop=bp)
                an.stroke_setpoint = ylc
                e = ef + droop
            else:
                e = ef + droop + bp * (ylc - tk.y_prev)
            # gate feedback lost: hold the gate in no-load and grid operation
            if self._gate.lost and (mode == MODE_NO_LOAD or grid_mode):
                hold = True
        tk.error = e
        tk.d_input = m
        tk.hold = hold
        tk.regulated = regulated

    def _gains(self) -> None:
        """7b. Gains in the regulated modes: the adaptive table's in grid operation with the
        table on, else back to the mode's named set."""
        tk = self._tick
        if not tk.regulated:
            return
        if tk.grid_mode and self._adaptive_on:
            tab = self.config.adaptive_table
            pw = self._power
            if tab.update(self._head.value, pw.value if not pw.lost else tk.pc):
                if self._gains_src != GAINS_ADAPTIVE or tab.kp != self._kp or tab.ti != self._ti \
                        or tab.td != self._td:
                    if self._gains_src != GAINS_ADAPTIVE:
                        tk.events |= EV_GAINS_CHANGED
                    self._apply_gains(GAINS_ADAPTIVE, tab.kp, tab.ti, tab.td)
        elif self._gains_src == GAINS_ADAPTIVE:
            self._set_gain_set(self._mode_gain_set(self.modes.mode))
            tk.events |= EV_GAINS_CHANGED

    def _gate_command(self) -> None:
        """8. Gate command Y: the mode's own (closed, ramps, held, open-loop test) or the
        active regulation kernel's; a kernel fault or a non-finite result holds Y."""
        tk = self._tick
        cfg = self.config
        mode = self.modes.mode
        y_prev = tk.y_prev
        idt = self._ident
        kern_fault = False
        if mode == MODE_STOPPED:
            y = cfg.gate_min
            self._take_over(y)
        elif mode == MODE_EMERGENCY_STOP:
            y = cfg.gate_min
            self._take_over(y)
        elif mode == MODE_NORMAL_STOP:
            y = self._stop_ramp.step(cfg.gate_min)
            self._take_over(y)
        elif mode == MODE_STARTING:
            y = self._start_ramp.step(cfg.start_opening)
            self._take_over(y)
        elif tk.hold:
            y = y_prev
            self._take_over(y)
        elif idt.state == IDENT_OPEN_LOOP:
            y = idt.gate(y_prev, self._dy_max)     # held opening + PRBS, regulator tracking
            self._take_over(y)
        else:
            alg = self._alg
            e = tk.error
            m = tk.d_input
            if alg == ALGORITHM_POSITIONAL:
                y = self._pos.step(e, m)
                kern_fault = self._pos.fault
            elif alg == ALGORITHM_INCREMENTAL:
                self._inc.step(e, m)
                y = self._inc.accumulator
                kern_fault = self._inc.fault
            elif alg == ALGORITHM_PSEUDO_INCREMENTAL:
                ga = self._gate
                ym = ga.value if ga.ok else y_prev
                y = ym + self._pseudo.step(e, ym, m)
                kern_fault = self._pseudo.fault
            else:
                an = self._analog
                # the opening limit is an end stop of the analog servomotor
                limit = tk.limit
                an.out_max = limit if limit < cfg.gate_max else cfg.gate_max
                y = an.step(e)
                kern_fault = an.fault
        if kern_fault or y - y != 0.0:
            tk.faults |= FAULT_KERNEL
            if y - y != 0.0:
                y = y_prev
                self._take_over(y)
        tk.gate_cmd = y

    def _limit_output(self) -> None:
        """9. Opening limit (running modes) and the stroke limits; no wind-up behind the limit."""
        tk = self._tick
        y = tk.gate_cmd
        lim_hit = False
        if tk.running:
            ol = self._opening_limit
            y = ol.apply(y)
            lim_hit = ol.active
        y = self._stroke_limit.apply(y)
        if lim_hit and tk.regulated and not tk.hold and self._alg != ALGORITHM_ANALOG:
            self._take_over(y)      # no wind-up behind the opening limit
        if lim_hit and not self._lim_active:
            tk.events |= EV_OPENING_LIMIT
        self._lim_active = lim_hit
        self._gate_cmd = y

    def _kaplan_cam(self) -> None:
        """10. Runner-blade command from the Kaplan cam (0 for a Francis unit)."""
        tk = self._tick
        cam = self.config.cam
        if cam is not None:
            ga = self._gate
            tk.blade_cmd = cam.blade(ga.value if ga.ok else self._gate_cmd, self._head.value)
        else:
            tk.blade_cmd = 0.0

    def _publish(self) -> GovernorOutputs:
        """11. DO bits, sync permit, fault and event words into the output record."""
        tk = self._tick
        faults = tk.faults
        ev = tk.events
        cfg = self.config
        mode = self.modes.mode
        x = tk.speed
        gr = self._grid
        sync = (mode == MODE_NO_LOAD and self._speed.ok and not gr.lost
                and -cfg.sync_window < x - gr.value < cfg.sync_window
                and not (faults & GOVERNOR_FAULT_MASK))
        if sync and not self._sync:
            ev |= EV_SYNC_PERMIT
        self._sync = sync
        raised = faults & ~self._faults
        if raised:
            ev |= EV_FAULT_RAISED
        if self._faults & ~faults:
            ev |= EV_FAULT_CLEARED
        self._faults = faults
        gfault = (faults & GOVERNOR_FAULT_MASK) != 0

        out = self.out
        out.gate_cmd = self._gate_cmd
        out.blade_cmd = tk.blade_cmd
        out.emergency_shutdown = mode == MODE_EMERGENCY_STOP
        out.speed_relay_95 = tk.speed_known and x > cfg.speed_relay_high
        out.speed_relay_5 = tk.speed_known and x < cfg.speed_relay_low
        out.governor_fault = gfault
        out.ready = not gfault and mode != MODE_EMERGENCY_STOP
        out.sync_permit = sync
        out.mode = mode
        out.control_mode = self.modes.control_mode
        out.algorithm = self._alg
        out.error = tk.error
        out.speed = x
        out.freq_setpoint = tk.x0
        out.power_setpoint = tk.pc
        out.opening_limit = tk.limit
        out.kp = self._kp
        out.ti = self._ti
        out.td = self._td
        out.faults = faults
        out.events = ev
        out.ident_test = self._ident.state
        return out
