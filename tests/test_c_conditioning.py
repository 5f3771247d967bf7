"""The C signal conditioning and DI/DO ports (governor_fw/c/gfw_conditioning.c, gfw_dio.c) against
the Python ones (governor_fw/hal/conditioning.py, dio.py): seeded random ticks of input sets
(counts across the NAMUR bands, lost and implausible captures, standstill, frames missing), ground
station set-point overrides (NaN and out-of-range ones too) give the same fault bits, channel
states and law inputs, bit for bit, after every call; the DO word and its emergency-shutdown latch
the same for every command; a refused configuration names the same field."""
from __future__ import annotations

import ctypes
import math
import random
import struct
from ctypes import POINTER, c_bool, c_char_p, c_double, c_int, c_int16, c_int32, c_uint8, c_uint16, c_uint32

import pytest

from governor_fw.control.governor import GovernorInputs
from governor_fw.hal import analog as A
from governor_fw.hal.conditioning import SignalConditioning
from governor_fw.hal.dio import DigitalOutputs
from governor_fw.hal import codec
from governor_fw.hal.inputs import PDO4, InputImage as PyImage, InputRecord as PyRecord
from governor_fw.kernel import Clock, InterruptController
from tests.support.c_build import C_DIR, STRICT_WARNINGS, build_shared
from tests.support.c_init import check_init_like_python, python_error
from tests.support.c_io_records import Ai, CondCfg, Fc, InputImage as Image, InputRecord

SOURCES = ["gfw_conditioning.c", "gfw_dio.c", "gfw_hal_analog.c", "gfw_hal_freq.c", "gfw_inputs.c",
           str(C_DIR / "gen" / "governor_can.c")]
CHANNELS = ("gate", "blade", "power", "head")


class Di(ctypes.Structure):
    _fields_ = [("bits", c_uint8), ("bits2", c_uint8), ("breaker_closed", c_bool), ("field_breaker", c_bool),
                ("start_request", c_bool), ("stop_request", c_bool), ("estop_request", c_bool),
                ("servo_lock_released", c_bool), ("control_mode_request", c_uint8), ("estop_reset", c_bool)]


LAW_FIELDS = ("speed", "speed_valid", "grid_freq", "grid_freq_valid", "gate", "gate_valid", "blade",
              "blade_valid", "power", "power_valid", "head", "head_valid", "power_setpoint",
              "power_setpoint_valid", "freq_setpoint", "freq_setpoint_valid", "breaker_closed", "start_request",
              "stop_request", "estop_request", "estop_reset_request", "control_mode_request")


class LawInputs(ctypes.Structure):
    _fields_ = [(n, c_uint8 if n == "control_mode_request" else c_bool if n.endswith(("_valid", "_request", "closed"))
                 else c_double) for n in LAW_FIELDS]


class Cond(ctypes.Structure):
    _fields_ = [("ai_gate", Ai), ("ai_blade", Ai), ("ai_power", Ai), ("ai_head", Ai), ("fc_unit", Fc),
                ("fc_grid", Fc), ("din", Di), ("law", LawInputs), ("blade_used", c_bool), ("unit_lost", c_bool),
                ("psp_override_set", c_bool), ("psp_override", c_double), ("fsp_override_set", c_bool),
                ("fsp_override", c_double), ("psp_lcu_raw", c_int16), ("fsp_lcu_raw", c_uint16)]


class Do(ctypes.Structure):
    _fields_ = [("bits", c_uint8), ("esd_latched", c_bool)]


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("c_cond"), SOURCES, "gfw_conditioning")
    so.gfw_cond_init.argtypes = [POINTER(Cond), POINTER(CondCfg), POINTER(c_int)]
    so.gfw_cond_init.restype = c_int32
    so.gfw_cond_field_name.argtypes = [c_int]
    so.gfw_cond_field_name.restype = c_char_p
    rec = [POINTER(Cond), POINTER(InputRecord), c_uint8]
    so.gfw_cond_measurements.argtypes = rec
    so.gfw_cond_measurements.restype = c_uint32
    so.gfw_cond_setpoints.argtypes = rec
    so.gfw_cond_setpoints.restype = c_uint32
    for f in (so.gfw_cond_override_power_setpoint, so.gfw_cond_override_freq_setpoint):
        f.argtypes = [POINTER(Cond), c_double, POINTER(InputRecord), c_uint8]
        f.restype = None
    so.gfw_cond_publish.argtypes = [POINTER(Cond)]
    so.gfw_cond_publish.restype = None
    so.gfw_do_init.argtypes = [POINTER(Do)]
    so.gfw_do_init.restype = None
    so.gfw_do_write.argtypes = [POINTER(Do)] + [c_bool] * 6
    so.gfw_do_write.restype = c_uint8
    so.gfw_do_trip.argtypes = [POINTER(Do)]
    so.gfw_do_trip.restype = c_uint8
    so.gfw_do_reset_latch.argtypes = [POINTER(Do)]
    so.gfw_do_reset_latch.restype = None
    so.gfw_inputs_init.argtypes = [POINTER(Image)]
    so.gfw_inputs_init.restype = c_int32
    so.gfw_inputs_rx.argtypes = [POINTER(Image), c_uint32, POINTER(c_uint8), c_uint8]
    so.gfw_inputs_rx.restype = c_uint32
    so.gfw_inputs_open_window.argtypes = [POINTER(Image), ctypes.c_int64]
    so.gfw_inputs_open_window.restype = None
    so.gfw_inputs_latch.argtypes = [POINTER(Image)]
    so.gfw_inputs_latch.restype = c_uint32
    so.gfw_inputs_front.argtypes = [POINTER(Image)]
    so.gfw_inputs_front.restype = POINTER(InputRecord)
    return so


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def same(a, b) -> bool:
    return bits(a) == bits(b) if isinstance(a, float) or isinstance(b, float) else a == b


def test_builds_clean_under_the_strict_warnings(tmp_path):
    build_shared(tmp_path, SOURCES, "gfw_conditioning_strict", extra=STRICT_WARNINGS)


class Pair:
    def __init__(self, lib, spans: dict, clock: float, rated: float, blade_used: bool) -> None:
        self.lib = lib
        self.gi = GovernorInputs()
        self.py = SignalConditioning(self.gi, spans, clock, rated, blade_used)
        cfg = CondCfg(**{f"{ch}_{e}": spans[ch][i] for ch in CHANNELS for i, e in enumerate(("lo", "hi"))},
                      fcap_clock_hz=clock, rated_hz=rated, blade_used=blade_used)
        self.c = Cond()
        field = c_int(-1)
        assert lib.gfw_cond_init(ctypes.byref(self.c), ctypes.byref(cfg), ctypes.byref(field)) == 0
        self.check("init")

    def check(self, what: str) -> None:
        py, c = self.py, self.c
        diffs = []
        for ch in CHANNELS:
            p, q = getattr(py, f"ai_{ch}"), getattr(c, f"ai_{ch}")
            if (bits(q.value), q.valid, q.status, q.count) != (bits(p.value), p.valid, p.status, p.count):
                diffs.append(f"ai_{ch}")
        for ch in ("unit", "grid"):
            p, q = getattr(py, f"fc_{ch}"), getattr(c, f"fc_{ch}")
            if (bits(q.value), q.valid, q.status, q.count) != (bits(p.value), p.valid, p.status, p.count):
                diffs.append(f"fc_{ch}")
        for f, _ in Di._fields_:
            want = getattr(py.din, f) & 0x01 if f == "bits2" else getattr(py.din, f)
            if getattr(c.din, f) != want:
                diffs.append(f"din.{f}")
        for f in LAW_FIELDS:
            if not same(getattr(c.law, f), getattr(self.gi, f)):
                diffs.append(f"law.{f}: C {getattr(c.law, f)!r} Python {getattr(self.gi, f)!r}")
        if (c.unit_lost, c.psp_lcu_raw, c.fsp_lcu_raw) != (py.unit_lost, py.psp_lcu_raw, py.fsp_lcu_raw):
            diffs.append("unit_lost / lcu raw")
        for name in ("psp", "fsp"):
            ov = getattr(py, f"{name}_override")
            if getattr(c, f"{name}_override_set") != (ov is not None) or \
                    (ov is not None and bits(getattr(c, f"{name}_override")) != bits(ov)):
                diffs.append(f"{name}_override")
        assert not diffs, f"after {what}: " + "; ".join(diffs)


def random_front(rng: random.Random, py_adc_edges: list) -> PyRecord:
    r = PyRecord()

    def adc() -> int:
        return rng.choice([rng.randrange(65536), rng.choice(py_adc_edges), rng.randrange(10000, 55000)])

    r.gate, r.blade, r.power, r.head = adc(), adc(), adc(), adc()
    r.unit_count = rng.choice([0, 0, 1, 99999, 100000, 200000, rng.randrange(2 ** 32), rng.randrange(90000, 4000000)])
    r.grid_count = rng.choice([0, 1, 200000, rng.randrange(2 ** 32), rng.randrange(90000, 400000)])
    r.di, r.di2 = rng.randrange(256), rng.randrange(256)
    r.power_sp = rng.choice([rng.randrange(-32768, 32768), rng.randrange(-8192, 24576), 8192, 8192])
    r.freq_sp = rng.choice([rng.randrange(65536), rng.randrange(26214, 39322), 32768, 32768])
    return r


def c_record(r: PyRecord) -> InputRecord:
    """The record gfw_inputs delivers for the same frames (TPDO3 byte 7: its DBC bit only)."""
    return InputRecord(tick=0, present=0, di=r.di, di2=r.di2 & 0x01, gate=r.gate, blade=r.blade, power=r.power,
                       head=r.head, unit_count=r.unit_count, grid_count=r.grid_count, power_sp=r.power_sp,
                       freq_sp=r.freq_sp)


EDGES = [A.ma_to_count(ma) + d for ma in (3.6, 3.8, 4.0, 20.0, 20.5, 21.0) for d in (-1, 0, 1)] + [0, 65535]
SHIPPED = {"gate": (0.0, 1.0), "blade": (0.0, 1.0), "power": (0.0, 1.25), "head": (0.0, 1.5)}


@pytest.mark.parametrize("seed", range(10))
def test_random_ticks_give_the_same_law_inputs_and_faults(lib, seed):
    rng = random.Random(seed)
    spans = dict(SHIPPED) if seed < 4 else \
        {ch: (rng.uniform(-1.0, 0.5), rng.uniform(0.6, 3.0))[::rng.choice([1, -1])] for ch in CHANNELS}
    clock, rated = (10e6, 50.0) if seed < 4 else (rng.uniform(1e6, 1e8), rng.choice([50.0, 60.0, 16.7]))
    pair = Pair(lib, spans, clock, rated, blade_used=seed % 2 == 0)
    front = PyRecord()
    ref = ctypes.byref(pair.c)
    for tick in range(400):
        if rng.random() < 0.9:
            front = random_front(rng, EDGES)
        present = rng.choice([15, 15, 15, rng.randrange(16)])
        crec = c_record(front)
        if rng.random() < 0.08:
            v = rng.choice([rng.uniform(-0.2, 1.2), math.nan, 2.0, -1.0, math.inf])
            pair.py.override_power_setpoint(v, front, present)
            lib.gfw_cond_override_power_setpoint(ref, v, ctypes.byref(crec), present)
            pair.check(f"tick {tick} power override {v}")
        if rng.random() < 0.08:
            v = rng.choice([rng.uniform(0.7, 1.3), math.nan, 1.0])
            pair.py.override_freq_setpoint(v, front, present)
            lib.gfw_cond_override_freq_setpoint(ref, v, ctypes.byref(crec), present)
            pair.check(f"tick {tick} freq override {v}")
        assert lib.gfw_cond_measurements(ref, ctypes.byref(crec), present) == pair.py.measurements(front, present)
        pair.check(f"tick {tick} measurements")
        assert lib.gfw_cond_setpoints(ref, ctypes.byref(crec), present) == pair.py.setpoints(front, present)
        pair.check(f"tick {tick} setpoints")
        lib.gfw_cond_publish(ref)
        pair.py.publish()
        pair.check(f"tick {tick} publish")


def test_standstill_and_lost_unit_frequency(lib):
    """No zero crossing from standstill is speed 0 and valid; once the signal was lost while
    turning, a missing count stays a fault until a good one comes (the sticky rule)."""
    pair = Pair(lib, SHIPPED, 10e6, 50.0, True)
    ref = ctypes.byref(pair.c)
    # 2000000 counts = 0.1 pu exactly: a loss from there is not standstill (FREQ_STANDSTILL_PU is '<')
    for count, fault in ((0, 0), (200000, 0), (0, 1), (0, 1), (200000, 0), (2000001, 0), (0, 0), (0, 0),
                         (2000000, 0), (0, 1)):
        front = PyRecord()
        front.gate = front.blade = front.power = front.head = 30000
        front.unit_count, front.grid_count = count, 200000
        crec = c_record(front)
        got = lib.gfw_cond_measurements(ref, ctypes.byref(crec), 15)
        assert got == pair.py.measurements(front, 15)
        assert bool(got & (1 << 13)) == bool(fault)      # UNIT_FREQ_FAIL
        pair.check(f"unit count {count}")


def test_refused_configurations_name_the_same_field(lib):
    rng = random.Random(11)
    bad_spans = [(math.nan, 1.0), (0.0, math.inf), (1.0, 1.0), (-1e308, 1e308), (0.0, 1e-305)]
    cases = []
    for ch in CHANNELS:
        for span in bad_spans:
            cases.append(({**SHIPPED, ch: span}, 10e6, 50.0))
    cases += [(SHIPPED, c, r) for c, r in ((0.0, 50.0), (math.nan, 50.0), (10e6, -1.0), (10e6, math.inf),
                                          (1e308, 1e-300))]
    cases.append(({**SHIPPED, "power": (1.0, 1.0), "head": (math.nan, 0.0)}, math.nan, 50.0))   # first one named
    rng.shuffle(cases)
    for spans, clock, rated in cases:
        py_error = python_error(SignalConditioning, GovernorInputs(), spans, clock, rated, True)
        assert py_error is not None
        cfg = CondCfg(**{f"{ch}_{e}": spans[ch][i] for ch in CHANNELS for i, e in enumerate(("lo", "hi"))},
                      fcap_clock_hz=clock, rated_hz=rated, blade_used=True)
        check_init_like_python(lib.gfw_cond_init, lib.gfw_cond_field_name, Cond, cfg, py_error,
                               lambda name: name.replace(".span", ": span") if name.endswith(".span") else name + ":")


def test_setpoint_override_holds_until_the_lcu_moves(lib):
    pair = Pair(lib, SHIPPED, 10e6, 50.0, False)
    ref = ctypes.byref(pair.c)
    front = PyRecord()
    front.power_sp, front.freq_sp = 8192, 32768
    crec = c_record(front)
    pair.py.override_power_setpoint(0.8, front, PDO4)
    lib.gfw_cond_override_power_setpoint(ref, 0.8, ctypes.byref(crec), PDO4)
    for psp in (8192, 8192, 9000, 8192):
        front.power_sp = psp
        crec = c_record(front)
        assert lib.gfw_cond_setpoints(ref, ctypes.byref(crec), 15) == pair.py.setpoints(front, 15)
        pair.check(f"LCU power set point {psp}")
    assert pair.py.psp_override is None and pair.gi.power_setpoint == 8192 / 16384.0


def test_digital_outputs_and_the_latch(lib):
    rng = random.Random(2)
    py = DigitalOutputs()
    c = Do()
    lib.gfw_do_init(ctypes.byref(c))
    for _ in range(3000):
        r = rng.random()
        if r < 0.05:
            assert lib.gfw_do_trip(ctypes.byref(c)) == py.trip()
        elif r < 0.10:
            py.reset_latch()
            lib.gfw_do_reset_latch(ctypes.byref(c))
        else:
            args = [rng.random() < 0.5 for _ in range(6)]
            assert lib.gfw_do_write(ctypes.byref(c), *args) == py.write(*args)
        assert (c.bits, c.esd_latched) == (py.bits, py.esd_latched)


def test_frames_through_the_input_image_into_the_conditioning(lib):
    """The path of the control task: frames -> input image -> latch -> measurements, set points,
    publish, in C (gfw_inputs -> gfw_conditioning, the generated codec decoding) and in Python
    (InputImage -> SignalConditioning), TPDO3 byte 7 with random reserved bits, frames missing."""
    rng = random.Random(21)
    pair = Pair(lib, SHIPPED, 10e6, 50.0, True)
    py_img = PyImage(InterruptController(), Clock(0.02), plant_timeout=0.0, heartbeat_timeout=0.0)
    handlers = py_img.handlers()
    c_img = Image()
    assert lib.gfw_inputs_init(ctypes.byref(c_img)) == 0
    cond = ctypes.byref(pair.c)
    for k in range(65500, 65800):
        py_img.open_window(k)
        lib.gfw_inputs_open_window(ctypes.byref(c_img), k)
        r = random_front(rng, EDGES)
        frames = [(codec.ID_TPDO1, codec.pack_tpdo1, (r.gate, r.blade, r.power), codec.DLC_TPDO1),
                  (codec.ID_TPDO2, codec.pack_tpdo2, (r.unit_count, r.head), codec.DLC_TPDO2),
                  (codec.ID_TPDO3, codec.pack_tpdo3, (r.grid_count, r.di, r.di2), codec.DLC_TPDO3),
                  (codec.ID_TPDO4, codec.pack_tpdo4, (r.power_sp, r.freq_sp), codec.DLC_TPDO4)]
        for can_id, pack, args, dlc in frames:
            if rng.random() < 0.1:
                continue                               # lost
            buf = bytearray(dlc)
            pack(buf, k, *args)
            handlers[can_id][1](buf)
            lib.gfw_inputs_rx(ctypes.byref(c_img), can_id, (c_uint8 * dlc).from_buffer_copy(buf), dlc)
        py_front, py_fault = py_img.latch()
        c_fault = lib.gfw_inputs_latch(ctypes.byref(c_img))
        c_front = lib.gfw_inputs_front(ctypes.byref(c_img))
        assert c_fault == py_fault
        present = py_front.present
        assert c_front.contents.present == present
        assert lib.gfw_cond_measurements(cond, c_front, present) == pair.py.measurements(py_front, present)
        assert lib.gfw_cond_setpoints(cond, c_front, present) == pair.py.setpoints(py_front, present)
        lib.gfw_cond_publish(cond)
        pair.py.publish()
        pair.check(f"tick {k}")
