"""How a bench run fails once it has started: RunError (DIR keeps what was recorded, the verdict
is error with the reason) and Interrupted (SIGINT / SIGTERM). DESIGN.md "Run directory"."""
from __future__ import annotations


class RunError(RuntimeError):
    """Something went wrong while running; the run directory says what was recorded."""


class Interrupted(RunError):
    """SIGINT / SIGTERM during a run: the processes are stopped, DIR keeps what was recorded."""
