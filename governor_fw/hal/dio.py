"""Digital input / output ports (DI/DO, PPI#D in seed 000).

DI arrive as a bit field on TPDO3 (see codec.py); DO leave as a bit field on
RPDO2. The emergency-shutdown output is latched here: once set by
``trip()`` it stays energised until ``reset_latch()``, whatever the control
task writes.
"""
from __future__ import annotations

from . import codec


class DigitalInputs:
    __slots__ = ("bits", "bits2", "breaker_closed", "field_breaker", "start_request",
                 "stop_request", "estop_request", "servo_lock_released", "control_mode_request",
                 "estop_reset")

    def __init__(self) -> None:
        self.bits = 0
        self.bits2 = 0
        self.breaker_closed = False
        self.field_breaker = False
        self.start_request = False
        self.stop_request = False
        self.estop_request = False
        self.servo_lock_released = False
        self.control_mode_request = codec.MODE_REQ_NONE
        self.estop_reset = False

    def update(self, bits: int, bits2: int) -> None:
        self.bits = bits
        self.bits2 = bits2
        self.breaker_closed = bool(bits & codec.DI_BREAKER_CLOSED)
        self.field_breaker = bool(bits & codec.DI_FIELD_BREAKER)
        self.start_request = bool(bits & codec.DI_START)
        self.stop_request = bool(bits & codec.DI_STOP)
        self.estop_request = bool(bits & codec.DI_ESTOP)
        self.servo_lock_released = bool(bits & codec.DI_SERVO_LOCK_RELEASED)
        self.control_mode_request = (bits >> codec.DI_MODE_SHIFT) & codec.DI_MODE_MASK
        self.estop_reset = bool(bits2 & codec.DI2_ESTOP_RESET)


class DigitalOutputs:
    __slots__ = ("bits", "esd_latched")

    def __init__(self) -> None:
        self.bits = 0
        self.esd_latched = False

    def write(self, emergency_shutdown: bool, speed_relay_95: bool, speed_relay_5: bool,
              governor_fault: bool, ready: bool, sync_permit: bool) -> int:
        b = 0
        if emergency_shutdown or self.esd_latched:
            b |= codec.DO_EMERGENCY_SHUTDOWN
        if speed_relay_95:
            b |= codec.DO_SPEED_RELAY_95
        if speed_relay_5:
            b |= codec.DO_SPEED_RELAY_5
        if governor_fault:
            b |= codec.DO_GOVERNOR_FAULT
        if ready and not self.esd_latched:
            b |= codec.DO_READY
        if sync_permit and not self.esd_latched:
            b |= codec.DO_SYNC_PERMIT
        self.bits = b
        return b

    def trip(self) -> int:
        """Latch the emergency shutdown solenoid (safe state); returns the DO bits."""
        self.esd_latched = True
        self.bits = (self.bits | codec.DO_EMERGENCY_SHUTDOWN | codec.DO_GOVERNOR_FAULT) \
            & ~(codec.DO_READY | codec.DO_SYNC_PERMIT)
        return self.bits

    def reset_latch(self) -> None:
        self.esd_latched = False
