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


def test_governor_modes_and_fault_bits_come_from_the_dbc():
    modes = bus_names.governor_modes()
    assert modes[0] == "stopped" and modes[2] == "no_load" and modes[8] == "emergency_stop" and len(modes) == 9
    bits = bus_names.fault_bits()
    assert 0 not in bits and bits[1 << 15] == "plant_lost"
    assert all(b & (b - 1) == 0 for b in bits)   # single bits only
