"""The node's view of the CAN database (docs/DESIGN.md "CAN bus"): the messages it sends and
consumes, the signals it needs in each, which reading rides where, and the value tables it
codes by name (NMT states, LCU control modes), read once from configs/governor.dbc.

Frames are encoded and decoded with cantools straight from the DBC (``--dbc``); nothing is
shared with the firmware's hand-written codec, so every run cross-checks it.
"""
from __future__ import annotations

from hil import bus_names

NODE_ID = 2          # CANopen node id of the I/O node (this process)
FW_NODE_ID = 1       # the firmware's
DEFAULT_DBC = bus_names.DBC_PATH

SYNC_NAME = "SYNC"
TPDO_NAMES = ("IO_TPDO1_Analog", "IO_TPDO2_UnitFreqHead", "IO_TPDO3_GridFreqDI", "IO_TPDO4_LcuSetpoints")
RPDO_NAMES = ("FW_RPDO1_Actuators", "FW_RPDO2_DigitalOut")
FW_HEARTBEAT_NAME = "FW_Heartbeat"
IO_HEARTBEAT_NAME = "IO_Heartbeat"

# Every signal the node reads or writes, per message: a --dbc without one is refused.
REQUIRED_SIGNALS = {
    SYNC_NAME: ("SyncTick",),
    TPDO_NAMES[0]: ("Tick", "GateStroke", "BladeStroke", "ActivePower"),
    TPDO_NAMES[1]: ("Tick", "UnitFreqCount", "Head"),
    TPDO_NAMES[2]: ("Tick", "GridFreqCount", "GenBreakerClosed", "FieldBreakerClosed", "StartRequest",
                    "StopRequest", "EstopRequest", "ServoLockReleased", "ControlModeRequest", "EstopReset"),
    TPDO_NAMES[3]: ("Tick", "PowerSetpoint", "FreqSetpoint"),
    RPDO_NAMES[0]: ("Tick", "GateCmd", "BladeCmd"),
    RPDO_NAMES[1]: ("Tick", "EmergencyShutdown", "SpeedRelay95", "SpeedRelay5", "GovernorFault",
                    "Ready", "SyncPermit", "GovernorMode", "FaultMask"),
    FW_HEARTBEAT_NAME: ("NmtState",),
    IO_HEARTBEAT_NAME: ("NmtState",),
}

# Which reading rides in which TPDO (index into TPDO_NAMES), and its DBC signal name.
ANALOG_SIGNALS = {"gate": (0, "GateStroke"), "blade": (0, "BladeStroke"),
                  "power": (0, "ActivePower"), "head": (1, "Head")}
CAPTURE_SIGNALS = {"unit_freq": (1, "UnitFreqCount"), "grid_freq": (2, "GridFreqCount")}


# CANopen NMT states (the two heartbeats share the table); the DBC spells boot_up, pre_operational.
NMT_STATES = bus_names.value_table(IO_HEARTBEAT_NAME, "NmtState")
NMT_BOOT = NMT_STATES["boot_up"]
NMT_STOPPED = NMT_STATES["stopped"]
NMT_OPERATIONAL = NMT_STATES["operational"]
NMT_PREOP = NMT_STATES["pre_operational"]
# LCU control-mode request (TPDO3): none, opening, power, frequency, as the scenario names them.
CONTROL_MODE_CODES = bus_names.value_table(TPDO_NAMES[2], "ControlModeRequest")
