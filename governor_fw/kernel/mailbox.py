"""Bounded mailbox (RTOS-style message queue) of integer command codes.

Producers (the MAVLink link in the super-loop, or any thread) ``post()``;
the control task ``fetch()``es at most one code per tick into
``GovernorInputs.command``. Capacity is fixed at init; a post to a full
mailbox is refused and counted (never blocks, never grows).
"""
from __future__ import annotations

import threading


class Mailbox:
    __slots__ = ("_codes", "_values", "_head", "_count", "_lock", "dropped", "posted", "value")

    def __init__(self, capacity: int = 8) -> None:
        if capacity < 1:
            raise ValueError(f"mailbox capacity: must be >= 1, got {capacity!r}")
        self._codes = [0] * capacity
        self._values = [0.0] * capacity
        self._head = 0
        self._count = 0
        self._lock = threading.Lock()
        self.dropped = 0
        self.posted = 0
        self.value = 0.0     # value of the code last fetched

    def post(self, code: int, value: float = 0.0) -> bool:
        """Queue ``code`` (non-zero) with an optional value; False if full."""
        if code == 0:
            return False
        with self._lock:
            n = len(self._codes)
            if self._count >= n:
                self.dropped += 1
                return False
            i = (self._head + self._count) % n
            self._codes[i] = int(code)
            self._values[i] = float(value)
            self._count += 1
            self.posted += 1
            return True

    def fetch(self) -> int:
        """Oldest code (0 when empty); its value is left in ``self.value``."""
        with self._lock:
            if not self._count:
                self.value = 0.0
                return 0
            i = self._head
            self._head = (i + 1) % len(self._codes)
            self._count -= 1
            self.value = self._values[i]
            return self._codes[i]

    def __len__(self) -> int:
        return self._count
