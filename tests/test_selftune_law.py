"""The self-tuning governor inside the control law: power control with the adaptive table on,
closed loop on a linear unit; off (the default) or outside power control it changes nothing."""

import pytest

from governor_fw.control import modes as M
from governor_fw.control.adaptive import AdaptiveGainTable
from governor_fw.control.governor import EV_STUNE_RETUNED, GovernorLaw
from governor_fw.control.selftune import STUNE_IDLE, STUNE_OFF
from governor_fw.control.tuning import power_pi_gains
from tests.support.alloc import assert_no_alloc
from tests.support.law_rig import Rig
from tests.support.unit_models import LinearUnit


def _table(kp=10.0, ki=20.0):
    return AdaptiveGainTable((0.8, 1.0, 1.2), (0.2, 0.6, 1.0), [[kp] * 3] * 3, [[ki] * 3] * 3, [[0.0] * 3] * 3)


def _rig(**kw):
    kw.setdefault("gate_rate_max", 10.0)
    return Rig(adaptive_table=_table(), adaptive_enabled=True, power_droop=0.04, **kw)


def _close_loop(r, unit, seconds, pc=0.3):
    """Run the law against the unit (the law's gate command drives its servomotor)."""
    inp = r.inp
    inp.power_setpoint = pc
    out = r.out
    gates, events = [], []
    for _ in range(int(seconds / r.cfg.period)):
        y, h, p = unit.step(out.gate_cmd)
        inp.gate, inp.head, inp.power = y, h, p
        out = r.law.step(inp)
        gates.append(out.gate_cmd)
        events.append(out.events)
    r.out = out
    return gates, events


def _grid_power(r, unit):
    r.grid(M.CONTROL_POWER, power=0.3)
    r.step(speed=1.0, grid_freq=1.0, gate=unit.y, head=0.6, power=0.3)
    assert r.out.mode == M.MODE_GRID_POWER


def test_self_tuning_retunes_the_cell_towards_the_rule_bumplessly():
    unit = LinearUnit()
    r = _rig(selftune_enabled=True, selftune_prbs_amplitude=0.02)
    _grid_power(r, unit)
    gates, events = _close_loop(r, unit, 120.0)
    st = r.law.selftuner
    K, tau, tz = unit.truth()
    kp, ki = power_pi_gains(K, tau, tz, 0.55, 0.04, 0.8)
    assert st.gain == pytest.approx(K, rel=0.05) and st.zero_time == pytest.approx(tz, rel=0.1)
    assert any(e & EV_STUNE_RETUNED for e in events)
    assert r.out.kp == pytest.approx(kp, rel=0.1)                  # the table now serves the rule's gains
    assert r.out.kp / r.out.ti == pytest.approx(ki, rel=0.1)
    tab = r.law.config.adaptive_table
    assert tab.cell_value("kp", 0, 0) < 10.0 and tab.cell_value("kp", 2, 2) == 10.0   # only its cell
    # bumpless: a retune tick moves the gate command no more than the PRBS-driven ticks do
    steps = [abs(b - a) for a, b in zip(gates, gates[1:])]
    retune = [s for s, e in zip(steps, events[1:]) if e & EV_STUNE_RETUNED]
    assert max(retune) <= max(steps) and max(retune) < 0.02


def test_off_by_default_and_idle_outside_power_control_changes_nothing():
    law = GovernorLaw(_rig().cfg)
    assert law.selftuner.state == STUNE_OFF and not law.config.selftune_enabled
    runs = []
    for enabled in (False, True):
        unit = LinearUnit(noise=0.0)
        r = _rig(selftune_enabled=enabled, selftune_prbs_amplitude=0.02)
        r.grid(M.CONTROL_OPENING, power=0.3)        # opening control: self-tuning idles
        gates, _ = _close_loop(r, unit, 30.0)
        runs.append(gates)
        assert r.law.selftuner.state == (STUNE_IDLE if enabled else STUNE_OFF)
    assert runs[0] == runs[1]
    runs = []
    for enabled in (False, True):                   # power control, the adaptive table off
        unit = LinearUnit(noise=0.0)
        r = Rig(gate_rate_max=10.0, adaptive_table=_table(), selftune_enabled=enabled,
                selftune_prbs_amplitude=0.02)
        _grid_power(r, unit)
        gates, events = _close_loop(r, unit, 30.0)
        runs.append(gates)
        assert not any(e & EV_STUNE_RETUNED for e in events)
    assert runs[0] == runs[1]


def test_live_settings_reach_the_running_law():
    unit = LinearUnit()
    r = _rig(selftune_enabled=True, selftune_prbs_amplitude=0.02)
    _grid_power(r, unit)
    _close_loop(r, unit, 20.0)
    st = r.law.selftuner
    n = st.turbine.updates
    assert n > 0
    cfg = r.law.config
    cfg.selftune_prbs_amplitude = 0.0               # the PRBS off: the estimates are kept
    r.law.reconfigure(cfg)
    _close_loop(r, unit, 1.0)
    assert st.prbs_amplitude == 0.0 and st.turbine.updates >= n
    cfg.selftune_zeta = 0.7                         # a setting of the estimator: it restarts
    r.law.reconfigure(cfg)
    _close_loop(r, unit, 0.04)
    assert st.zeta == 0.7 and st.turbine.updates == 0
    cfg.selftune_kp_max = 0.1                       # below kp_min: refused, the law untouched
    with pytest.raises(ValueError, match="selftune_kp_max"):
        r.law.reconfigure(cfg)


def test_law_tick_with_self_tuning_allocates_nothing():
    unit = LinearUnit()
    r = _rig(selftune_enabled=True, selftune_prbs_amplitude=0.02, selftune_prbs_clock=5)
    _grid_power(r, unit)
    _close_loop(r, unit, 200.0)
    samples = [unit.step(0.634 + (0.01 if (k // 25) % 3 else -0.01)) for k in range(3000)]
    law, inp = r.law, r.inp
    for y, h, p in samples[:500]:
        inp.gate, inp.head, inp.power = y, h, p
        law.step(inp)
    st = law.selftuner                      # counters past Python's small-int cache (uint32 in C)
    assert st.retunes > 256 and st.prbs.bits > 256

    def ticks(part):
        for y, h, p in part:
            inp.gate, inp.head, inp.power = y, h, p
            law.step(inp)

    assert_no_alloc(lambda: ticks(samples[500:1000]), lambda: ticks(samples[1000:]))
    assert law.selftuner.turbine.updates > 100
