"""The firmware's hand-written codec agrees with configs/governor.dbc.

Every frame both ways, over each signal's whole range (hypothesis):
hand-packed -> cantools decode, and cantools encode -> hand-unpacked.
"""
from __future__ import annotations

from pathlib import Path

import cantools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.hal import codec
from governor_fw.hal.analog import ADC_FULL_SCALE, count_to_ma

DBC = Path(__file__).resolve().parents[1] / "configs" / "governor.dbc"
DB = cantools.database.load_file(str(DBC))
LSB_MA = 24.0 / 65535

u8 = st.integers(0, 0xFF)
u16 = st.integers(0, 0xFFFF)
i16 = st.integers(-0x8000, 0x7FFF)
u32 = st.integers(0, 0xFFFFFFFF)
bit = st.integers(0, 1)
HYP = settings(max_examples=300, deadline=None)


def msg(frame_id):
    return DB.get_message_by_frame_id(frame_id)


# -- structure ---------------------------------------------------------------------------
def test_every_frame_is_known_with_its_length_and_sender():
    expected = {
        codec.ID_SYNC: ("SYNC", codec.DLC_SYNC, "GovernorFW"),
        codec.ID_TPDO1: ("IO_TPDO1_Analog", codec.DLC_TPDO1, "IoNode"),
        codec.ID_TPDO2: ("IO_TPDO2_UnitFreqHead", codec.DLC_TPDO2, "IoNode"),
        codec.ID_TPDO3: ("IO_TPDO3_GridFreqDI", codec.DLC_TPDO3, "IoNode"),
        codec.ID_TPDO4: ("IO_TPDO4_LcuSetpoints", codec.DLC_TPDO4, "IoNode"),
        codec.ID_RPDO1: ("FW_RPDO1_Actuators", codec.DLC_RPDO1, "GovernorFW"),
        codec.ID_RPDO2: ("FW_RPDO2_DigitalOut", codec.DLC_RPDO2, "GovernorFW"),
        codec.ID_HB_FW: ("FW_Heartbeat", codec.DLC_HB, "GovernorFW"),
        codec.ID_HB_IO: ("IO_Heartbeat", codec.DLC_HB, "IoNode"),
    }
    assert {m.frame_id for m in DB.messages} == set(expected)
    for fid, (name, dlc, sender) in expected.items():
        m = msg(fid)
        assert (m.name, m.length, m.senders) == (name, dlc, [sender])
        assert not m.is_extended_frame and m.length <= 8
        assert all(s.byte_order == "little_endian" for s in m.signals)
    # the firmware transmits exactly the frames the DBC says it sends
    assert codec.FW_TX_IDS == {m.frame_id for m in DB.messages if m.senders == ["GovernorFW"]}


def test_every_cycle_frame_carries_the_tick_tag():
    for fid in (codec.ID_TPDO1, codec.ID_TPDO2, codec.ID_TPDO3, codec.ID_TPDO4, codec.ID_RPDO1, codec.ID_RPDO2):
        s = msg(fid).get_signal_by_name("Tick")
        assert (s.start, s.length, s.is_signed, s.scale) == (0, 16, False, 1)
    s = msg(codec.ID_SYNC).get_signal_by_name("SyncTick")
    assert (s.start, s.length, s.is_signed) == (0, 32, False)


def test_converter_signals_decode_in_milliamps():
    for fid, names in ((codec.ID_TPDO1, ("GateStroke", "BladeStroke", "ActivePower")),
                       (codec.ID_TPDO2, ("Head",)), (codec.ID_RPDO1, ("GateCmd", "BladeCmd"))):
        for n in names:
            s = msg(fid).get_signal_by_name(n)
            assert s.unit == "mA" and s.length == 16 and not s.is_signed
            assert s.scale * ADC_FULL_SCALE == pytest.approx(24.0, rel=1e-15)
            assert (s.minimum, s.maximum) == (0, 24)


# -- hand-packed -> cantools -------------------------------------------------------------
@HYP
@given(k=u32)
def test_sync_pack_decodes(k):
    buf = bytearray(codec.DLC_SYNC)
    codec.pack_sync(buf, k)
    assert DB.decode_message(codec.ID_SYNC, bytes(buf)) == {"SyncTick": k}


@HYP
@given(tick=u32, gate=u16, blade=u16)
def test_rpdo1_pack_decodes(tick, gate, blade):
    buf = bytearray(codec.DLC_RPDO1)
    codec.pack_rpdo1(buf, tick, gate, blade)
    d = DB.decode_message(codec.ID_RPDO1, bytes(buf))
    assert d["Tick"] == tick % 65536
    assert d["GateCmd"] == pytest.approx(count_to_ma(gate), abs=1e-12)
    assert d["BladeCmd"] == pytest.approx(count_to_ma(blade), abs=1e-12)


@HYP
@given(tick=u16, do_bits=st.integers(0, 0x3F), mode=u8, faults=u32)
def test_rpdo2_pack_decodes(tick, do_bits, mode, faults):
    buf = bytearray(codec.DLC_RPDO2)
    codec.pack_rpdo2(buf, tick, do_bits, mode, faults)
    d = DB.decode_message(codec.ID_RPDO2, bytes(buf), decode_choices=False)
    assert d["Tick"] == tick and d["GovernorMode"] == mode and d["FaultMask"] == faults
    for name, b in (("EmergencyShutdown", codec.DO_EMERGENCY_SHUTDOWN), ("SpeedRelay95", codec.DO_SPEED_RELAY_95),
                    ("SpeedRelay5", codec.DO_SPEED_RELAY_5), ("GovernorFault", codec.DO_GOVERNOR_FAULT),
                    ("Ready", codec.DO_READY), ("SyncPermit", codec.DO_SYNC_PERMIT)):
        assert d[name] == (1 if do_bits & b else 0), name


@HYP
@given(state=st.sampled_from([codec.NMT_BOOT_UP, codec.NMT_STOPPED, codec.NMT_OPERATIONAL,
                              codec.NMT_PRE_OPERATIONAL]))
def test_heartbeat_pack_decodes(state):
    buf = bytearray(1)
    codec.pack_heartbeat(buf, state)
    assert DB.decode_message(codec.ID_HB_FW, bytes(buf), decode_choices=False) == {"NmtState": state}


@HYP
@given(tick=u16, gate=u16, blade=u16, power=u16)
def test_tpdo1_pack_decodes(tick, gate, blade, power):
    buf = bytearray(8)
    codec.pack_tpdo1(buf, tick, gate, blade, power)
    d = DB.decode_message(codec.ID_TPDO1, bytes(buf))
    assert d["Tick"] == tick
    for name, c in (("GateStroke", gate), ("BladeStroke", blade), ("ActivePower", power)):
        assert d[name] == pytest.approx(c * LSB_MA, abs=1e-12)


@HYP
@given(tick=u16, cnt=u32, head=u16)
def test_tpdo2_pack_decodes(tick, cnt, head):
    buf = bytearray(8)
    codec.pack_tpdo2(buf, tick, cnt, head)
    d = DB.decode_message(codec.ID_TPDO2, bytes(buf))
    assert (d["Tick"], d["UnitFreqCount"]) == (tick, cnt)
    assert d["Head"] == pytest.approx(head * LSB_MA, abs=1e-12)


@HYP
@given(tick=u16, cnt=u32, di=u8, di2=st.integers(0, 1))
def test_tpdo3_pack_decodes(tick, cnt, di, di2):
    buf = bytearray(8)
    codec.pack_tpdo3(buf, tick, cnt, di, di2)
    d = DB.decode_message(codec.ID_TPDO3, bytes(buf), decode_choices=False)
    assert (d["Tick"], d["GridFreqCount"]) == (tick, cnt)
    for name, b in (("GenBreakerClosed", codec.DI_BREAKER_CLOSED), ("FieldBreakerClosed", codec.DI_FIELD_BREAKER),
                    ("StartRequest", codec.DI_START), ("StopRequest", codec.DI_STOP),
                    ("EstopRequest", codec.DI_ESTOP), ("ServoLockReleased", codec.DI_SERVO_LOCK_RELEASED)):
        assert d[name] == (1 if di & b else 0), name
    assert d["ControlModeRequest"] == (di >> codec.DI_MODE_SHIFT) & codec.DI_MODE_MASK
    assert d["EstopReset"] == di2


@HYP
@given(tick=u16, psp=i16, fsp=u16)
def test_tpdo4_pack_decodes(tick, psp, fsp):
    buf = bytearray(6)
    codec.pack_tpdo4(buf, tick, psp, fsp)
    d = DB.decode_message(codec.ID_TPDO4, bytes(buf))
    assert d["Tick"] == tick
    assert d["PowerSetpoint"] == psp * codec.POWER_SETPOINT_LSB      # exact: binary scales
    assert d["FreqSetpoint"] == fsp * codec.FREQ_SETPOINT_LSB


# -- cantools-encoded -> hand-unpacked (what the plant node sends / receives) -------------
@HYP
@given(tick=u16, gate=u16, blade=u16, power=u16)
def test_cantools_tpdo1_unpacks(tick, gate, blade, power):
    data = DB.encode_message(codec.ID_TPDO1, {"Tick": tick, "GateStroke": gate * LSB_MA,
                                              "BladeStroke": blade * LSB_MA, "ActivePower": power * LSB_MA})
    assert len(data) == codec.DLC_TPDO1
    assert codec.TPDO1.unpack_from(data) == (tick, gate, blade, power)


@HYP
@given(tick=u16, cnt=u32, head=u16)
def test_cantools_tpdo2_unpacks(tick, cnt, head):
    data = DB.encode_message(codec.ID_TPDO2, {"Tick": tick, "UnitFreqCount": cnt, "Head": head * LSB_MA})
    assert codec.TPDO2.unpack_from(data) == (tick, cnt, head)


@HYP
@given(tick=u16, cnt=u32, bits=st.lists(bit, min_size=6, max_size=6), mode=st.integers(0, 3), reset=bit)
def test_cantools_tpdo3_unpacks(tick, cnt, bits, mode, reset):
    names = ("GenBreakerClosed", "FieldBreakerClosed", "StartRequest", "StopRequest", "EstopRequest",
             "ServoLockReleased")
    sig = {"Tick": tick, "GridFreqCount": cnt, "ControlModeRequest": mode, "EstopReset": reset}
    sig.update(dict(zip(names, bits)))
    data = DB.encode_message(codec.ID_TPDO3, sig)
    t, c, di, di2 = codec.TPDO3.unpack_from(data)
    assert (t, c, di2) == (tick, cnt, reset)
    masks = (codec.DI_BREAKER_CLOSED, codec.DI_FIELD_BREAKER, codec.DI_START, codec.DI_STOP, codec.DI_ESTOP,
             codec.DI_SERVO_LOCK_RELEASED)
    assert [1 if di & m else 0 for m in masks] == bits
    assert (di >> codec.DI_MODE_SHIFT) & codec.DI_MODE_MASK == mode


@HYP
@given(tick=u16, psp=st.floats(-2.0, 1.99993896484375), fsp=st.floats(0.0, 1.999969482421875))
def test_cantools_tpdo4_unpacks(tick, psp, fsp):
    data = DB.encode_message(codec.ID_TPDO4, {"Tick": tick, "PowerSetpoint": psp, "FreqSetpoint": fsp})
    t, p_raw, f_raw = codec.TPDO4.unpack_from(data)
    assert t == tick
    assert abs(p_raw * codec.POWER_SETPOINT_LSB - psp) <= codec.POWER_SETPOINT_LSB
    assert abs(f_raw * codec.FREQ_SETPOINT_LSB - fsp) <= codec.FREQ_SETPOINT_LSB


@HYP
@given(tick=u16, gate=u16, blade=u16)
def test_cantools_rpdo1_unpacks(tick, gate, blade):
    data = DB.encode_message(codec.ID_RPDO1, {"Tick": tick, "GateCmd": gate * LSB_MA, "BladeCmd": blade * LSB_MA})
    assert codec.RPDO1.unpack_from(data) == (tick, gate, blade)


@HYP
@given(tick=u16, bits=st.lists(bit, min_size=6, max_size=6), mode=u8, faults=u32)
def test_cantools_rpdo2_unpacks(tick, bits, mode, faults):
    names = ("EmergencyShutdown", "SpeedRelay95", "SpeedRelay5", "GovernorFault", "Ready", "SyncPermit")
    sig = {"Tick": tick, "GovernorMode": mode, "FaultMask": faults}
    sig.update(dict(zip(names, bits)))
    data = DB.encode_message(codec.ID_RPDO2, sig)
    t, do, m, f = codec.RPDO2.unpack_from(data)
    assert (t, m, f) == (tick, mode, faults)
    assert do == sum(b << i for i, b in enumerate(bits))


@HYP
@given(k=u32)
def test_cantools_sync_unpacks(k):
    assert codec.SYNC.unpack_from(DB.encode_message(codec.ID_SYNC, {"SyncTick": k})) == (k,)


def test_tick_distance_is_wrap_safe():
    assert codec.tick_distance(5, 5) == 0
    assert codec.tick_distance(4, 5) == -1
    assert codec.tick_distance(0xFFFF, 0x10000) == -1      # k = 65536: previous tag 65535
    assert codec.tick_distance(0, 0x1FFFF) == 1
    assert codec.tick_distance(3, 0x10000 + 3) == 0         # same tag one wrap later
    assert codec.tick_distance(0x8000 + 5, 5) == -32768


def test_setpoint_raw_conversions_saturate():
    assert codec.power_setpoint_to_raw(5.0) == 32767 and codec.power_setpoint_to_raw(-5.0) == -32768
    assert codec.freq_setpoint_to_raw(-1.0) == 0 and codec.freq_setpoint_to_raw(3.0) == 65535
    assert codec.freq_setpoint_to_raw(1.0) == 32768


# -- value tables: the names `cantools decode` prints -----------------------------------------

def test_governor_mode_and_fault_mask_value_tables_are_the_firmwares_names():
    from governor_fw.control.codes import MODE_NAMES
    from governor_fw.hal import faults
    rpdo2 = DB.get_message_by_frame_id(codec.ID_RPDO2)
    modes = {int(v): str(n) for v, n in rpdo2.get_signal_by_name("GovernorMode").choices.items()}
    assert modes == dict(enumerate(MODE_NAMES))
    bits = {int(v): str(n) for v, n in rpdo2.get_signal_by_name("FaultMask").choices.items()}
    assert bits == {0: "none", **faults.NAMES}


def test_cantools_decode_prints_mode_and_fault_names():
    """`cantools decode` on a candump line of an RPDO2 packed by the firmware's codec."""
    import subprocess
    import sys
    from governor_fw.control.codes import MODE_EMERGENCY_STOP, MODE_GRID_POWER
    from governor_fw.hal import faults
    lines = []
    for mode, mask in ((MODE_GRID_POWER, 0), (MODE_EMERGENCY_STOP, faults.PLANT_LOST),
                       (MODE_EMERGENCY_STOP, faults.PLANT_LOST | faults.ESD_LATCHED)):
        buf = bytearray(codec.DLC_RPDO2)
        codec.pack_rpdo2(buf, 7, codec.DO_READY, mode, mask)
        lines.append(f"  vcan0  {codec.ID_RPDO2:03X}   [8]  " + " ".join(f"{b:02X}" for b in buf))
    done = subprocess.run([sys.executable, "-m", "cantools", "decode", "--single-line", str(DBC)],
                          input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=60)
    out = done.stdout.splitlines()
    assert done.returncode == 0 and len(out) == 3, done.stderr
    assert "GovernorMode: grid_power" in out[0] and "FaultMask: none" in out[0]
    assert "GovernorMode: emergency_stop" in out[1] and "FaultMask: plant_lost" in out[1]
    # several bits at once: no single name, the number (faults.describe() spells it)
    assert f"FaultMask: {faults.PLANT_LOST | faults.ESD_LATCHED}" in out[2]
