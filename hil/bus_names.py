"""Names of the bus's enumerated values, read from the DBC's value tables (configs/governor.dbc
`VAL_`, cantools `signal.choices`): the NMT state of a heartbeat, the LCU's control-mode request,
the governor's mode and fault bits of RPDO2.
DESIGN.md "CAN bus" (the DBC is the single source of truth for frames).

The DBC spells a name as an identifier (`pre_operational`); the names here are spoken the CANopen
way, with hyphens (`pre-operational`), as run.json and the bench's output say them."""
from __future__ import annotations

import functools
from pathlib import Path

DBC_PATH = Path(__file__).resolve().parents[1] / "configs" / "governor.dbc"


@functools.cache
def database():
    """The CAN database (a cantools Database), loaded once per process."""
    import cantools
    return cantools.database.load_file(str(DBC_PATH))


def value_table(message: str, signal: str, db=None) -> dict[str, int]:
    """{name as the DBC spells it: raw value} of the value table of ``signal`` in ``message`` of
    ``db`` (default: the repository's DBC); empty: no table."""
    choices = (db or database()).get_message_by_name(message).get_signal_by_name(signal).choices or {}
    return {str(name): int(code) for code, name in choices.items()}


def value_names(message: str, signal: str) -> dict[int, str]:
    """{raw value: name} of the value table of ``signal`` in ``message`` (empty: no table)."""
    return {code: name.replace("_", "-") for name, code in value_table(message, signal).items()}


def nmt_states(heartbeat: str) -> dict[int, str]:
    """{NMT state: name} of a heartbeat (FW_Heartbeat 0x701, IO_Heartbeat 0x702): boot-up, stopped, ..."""
    return value_names(heartbeat, "NmtState")


def control_modes() -> dict[int, str]:
    """{code: name} of the LCU's control-mode request (ControlModeRequest of IO_TPDO3_GridFreqDI):
    none, opening, power, frequency."""
    return value_names("IO_TPDO3_GridFreqDI", "ControlModeRequest")


def governor_modes() -> dict[int, str]:
    """{code: name as the DBC spells it} of the firmware's mode (GovernorMode of FW_RPDO2_DigitalOut):
    stopped, starting, no_load, grid_opening, ..."""
    return {code: name for name, code in value_table("FW_RPDO2_DigitalOut", "GovernorMode").items()}


def fault_bits() -> dict[int, str]:
    """{bit value: name} of the firmware's fault word (FaultMask of FW_RPDO2_DigitalOut), each single
    bit (the table's 0 "none" left out): input_missing, ..., plant_lost, ..."""
    return {code: name for name, code in value_table("FW_RPDO2_DigitalOut", "FaultMask").items() if code}
