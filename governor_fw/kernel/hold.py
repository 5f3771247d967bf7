"""Lockstep hold point (``governor-fw run --lockstep-hold``): the super-loop stops before tick
``at`` and does nothing but its ground-link work until a ground station releases it.

Why: in lockstep the firmware does not wait for its ground station, so a parameter or command
sent "at t" reaches the background pass of whatever tick the super-loop has got to when the
datagram arrives (1 to 13 ticks late on a loaded machine, or never in a short run). Held before
tick k, the firmware takes what the ground station sends while simulated time stands still;
the control task of tick k is the first to see it, whatever the wall-clock speed of either
side: a scenario's firmware-side events land on their tick in every run (docs/MAVLINK.md,
"Lockstep hold").

Ticks only, like the PIT: the wait between two passes of the link is the PIT's ``idle()``.
Started held before tick 0 (so that an event at t = 0 lands too); the ground station moves the
hold on with MAV_CMD_DO_PAUSE_CONTINUE (telemetry/commands.py).
"""
from __future__ import annotations

NO_HOLD = -1          # ``at`` when no hold is set
HOLD_POLL_S = 0.001   # wall s between two passes of the link while held
# passes between two heartbeats while held (~1 s of wall time): simulated time stands still, so the
# link's own 1 Hz would say nothing, and a ground station that joins during a hold must find it
HOLD_HEARTBEAT_PASSES = 1000


class TickHold:
    """``enabled``: --lockstep-hold given; ``at``: the tick to hold before (NO_HOLD: none);
    ``held_at``: the tick the super-loop holds before now (NO_HOLD: it runs)."""

    __slots__ = ("enabled", "at", "held_at", "holds")

    def __init__(self, enabled: bool = False) -> None:
        self.enabled = bool(enabled)
        self.at = 0 if self.enabled else NO_HOLD
        self.held_at = NO_HOLD
        self.holds = 0        # holds entered since boot

    def due(self, k: int) -> bool:
        """True when the super-loop must hold before tick ``k``."""
        return self.enabled and self.at == k

    def reached(self) -> bool:
        """The super-loop holds before the tick asked for."""
        return self.at != NO_HOLD and self.held_at == self.at

    def move(self, next_tick: int) -> None:
        """Release the hold in progress (if any) and hold next before ``next_tick`` (NO_HOLD: run free)."""
        self.at = next_tick if next_tick >= 0 else NO_HOLD
