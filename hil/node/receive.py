"""The node's receive path: its receive thread (what a ``can.Notifier`` does, plus the heartbeat
producer) and the listener that hands each frame to the node (docs/DESIGN.md "CAN bus": the
ordering the lockstep loop relies on, receive filters).

A heartbeat goes out every HEARTBEAT_PERIOD s of wall time, and only when no received frame is
waiting, so it never overtakes a SYNC the node has not handled yet (the firmware's lockstep
"heartbeats but no answer" rule relies on that; on a kernel bus no echo orders them). With
``--rx-spin N`` the thread polls the bus N times without blocking after each frame before it
sleeps in the socket: the next frame of the lockstep exchange is usually due within a few
hundred us and a blocked thread's wake-up costs about as much. Own frames echoed by
udp_multicast stop at the receive filter, or are dropped first thing in the listener (the one
place that drops them).
"""
from __future__ import annotations

import os
import sys
import threading
import time
from typing import TYPE_CHECKING

import can

from hil.node.frames import NMT_OPERATIONAL, NMT_PREOP

HEARTBEAT_PERIOD = 0.1   # s (DBC GenMsgCycleTime of IO_Heartbeat)
SPIN_DEFAULT = 100       # --rx-spin: polls after a frame before the thread sleeps, at most
SPIN_MIN = 2             # ... at least, while --rx-spin > 0 (a spin that finds a frame grows it again)

if TYPE_CHECKING:
    from hil.node.cycle import PlantNode


class _Receiver:
    """The node's receive thread, and its heartbeat producer.

    What ``can.Notifier`` does (``bus.recv`` in a loop, each frame to the listener, errors to
    ``on_error``), plus two things:

    * the heartbeat (every HEARTBEAT_PERIOD s of wall time) goes out from this thread, and
      only when nothing received is waiting (a non-blocking ``recv(0)`` found the socket
      empty): so a heartbeat is never sent while a SYNC that came before it is still
      unhandled, and the firmware's lockstep rule "heartbeats after my SYNC(k) but no TPDO:
      the burst was withheld" is exact on any bus, however loaded the machine (on a kernel
      bus there is no echo of the SYNC to order them by);
    * with ``spin`` = N > 0 it polls the bus up to N times (adaptive, module doc) without
      blocking after a frame before it blocks again (``--rx-spin``: in lockstep the firmware
      answers within ~100-300 us and waking a blocked thread costs about as much); only wall
      time and CPU use change, never which frames come or in what order."""

    def __init__(self, bus: can.BusABC, listener: "_Listener", spin: int, node: "PlantNode",
                 timeout: float = 0.05) -> None:
        self.bus = bus
        self.listener = listener
        self.spin = spin
        self.budget = min(SPIN_MIN, spin)   # polls of the next spin (adaptive, module doc)
        self.node = node
        self.timeout = timeout
        self._stopped = False
        self._errors = 0
        self._thread = threading.Thread(target=self._run, name="can.rx", daemon=True)
        self._thread.start()

    def _recv(self, timeout: float):
        """One frame within ``timeout`` s, or None: ``BusABC.recv`` (``_recv_internal``, then the
        bus's receive filters, which drop our own echoes) without its per-call clock reads and
        debug logging; a frame the filters drop ends a blocking wait early (the loop calls again)."""
        bus = self.bus
        msg, filtered = bus._recv_internal(timeout)
        while msg is not None and not (filtered or bus._matches_filters(msg)):
            msg, filtered = bus._recv_internal(0.0)
        return msg

    def _run(self) -> None:
        recv = self._recv
        listener = self.listener
        node = self.node
        spin_max = self.spin
        spin = 0                 # no spin before the first frame
        next_hb = time.monotonic() + HEARTBEAT_PERIOD
        while not self._stopped:
            try:
                msg = None
                if spin:
                    left = spin
                    while left:
                        left -= 1
                        msg = recv(0.0)
                        if msg is not None:
                            break
                        os.sched_yield()
                    self.budget = min(2 * spin if msg is not None else max(spin // 2, SPIN_MIN), spin_max)
                    spin = 0
                if msg is None:
                    msg = recv(max(0.0, min(self.timeout, next_hb - time.monotonic())))
                if msg is not None:
                    spin = self.budget
                    listener(msg)
                if time.monotonic() >= next_hb:
                    pending = recv(0.0)
                    if pending is not None:
                        listener(pending)      # handle what came first; the heartbeat waits
                        continue
                    with node.lock:
                        node.send_heartbeat(NMT_PREOP if node.last_sync_wall is None else NMT_OPERATIONAL)
                    next_hb = time.monotonic() + HEARTBEAT_PERIOD
            except Exception as exc:
                listener.on_error(exc)
                self._errors += 1
                if self._errors % 64 == 0:
                    time.sleep(0.01)   # a bus that fails on every recv() must not spin a core

    def stop(self, timeout: float = 1.0) -> None:
        self._stopped = True
        self._thread.join(timeout)


class _Listener(can.Listener):
    """Receive callback: the node's receive interrupt. Never lets an error kill the thread."""

    def __init__(self, node: PlantNode) -> None:
        self.node = node
        self.own_ids = node.own_ids

    def on_message_received(self, msg: can.Message) -> None:
        if msg.arbitration_id in self.own_ids and not msg.is_error_frame:
            return   # our own frame echoed back (udp_multicast): dropped before any other work
        try:
            self.node.on_message(msg)
        except Exception as exc:  # a bug must not silence the node; count and report it
            self.node.counters.bus_errors += 1
            print(f"hil-plant node: error handling frame 0x{msg.arbitration_id:03x}: {exc!r}", file=sys.stderr)

    def on_error(self, exc: Exception) -> None:
        # A datagram that is not a frame (udp_multicast) or a driver error.
        self.node.counters.bus_errors += 1

    __call__ = on_message_received   # the receiver calls the listener: skip Listener.__call__'s hop
