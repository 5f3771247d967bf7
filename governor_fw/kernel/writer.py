"""The background writer of a realtime firmware: the trace rows and bus-log frames a tick takes are
handed to one thread that formats and writes them outside the periodic path (a write that blocks
on the disk, a BLF container compressed, a CSV row formatted: none of it in a tick).

The tick appends ``(function, argument)`` to a deque (no lock; CPython's deque append and
popleft are atomic) and wakes the thread once per cycle, after its outputs are out
(``kick()``), so the writing runs in the slack before the next deadline. The thread drops to
the normal scheduler (SCHED_OTHER) when it starts: under SCHED_FIFO the control task's thread
then always preempts it. Nothing is lost: ``close()`` drains what is left, in order, and an
error of a write is kept (``errors``, ``last_error``) without stopping the others.
"""
from __future__ import annotations

import collections
import os
import threading

POLL_S = 0.1     # the thread also wakes this often without a kick (a lockstep hold, a stop)


class BackgroundWriter:
    __slots__ = ("_q", "_wake", "_stop", "_thread", "written", "errors", "last_error", "max_backlog")

    def __init__(self) -> None:
        self._q: collections.deque = collections.deque()
        self._wake = threading.Event()
        self._stop = False
        self.written = 0
        self.errors = 0
        self.last_error: BaseException | None = None
        self.max_backlog = 0
        self._thread = threading.Thread(target=self._run, name="fw.writer", daemon=True)
        self._thread.start()

    def put(self, fn, arg) -> None:
        """Defer ``fn(arg)`` (control task / super-loop side)."""
        self._q.append((fn, arg))

    def kick(self) -> None:
        """The cycle's outputs are out: write what it took."""
        n = len(self._q)
        if n > self.max_backlog:
            self.max_backlog = n
        self._wake.set()

    def _drain(self) -> None:
        q = self._q
        while q:
            fn, arg = q.popleft()
            try:
                fn(arg)
                self.written += 1
            except Exception as exc:   # a full disk must not stop the other writes
                self.errors += 1
                self.last_error = exc

    def _run(self) -> None:
        try:   # this thread only: below the control task's SCHED_FIFO (a refusal changes nothing)
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        except OSError:
            pass
        while not self._stop:
            self._wake.wait(POLL_S)
            self._wake.clear()
            self._drain()

    def close(self) -> None:
        """Stop the thread and write what is left, in order (idempotent)."""
        if not self._stop:
            self._stop = True
            self._wake.set()
            self._thread.join(5.0)
        self._drain()
