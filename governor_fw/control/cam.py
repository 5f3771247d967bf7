"""Kaplan electrical cam (电气协联): runner-blade stroke = f(gate, head).

The on-cam relation between guide-vane stroke and runner-blade stroke,
measured at the model test / index test for a set of heads, is stored as a
2-D table (gate x head), interpolated bilinearly and clamped at the table
edges.  Blade stroke is pu of full blade stroke (0..1).
"""

from __future__ import annotations

import math

from governor_fw.control.adaptive import BilinearTable

__all__ = ["KaplanCam"]


class KaplanCam:
    """blade = f(gate, head).

    ``gates`` (pu stroke) and ``heads`` (pu of rated head) are strictly
    increasing axes; ``blade[i][j]`` is the blade stroke at (gates[i],
    heads[j]), each in [0, 1].  ValueError (naming the field) otherwise.

    ``blade(gate, head)`` returns the cam blade stroke; a non-finite gate
    returns the last value and a non-finite head uses the last good head
    (``fault`` set in both cases).  ``clamped`` tells the point was outside
    the table.
    """

    __slots__ = ("_table", "_head", "last", "fault", "clamped")

    def __init__(self, gates, heads, blade) -> None:
        self._table = BilinearTable(gates, heads, blade, name="cam.blade",
                                    u_name="gates", v_name="heads", lo=0.0)
        if max(max(r) for r in self._table.values) > 1.0:
            raise ValueError("cam.blade: table values must be in [0, 1]")
        self._head = 1.0
        self.fault = False
        self.clamped = False
        self.last = self._table.lookup(self._table.u_axis[0], 1.0)

    @property
    def gates(self) -> tuple[float, ...]:
        return self._table.u_axis

    @property
    def heads(self) -> tuple[float, ...]:
        return self._table.v_axis

    def blade(self, gate: float, head: float) -> float:
        if gate != gate or gate in (math.inf, -math.inf):
            self.fault = True
            return self.last
        fault = False
        if head != head or head in (math.inf, -math.inf):
            head = self._head
            fault = True
        else:
            self._head = head
        v = self._table.lookup(gate, head)
        self.clamped = self._table.clamped
        self.fault = fault
        self.last = v
        return v
