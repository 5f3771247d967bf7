"""Output stage: the law's outputs of tick k -> D/A counts, DO bits, RPDO1/RPDO2 tagged k.

``write`` and ``pack`` run inside one critical section of the control task (the watchdog
ISR cannot tear them); ``send`` queues the two frames. ``force_safe_state`` is the watchdog
ISR's path: the emergency shutdown on the bus now, gate D/A to its closed end.
"""
from __future__ import annotations

from . import codec
from .analog import AnalogOutput
from .can_controller import CanController, TxMailbox
from .dio import DigitalOutputs


class OutputStage:
    """D/A channels (spans in pu at 4 mA / 20 mA), DO port and the two output frames."""

    __slots__ = ("can", "ao_gate", "ao_blade", "dout", "tx_rpdo1", "tx_rpdo2",
                 "gate_count", "blade_count", "do_bits")

    def __init__(self, can: CanController, ao_spans: dict) -> None:
        self.can = can
        self.ao_gate = AnalogOutput("gate", *ao_spans["gate"])
        self.ao_blade = AnalogOutput("blade", *ao_spans["blade"])
        self.dout = DigitalOutputs()
        self.tx_rpdo1 = TxMailbox(codec.ID_RPDO1, codec.DLC_RPDO1)
        self.tx_rpdo2 = TxMailbox(codec.ID_RPDO2, codec.DLC_RPDO2)
        self.gate_count = 0      # what this tick wrote (counts, DO bits)
        self.blade_count = 0
        self.do_bits = 0

    def write(self, out, governor_fault: bool) -> None:
        """D/A and DO from the law's outputs (a GovernorOutputs); with the emergency shutdown
        latched the gate goes to its closed end whatever the law commands."""
        if self.dout.esd_latched:
            self.gate_count = self.ao_gate.write(0.0)
        else:
            self.gate_count = self.ao_gate.write(out.gate_cmd)
        self.blade_count = self.ao_blade.write(out.blade_cmd)
        self.do_bits = self.dout.write(out.emergency_shutdown, out.speed_relay_95, out.speed_relay_5,
                                       governor_fault, out.ready, out.sync_permit)

    def pack(self, k: int, mode: int, fault_mask: int) -> None:
        """RPDO1 (stroke commands) and RPDO2 (DO, mode, FaultMask) of tick k."""
        codec.pack_rpdo1(self.tx_rpdo1.data, k, self.gate_count, self.blade_count)
        codec.pack_rpdo2(self.tx_rpdo2.data, k, self.do_bits, mode, fault_mask)

    def send(self) -> bool:
        """Queue RPDO1 then RPDO2; False when the transmit queue refused one."""
        return self.can.transmit(self.tx_rpdo1) and self.can.transmit(self.tx_rpdo2)

    def force_safe_state(self, k: int, mode: int, fault_mask: int) -> None:
        """Emergency shutdown latched, gate to its closed end, both frames out now (ISR context)."""
        do_bits = self.dout.trip()
        gate_count = self.ao_gate.write(0.0)
        codec.pack_rpdo1(self.tx_rpdo1.data, k, gate_count, self.ao_blade.count)
        codec.pack_rpdo2(self.tx_rpdo2.data, k, do_bits, mode, fault_mask)
        self.can.transmit(self.tx_rpdo1)
        self.can.transmit(self.tx_rpdo2)
