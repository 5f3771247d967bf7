"""MAVLink 2 endpoint of the governor firmware (common.xml), run from the super-loop: the link
object the firmware holds, composed of its parts (docs/MAVLINK.md).

    link = open_link("udpout:127.0.0.1:14550", store=store, mailbox=fw.mailbox,
                     tlog_path="run/telemetry.tlog", key_path=None)   # or MavlinkLink(...)
    ...super-loop, once per tick, outside the control task:
    link.service(now, snapshot)    # now = firmware time (s); snapshot: app.FirmwareSnapshot
    ...shutdown: link.close()      # flushes and closes the tlog

Parts: ``udp.py`` transport (URL, socket, signing, tlog, bounded receive), ``param_protocol.py``,
``commands.py`` (COMMAND_LONG dispatch table), ``status.py`` (STATUSTEXT), ``stream.py``
(HEARTBEAT, SYSTEM_TIME, telemetry), ``outbox.py`` (transmit queues), ``counters.py``;
the contract it implements is ``interface.Link``.

Never blocks; bounded work per pass. Transmit order per pass: status and fault texts,
heartbeat, telemetry, then replies, then the texts that answer refused requests (a flood of
refused requests never pushes a fault text out), then a list transfer. What is dropped is
counted (``counters``) and told: the ``rx_drop`` / ``tx_drop`` telemetry fields, a "link:
dropped" notice, the run's summary line (``summary()``). All timing is firmware time (``now``).
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402  (after MAVLINK20)

from governor_fw.control import modes  # noqa: E402
from governor_fw.params.store import ParamStore  # noqa: E402
from governor_fw.params.table import COUNT  # noqa: E402
from governor_fw.telemetry.commands import (COMMANDS, CMD_FREQ_SETPOINT, CMD_POWER_SETPOINT,  # noqa: E402,F401
                                            UNIT_COMMANDS, CommandHandler)
from governor_fw.telemetry.counters import dropped, new_counters  # noqa: E402
from governor_fw.snapshot import FirmwareSnapshot  # noqa: E402
from governor_fw.telemetry.outbox import QUEUE as _QUEUE, REFUSAL_QUEUE as _REFUSAL_QUEUE, Outbox  # noqa: E402,F401
from governor_fw.telemetry.param_protocol import ParamProtocol  # noqa: E402
from governor_fw.telemetry.status import EVENT_TEXT, FAULT_NAMES, StatusWatch  # noqa: E402,F401
from governor_fw.telemetry.stream import DFA_FIELDS, Stream  # noqa: E402,F401
from governor_fw.telemetry.udp import MAX_TX_PACKETS as _MAX_TX_PACKETS, RX_BUDGET_S, UdpTransport, \
    load_key, parse_url  # noqa: E402,F401

__all__ = ["MavlinkLink", "FirmwareSnapshot", "open_link", "parse_url", "load_key", "DEFAULT_URL",
           "CMD_POWER_SETPOINT", "CMD_FREQ_SETPOINT", "COMMANDS", "FAULT_NAMES", "DFA_FIELDS", "RX_BUDGET_S"]

DEFAULT_URL = "udpout:127.0.0.1:14550"

# what the link acts on from the ground station (HEARTBEAT and anything else: nothing to do)
_HANDLED = ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET", "COMMAND_LONG")


def open_link(url: str, *, store: ParamStore, mailbox=None, tlog_path: str | None = None,
              key_path: str | None = None, tlog_epoch: float = 0.0, budget=None, hold=None) -> "MavlinkLink":
    """What ``governor-fw run --mavlink URL`` calls.

    ``mailbox``: the kernel Mailbox the control task fetches commands from;
    ``budget``: the kernel SoftTimer bounding the receive work of a pass in wall time;
    ``hold``: the kernel TickHold that MAV_CMD_DO_PAUSE_CONTINUE moves (lockstep hold).
    """
    return MavlinkLink(store, url, post_command=None if mailbox is None else mailbox.post,
                       tlog_path=tlog_path, key_path=key_path, tlog_epoch=tlog_epoch, budget=budget, hold=hold)


class MavlinkLink:
    """The real ``interface.Link``. ``post_command``: the mailbox post (code, value) -> bool.
    It neither validates against the law nor reconfigures it: the firmware installs the store's
    validator at boot and applies live parameters itself (Firmware.background).

    Audit: every accepted PARAM_SET and command is told in a STATUSTEXT with the tick of the
    first control task that sees it and the sender (``audit.py``)."""

    __slots__ = ("store", "counters", "transport", "outbox", "status", "stream", "params", "commands",
                 "_gcs", "_last_generation")

    def __init__(self, store: ParamStore, url: str = DEFAULT_URL, *, post_command=None,
                 tlog_path: str | None = None, key_path: str | None = None,
                 wall_epoch: float | None = None, tlog_epoch: float = 0.0, budget=None, hold=None) -> None:
        self.store = store
        self.counters = new_counters()
        self.transport = UdpTransport(url, sysid=int(store.get("MAV_SYSID")), counters=self.counters,
                                      key_path=key_path, wall_epoch=wall_epoch, tlog_path=tlog_path,
                                      tlog_epoch=tlog_epoch, budget=budget)
        self.outbox = Outbox(self.counters)
        self.status = StatusWatch(self.outbox)
        self.stream = Stream(self.transport)
        self.params = ParamProtocol(store, self.transport, self.outbox, post_command=post_command)
        self.commands = CommandHandler(store, self.transport, self.outbox, self.stream, post_command=post_command,
                                       hold=hold)
        self._gcs = 0
        self._last_generation = store.generation
        self._apply_link_params()

    def _apply_link_params(self) -> None:
        """The parameters that concern the link itself (live)."""
        self.stream.configure(self.store)
        self._gcs = int(self.store.get("MAV_GCS_SYSID"))

    # -- the queues, for tests/test_fuzz_decoders.py's bounds --------------------------------------
    @property
    def _status(self):
        return self.outbox.status

    @property
    def _replies(self):
        return self.outbox.replies

    @property
    def _refusals(self):
        return self.outbox.refusals

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT (MAV_SEVERITY, 50 chars); a full queue drops the oldest (counted)."""
        self.outbox.statustext(severity, text)

    def dropped(self) -> tuple[int, int]:
        """(received packets or datagrams dropped, packets not sent) since boot."""
        return dropped(self.counters)

    def summary(self) -> str:
        """One line for the run's log (firmware.log; hil/bench/run.py parses it)."""
        c = self.counters
        rx, tx = self.dropped()
        return (f"mavlink rx {c['rx_packets']} tx {c['tx_packets']} dropped {rx + tx} (rx {rx}: excess "
                f"{c['rx_excess_dropped']} overflow {c['rx_overflow']} malformed {c['rx_malformed']}; tx {tx}: "
                f"socket {c['tx_dropped']} status {c['status_dropped']} replies {c['reply_dropped']} refusal texts "
                f"{c['refusal_dropped']}), deferred {c['rx_deferred']}, budget-limited passes {c['rx_budget_passes']}, "
                f"refused unsigned {c['rx_unsigned_refused']}, eeprom save requests {self.store.save_requests} "
                f"coalesced {self.store.saves_coalesced} writes {self.store.saves}")

    # -- the super-loop hook --------------------------------------------------------------------
    def service(self, now: float, snapshot: FirmwareSnapshot | None) -> None:
        """Receive, handle, and send what is due at firmware time ``now`` (s). Never blocks."""
        t = self.transport
        t.begin_pass(int(round(now * 1e6)))
        self.status.boot(COUNT)
        mode = snapshot.outputs.mode if snapshot is not None else modes.MODE_STOPPED
        # what is accepted now reaches the control task of the next tick (k of the snapshot + 1)
        tick = snapshot.k + 1 if snapshot is not None else 0
        while (msg := t.next_message()) is not None:
            self._handle(msg, mode, tick)
        self.commands.hold_reached()
        self.status.forward_store_messages(self.store)
        if snapshot is not None:
            self.status.watch(snapshot)
        if self.store.generation != self._last_generation:
            self._last_generation = self.store.generation
            self._apply_link_params()
        self.status.drops(now, *self.dropped())
        self.outbox.send_status(t)
        self.stream.service(now, snapshot)
        self.outbox.send_replies(t)
        self.outbox.send_refusals(t)
        self.params.send_burst()
        t.flush()

    def request_heartbeat(self) -> None:
        """The heartbeat (and SYSTEM_TIME) at the next pass (the firmware's lockstep hold)."""
        self.stream.request_heartbeat()

    def close(self) -> None:
        self.transport.close()

    # -- receive ----------------------------------------------------------------------------------
    def _handle(self, msg, mode: int, tick: int) -> None:
        kind = msg.get_type()
        if kind not in _HANDLED or self._foreign(msg):
            return
        if kind == "COMMAND_LONG":
            self.commands.command(msg, mode, tick)
        elif kind == "PARAM_SET":
            self.params.set(msg, tick)
        elif kind == "PARAM_REQUEST_READ":
            self.params.read(msg)
        else:
            self.params.request_list(msg)

    def _foreign(self, msg) -> bool:
        """Addressed to another system/component, or from a system that is not our ground station."""
        src = msg.get_srcSystem()
        sysid = self.transport.sysid
        tsys = getattr(msg, "target_system", 0)
        tcomp = getattr(msg, "target_component", 0)
        if src == sysid or (tsys not in (0, sysid)) or (tcomp not in (0, mavlink.MAV_COMP_ID_AUTOPILOT1)) \
                or (self._gcs != 0 and src != self._gcs):
            self.counters["rx_foreign"] += 1
            return True
        return False
