"""Names of the bus's enumerated values, read from the DBC's value tables (configs/governor.dbc
`VAL_`, cantools `signal.choices`): the NMT state of a heartbeat, the LCU's control-mode request.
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
