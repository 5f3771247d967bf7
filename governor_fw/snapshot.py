"""FirmwareSnapshot: what the firmware publishes after each tick, the one record the telemetry
link and the firmware trace read (docs/DESIGN.md, "Firmware application")."""
from __future__ import annotations


class FirmwareSnapshot:
    """The state of the last tick (the same objects every tick; written at the end of the
    control task). ``inputs`` / ``outputs`` are the law's GovernorInputs / GovernorOutputs (pu),
    ``t`` simulated s, ``faults`` the firmware fault word (hal/faults.py), ``law_faults`` /
    ``events`` the law's, ``fw_events`` the firmware's (supervision.py), the D/A counts and DO
    bits sent, ``di_bits`` the DI word used, ``rx_present`` the frames of the tick's input set
    (hal/inputs.py PDO*), ``timing`` the PIT's TimingStats."""

    __slots__ = ("k", "t", "inputs", "outputs", "faults", "law_faults", "events", "fw_events",
                 "gate_cmd_count", "blade_cmd_count", "do_bits", "di_bits", "rx_present", "timing")

    def __init__(self, inputs, outputs) -> None:
        self.k = -1
        self.t = 0.0
        self.inputs = inputs
        self.outputs = outputs
        self.faults = 0
        self.law_faults = 0
        self.events = 0
        self.fw_events = 0
        self.gate_cmd_count = 0
        self.blade_cmd_count = 0
        self.do_bits = 0
        self.di_bits = 0
        self.rx_present = 0
        self.timing = None
