"""The node's main thread: wall-clock supervision of the firmware, the free run when it is gone,
and the run's end (docs/DESIGN.md "CAN bus": lockstep and silence).

Silent firmware: when no output frame came for ``--silent-timeout`` s of plant time, the node
applies its own safe reaction ``--silent-firmware`` (the cycle does: hil/node/cycle.py). In
lockstep the plant time only advances with SYNC; when no SYNC comes for ``--lockstep-wait`` wall
seconds the firmware is declared gone and the plant free-runs under the safe reaction at
``--free-run-speedup`` x wall time (0 = as fast as possible); in realtime the plant keeps running
on the wall clock from the last SYNC. The node exits with status 3 after ``--exit-after`` wall
seconds without SYNC (default 10 s in lockstep, never in realtime), or when the free run reaches
the scenario's last tick. After the scenario's last tick, or when the firmware's heartbeat says
"stopped", silence is the normal end of the run (exit 0, no safe reaction). Status 4: the plant
left its model's domain.
"""
from __future__ import annotations

import sys
import threading
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from hil.node.cli import NodeSettings
    from hil.node.cycle import PlantNode

EXIT_OK, EXIT_FIRMWARE_GONE, EXIT_PLANT_DOMAIN = 0, 3, 4


def supervise(node: PlantNode, settings: NodeSettings, stop: threading.Event) -> int:
    """Main thread: wall-clock supervision, free run, exit; the exit status."""
    period = settings.period
    lockstep = settings.mode == "lockstep"
    free_t0 = None          # wall time when the free run started
    free_k0 = 0
    free_sync = None
    while not stop.is_set():
        now = time.monotonic()
        with node.lock:
            if node.fatal is not None:
                print(f"hil-plant node: the plant left its domain at {node.fatal}", file=sys.stderr)
                return EXIT_PLANT_DOMAIN
            last = node.last_sync_wall
            if settings.exit_at_end and node.rows_complete():
                return EXIT_OK       # a controller that runs on (--exit-at-end): the scenario is over
            # (the heartbeat producer, on the wall clock, is the receive thread's: _Receiver)
            if last is None:
                if settings.exit_after > 0 and node.fw_seen is False \
                        and now - node.start_wall > max(settings.exit_after, settings.boot_wait):
                    return EXIT_FIRMWARE_GONE
                wait = 0.01
            else:
                silent = now - last
                if free_t0 is not None and last != free_sync:
                    free_t0 = None          # SYNC came back
                if node.run_complete():
                    if free_t0 is not None:
                        return EXIT_FIRMWARE_GONE   # the firmware died; the plant ran the scenario out
                    # normal end of the run. Lockstep: the firmware's "stopped" heartbeat, which it
                    # sends after the outputs of its last tick (same socket, so they are in), or a
                    # long silence; no short wall-clock guess that a loaded machine can beat
                    if (node.fw_stopped or silent > settings.lockstep_wait) if lockstep \
                            else silent > min(0.5, settings.silent_timeout):
                        return EXIT_OK
                if settings.exit_after > 0 and silent > settings.exit_after:
                    return EXIT_FIRMWARE_GONE
                gone_after = settings.lockstep_wait if lockstep else max(settings.silent_timeout, 2 * period)
                if silent > gone_after and not node.run_complete():
                    if free_t0 is None:
                        free_sync = last
                        if lockstep:
                            free_t0, free_k0 = now, node.k
                        else:
                            free_t0, free_k0 = last, node.k   # the plant kept running since the last SYNC
                    if lockstep and settings.free_run_speedup == 0:
                        due = node.k + 1
                    else:
                        pace = 1.0 if not lockstep else settings.free_run_speedup
                        due = free_k0 + int((now - free_t0) * pace / period)
                    n = 0
                    while node.k < due and n < 1000 and not node.run_complete():
                        node.free_run_step()
                        n += 1
                    wait = 0.0 if (lockstep and settings.free_run_speedup == 0) else min(period, 0.01)
                else:
                    wait = 0.01
        if wait:
            stop.wait(wait)
    return EXIT_OK
