"""The no-allocation-in-the-tick check (DESIGN.md, firmware rules) for tests and benchmarks:
bytes that governor_fw code keeps over a run, from two tracemalloc snapshots."""
from __future__ import annotations

import gc
import tracemalloc
from typing import Callable

# deep enough to reach the caller's frame from the innermost firmware call (pytest adds ~40)
_FRAMES = 128


def traced(settle: Callable[[], None], run: Callable[[], None], scope: str = "governor_fw") -> tuple[int, int]:
    """(bytes code under ``scope`` kept, transient peak bytes) over `run()`, both under tracemalloc
    after `settle()` (ticks that let the first traced allocations, caches and free lists
    settle); the peak is above the traced level at the start of `run()`.

    Only allocations made on `run`'s own call stack count (a frame in the file that defined
    `run`): a firmware thread another test of the same process left running allocates too,
    and must not count against this run (seen in CI under xdist: 70-74 bytes, never alone).
    ``scope``: the path part of the allocating file (innermost frame) that counts.

    The cyclic garbage collector is run first and kept off until the end: a collection in
    the middle frees an earlier test's garbage into the float and tuple free lists, which then
    feed, or stop feeding, the run's allocations, so the count would depend on what ran before
    (a freed object stays traced at the place that first allocated it while it sits in a free
    list)."""
    origin = tracemalloc.Filter(True, run.__code__.co_filename, all_frames=True)
    gc_was_on = gc.isenabled()
    gc.collect()
    gc.disable()
    tracemalloc.start(_FRAMES)
    try:
        settle()
        s0 = tracemalloc.take_snapshot().filter_traces([origin])
        tracemalloc.reset_peak()
        base, _ = tracemalloc.get_traced_memory()
        run()
        _, peak = tracemalloc.get_traced_memory()
        s1 = tracemalloc.take_snapshot().filter_traces([origin])
    finally:
        tracemalloc.stop()
        if gc_was_on:
            gc.enable()
    kept = sum(d.size_diff for d in s1.compare_to(s0, "filename") if scope in str(d.traceback))
    return kept, peak - base


def assert_no_alloc(settle: Callable[[], None], run: Callable[[], None], scope: str = "governor_fw") -> None:
    """Fail when code under ``scope`` kept any byte over `run()` (measured as in `traced`)."""
    kept, _ = traced(settle, run, scope)
    assert kept <= 0, f"{scope} code kept {kept} bytes over the run"
