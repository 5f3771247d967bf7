"""Input process image: the receive ISR of the I/O node's TPDOs, with a
double buffer and tick-tag checks.

Per tick k the super-loop calls ``open_window(k)`` (before sending SYNC(k)),
waits until ``complete`` (all four TPDOs of tick k) or the window closes,
then ``latch()`` swaps the buffers inside a critical section: the control
task reads ``front`` (a consistent set for tick k) while the ISR only ever
writes ``back``.

The ISR checks each frame's length and tick tag (k mod 2**16, compared
wrap-safe with ``codec.tick_distance``):

* tag == k, window open, first copy            -> stored in the back buffer
* tag == k, copy already stored                -> duplicate (dropped, first copy kept)
* tag == k after the window closed, or k - 1   -> late (dropped)
* any other tag                                -> stale (dropped)

Counters are cumulative (written only by the ISR); ``latch()`` turns their
increments since the previous latch into this tick's fault bits.

End of the I/O node's burst (lockstep, no wall-clock window). The node
answers SYNC(k) with TPDO1, TPDO2, TPDO3, TPDO4 in that order, all sent at
once (one lock hold, one socket), and a datagram transport keeps the order
of one sender. So, besides a complete set, the burst of tick k is over
(``burst_over``) as soon as either

* a TPDO4-id frame of this burst arrived (any tag but k - 1; a frame of the
  wrong length is discarded and changes nothing): it is the last frame of a
  burst, so an earlier frame still missing was lost or withheld;
* an I/O-node heartbeat arrived after a frame of this burst: it was sent
  after the whole burst (same sender), so what is missing is lost;

A frame tagged k - 1 is a late answer to the previous SYNC (e.g. the first
tick after the plant came back) and says nothing about this burst: it never
ends a window, so the loop cannot fall one tick out of phase.
* ``NO_ANSWER_HEARTBEATS`` heartbeats arrived since the window opened and no
  TPDO at all: the node is alive (its heartbeat producer runs) but has not
  answered for >= 2 heartbeat periods of its own time - a withheld or lost
  burst. This is the one inference that is not exact: it assumes the node's
  receive thread handles SYNC(k) within two of its heartbeat periods while
  its heartbeat thread runs (a paused node sends no heartbeat at all).
  On a bus that hands us our own frames back (udp_multicast) only the
  heartbeats received after the echo of our own SYNC(k) count: frames
  queued in our socket before it (e.g. while this process was stopped)
  were sent before SYNC(k) and say nothing about the answer.

A node that sends nothing (no frame, no heartbeat) is judged by the
firmware's plant timer (PLANT_LOST), never by a per-tick window.

A node that says NMT "stopped" (``peer_stopped``) ends the window it came in
and is PLANT_LOST at once; while it stays stopped the loop gives each tick at
most one period of wall time. A CANopen node in "stopped" sends no PDO, so any
TPDO-id frame from it afterwards (whatever its tag or length), or a heartbeat in
another state, means it is back: ``peer_stopped`` clears and the windows wait
for its burst again (a spoofed "stopped" frame, or a plant process restarting,
no longer leaves the polled lockstep receive path deaf).
"""
from __future__ import annotations

from governor_fw.kernel import Clock, InterruptController, SoftTimer

from . import codec
from . import faults as F

PDO1 = 1 << 0
PDO2 = 1 << 1
PDO3 = 1 << 2
PDO4 = 1 << 3
PDO_ALL = PDO1 | PDO2 | PDO3 | PDO4

NO_ANSWER_HEARTBEATS = 3   # heartbeats without a TPDO after SYNC(k): the burst was not sent


class InputRecord:
    """Raw counts of one tick as received (one buffer of the double buffer)."""

    __slots__ = ("tick", "present", "gate", "blade", "power", "head", "unit_count",
                 "grid_count", "di", "di2", "power_sp", "freq_sp")

    def __init__(self) -> None:
        self.tick = -1
        self.present = 0
        self.gate = 0
        self.blade = 0
        self.power = 0
        self.head = 0
        self.unit_count = 0
        self.grid_count = 0
        self.di = 0
        self.di2 = 0
        self.power_sp = 0
        self.freq_sp = 0


class InputImage:
    __slots__ = ("pic", "back", "front", "k", "tag", "open", "complete",
                 "n_frames", "n_late", "n_duplicate", "n_stale", "n_length",
                 "n_heartbeat", "hb_state", "_seen_late", "_seen_dup", "_seen_stale",
                 "_seen_length", "_seen_frames", "n_tpdo", "_seen_tpdo", "plant_timer", "heartbeat_timer", "frames_this_window",
                 "over", "in_burst", "win_heartbeats", "n_no_answer", "echo_known", "sync_echoed",
                 "peer_stopped", "n_peer_back", "n_stopped")

    def __init__(self, pic: InterruptController, clock: Clock,
                 plant_timeout: float, heartbeat_timeout: float) -> None:
        self.pic = pic
        self.back = InputRecord()
        self.front = InputRecord()
        self.k = -1
        self.tag = -1
        self.open = False
        self.complete = False
        self.n_frames = 0        # valid I/O-node frames of any kind (incl. heartbeats)
        self.n_late = 0
        self.n_duplicate = 0
        self.n_stale = 0
        self.n_length = 0
        self.n_heartbeat = 0
        self.hb_state = -1
        self._seen_late = 0
        self._seen_dup = 0
        self._seen_stale = 0
        self._seen_length = 0
        self._seen_frames = 0
        self.frames_this_window = 0
        self.n_tpdo = 0          # TPDO-id frames of any tag or length
        self._seen_tpdo = 0
        self.over = False        # lockstep: the node's burst of this window is over (see module doc)
        self.in_burst = False    # a frame of this window's burst came (not a late one of k - 1)
        self.win_heartbeats = 0  # I/O-node heartbeats since open_window()
        self.n_no_answer = 0     # windows closed by the no-answer heartbeat rule
        self.echo_known = False  # the bus hands our own frames back (udp_multicast)
        self.sync_echoed = False # ... and the echo of this window's SYNC(k) came
        self.peer_stopped = False  # the node's last word was NMT "stopped" (module doc)
        self.n_peer_back = 0     # times a stopped node was taken up again
        self.n_stopped = 0       # "stopped" heartbeats received (each one trips PLANT_LOST)
        self.plant_timer = SoftTimer(clock, plant_timeout)          # any frame from the I/O node
        self.heartbeat_timer = SoftTimer(clock, heartbeat_timeout)  # its heartbeat (after the first)

    def handlers(self) -> dict:
        """Receive dispatch table: identifier -> (DLC, ISR)."""
        return {codec.ID_TPDO1: (codec.DLC_TPDO1, self._isr_tpdo1),
                codec.ID_TPDO2: (codec.DLC_TPDO2, self._isr_tpdo2),
                codec.ID_TPDO3: (codec.DLC_TPDO3, self._isr_tpdo3),
                codec.ID_TPDO4: (codec.DLC_TPDO4, self._isr_tpdo4),
                codec.ID_HB_IO: (codec.DLC_HB, self._isr_heartbeat)}

    def bad_length(self, can_id: int) -> None:
        """Called by the CAN controller for a known id with a wrong DLC.

        The frame is discarded and flagged (FRAME_LENGTH), and that is all: it
        is not known to come from the I/O node (anyone can send a short frame
        with its identifier), so it neither ends nor shortens the wait for this
        tick's valid set (not even a TPDO4-id frame), nor counts as a sign of life
        (plant timer), nor takes a stopped node up again. If the node's own frame
        was the corrupt one, its set is judged by the other rules (its heartbeat
        after the burst, the no-answer heartbeats): INPUT_MISSING."""
        self.n_length += 1

    # -- control-task side (critical sections) --------------------------------
    def open_window(self, k: int) -> None:
        with self.pic.critical_section():
            b = self.back
            b.present = 0
            b.tick = k
            self.k = k
            self.tag = k & codec.TICK_MASK
            self.complete = False
            self.open = True
            self._seen_frames = self.n_frames
            self._seen_tpdo = self.n_tpdo
            self.over = False
            self.in_burst = False
            self.sync_echoed = False
            self.win_heartbeats = 0
        self.pic.clear_wake()
        if not self.plant_timer.running:
            self.plant_timer.restart()   # the plant gets a full timeout from the first SYNC

    def latch(self) -> tuple[InputRecord, int]:
        """Close the window, swap buffers; returns (front, fault bits of this tick)."""
        with self.pic.critical_section():
            self.open = False
            self.back, self.front = self.front, self.back
            fault = 0
            if self.front.present != PDO_ALL:
                fault |= F.INPUT_MISSING
            if self.n_late != self._seen_late:
                fault |= F.INPUT_LATE
                self._seen_late = self.n_late
            if self.n_duplicate != self._seen_dup:
                fault |= F.INPUT_DUPLICATE
                self._seen_dup = self.n_duplicate
            if self.n_stale != self._seen_stale:
                fault |= F.INPUT_STALE
                self._seen_stale = self.n_stale
            if self.n_length != self._seen_length:
                fault |= F.FRAME_LENGTH
                self._seen_length = self.n_length
            self.frames_this_window = self.n_frames - self._seen_frames
        return self.front, fault

    def is_complete(self) -> bool:
        return self.complete

    def answered(self) -> bool:
        """True once any TPDO (whatever its tag) arrived since open_window()."""
        return self.n_tpdo != self._seen_tpdo or self.complete

    def own_frame(self, can_id: int, data) -> None:
        """CAN controller hook: our own frame handed back by the bus (ISR context)."""
        self.echo_known = True
        if can_id == codec.ID_SYNC and codec.SYNC.unpack_from(data)[0] == self.k:
            self.sync_echoed = True

    def peer_alive(self) -> bool:
        """Boot: the I/O node's heartbeat was heard (boot-up, pre-operational or operational),
        so its receiver is bound and a SYNC sent now reaches it (a kernel CAN bus drops
        frames sent before a socket is bound)."""
        return self.n_heartbeat > 0 and not self.peer_stopped

    def burst_over(self) -> bool:
        """Lockstep: the set of this window is complete or will not complete (module doc)."""
        return self.complete or self.over

    def _peer_back(self) -> None:
        if self.peer_stopped:
            self.peer_stopped = False
            self.n_peer_back += 1

    def _end_burst(self) -> None:
        if self.open and not self.over:
            self.over = True
            self.pic.wake()

    # -- ISR side (called by the PIC in interrupt context) ----------------------
    def _accept(self, tag: int, bit: int) -> InputRecord | None:
        """Tick-tag check; returns the buffer to write or None (frame dropped)."""
        self.n_frames += 1
        self.n_tpdo += 1
        if self.peer_stopped:
            self._peer_back()
        if self.n_tpdo - self._seen_tpdo == 1:
            self.plant_timer.restart()   # once per window is enough (it is a long timeout)
        if tag == self.tag:
            self.in_burst = True
            if self.open:
                b = self.back
                if b.present & bit:
                    self.n_duplicate += 1
                    return None
                return b
            if self.front.tick == self.k and self.front.present & bit:
                self.n_duplicate += 1
            else:
                self.n_late += 1
            return None
        if codec.tick_distance(tag, self.k) == -1:
            f = self.front
            if f.tick == self.k - 1 and f.present & bit:
                self.n_duplicate += 1
            else:
                self.n_late += 1
            return None       # an answer to the previous SYNC: says nothing about this burst
        self.n_stale += 1
        self.in_burst = True  # the node's answer to this SYNC, with a wrong tag (delayed, stuck, garbage)
        return None

    def _done(self, b: InputRecord, bit: int) -> None:
        b.present |= bit
        if b.present == PDO_ALL:
            self.complete = True
            self.pic.wake()

    def _isr_tpdo1(self, data) -> None:
        tag, gate, blade, power = codec.TPDO1.unpack_from(data)
        b = self._accept(tag, PDO1)
        if b is not None:
            b.gate = gate
            b.blade = blade
            b.power = power
            self._done(b, PDO1)

    def _isr_tpdo2(self, data) -> None:
        tag, unit_count, head = codec.TPDO2.unpack_from(data)
        b = self._accept(tag, PDO2)
        if b is not None:
            b.unit_count = unit_count
            b.head = head
            self._done(b, PDO2)

    def _isr_tpdo3(self, data) -> None:
        tag, grid_count, di, di2 = codec.TPDO3.unpack_from(data)
        b = self._accept(tag, PDO3)
        if b is not None:
            b.grid_count = grid_count
            b.di = di
            b.di2 = di2
            self._done(b, PDO3)

    def _isr_tpdo4(self, data) -> None:
        tag, power_sp, freq_sp = codec.TPDO4.unpack_from(data)
        b = self._accept(tag, PDO4)
        if b is not None:
            b.power_sp = power_sp
            b.freq_sp = freq_sp
            self._done(b, PDO4)
        if self.in_burst and codec.tick_distance(tag, self.k) != -1:
            self._end_burst()    # the last frame of the node's burst for this SYNC

    def _isr_heartbeat(self, data) -> None:
        self.n_frames += 1
        self.n_heartbeat += 1
        self.hb_state = data[0]
        if data[0] == codec.NMT_STOPPED:
            self.peer_stopped = True
            self.n_stopped += 1
        else:
            self._peer_back()
        self.plant_timer.restart()
        self.heartbeat_timer.restart()
        if not self.echo_known or self.sync_echoed:
            self.win_heartbeats += 1     # only heartbeats queued after our SYNC(k) (see module doc)
        if self.k < 0:
            self.pic.wake()                          # before SYNC(0): the boot waits for this
        if self.open and not self.over:
            if self.in_burst:
                self._end_burst()                    # sent after the whole burst
            elif self.win_heartbeats >= NO_ANSWER_HEARTBEATS or data[0] == codec.NMT_STOPPED:
                self.n_no_answer += 1
                self._end_burst()
