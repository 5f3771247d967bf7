"""The C supervision (governor_fw/c/gfw_supervision.c) against the Python one
(governor_fw/supervision.py): seeded random ticks - incomplete input sets across the IN_MISS_S
limit at several periods, the drivers' counters moving, heartbeat and plant timers expiring,
"stopped" heartbeats, bus conflicts, e-stop reset edges and reset commands while causes persist or
are gone, watchdog ISR trips with their safe state on the bus, EEPROM faults acknowledged - give
the same fault bits, events, latches and counters after every call, the same DO word and latch,
the same watchdog resets, the same critical sections and the same frames on the bus; a refused
configuration names the field FirmwareSettings.check names."""
from __future__ import annotations

import contextlib
import ctypes
import math
import random
from ctypes import POINTER, c_bool, c_char_p, c_double, c_int, c_int32, c_int64, c_uint8, c_uint32
from types import SimpleNamespace

import pytest

from governor_fw.hal import faults as F
from governor_fw.hal.output_stage import OutputStage
from governor_fw.params.store import FAULT_EEPROM_CORRUPT, FAULT_EEPROM_INVALID, FAULT_EEPROM_MISSING, \
    FAULT_EEPROM_WRITE, ParamStore
from governor_fw.settings import FirmwareSettings
from governor_fw.supervision import Supervision, input_miss_ticks
from tests.support.c_build import C_DIR, STRICT_WARNINGS, build_shared
from tests.support.c_hal import Counters, Hal, PythonHal, RecordingCan
from tests.support.c_init import check_init_like_python, python_error
from tests.support.c_io_records import AoCfg, Out, OutCfg, Params

SOURCES = ["gfw_supervision.c", "gfw_output_stage.c", "gfw_hal_analog.c", "gfw_dio.c", "gfw_hal.c", "gfw_watchdog.c",
           "gfw_params_image.c", str(C_DIR / "gen" / "governor_can.c")]

STATE = ("input_miss_ticks", "latched", "events", "miss_run", "seen_unknown_id", "seen_rx_errors", "seen_tx_errors",
         "seen_overruns", "seen_stopped", "seen_conflicts", "reset_prev", "fault_reset_seen", "watchdog_event",
         "plant_lost_prev", "plant_silent")


class SupCfg(ctypes.Structure):
    _fields_ = [("period", c_double), ("input_miss_time", c_double)]


class SupIn(ctypes.Structure):
    _fields_ = [("hw", Counters), ("heartbeat_expired", c_bool), ("plant_expired", c_bool), ("peer_stopped", c_bool),
                ("n_stopped", c_uint32), ("store_faults", c_uint32)]


class Sup(ctypes.Structure):
    _fields_ = [(n, c_bool if n in ("reset_prev", "fault_reset_seen", "watchdog_event", "plant_lost_prev",
                                    "plant_silent") else c_uint32) for n in STATE]


class Wdt(ctypes.Structure):
    """gfw_wdt_t (gfw_watchdog.h)."""
    _fields_ = [("timeout", c_double), ("poll", c_double), ("timer", c_bool), ("tripped", c_bool), ("trips", c_uint32),
                ("last_gap", c_double), ("last_kick", c_double), ("armed", c_bool), ("in_task", c_bool),
                ("counted", c_double), ("last_wake", c_double)]


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("c_sup"), SOURCES, "gfw_supervision")
    so.gfw_sup_init.argtypes = [POINTER(Sup), POINTER(SupCfg), POINTER(c_int)]
    so.gfw_sup_init.restype = c_int32
    so.gfw_sup_field_name.argtypes = [c_int]
    so.gfw_sup_field_name.restype = c_char_p
    so.gfw_sup_input_miss_ticks.argtypes = [c_double, c_double]
    so.gfw_sup_input_miss_ticks.restype = c_uint32
    so.gfw_sup_input_set.argtypes = [POINTER(Sup), c_uint8, c_uint32]
    so.gfw_sup_input_set.restype = c_uint32
    so.gfw_sup_supervise.argtypes = [POINTER(Sup), POINTER(SupIn), POINTER(Out), POINTER(Hal)]
    so.gfw_sup_supervise.restype = c_uint32
    so.gfw_sup_operator_reset.argtypes = [POINTER(Sup), c_bool, c_bool, c_bool, c_bool, c_uint32, POINTER(Out),
                                          POINTER(Wdt), c_double, POINTER(Hal)]
    so.gfw_sup_operator_reset.restype = None
    so.gfw_sup_plant_events.argtypes = [POINTER(Sup), c_uint8, c_bool]
    so.gfw_sup_plant_events.restype = None
    so.gfw_sup_watchdog_isr.argtypes = [POINTER(Sup), POINTER(Out), POINTER(Hal), c_int64, c_int32, c_uint32]
    so.gfw_sup_watchdog_isr.restype = None
    so.gfw_sup_acknowledge_store_faults.argtypes = [POINTER(Sup), POINTER(Params)]
    so.gfw_sup_acknowledge_store_faults.restype = c_bool
    so.gfw_out_init.argtypes = [POINTER(Out), POINTER(OutCfg), POINTER(c_int)]
    so.gfw_out_init.restype = c_int32
    so.gfw_wdt_init.argtypes = [POINTER(Wdt), POINTER(c_double), POINTER(c_int)]
    so.gfw_wdt_init.restype = c_int32
    so.gfw_params_defaults.argtypes = [POINTER(Params)]
    so.gfw_params_defaults.restype = c_int32
    return so


def test_builds_clean_under_the_strict_warnings(tmp_path):
    build_shared(tmp_path, SOURCES, "gfw_supervision_strict", extra=STRICT_WARNINGS)


def test_input_miss_ticks_is_the_pythons(lib):
    rng = random.Random(2)
    cases = [(0.06, 0.02), (0.06, 0.01), (0.05, 0.02), (0.001, 0.02), (0.02, 0.02), (10.0, 0.001), (0.03, 0.01),
             (0.1, 0.02), (0.07, 0.01)]
    cases += [(rng.uniform(0.001, 10.0), rng.choice([0.001, 0.005, 0.01, 0.02, 0.05, 0.1])) for _ in range(3000)]
    cases += [(round(rng.uniform(0.001, 1.0), 3), rng.choice([0.01, 0.02])) for _ in range(3000)]
    for miss, period in cases:
        assert lib.gfw_sup_input_miss_ticks(miss, period) == input_miss_ticks(miss, period), (miss, period)


def settings_refusal(period: float, miss: float):
    s = FirmwareSettings(period=period)
    s.input_miss_time = miss
    s.check()


@pytest.mark.parametrize("period, miss", [(0.02, 0.06), (0.0, 0.06), (math.nan, 0.06), (-0.02, math.nan),
                                          (0.02, 0.0), (0.02, -1.0), (0.02, math.inf), (math.inf, 0.0)])
def test_a_refused_configuration_names_the_same_field(lib, period, miss):
    check_init_like_python(lib.gfw_sup_init, lib.gfw_sup_field_name, Sup, SupCfg(period, miss),
                           python_error(settings_refusal, period, miss), lambda name: f"{name}:")


class FakeTimer:
    def __init__(self) -> None:
        self.value = False

    def expired(self) -> bool:
        return self.value


class FakePic:
    """register / critical_section / stats as Supervision uses them; counts the critical sections."""

    def __init__(self) -> None:
        self.entries = 0
        self.isr_faults = 0
        self.handler = None

    def register(self, _irq, handler, priority=0) -> None:
        self.handler = handler

    @contextlib.contextmanager
    def critical_section(self):
        self.entries += 1
        yield

    def stats(self, _irq):
        return 0, 0, 0, self.isr_faults


class FakeWatchdog:
    def __init__(self) -> None:
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1


class Pair:
    def __init__(self, lib, period: float, miss: float) -> None:
        self.lib = lib
        self.pic = FakePic()
        self.clock = SimpleNamespace(period=period, tick=0)
        self.can = SimpleNamespace(rx_unknown=0, rx_errors=0, rx_error_frames=0, tx_errors=0, tx_overflow=0,
                                   rx_conflict=0)
        self.inputs = SimpleNamespace(heartbeat_timer=FakeTimer(), plant_timer=FakeTimer(), peer_stopped=False,
                                      n_stopped=0)
        self.pit = SimpleNamespace(stats=SimpleNamespace(overruns=0, missed=0))
        self.wd = FakeWatchdog()
        self.bus = RecordingCan()
        self.outputs = OutputStage(self.bus, {"gate": (0.0, 1.0), "blade": (0.0, 1.0)})
        self.din = SimpleNamespace(estop_reset=False)
        self.store = ParamStore(None)
        self.snapshot = SimpleNamespace(outputs=SimpleNamespace(mode=0), faults=0)
        self.py = Supervision(self.pic, self.clock, self.can, self.inputs, self.pit, self.wd, self.outputs, self.din,
                              self.store, self.snapshot, miss)
        # C
        self.hal = PythonHal()
        self.c = Sup()
        assert lib.gfw_sup_init(ctypes.byref(self.c), ctypes.byref(SupCfg(period, miss)), None) == 0
        self.out = Out()
        cfg = OutCfg(gate=AoCfg(0.0, 1.0), blade=AoCfg(0.0, 1.0))
        assert lib.gfw_out_init(ctypes.byref(self.out), ctypes.byref(cfg), None) == 0
        self.wdt = Wdt()
        assert lib.gfw_wdt_init(ctypes.byref(self.wdt), ctypes.byref(c_double(0.5)), None) == 0
        self.params = Params()
        assert lib.gfw_params_defaults(ctypes.byref(self.params)) == 0
        self.check("init")

    def sup_in(self) -> SupIn:
        c, inp, st = self.can, self.inputs, self.pit.stats
        hw = Counters(rx_unknown=c.rx_unknown, rx_errors=c.rx_errors + c.rx_error_frames + self.pic.isr_faults,
                      tx_errors=c.tx_errors + c.tx_overflow, rx_conflict=c.rx_conflict,
                      overruns=st.overruns + st.missed)
        return SupIn(hw=hw, heartbeat_expired=inp.heartbeat_timer.value, plant_expired=inp.plant_timer.value,
                     peer_stopped=inp.peer_stopped, n_stopped=inp.n_stopped, store_faults=self.store.faults)

    def check(self, what: str) -> None:
        py, c = self.py, self.c
        got = {n: getattr(c, n) for n in STATE}
        want = {n: getattr(py, n) for n in STATE}
        assert got == want, f"after {what}: " + ", ".join(f"{n} C {got[n]} Python {want[n]}" for n in STATE
                                                         if got[n] != want[n])
        d = self.outputs.dout
        assert (self.out.dout.bits, self.out.dout.esd_latched) == (d.bits, d.esd_latched), f"DO after {what}"
        assert (self.hal.sent, self.hal.entries) == (self.bus.sent, self.pic.entries), f"bus / sections after {what}"
        assert self.params.faults == self.store.faults, f"store faults after {what}"


def step_counters(rng: random.Random, p: Pair) -> None:
    c = p.can
    for name in ("rx_unknown", "rx_errors", "rx_error_frames", "tx_errors", "tx_overflow", "rx_conflict"):
        if rng.random() < 0.04:
            setattr(c, name, getattr(c, name) + rng.randint(1, 3))
    if rng.random() < 0.03:
        p.pic.isr_faults += 1
    st = p.pit.stats
    if rng.random() < 0.03:
        st.overruns += 1
    if rng.random() < 0.02:
        st.missed += 2
    inp = p.inputs
    if rng.random() < 0.03:
        inp.n_stopped += 1
    if rng.random() < 0.05:
        inp.peer_stopped = not inp.peer_stopped if rng.random() < 0.5 else False
    if rng.random() < 0.08:
        inp.plant_timer.value = rng.random() < 0.4
    if rng.random() < 0.08:
        inp.heartbeat_timer.value = rng.random() < 0.4
    if rng.random() < 0.03:
        p.store.faults = rng.choice([0, FAULT_EEPROM_MISSING, FAULT_EEPROM_CORRUPT, FAULT_EEPROM_INVALID,
                                     FAULT_EEPROM_WRITE, FAULT_EEPROM_CORRUPT | FAULT_EEPROM_WRITE])
        p.params.faults = p.store.faults


@pytest.mark.parametrize("seed", range(10))
def test_random_ticks_give_the_same_faults_events_and_trips(lib, seed):
    rng = random.Random(seed)
    period, miss = [(0.02, 0.06), (0.01, 0.06), (0.02, 0.001), (0.02, 0.05), (0.005, 0.1)][seed % 5]
    p = Pair(lib, period, miss)
    ref = ctypes.byref
    hal = ref(p.hal.hal)
    incomplete_run = 0
    for k in range(800):
        now = k * 0.01 + 0.005
        # 1. the input set (runs of incomplete sets, to cross the IN_MISS_S limit)
        if incomplete_run == 0 and rng.random() < 0.05:
            incomplete_run = rng.randint(1, 14)
        present = rng.randrange(15) if incomplete_run else 15
        incomplete_run = max(0, incomplete_run - 1)
        fault = rng.getrandbits(25) | (F.INPUT_MISSING if present != 15 else 0)
        got = lib.gfw_sup_input_set(ref(p.c), present, fault)
        assert got == p.py.input_set(present, fault), f"tick {k} input set"
        p.check(f"tick {k} input set")
        # 2. supervise
        step_counters(rng, p)
        got = lib.gfw_sup_supervise(ref(p.c), ref(p.sup_in()), ref(p.out), hal)
        assert got == p.py.supervise(), f"tick {k} supervise"
        p.check(f"tick {k} supervise")
        # 3. operator reset: DI edges, commands; a conflicting frame may come in between
        if rng.random() < 0.1:
            p.din.estop_reset = not p.din.estop_reset
        if rng.random() < 0.02:
            p.can.rx_conflict += 1
        if rng.random() < 0.1:
            p.inputs.plant_timer.value = rng.random() < 0.3
        cmd = rng.random() < 0.04
        resets = p.wd.resets
        p.wdt.last_kick = -1.0
        lib.gfw_sup_operator_reset(ref(p.c), p.din.estop_reset, cmd, p.inputs.plant_timer.value,
                                   p.inputs.peer_stopped, p.can.rx_conflict, ref(p.out), ref(p.wdt), now, hal)
        p.py.operator_reset(cmd)
        assert (p.wdt.last_kick == now) == (p.wd.resets != resets), f"tick {k} watchdog reset"
        p.check(f"tick {k} operator reset")
        # 4. plant events
        if rng.random() < 0.05:
            p.inputs.plant_timer.value = rng.random() < 0.5
        lib.gfw_sup_plant_events(ref(p.c), present, p.inputs.plant_timer.value)
        p.py.plant_events(present)
        p.check(f"tick {k} plant events")
        # the watchdog ISR now and then, between ticks: the safe state on the bus at once
        if rng.random() < 0.03:
            p.clock.tick = k
            p.snapshot.outputs.mode = rng.randrange(9)
            p.snapshot.faults = rng.getrandbits(25)
            lib.gfw_sup_watchdog_isr(ref(p.c), ref(p.out), hal, k, p.snapshot.outputs.mode, p.snapshot.faults)
            p.pic.handler(1)
            p.check(f"tick {k} watchdog ISR")
        # background: a fault reset acknowledges a latched EEPROM fault
        got = lib.gfw_sup_acknowledge_store_faults(ref(p.c), ref(p.params))
        was = p.store.faults
        p.py.acknowledge_store_faults()
        assert got == (p.store.faults != was), f"tick {k} acknowledge"
        p.check(f"tick {k} background")
    assert p.bus.sent, "no watchdog safe state was exercised"


def test_null_pointers_are_not_dereferenced(lib):
    assert lib.gfw_sup_init(None, None, None) < 0
    assert lib.gfw_sup_input_set(None, 0, 7) == 7
    assert lib.gfw_sup_supervise(None, None, None, None) == 0
    lib.gfw_sup_operator_reset(None, True, True, False, False, 0, None, None, 0.0, None)
    lib.gfw_sup_plant_events(None, 1, True)
    lib.gfw_sup_watchdog_isr(None, None, None, 0, 0, 0)
    assert not lib.gfw_sup_acknowledge_store_faults(None, None)
