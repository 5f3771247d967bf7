"""The MAVLink parameter protocol against the parameter store: PARAM_REQUEST_LIST (a list
transfer spread over passes), PARAM_REQUEST_READ, PARAM_SET -> PARAM_VALUE
(docs/MAVLINK.md, "Parameters")."""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402  (after MAVLINK20)

from governor_fw.control import governor as gov  # noqa: E402
from governor_fw.params import mapping  # noqa: E402
from governor_fw.params.store import ParamStore  # noqa: E402
from governor_fw.params.table import COUNT, FLOAT, INDEX, PARAMS  # noqa: E402
from governor_fw.telemetry.audit import param_text  # noqa: E402

__all__ = ["ParamProtocol", "PARAM_BURST"]

PARAM_BURST = 20           # PARAM_VALUE of a list transfer per pass
_NAME_LEN = 16             # PARAM_VALUE.param_id


def _param_type(d) -> int:
    """The MAV_PARAM_TYPE a parameter travels as: REAL32 for float32, INT32 for int32 and enum."""
    return mavlink.MAV_PARAM_TYPE_REAL32 if d.ptype == FLOAT else mavlink.MAV_PARAM_TYPE_INT32


def _name(raw) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.split("\0", 1)[0]


class ParamProtocol:
    """``post_command``: the mailbox post (code, value) -> bool, or None: command parameters
    (GOV_ALGO, ADT_ENABLE) are posted to the law as its bumpless commands."""

    __slots__ = ("store", "transport", "outbox", "counters", "post_command", "_cursor")

    def __init__(self, store: ParamStore, transport, outbox, *, post_command=None) -> None:
        self.store = store
        self.transport = transport
        self.outbox = outbox
        self.counters = transport.counters
        self.post_command = post_command
        self._cursor = COUNT       # == COUNT: no list transfer in progress

    def value(self, i: int):
        """PARAM_VALUE of parameter ``i`` (its value in the store now)."""
        d = PARAMS[i]
        return self.transport.mav.param_value_encode(d.name.encode("ascii"), float(self.store.values[i]),
                                                     _param_type(d), COUNT, i)

    def request_list(self, _msg) -> None:
        """PARAM_REQUEST_LIST: (re)start the list transfer."""
        self._cursor = 0

    def read(self, msg) -> None:
        """PARAM_REQUEST_READ by index, or by name (index -1)."""
        if msg.param_index >= 0:
            if msg.param_index < COUNT:
                self.outbox.reply(self.value(msg.param_index))
            else:
                self.outbox.refusal_text(mavlink.MAV_SEVERITY_WARNING, f"param index {msg.param_index} out of range")
            return
        name = _name(msg.param_id)
        i = INDEX.get(name)
        if i is None:
            self.outbox.refusal_text(mavlink.MAV_SEVERITY_WARNING, f"unknown param {name[:_NAME_LEN]}")
        else:
            self.outbox.reply(self.value(i))

    def set(self, msg, tick: int = 0) -> None:
        """PARAM_SET: answered with the new value, or the old one echoed and a text saying why;
        an accepted one is told in the audit text of ``tick`` (the next control task's)."""
        name = _name(msg.param_id)
        i = INDEX.get(name)
        if i is None:
            self.counters["param_set_refused"] += 1
            self.outbox.refusal_text(mavlink.MAV_SEVERITY_WARNING, f"PARAM_SET refused: unknown {name[:_NAME_LEN]}")
            return
        d = PARAMS[i]
        want = _param_type(d)
        # the parameter's own type decides; REAL32 is also taken for an int parameter (the
        # MAVLink default of clients that do not track types) when the value is integral
        if msg.param_type != want and msg.param_type != mavlink.MAV_PARAM_TYPE_REAL32:
            ok, reason = False, f"{name} type must be {'REAL32' if want == mavlink.MAV_PARAM_TYPE_REAL32 else 'INT32'}"
        else:
            ok, reason = self.store.set(i, float(msg.param_value))
        if ok:
            self.counters["param_set_accepted"] += 1
            self.outbox.statustext(mavlink.MAV_SEVERITY_NOTICE, param_text(tick, msg.get_srcSystem(),
                                                                           msg.get_srcComponent(), name,
                                                                           self.store.values[i]))
            self._takes_effect(d, self.store.values[i])
        else:
            self.counters["param_set_refused"] += 1
            self.outbox.refusal_text(mavlink.MAV_SEVERITY_WARNING, f"{reason}")
        self.outbox.reply(self.value(i))   # new value, or the old one echoed

    def _takes_effect(self, d, v: float) -> None:
        """How an accepted value reaches the running firmware (``mapping.live_kind``): live ones the
        firmware applies when the store's generation moves; command ones go to the law's mailbox."""
        kind = mapping.live_kind(d)
        if kind == "command" and self.post_command is not None:
            code = gov.CMD_ALGORITHM_POSITIONAL + int(v) if d.name == "GOV_ALGO" else \
                (gov.CMD_ADAPTIVE_ON if v else gov.CMD_ADAPTIVE_OFF)
            if not self.post_command(code, 0.0):
                self.outbox.statustext(mavlink.MAV_SEVERITY_WARNING, f"{d.name} saved; mailbox full, next boot")
        elif kind == "boot":
            self.outbox.statustext(mavlink.MAV_SEVERITY_NOTICE, f"{d.name} saved, applies at next boot")

    def send_burst(self) -> None:
        """Up to PARAM_BURST PARAM_VALUE of a list transfer, within the pass's budget."""
        t = self.transport
        n = 0
        while self._cursor < COUNT and n < PARAM_BURST and t.tx_room():
            t.send(self.value(self._cursor))
            self._cursor += 1
            n += 1
