"""The C output stage (governor_fw/c/gfw_output_stage.c) against the Python one
(governor_fw/hal/output_stage.py): seeded random law outputs - NaN, +-inf, 1e308, strokes beyond
the span, every DO combination, emergency-shutdown trips and resets, watchdog safe states, ticks
across the 2**16 wrap, modes and fault masks beyond their fields - give the same D/A counts, DO word
and latch, and the same RPDO1 / RPDO2 payloads byte for byte (the C packs them with the codec
generated from the DBC, the Python with hal/codec.py); a refused span names the same channel."""
from __future__ import annotations

import ctypes
import math
import random
from ctypes import POINTER, c_bool, c_char_p, c_int, c_int32, c_int64, c_uint8, c_uint32
from types import SimpleNamespace

import pytest

from governor_fw.hal import codec
from governor_fw.hal.output_stage import OutputStage
from tests.support.c_build import C_DIR, STRICT_WARNINGS, build_shared
from tests.support.c_hal import Hal, PythonHal, RecordingCan
from tests.support.c_init import check_init_like_python, python_error
from tests.support.c_io_records import LAW_OUTPUT_FIELDS as LAW_FIELDS, AoCfg, CanFrame, Do, LawOutputs, Out, OutCfg

SOURCES = ["gfw_output_stage.c", "gfw_hal_analog.c", "gfw_dio.c", "gfw_hal.c", str(C_DIR / "gen" / "governor_can.c")]


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("c_out"), SOURCES, "gfw_output_stage")
    so.gfw_out_init.argtypes = [POINTER(Out), POINTER(OutCfg), POINTER(c_int)]
    so.gfw_out_init.restype = c_int32
    so.gfw_out_field_name.argtypes = [c_int]
    so.gfw_out_field_name.restype = c_char_p
    so.gfw_out_write.argtypes = [POINTER(Out), POINTER(LawOutputs), c_bool]
    so.gfw_out_write.restype = None
    so.gfw_out_pack.argtypes = [POINTER(Out), c_int64, c_int32, c_uint32]
    so.gfw_out_pack.restype = None
    so.gfw_out_force_safe_state.argtypes = [POINTER(Out), POINTER(Hal), c_int64, c_int32, c_uint32]
    so.gfw_out_force_safe_state.restype = None
    so.gfw_out_send.argtypes = [POINTER(Out), POINTER(Hal)]
    so.gfw_out_send.restype = c_bool
    so.gfw_hal_complete.argtypes = [POINTER(Hal)]
    so.gfw_hal_complete.restype = c_bool
    so.gfw_do_reset_latch.argtypes = [POINTER(Do)]
    so.gfw_do_reset_latch.restype = None
    so.gfw_do_trip.argtypes = [POINTER(Do)]
    so.gfw_do_trip.restype = c_uint8
    return so


def test_builds_clean_under_the_strict_warnings(tmp_path):
    build_shared(tmp_path, SOURCES, "gfw_output_stage_strict", extra=STRICT_WARNINGS)


def payload(frame: CanFrame) -> bytes:
    return bytes(frame.data[:frame.dlc])


class Pair:
    """The Python stage on a recording CAN controller, the C one on a Python HAL (the ctypes core's
    shape, tests/support/c_hal.py) refusing the same frames."""

    def __init__(self, lib, spans: dict, refuse=lambda n: False) -> None:
        self.lib = lib
        self.can = RecordingCan(refuse)
        self.hal = PythonHal(refuse)
        assert lib.gfw_hal_complete(ctypes.byref(self.hal.hal))
        self.py = OutputStage(self.can, spans)
        self.c = Out()
        cfg = OutCfg(gate=AoCfg(*spans["gate"]), blade=AoCfg(*spans["blade"]))
        assert lib.gfw_out_init(ctypes.byref(self.c), ctypes.byref(cfg), None) == 0
        assert (self.c.tx_rpdo1.id, self.c.tx_rpdo1.dlc) == (codec.ID_RPDO1, codec.DLC_RPDO1)
        assert (self.c.tx_rpdo2.id, self.c.tx_rpdo2.dlc) == (codec.ID_RPDO2, codec.DLC_RPDO2)
        self.check("init")

    def check(self, what: str) -> None:
        py, c = self.py, self.c
        got = (c.gate_count, c.blade_count, c.do_bits, c.ao_gate.count, c.ao_blade.count, c.dout.bits,
               c.dout.esd_latched, payload(c.tx_rpdo1), payload(c.tx_rpdo2))
        want = (py.gate_count, py.blade_count, py.do_bits, py.ao_gate.count, py.ao_blade.count, py.dout.bits,
                py.dout.esd_latched, bytes(py.tx_rpdo1.data), bytes(py.tx_rpdo2.data))
        assert got == want, f"after {what}: C {got}, Python {want}"

    def write_pack(self, out: SimpleNamespace, governor_fault: bool, k: int, mode: int, mask: int) -> None:
        self.py.write(out, governor_fault)
        self.py.pack(k, mode, mask)
        rec = LawOutputs(**{n: getattr(out, n) for n in LAW_FIELDS})
        self.lib.gfw_out_write(ctypes.byref(self.c), ctypes.byref(rec), governor_fault)
        self.lib.gfw_out_pack(ctypes.byref(self.c), k, mode, mask)

    def send(self) -> None:
        """OutputStage.send against gfw_out_send: the same answer, the same frames on the bus."""
        py_ok = self.py.send()
        c_ok = self.lib.gfw_out_send(ctypes.byref(self.c), ctypes.byref(self.hal.hal))
        assert (c_ok, self.hal.sent, self.hal.offered) == (py_ok, self.can.sent, self.can.offered)

    def force_safe_state(self, k: int, mode: int, mask: int) -> None:
        """The watchdog ISR's path: both frames sent at once, the bytes the Python sends."""
        self.py.force_safe_state(k, mode, mask)
        self.lib.gfw_out_force_safe_state(ctypes.byref(self.c), ctypes.byref(self.hal.hal), k, mode, mask)
        assert (self.hal.sent, self.hal.offered) == (self.can.sent, self.can.offered), f"safe state of tick {k}"


def stroke(rng: random.Random) -> float:
    return rng.choice([rng.uniform(0.0, 1.0), rng.uniform(-3.0, 4.0), math.nan, math.inf, -math.inf, 1e308,
                       -1e308, 0.0, 1.0, 5e-324, rng.uniform(0.0, 1.0)])


def law_outputs(rng: random.Random) -> SimpleNamespace:
    return SimpleNamespace(gate_cmd=stroke(rng), blade_cmd=stroke(rng),
                           **{n: rng.random() < 0.5 for n in LAW_FIELDS if not n.endswith("_cmd")})


SHIPPED = {"gate": (0.0, 1.0), "blade": (0.0, 1.0)}


@pytest.mark.parametrize("seed", range(8))
def test_random_ticks_give_the_same_counts_do_word_and_frames(lib, seed):
    rng = random.Random(seed)
    spans = dict(SHIPPED) if seed < 3 else \
        {ch: (rng.uniform(-1.0, 0.5), rng.uniform(0.6, 3.0))[::rng.choice([1, -1])] for ch in ("gate", "blade")}
    refused = {n for n in range(1, 3000) if rng.random() < 0.05}   # a full transmit queue now and then
    pair = Pair(lib, spans, lambda n: n in refused)
    k = rng.choice([0, 65530, 2 ** 32 - 3])
    for _ in range(600):
        mode = rng.choice([rng.randrange(9), rng.randrange(9), 255, 256, 1000, -1])
        mask = rng.choice([0, 1 << rng.randrange(25), rng.randrange(2 ** 32), 0xFFFFFFFF])
        r = rng.random()
        if r < 0.05:
            pair.force_safe_state(k, mode, mask)
            what = "safe state"
        elif r < 0.09:
            pair.py.dout.trip()
            lib.gfw_do_trip(ctypes.byref(pair.c.dout))
            what = "trip"
        elif r < 0.14:
            pair.py.dout.reset_latch()
            lib.gfw_do_reset_latch(ctypes.byref(pair.c.dout))
            what = "reset latch"
        else:
            out = law_outputs(rng)
            pair.write_pack(out, rng.random() < 0.3, k, mode, mask)
            pair.send()
            what = f"write {out} mode {mode} mask {mask:#x}"
        pair.check(f"tick {k}: {what}")
        k += 1


def test_the_frames_decode_in_the_dbc_as_the_outputs_written(lib):
    """The packed payloads, decoded by cantools from configs/governor.dbc, carry what was written."""
    import cantools

    db = cantools.database.load_file(str(C_DIR.parents[1] / "configs" / "governor.dbc"))
    pair = Pair(lib, SHIPPED)
    out = SimpleNamespace(gate_cmd=0.5, blade_cmd=1.0, emergency_shutdown=False, speed_relay_95=True,
                          speed_relay_5=False, ready=True, sync_permit=True)
    pair.write_pack(out, False, 70000, 4, 1 << 21)
    pair.check("write")
    r1 = db.decode_message(codec.ID_RPDO1, payload(pair.c.tx_rpdo1), decode_choices=False, scaling=False)
    r2 = db.decode_message(codec.ID_RPDO2, payload(pair.c.tx_rpdo2), decode_choices=False, scaling=False)
    assert (r1["Tick"], r1["GateCmd"], r1["BladeCmd"]) == (70000 & 0xFFFF, pair.py.gate_count, pair.py.blade_count)
    assert (r2["Tick"], r2["SpeedRelay95"], r2["Ready"], r2["SyncPermit"], r2["GovernorMode"], r2["FaultMask"]) == \
        (70000 & 0xFFFF, 1, 1, 1, 4, 1 << 21)


@pytest.mark.parametrize("spans", [
    {"gate": (0.0, 1.0), "blade": (0.0, 1.0)},
    {"gate": (1.0, 1.0), "blade": (0.0, 1.0)},
    {"gate": (0.0, math.nan), "blade": (0.0, 0.0)},
    {"gate": (0.0, 1.0), "blade": (math.inf, 1.0)},
    {"gate": (-1.7e308, 1.7e308), "blade": (0.0, 1.0)},
    {"gate": (0.0, 1.0), "blade": (0.0, 1e-305)},
])
def test_a_refused_span_names_the_same_channel_and_writes_nothing(lib, spans):
    cfg = OutCfg(gate=AoCfg(*spans["gate"]), blade=AoCfg(*spans["blade"]))
    check_init_like_python(lib.gfw_out_init, lib.gfw_out_field_name, Out, cfg,
                           python_error(OutputStage, RecordingCan(), spans),
                           lambda name: name.replace(".", ": "))


def test_null_records_are_not_dereferenced(lib):
    out = LawOutputs()
    assert lib.gfw_out_init(None, None, None) < 0
    lib.gfw_out_write(None, ctypes.byref(out), True)
    lib.gfw_out_pack(None, 1, 2, 3)
    lib.gfw_out_force_safe_state(None, None, 1, 2, 3)
    assert not lib.gfw_out_send(None, None)
    assert not lib.gfw_hal_complete(None)


def test_a_hal_record_with_a_member_missing_is_refused(lib):
    hal = PythonHal()
    assert lib.gfw_hal_complete(ctypes.byref(hal.hal))
    for name, ftype in Hal._fields_[1:]:
        rec = Hal.from_buffer_copy(hal.hal)
        setattr(rec, name, ftype())
        # the PIT pair may be left out together (the ctypes core runs the loop itself), not one alone;
        # the board's background hook may be left out (a board with no background work of its own)
        assert lib.gfw_hal_complete(ctypes.byref(rec)) == (name in ("tick_wait", "cycle_done", "background")), name
    rec = Hal.from_buffer_copy(hal.hal)
    rec.tick_wait = Hal._fields_[4][1](lambda _c: 0)
    assert not lib.gfw_hal_complete(ctypes.byref(rec))
