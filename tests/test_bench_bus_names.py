"""The names the bench reports for the bus's enumerated values come from the DBC's value tables
(hil/bus_names.py): NMT states as run.json says them, control modes as scenarios name them."""
from hil import bus_names
from hil.scenario import CONTROL_MODES


def test_nmt_states_are_the_dbc_table_spoken_the_canopen_way():
    want = {0: "boot-up", 4: "stopped", 5: "operational", 127: "pre-operational"}
    assert bus_names.nmt_states("IO_Heartbeat") == want
    assert bus_names.nmt_states("FW_Heartbeat") == want


def test_control_modes_of_the_dbc_are_the_scenario_names():
    modes = bus_names.control_modes()
    assert modes[0] == "none"                      # no request: the firmware keeps its mode
    assert tuple(name for code, name in sorted(modes.items()) if code) == CONTROL_MODES


def test_a_signal_without_a_value_table_has_no_names():
    assert bus_names.value_names("SYNC", "SyncTick") == {}
