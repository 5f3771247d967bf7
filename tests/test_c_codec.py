"""The C frame codec governor_fw/c/gen/governor_can.{h,c}: generated from configs/governor.dbc by
``cantools generate_c_source`` (``make cgen``, scripts/cgen.py), checked in, up to date with the
DBC, and byte for byte the same frames as the Python codec (governor_fw/hal/codec.py) for random
signal values, pack and unpack, through ctypes."""
from __future__ import annotations

import ctypes
import difflib
import re
import subprocess
import sys
from ctypes import c_int, c_size_t, c_uint8, c_uint16, c_uint32, c_int16, POINTER
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from governor_fw.hal import codec
from tests.support.c_build import C_DIR, STRICT_WARNINGS, build_shared

ROOT = Path(__file__).resolve().parent.parent
GEN = C_DIR / "gen"


# -- ctypes mirrors of the generated records (governor_can.h) --------------------------------
class Sync(ctypes.Structure):
    _fields_ = [("sync_tick", c_uint32)]


class Tpdo1(ctypes.Structure):
    _fields_ = [("tick", c_uint16), ("gate_stroke", c_uint16), ("blade_stroke", c_uint16),
                ("active_power", c_uint16)]


class Tpdo2(ctypes.Structure):
    _fields_ = [("tick", c_uint16), ("unit_freq_count", c_uint32), ("head", c_uint16)]


class Tpdo3(ctypes.Structure):
    _fields_ = [("tick", c_uint16), ("grid_freq_count", c_uint32), ("gen_breaker_closed", c_uint8),
                ("field_breaker_closed", c_uint8), ("start_request", c_uint8), ("stop_request", c_uint8),
                ("estop_request", c_uint8), ("servo_lock_released", c_uint8),
                ("control_mode_request", c_uint8), ("estop_reset", c_uint8)]


class Tpdo4(ctypes.Structure):
    _fields_ = [("tick", c_uint16), ("power_setpoint", c_int16), ("freq_setpoint", c_uint16)]


class Rpdo1(ctypes.Structure):
    _fields_ = [("tick", c_uint16), ("gate_cmd", c_uint16), ("blade_cmd", c_uint16)]


class Rpdo2(ctypes.Structure):
    _fields_ = [("tick", c_uint16), ("emergency_shutdown", c_uint8), ("speed_relay95", c_uint8),
                ("speed_relay5", c_uint8), ("governor_fault", c_uint8), ("ready", c_uint8),
                ("sync_permit", c_uint8), ("governor_mode", c_uint8), ("fault_mask", c_uint32)]


class Heartbeat(ctypes.Structure):
    _fields_ = [("nmt_state", c_uint8)]


# frame -> (generated name, record, DLC in codec.py)
FRAMES = {
    "sync": ("governor_can_sync", Sync, codec.DLC_SYNC),
    "tpdo1": ("governor_can_io_tpdo1_analog", Tpdo1, codec.DLC_TPDO1),
    "tpdo2": ("governor_can_io_tpdo2_unit_freq_head", Tpdo2, codec.DLC_TPDO2),
    "tpdo3": ("governor_can_io_tpdo3_grid_freq_di", Tpdo3, codec.DLC_TPDO3),
    "tpdo4": ("governor_can_io_tpdo4_lcu_setpoints", Tpdo4, codec.DLC_TPDO4),
    "rpdo1": ("governor_can_fw_rpdo1_actuators", Rpdo1, codec.DLC_RPDO1),
    "rpdo2": ("governor_can_fw_rpdo2_digital_out", Rpdo2, codec.DLC_RPDO2),
    "hb_fw": ("governor_can_fw_heartbeat", Heartbeat, codec.DLC_HB),
    "hb_io": ("governor_can_io_heartbeat", Heartbeat, codec.DLC_HB),
}

# DI byte 6 of TPDO3 / DO byte 2 of RPDO2 -> the generated one-bit fields (codec.py's bit names)
DI_FIELDS = (("gen_breaker_closed", codec.DI_BREAKER_CLOSED), ("field_breaker_closed", codec.DI_FIELD_BREAKER),
             ("start_request", codec.DI_START), ("stop_request", codec.DI_STOP),
             ("estop_request", codec.DI_ESTOP), ("servo_lock_released", codec.DI_SERVO_LOCK_RELEASED))
DO_FIELDS = (("emergency_shutdown", codec.DO_EMERGENCY_SHUTDOWN), ("speed_relay95", codec.DO_SPEED_RELAY_95),
             ("speed_relay5", codec.DO_SPEED_RELAY_5), ("governor_fault", codec.DO_GOVERNOR_FAULT),
             ("ready", codec.DO_READY), ("sync_permit", codec.DO_SYNC_PERMIT))
DO_ALL = 0x3F    # the six DO bits the DBC defines (bits 6, 7 of byte 2 are not signals)


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("c_codec"), [str(GEN / "governor_can.c")], "governor_can")
    for name, rec, _ in FRAMES.values():
        pack = getattr(so, f"{name}_pack")
        pack.argtypes = [POINTER(c_uint8), POINTER(rec), c_size_t]
        pack.restype = c_int
        unpack = getattr(so, f"{name}_unpack")
        unpack.argtypes = [POINTER(rec), POINTER(c_uint8), c_size_t]
        unpack.restype = c_int
    return so


def c_pack(lib, frame: str, **fields) -> bytes:
    name, rec, dlc = FRAMES[frame]
    buf = (c_uint8 * dlc)()
    n = getattr(lib, f"{name}_pack")(buf, ctypes.byref(rec(**fields)), dlc)
    assert n == dlc, f"{name}_pack returned {n}, expected the DLC {dlc}"
    return bytes(buf)


def c_unpack(lib, frame: str, data: bytes) -> dict:
    name, rec, dlc = FRAMES[frame]
    assert len(data) == dlc
    out = rec()
    rc = getattr(lib, f"{name}_unpack")(ctypes.byref(out), (c_uint8 * dlc).from_buffer_copy(data), dlc)
    assert rc == 0
    return {f: getattr(out, f) for f, _ in rec._fields_}


def py_frame(pack, dlc: int, *args) -> bytes:
    buf = bytearray(dlc)
    pack(buf, *args)
    return bytes(buf)


# -- generated, checked in, up to date ---------------------------------------------------------
VERSION = re.compile(r"generated by cantools version (\S+?)\.\n")


def test_generated_codec_is_up_to_date_with_the_dbc(tmp_path):
    """Regenerated into a temporary directory, the codec is the checked-in one, line for line
    (the line naming the cantools version aside: a newer cantools that writes the same code
    passes; one that writes other code asks for `make cgen` like a changed DBC)."""
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "cgen.py"), "--out", str(tmp_path)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    for name in ("governor_can.h", "governor_can.c"):
        checked_in = GEN / name
        assert checked_in.is_file(), f"governor_fw/c/gen/{name} is missing: run `make cgen`"
        old = checked_in.read_text(encoding="utf-8")
        new = (tmp_path / name).read_text(encoding="utf-8")
        if VERSION.sub("", old) != VERSION.sub("", new):
            diff = "".join(list(difflib.unified_diff(old.splitlines(True), new.splitlines(True),
                                                     f"checked in: governor_fw/c/gen/{name}",
                                                     "generated now"))[:40])
            pytest.fail(f"governor_fw/c/gen/{name} is out of date with configs/governor.dbc: run `make cgen` "
                        f"and commit governor_fw/c/gen/\n{diff}", pytrace=False)


def test_generated_codec_builds_clean_under_the_strict_warnings(tmp_path):
    build_shared(tmp_path, [str(GEN / "governor_can.c")], "governor_can_strict", extra=STRICT_WARNINGS)


def test_generated_identifiers_and_lengths_are_the_codec_ones():
    text = (GEN / "governor_can.h").read_text(encoding="utf-8")
    ids = {"SYNC": codec.ID_SYNC, "IO_TPDO1_ANALOG": codec.ID_TPDO1, "IO_TPDO2_UNIT_FREQ_HEAD": codec.ID_TPDO2,
           "IO_TPDO3_GRID_FREQ_DI": codec.ID_TPDO3, "IO_TPDO4_LCU_SETPOINTS": codec.ID_TPDO4,
           "FW_RPDO1_ACTUATORS": codec.ID_RPDO1, "FW_RPDO2_DIGITAL_OUT": codec.ID_RPDO2,
           "FW_HEARTBEAT": codec.ID_HB_FW, "IO_HEARTBEAT": codec.ID_HB_IO}
    dlcs = {"SYNC": codec.DLC_SYNC, "IO_TPDO1_ANALOG": codec.DLC_TPDO1, "IO_TPDO2_UNIT_FREQ_HEAD": codec.DLC_TPDO2,
            "IO_TPDO3_GRID_FREQ_DI": codec.DLC_TPDO3, "IO_TPDO4_LCU_SETPOINTS": codec.DLC_TPDO4,
            "FW_RPDO1_ACTUATORS": codec.DLC_RPDO1, "FW_RPDO2_DIGITAL_OUT": codec.DLC_RPDO2,
            "FW_HEARTBEAT": codec.DLC_HB, "IO_HEARTBEAT": codec.DLC_HB}
    for frame, can_id in ids.items():
        assert f"#define GOVERNOR_CAN_{frame}_FRAME_ID ({can_id:#x}u)" in text
        assert f"#define GOVERNOR_CAN_{frame}_LENGTH ({dlcs[frame]}u)" in text


# -- the same bytes as the Python codec ---------------------------------------------------------
u8 = st.integers(0, 0xFF)
u16 = st.integers(0, 0xFFFF)
u32 = st.integers(0, 0xFFFFFFFF)
i16 = st.integers(-0x8000, 0x7FFF)


def di_fields(di: int) -> dict:
    f = {name: int(bool(di & bit)) for name, bit in DI_FIELDS}
    f["control_mode_request"] = (di >> codec.DI_MODE_SHIFT) & codec.DI_MODE_MASK
    return f


def do_fields(do_bits: int) -> dict:
    return {name: int(bool(do_bits & bit)) for name, bit in DO_FIELDS}


@settings(max_examples=300, deadline=None)
@given(k=u32)
def test_sync(lib, k):
    py = py_frame(codec.pack_sync, codec.DLC_SYNC, k)
    assert c_pack(lib, "sync", sync_tick=k) == py
    assert c_unpack(lib, "sync", py) == {"sync_tick": codec.SYNC.unpack(py)[0]}


@settings(max_examples=300, deadline=None)
@given(tick=u16, gate=u16, blade=u16, power=u16)
def test_tpdo1(lib, tick, gate, blade, power):
    py = py_frame(codec.pack_tpdo1, codec.DLC_TPDO1, tick, gate, blade, power)
    assert c_pack(lib, "tpdo1", tick=tick, gate_stroke=gate, blade_stroke=blade, active_power=power) == py
    assert tuple(c_unpack(lib, "tpdo1", py).values()) == codec.TPDO1.unpack(py)


@settings(max_examples=300, deadline=None)
@given(tick=u16, count=u32, head=u16)
def test_tpdo2(lib, tick, count, head):
    py = py_frame(codec.pack_tpdo2, codec.DLC_TPDO2, tick, count, head)
    assert c_pack(lib, "tpdo2", tick=tick, unit_freq_count=count, head=head) == py
    assert tuple(c_unpack(lib, "tpdo2", py).values()) == codec.TPDO2.unpack(py)


@settings(max_examples=300, deadline=None)
@given(tick=u16, count=u32, di=u8, di2=u8)
def test_tpdo3(lib, tick, count, di, di2):
    """DI byte 6 is eight DBC signals; of byte 7 only bit 0 (EstopReset) is one: the generated
    codec packs and unpacks exactly those bits."""
    py = py_frame(codec.pack_tpdo3, codec.DLC_TPDO3, tick, count, di, di2)
    reset = di2 & codec.DI2_ESTOP_RESET
    assert c_pack(lib, "tpdo3", tick=tick, grid_freq_count=count, estop_reset=reset, **di_fields(di)) == \
        py_frame(codec.pack_tpdo3, codec.DLC_TPDO3, tick, count, di, reset)
    py_tick, py_count, py_di, py_di2 = codec.TPDO3.unpack(py)
    assert c_unpack(lib, "tpdo3", py) == {"tick": py_tick, "grid_freq_count": py_count, **di_fields(py_di),
                                          "estop_reset": py_di2 & codec.DI2_ESTOP_RESET}


@settings(max_examples=300, deadline=None)
@given(tick=u16, psp=i16, fsp=u16)
def test_tpdo4(lib, tick, psp, fsp):
    py = py_frame(codec.pack_tpdo4, codec.DLC_TPDO4, tick, psp, fsp)
    assert c_pack(lib, "tpdo4", tick=tick, power_setpoint=psp, freq_setpoint=fsp) == py
    assert tuple(c_unpack(lib, "tpdo4", py).values()) == codec.TPDO4.unpack(py)


@settings(max_examples=300, deadline=None)
@given(tick=u16, gate=u16, blade=u16)
def test_rpdo1(lib, tick, gate, blade):
    py = py_frame(codec.pack_rpdo1, codec.DLC_RPDO1, tick, gate, blade)
    assert c_pack(lib, "rpdo1", tick=tick, gate_cmd=gate, blade_cmd=blade) == py
    assert tuple(c_unpack(lib, "rpdo1", py).values()) == codec.RPDO1.unpack(py)


@settings(max_examples=300, deadline=None)
@given(tick=u16, do_bits=st.integers(0, DO_ALL), mode=u8, mask=u32)
def test_rpdo2(lib, tick, do_bits, mode, mask):
    py = py_frame(codec.pack_rpdo2, codec.DLC_RPDO2, tick, do_bits, mode, mask)
    assert c_pack(lib, "rpdo2", tick=tick, governor_mode=mode, fault_mask=mask, **do_fields(do_bits)) == py
    py_tick, py_do, py_mode, py_mask = codec.RPDO2.unpack(py)
    assert c_unpack(lib, "rpdo2", py) == {"tick": py_tick, **do_fields(py_do), "governor_mode": py_mode,
                                          "fault_mask": py_mask}


@settings(max_examples=100, deadline=None)
@given(state=u8)
def test_heartbeats(lib, state):
    py = py_frame(codec.pack_heartbeat, codec.DLC_HB, state)
    for frame in ("hb_fw", "hb_io"):
        assert c_pack(lib, frame, nmt_state=state) == py
        assert c_unpack(lib, frame, py) == {"nmt_state": state}
