"""The command lines of a bench run's two processes: the plant node (`hil-plant node`) and the
firmware (`governor-fw run`). DESIGN.md "CAN bus" (start-up) and "Run directory"."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from hil.scenario import Scenario


def python_module(module: str) -> list[str]:
    """``python -m module`` with this interpreter (the venv's: the code under test)."""
    return [sys.executable, "-m", module]


# wall s the node waits for the next SYNC while the firmware holds for the bench's link (a lockstep
# hold lasts milliseconds, but a loaded machine can stall the three processes it involves for
# seconds; the node's default 5 s would take the firmware for gone and free-run the plant); the
# bench supervises the firmware process itself
HOLD_SYNC_WAIT = 120.0
# realtime: both processes under SCHED_FIFO at cyclictest's customary priority, the firmware and
# the plant on different cores where there are two (each refused step is reported, not fatal)
RT_PRIORITY = 80
FIRMWARE_CPU, PLANT_CPU = 1, 0


def realtime_options(scenario: Scenario, cpu: int) -> list[str]:
    """The realtime hardening options of either process (hil/bench/timing.py judges their figures)."""
    argv = ["--rt-priority", str(RT_PRIORITY), "--late-limit", f"{scenario.late_limit!r}"]
    if (os.cpu_count() or 1) >= 2:
        argv += ["--cpu", str(cpu)]
    return argv


def plant_command(scenario: Scenario, bus: str, out: Path, mode: str, epoch: float,
                  external: bool = False, boot_wait: float = 60.0, hold: bool = False, log_bus: bool = False) -> list[str]:
    """argv of the plant node; ``epoch``: the recordings' time origin (Unix s), ``boot_wait`` in wall s;
    ``hold``: the firmware holds in lockstep (--lockstep-hold): the node waits HOLD_SYNC_WAIT for SYNC;
    ``log_bus``: the node records DIR/bus.blf (a firmware that keeps no bus log: the C build)."""
    # boot_wait: the node waits for the firmware's first frame as long as the bench waits for the
    # node (--ready-timeout) and at least its own default: the firmware starts after the node
    argv = [*python_module("hil.plant.cli"), "node", "--plant", str(scenario.plant), "--bus", bus, "--mode", mode,
            "--scenario", str(scenario.path.resolve()), "--trace", str(out / "plant_trace.csv"),
            "--initial", scenario.initial, "--time-epoch", repr(epoch), "--boot-wait", f"{max(boot_wait, 60.0):g}"]
    if hold:
        argv += ["--lockstep-wait", f"{HOLD_SYNC_WAIT:g}", "--exit-after", f"{2 * HOLD_SYNC_WAIT:g}"]
    if mode == "realtime":
        argv += realtime_options(scenario, PLANT_CPU)
    if external:
        # a controller the bench did not start: scenario time starts at the first SYNC heard,
        # the node records the bus and leaves when the scenario's last row is written
        argv += ["--tick-origin", "first-sync", "--exit-at-end"]
    if external or log_bus:
        argv += ["--log", str(out / "bus.blf")]
    return argv


def firmware_command(scenario: Scenario, bus: str, out: Path, mode: str, speedup: float, params: Path,
                     mavlink: str, epoch: float, hold: bool = False, core: str = "python",
                     core_build: str = "double") -> list[str]:
    """argv of the firmware; ``speedup``: lockstep pace (x real time, 0 = as fast as possible);
    ``hold``: --lockstep-hold (the bench's link plays firmware-side events at their ticks); ``core``:
    --core (python or c, the control application); ``core_build``: --c-build of --core c (double or float32)."""
    # one tick more than the scenario: the plant writes the row of tick k when SYNC(k+1) comes
    return [*python_module("governor_fw.cli"), "run", "--bus", bus, "--mode", mode, "--speedup", f"{speedup:g}",
            "--period", f"{scenario.period:g}", "--ticks", str(scenario.ticks + 1),
            "--trace", str(out / "firmware_trace.csv"), "--log", str(out / "bus.blf"), "--params", str(params),
            "--mavlink", mavlink, "--time-epoch", repr(epoch)] + \
        (["--tlog", str(out / "telemetry.tlog")] if mavlink != "none" else []) + \
        (["--lockstep-hold"] if hold else []) + \
        (["--core", core] if core != "python" else []) + \
        (["--c-build", core_build] if core_build != "double" else []) + \
        (realtime_options(scenario, FIRMWARE_CPU) if mode == "realtime" else [])
