"""CAN controller driver: python-can bus + receive ISR + bounded transmit queue.

Receive: a ``can.Notifier`` thread is the controller's receive hardware; its
listener raises ``IRQ_CAN_RX`` on the interrupt controller and the ISR
(``_rx_isr``) runs in interrupt context:

* own frames (identifiers this node transmits: udp_multicast always hands
  a bus its own frames back) are dropped and counted; ``on_own(id, data)``
  sees them first (the echo of our SYNC(k) marks where, in the receive
  order, frames sent after SYNC(k) begin);
* a frame with one of our own identifiers that we did not send is a bus
  conflict (CANopen: two producers of one COB-ID), counted in
  ``rx_conflict`` and logged, never taken for an echo: on a bus that does
  not echo (SocketCAN, virtual) every such frame is one; on a bus that does
  (udp_multicast) the echo of each frame sent is expected, in order, per
  identifier (a fixed ring of ``ECHO_DEPTH`` payloads per id, filled when
  a frame is sent); a frame matching none of them is a conflict (an echo
  lost on the best-effort bus only skips ring entries);
* error / remote / extended / FD frames and unknown identifiers are counted
  and dropped;
* a known identifier with a wrong DLC is counted and dropped;
* otherwise the frame's data goes to the handler of its identifier.

``on_error`` of the listener counts the exception, raises ``IRQ_CAN_ERROR``
and returns, so the Notifier thread never dies (python-can kills it when no
listener handles the error). In polled mode (no thread: lockstep, and the
in-process benchmark) ``poll()`` drains the bus through the same ISR. A waiting
``poll()`` first polls the bus without blocking (``recv(0)``, a few us each,
yielding the core between two polls) before it blocks for the rest of its
timeout, as an MCU driver spins on the receive flag before it sleeps: in
lockstep the peer answers within ~100-300 us, and waking a thread blocked in
the socket costs about as much again on these machines. The number of polls
adapts, as an adaptive mutex does: up to ``poll_spin`` (``--rx-spin``, default
100: governor_fw/settings.py RX_SPIN), doubled after a spin that found its frame, halved after one that
did not (the peer is not running: a loaded machine, more loops than cores),
never below SPIN_MIN; ``poll_spin`` = 0 never spins (the firmware sets 0 on a bus whose peers
live in this process, ``bus_in_process``: they run only when this thread blocks). Only wall time and CPU
use change, never which frames are received or in what order.

Transmit: preallocated ``TxMailbox`` objects (one ``can.Message`` with a
fixed bytearray each, filled with ``struct.pack_into``). ``transmit()``
queues the mailbox in a bounded FIFO and sends what it can; a failed send
stays queued for the next attempt; a full FIFO drops the new frame and
counts an overflow. A mailbox already waiting is not queued twice (its data
was updated in place: the newest value goes out).

Bus log: ``log_path`` opens a python-can writer by suffix (``.blf``,
``.asc``, ``.log``, ``.csv``...); frames are stamped by ``Clock.log_time()``:
in realtime the receive / send wall time, in lockstep the run's epoch plus
simulated time (monotonic, the same at any speed-up), so ``python -m
can.player``, ``cantools plot`` and ``can.viewer`` show the run as it went.
"""
from __future__ import annotations

import os
import threading

import can

from governor_fw.kernel import IRQ_CAN_ERROR, IRQ_CAN_RX, Clock, InterruptController

ECHO_DEPTH = 8     # frames per own identifier whose echo may still be on its way
ECHO_DLC = 8       # classic CAN payload
SPIN_MIN = 2       # polls before a waiting poll() blocks, at least, while poll_spin > 0 (module doc)


def bus_in_process(bus) -> bool:
    """True when every peer on ``bus`` runs in this process (python-can's virtual bus): a peer that
    needs this interpreter to run cannot answer while we spin, so a waiting poll never spins."""
    return type(bus).__name__ == "VirtualBus"


def bus_echoes(bus) -> bool:
    """True when ``bus`` hands a sender its own frames back (udp_multicast always does)."""
    return type(bus).__name__ == "UdpMulticastBus" or bool(getattr(bus, "receive_own_messages", False))


class TxMailbox:
    """One transmit object: identifier, DLC and its preallocated data buffer."""

    __slots__ = ("msg", "data", "queued")

    def __init__(self, can_id: int, dlc: int) -> None:
        self.data = bytearray(dlc)
        self.msg = can.Message(arbitration_id=can_id, is_extended_id=False, dlc=dlc, data=self.data,
                               is_fd=False)
        self.msg.data = self.data    # python-can copies into its own bytearray: share ours
        self.queued = False


class _RxListener(can.Listener):
    """The Notifier's listener: hands frames to the PIC, swallows errors."""

    def __init__(self, ctrl: "CanController") -> None:
        self._ctrl = ctrl

    def on_message_received(self, msg: can.Message) -> None:
        self._ctrl.pic.request(IRQ_CAN_RX, msg)

    def on_error(self, exc: Exception) -> None:
        c = self._ctrl
        c.rx_errors += 1
        c.last_error = exc
        c.pic.request(IRQ_CAN_ERROR, exc)
        if c.rx_errors % 64 == 0:
            # a bus that fails on every recv() (closed socket) must not spin a core
            c._err_pause.wait(0.01)

    def stop(self) -> None:
        pass


class CanController:
    __slots__ = ("bus", "pic", "clock", "own_ids", "rx_table", "on_bad_length",
                 "rx_frames", "rx_own", "rx_unknown", "rx_bad_length", "rx_errors", "rx_error_frames",
                 "tx_frames", "tx_errors", "tx_overflow", "last_error",
                 "_fifo", "_head", "_count", "_tx_lock", "_notifier", "_listener", "_logger",
                 "_log_lock", "log_defer", "_err_pause", "threaded", "_closed", "last_unknown_id", "on_own",
                 "poll_spin", "spin_budget", "echoes", "rx_conflict", "last_conflict_id", "_echo_slot", "_echo_buf",
                 "_echo_len", "_echo_head", "_echo_count", "_echo_lock")

    def __init__(self, bus: can.BusABC, pic: InterruptController, clock: Clock,
                 own_ids, tx_depth: int = 16, log_path: str | None = None) -> None:
        if tx_depth < 1:
            raise ValueError(f"tx_depth: must be >= 1, got {tx_depth!r}")
        self.bus = bus
        self.pic = pic
        self.clock = clock
        self.own_ids = frozenset(own_ids)
        self.rx_table: dict[int, tuple] = {}
        self.on_bad_length = None
        self.on_own = None             # on_own(id, data): our own frame handed back (ordering marker)
        self.rx_frames = 0
        self.rx_own = 0
        self.rx_unknown = 0
        self.rx_bad_length = 0
        self.rx_errors = 0
        self.rx_error_frames = 0
        self.tx_frames = 0
        self.tx_errors = 0
        self.tx_overflow = 0
        self.last_error: BaseException | None = None
        self.last_unknown_id = -1
        self._fifo: list[TxMailbox | None] = [None] * tx_depth
        self._head = 0
        self._count = 0
        self._tx_lock = threading.Lock()
        self._notifier: can.Notifier | None = None
        self._listener = _RxListener(self)
        self._logger = can.Logger(log_path) if log_path else None
        self._log_lock = threading.Lock()
        # realtime: log_defer(fn, msg) hands each frame to the background writer (kernel/writer.py)
        # instead of writing it in the tick or the receive ISR
        self.log_defer = None
        self._err_pause = threading.Event()
        self.threaded = False
        self._closed = False
        self.poll_spin = 0             # non-blocking polls before a waiting poll() blocks, at most (module doc)
        self.spin_budget = SPIN_MIN    # ... the adaptive number now
        # own-frame echo supervision (module doc): all allocated here, fixed size
        self.echoes = bus_echoes(bus)
        self.rx_conflict = 0
        self.last_conflict_id = -1
        ids = sorted(self.own_ids)
        self._echo_slot = {i: n for n, i in enumerate(ids)}
        self._echo_buf = [bytearray(ECHO_DEPTH * ECHO_DLC) for _ in ids]
        self._echo_len = [bytearray(ECHO_DEPTH) for _ in ids]
        self._echo_head = [0] * len(ids)
        self._echo_count = [0] * len(ids)
        self._echo_lock = threading.Lock()
        pic.register(IRQ_CAN_RX, self._rx_isr, priority=2)
        pic.register(IRQ_CAN_ERROR, self._err_isr, priority=1)

    def set_handlers(self, table: dict, on_bad_length=None) -> None:
        """Receive dispatch: {id: (dlc, handler(data))}; ``on_bad_length(id)``."""
        self.rx_table = dict(table)
        self.on_bad_length = on_bad_length

    # -- start / stop -----------------------------------------------------------
    def start(self, threaded: bool = True) -> None:
        """Start reception: a Notifier thread (the ISR) or polled mode."""
        self.threaded = threaded
        if threaded:
            self._notifier = can.Notifier(self.bus, [self._listener], timeout=0.1)

    def shutdown(self) -> None:
        """Stop reception, flush the log, close the bus (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self._notifier is not None:
            self._notifier.stop(timeout=2.0)
            self._notifier = None
        if self._logger is not None:
            with self._log_lock:
                try:
                    self._logger.stop()
                finally:
                    self._logger = None
        self.bus.shutdown()

    def poll(self, timeout: float = 0.0) -> int:
        """Polled mode: wait up to ``timeout`` wall s for a frame, then run the ISR
        for it and every frame already waiting; returns how many."""
        n = 0
        recv = self._recv
        request = self.pic.request
        spin = min(self.spin_budget, self.poll_spin) if timeout > 0.0 else 0
        while True:
            try:
                msg = None
                if spin:               # spin-then-block, adaptive (module doc)
                    left = spin
                    while left:
                        left -= 1
                        msg = recv(0.0)
                        if msg is not None:
                            break
                        os.sched_yield()
                    self.spin_budget = min(2 * spin, self.poll_spin) if msg is not None \
                        else max(spin // 2, SPIN_MIN)
                    spin = 0
                if msg is None:
                    msg = recv(timeout)
            except Exception as exc:
                self._listener.on_error(exc)
                return n
            if msg is None:
                return n
            request(IRQ_CAN_RX, msg)
            n += 1
            timeout = 0.0

    def _recv(self, timeout: float):
        """One frame from the bus within ``timeout`` s, or None: what ``BusABC.recv`` does
        (``_recv_internal``, then the bus's receive filters), without its per-call clock reads
        and debug logging. A frame the filters drop ends a blocking wait early (None); the
        polled waits call again."""
        bus = self.bus
        msg, filtered = bus._recv_internal(timeout)
        while msg is not None and not (filtered or bus._matches_filters(msg)):
            msg, filtered = bus._recv_internal(0.0)
        return msg

    # -- ISRs ----------------------------------------------------------------------
    # -- own-frame echoes ------------------------------------------------------------
    def _echo_expect(self, mb: TxMailbox) -> None:
        """A frame of ours goes out now: its echo is expected (bus that echoes only)."""
        n = self._echo_slot.get(mb.msg.arbitration_id)
        if n is None:
            return
        data = mb.data
        dlc = len(data)
        with self._echo_lock:
            count = self._echo_count[n]
            if count == ECHO_DEPTH:          # full: the oldest echo never came, forget it
                self._echo_head[n] = (self._echo_head[n] + 1) % ECHO_DEPTH
                count -= 1
            slot = (self._echo_head[n] + count) % ECHO_DEPTH
            buf = self._echo_buf[n]
            off = slot * ECHO_DLC
            for i in range(dlc):
                buf[off + i] = data[i]
            self._echo_len[n][slot] = dlc
            self._echo_count[n] = count + 1

    def _echo_unexpect(self, mb: TxMailbox) -> None:
        """The send failed: the frame did not go out, take back its expected echo."""
        n = self._echo_slot.get(mb.msg.arbitration_id)
        if n is None:
            return
        with self._echo_lock:
            if self._echo_count[n]:
                self._echo_count[n] -= 1

    def _is_echo(self, can_id: int, data) -> bool:
        """Our own frame handed back (the oldest matching expected echo, older ones skipped)."""
        if not self.echoes:
            return False
        n = self._echo_slot[can_id]
        dlc = len(data)
        with self._echo_lock:
            head = self._echo_head[n]
            count = self._echo_count[n]
            buf = self._echo_buf[n]
            lens = self._echo_len[n]
            for j in range(count):
                slot = (head + j) % ECHO_DEPTH
                if lens[slot] != dlc:
                    continue
                off = slot * ECHO_DLC
                i = 0
                while i < dlc and buf[off + i] == data[i]:
                    i += 1
                if i == dlc:
                    self._echo_head[n] = (slot + 1) % ECHO_DEPTH
                    self._echo_count[n] = count - j - 1
                    return True
        return False

    def _rx_isr(self, msg: can.Message) -> None:
        can_id = msg.arbitration_id
        if can_id in self.own_ids and not msg.is_extended_id and not msg.is_error_frame:
            if self._is_echo(can_id, msg.data):
                self.rx_own += 1           # our own frame handed back (udp_multicast)
                if self.on_own is not None:
                    self.on_own(can_id, msg.data)
                return
            self.rx_conflict += 1          # another sender with our identifier (module doc)
            self.last_conflict_id = can_id
            if self._logger is not None:
                if self.clock.log_epoch is not None:
                    msg.timestamp = self.clock.log_time()
                self._log(msg)
            return
        if self._logger is not None:
            if self.clock.log_epoch is not None:
                msg.timestamp = self.clock.log_time()   # lockstep: simulated time (module doc)
            self._log(msg)
        if msg.is_error_frame:
            self.rx_error_frames += 1
            return
        self.rx_frames += 1
        entry = None if (msg.is_extended_id or msg.is_remote_frame or msg.is_fd) \
            else self.rx_table.get(can_id)
        if entry is None:
            self.rx_unknown += 1
            self.last_unknown_id = can_id
            return
        data = msg.data
        if msg.dlc != entry[0] or len(data) != entry[0]:
            self.rx_bad_length += 1
            if self.on_bad_length is not None:
                self.on_bad_length(can_id)
            return
        entry[1](data)

    def _err_isr(self, exc) -> None:
        pass   # counted in the listener; the supervisor reads rx_errors each tick

    # -- transmit --------------------------------------------------------------------
    def transmit(self, mb: TxMailbox) -> bool:
        """Queue ``mb`` and send what the bus accepts; False if dropped (FIFO full)."""
        with self._tx_lock:
            if not mb.queued:
                if self._count >= len(self._fifo):
                    self.tx_overflow += 1
                    return False
                self._fifo[(self._head + self._count) % len(self._fifo)] = mb
                self._count += 1
                mb.queued = True
            self._flush_locked()
            return True

    def flush(self) -> int:
        """Retry the queued frames; returns how many are still waiting."""
        with self._tx_lock:
            self._flush_locked()
            return self._count

    def _flush_locked(self) -> None:
        fifo = self._fifo
        while self._count:
            mb = fifo[self._head]
            if self.echoes:
                self._echo_expect(mb)     # before the send: the echo may come back at once
            try:
                self.bus.send(mb.msg, timeout=0.0)
            except (can.CanError, OSError, ValueError) as exc:
                if self.echoes:
                    self._echo_unexpect(mb)
                self.tx_errors += 1
                self.last_error = exc
                return
            fifo[self._head] = None
            self._head = (self._head + 1) % len(fifo)
            self._count -= 1
            mb.queued = False
            self.tx_frames += 1
            if self._logger is not None:
                mb.msg.timestamp = self.clock.log_time()
                mb.msg.is_rx = False
                self._log(mb.msg, reused=True)

    @property
    def tx_pending(self) -> int:
        return self._count

    def _log(self, msg: can.Message, reused: bool = False) -> None:
        """Log ``msg`` now, or hand it to ``log_defer`` (a copy when the mailbox ``reused`` it)."""
        if self.log_defer is not None:
            if reused:
                msg = can.Message(timestamp=msg.timestamp, arbitration_id=msg.arbitration_id,
                                  is_extended_id=msg.is_extended_id, is_rx=False, dlc=msg.dlc,
                                  data=bytes(msg.data), channel=msg.channel)
            self.log_defer(self._log_now, msg)
            return
        self._log_now(msg)

    def _log_now(self, msg: can.Message) -> None:
        with self._log_lock:
            if self._logger is not None:
                try:
                    self._logger.on_message_received(msg)
                except Exception as exc:   # a full disk must not stop the controller
                    self.last_error = exc
