"""Firmware (HAL / supervision) fault bits: ``FaultMask`` on RPDO2 and the
``faults`` column of the firmware trace; passed to the law as
``GovernorInputs.io_faults``.

Each bit names the condition and the safe action the firmware takes (see
governor_fw/supervision.py and hal/conditioning.py). Bits marked *latched* stay set until an
emergency-stop reset (DI ``EstopReset`` or MAVLink command) after the cause
is gone; the others reflect the current tick.
"""
from __future__ import annotations

INPUT_MISSING = 1 << 0      # input sets incomplete for IN_MISS_S (s) in a row -> signals of missing frames invalid (law holds last good)
INPUT_LATE = 1 << 1         # a frame of an earlier tick arrived after its window -> discarded
INPUT_DUPLICATE = 1 << 2    # a second frame with the same id for tick k -> discarded, first copy kept
INPUT_STALE = 1 << 3        # tick tag neither k nor k-1 (stale / other run) -> discarded
FRAME_LENGTH = 1 << 4       # known id with a wrong DLC -> discarded
FRAME_UNKNOWN_ID = 1 << 5   # identifier not in the database -> discarded
AI_OVERRANGE = 1 << 6       # A/D count >= 21 mA (short / beyond converter span) -> channel invalid, last good held
AI_OPEN_CIRCUIT = 1 << 7    # A/D count <= 3.6 mA (open 4-20 mA loop) -> channel invalid, last good held
AI_WARNING = 1 << 8         # A/D count in a NAMUR warning band -> value clamped to the span, still used
GATE_FB_FAIL = 1 << 9       # guide-vane stroke feedback invalid -> last good stroke held, law told (gate_valid False)
BLADE_FB_FAIL = 1 << 10     # runner-blade stroke feedback invalid -> last good held (blade_valid False)
POWER_MEAS_FAIL = 1 << 11   # active power measurement invalid -> last good held (power_valid False)
HEAD_MEAS_FAIL = 1 << 12    # head measurement invalid -> last good held (head_valid False)
UNIT_FREQ_FAIL = 1 << 13    # unit frequency capture lost or implausible
GRID_FREQ_FAIL = 1 << 14    # grid frequency capture lost or implausible -> grid_freq_valid False
PLANT_LOST = 1 << 15        # latched: I/O node silent (no frame, no heartbeat) beyond the plant timeout -> emergency shutdown
WATCHDOG = 1 << 16          # latched: watchdog expired (hung / overrunning control task) -> emergency shutdown
OVERRUN = 1 << 17           # control cycle longer than T, or realtime ticks missed (realtime only)
CAN_RX_ERROR = 1 << 18      # receive thread error or ISR fault (counted, thread kept alive)
CAN_TX_ERROR = 1 << 19      # transmit failed or transmit queue overflow
HEARTBEAT_LOST = 1 << 20    # I/O node heartbeat (after a first one) not seen within the consumer time
PARAMS_FAULT = 1 << 21      # parameter store booted with an EEPROM fault (defaults used)
SETPOINT_RANGE = 1 << 22    # LCU set point outside its plausible range -> invalid, law holds the last good
ESD_LATCHED = 1 << 23       # emergency shutdown output latched by the firmware (plant lost, watchdog, bus conflict)
BUS_CONFLICT = 1 << 24      # latched: a frame with one of this node's own transmit ids that it did not send (a second SYNC / RPDO producer) -> emergency shutdown

# The speed measurement's loss and its redundant replacement (grid frequency
# with the breaker closed), and the trip when no speed is left, are decided
# by the law from speed_valid / grid_freq_valid (governor.py FAULT_SPEED_*).

LATCHED = PLANT_LOST | WATCHDOG | BUS_CONFLICT | ESD_LATCHED

# Bits passed to the law as GovernorInputs.io_faults (any of them raises its
# FAULT_IO -> governor fault DO, ready cleared): loss of the I/O link or of
# the firmware's own integrity. Per-signal problems reach the law through the
# *_valid flags instead (it holds, replaces or trips per signal), and
# discarded frames (late, duplicate, stale, wrong length, unknown id) and
# NAMUR warnings are reported on the bus and in the trace only.
LAW_MASK = INPUT_MISSING | PLANT_LOST | WATCHDOG | BUS_CONFLICT | CAN_RX_ERROR | CAN_TX_ERROR | ESD_LATCHED

NAMES = {
    INPUT_MISSING: "input_missing", INPUT_LATE: "input_late", INPUT_DUPLICATE: "input_duplicate",
    INPUT_STALE: "input_stale", FRAME_LENGTH: "frame_length", FRAME_UNKNOWN_ID: "frame_unknown_id",
    AI_OVERRANGE: "ai_overrange", AI_OPEN_CIRCUIT: "ai_open_circuit", AI_WARNING: "ai_warning",
    GATE_FB_FAIL: "gate_fb_fail", BLADE_FB_FAIL: "blade_fb_fail", POWER_MEAS_FAIL: "power_meas_fail",
    HEAD_MEAS_FAIL: "head_meas_fail", UNIT_FREQ_FAIL: "unit_freq_fail", GRID_FREQ_FAIL: "grid_freq_fail",
    PLANT_LOST: "plant_lost", WATCHDOG: "watchdog", OVERRUN: "overrun", CAN_RX_ERROR: "can_rx_error",
    CAN_TX_ERROR: "can_tx_error", HEARTBEAT_LOST: "heartbeat_lost", PARAMS_FAULT: "params_fault",
    SETPOINT_RANGE: "setpoint_range", ESD_LATCHED: "esd_latched", BUS_CONFLICT: "bus_conflict",
}


def describe(mask: int) -> str:
    """'a|b|c' names of the bits set in ``mask`` ('' when none)."""
    return "|".join(name for bit, name in NAMES.items() if mask & bit)
