"""The C watchdog logic (governor_fw/c/gfw_watchdog.c) against the Python one
(governor_fw/kernel/watchdog.py): the same random sequences of begin / kick / timer ticks /
resets / halts on a fake wall clock, with and without the periodic timer (the Python's thread;
its one wake-up is ``timer_tick``), give the same state, the same trip decisions and the same
single interrupt request after every call; bad timeouts are refused naming the same field."""
from __future__ import annotations

import ctypes
import math
import random
import struct
from ctypes import POINTER, c_bool, c_char_p, c_double, c_int, c_int32, c_uint32

import pytest
from hypothesis import given, settings, strategies as st

from governor_fw.kernel import IRQ_WATCHDOG, Clock, InterruptController, Watchdog
from tests.support.c_build import STRICT_WARNINGS, build_shared
from tests.support.c_init import check_init_like_python, python_error
from tests.support.fake_wall_clock import FakeWall



class WdtCfg(ctypes.Structure):
    _fields_ = [("timeout", c_double)]


class Wdt(ctypes.Structure):
    _fields_ = [("timeout", c_double), ("poll", c_double), ("timer", c_bool), ("tripped", c_bool),
                ("trips", c_uint32), ("last_gap", c_double), ("last_kick", c_double), ("armed", c_bool),
                ("in_task", c_bool), ("counted", c_double), ("last_wake", c_double)]


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("c_wdt"), ["gfw_watchdog.c"], "gfw_watchdog")
    so.gfw_wdt_init.argtypes = [POINTER(Wdt), POINTER(WdtCfg), POINTER(c_int)]
    so.gfw_wdt_init.restype = c_int32
    so.gfw_wdt_field_name.argtypes = [c_int]
    so.gfw_wdt_field_name.restype = c_char_p
    so.gfw_wdt_start.argtypes = [POINTER(Wdt), c_double, c_bool]
    so.gfw_wdt_stop.argtypes = [POINTER(Wdt)]
    so.gfw_wdt_begin.argtypes = [POINTER(Wdt), c_double]
    so.gfw_wdt_kick.argtypes = [POINTER(Wdt), c_double, POINTER(c_bool)]
    so.gfw_wdt_kick.restype = c_bool
    so.gfw_wdt_reset.argtypes = [POINTER(Wdt), c_double]
    so.gfw_wdt_timer_tick.argtypes = [POINTER(Wdt), c_double]
    so.gfw_wdt_timer_tick.restype = c_bool
    for f in (so.gfw_wdt_start, so.gfw_wdt_stop, so.gfw_wdt_begin, so.gfw_wdt_reset):
        f.restype = None
    return so


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def test_builds_clean_under_the_strict_warnings(tmp_path):
    build_shared(tmp_path, ["gfw_watchdog.c"], "gfw_watchdog_strict", extra=STRICT_WARNINGS)


class Pair:
    def __init__(self, lib, timeout: float) -> None:
        self.lib = lib
        self.wall = FakeWall(100.0)
        self.pic = InterruptController()
        self.irqs: list = []
        self.pic.register(IRQ_WATCHDOG, self.irqs.append, priority=0)
        self.py = Watchdog(Clock(0.02, wall=self.wall), self.pic, timeout)
        self.c = Wdt()
        field = c_int(-1)
        assert lib.gfw_wdt_init(ctypes.byref(self.c), ctypes.byref(WdtCfg(timeout)), ctypes.byref(field)) == 0
        self.check("init")

    def check(self, what: str) -> None:
        py, c = self.py, self.c
        py_state = (bits(py.timeout), bits(py._poll), py._thread is not None, py.tripped, py.trips,
                    bits(py.last_gap), bits(py._last_kick), py._armed, py._in_task, bits(py._counted),
                    bits(py._last_wake))
        c_state = (bits(c.timeout), bits(c.poll), c.timer, c.tripped, c.trips, bits(c.last_gap),
                   bits(c.last_kick), c.armed, c.in_task, bits(c.counted), bits(c.last_wake))
        names = ("timeout", "poll", "timer", "tripped", "trips", "last_gap", "last_kick", "armed", "in_task",
                 "counted", "last_wake")
        assert c_state == py_state, f"after {what}: " + ", ".join(
            n for n, a, b in zip(names, c_state, py_state) if a != b)

    def op(self, name: str, *args) -> None:
        ref = ctypes.byref(self.c)
        now = self.wall.t
        n_irq = len(self.irqs)
        if name == "start":
            self.py.start(thread=args[0])
            self.lib.gfw_wdt_start(ref, now, args[0])
            fired = False
        elif name == "stop":
            self.py.stop()
            self.lib.gfw_wdt_stop(ref)
            fired = False
        elif name == "begin":
            self.py.begin()
            self.lib.gfw_wdt_begin(ref, now)
            fired = False
        elif name == "kick":
            irq = c_bool(False)
            assert self.lib.gfw_wdt_kick(ref, now, ctypes.byref(irq)) == self.py.kick()
            fired = irq.value
        elif name == "reset":
            self.py.reset()
            self.lib.gfw_wdt_reset(ref, now)
            fired = False
        else:
            self.py.timer_tick()
            fired = self.lib.gfw_wdt_timer_tick(ref, now)
        assert fired == (len(self.irqs) != n_irq), f"{name} at {now}: interrupt request differs"
        if fired:
            assert self.irqs[-1] == self.c.trips
        self.check(f"{name} at {now}")

    def close(self) -> None:
        self.py.stop()


def run_sequence(lib, rng: random.Random, timeout: float, timer: bool, n: int) -> Pair:
    pair = Pair(lib, timeout)
    try:
        pair.op("start", timer)
        poll = timeout / 4.0
        for _ in range(n):
            r = rng.random()
            if r < 0.25:
                pair.op("begin")
            elif r < 0.45:
                pair.op("kick")
            elif r < 0.75:
                pair.op("timer_tick")
            elif r < 0.80:
                pair.op("reset")
            elif r < 0.82:
                pair.op("stop")                        # disarmed for a while: an overrun does not trip
            elif r < 0.86:
                pair.op("start", rng.random() < 0.5)   # (a started timer stays)
            # time moves: within a poll period mostly, sometimes beyond the timeout (an overrun,
            # or a halt the timer does not live through), sometimes not at all
            pair.wall.t += rng.choice([0.0, rng.uniform(0.0, poll), rng.uniform(0.0, 0.3 * poll),
                                       rng.uniform(poll, 6.0 * poll), rng.uniform(0.0, 2.0 * timeout)])
    finally:
        pair.close()
    return pair


@pytest.mark.parametrize("seed", range(8))
def test_random_sequences_without_the_timer(lib, seed):
    rng = random.Random(seed)
    trips = 0
    for _ in range(10):
        trips += run_sequence(lib, rng, rng.choice([0.1, 0.25, rng.uniform(1e-3, 10.0)]), False, 200).c.trips
    assert trips > 0, "the sequences never tripped the watchdog: they test nothing"


@pytest.mark.parametrize("seed", range(8))
def test_random_sequences_with_the_timer(lib, seed):
    """The periodic timer's ticks are called by the test; the Python thread is started with a
    timeout so long that it never wakes by itself during the test (its wait is timeout / 4)."""
    rng = random.Random(100 + seed)
    trips = 0
    for _ in range(10):
        trips += run_sequence(lib, rng, rng.uniform(1e4, 1e6), True, 200).c.trips
    assert trips > 0, "the sequences never tripped the watchdog: they test nothing"


@settings(max_examples=200, deadline=None)
@given(timeout=st.one_of(st.floats(), st.sampled_from([0.0, -0.0, -1.0, math.inf, -math.inf, math.nan,
                                                       5e-324, 1e308])))
def test_bad_timeouts_refused_naming_the_same_field(lib, timeout):
    check_init_like_python(lib.gfw_wdt_init, lib.gfw_wdt_field_name, Wdt, WdtCfg(timeout),
                           python_error(Watchdog, Clock(0.02), InterruptController(), timeout),
                           lambda name: f"watchdog {name}:")


def test_hung_task_trips_once_from_the_timer_and_latches(lib):
    """The example of the kernel tests, in C: a section that never closes trips at the tick that
    counts past the timeout, once; kick reports the latch; reset clears it."""
    pair = Pair(lib, 1e4)
    try:
        pair.op("start", True)
        pair.op("begin")
        for _ in range(5):
            pair.wall.t += 2500.0
            pair.op("timer_tick")
        assert pair.c.tripped and pair.c.trips == 1 and pair.irqs == [1]
        pair.op("kick")
        pair.op("reset")
        pair.op("begin")
        pair.op("kick")
        assert not pair.c.tripped
    finally:
        pair.close()
