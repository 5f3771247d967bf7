"""What the link says in STATUSTEXT on its own: boot, mode changes, law events, faults raised and
cleared (law and firmware/HAL), the parameter store's messages, and the "link: dropped" notice
(docs/MAVLINK.md, STATUSTEXT row)."""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402  (after MAVLINK20)

from governor_fw.control import codes  # noqa: E402
from governor_fw.control import governor as gov  # noqa: E402
from governor_fw.control import modes  # noqa: E402
from governor_fw.hal import faults as hal_faults  # noqa: E402

__all__ = ["StatusWatch", "EVENT_TEXT", "FAULT_NAMES", "FW_FAULT_NAMES", "DROP_TEXT_S"]

FAULT_NAMES = dict(codes.FAULT_NAMES)   # the law's fault word (GovernorOutputs.faults), names from codes.py
FW_FAULT_NAMES = dict(hal_faults.NAMES)   # firmware / HAL fault word (snapshot.faults)

EVENT_TEXT = (
    (modes.EV_START, mavlink.MAV_SEVERITY_INFO, "start accepted"),
    (modes.EV_STOP, mavlink.MAV_SEVERITY_INFO, "normal stop"),
    (modes.EV_ESTOP, mavlink.MAV_SEVERITY_CRITICAL, "EMERGENCY STOP"),
    (modes.EV_BREAKER_CLOSED, mavlink.MAV_SEVERITY_INFO, "breaker closed"),
    (modes.EV_BREAKER_OPENED, mavlink.MAV_SEVERITY_NOTICE, "breaker opened"),
    (modes.EV_LOAD_REJECTION, mavlink.MAV_SEVERITY_WARNING, "load rejection"),
    (modes.EV_START_FAILED, mavlink.MAV_SEVERITY_ERROR, "start failed (timeout)"),
    (modes.EV_CONTROL_MODE_CHANGE, mavlink.MAV_SEVERITY_INFO, "control mode changed"),
    (modes.EV_ESTOP_RESET, mavlink.MAV_SEVERITY_NOTICE, "e-stop reset"),
    (modes.EV_REQUEST_IGNORED, mavlink.MAV_SEVERITY_WARNING, "request ignored in this mode"),
    (gov.EV_ALGORITHM_SWITCH, mavlink.MAV_SEVERITY_INFO, "algorithm switched"),
    (gov.EV_GAINS_CHANGED, mavlink.MAV_SEVERITY_INFO, "gain set changed"),
    (gov.EV_SPEED_SOURCE_GRID, mavlink.MAV_SEVERITY_WARNING, "speed from grid frequency"),
    (gov.EV_COMMAND_REJECTED, mavlink.MAV_SEVERITY_WARNING, "command rejected by the law"),
    (gov.EV_SYNC_PERMIT, mavlink.MAV_SEVERITY_INFO, "sync permit"),
    (gov.EV_OPENING_LIMIT, mavlink.MAV_SEVERITY_NOTICE, "opening limit active"),
    (gov.EV_RECONFIGURED, mavlink.MAV_SEVERITY_INFO, "live parameters applied"),
    (gov.EV_IDENT_STARTED, mavlink.MAV_SEVERITY_NOTICE, "ident test started (PRBS)"),
    (gov.EV_IDENT_DONE, mavlink.MAV_SEVERITY_NOTICE, "ident test done"),
    (gov.EV_IDENT_ABORTED, mavlink.MAV_SEVERITY_WARNING, "IDENT TEST ABORTED"),
)

DROP_TEXT_S = 5.0          # at most one "link: dropped" notice per this much firmware time (s)


class StatusWatch:
    """The last mode and fault words reported, and when the next drop notice may go out."""

    __slots__ = ("outbox", "_boot_reported", "_last_mode", "_last_faults", "_last_fw_faults",
                 "_next_drop_text", "_drops_told", "_events_k")

    def __init__(self, outbox) -> None:
        self.outbox = outbox
        self._boot_reported = False
        self._last_mode = -1
        self._last_faults = 0
        self._last_fw_faults = 0
        self._next_drop_text = 0.0
        self._drops_told = 0
        self._events_k = -1      # tick whose law events were told (a lockstep hold passes again on it)

    def boot(self, param_count: int) -> None:
        """The first pass: say the governor is up."""
        if not self._boot_reported:
            self._boot_reported = True
            self.outbox.statustext(mavlink.MAV_SEVERITY_INFO, f"governor up, {param_count} params")

    def forward_store_messages(self, store) -> None:
        """The parameter store's messages (MAV_SEVERITY already) as STATUSTEXT."""
        msgs = store.messages
        while msgs:
            sev, text = msgs.popleft()
            self.outbox.statustext(sev, text)

    def watch(self, s) -> None:
        """Mode change, law events, and every fault bit raised or cleared since the last pass."""
        o = s.outputs
        say = self.outbox.statustext
        if o.mode != self._last_mode:
            if 0 <= o.mode < len(modes.MODE_NAMES):
                say(mavlink.MAV_SEVERITY_INFO, f"mode {modes.MODE_NAMES[o.mode].upper()}")
            self._last_mode = o.mode
        ev = o.events if s.k != self._events_k else 0
        self._events_k = s.k
        if ev:
            for bit, sev, text in EVENT_TEXT:
                if ev & bit:
                    say(sev, text)
        self._last_faults = self._fault_texts(FAULT_NAMES, o.faults, self._last_faults)
        self._last_fw_faults = self._fault_texts(FW_FAULT_NAMES, s.faults, self._last_fw_faults)

    def _fault_texts(self, names: dict, faults: int, last: int) -> int:
        """"FAULT x" / "fault cleared x" for each changed bit; -> the word now reported."""
        changed = faults ^ last
        if changed:
            for bit, name in names.items():
                if changed & bit:
                    if faults & bit:
                        self.outbox.statustext(mavlink.MAV_SEVERITY_ERROR, f"FAULT {name}")
                    else:
                        self.outbox.statustext(mavlink.MAV_SEVERITY_NOTICE, f"fault cleared {name}")
        return faults

    def drops(self, now: float, rx_drop: int, tx_drop: int) -> None:
        """A "link: dropped" notice while the drop counters grow, at most every DROP_TEXT_S."""
        if rx_drop + tx_drop != self._drops_told and now >= self._next_drop_text:
            self._drops_told = rx_drop + tx_drop
            self._next_drop_text = now + DROP_TEXT_S
            self.outbox.statustext(mavlink.MAV_SEVERITY_NOTICE, f"link: dropped rx {rx_drop} tx {tx_drop}")
