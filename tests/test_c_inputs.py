"""The C input process image (governor_fw/c/gfw_inputs.c) against the Python one
(governor_fw/hal/inputs.py): the same seeded random frame sequences - in order, late, duplicated,
stale, wrong-length frames, heartbeats in every NMT state, our own SYNC echoes, windows opened and
latched across the 2**16 tag wrap - give the same image, counters, flags and end-of-burst
decisions after every frame, and the same fault bits at every latch. What the Python does to its
interrupt controller (wake) and timers (restart), the C returns as event bits: compared too."""
from __future__ import annotations

import contextlib
import ctypes
import random
import re
from ctypes import POINTER, c_bool, c_int32, c_int64, c_uint8, c_uint16, c_uint32

import pytest

from governor_fw.hal import codec
from governor_fw.hal import faults as F
from governor_fw.hal.inputs import InputImage
from governor_fw.kernel import Clock
from tests.support.c_build import C_DIR, STRICT_WARNINGS, build_shared
from tests.support.c_io_records import IMAGE_STATE as STATE, InputImage as Image, InputRecord as Record

GEN = C_DIR / "gen"
SOURCES = ["gfw_inputs.c", str(GEN / "governor_can.c")]

EV_WAKE, EV_PLANT_ALIVE, EV_HEARTBEAT, EV_NOT_MINE = 1, 2, 4, 8


RECORD_FIELDS = [f for f, _ in Record._fields_]
C_TO_PY = {n: (n if not n.startswith("seen_") else "_" + n) for n in STATE}


class RecordingPic:
    """The interrupt controller as InputImage uses it: critical section, wake, clear_wake."""

    def __init__(self) -> None:
        self.wakes = 0

    def critical_section(self):
        return contextlib.nullcontext()

    def wake(self) -> None:
        self.wakes += 1

    def clear_wake(self) -> None:
        pass


class RecordingTimer:
    def __init__(self) -> None:
        self.restarts = 0
        self.running = False

    def restart(self) -> None:
        self.restarts += 1
        self.running = True


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("c_inputs"), SOURCES, "gfw_inputs")
    so.gfw_inputs_init.argtypes = [POINTER(Image)]
    so.gfw_inputs_init.restype = c_int32
    so.gfw_inputs_rx.argtypes = [POINTER(Image), c_uint32, POINTER(c_uint8), c_uint8]
    so.gfw_inputs_rx.restype = c_uint32
    so.gfw_inputs_own_frame.argtypes = [POINTER(Image), c_uint32, POINTER(c_uint8), c_uint8]
    so.gfw_inputs_own_frame.restype = None
    so.gfw_inputs_open_window.argtypes = [POINTER(Image), c_int64]
    so.gfw_inputs_open_window.restype = None
    so.gfw_inputs_latch.argtypes = [POINTER(Image)]
    so.gfw_inputs_latch.restype = c_uint32
    so.gfw_inputs_front.argtypes = [POINTER(Image)]
    so.gfw_inputs_front.restype = POINTER(Record)
    for name in ("is_complete", "answered", "peer_alive", "burst_over"):
        f = getattr(so, f"gfw_inputs_{name}")
        f.argtypes = [POINTER(Image)]
        f.restype = c_bool
    so.gfw_tick_distance.argtypes = [c_uint16, c_int64]
    so.gfw_tick_distance.restype = c_int32
    return so


class Pair:
    """The Python image and the C image driven side by side."""

    def __init__(self, lib) -> None:
        self.lib = lib
        self.pic = RecordingPic()
        self.py = InputImage(self.pic, Clock(0.02), plant_timeout=0.0, heartbeat_timeout=0.0)
        self.py.plant_timer = RecordingTimer()
        self.py.heartbeat_timer = RecordingTimer()
        self.handlers = self.py.handlers()
        self.c = Image()
        assert lib.gfw_inputs_init(ctypes.byref(self.c)) == 0
        self.check("init")

    def _py_events(self, before) -> int:
        wakes, plant, hb = before
        ev = EV_WAKE if self.pic.wakes != wakes else 0
        ev |= EV_PLANT_ALIVE if self.py.plant_timer.restarts != plant else 0
        ev |= EV_HEARTBEAT if self.py.heartbeat_timer.restarts != hb else 0
        return ev

    def _marks(self):
        return self.pic.wakes, self.py.plant_timer.restarts, self.py.heartbeat_timer.restarts

    def rx(self, can_id: int, data: bytes, what: str) -> None:
        """One received frame: the CAN controller's dispatch (a known id with the wrong length goes
        to bad_length, can_controller.py) into the Python image, gfw_inputs_rx into the C one."""
        before = self._marks()
        dlc, handler = self.handlers[can_id]
        if len(data) != dlc:
            self.py.bad_length(can_id)
        else:
            handler(bytearray(data))
        buf = (c_uint8 * max(len(data), 1)).from_buffer_copy(data or b"\0")
        ev = self.lib.gfw_inputs_rx(ctypes.byref(self.c), can_id, buf, len(data))
        assert ev == self._py_events(before), f"{what}: events C {ev:#x}, Python {self._py_events(before):#x}"
        self.check(what)

    def own(self, can_id: int, data: bytes, what: str) -> None:
        self.py.own_frame(can_id, bytearray(data))
        buf = (c_uint8 * len(data)).from_buffer_copy(data)
        self.lib.gfw_inputs_own_frame(ctypes.byref(self.c), can_id, buf, len(data))
        self.check(what)

    def open_window(self, k: int) -> None:
        self.py.open_window(k)
        self.lib.gfw_inputs_open_window(ctypes.byref(self.c), k)
        self.check(f"open_window({k})")

    def latch(self) -> int:
        front, fault = self.py.latch()
        c_fault = self.lib.gfw_inputs_latch(ctypes.byref(self.c))
        assert c_fault == fault, f"latch at k={self.py.k}: C {F.describe(c_fault)}, Python {F.describe(fault)}"
        assert self.record(self.lib.gfw_inputs_front(ctypes.byref(self.c)).contents) == self.py_record(front)
        self.check("latch")
        return fault

    @staticmethod
    def record(r: Record) -> dict:
        return {f: getattr(r, f) for f in RECORD_FIELDS}

    @staticmethod
    def py_record(r) -> dict:
        d = {f: getattr(r, f) for f in RECORD_FIELDS}
        d["di2"] &= codec.DI2_ESTOP_RESET    # the one DBC signal of TPDO3 byte 7 (gfw_inputs.h)
        return d

    def check(self, what: str) -> None:
        py, c = self.py, self.c
        c_state = {n: getattr(c, n) for n in STATE}
        py_state = {n: getattr(py, C_TO_PY[n]) for n in STATE}
        assert c_state == py_state, f"after {what}: " + ", ".join(
            f"{n} C {c_state[n]!r} Python {py_state[n]!r}" for n in STATE if c_state[n] != py_state[n])
        front = c.buf[c.front_ix]
        back = c.buf[1 - c.front_ix]
        assert self.record(front) == self.py_record(py.front), f"after {what}: front buffer"
        assert self.record(back) == self.py_record(py.back), f"after {what}: back buffer"
        ref = ctypes.byref(c)
        assert (self.lib.gfw_inputs_is_complete(ref), self.lib.gfw_inputs_answered(ref),
                self.lib.gfw_inputs_peer_alive(ref), self.lib.gfw_inputs_burst_over(ref)) == \
            (py.is_complete(), py.answered(), py.peer_alive(), py.burst_over()), f"after {what}: predicates"


# -- frames ----------------------------------------------------------------------------------------
TPDO_IDS = (codec.ID_TPDO1, codec.ID_TPDO2, codec.ID_TPDO3, codec.ID_TPDO4)
DLC = {codec.ID_TPDO1: codec.DLC_TPDO1, codec.ID_TPDO2: codec.DLC_TPDO2, codec.ID_TPDO3: codec.DLC_TPDO3,
       codec.ID_TPDO4: codec.DLC_TPDO4, codec.ID_HB_IO: codec.DLC_HB}


def tpdo(rng: random.Random, can_id: int, tag: int) -> bytes:
    buf = bytearray(DLC[can_id])
    if can_id == codec.ID_TPDO1:
        codec.pack_tpdo1(buf, tag, rng.randrange(65536), rng.randrange(65536), rng.randrange(65536))
    elif can_id == codec.ID_TPDO2:
        codec.pack_tpdo2(buf, tag, rng.randrange(2 ** 32), rng.randrange(65536))
    elif can_id == codec.ID_TPDO3:
        codec.pack_tpdo3(buf, tag, rng.randrange(2 ** 32), rng.randrange(256), rng.randrange(256))
    else:
        codec.pack_tpdo4(buf, tag, rng.randrange(-32768, 32768), rng.randrange(65536))
    return bytes(buf)


def heartbeat(state: int) -> bytes:
    buf = bytearray(1)
    codec.pack_heartbeat(buf, state)
    return bytes(buf)


def sync(k: int) -> bytes:
    buf = bytearray(codec.DLC_SYNC)
    codec.pack_sync(buf, k)
    return bytes(buf)


NMT = (codec.NMT_OPERATIONAL, codec.NMT_OPERATIONAL, codec.NMT_PRE_OPERATIONAL, codec.NMT_BOOT_UP,
       codec.NMT_STOPPED, 0x42)


def one_frame(rng: random.Random, pair: Pair, k: int, sent: list) -> None:
    """A random event of a window: the node's frames of tick k in order, duplicated, late
    (k - 1, or k after the window), stale, wrong-length, a heartbeat, our SYNC echo."""
    r = rng.random()
    if r < 0.40:
        can_id = rng.choice(TPDO_IDS) if rng.random() < 0.3 else TPDO_IDS[len(sent) % 4]
        data = tpdo(rng, can_id, k)
        sent.append((can_id, data))
        pair.rx(can_id, data, f"k={k} tpdo {can_id:#x} tag k")
    elif r < 0.50 and sent:
        can_id, data = rng.choice(sent)
        pair.rx(can_id, data, f"k={k} duplicate {can_id:#x}")
    elif r < 0.60:
        can_id = rng.choice(TPDO_IDS)
        pair.rx(can_id, tpdo(rng, can_id, k - 1), f"k={k} late (k - 1) {can_id:#x}")
    elif r < 0.70:
        can_id = rng.choice(TPDO_IDS)
        tag = rng.choice([k - 2, k + 1, k + 32768, k - 32767, rng.randrange(65536)])
        pair.rx(can_id, tpdo(rng, can_id, tag), f"k={k} stale tag {tag & 0xFFFF} {can_id:#x}")
    elif r < 0.78:
        can_id = rng.choice(TPDO_IDS + (codec.ID_HB_IO,))
        n = rng.choice([n for n in range(9) if n != DLC[can_id]])
        pair.rx(can_id, bytes(rng.randrange(256) for _ in range(n)), f"k={k} wrong length {n} {can_id:#x}")
    elif r < 0.93:
        state = rng.choice(NMT)
        pair.rx(codec.ID_HB_IO, heartbeat(state), f"k={k} heartbeat {state:#x}")
    else:
        pair.own(codec.ID_SYNC, sync(k if rng.random() < 0.7 else k - 1), f"k={k} own SYNC echo")


@pytest.mark.parametrize("seed", range(12))
def test_random_frame_sequences_give_the_same_image_and_flags(lib, seed):
    rng = random.Random(1000 + seed)
    pair = Pair(lib)
    for _ in range(rng.randrange(3)):                    # before the first window (boot)
        pair.rx(codec.ID_HB_IO, heartbeat(rng.choice(NMT)), "boot heartbeat")
    k = rng.choice([0, 1, 65530, 131068, 2 ** 32 - 3, rng.randrange(2 ** 20)])
    faults = 0
    for _ in range(150):
        pair.open_window(k)
        sent: list = []
        for _ in range(rng.randrange(12)):
            one_frame(rng, pair, k, sent)
        faults |= pair.latch()
        for _ in range(rng.choice([0, 0, 1, 2])):        # after the window closed: late or duplicate
            one_frame(rng, pair, k, sent)
        k += rng.choice([1, 1, 1, 1, 2])                 # a skipped tick now and then
    # the sequences reach every flag of the image
    assert faults & F.INPUT_MISSING and faults & F.INPUT_LATE and faults & F.INPUT_DUPLICATE
    assert faults & F.INPUT_STALE and faults & F.FRAME_LENGTH


def test_clean_bursts_complete_without_a_flag(lib):
    """The healthy lockstep case: all four TPDOs in order, then the heartbeat; tags wrap."""
    rng = random.Random(5)
    pair = Pair(lib)
    pair.rx(codec.ID_HB_IO, heartbeat(codec.NMT_OPERATIONAL), "boot")
    for k in range(65530, 65545):
        pair.open_window(k)
        for can_id in TPDO_IDS:
            pair.rx(can_id, tpdo(rng, can_id, k), f"k={k} {can_id:#x}")
        assert lib.gfw_inputs_is_complete(ctypes.byref(pair.c))
        pair.rx(codec.ID_HB_IO, heartbeat(codec.NMT_OPERATIONAL), "heartbeat")
        assert pair.latch() == 0


def test_stopped_node_and_no_answer_heartbeats(lib):
    """NMT stopped ends the window at once; three heartbeats and no TPDO end it too; a TPDO
    from a stopped node takes it up again."""
    rng = random.Random(9)
    pair = Pair(lib)
    pair.open_window(3)
    for _ in range(3):
        pair.rx(codec.ID_HB_IO, heartbeat(codec.NMT_OPERATIONAL), "heartbeat, no TPDO")
    assert pair.c.n_no_answer == 1 and pair.c.over
    pair.latch()
    pair.open_window(4)
    pair.rx(codec.ID_HB_IO, heartbeat(codec.NMT_STOPPED), "stopped")
    assert pair.c.peer_stopped and pair.c.over and not lib.gfw_inputs_peer_alive(ctypes.byref(pair.c))
    pair.latch()
    pair.open_window(5)
    pair.rx(codec.ID_TPDO2, tpdo(rng, codec.ID_TPDO2, 99), "a TPDO of any tag: back")
    assert not pair.c.peer_stopped and pair.c.n_peer_back == 1
    pair.latch()


def test_tick_distance_wraps_as_the_codec(lib):
    rng = random.Random(3)
    for _ in range(20000):
        tag = rng.randrange(65536)
        k = rng.choice([rng.randrange(-2, 70000), rng.randrange(2 ** 40)])
        assert lib.gfw_tick_distance(tag, k) == codec.tick_distance(tag, k)


def test_other_identifiers_are_not_the_images(lib):
    pair = Pair(lib)
    before = bytes(pair.c)
    for can_id in (codec.ID_SYNC, codec.ID_RPDO1, codec.ID_HB_FW, 0x123):
        buf = (c_uint8 * 8)()
        assert lib.gfw_inputs_rx(ctypes.byref(pair.c), can_id, buf, 8) == EV_NOT_MINE
    assert bytes(pair.c) == before


def test_builds_clean_under_the_strict_warnings(tmp_path):
    build_shared(tmp_path, SOURCES, "gfw_inputs_strict", extra=STRICT_WARNINGS)


def test_fault_bits_are_the_python_ones():
    """gfw_faults.h: one GFW_F_<NAME> per bit of hal/faults.py, the same value; the composite
    masks (LATCHED, LAW_MASK) of the same bits."""
    text = (C_DIR / "gfw_faults.h").read_text(encoding="utf-8")
    single = {m[1]: 1 << int(m[2]) for m in re.finditer(r"#define GFW_F_(\w+)\s+\(\(uint32_t\)1U << (\d+)\)", text)}
    assert single == {name.upper(): bit for bit, name in F.NAMES.items()}
    for mask in ("LATCHED", "LAW_MASK"):
        body = re.search(rf"#define GFW_F_{mask}\s+\(([^)]*(?:\\\n[^)]*)*)\)", text)[1]
        names = re.findall(r"GFW_F_(\w+)", body)
        value = 0
        for n in names:
            value |= single[n]
        assert value == getattr(F, mask), mask
