"""A wall clock that moves only when the test says so, and the PIT stop event that advances
it when waited on: the realtime PIT and input waits run with no wall-clock deadline."""
from __future__ import annotations


class FakeWall:
    """A wall clock that only moves when told; sleeping (Event.wait) is replaced."""

    def __init__(self, t: float = 100.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


class FakeStop:
    """Stand-in for the PIT's stop Event: wait() advances the fake wall clock."""

    def __init__(self, wall: FakeWall) -> None:
        self.wall = wall
        self.waits: list[float] = []

    def wait(self, dt: float) -> bool:
        self.waits.append(dt)
        self.wall.t += dt
        return False

    def is_set(self) -> bool:
        return False

    def set(self) -> None:
        pass
