"""The no-allocation-in-the-tick check (DESIGN.md, firmware rules) for tests and benchmarks:
bytes that governor_fw code keeps over a run, from two tracemalloc snapshots."""
from __future__ import annotations

import tracemalloc
from typing import Callable


def traced(settle: Callable[[], None], run: Callable[[], None], scope: str = "governor_fw") -> tuple[int, int]:
    """(bytes code under ``scope`` kept, transient peak bytes) over `run()`, both under tracemalloc
    after `settle()` (ticks that let the first traced allocations, caches and free lists
    settle); the peak is above the traced level at the start of `run()`. ``scope``: the path
    part of the files that count (a law test passes ``governor_fw/control``: a thread another
    test left running elsewhere in the firmware must not count against the law)."""
    tracemalloc.start()
    try:
        settle()
        s0 = tracemalloc.take_snapshot()
        tracemalloc.reset_peak()
        base, _ = tracemalloc.get_traced_memory()
        run()
        _, peak = tracemalloc.get_traced_memory()
        s1 = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    kept = sum(d.size_diff for d in s1.compare_to(s0, "filename") if scope in str(d.traceback))
    return kept, peak - base


def assert_no_alloc(settle: Callable[[], None], run: Callable[[], None], scope: str = "governor_fw") -> None:
    """Fail when code under ``scope`` kept any byte over `run()` (measured as in `traced`)."""
    kept, _ = traced(settle, run, scope)
    assert kept <= 0, f"{scope} code kept {kept} bytes over the run"
