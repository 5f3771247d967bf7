"""GovernorLaw as a whole: configuration records and validation, the same
output record every tick, invalid/NaN inputs, algorithm switching, droop and
dead bands in grid operation, and closed-loop runs of all four structures on
the tiny unit of tests/support/unit_models.py."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from governor_fw.control import modes as M
from governor_fw.control.governor import (
    ALGORITHM_ANALOG, ALGORITHM_INCREMENTAL, ALGORITHM_POSITIONAL,
    ALGORITHM_PSEUDO_INCREMENTAL, CMD_ALGORITHM_ANALOG, CMD_ALGORITHM_INCREMENTAL,
    CMD_ALGORITHM_POSITIONAL, CMD_ALGORITHM_PSEUDO_INCREMENTAL, CMD_STOP,
    EV_ALGORITHM_SWITCH, EV_COMMAND_REJECTED, EV_RECONFIGURED, EV_SPEED_SOURCE_GRID, EV_SYNC_PERMIT,
    FAULT_GATE_FEEDBACK, FAULT_IO, FAULT_NAN_INPUT, FAULT_SETPOINT, FAULT_SPEED_SIGNAL,
    ConfigFieldError, GovernorConfig, GovernorInputs, GovernorLaw, GovernorOutputs,
)

from tests.support.alloc import assert_no_alloc
from tests.support.law_rig import T, Rig
from tests.support.unit_models import TinyUnit

ALGS = [ALGORITHM_POSITIONAL, ALGORITHM_INCREMENTAL, ALGORITHM_PSEUDO_INCREMENTAL,
        ALGORITHM_ANALOG]
CMDS = [CMD_ALGORITHM_POSITIONAL, CMD_ALGORITHM_INCREMENTAL,
        CMD_ALGORITHM_PSEUDO_INCREMENTAL, CMD_ALGORITHM_ANALOG]


# -- records and configuration ------------------------------------------------

def test_records_have_slots_and_defaults_validate():
    for rec in (GovernorConfig(), GovernorInputs(), GovernorOutputs()):
        assert not hasattr(rec, "__dict__")
    GovernorConfig().validate()
    GovernorConfig(period=0.01).validate()
    names = {f.name for f in dataclasses.fields(GovernorConfig)}
    assert {"permanent_droop", "temporary_droop", "dashpot_time", "acceleration_time",
            "power_droop", "artificial_dead_band", "opening_limit"} <= names


@pytest.mark.parametrize("field, value", [
    ("period", 0.0), ("period", math.nan), ("algorithm", 7), ("algorithm", True),
    ("temporary_droop", 0.0), ("dashpot_time", -1.0), ("acceleration_time", -0.1),
    ("permanent_droop", 0.9), ("power_droop", math.inf), ("gate_max", 1.5),
    ("gate_rate_max", 0.0), ("opening_limit", -0.1), ("start_opening", math.nan),
    ("overspeed_trip", 0.9), ("sync_window", -1e-3), ("control_mode", 0),
    ("frequency_tracking", 1), ("start_release_speed", "0.9"), ("no_load_gate", 0.99),
    ("signal_loss_time", 0.0), ("artificial_dead_band", 0.5),
])
def test_config_errors_name_the_field(field, value):
    cfg = GovernorConfig(**{field: value})
    with pytest.raises(ConfigFieldError, match=field) as exc:
        GovernorLaw(cfg)
    # .field is what params/boot.py reverts; a cross-field rule names the upper field of the pair
    assert exc.value.field == {"no_load_gate": "full_load_gate"}.get(field, field)
    assert isinstance(exc.value, ValueError)
    assert str(exc.value).startswith(f"GovernorConfig.{exc.value.field}: ")


def test_config_rejects_derivative_on_stroke_droop_loop():
    # b_p Kp T_D / T >= 1/2: the derivative would ring on the droop feedback
    with pytest.raises(ValueError, match="acceleration_time"):
        GovernorConfig(acceleration_time=0.5).validate()
    GovernorConfig(acceleration_time=0.5, permanent_droop=0.0).validate()


# field settings (b_t 0.4, T_d 6 s, T_n 1 s: Kp 2.92, T_D 0.857 s) with b_p 0.04: b_p Kp T_D / T = 5.0
FIELD_PID = dict(temporary_droop=0.4, dashpot_time=6.0, acceleration_time=1.0, permanent_droop=0.04)


def test_field_pid_settings_need_the_derivative_on_measurement():
    with pytest.raises(ConfigFieldError, match="acceleration_time") as exc:
        GovernorConfig(**FIELD_PID).validate()
    assert "PID_D_INPUT" in str(exc.value)
    GovernorConfig(**FIELD_PID, derivative_on_measurement=True).validate()
    for bad in (0.5, 101.0, math.nan):
        with pytest.raises(ConfigFieldError, match="derivative_filter"):
            GovernorConfig(derivative_filter=bad).validate()


@pytest.mark.parametrize("alg", ALGS[:3])
def test_field_pid_settings_with_the_derivative_on_measurement_regulate_stably(alg):
    """Grid opening control with the field settings: a grid-frequency step of -0.2 % settles on
    the droop line (Y = Yc + 0.002 / b_p), the gate without ringing (the filtered derivative sees
    the speed, not the droop feedback that rings at b_p Kp T_D / T >= 1/2)."""
    law = GovernorLaw(GovernorConfig(**FIELD_PID, derivative_on_measurement=True, algorithm=alg))
    u = TinyUnit(T_w=1.25, T_a=7.0)
    inp = GovernorInputs(power_setpoint=0.5)
    T = law.T
    g, modes_seen = [], set()
    for k in range(int(800.0 / T)):          # opening control settles with ~T_I / (Kp b_p) = 60 s
        t = k * T
        inp.start_request = 1.0 <= t < 1.2
        if abs(t - 60.0) < T / 2:
            u.sync_armed = True
        if abs(t - 450.0) < T / 2:
            u.grid = 0.998
        u.fill(inp)
        out = law.step(inp)
        modes_seen.add(out.mode)
        g.append(out.gate_cmd)
        u.step(T, out.gate_cmd, out.blade_cmd)
    assert out.mode == M.MODE_GRID_OPENING and M.MODE_NO_LOAD in modes_seen
    k0 = int(450.0 / T)
    ylc = law._ylc
    assert g[k0 - 1] == pytest.approx(ylc, abs=2e-3)                    # on the droop line before
    assert g[-1] == pytest.approx(ylc + 0.002 / 0.04, abs=2e-3)         # ... and after the step
    late = np.array(g[int(750.0 / T):])
    assert late.max() - late.min() < 1e-3                               # settled, no limit cycle
    steps = np.diff(g[k0 + 25:])     # after the filtered kick of the speed step itself (T_f = 0.11 s)
    assert np.abs(steps).max() < 5e-3                                   # no ringing tick to tick
    assert np.count_nonzero(np.diff(np.sign(steps[np.abs(steps) > 1e-6]))) < 20   # nor alternation


def test_same_output_record_every_tick():
    law = GovernorLaw(GovernorConfig())
    inp = GovernorInputs()
    out1 = law.step(inp)
    out2 = law.step(inp)
    assert out1 is out2 is law.out


@pytest.mark.parametrize("period", [0.02, 0.01])
def test_periods_work(period):
    r = Rig(period=period)
    r.grid(M.CONTROL_POWER)
    assert r.out.mode == M.MODE_GRID_POWER


# -- invalid and NaN inputs ---------------------------------------------------

def test_nan_inputs_never_reach_outputs_or_state():
    r = Rig()
    r.grid(M.CONTROL_POWER, power=0.5)
    g = r.out.gate_cmd
    bad = dict(speed=math.nan, grid_freq=math.inf, power=math.nan, head=math.nan,
               gate=math.nan, blade=math.nan, power_setpoint=math.nan, freq_setpoint=math.inf)
    saved = {k: getattr(r.inp, k) for k in bad}
    out = r.step(**bad)
    assert out.faults & FAULT_NAN_INPUT and out.faults & FAULT_SETPOINT
    for name in ("gate_cmd", "blade_cmd", "error", "speed", "freq_setpoint",
                 "power_setpoint", "kp", "ti", "td"):
        assert math.isfinite(getattr(out, name)), name
    assert abs(out.gate_cmd - g) < 1e-3
    r.step(3, **bad)
    for k, v in saved.items():
        setattr(r.inp, k, v)
    r.step(100)
    assert not r.out.faults & FAULT_NAN_INPUT
    assert math.isfinite(r.out.gate_cmd) and r.out.mode == M.MODE_GRID_POWER


def test_speed_lost_on_grid_switches_to_grid_frequency():
    r = Rig()
    r.grid(M.CONTROL_OPENING)
    r.step(int(r.cfg.signal_loss_time / r.cfg.period), speed_valid=False, grid_freq=1.001)
    out = r.step(2)
    assert out.mode == M.MODE_GRID_OPENING
    assert r.events & EV_SPEED_SOURCE_GRID
    assert out.faults & FAULT_SPEED_SIGNAL and out.governor_fault
    assert out.speed == pytest.approx(1.001)


def test_speed_and_grid_lost_on_grid_holds_droop_loop():
    r = Rig()
    r.grid(M.CONTROL_POWER, power=0.5)
    r.step(20, speed_valid=False, grid_freq_valid=False)
    out = r.step()
    assert out.mode == M.MODE_GRID_POWER and out.governor_fault
    # no frequency term: only the power loop remains
    assert out.error == pytest.approx(r.cfg.power_droop * (out.power_setpoint - 0.5))


@pytest.mark.parametrize("control", [M.CONTROL_OPENING, M.CONTROL_POWER])
def test_gate_feedback_lost_holds_gate_and_resumes_bumpless(control):
    r = Rig()
    r.grid(control, power=0.5)
    r.inp.power_setpoint = 0.9
    r.step(50)
    r.step(int(r.cfg.signal_loss_time / r.cfg.period) + 1, gate_valid=False)
    g_hold = r.out.gate_cmd
    out = r.step(100)
    assert out.faults & FAULT_GATE_FEEDBACK and out.governor_fault and not out.ready
    assert out.gate_cmd == g_hold
    out = r.step(gate_valid=True, gate=g_hold)
    assert abs(out.gate_cmd - g_hold) <= r.cfg.gate_rate_max * r.cfg.period
    r.step(100)
    assert not r.out.faults & FAULT_GATE_FEEDBACK
    # stop still closes with the feedback lost
    r.step(int(r.cfg.signal_loss_time / r.cfg.period) + 1, gate_valid=False)
    r.step(command=CMD_STOP)
    r.step(int(1.0 / (r.cfg.normal_stop_rate * r.cfg.period)) + 2)
    assert r.out.gate_cmd == 0.0


def test_io_faults_raise_governor_fault_and_block_start():
    r = Rig()
    out = r.step(io_faults=0x4)
    assert out.faults & FAULT_IO and out.governor_fault and not out.ready
    r.pulse("start_request")
    assert r.out.mode == M.MODE_STOPPED
    r.step(io_faults=0)
    r.pulse("start_request")
    assert r.out.mode == M.MODE_STARTING


def test_unknown_command_rejected():
    r = Rig()
    assert r.step(command=999).events & EV_COMMAND_REJECTED


def test_speed_relays():
    r = Rig()
    out = r.step(speed=0.02)
    assert out.speed_relay_5 and not out.speed_relay_95
    out = r.step(speed=0.97)
    assert out.speed_relay_95 and not out.speed_relay_5
    r.step(10, speed_valid=False)
    assert not r.out.speed_relay_95 and not r.out.speed_relay_5


# -- algorithm switching -------------------------------------------------------

@pytest.mark.parametrize("mode", [M.MODE_NO_LOAD, M.MODE_GRID_POWER])
def test_algorithm_switch_is_bumpless_through_all_forms(mode):
    r = Rig()
    r.goto(mode)
    r.step(50, speed=1.003, power_setpoint=0.7)
    for cmd, alg in zip(CMDS[1:] + CMDS[:1], ALGS[1:] + ALGS[:1]):
        g = r.out.gate_cmd
        out = r.step(command=cmd)
        assert out.algorithm == alg and out.events & EV_ALGORITHM_SWITCH
        assert abs(out.gate_cmd - g) < 5e-4, (alg, out.gate_cmd, g)
        r.step(50)
    assert r.max_gate_jump() <= r.cfg.gate_rate_max * r.cfg.period + 1e-9


def test_opening_limit_clips_without_windup():
    r = Rig(opening_limit=0.4)
    r.grid(M.CONTROL_POWER, power=0.2)
    r.step(3000, power_setpoint=1.0)          # wants far more than the limit
    assert r.out.gate_cmd == pytest.approx(0.4)
    # demand falls: the gate leaves the limit at once
    r.step(power_setpoint=0.0, power=1.2, speed=1.01, grid_freq=1.01)
    r.step(5)
    assert r.out.gate_cmd < 0.4 - 1e-3


def test_no_load_opening_limit_applies_in_no_load_operation_only():
    """NL_OPEN_LIMIT bounds the gate at no load and in load rejection; an isolated unit (breaker
    open, carrying load: power >= LR_POWER) takes the grid limit, so it picks up load beyond the
    no-load opening, and gives it back when the load goes."""
    r = Rig()
    cfg = r.cfg
    ramp = int((cfg.opening_limit - cfg.no_load_opening_limit) / cfg.opening_limit_rate / T) + 10
    r.no_load()
    r.step(ramp, speed=0.9, power=0.0)                   # unloaded, speed low: wants to open
    assert r.out.mode == M.MODE_NO_LOAD
    assert r.out.opening_limit == pytest.approx(cfg.no_load_opening_limit)
    assert r.out.gate_cmd == pytest.approx(cfg.no_load_opening_limit)
    r.step(speed=0.95, power=cfg.load_rejection_power - 1e-3)   # below the threshold: still no load
    assert r.out.opening_limit == pytest.approx(cfg.no_load_opening_limit)
    r.step(ramp, speed=0.9, power=0.6)                   # isolated, 60 % local load: more water
    assert r.out.mode == M.MODE_NO_LOAD
    assert r.out.opening_limit == pytest.approx(cfg.opening_limit)
    assert r.out.gate_cmd > cfg.no_load_opening_limit + 0.2
    r.step(ramp, speed=1.0, power=0.6, power_valid=False)  # transducer lost: the last good power holds
    assert r.out.opening_limit == pytest.approx(cfg.opening_limit)
    r.step(ramp, speed=1.05, power=0.0, power_valid=True)  # the local load is gone: back to no load
    assert r.out.opening_limit == pytest.approx(cfg.no_load_opening_limit)
    # load rejection: the no-load limit, whatever the power reading says
    lr = Rig()
    lr.load_rejection()
    lr.step(ramp, speed=1.02, power=0.6)
    assert lr.out.mode == M.MODE_LOAD_REJECTION
    assert lr.out.opening_limit == pytest.approx(cfg.no_load_opening_limit)


# -- grid operation: droop and dead bands ---------------------------------------

def test_artificial_dead_band_only_in_grid_and_measurement_band():
    r = Rig(artificial_dead_band=0.002, frequency_dead_band=0.0)
    r.grid(M.CONTROL_POWER, power=0.5)
    r.step(speed=1.0015, grid_freq=1.0015, power=0.5, power_setpoint=0.5)
    out = r.step()
    assert out.error == pytest.approx(0.0, abs=1e-12)
    out = r.step(speed=1.004, grid_freq=1.004)
    assert out.error == pytest.approx(-(0.004 - 0.002), abs=1e-9)
    # frequency control: no artificial dead band
    out = r.step(control_mode_request=M.CONTROL_FREQUENCY, speed=1.0015, grid_freq=1.0015)
    r.step(control_mode_request=0)
    assert r.out.mode == M.MODE_GRID_FREQUENCY
    out = r.step()
    ylc = r.law._ylc
    expected = -0.0015 + r.cfg.permanent_droop * (ylc - r.gates[-2])
    assert out.error == pytest.approx(expected, abs=1e-9)
    # measurement dead band: within the band the speed is taken as X0
    r2 = Rig(frequency_dead_band=0.001)
    r2.no_load()
    out = r2.step(speed=1.0008, grid_freq=1.0)
    assert out.error == pytest.approx(out.freq_setpoint - out.freq_setpoint)
    out = r2.step(speed=1.003)
    assert out.error == pytest.approx(out.freq_setpoint - 1.003)


def closed_loop(alg: int, *, period: float = 0.02, t_end: float = 330.0, **cfg):
    """start -> no load -> synchronize -> grid power control, Pc = 0.8 ->
    load rejection -> no load -> stop.  Returns (rows, config)."""
    cfg_ = GovernorConfig(algorithm=alg, period=period, **cfg)
    law = GovernorLaw(cfg_)
    u = TinyUnit()
    inp = GovernorInputs(power_setpoint=0.0)
    rows = []
    events = 0
    for k in range(int(t_end / period)):
        t = k * period
        inp.command = 0
        inp.start_request = 1.0 <= t < 1.2
        if abs(t - 60.0) < period / 2:
            u.sync_armed = True
        if abs(t - 70.0) < period / 2:
            inp.control_mode_request = M.CONTROL_POWER
            inp.power_setpoint = 0.8
        if abs(t - 200.0) < period / 2:
            u.breaker = False
        if abs(t - 300.0) < period / 2:
            inp.command = CMD_STOP
        u.fill(inp)
        out = law.step(inp)
        events |= out.events
        rows.append((t, out.mode, u.n, u.gate, out.gate_cmd, u.power, out.sync_permit))
        u.step(period, out.gate_cmd, out.blade_cmd)
    return rows, cfg_, events


@pytest.mark.parametrize("alg, period", [(a, 0.02) for a in ALGS]
                         + [(ALGORITHM_POSITIONAL, 0.01), (ALGORITHM_ANALOG, 0.01)])
def test_closed_loop_sequence_all_structures(alg, period):
    rows, cfg, events = closed_loop(alg, period=period)
    T = cfg.period
    by_t = {round(r[0], 2): r for r in rows}
    # no load, settled at rated speed
    assert by_t[55.0][1] == M.MODE_NO_LOAD and abs(by_t[55.0][2] - 1.0) < 5e-3
    assert events & EV_SYNC_PERMIT
    # grid, power control, power at set point (ramped, droop-corrected)
    assert by_t[195.0][1] == M.MODE_GRID_POWER
    assert by_t[195.0][5] == pytest.approx(0.8, abs=0.02)
    # load rejection: speed rise bounded, regains speed, back to no load
    lr = [r for r in rows if 200.0 <= r[0] < 300.0]
    assert any(r[1] == M.MODE_LOAD_REJECTION for r in lr)
    peak = max(r[2] for r in lr)
    assert 1.05 < peak < cfg.overspeed_trip
    assert by_t[295.0][1] == M.MODE_NO_LOAD and abs(by_t[295.0][2] - 1.0) < 5e-3
    assert rows[-1][1] in (M.MODE_NORMAL_STOP, M.MODE_STOPPED)
    # gate command continuous everywhere (bumpless), never outside 0..1
    g = [r[4] for r in rows]
    assert max(abs(b - a) for a, b in zip(g, g[1:])) <= cfg.gate_rate_max * T + 1e-9
    assert min(g) >= 0.0 and max(g) <= 1.0


def test_closed_loop_droop_share_on_grid_frequency_step():
    """Opening control on an infinite bus: a grid frequency rise of df lowers
    the gate by df / b_p (permanent droop on stroke) in steady state."""
    r = Rig()
    r.grid(M.CONTROL_OPENING, power=0.5)
    tau = r.cfg.temporary_droop * r.cfg.dashpot_time / r.cfg.permanent_droop
    r.step(int(12 * tau / r.cfg.period))
    g0 = r.out.gate_cmd
    df = 0.002
    r.step(int(12 * tau / r.cfg.period), speed=1.0 + df, grid_freq=1.0 + df)
    assert g0 - r.out.gate_cmd == pytest.approx(df / r.cfg.permanent_droop, rel=0.02)


def test_steady_tick_allocates_nothing():
    r = Rig()
    r.grid(M.CONTROL_POWER, power=0.5)
    r.step(200)
    law, inp = r.law, r.inp
    for _ in range(200):
        law.step(inp)

    def ticks(n):
        for _ in range(n):
            law.step(inp)

    assert_no_alloc(lambda: ticks(100), lambda: ticks(2000))


def test_frequency_tracking_and_sync_permit_window():
    r = Rig()
    r.no_load()
    cfg = r.cfg
    out = r.step(speed=1.0, grid_freq=1.01)
    assert not out.sync_permit
    # X0 ramps toward the grid frequency at freq_setpoint_rate
    x0 = out.freq_setpoint
    out = r.step()
    assert out.freq_setpoint - x0 == pytest.approx(cfg.freq_setpoint_rate * cfg.period)
    r.step(int(0.01 / (cfg.freq_setpoint_rate * cfg.period)) + 5)
    assert r.out.freq_setpoint == pytest.approx(1.01)
    out = r.step(speed=1.01 + 0.5 * cfg.sync_window)
    assert out.sync_permit and out.events & EV_SYNC_PERMIT
    out = r.step(speed=1.01 + 2.0 * cfg.sync_window)
    assert not out.sync_permit
    # grid frequency outside the tracking range: X0 goes back to the LCU set point
    r.step(int(0.02 / (cfg.freq_setpoint_rate * cfg.period)) + 5, grid_freq=1.08, speed=1.0)
    assert r.out.freq_setpoint == pytest.approx(r.inp.freq_setpoint)
    assert not r.out.sync_permit
    # no sync permit outside no-load
    r2 = Rig()
    r2.grid(M.CONTROL_OPENING)
    assert not r2.step(speed=1.0, grid_freq=1.0).sync_permit


def test_di_reset_clears_commanded_estop():
    from governor_fw.control.governor import CMD_ESTOP
    r = Rig()
    r.step(command=CMD_ESTOP)
    assert r.out.mode == M.MODE_EMERGENCY_STOP
    r.pulse("estop_reset_request")
    assert r.out.mode == M.MODE_STOPPED


# -- reconfiguration of a running law ------------------------------------------------------

def _power_ramp_run(alg: int, t_change: float | None, new: dict, *, t_end: float = 104.0,
                    refused: dict | None = None):
    """Start -> no load -> grid power control, Pc ramping to 0.8 from t = 70 s; at t_change
    the law is reconfigured with ``new`` fields (None: never).  Fast servomotor limits so a
    bump would show (gate_rate_max 10 pu/s).  Returns (gate_cmd per tick, outputs at t_change
    and the tick before, law)."""
    base = dict(algorithm=alg, gate_rate_max=10.0)
    law = GovernorLaw(GovernorConfig(**base))
    u = TinyUnit()
    inp = GovernorInputs(power_setpoint=0.0)
    T = law.T
    g, at = [], {}
    for k in range(int(t_end / T)):
        t = k * T
        inp.start_request = 1.0 <= t < 1.2
        if abs(t - 60.0) < T / 2:
            u.sync_armed = True
        if abs(t - 70.0) < T / 2:
            inp.control_mode_request = M.CONTROL_POWER
            inp.power_setpoint = 0.8
        if t_change is not None and abs(t - t_change) < T / 2:
            if refused is not None:
                with pytest.raises(ValueError, match=next(iter(refused))):
                    law.reconfigure(GovernorConfig(**dict(base, **refused)))
            else:
                law.reconfigure(GovernorConfig(**dict(base, **new)))
                assert law.reconfigure_pending
        u.fill(inp)
        out = law.step(inp)
        if t_change is not None and abs(t - t_change) < 1.5 * T:
            at[round(t - t_change, 6)] = (out.gate_cmd, out.kp, out.error, out.events, out.opening_limit)
        g.append(out.gate_cmd)
        u.step(T, out.gate_cmd, out.blade_cmd)
    return g, at, law


@pytest.mark.parametrize("alg", ALGS)
def test_reconfigure_is_bumpless_in_a_closed_loop(alg):
    """A new gain set during a power ramp (the error is not zero): gate_cmd at the reconfigured
    tick equals the unchanged law's to far less than the jump a non-bumpless change would cause
    (delta Kp * e), the new Kp acts from that tick, and limits/thresholds are taken over."""
    new = dict(power_temporary_droop=0.0625, opening_limit=0.9, sync_window=0.004, overspeed_trip=1.4)
    t_c = 100.0
    ref, ref_at, _ = _power_ramp_run(alg, None, {})
    g, at, law = _power_ramp_run(alg, t_c, new)
    k = int(round(t_c / law.T))
    assert g[:k] == ref[:k]                                   # identical until the change
    y_prev, kp_prev, e_prev, ev_prev, _ = at[-law.T]
    y, kp, e, ev, lim = at[0.0]
    assert not ev_prev & EV_RECONFIGURED and ev & EV_RECONFIGURED
    assert kp == pytest.approx(2.0 * kp_prev)                 # b_t halved: Kp doubled (PW set)
    assert law.config.power_temporary_droop == 0.0625 and law.config.opening_limit == 0.9
    assert law.config.sync_window == 0.004 and law.config.overspeed_trip == 1.4
    naive_bump = abs((kp - kp_prev) * e)                      # what a non-bumpless change adds
    assert naive_bump > 2e-4, "the test point must have an error for the bump to show"
    assert abs(y - ref[k]) < 0.05 * naive_bump, (y, ref[k], naive_bump)
    assert abs(y - y_prev) < abs(ref[k] - ref[k - 1]) + 0.05 * naive_bump
    # the loop stays regulated with the new set: gate continuous, no oscillation
    after = g[k:]
    assert max(abs(b - a) for a, b in zip(after, after[1:])) < 2e-3
    assert law.out.mode == M.MODE_GRID_POWER and law.out.opening_limit <= 0.9 + 1e-12


@pytest.mark.parametrize("bad, field", [
    (dict(period=0.01), "period"),                            # valid config, but not the running period
    (dict(temporary_droop=0.0), "temporary_droop"),
    (dict(acceleration_time=2.0), "acceleration_time"),       # the law's rule at this period
    (dict(sync_window=math.nan), "sync_window"),
])
def test_refused_reconfigure_leaves_the_law_untouched(bad, field):
    """A refused configuration changes nothing: the run continues tick for tick as without it,
    and an earlier staged configuration stays staged."""
    ref, _, _ = _power_ramp_run(ALGORITHM_POSITIONAL, None, {})
    g, at, law = _power_ramp_run(ALGORITHM_POSITIONAL, 100.0, {}, refused={field: bad[field]} | bad)
    assert g == ref
    assert not at[0.0][3] & EV_RECONFIGURED and not law.reconfigure_pending
    # staged A, refused B: A still applies at the next tick
    law2 = GovernorLaw(GovernorConfig())
    law2.reconfigure(GovernorConfig(sync_window=0.003))
    with pytest.raises(ConfigFieldError, match=field) as exc:
        law2.reconfigure(GovernorConfig(**bad))
    assert exc.value.field == field
    assert law2.reconfigure_pending and law2.config.sync_window == 0.002
    assert law2.step(GovernorInputs()).events & EV_RECONFIGURED and law2.config.sync_window == 0.003


def test_reconfigure_keeps_boot_fields_and_the_adaptive_rule():
    from governor_fw.control.adaptive import AdaptiveGainTable
    tab = AdaptiveGainTable([0.8, 1.2], [0.2, 1.0], [[2.0, 2.0], [2.0, 2.0]], [[0.4] * 2] * 2, [[0.0] * 2] * 2)
    law = GovernorLaw(GovernorConfig(adaptive_enabled=True, adaptive_table=tab))
    with pytest.raises(ValueError, match="adaptive"):
        law.reconfigure(GovernorConfig(adaptive_table=None))   # valid alone, not while the table is in use
    assert not law.reconfigure_pending
    law.reconfigure(GovernorConfig(adaptive_enabled=True, adaptive_table=tab, gate_rate_max=0.5, gate_max=0.9,
                                   algorithm=ALGORITHM_ANALOG, signal_loss_time=0.2, start_release_speed=0.8,
                                   frequency_dead_band=0.001))
    law.step(GovernorInputs())
    cfg = law.config
    assert (cfg.gate_rate_max, cfg.gate_max, cfg.algorithm) == (1.0, 1.0, ALGORITHM_POSITIONAL)   # boot fields
    assert law.out.algorithm == ALGORITHM_POSITIONAL          # the algorithm changes by command only
    assert cfg.signal_loss_time == 0.2 and law._speed.hold_ticks == 10       # live, pushed into the blocks
    assert law.modes.start_release_speed == 0.8 and law._fdb.width == 0.001


def test_repeated_reconfigurations_do_not_grow_memory():
    """Staging and taking over a configuration keeps no allocation beyond the staged gain sets
    (which replace the previous ones): memory does not grow over many reconfigurations."""
    r = Rig()
    r.grid(M.CONTROL_POWER, power=0.5)
    r.step(200)
    law, inp = r.law, r.inp
    cfgs = [GovernorConfig(power_temporary_droop=0.1 + 0.001 * (i % 7), sync_window=0.001 * (1 + i % 3))
            for i in range(400)]

    def reconfigure_and_tick(part):
        for c in part:
            law.reconfigure(c)
            law.step(inp)

    reconfigure_and_tick(cfgs[:50])
    # the law's own files: a firmware thread another test of this worker left running must not
    # count (seen once in CI: 74 bytes under xdist, never alone)
    assert_no_alloc(lambda: reconfigure_and_tick(cfgs[50:100]), lambda: reconfigure_and_tick(cfgs[100:]),
                    scope="governor_fw/control")
