"""The processes of a bench run: started with their log file in the run directory (inside the
run's namespace when it made one), supervised until the scenario is played (or one side fails,
or the wall-time budget is spent), stopped with SIGTERM then SIGKILL. DESIGN.md "Run directory"."""
from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path
from typing import IO

from hil.bench.recording import last_tick
from hil.scenario import Scenario

STOP_TIMEOUT = 5.0  # s between SIGTERM and SIGKILL
GRACE = 15.0        # wall s the other process has to follow the first one out
POLL = 0.05         # wall s between two looks at the processes


def spawn(argv: list[str], name: str, out: Path, ns, logs: list[IO[bytes]]) -> subprocess.Popen:
    """Start ``argv`` in DIR with stdout and stderr in DIR/<name>.log (appended to ``logs``,
    closed by the caller), inside ``ns`` when given."""
    fh = open(out / f"{name}.log", "wb")
    logs.append(fh)
    kw = dict(cwd=out, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    return ns.popen(argv, **kw) if ns is not None else subprocess.Popen(argv, **kw)


def stop_process(proc: subprocess.Popen, timeout: float = STOP_TIMEOUT) -> str:
    """SIGTERM, then SIGKILL after timeout (s). Returns how it ended."""
    if proc.poll() is not None:
        return "exited"
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout)
        return "terminated"
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout)
        return "killed"


def wall_timeout(scenario: Scenario, mode: str, speedup: float) -> float:
    """Generous wall-time budget of a run in s (lockstep at >= 100 ticks/s on a loaded machine);
    ``--wall-timeout`` replaces it (a slow machine, e.g. a TCG VM at ~40 ticks/s)."""
    if mode == "realtime":
        return scenario.duration / max(speedup, 1.0) * 1.5 + 60.0
    pace = scenario.duration / speedup if speedup > 0 else 0.0
    return max(pace * 1.5, scenario.ticks / 100.0) + 60.0


def supervise(plant: subprocess.Popen, fw: subprocess.Popen | None, trace_path: Path, ticks: int,
              t_start: float, budget: float) -> tuple[dict[str, str], bool]:
    """Wait until the run is over, then stop what still runs (the firmware first).

    ``fw`` None: an external controller, not ours to wait for (the node leaves at the scenario's
    end); ``ticks``: the scenario's; ``budget``: wall s from ``t_start`` (time.monotonic).
    Returns ({process name: how it ended}, whether the budget ran out)."""
    timed_out = False
    grace = None  # wall time by which the other process must follow the first one out
    while True:
        now = time.monotonic()
        p_done = plant.poll() is not None
        f_done = fw is not None and fw.poll() is not None
        if p_done and (f_done or fw is None):
            break
        if now - t_start > budget:
            timed_out = True
            break
        if (p_done and plant.returncode != 0) or (fw is not None and f_done and fw.returncode != 0):
            break  # one side failed: stop the other at once
        if p_done or f_done:
            # the firmware ran its ticks (then the plant sees silence after its last tick and exits),
            # or the plant finished (the firmware's heartbeat said "stopped")
            grace = grace or now + GRACE
            if now > grace:
                break
        elif last_tick(trace_path) > ticks + 50:
            break  # belt and braces: the firmware runs on past the end
        time.sleep(POLL)
    ended: dict[str, str] = {}
    running = (("firmware", fw),) if fw is not None else ()
    for name, p in (*running, ("plant", plant)):
        ended[name] = stop_process(p)
    return ended, timed_out
