"""The alarm log: every change of the firmware's alarm words (the fault word of RPDO2 and the
law's fault bits), with its tick and its wall time, in arrays allocated at init (the control task
only stores integers and one float per change; nothing is formatted or written in a tick).
``governor-fw run`` lists the entries in firmware.log at exit and hands them to the bench
(run.json "timing", report.md), so that an alarm raised and cleared within a run is never lost
behind a clean last line."""
from __future__ import annotations

import numpy as np

from .clock import Clock

ALARM_DEPTH = 4096      # changes kept; later ones are counted in ``not_kept``


class AlarmLog:
    """Raised / cleared bits of ``words`` alarm words per change, tick k and wall s since
    ``start()`` (the PIT's tick 0)."""

    __slots__ = ("clock", "k", "wall", "word", "raised", "cleared", "n", "not_kept", "prev", "_wall0")

    def __init__(self, clock: Clock, words: int = 2, depth: int = ALARM_DEPTH) -> None:
        self.clock = clock
        self.k = np.zeros(depth, dtype=np.int64)
        self.wall = np.zeros(depth)
        self.word = np.zeros(depth, dtype=np.int8)
        self.raised = np.zeros(depth, dtype=np.int64)
        self.cleared = np.zeros(depth, dtype=np.int64)
        self.n = 0
        self.not_kept = 0
        self.prev = [0] * words
        self._wall0 = clock.wall()

    def start(self) -> None:
        """Wall time origin: now (the PIT starts)."""
        self._wall0 = self.clock.wall()

    def update(self, k: int, word: int, value: int) -> None:
        """The value of alarm word ``word`` at tick ``k``: a change is one entry."""
        prev = self.prev[word]
        if value == prev:
            return
        self.prev[word] = value
        i = self.n
        if i >= self.k.shape[0]:
            self.not_kept += 1
            return
        self.k[i] = k
        self.wall[i] = self.clock.wall() - self._wall0
        self.word[i] = word
        self.raised[i] = value & ~prev
        self.cleared[i] = prev & ~value
        self.n = i + 1

    def entries(self) -> list[tuple[int, float, int, int, int]]:
        """(k, wall s, word, raised bits, cleared bits) of every kept change (outside the loop)."""
        return [(int(self.k[i]), float(self.wall[i]), int(self.word[i]), int(self.raised[i]),
                 int(self.cleared[i])) for i in range(self.n)]
