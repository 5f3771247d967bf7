"""Mode state machine through the whole law: every transition, emergency
stop from every mode, load rejection from every grid mode, bumpless
take-over on each change.  Inputs are driven directly (ideal servomotor:
the measured gate is the last command) so each transition is isolated."""

from __future__ import annotations

import pytest

from governor_fw.control import modes as M
from governor_fw.control.governor import (
    CMD_CONTROL_FREQUENCY, CMD_CONTROL_OPENING, CMD_CONTROL_POWER, CMD_ESTOP,
    CMD_ESTOP_RESET, CMD_FAULT_RESET, CMD_START, CMD_STOP, FAULT_OVERSPEED,
    FAULT_SPEED_LOST, FAULT_START_FAILURE,
)
from tests.support.law_rig import T, Rig

ALL_MODES = list(range(9))


def test_mode_codes_and_names():
    assert M.MODE_NAMES[M.MODE_LOAD_REJECTION] == "load_rejection"
    assert len(M.MODE_NAMES) == 9
    assert [M.MODE_STOPPED, M.MODE_EMERGENCY_STOP] == [0, 8]


def test_stopped_to_starting_on_start_edge_only():
    r = Rig()
    out = r.step(5)
    assert out.mode == M.MODE_STOPPED and out.gate_cmd == 0.0 and out.ready
    out = r.step(start_request=True)
    assert out.mode == M.MODE_STARTING and out.events & M.EV_START
    # a held start request does not restart the unit after a stop
    r.step(speed=1.0)
    r.step(10)
    r.step(stop_request=True)
    assert r.out.mode == M.MODE_NORMAL_STOP
    r.step(stop_request=False, speed=0.0)
    r.step(400)
    assert r.out.mode == M.MODE_STOPPED
    r.step(50)
    assert r.out.mode == M.MODE_STOPPED


def test_start_command_starts_and_refused_without_speed():
    r = Rig()
    r.step(5, speed_valid=False)
    out = r.step(command=CMD_START)
    assert out.mode == M.MODE_STOPPED and out.events & M.EV_REQUEST_IGNORED
    r.step(5, speed_valid=True)
    out = r.step(command=CMD_START)
    assert out.mode == M.MODE_STARTING


def test_starting_opens_to_start_opening_at_start_rate_and_holds():
    r = Rig()
    r.starting()
    cfg = r.cfg
    n = int(cfg.start_opening / (cfg.start_opening_rate * T)) + 50
    r.step(n)
    g = r.gates
    assert max(g[i] - g[i - 1] for i in range(1, len(g))) <= cfg.start_opening_rate * T + 1e-12
    assert r.out.gate_cmd == pytest.approx(cfg.start_opening)
    assert r.out.mode == M.MODE_STARTING
    # speed rising but below the release speed: still held
    r.step(20, speed=cfg.start_release_speed - 0.01)
    assert r.out.mode == M.MODE_STARTING and r.out.gate_cmd == pytest.approx(cfg.start_opening)
    out = r.step(speed=cfg.start_release_speed)
    assert out.mode == M.MODE_NO_LOAD
    assert abs(out.gate_cmd - cfg.start_opening) < 1e-3      # bumpless hand-over


def test_start_timeout_stops_and_latches_start_failure():
    r = Rig(start_timeout=2.0)
    r.starting()
    r.step(int(2.0 / T) + 2)
    assert r.out.mode == M.MODE_NORMAL_STOP
    assert r.events & M.EV_START_FAILED
    assert r.out.faults & FAULT_START_FAILURE and r.out.governor_fault
    r.step(400)
    assert r.out.mode == M.MODE_STOPPED
    out = r.step(command=CMD_START)
    assert out.mode == M.MODE_STOPPED and out.events & M.EV_REQUEST_IGNORED
    r.step(command=CMD_FAULT_RESET)
    assert not r.out.faults & FAULT_START_FAILURE
    assert r.step(command=CMD_START).mode == M.MODE_STARTING


@pytest.mark.parametrize("mode", [M.MODE_STARTING, M.MODE_NO_LOAD, M.MODE_GRID_OPENING,
                                  M.MODE_GRID_POWER, M.MODE_GRID_FREQUENCY,
                                  M.MODE_LOAD_REJECTION])
def test_stop_from_running_modes_closes_at_normal_rate_then_stopped(mode):
    r = Rig()
    r.goto(mode)
    r.inp.speed = max(r.inp.speed, 0.5)   # turning
    out = r.step(stop_request=True)
    assert out.mode == M.MODE_NORMAL_STOP and out.events & M.EV_STOP
    g0 = r.gates[-2]
    r.step(stop_request=False)
    n = int(g0 / (r.cfg.normal_stop_rate * T)) + 5
    r.step(n)
    seg = r.gates[-n - 2:]
    assert all(seg[i - 1] - seg[i] <= r.cfg.normal_stop_rate * T + 1e-12 for i in range(1, len(seg)))
    assert r.out.gate_cmd == 0.0
    # stays in NORMAL_STOP until the unit has run down
    r.step(5, speed=0.3)
    assert r.out.mode == M.MODE_NORMAL_STOP
    out = r.step(speed=0.01, breaker_closed=False, power=0.0)
    assert out.mode == M.MODE_STOPPED
    assert r.max_gate_jump() <= r.cfg.gate_rate_max * T + 1e-9


@pytest.mark.parametrize("control", [M.CONTROL_OPENING, M.CONTROL_POWER, M.CONTROL_FREQUENCY])
def test_no_load_to_grid_at_breaker_closing(control):
    r = Rig()
    r.no_load()
    g_before = r.step(control_mode_request=control).gate_cmd
    out = r.step(breaker_closed=True, power=0.0)
    assert out.mode == M.MODE_GRID_OPENING + control - 1
    assert out.events & M.EV_BREAKER_CLOSED and out.events & M.EV_MODE_CHANGE
    assert out.control_mode == control
    assert abs(out.gate_cmd - g_before) < 1e-4
    gains = r.law._power_gains if control == M.CONTROL_POWER else r.law._grid_gains
    assert out.kp == pytest.approx(gains[0])                      # grid gain set
    r.step(100)
    assert r.max_gate_jump() <= r.cfg.gate_rate_max * T + 1e-9


def test_grid_control_mode_changes_by_request_and_command_bumpless():
    r = Rig()
    r.grid(M.CONTROL_OPENING, power=0.5)
    seq = [(dict(control_mode_request=M.CONTROL_POWER), M.MODE_GRID_POWER),
           (dict(control_mode_request=M.CONTROL_FREQUENCY), M.MODE_GRID_FREQUENCY),
           (dict(control_mode_request=M.CONTROL_OPENING), M.MODE_GRID_OPENING),
           (dict(control_mode_request=0, command=CMD_CONTROL_FREQUENCY), M.MODE_GRID_FREQUENCY),
           (dict(command=CMD_CONTROL_POWER), M.MODE_GRID_POWER),
           (dict(command=CMD_CONTROL_OPENING), M.MODE_GRID_OPENING)]
    for change, mode in seq:
        g_before = r.out.gate_cmd
        out = r.step(**change)
        assert out.mode == mode and out.events & M.EV_CONTROL_MODE_CHANGE
        assert abs(out.gate_cmd - g_before) < 1e-3
        r.step(30)
    assert r.max_gate_jump() <= r.cfg.gate_rate_max * T + 1e-9


def test_power_control_falls_back_to_opening_when_power_lost():
    r = Rig()
    r.grid(M.CONTROL_POWER)
    r.step(int(r.cfg.signal_loss_time / T) + 2, power_valid=False)
    assert r.out.mode == M.MODE_GRID_OPENING
    assert r.max_gate_jump() <= r.cfg.gate_rate_max * T + 1e-9


@pytest.mark.parametrize("control", [M.CONTROL_OPENING, M.CONTROL_POWER, M.CONTROL_FREQUENCY])
def test_load_rejection_from_every_grid_mode_then_no_load(control):
    r = Rig()
    r.grid(control, power=0.6)
    g_before = r.out.gate_cmd
    # the power transducer reads 0 as soon as the breaker opens
    out = r.step(breaker_closed=False, power=0.0, speed=1.03)
    assert out.mode == M.MODE_LOAD_REJECTION
    assert out.events & M.EV_LOAD_REJECTION and out.events & M.EV_BREAKER_OPENED
    assert abs(out.gate_cmd - g_before) <= r.cfg.gate_rate_max * T + 1e-9
    assert out.kp == pytest.approx(r.law._nl_gains[0])          # no-load gains
    r.step(20)
    assert r.out.gate_cmd < g_before                             # closing on overspeed
    # speed back in the band: NO_LOAD after the settle time
    r.step(int(r.cfg.load_rejection_settle_time / T) - 5, speed=1.0)
    assert r.out.mode == M.MODE_LOAD_REJECTION
    r.step(10)
    assert r.out.mode == M.MODE_NO_LOAD
    assert r.max_gate_jump() <= r.cfg.gate_rate_max * T + 1e-9


def test_breaker_opening_unloaded_goes_to_no_load():
    r = Rig()
    r.grid(M.CONTROL_OPENING, power=0.01)
    out = r.step(breaker_closed=False, power=0.0)
    assert out.mode == M.MODE_NO_LOAD and not out.events & M.EV_LOAD_REJECTION


def test_load_rejection_judged_on_gate_when_power_measurement_lost():
    r = Rig()
    r.grid(M.CONTROL_OPENING, power=0.6)
    r.step(int(r.cfg.signal_loss_time / T) + 2, power_valid=False)
    r.law._gate_cmd = 0.6   # loaded unit (gate well above no load)
    r.inp.gate = 0.6
    r.step()
    out = r.step(breaker_closed=False)
    assert out.mode == M.MODE_LOAD_REJECTION


@pytest.mark.parametrize("mode", ALL_MODES)
def test_emergency_stop_from_every_mode(mode):
    r = Rig()
    r.goto(mode)
    if mode == M.MODE_EMERGENCY_STOP:
        r.step(estop_request=False)
        assert r.out.mode == M.MODE_EMERGENCY_STOP and r.out.emergency_shutdown
        return
    out = r.step(estop_request=True)
    assert out.mode == M.MODE_EMERGENCY_STOP
    assert out.events & M.EV_ESTOP
    assert out.gate_cmd == 0.0 and out.emergency_shutdown and not out.ready
    # latched after the request pulse ends
    r.step(5, estop_request=False)
    assert r.out.mode == M.MODE_EMERGENCY_STOP and r.out.gate_cmd == 0.0


@pytest.mark.parametrize("mode", [M.MODE_NO_LOAD, M.MODE_GRID_POWER, M.MODE_LOAD_REJECTION])
def test_emergency_stop_by_command(mode):
    r = Rig()
    r.goto(mode)
    out = r.step(command=CMD_ESTOP)
    assert out.mode == M.MODE_EMERGENCY_STOP and out.emergency_shutdown


def test_emergency_stop_reset_rules():
    r = Rig()
    r.estop()
    # request still held: reset refused
    out = r.step(estop_reset_request=True)
    assert out.mode == M.MODE_EMERGENCY_STOP and out.events & M.EV_REQUEST_IGNORED
    # request released but unit still turning: refused
    r.step(estop_reset_request=False, estop_request=False)
    out = r.step(estop_reset_request=True)
    assert out.mode == M.MODE_EMERGENCY_STOP
    # standstill: reset accepted
    r.step(estop_reset_request=False, speed=0.0)
    out = r.step(estop_reset_request=True)
    assert out.mode == M.MODE_STOPPED and out.events & M.EV_ESTOP_RESET
    assert not out.emergency_shutdown
    # ESTOP command latches until CMD_ESTOP_RESET
    r.step(estop_reset_request=False)
    r.step(command=CMD_ESTOP)
    r.step(5)
    assert r.out.mode == M.MODE_EMERGENCY_STOP
    out = r.step(command=CMD_ESTOP_RESET)
    assert out.mode == M.MODE_STOPPED


def test_overspeed_trips_and_latches():
    r = Rig()
    r.no_load()
    out = r.step(speed=r.cfg.overspeed_trip + 0.01)
    assert out.mode == M.MODE_EMERGENCY_STOP
    assert out.faults & FAULT_OVERSPEED
    r.step(speed=0.0, estop_reset_request=True)
    assert r.out.mode == M.MODE_STOPPED
    assert r.out.faults & FAULT_OVERSPEED        # latched: no start until reset
    assert r.step(command=CMD_START).mode == M.MODE_STOPPED
    r.step(command=CMD_FAULT_RESET)
    assert r.step(command=CMD_START).mode == M.MODE_STARTING


@pytest.mark.parametrize("mode", [M.MODE_STARTING, M.MODE_NO_LOAD, M.MODE_LOAD_REJECTION])
def test_speed_lost_with_breaker_open_trips(mode):
    r = Rig()
    r.goto(mode)
    hold = int(r.cfg.signal_loss_time / T)
    r.step(hold, speed_valid=False)
    assert r.out.mode == mode                      # held last good value
    r.step(2)
    assert r.out.mode == M.MODE_EMERGENCY_STOP
    assert r.out.faults & FAULT_SPEED_LOST


def test_stop_command_and_requests_ignored_where_meaningless():
    r = Rig()
    r.normal_stop()
    out = r.step(command=CMD_START)
    assert out.mode == M.MODE_NORMAL_STOP and out.events & M.EV_REQUEST_IGNORED
    r = Rig()
    r.no_load()
    assert r.step(command=CMD_STOP).mode == M.MODE_NORMAL_STOP


def test_mode_machine_pure_unit():
    mm = M.ModeMachine(T, start_timeout=1.0, load_rejection_settle_time=0.1)
    kw = dict(breaker_closed=False, start=False, stop=False, estop=False, estop_reset=False,
              control_mode_request=0, speed=0.0, speed_known=True, power=0.0,
              power_known=True, gate_cmd=0.0, freq_setpoint=1.0, trip=False,
              start_allowed=True)
    assert mm.step(**kw) == M.MODE_STOPPED
    assert mm.step(**{**kw, "start": True}) == M.MODE_STARTING and mm.changed
    assert mm.step(**{**kw, "start": True, "speed": 0.95}) == M.MODE_NO_LOAD
    assert mm.step(**{**kw, "speed": 1.0, "control_mode_request": 2}) == M.MODE_NO_LOAD
    assert mm.control_mode == M.CONTROL_POWER
    assert mm.step(**{**kw, "speed": 1.0, "breaker_closed": True, "power": 0.5}) == M.MODE_GRID_POWER
    # power measurement unknown: power control impossible -> opening
    assert mm.step(**{**kw, "speed": 1.0, "breaker_closed": True, "power_known": False,
                      "gate_cmd": 0.5}) == M.MODE_GRID_OPENING
    assert mm.step(**{**kw, "speed": 1.0, "breaker_closed": False, "power_known": False,
                      "gate_cmd": 0.5}) == M.MODE_LOAD_REJECTION
    for _ in range(5):
        mm.step(**{**kw, "speed": 1.0})
    assert mm.mode == M.MODE_NO_LOAD
    assert mm.step(**{**kw, "speed": 1.0, "stop": True}) == M.MODE_NORMAL_STOP
    assert mm.step(**{**kw, "speed": 0.0, "gate_cmd": 0.0}) == M.MODE_STOPPED
    assert mm.step(**{**kw, "trip": True}) == M.MODE_EMERGENCY_STOP
    with pytest.raises(ValueError, match="control_mode"):
        M.ModeMachine(T, control_mode=7)
    with pytest.raises(ValueError, match="start_timeout"):
        M.ModeMachine(T, start_timeout=float("nan"))
