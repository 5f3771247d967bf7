"""Signal conditioning: the raw counts of one tick's input set -> the law's per-unit inputs.

Per channel: counts -> pu, validity, the driver status -> fault bits (faults.py), the
standstill rule of the unit frequency; the DI word; the LCU set points (with the ground
station's overrides) range-checked. A signal whose frame is missing this tick is passed
invalid with its last good value (the law holds it, then applies its signal-loss policy).
Board conventions: docs/DESIGN.md, "I/O board conventions".
"""
from __future__ import annotations

from . import codec
from . import faults as F
from .analog import AI_OK, AI_OPEN, AI_WARNING, AnalogInput
from .dio import DigitalInputs
from .freq import FC_NO_SIGNAL, FC_OK, FrequencyCapture
from .inputs import PDO1, PDO2, PDO3, PDO4, InputRecord

FREQ_STANDSTILL_PU = 0.1       # below this a lost frequency signal is taken as standstill
POWER_SETPOINT_RANGE = (-0.5, 1.5)   # plausible LCU set points, pu
FREQ_SETPOINT_RANGE = (0.8, 1.2)


def ai_fault_bits(status: int, fail_bit: int) -> int:
    """A/D channel status -> firmware fault bits (``fail_bit``: the channel's own FB/MEAS bit)."""
    if status == AI_OK:
        return 0
    if status == AI_WARNING:
        return F.AI_WARNING
    if status == AI_OPEN:
        return F.AI_OPEN_CIRCUIT | fail_bit
    return F.AI_OVERRANGE | fail_bit


class SignalConditioning:
    """The input drivers of the firmware and the law's input record they fill (``law_inputs``,
    a GovernorInputs). Spans in pu at 4 mA / 20 mA; ``fcap_clock_hz``, ``rated_hz`` in Hz."""

    __slots__ = ("ai_gate", "ai_blade", "ai_power", "ai_head", "fc_unit", "fc_grid", "din",
                 "law_inputs", "blade_used", "unit_lost", "psp_override", "fsp_override",
                 "psp_lcu_raw", "fsp_lcu_raw")

    def __init__(self, law_inputs, ai_spans: dict, fcap_clock_hz: float, rated_hz: float,
                 blade_used: bool) -> None:
        self.ai_gate = AnalogInput("gate", *ai_spans["gate"])
        self.ai_blade = AnalogInput("blade", *ai_spans["blade"])
        self.ai_power = AnalogInput("power", *ai_spans["power"])
        self.ai_head = AnalogInput("head", *ai_spans["head"], initial=1.0)
        self.fc_unit = FrequencyCapture("unit_freq", fcap_clock_hz, rated_hz)
        self.fc_grid = FrequencyCapture("grid_freq", fcap_clock_hz, rated_hz, initial=1.0)
        self.din = DigitalInputs()
        self.law_inputs = law_inputs
        self.blade_used = blade_used     # Kaplan: runner-blade feedback supervised
        self.unit_lost = False           # unit frequency signal lost while turning (sticky)
        self.psp_override = None         # ground-station set points (pu) and the LCU value they replaced
        self.fsp_override = None
        self.psp_lcu_raw = 0
        self.fsp_lcu_raw = 0

    def measurements(self, front: InputRecord, present: int) -> int:
        """A/D, frequency capture and DI of this tick's set -> fault bits."""
        fault = 0
        if present & PDO1:
            fault |= ai_fault_bits(self.ai_gate.update(front.gate), F.GATE_FB_FAIL)
            st = self.ai_blade.update(front.blade)
            if self.blade_used:
                fault |= ai_fault_bits(st, F.BLADE_FB_FAIL)
            fault |= ai_fault_bits(self.ai_power.update(front.power), F.POWER_MEAS_FAIL)
        else:
            self.ai_gate.valid = self.ai_blade.valid = self.ai_power.valid = False
        if present & PDO2:
            fault |= ai_fault_bits(self.ai_head.update(front.head), F.HEAD_MEAS_FAIL)
            fault |= self._unit_frequency(front.unit_count)
        else:
            self.ai_head.valid = False
            self.fc_unit.valid = False
        # DI hold their last state when the frame is missing
        if present & PDO3:
            if self.fc_grid.update(front.grid_count) != FC_OK:
                fault |= F.GRID_FREQ_FAIL
            self.din.update(front.di, front.di2)
        else:
            self.fc_grid.valid = False
        return fault

    def _unit_frequency(self, count: int) -> int:
        fu = self.fc_unit
        st = fu.update(count)
        if st == FC_OK:
            self.unit_lost = False
        elif st == FC_NO_SIGNAL and not self.unit_lost and fu.value < FREQ_STANDSTILL_PU:
            fu.value = 0.0            # standstill: no residual voltage, speed 0
            fu.valid = True
        else:
            self.unit_lost = True
            return F.UNIT_FREQ_FAIL
        return 0

    def override_power_setpoint(self, value: float, front: InputRecord, present: int) -> None:
        """A ground-station power set point (pu): it holds until the LCU sends a different value."""
        self.psp_override = value
        self.psp_lcu_raw = front.power_sp if present & PDO4 else self.psp_lcu_raw

    def override_freq_setpoint(self, value: float, front: InputRecord, present: int) -> None:
        """A ground-station frequency set point (pu), held like the power one."""
        self.fsp_override = value
        self.fsp_lcu_raw = front.freq_sp if present & PDO4 else self.fsp_lcu_raw

    def setpoints(self, front: InputRecord, present: int) -> int:
        """LCU set points (TPDO4) or their overrides, range-checked into the law's inputs -> fault bits."""
        gi = self.law_inputs
        if not present & PDO4:
            gi.power_setpoint_valid = gi.freq_setpoint_valid = False
            return 0
        if self.psp_override is not None and front.power_sp != self.psp_lcu_raw:
            self.psp_override = None      # the LCU moved its set point: it wins again
        if self.fsp_override is not None and front.freq_sp != self.fsp_lcu_raw:
            self.fsp_override = None
        psp = front.power_sp * codec.POWER_SETPOINT_LSB if self.psp_override is None else self.psp_override
        fsp = front.freq_sp * codec.FREQ_SETPOINT_LSB if self.fsp_override is None else self.fsp_override
        psp_ok = POWER_SETPOINT_RANGE[0] <= psp <= POWER_SETPOINT_RANGE[1]
        fsp_ok = FREQ_SETPOINT_RANGE[0] <= fsp <= FREQ_SETPOINT_RANGE[1]
        gi.power_setpoint = psp if psp_ok else gi.power_setpoint
        gi.freq_setpoint = fsp if fsp_ok else gi.freq_setpoint
        gi.power_setpoint_valid = psp_ok
        gi.freq_setpoint_valid = fsp_ok
        return 0 if psp_ok and fsp_ok else F.SETPOINT_RANGE

    def publish(self) -> None:
        """Measured values, validity and DI requests into the law's inputs."""
        gi = self.law_inputs
        gi.speed = self.fc_unit.value
        gi.speed_valid = self.fc_unit.valid
        gi.grid_freq = self.fc_grid.value
        gi.grid_freq_valid = self.fc_grid.valid
        gi.gate = self.ai_gate.value
        gi.gate_valid = self.ai_gate.valid
        gi.blade = self.ai_blade.value
        gi.blade_valid = self.ai_blade.valid
        gi.power = self.ai_power.value
        gi.power_valid = self.ai_power.valid
        gi.head = self.ai_head.value
        gi.head_valid = self.ai_head.valid
        d = self.din
        gi.breaker_closed = d.breaker_closed
        gi.start_request = d.start_request
        gi.stop_request = d.stop_request
        gi.estop_request = d.estop_request
        gi.estop_reset_request = d.estop_reset
        gi.control_mode_request = d.control_mode_request
