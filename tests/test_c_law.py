"""The C law tick (governor_fw/c/gfw_law.{h,c}) against GovernorLaw (governor_fw/control/governor.py).

The C law is built as a port would be built for the check (tests/support/c_build.py, the strict
warnings too) and driven through ctypes with the same GovernorInputs as the Python law, tick by
tick: every output field and the tick record (the phases' hand-over, events included) must be
equal after every tick, doubles bit for bit. Scenarios: the law rig's modes (start, no load,
synchronisation, the grid in each control mode, power steps, load rejection, stops, estop), each
regulation structure and switches between them, the adaptive table, the Kaplan cam, a closed loop
on a small unit, live reconfigurations (accepted and refused: the same field named, nothing
written), identification tests and the self-tuning governor, and seeded random inputs with NaN,
+-inf and 1e308, invalid flags, random commands and breaker flips.
"""
from __future__ import annotations

import csv
import ctypes as C
import dataclasses
import gzip
import io
import math
import random
import struct

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from governor_fw.control import codes
from governor_fw.control import modes as M
from governor_fw.control.adaptive import AdaptiveGainTable
from governor_fw.control.cam import KaplanCam
from governor_fw.control.config import ConfigFieldError, GovernorConfig
from governor_fw.control.governor import GovernorInputs, GovernorLaw, GovernorOutputs
from governor_fw.core_c.records import LawInputs, LawOutputs
from governor_fw.hal.codec import DI_BREAKER_CLOSED, DI_ESTOP, DI_MODE_MASK, DI_MODE_SHIFT, DI_START, DI_STOP
from governor_fw.params.mapping import governor_config
from governor_fw.params.parmfile import load_parm
from governor_fw.params.store import ParamStore
from tests.support.c_build import LAW_SOURCES, STRICT_WARNINGS, build_shared
from tests.golden.default_trace import GOLDEN, ROOT
from tests.support.c_tables import Config, config_record
from tests.support.law_rig import Rig
from tests.support.unit_models import LinearUnit, TinyUnit

PARAMS = ROOT / "configs" / "params" / "default.parm"
_D, _B, _I32, _U32 = C.c_double, C.c_bool, C.c_int32, C.c_uint32
Inputs = LawInputs      # gfw_law_inputs_t / gfw_law_outputs_t (governor_fw/core_c/records.py)
Outputs = LawOutputs


# _Tick's slots in order with their C types (gfw_law_tick_t)
_TICK_TYPES = {"events": _U32, "faults": _U32, "control_request": _I32, "speed": _D, "y_prev": _D,
               "x0": _D, "pc": _D, "limit": _D, "error": _D, "d_input": _D, "gate_cmd": _D,
               "blade_cmd": _D}
_TICK_SLOTS = ("events", "faults", "breaker", "speed", "speed_known", "freq_term", "start", "stop",
               "estop", "reset", "control_request", "y_prev", "grid_mode", "running", "regulated",
               "x0", "pc", "limit", "error", "d_input", "hold", "gate_cmd", "blade_cmd")


class Tick(C.Structure):
    _fields_ = [(n, _TICK_TYPES.get(n, _B)) for n in _TICK_SLOTS]




@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    d = tmp_path_factory.mktemp("gfw_law")
    shim = d / "layout.c"
    members = ([("gfw_law_inputs_t", f.name) for f in dataclasses.fields(GovernorInputs)]
               + [("gfw_law_outputs_t", f.name) for f in dataclasses.fields(GovernorOutputs)]
               + [("gfw_law_tick_t", n) for n in _TICK_SLOTS])
    shim.write_text('#include <stddef.h>\n#include "gfw_law.h"\nconst size_t gfw_test_layout[] = {\n'
                    + "".join(f"    offsetof({t}, {m}),\n" for t, m in members)
                    + "    sizeof(gfw_law_inputs_t), sizeof(gfw_law_outputs_t), sizeof(gfw_law_tick_t),\n"
                    + "    sizeof(gfw_law_t), offsetof(gfw_law_t, tick), offsetof(gfw_law_t, reconf_pending)\n};\n")
    so = build_shared(d, [*LAW_SOURCES, str(shim)], "gfw_law", extra=STRICT_WARNINGS)
    lay = (C.c_size_t * (len(members) + 6)).in_dll(so, "gfw_test_layout")
    want = ([getattr(Inputs, f.name).offset for f in dataclasses.fields(GovernorInputs)]
            + [getattr(Outputs, f.name).offset for f in dataclasses.fields(GovernorOutputs)]
            + [getattr(Tick, n).offset for n in _TICK_SLOTS])
    assert [lay[i] for i in range(len(members))] == want, "the ctypes records differ from the C ones"
    n = len(members)
    assert (lay[n], lay[n + 1], lay[n + 2]) == (C.sizeof(Inputs), C.sizeof(Outputs), C.sizeof(Tick))
    so.law_size, so.tick_offset = lay[n + 3], lay[n + 4]
    so.gfw_law_init.argtypes = [C.c_void_p, C.POINTER(Config), C.POINTER(C.c_int)]
    so.gfw_law_init.restype = _I32
    so.gfw_law_reconfigure.argtypes = [C.c_void_p, C.POINTER(Config), C.POINTER(C.c_int)]
    so.gfw_law_reconfigure.restype = _I32
    so.gfw_law_reconfigure_pending.argtypes = [C.c_void_p]
    so.gfw_law_reconfigure_pending.restype = _B
    so.gfw_law_reset.argtypes = [C.c_void_p]
    so.gfw_law_step.argtypes = [C.c_void_p, C.POINTER(Inputs)]
    so.gfw_law_step.restype = C.POINTER(Outputs)
    so.gfw_config_field_name.argtypes = [C.c_int]
    so.gfw_config_field_name.restype = C.c_char_p
    return so


def _bits(v):
    return struct.pack("<d", v) if isinstance(v, float) else v


class Twin:
    """A GovernorLaw and the C law built from the same configuration, stepped together."""

    def __init__(self, lib, law: GovernorLaw, cfg: GovernorConfig) -> None:
        self.lib = lib
        self.py = law
        self.keep: list = []
        self.tables: dict = {}
        self.buf = (C.c_uint8 * lib.law_size)()
        self.tick = Tick.from_buffer(self.buf, lib.tick_offset)
        self.cin = Inputs()
        field = C.c_int(-1)
        rc = lib.gfw_law_init(self.buf, C.byref(config_record(cfg, self.keep, self.tables)), C.byref(field))
        assert rc == 0, lib.gfw_config_field_name(field.value)
        self.ticks = 0

    @property
    def config(self):
        return self.py.config

    @property
    def selftuner(self):
        return self.py.selftuner

    @property
    def reconfigure_pending(self):
        return self.py.reconfigure_pending

    def step(self, inp: GovernorInputs) -> GovernorOutputs:
        cin = self.cin
        for f in dataclasses.fields(GovernorInputs):
            v = getattr(inp, f.name)
            setattr(cin, f.name, v & 0xFFFFFFFF if f.name == "io_faults" else v)
        out = self.py.step(inp)
        cout = self.lib.gfw_law_step(self.buf, C.byref(cin)).contents
        k = self.ticks
        self.ticks += 1
        for f in dataclasses.fields(GovernorOutputs):
            assert _bits(getattr(cout, f.name)) == _bits(getattr(out, f.name)), \
                f"tick {k}: output {f.name}: C {getattr(cout, f.name)!r}, Python {getattr(out, f.name)!r}"
        tk = self.py._tick
        for n in _TICK_SLOTS:
            assert _bits(getattr(self.tick, n)) == _bits(getattr(tk, n)), \
                f"tick {k}: tick record {n}: C {getattr(self.tick, n)!r}, Python {getattr(tk, n)!r}"
        for v in (out.gate_cmd, out.blade_cmd, out.error, out.speed, out.freq_setpoint,
                  out.power_setpoint, out.opening_limit, out.kp):
            assert math.isfinite(v), f"tick {k}: a non-finite output"
        return out

    def reconfigure(self, cfg: GovernorConfig) -> str | None:
        """Both laws; the same verdict (the field named), a refused C call writes nothing."""
        try:
            self.py.reconfigure(cfg)
            py = None
        except ConfigFieldError as exc:
            py = exc.field
        before = bytes(self.buf)
        field = C.c_int(-1)
        rc = self.lib.gfw_law_reconfigure(self.buf, C.byref(config_record(cfg, self.keep, self.tables)), C.byref(field))
        name = self.lib.gfw_config_field_name(field.value).decode() or None
        assert name == py and (rc == 0) == (py is None), (name, py)
        if py is not None:
            assert bytes(self.buf) == before, "a refused reconfigure wrote the law"
        assert self.lib.gfw_law_reconfigure_pending(self.buf) == self.py.reconfigure_pending
        return py

    def reset(self) -> None:
        self.py.reset()
        self.lib.gfw_law_reset(self.buf)


def twin_rig(lib, **cfg) -> Rig:
    r = Rig(**cfg)
    r.law = Twin(lib, r.law, r.cfg)
    return r


ALGS = (codes.ALGORITHM_POSITIONAL, codes.ALGORITHM_INCREMENTAL, codes.ALGORITHM_PSEUDO_INCREMENTAL,
        codes.ALGORITHM_ANALOG)


def _table(kp=2.0, ki=0.5):
    return AdaptiveGainTable((0.8, 1.0, 1.2), (0.2, 0.6, 1.0), [[kp, kp * 1.25, kp * 1.5]] * 3,
                             [[ki, ki * 0.8, ki * 0.6]] * 3, [[0.1, 0.0, 0.2]] * 3)


def _cam():
    return KaplanCam((0.0, 0.5, 1.0), (0.8, 1.2), [[0.0, 0.1], [0.4, 0.5], [0.9, 1.0]])


# ---- the modes, each structure --------------------------------------------------------------

@pytest.mark.parametrize("alg", ALGS)
def test_every_mode_and_transition_of_the_rig_is_bit_identical(lib, alg):
    for mode in (M.MODE_STOPPED, M.MODE_STARTING, M.MODE_NO_LOAD, M.MODE_GRID_OPENING,
                 M.MODE_GRID_POWER, M.MODE_GRID_FREQUENCY, M.MODE_LOAD_REJECTION,
                 M.MODE_NORMAL_STOP, M.MODE_EMERGENCY_STOP):
        r = twin_rig(lib, algorithm=alg, artificial_dead_band=0.001, frequency_dead_band=0.0005)
        r.goto(mode)
        r.step(80, speed=1.01, grid_freq=0.999, power=0.4, power_setpoint=0.7, freq_setpoint=1.002)
        r.step(40, speed=0.98)
    r = twin_rig(lib, algorithm=alg)
    r.grid(M.CONTROL_POWER, power=0.5)
    for pc in (0.8, 0.2, 0.6):                      # power steps
        r.step(150, power_setpoint=pc, power=pc * 0.9)
    r.step(command=codes.CMD_CONTROL_OPENING)       # control mode by command
    r.step(100, power_setpoint=0.3)
    r.step(command=codes.CMD_CONTROL_FREQUENCY)
    r.step(100, grid_freq=1.004, speed=1.004)
    r.step(breaker_closed=False, power=0.0, speed=1.03)   # load rejection
    r.step(300, speed=1.0)
    r.pulse("stop_request")
    r.step(400, speed=0.02)
    r.step(command=codes.CMD_ESTOP)
    r.step(20)
    r.step(command=codes.CMD_ESTOP_RESET)
    r.step(20, command=codes.CMD_FAULT_RESET)


def test_algorithm_switches_and_the_adaptive_table_while_regulating(lib):
    r = twin_rig(lib, adaptive_table=_table(), cam=_cam())
    r.grid(M.CONTROL_POWER, power=0.5)
    cmds = [codes.CMD_ALGORITHM_INCREMENTAL, codes.CMD_ADAPTIVE_ON, codes.CMD_ALGORITHM_ANALOG,
            codes.CMD_ALGORITHM_PSEUDO_INCREMENTAL, codes.CMD_CONTROL_OPENING, codes.CMD_ALGORITHM_POSITIONAL,
            codes.CMD_ADAPTIVE_OFF, codes.CMD_ALGORITHM_ANALOG, codes.CMD_ADAPTIVE_ON, codes.CMD_CONTROL_POWER,
            codes.CMD_ALGORITHM_INCREMENTAL, codes.CMD_ALGORITHM_INCREMENTAL, 99, -3]
    for i, cmd in enumerate(cmds):
        r.step(command=cmd, head=0.9 + 0.03 * i, power=0.3 + 0.04 * i)
        r.step(60, power_setpoint=0.2 + 0.05 * i)
    assert r.events & codes.EV_ALGORITHM_SWITCH and r.events & codes.EV_GAINS_CHANGED
    r.step(breaker_closed=False, power=0.0, speed=1.03)
    r.step(200, speed=1.0, head_valid=False)
    r.law.reset()                                    # back to STOPPED, the algorithm kept
    r.step(5, speed=0.0, head_valid=True)
    r.no_load()


_WILD_FIELDS = [f for f in dataclasses.fields(GovernorConfig) if f.type in ("float", "int")]
_EDGE = st.sampled_from([0.0, 5e-324, 1e-300, 0.02, 0.5, 1.0, 2.0, 1e9, 1e300, 1e308, -1.0, math.inf, math.nan])


@st.composite
def _wild_configs(draw):
    kw = {}
    for f in draw(st.lists(st.sampled_from(_WILD_FIELDS), max_size=draw(st.sampled_from([1, 2, 4])))):
        kw[f.name] = draw(_EDGE if f.type == "float" else st.integers(-2, 20))
    return kw


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_wild_configs())
def test_init_gives_the_pythons_verdict_on_wild_configurations(lib, kw):
    try:
        GovernorLaw(GovernorConfig(**kw))
        py = None
    except ConfigFieldError as exc:
        py = exc.field
    except OverflowError:               # int(round(inf)) of a hold beyond the doubles: C saturates
        return
    except ValueError as exc:           # a block's own check, naming its setting
        py = str(exc).split()[0].split(":")[0]
    buf = (C.c_uint8 * lib.law_size)()
    field = C.c_int(-1)
    rc = lib.gfw_law_init(buf, C.byref(config_record(GovernorConfig(**kw), [])), C.byref(field))
    name = lib.gfw_config_field_name(field.value).decode() or None
    assert (rc == 0) == (py is None), (kw, name, py)
    if py is not None:
        assert name == py or name.endswith(py), (kw, name, py)
        assert bytes(buf) == bytes(lib.law_size)


def test_every_function_takes_a_null_record(lib):
    inp = Inputs()
    buf = (C.c_uint8 * lib.law_size)()
    field = C.c_int(-1)
    assert lib.gfw_law_init(None, C.byref(Config()), C.byref(field)) == -1
    assert lib.gfw_law_init(buf, None, None) == -1 and bytes(buf) == bytes(lib.law_size)
    assert lib.gfw_law_reconfigure(None, C.byref(Config()), None) == -1
    assert not lib.gfw_law_reconfigure_pending(None)
    lib.gfw_law_reset(None)
    assert not lib.gfw_law_step(None, C.byref(inp))
    assert not lib.gfw_law_step(buf, None)


def test_a_closed_loop_start_synchronisation_and_loading_of_a_small_unit(lib):
    for alg in ALGS:
        r = twin_rig(lib, algorithm=alg, cam=_cam())
        unit = TinyUnit()
        inp = r.inp
        for k in range(1500):                       # 30 s
            unit.fill(inp)
            inp.start_request = 5 <= k < 10
            if k == 900:
                unit.sync_armed = True
            if k == 1000:
                inp.power_setpoint = 0.6
            out = r.law.step(inp)
            unit.step(0.02, out.gate_cmd, out.blade_cmd)
        assert out.mode in (M.MODE_GRID_OPENING, M.MODE_NO_LOAD)


@pytest.mark.parametrize("alg", ALGS)
def test_the_edges_of_the_comparisons_and_a_servo_that_does_not_follow(lib, alg):
    # a table whose T_D alone changes with power; the sync window and the isolated-unit power hit
    # exactly; gate_min above 0 (the stopped modes reset the opening limit to it)
    table = AdaptiveGainTable((0.8, 1.2), (0.2, 1.0), [[2.0, 2.0]] * 2, [[0.5, 0.5]] * 2, [[0.0, 0.4]] * 2)
    r = twin_rig(lib, algorithm=alg, adaptive_table=table, gate_min=0.02, sync_window=0.0625,
                 follow_band=0.02, load_rejection_power=0.0625)
    r.no_load()
    r.step(5, speed=1.0625, grid_freq=1.0)            # |speed - grid| = window: no permit
    r.step(5, speed=1.0, power=0.0625)                # power = threshold: isolated, grid limit
    r.step(5, power=0.0)
    r.step(command=codes.CMD_CONTROL_POWER)
    r.step(breaker_closed=True, power=0.3, power_setpoint=0.3)
    r.step(command=codes.CMD_ADAPTIVE_ON)
    for p in (0.3, 0.5, 0.7, 0.9):
        r.step(20, power=p, power_setpoint=p)
    for _ in range(3):                                # the servomotor does not follow: stuck
        law_gate = r.out.gate_cmd
        r.inp.gate = law_gate - 0.1
        r.law.step(r.inp)
        r.inp.control_mode_request = codes.CONTROL_OPENING
        r.law.step(r.inp)                             # a mode change takes over from the stroke
        r.inp.control_mode_request = 0
        r.inp.gate = law_gate + 0.1
        for _ in range(30):
            r.law.step(r.inp)
        r.step(command=codes.CMD_CONTROL_POWER)
    r.step(breaker_closed=False, power=0.0, speed=1.04, freq_setpoint=1.01)   # load rejection
    r.step(200, speed=1.0)
    r.step(estop_request=True)
    r.step(10, estop_request=False)


# ---- bad input ---------------------------------------------------------------------------------

_WILD = (math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 0.0, -0.0, 2.0, -1.0)


def _random_inputs(rng: random.Random, inp: GovernorInputs, wild: float) -> None:
    for name in ("speed", "grid_freq", "gate", "blade", "power", "head", "power_setpoint", "freq_setpoint"):
        nominal = {"speed": 1.0, "grid_freq": 1.0, "head": 1.0, "freq_setpoint": 1.0}.get(name, 0.5)
        if rng.random() < wild:
            v = rng.choice(_WILD)
        else:
            v = nominal + rng.gauss(0.0, 0.01)
        setattr(inp, name, v)
        setattr(inp, name + "_valid", rng.random() > wild)
    if rng.random() < 0.01:
        inp.breaker_closed = not inp.breaker_closed
    inp.start_request = rng.random() < 0.02
    inp.stop_request = rng.random() < 0.005
    inp.estop_request = rng.random() < 0.002
    inp.estop_reset_request = rng.random() < 0.01
    inp.control_mode_request = rng.choice((0,) * 30 + (1, 2, 3, 7))
    inp.command = rng.choice((0,) * 20 + tuple(range(-1, 18)))
    inp.io_faults = 1 if rng.random() < 0.01 else 0


@pytest.mark.parametrize("seed", range(6))
def test_random_inputs_nan_inf_and_1e308_commands_and_breaker_flips(lib, seed):
    rng = random.Random(seed)
    kw = dict(algorithm=ALGS[seed % 4], adaptive_table=_table(), cam=_cam() if seed % 2 else None,
              adaptive_enabled=seed >= 3, ident_loop=seed % 2)
    r = twin_rig(lib, **kw)
    r.grid((M.CONTROL_OPENING, M.CONTROL_POWER, M.CONTROL_FREQUENCY)[seed % 3])
    for n, wild in ((400, 0.02), (300, 0.3), (300, 0.0), (300, 0.1)):
        for _ in range(n):
            _random_inputs(rng, r.inp, wild)
            r.step()


# ---- reconfiguration ---------------------------------------------------------------------------

_RECONF = {"temporary_droop": (0.3, 0.8), "dashpot_time": (2.0, 8.0), "acceleration_time": (0.0, 0.3),
           "power_temporary_droop": (0.1, 0.3), "no_load_dashpot_time": (3.0, 6.0),
           "servo_time": (0.05, 0.3), "permanent_droop": (0.0, 0.06), "power_droop": (0.02, 0.06),
           "frequency_dead_band": (0.0, 0.002), "artificial_dead_band": (0.0, 0.002),
           "opening_limit": (0.6, 1.0), "no_load_opening_limit": (0.2, 0.4), "follow_band": (0.01, 0.1),
           "start_opening": (0.2, 0.3), "load_rejection_power": (0.02, 0.1), "signal_loss_time": (0.02, 0.3),
           "overspeed_trip": (1.1, 1.5), "sync_window": (0.001, 0.004), "tracking_range": (0.01, 0.05)}


def test_live_reconfigurations_accepted_and_refused(lib):
    rng = random.Random(11)
    table = _table()
    r = twin_rig(lib, adaptive_table=table, algorithm=codes.ALGORITHM_PSEUDO_INCREMENTAL)
    r.grid(M.CONTROL_OPENING)
    fields = list(_RECONF)
    for i in range(40):
        kw = {n: rng.uniform(*_RECONF[n]) for n in rng.sample(fields, rng.randint(1, 6))}
        kw["adaptive_table"] = table if i % 5 else _table(kp=1.5 + 0.1 * i)
        if i % 7 == 3:
            kw["dashpot_time"] = -1.0                       # refused: names dashpot_time
        if i % 9 == 4:
            kw["period"] = 0.01                             # refused: the period is fixed at boot
        kw.setdefault("period", 0.02)
        new = GovernorConfig(**kw)
        r.law.reconfigure(new)
        if i % 4 == 1:
            r.law.reconfigure(GovernorConfig(period=0.02, adaptive_table=table, opening_limit=0.9))
        r.step(command=(codes.CMD_ADAPTIVE_ON, codes.CMD_ADAPTIVE_OFF, codes.CMD_ALGORITHM_PSEUDO_INCREMENTAL,
                        codes.CMD_ALGORITHM_ANALOG, codes.CMD_ALGORITHM_INCREMENTAL, codes.CMD_NONE,
                        codes.CMD_ALGORITHM_PSEUDO_INCREMENTAL)[i % 7])
        r.step(30, power_setpoint=0.3 + 0.01 * i, speed=1.0 + 0.001 * (i % 3), gate_valid=i % 6 != 2)
        r.step(1 + i % 8, speed_valid=False, grid_freq_valid=i % 3 != 0)   # holds of the new length
        r.step(2, speed_valid=True, grid_freq_valid=True)
        r.inp.gate = r.out.gate_cmd - 0.08              # the servomotor lags beyond the follow band
        for _ in range(5):
            r.law.step(r.inp)
        r.step(2, gate_valid=False, blade_valid=False)  # samples missing within the hold
        r.step(2, gate_valid=True, blade_valid=True)
    r.step(command=codes.CMD_ADAPTIVE_ON)
    assert r.law.reconfigure(GovernorConfig(period=0.02)) == "adaptive_table"   # table in use
    r.step(5)
    assert r.law.reconfigure(GovernorConfig(adaptive_table=table, opening_limit=0.8)) is None
    assert r.law.reconfigure(GovernorConfig(adaptive_table=table, dashpot_time=0.0)) == "dashpot_time"
    out = r.step()                                   # the accepted one stayed staged
    assert out.events & codes.EV_RECONFIGURED and r.law.config.opening_limit == 0.8
    r.step(5)


def test_init_refuses_like_the_python_and_writes_nothing(lib):
    cases = [dict(period=0.0, gate_max=2.0), dict(gate_min=0.6, gate_max=0.5), dict(adaptive_enabled=True),
             dict(start_timeout=1e300), dict(load_rejection_settle_time=1e308), dict(servo_time=1e-320), {}]
    for kw in cases:
        try:
            GovernorLaw(GovernorConfig(**kw))
            py = None
        except ConfigFieldError as exc:
            py = exc.field
        except ValueError as exc:       # from a block (AnalogPID, ModeMachine): it names the setting
            py = str(exc)
        buf = (C.c_uint8 * lib.law_size)()
        C.memset(buf, 0xA5, lib.law_size)
        field = C.c_int(-1)
        rc = lib.gfw_law_init(buf, C.byref(config_record(GovernorConfig(**kw), [])), C.byref(field))
        name = lib.gfw_config_field_name(field.value).decode()
        if py is None:
            assert rc == 0 and name == "", kw
        else:
            assert rc < 0 and bytes(buf) == b"\xa5" * lib.law_size, kw
            assert py == name or name.endswith(py.split()[0].split(":")[0]), (kw, name, py)


@pytest.mark.parametrize("alg", ALGS)
def test_the_derivative_on_the_speed_measurement(lib, alg):
    # PID_D_INPUT = MEASUREMENT: a T_n the derivative on the stroke droop could not take
    r = twin_rig(lib, algorithm=alg, derivative_on_measurement=True, derivative_filter=8.0,
                 acceleration_time=1.0, no_load_acceleration_time=1.0)
    r.no_load()
    r.step(50, freq_setpoint=1.01)                   # a set-point step: no derivative kick
    r.step(50, speed=1.005)
    r.step(breaker_closed=True, power=0.5, power_setpoint=0.5, speed=1.0)   # grid, opening control
    r.step(50)
    assert r.out.mode == M.MODE_GRID_OPENING
    r.step(60, speed=0.995, grid_freq=0.995)
    r.step(command=codes.CMD_ALGORITHM_ANALOG if alg != codes.ALGORITHM_ANALOG else codes.CMD_ALGORITHM_POSITIONAL)
    r.step(60, speed=1.003, grid_freq=1.003, power_setpoint=0.7)
    r.law.reconfigure(GovernorConfig(derivative_on_measurement=True, acceleration_time=0.5,
                                     no_load_acceleration_time=1.0))
    r.step(60, speed_valid=False)


# ---- the 30 s default scenario ---------------------------------------------------------------

def _default_run_inputs():
    """The law's input sequence of the 30 s default run, read back from its golden trace
    (tests/golden/default_run_30s_trace.csv.gz: the firmware's inputs columns, the DI word, the
    command; the set-point valid flags and io_faults from the law's fault word), with the trace's
    gate command, mode and fault word of each tick."""
    rows = csv.DictReader(io.StringIO(gzip.decompress(GOLDEN.read_bytes()).decode()))
    for r in rows:
        di = int(r["di"])
        law_faults = int(r["law_faults"])
        analog = {n: float(r["fw_" + n]) for n in ("speed", "grid_freq", "gate", "blade", "power", "head",
                                                  "power_setpoint", "freq_setpoint")}
        valid = {n + "_valid": r[n + "_valid"] == "1" for n in ("speed", "grid_freq", "gate", "blade", "power",
                                                                 "head")}
        setpoints_ok = not law_faults & codes.FAULT_SETPOINT
        inp = GovernorInputs(**analog, **valid, power_setpoint_valid=setpoints_ok, freq_setpoint_valid=setpoints_ok,
                             breaker_closed=bool(di & DI_BREAKER_CLOSED), start_request=bool(di & DI_START),
                             stop_request=bool(di & DI_STOP), estop_request=bool(di & DI_ESTOP),
                             control_mode_request=(di >> DI_MODE_SHIFT) & DI_MODE_MASK, command=int(r["command"]),
                             io_faults=int(bool(law_faults & codes.FAULT_IO)))
        yield inp, float(r["gate_cmd"]), int(r["mode"]), law_faults


def test_the_30_s_default_scenario_tick_by_tick(lib):
    values = load_parm(str(PARAMS))
    values.update(CTRL_MODE=2, PSP_RAMP=0.05)       # the default scenario's [param]
    cfg = governor_config(ParamStore(None, values))
    py = GovernorLaw(cfg)
    twin = Twin(lib, py, cfg)
    n = 0
    for inp, gate_cmd, mode, faults in _default_run_inputs():
        out = twin.step(inp)
        assert (out.gate_cmd, out.mode, out.faults) == (gate_cmd, mode, faults), f"tick {n}: not the golden run"
        n += 1
    assert n == 1501 and out.mode == M.MODE_NO_LOAD


# ---- identification test and self-tuning -------------------------------------------------------

@pytest.mark.parametrize("alg", ALGS)
def test_identification_tests_open_and_closed_loop_done_stopped_and_aborted(lib, alg):
    for loop in (0, 1):
        r = twin_rig(lib, algorithm=alg, ident_loop=loop, ident_register_length=4, ident_clock_ticks=3,
                     ident_periods=2, ident_amplitude=0.03, ident_speed_band=0.2)
        r.step(command=codes.CMD_IDENT_START)          # stopped: rejected
        r.no_load()
        r.step(command=codes.CMD_IDENT_START)
        r.step(120)                                     # 2 periods of 15 bits x 3 ticks: done
        r.step(command=codes.CMD_IDENT_STOP)            # nothing runs: rejected
        r.law.reconfigure(dataclasses.replace(r.cfg, ident_register_length=5, ident_clock_ticks=2,
                                              ident_amplitude=0.01, ident_periods=1))   # the next test's
        r.step(command=codes.CMD_CONTROL_POWER)
        r.step(breaker_closed=True, power=0.4, power_setpoint=0.4)
        r.step(30)
        r.step(command=codes.CMD_IDENT_START)
        r.step(20, power=0.42)
        r.step(command=codes.CMD_IDENT_STOP)            # stopped by command
        r.step(5)
        r.step(command=codes.CMD_IDENT_START)
        r.step(10)
        r.step(3, gate_valid=False)                     # a signal fault beyond the hold: aborted
        r.step(10, gate_valid=True)
        r.step(command=codes.CMD_IDENT_START)
        r.step(10)
        r.step(command=codes.CMD_CONTROL_OPENING)       # a mode change: aborted
        r.step(10)
        assert r.events & codes.EV_IDENT_DONE and r.events & codes.EV_IDENT_ABORTED
        assert r.events & codes.EV_IDENT_STARTED


def test_the_self_tuning_governor_retunes_the_table_in_a_closed_loop(lib):
    unit = LinearUnit()
    table = AdaptiveGainTable((0.8, 1.0, 1.2), (0.2, 0.6, 1.0), [[10.0] * 3] * 3, [[20.0] * 3] * 3, [[0.0] * 3] * 3)
    r = twin_rig(lib, adaptive_table=table, adaptive_enabled=True, power_droop=0.04, gate_rate_max=10.0,
                 selftune_enabled=True, selftune_prbs_amplitude=0.02)
    r.grid(M.CONTROL_POWER, power=0.3)
    inp = r.inp
    inp.power_setpoint = 0.3
    out = r.step(speed=1.0, grid_freq=1.0, gate=unit.y, head=0.6, power=0.3)
    events = 0
    for k in range(4000):
        if k == 2500:                                   # new settings restart the estimator
            r.law.reconfigure(dataclasses.replace(r.cfg, selftune_zeta=0.7, selftune_prbs_clock=20))
        if k == 3000:                                   # only the PRBS changes: estimates kept
            r.law.reconfigure(dataclasses.replace(r.cfg, selftune_prbs_amplitude=0.01))
        y, h, p = unit.step(out.gate_cmd)
        inp.gate, inp.head, inp.power = y, h, p
        out = r.law.step(inp)
        events |= out.events
    assert events & codes.EV_STUNE_RETUNED
    assert table.cell_value("kp", 0, 0) != 10.0
