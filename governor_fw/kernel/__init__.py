"""MCU runtime: the firmware's clock, the interval timer (PIT), the interrupt
controller (PIC) and the watchdog. Only this package reads wall time."""
from .clock import Clock, SoftTimer
from .pic import (IRQ_CAN_ERROR, IRQ_CAN_RX, IRQ_PIT, IRQ_WATCHDOG, InterruptController)
from .pit import LOCKSTEP, MODE_NAMES, REALTIME, IntervalTimer, TimingStats
from .watchdog import Watchdog
from .mailbox import Mailbox
from .hold import HOLD_HEARTBEAT_PASSES, HOLD_POLL_S, NO_HOLD, TickHold
from .alarms import AlarmLog
from .writer import BackgroundWriter
from .periodic import PeriodicTimer
from .pit import SPIN_TAIL_S

__all__ = ["AlarmLog", "BackgroundWriter", "PeriodicTimer", "SPIN_TAIL_S", "Clock", "SoftTimer", "InterruptController", "IntervalTimer", "TimingStats", "Watchdog", "Mailbox", "TickHold",
           "LOCKSTEP", "REALTIME", "MODE_NAMES", "HOLD_HEARTBEAT_PASSES", "HOLD_POLL_S", "NO_HOLD",
           "IRQ_WATCHDOG", "IRQ_CAN_ERROR", "IRQ_CAN_RX", "IRQ_PIT"]
