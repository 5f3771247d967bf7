"""The contract between the firmware image and its ground link, in one place (as python-can's
BusABC): the ``Link`` protocol, the snapshot record it reads (governor_fw/snapshot.py, the same one the trace reads), and ``NullLink`` (``--mavlink none``).
``MavlinkLink`` (telemetry/link.py) is the real implementation (docs/MAVLINK.md, "For the
firmware image")."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from governor_fw.snapshot import FirmwareSnapshot

__all__ = ["Link", "FirmwareSnapshot", "NullLink"]


@runtime_checkable
class Link(Protocol):
    """A ground link run from the super-loop, never from the control task.

    It may post command codes to the firmware's mailbox and change parameters in the store; it
    neither installs the store's validator nor reconfigures the law (the firmware does both:
    the validator at boot, the live parameters in its background work when the store's
    ``generation`` moves)."""

    def service(self, now: float, snapshot: FirmwareSnapshot | None) -> None:
        """Once per tick after the outputs are sent: receive, handle, send what is due at
        firmware time ``now`` (s). Bounded work, never blocks, never raises."""

    def request_heartbeat(self) -> None:
        """Send the heartbeat at the next pass, whatever the firmware time (a lockstep hold)."""

    def close(self) -> None:
        """Shutdown: flush and close whatever the link holds."""

    def summary(self) -> str:
        """One line for the run's log, or "" when there is nothing to say."""


class NullLink:
    """No ground link (``--mavlink none``)."""

    __slots__ = ()

    def service(self, now: float, snapshot: FirmwareSnapshot | None) -> None:
        pass

    def request_heartbeat(self) -> None:
        pass

    def close(self) -> None:
        pass

    def summary(self) -> str:
        return ""
