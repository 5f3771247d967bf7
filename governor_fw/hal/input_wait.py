"""The super-loop's wait for the inputs of a tick, and the receive mode that decides how it waits.

The PIT (kernel/pit.py) only says when tick k fires; waiting for the I/O node's frames of
tick k is the input side's business (docs/DESIGN.md, "CAN bus": lockstep waits for the whole
set or the receive ISR's proof that it will not complete, realtime for a window after the
tick). The waits use the kernel's primitives: the clock's wall time, the PIT's firing time and
stop request, the interrupt controller's WFI.
"""
from __future__ import annotations

import enum

from governor_fw.kernel import Clock, InterruptController, IntervalTimer


class ReceiveMode(enum.IntEnum):
    """Who runs the CAN receive ISR, and which kernel threads run beside the super-loop."""

    # the controller's receive thread (python-can Notifier) runs the ISR and wakes the loop from
    # its WFI; the watchdog has its timer thread (realtime, and lockstep with --rx-thread)
    THREADED_ISR = 0
    # the super-loop runs the receive ISR itself while it waits (CanController.poll), like an MCU
    # polling its receive flag; the watchdog has its timer thread (lockstep default)
    POLLED = 1
    # no thread at all: the loop calls its poll function while it waits and the watchdog checks
    # at kick() (in-process tests and benchmarks, whose poll also runs their fake I/O node)
    SINGLE_THREAD = 2


class InputWait:
    """The input waits of the super-loop. ``poll(timeout)`` (polled modes) drives the receive
    path for up to ``timeout`` wall s; without it the loop sleeps in the PIC's WFI, woken by
    the receive ISR."""

    __slots__ = ("pic", "clock", "pit", "poll")

    def __init__(self, pic: InterruptController, clock: Clock, pit: IntervalTimer, poll=None) -> None:
        self.pic = pic
        self.clock = clock
        self.pit = pit
        self.poll = poll

    def drain(self) -> None:
        """Polled modes: run the ISR for what is already queued (before a window opens)."""
        if self.poll is not None:
            self.poll(0.0)

    def wait_window(self, is_complete, window: float) -> bool:
        """Realtime input wait: until ``is_complete()`` or ``window`` wall s after the tick fired.

        Returns True if the set completed in time."""
        return self._wait(is_complete, self.pit.fired_at + window)

    def wait_for(self, is_done, seconds: float) -> bool:
        """Wait up to ``seconds`` wall s from now for ``is_done()`` (boot: the peer's heartbeat)."""
        return self._wait(is_done, self.clock.wall() + seconds)

    def wait_event(self, is_done, timer, nap: float = 0.25) -> bool:
        """Lockstep input wait: no per-tick wall-clock window.

        Waits until ``is_done()`` (the receive ISR decides: complete set, or
        the peer's burst provably over). The only wall-clock bound is
        ``timer`` (a SoftTimer the ISR restarts on every frame from the peer):
        when it expires the peer has been silent that long and the wait ends
        (the caller raises the fault). Sleeps in wait_for_interrupt at most
        ``nap`` s at a time to re-check the timer; polled, calls ``poll(timeout)``
        instead, which blocks in the driver's receive for at most that long.
        Returns True if ``is_done()``.
        """
        pit = self.pit
        poll = self.poll
        while not is_done():
            if pit.stopped or timer.expired():
                return is_done()
            left = timer.timeout - timer.elapsed() if timer.running else nap
            if poll is not None:
                poll(min(nap, max(left, 0.0)))
                continue
            self.pic.wait_for_interrupt(min(nap, max(left, 0.001)))
        return True

    def _wait(self, is_complete, due: float) -> bool:
        pit = self.pit
        poll = self.poll
        clock = self.clock
        while not is_complete():
            if pit.stopped:
                return False
            if poll is not None:
                poll(max(0.0, due - clock.wall()))
                if is_complete():
                    return True
                if clock.wall() >= due:
                    return False
                continue
            left = due - clock.wall()
            if left <= 0.0:
                return is_complete()
            self.pic.wait_for_interrupt(left)
        return True
