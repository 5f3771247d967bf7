"""The link's fixed-size transmit queues: status texts, replies (PARAM_VALUE, COMMAND_ACK) and the
texts answering refused requests; a full queue drops its oldest entry and counts it
(docs/MAVLINK.md, "Endpoint")."""

from __future__ import annotations

from collections import deque

__all__ = ["Outbox", "QUEUE", "REFUSAL_QUEUE", "TEXT_LEN"]

QUEUE = 32                 # fixed size of the reply and status queues
REFUSAL_QUEUE = 8          # fixed size of the queue of texts answering refused requests
TEXT_LEN = 50              # STATUSTEXT.text


class Outbox:
    """Three queues, sent in this order by the link: status, (periodic), replies, refusals.
    The refusals have their own small queue, so a flood of refused requests never pushes a
    status or fault text out."""

    __slots__ = ("status", "replies", "refusals", "counters")

    def __init__(self, counters: dict) -> None:
        self.status: deque = deque(maxlen=QUEUE)        # (severity, text)
        self.replies: deque = deque(maxlen=QUEUE)       # encoded messages
        self.refusals: deque = deque(maxlen=REFUSAL_QUEUE)
        self.counters = counters

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT (MAV_SEVERITY, 50 chars); a full queue drops the oldest (counted)."""
        if len(self.status) == self.status.maxlen:
            self.counters["status_dropped"] += 1
        self.status.append((severity, text[:TEXT_LEN]))

    def refusal_text(self, severity: int, text: str) -> None:
        """Queue the text answering a refused request (its own queue, sent after the replies)."""
        if len(self.refusals) == self.refusals.maxlen:
            self.counters["refusal_dropped"] += 1
        self.refusals.append((severity, text[:TEXT_LEN]))

    def reply(self, msg) -> None:
        """Queue an encoded reply; a full queue drops the oldest (counted)."""
        if len(self.replies) == self.replies.maxlen:
            self.counters["reply_dropped"] += 1
        self.replies.append(msg)

    @staticmethod
    def _send_texts(texts: deque, transport) -> None:
        mav = transport.mav
        while texts and transport.tx_room():
            sev, text = texts.popleft()
            transport.send(mav.statustext_encode(sev, text.encode("ascii", "replace")))

    def send_status(self, transport) -> None:
        self._send_texts(self.status, transport)

    def send_replies(self, transport) -> None:
        while self.replies and transport.tx_room():
            transport.send(self.replies.popleft())

    def send_refusals(self, transport) -> None:
        self._send_texts(self.refusals, transport)
