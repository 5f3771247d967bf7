"""Frame codec, packed and unpacked by hand (as the C port will).

Must agree with ``configs/governor.dbc`` (tests/test_dbc_codec.py checks every
signal against cantools). All layouts are little-endian (CANopen / Intel),
classic CAN, no padding. Offsets are byte offsets in the data field.

====== ============================ === ==================================================
id     frame                        DLC layout (offset:type name)
====== ============================ === ==================================================
0x080  SYNC                         4   0:u32 k
0x182  IO_TPDO1_Analog              8   0:u16 tick 2:u16 gate_stroke 4:u16 blade_stroke 6:u16 active_power
0x282  IO_TPDO2_UnitFreqHead        8   0:u16 tick 2:u32 unit_freq_count 6:u16 head
0x382  IO_TPDO3_GridFreqDI          8   0:u16 tick 2:u32 grid_freq_count 6:u8 di 7:u8 di2
0x482  IO_TPDO4_LcuSetpoints        6   0:u16 tick 2:i16 power_setpoint (Q2.14) 4:u16 freq_setpoint (Q1.15)
0x202  FW_RPDO1_Actuators           6   0:u16 tick 2:u16 gate_cmd 4:u16 blade_cmd
0x302  FW_RPDO2_DigitalOut          8   0:u16 tick 2:u8 do 3:u8 mode 4:u32 fault_mask
0x701  FW_Heartbeat                 1   0:u8 NMT state
0x702  IO_Heartbeat                 1   0:u8 NMT state
====== ============================ === ==================================================

Bit fields: ``di`` bit 0 generator breaker closed, 1 field breaker closed,
2 start request, 3 stop request, 4 emergency-stop request, 5 servomotor lock
released, 6..7 control mode request (0 none, 1 opening, 2 power, 3
frequency); ``di2`` bit 0 emergency-stop reset. ``do`` bit 0 emergency
shutdown, 1 speed relay n > 95 %, 2 speed relay n < 5 %, 3 governor fault,
4 ready, 5 sync permit. Tick tags are k mod 2**16.
"""
from __future__ import annotations

import struct

NODE_FW = 1
NODE_IO = 2

ID_SYNC = 0x080
ID_TPDO1 = 0x180 + NODE_IO   # analog: gate, blade, power
ID_TPDO2 = 0x280 + NODE_IO   # unit frequency capture, head
ID_TPDO3 = 0x380 + NODE_IO   # grid frequency capture, DI
ID_TPDO4 = 0x480 + NODE_IO   # LCU setpoints
ID_RPDO1 = 0x200 + NODE_IO   # D/A: gate, blade commands
ID_RPDO2 = 0x300 + NODE_IO   # DO, mode, fault mask
ID_HB_FW = 0x700 + NODE_FW
ID_HB_IO = 0x700 + NODE_IO

# Identifiers this node transmits (its own frames, dropped when echoed back).
FW_TX_IDS = frozenset((ID_SYNC, ID_RPDO1, ID_RPDO2, ID_HB_FW))
# Receive acceptance filter (a kernel filter on SocketCAN, python-can's software filter
# elsewhere): what the firmware consumes, the I/O node's TPDOs and heartbeat, plus its own
# transmit identifiers: on a bus that echoes our frames (udp_multicast) the echo of SYNC(k)
# marks where the answer to it begins; on SocketCAN our own frames never come back, so a
# frame with one of our identifiers there is another sender's (a bus conflict to supervise).
FW_RX_IDS = (ID_TPDO1, ID_TPDO2, ID_TPDO3, ID_TPDO4, ID_HB_IO, *sorted(FW_TX_IDS))
FW_RX_FILTERS = tuple({"can_id": i, "can_mask": 0x7FF, "extended": False} for i in FW_RX_IDS)

DLC_SYNC = 4
DLC_TPDO1 = 8
DLC_TPDO2 = 8
DLC_TPDO3 = 8
DLC_TPDO4 = 6
DLC_RPDO1 = 6
DLC_RPDO2 = 8
DLC_HB = 1

TICK_MASK = 0xFFFF

SYNC = struct.Struct("<I")        # k
TPDO1 = struct.Struct("<HHHH")    # tick, gate, blade, power counts
TPDO2 = struct.Struct("<HIH")     # tick, unit freq count, head count
TPDO3 = struct.Struct("<HIBB")    # tick, grid freq count, di, di2
TPDO4 = struct.Struct("<HhH")     # tick, power setpoint Q2.14, freq setpoint Q1.15
RPDO1 = struct.Struct("<HHH")     # tick, gate cmd, blade cmd counts
RPDO2 = struct.Struct("<HBBI")    # tick, do, mode, fault mask
HB = struct.Struct("<B")          # NMT state

# DI bits (TPDO3 byte 6) and byte 7.
DI_BREAKER_CLOSED = 1 << 0
DI_FIELD_BREAKER = 1 << 1
DI_START = 1 << 2
DI_STOP = 1 << 3
DI_ESTOP = 1 << 4
DI_SERVO_LOCK_RELEASED = 1 << 5
DI_MODE_SHIFT = 6
DI_MODE_MASK = 0x3
DI2_ESTOP_RESET = 1 << 0

MODE_REQ_NONE = 0
MODE_REQ_OPENING = 1
MODE_REQ_POWER = 2
MODE_REQ_FREQUENCY = 3

# DO bits (RPDO2 byte 2).
DO_EMERGENCY_SHUTDOWN = 1 << 0
DO_SPEED_RELAY_95 = 1 << 1
DO_SPEED_RELAY_5 = 1 << 2
DO_GOVERNOR_FAULT = 1 << 3
DO_READY = 1 << 4
DO_SYNC_PERMIT = 1 << 5

# CANopen NMT states (heartbeat byte).
NMT_BOOT_UP = 0x00
NMT_STOPPED = 0x04
NMT_OPERATIONAL = 0x05
NMT_PRE_OPERATIONAL = 0x7F

# Fixed-point per-unit scales of the LCU setpoints.
POWER_SETPOINT_LSB = 1.0 / 16384.0   # Q2.14, int16
FREQ_SETPOINT_LSB = 1.0 / 32768.0    # Q1.15, uint16


def pack_sync(buf: bytearray, k: int) -> None:
    SYNC.pack_into(buf, 0, k & 0xFFFFFFFF)


def pack_rpdo1(buf: bytearray, tick: int, gate_cmd: int, blade_cmd: int) -> None:
    RPDO1.pack_into(buf, 0, tick & TICK_MASK, gate_cmd, blade_cmd)


def pack_rpdo2(buf: bytearray, tick: int, do_bits: int, mode: int, fault_mask: int) -> None:
    RPDO2.pack_into(buf, 0, tick & TICK_MASK, do_bits & 0xFF, mode & 0xFF, fault_mask & 0xFFFFFFFF)


def pack_heartbeat(buf: bytearray, state: int) -> None:
    HB.pack_into(buf, 0, state & 0xFF)


# Input-frame packers: used by the in-process fake I/O node of the tests and
# the benchmark (the real plant node encodes with cantools from the DBC).
def pack_tpdo1(buf: bytearray, tick: int, gate: int, blade: int, power: int) -> None:
    TPDO1.pack_into(buf, 0, tick & TICK_MASK, gate, blade, power)


def pack_tpdo2(buf: bytearray, tick: int, unit_count: int, head: int) -> None:
    TPDO2.pack_into(buf, 0, tick & TICK_MASK, unit_count, head)


def pack_tpdo3(buf: bytearray, tick: int, grid_count: int, di: int, di2: int) -> None:
    TPDO3.pack_into(buf, 0, tick & TICK_MASK, grid_count, di, di2)


def pack_tpdo4(buf: bytearray, tick: int, power_sp_raw: int, freq_sp_raw: int) -> None:
    TPDO4.pack_into(buf, 0, tick & TICK_MASK, power_sp_raw, freq_sp_raw)


def tick_distance(tag: int, k: int) -> int:
    """Signed distance tag - (k mod 2**16) in -32768..32767 (wrap-safe tick compare)."""
    d = (tag - k) & TICK_MASK
    return d - 0x10000 if d & 0x8000 else d


def power_setpoint_to_raw(pu: float) -> int:
    """pu -> int16 Q2.14, saturated."""
    r = int(round(pu * 16384.0))
    return -32768 if r < -32768 else 32767 if r > 32767 else r


def freq_setpoint_to_raw(pu: float) -> int:
    """pu -> uint16 Q1.15, saturated."""
    r = int(round(pu * 32768.0))
    return 0 if r < 0 else 65535 if r > 65535 else r
