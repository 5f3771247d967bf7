"""Programmable interrupt controller (PIC, 可编程中断控制器).

A handler registry with one line per interrupt source, a priority per line
(0 = highest, as on an NVIC), a mask register, and a global interrupt
disable used as the critical section around buffers shared between an ISR
and the control task.

"Hardware" (the CAN receive thread, the watchdog timer thread) calls
``request(irq, arg)``. If the line is unmasked and interrupts are enabled the
handler runs at once in the requesting thread, serialised with every other
handler and with critical sections (one interrupt context, like one CPU).
If the line is masked, the request is latched in that line's pending FIFO
(bounded, like a controller's receive FIFO; overflow is counted, never
silent) and serviced when the line is unmasked, highest priority first.

An ISR never raises into the hardware thread: an exception in a handler is
counted on the line (``faults``) and the last one kept for diagnosis.

``wait_for_interrupt(timeout)`` is the WFI instruction of the super-loop:
the main thread sleeps until a handler calls ``wake()`` or the timeout (wall
time, s) expires.
"""
from __future__ import annotations

import threading

# Interrupt lines of the governor firmware.
IRQ_WATCHDOG = 0   # watchdog expiry (NMI-like, highest)
IRQ_CAN_ERROR = 1  # CAN controller error (receive thread exception)
IRQ_CAN_RX = 2     # CAN frame received
IRQ_PIT = 3        # interval timer tick
N_IRQ = 8

PENDING_DEPTH = 64


class _Line:
    __slots__ = ("handler", "priority", "masked", "pending", "head", "count",
                 "serviced", "overflow", "faults", "last_exception")

    def __init__(self) -> None:
        self.handler = None
        self.priority = 255
        self.masked = False
        self.pending = [None] * PENDING_DEPTH   # ring of latched arguments
        self.head = 0                           # index of the oldest pending
        self.count = 0                          # number pending
        self.serviced = 0
        self.overflow = 0
        self.faults = 0
        self.last_exception: BaseException | None = None


class InterruptController:
    """Handler registry, priorities, masking and the critical section."""

    __slots__ = ("_lines", "_lock", "_wake", "_order")

    def __init__(self) -> None:
        self._lines = [_Line() for _ in range(N_IRQ)]
        self._lock = threading.RLock()   # global interrupt disable (re-entrant like nested __disable_irq)
        self._wake = threading.Event()
        self._order: list[int] = []      # registered lines by priority

    # -- configuration (boot time) -------------------------------------
    def register(self, irq: int, handler, priority: int) -> None:
        """Attach ``handler(arg)`` to line ``irq`` with ``priority`` (0 = highest)."""
        if not 0 <= irq < N_IRQ:
            raise ValueError(f"interrupt line {irq} out of range 0..{N_IRQ - 1}")
        with self._lock:
            line = self._lines[irq]
            line.handler = handler
            line.priority = int(priority)
            self._order = sorted((i for i in range(N_IRQ) if self._lines[i].handler is not None),
                                 key=lambda i: (self._lines[i].priority, i))

    # -- critical section ----------------------------------------------
    def critical_section(self):
        """``with pic.critical_section():`` disables interrupts (all ISRs wait)."""
        return self._lock

    def disable_irq(self) -> None:
        self._lock.acquire()

    def enable_irq(self) -> None:
        self._lock.release()

    # -- masking ---------------------------------------------------------
    def mask(self, irq: int) -> None:
        with self._lock:
            self._lines[irq].masked = True

    def unmask(self, irq: int) -> None:
        """Unmask ``irq`` and service every pending request, highest priority first."""
        with self._lock:
            self._lines[irq].masked = False
            self._service_pending()

    def is_masked(self, irq: int) -> bool:
        return self._lines[irq].masked

    # -- hardware side -----------------------------------------------------
    def request(self, irq: int, arg=None) -> None:
        """Raise line ``irq`` (called from a hardware thread). Never raises."""
        line = self._lines[irq]
        with self._lock:
            if line.masked or line.handler is None:
                if line.count >= PENDING_DEPTH:
                    line.overflow += 1
                    return
                line.pending[(line.head + line.count) % PENDING_DEPTH] = arg
                line.count += 1
                return
            self._run(line, arg)
            if line.count:
                self._service_pending()

    def _run(self, line: _Line, arg) -> None:
        try:
            line.handler(arg)
        except Exception as exc:  # an ISR must never kill the hardware thread
            line.faults += 1
            line.last_exception = exc
        line.serviced += 1

    def _service_pending(self) -> None:
        again = True
        while again:
            again = False
            for irq in self._order:
                line = self._lines[irq]
                if line.count and not line.masked:
                    arg = line.pending[line.head]
                    line.pending[line.head] = None
                    line.head = (line.head + 1) % PENDING_DEPTH
                    line.count -= 1
                    self._run(line, arg)
                    again = True
                    break   # re-scan from the highest priority

    # -- CPU side ------------------------------------------------------------
    def wake(self) -> None:
        """Called by an ISR to end the super-loop's wait_for_interrupt()."""
        if not self._wake.is_set():
            self._wake.set()

    def wait_for_interrupt(self, timeout: float | None) -> bool:
        """WFI: sleep until wake() or ``timeout`` wall seconds; True if woken."""
        woke = self._wake.wait(timeout)
        self._wake.clear()
        return woke

    def clear_wake(self) -> None:
        self._wake.clear()

    def stats(self, irq: int) -> tuple[int, int, int, int]:
        """(serviced, pending, overflow, handler faults) of line ``irq``."""
        line = self._lines[irq]
        return line.serviced, line.count, line.overflow, line.faults

    def last_exception(self, irq: int) -> BaseException | None:
        return self._lines[irq].last_exception
