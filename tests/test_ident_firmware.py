"""The firmware's identification test mode: the PRBS generator (governor_fw/control/prbs.py) and the
law's test (ident_test.py): open loop on the gate, closed loop on the set points, start / stop /
abort, limits, status and events; and the bench side's copy of its definitions (hil/ident)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import max_len_seq

from governor_fw.control import modes as M
from governor_fw.control.governor import (CMD_IDENT_START, CMD_IDENT_STOP, EV_COMMAND_REJECTED,
                                          EV_IDENT_ABORTED, EV_IDENT_DONE, EV_IDENT_STARTED, GovernorConfig,
                                          GovernorLaw)
from governor_fw.control.ident_test import IDENT_CLOSED_LOOP, IDENT_OFF, IDENT_OPEN_LOOP
from governor_fw.control.prbs import PrbsState, prbs_init, prbs_reset, prbs_step
from tests.support.alloc import assert_no_alloc
from tests.support.law_rig import Rig


def _fw_bits(n, seed, count, clock=1, amp=1.0):
    st = PrbsState()
    prbs_init(st, n, clock, amp, seed)
    return np.array([prbs_step(st) for _ in range(count * clock)])


@pytest.mark.parametrize("n", range(3, 17))
def test_lfsr_is_scipys_max_len_seq(n):
    N = (1 << n) - 1
    for seed in (1, N, (0x5A5A % N) or 1):
        state = [(seed >> j) & 1 for j in range(n)]
        want = max_len_seq(n, state=state, length=min(2 * N, 4000))[0] * 2.0 - 1.0
        assert np.array_equal(_fw_bits(n, seed, want.size), want), (n, seed)


def test_m_sequence_period_balance_and_autocorrelation():
    n, N = 7, 127
    s = _fw_bits(n, 1, 2 * N)
    assert np.array_equal(s[:N], s[N:])                    # period 2^n - 1
    assert s[:N].sum() == 1.0                              # 2^(n-1) ones, 2^(n-1) - 1 zeros
    r = np.array([s[:N] @ np.roll(s[:N], j) for j in range(N)]) / N
    assert r[0] == 1.0 and np.allclose(r[1:], -1.0 / N)


def test_clock_holds_each_bit_and_reset_restarts():
    st = PrbsState()
    prbs_init(st, 5, 4, 0.03, 9)
    a = [prbs_step(st) for _ in range(40)]
    assert all(a[4 * i] == a[4 * i + j] for i in range(10) for j in range(4))
    assert set(a) == {0.03, -0.03}
    prbs_reset(st)
    assert [prbs_step(st) for _ in range(40)] == a


@pytest.mark.parametrize("args, word", [((2, 1, 0.1, 1), "register_length"), ((17, 1, 0.1, 1), "register_length"),
                                        ((5, 0, 0.1, 1), "clock"), ((5, 1, math.nan, 1), "amplitude"),
                                        ((5, 1, 0.1, 0), "seed"), ((5, 1, 0.1, 32), "seed")])
def test_prbs_init_refuses_bad_arguments(args, word):
    with pytest.raises(ValueError, match=word):
        prbs_init(PrbsState(), *args)


def test_bench_side_regenerates_the_firmwares_signal():
    from hil.ident import prbs as hp
    st = PrbsState()
    prbs_init(st, 6, 7, 0.05, 21)
    fw = np.array([prbs_step(st) for _ in range(6 * 63 * 7 // 2)])
    assert np.array_equal(hp.signal(6, 7, 0.05, 21, fw.size), fw)
    assert np.allclose(hp.autocorrelation(6, 0.05)[:3], [0.05 ** 2, -0.05 ** 2 / 63, -0.05 ** 2 / 63])


def test_bench_side_constants_match_the_firmware():
    from governor_fw.control import ident_test
    from governor_fw.params.table import find
    from hil.ident import record
    assert (record.EV_IDENT_STARTED, record.EV_IDENT_DONE, record.EV_IDENT_ABORTED) == \
        (ident_test.EV_IDENT_STARTED, ident_test.EV_IDENT_DONE, ident_test.EV_IDENT_ABORTED)
    for name, v in record.IDENT_DEFAULTS.items():
        assert find(name).default == pytest.approx(v), name
    assert record.LOOP_LABELS == {v: k for k, v in find("IDENT_LOOP").options.items()}
    assert (record.MODE_NO_LOAD, record.GRID_MODES) == (M.MODE_NO_LOAD, (M.MODE_GRID_OPENING, M.MODE_GRID_POWER,
                                                                           M.MODE_GRID_FREQUENCY))


# -- the law's test mode ---------------------------------------------------------------------------------
def _rig(**cfg):
    cfg.setdefault("ident_register_length", 4)
    cfg.setdefault("ident_clock_ticks", 3)
    cfg.setdefault("ident_amplitude", 0.02)
    cfg.setdefault("ident_periods", 2)
    cfg.setdefault("gate_rate_max", 10.0)
    return Rig(**cfg)


def test_open_loop_gate_is_held_opening_plus_prbs_then_regulator_takes_over():
    r = _rig(ident_seed=5)
    r.grid(M.CONTROL_OPENING, power=0.5)
    hold = r.out.gate_cmd
    out = r.step(command=CMD_IDENT_START)
    assert out.events & EV_IDENT_STARTED and out.ident_test == IDENT_OPEN_LOOP
    ticks = 2 * 15 * 3
    gates = [out.gate_cmd] + [r.step().gate_cmd for _ in range(ticks - 1)]
    want = hold + _fw_bits(4, 5, 30, clock=3, amp=0.02)
    assert np.allclose(gates, want, atol=1e-12)
    out = r.step()                                         # periods complete: the test ends
    assert out.events & EV_IDENT_DONE and out.ident_test == IDENT_OFF
    # bumpless hand-back: the regulator continues from the last test command
    assert abs(out.gate_cmd - gates[-1]) < 0.01
    assert r.out.mode == M.MODE_GRID_OPENING


def test_closed_loop_prbs_on_frequency_set_point_at_no_load_and_on_power_set_point_in_power_control():
    r = _rig(ident_loop=1, ident_periods=0)
    r.no_load()
    x0 = r.out.freq_setpoint
    out = r.step(command=CMD_IDENT_START)
    assert out.ident_test == IDENT_CLOSED_LOOP
    sps = [out.freq_setpoint] + [r.step().freq_setpoint for _ in range(44)]
    assert np.allclose(np.array(sps) - x0, _fw_bits(4, 1, 15, clock=3, amp=0.02), atol=1e-9)
    out = r.step(command=CMD_IDENT_STOP)
    assert out.events & EV_IDENT_DONE and out.freq_setpoint == pytest.approx(x0)
    r2 = _rig(ident_loop=1)
    r2.grid(M.CONTROL_POWER, power=0.5)
    r2.step(200)
    pc = r2.out.power_setpoint
    out = r2.step(command=CMD_IDENT_START)
    got = [out.power_setpoint] + [r2.step().power_setpoint for _ in range(8)]
    assert np.allclose(np.array(got) - pc, _fw_bits(4, 1, 3, clock=3, amp=0.02), atol=1e-9)


@pytest.mark.parametrize("cause", ["fault", "mode_change", "speed_band", "stop"])
def test_test_aborts_on_fault_mode_change_and_speed_band(cause):
    r = _rig(ident_periods=0)
    r.grid(M.CONTROL_OPENING, power=0.5) if cause == "mode_change" else r.no_load()
    r.step(command=CMD_IDENT_START)
    r.step(10)
    assert r.out.ident_test == IDENT_OPEN_LOOP
    if cause == "fault":
        out = r.step(io_faults=0x4)
    elif cause == "mode_change":
        out = r.step(breaker_closed=False, power=0.0)
    elif cause == "speed_band":
        out = r.step(speed=1.0 + 0.06)
    else:
        out = r.step(command=CMD_IDENT_STOP)
    assert out.ident_test == IDENT_OFF
    assert out.events & (EV_IDENT_DONE if cause == "stop" else EV_IDENT_ABORTED)


def test_start_refused_when_not_regulating_and_stop_without_test():
    r = _rig()
    out = r.step(command=CMD_IDENT_START)                  # stopped
    assert out.events & EV_COMMAND_REJECTED and out.ident_test == IDENT_OFF
    r.no_load()
    out = r.step(command=CMD_IDENT_STOP)
    assert out.events & EV_COMMAND_REJECTED
    r2 = _rig()
    r2.no_load()
    out = r2.step(command=CMD_IDENT_START, io_faults=0x1)  # a fault at the start: refused at once
    assert out.events & EV_IDENT_ABORTED and out.ident_test == IDENT_OFF


def test_open_loop_test_is_bounded_by_the_opening_limit():
    r = _rig(ident_amplitude=0.2, opening_limit=0.6, ident_periods=0)
    r.grid(M.CONTROL_OPENING, power=0.55)
    r.step(command=CMD_IDENT_START)
    gates = [r.step().gate_cmd for _ in range(60)]
    assert max(gates) <= 0.6 + 1e-12 and min(gates) < 0.6 - 0.1


def test_disabled_test_leaves_the_law_unchanged_and_running_test_allocates_nothing():
    a, b = _rig(), Rig(gate_rate_max=10.0)
    a.grid(M.CONTROL_POWER)
    b.grid(M.CONTROL_POWER)
    assert a.gates == b.gates
    a.law.config.ident_periods = 0
    a.law.reconfigure(a.law.config)
    a.step()
    a.step(command=CMD_IDENT_START)
    law, inp = a.law, a.inp
    for _ in range(900):      # counters past 256 (Python's small-int cache; uint32 in C)
        law.step(inp)
    assert law.out.ident_test == IDENT_OPEN_LOOP

    def ticks(n):
        for _ in range(n):
            law.step(inp)

    assert_no_alloc(lambda: ticks(100), lambda: ticks(500))


def test_settings_validated_with_the_config_and_taken_live():
    with pytest.raises(ValueError, match="ident_seed"):
        GovernorLaw(GovernorConfig(ident_register_length=4, ident_seed=16))
    with pytest.raises(ValueError, match="ident_amplitude"):
        GovernorLaw(GovernorConfig(ident_amplitude=0.0))
    r = _rig()
    r.no_load()
    cfg = GovernorConfig(**{f: getattr(r.cfg, f) for f in r.cfg.__slots__})
    cfg.ident_amplitude = 0.05
    r.law.reconfigure(cfg)
    hold = r.step().gate_cmd
    r.step(command=CMD_IDENT_START)
    assert abs(r.out.gate_cmd - hold) == pytest.approx(0.05)


def test_mavlink_unit_command_and_status():
    from governor_fw.telemetry import link
    assert link.UNIT_COMMANDS[6] == CMD_IDENT_START and link.UNIT_COMMANDS[7] == CMD_IDENT_STOP
    texts = {bit: text for bit, _sev, text in link.EVENT_TEXT}
    assert "ident" in texts[EV_IDENT_STARTED] and "ident" in texts[EV_IDENT_DONE]
    assert "ABORTED" in texts[EV_IDENT_ABORTED]


def test_a_signal_fault_aborts_only_when_it_outlasts_the_signal_loss_hold():
    r = _rig(ident_periods=0)
    r.grid(M.CONTROL_OPENING, power=0.5)
    r.step(command=CMD_IDENT_START)
    hold = int(round(r.cfg.signal_loss_time / r.cfg.period))
    r.step(hold, power_setpoint_valid=False)        # a late set-point frame: held, the test goes on
    out = r.step(power_setpoint_valid=True)
    assert out.ident_test == IDENT_OPEN_LOOP and not r.events & EV_IDENT_ABORTED
    out = r.step(hold + 1, power_setpoint_valid=False)
    assert out.ident_test == IDENT_OFF and r.events & EV_IDENT_ABORTED
