"""The `hil-plant node` command: its options, the NodeSettings record built once from them, and
``main`` (load and check the configuration, open the bus and files, run, summarise).

    hil-plant node --plant configs/plants/X.toml --bus SPEC [--scenario S.toml]
                   [--mode lockstep|realtime] [--period T] [--initial standstill|no_load|...]
                   [--trace plant_trace.csv] [--log bus_plant.blf] [--stats stats.json]
                   [--silent-firmware hold|close] [--silent-timeout S]
                   [--lockstep-wait S] [--exit-after S] [--free-run-speedup X]
                   [--transport-delay TICKS] [--seed N] [--pulse S]
                   [--sync-window PU] [--sync-dwell S] [--dbc configs/governor.dbc]
                   [--rx-spin N] [--rt-priority N] [--cpu N] [--late-limit S]

Realtime hardening and the node's SYNC timing (``--rt-priority``, ``--cpu``, ``--late-limit``):
hil/node/realtime.py. ``--mode`` must match the firmware's (it only changes how silence is judged: lockstep waits for
SYNC, realtime keeps the plant on the wall clock). ``--initial`` is the operating point given to
``plant.reset`` (the linear plant has no standstill: use ``operating_point`` or ``no_load``).
Bus specs, scenario files and the run directory: docs/DESIGN.md.

Exit status 0: the run ended (also on SIGTERM/SIGINT, after the trace and the log are flushed);
2: bad configuration (plant file, scenario, --dbc, --trace, --log, bus) or usage; 3: the
firmware is gone; 4: the plant left its model's domain (hil/node/supervise.py). A one-line JSON
summary of the counters goes to stderr at exit (and to ``--stats``).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import signal
import sys
import threading
import time
from pathlib import Path

import can
import cantools

from hil import bus_names, netns
from hil.node import realtime
from hil.node.cycle import PlantNode
from hil.node.frames import DEFAULT_DBC, FW_HEARTBEAT_NAME, NMT_BOOT, NMT_STOPPED, REQUIRED_SIGNALS, RPDO_NAMES, \
    SYNC_NAME
from hil.node.receive import SPIN_DEFAULT, SPIN_MIN, _Listener, _Receiver
from hil.node.supervise import EXIT_OK, supervise
from hil.node.unit_control import SYNC_DWELL, SYNC_WINDOW
from hil.scenario import ScenarioError, load_scenario

# bad configuration is bad input like a bad option: exit 2, as governor-fw and hil-bench (issue 17)
EXIT_USAGE, EXIT_CONFIG = 2, 2


class NodeConfigError(ValueError):
    """A node option, plant file or DBC that cannot be used."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="hil-plant node", description="The plant process: emulate the I/O boards on the CAN bus.",
                                epilog="exit status: 0 the run ended (also on SIGTERM / SIGINT); 2 bad configuration or "
                                       "usage; 3 the firmware is gone; 4 the plant left its model's domain")
    p.add_argument("--plant", required=True, help="plant file (configs/plants/*.toml)")
    p.add_argument("--bus", default=None,
                   help="socketcan:vcan0 | udp_multicast[:GROUP[:PORT]] | virtual[:CHANNEL] (default: "
                        "socketcan:vcan0 where it exists, else udp_multicast, which needs a private namespace)")
    p.add_argument("--scenario", help="scenario file: plant-side events, period, seed")
    p.add_argument("--dbc", default=None, help="CAN database (default configs/governor.dbc)")
    p.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                   help="must match the firmware's; it changes only how silence is judged: lockstep (default) waits "
                        "for SYNC, realtime keeps the plant on the wall clock")
    p.add_argument("--period", type=float, default=None, help="control period T, s (default: scenario's, else 0.02)")
    p.add_argument("--trace", help="per-tick plant trace CSV")
    p.add_argument("--log", help="bus log (python-can writer by extension: .blf, .asc, .log, .csv)")
    p.add_argument("--stats", help="write the counters as JSON here at exit")
    p.add_argument("--time-epoch", type=float, default=None, metavar="UNIX_S",
                   help="lockstep: time origin of the bus log, s since the Unix epoch (stamps = epoch + plant "
                        "time; default: wall time at start); realtime logs keep wall time")
    p.add_argument("--silent-firmware", choices=("hold", "close"), default="close",
                   help="safe reaction when the firmware falls silent (default close)")
    p.add_argument("--silent-timeout", type=float, default=0.5, help="s of plant time without outputs before the safe reaction")
    p.add_argument("--lockstep-wait", type=float, default=5.0, help="lockstep: wall s without SYNC before the firmware is declared gone")
    p.add_argument("--exit-after", type=float, default=None,
                   help="wall s without SYNC before the node exits with status 3 (default 10 in lockstep, 0 = never in realtime)")
    p.add_argument("--boot-wait", type=float, default=60.0,
                   help="lockstep: wall s from the node's start for the firmware's first frame before it exits with "
                        "status 3 (a slow machine takes tens of seconds to start a Python process)")
    p.add_argument("--free-run-speedup", type=float, default=1.0, help="pace of the plant clock while the firmware is gone (0 = as fast as possible)")
    p.add_argument("--transport-delay", type=int, default=0, help="output transport delay, ticks")
    p.add_argument("--seed", type=int, default=None,
                   help="run seed: fault-injection RNG and, when given, also the transducer noise "
                        "(default: fault RNG from the scenario's seed, noise from the plant file's [io] seed)")
    p.add_argument("--pulse", type=float, default=0.2, help="length of the LCU start/stop DI pulses, s")
    p.add_argument("--sync-window", type=float, default=SYNC_WINDOW,
                   help=f"synchronizer slip window |n - f_grid|, pu (default {SYNC_WINDOW})")
    p.add_argument("--sync-dwell", type=float, default=SYNC_DWELL,
                   help=f"time inside the window before the breaker closes, s (default {SYNC_DWELL})")
    p.add_argument("--rx-spin", type=int, default=None, metavar="N",
                   help=f"receive: after a frame, poll the bus up to N times without blocking (yielding the core "
                        f"between polls) before sleeping in it; the number adapts between {SPIN_MIN} and N, growing "
                        f"while the next frame comes during the spin, shrinking while it does not (a loaded "
                        f"machine); 0 = never spin, a plain receive loop (default {SPIN_DEFAULT} in lockstep, 0 in "
                        f"realtime); only wall time "
                        f"and CPU use change, never the frames or the trace")
    p.add_argument("--tick-origin", choices=("zero", "first-sync"), default="zero",
                   help="scenario time origin: zero = tick 0 (the bench started the firmware), first-sync = the "
                        "first SYNC heard (a controller that was already running)")
    p.add_argument("--exit-at-end", action="store_true",
                   help="exit as soon as the scenario's last trace row is written, even while SYNC goes on "
                        "(a controller the bench did not start)")
    p.add_argument("--rt-priority", type=int, default=0, metavar="N",
                   help="realtime: SCHED_FIFO at priority N (1..99; 0 = the normal scheduler, default); in "
                        "realtime also mlockall and the garbage collector frozen; a refused step is reported")
    p.add_argument("--cpu", type=int, default=None, metavar="N", help="realtime: pin the node to CPU N")
    p.add_argument("--late-limit", type=float, default=None, metavar="S",
                   help="realtime: a SYNC later than S wall s (against the run's best arrival) is a late "
                        "cycle (default T/2)")
    p.add_argument("--initial", default=None,
                   help="initial operating point passed to plant.reset: standstill, no_load, full_load, "
                        "operating_point (linear plants); default: the scenario's 'initial', else standstill")
    return p


@dataclasses.dataclass(frozen=True)
class NodeSettings:
    """What the node runs with: the options, checked, with the scenario's values where an option
    was not given (units as the options': s, pu, ticks)."""

    plant: str
    bus: str | None                 # None: the default bus (netns.default_bus_spec, when it opens)
    scenario: str | None
    dbc: str | None                 # None: configs/governor.dbc
    mode: str                       # lockstep | realtime
    period: float                   # s, control period T
    trace: str | None
    log: str | None
    stats: str | None
    time_epoch: float | None        # Unix s, lockstep bus-log origin (None: wall time at start)
    silent_firmware: str            # hold | close
    silent_timeout: float           # s of plant time
    lockstep_wait: float            # wall s
    exit_after: float               # wall s (0 = never)
    boot_wait: float                # wall s
    free_run_speedup: float
    transport_delay: int            # ticks
    seed: int                       # fault-injection RNG
    noise_seed: int | None          # transducer noise (None: the plant file's [io] seed)
    pulse: float                    # s
    sync_window: float              # pu
    sync_dwell: float               # s
    rx_spin: int                    # polls
    tick_origin: str                # zero | first-sync
    exit_at_end: bool
    initial: str                    # plant.reset operating point
    rt_priority: int = 0            # realtime: SCHED_FIFO priority (0: none)
    cpu: int | None = None          # realtime: CPU affinity
    late_limit: float = 0.0         # wall s: a later SYNC is a late cycle (0: T/2)

    @classmethod
    def from_args(cls, args: argparse.Namespace, scenario) -> "NodeSettings":
        """Check the parsed options against each other and the scenario (None: none); NodeConfigError
        names the option. The scenario's fault values are checked by hil/scenario.py (shared with
        the bench)."""
        period = args.period
        if period is None:
            period = scenario.period if scenario is not None else 0.02
        elif scenario is not None and abs(period - scenario.period) > 1e-12:
            raise NodeConfigError(f"--period {period} differs from the scenario's period {scenario.period} ({scenario.path})")
        if not (math.isfinite(period) and 0.001 <= period <= 0.1):
            raise NodeConfigError(f"--period: must be within 0.001..0.1 s, got {period}")
        for name in ("silent_timeout", "lockstep_wait", "free_run_speedup", "pulse", "sync_window", "sync_dwell"):
            v = getattr(args, name)
            if not (math.isfinite(v) and v >= 0):
                raise NodeConfigError(f"--{name.replace('_', '-')}: must be a finite number >= 0, got {v}")
        if args.mode != "realtime" and (args.rt_priority or args.cpu is not None):
            raise NodeConfigError("--rt-priority / --cpu: realtime only")
        if args.late_limit is not None and not (math.isfinite(args.late_limit) and args.late_limit > 0):
            raise NodeConfigError(f"--late-limit: must be a finite number > 0, got {args.late_limit}")
        rx_spin = args.rx_spin
        if rx_spin is None:      # the spin pays in lockstep; in realtime a frame is due once a period
            rx_spin = SPIN_DEFAULT if args.mode == "lockstep" else 0
        if not 0 <= rx_spin <= 1_000_000:
            raise NodeConfigError(f"--rx-spin: must be within 0..1000000 polls, got {rx_spin}")
        exit_after = args.exit_after
        if exit_after is None:
            exit_after = 10.0 if args.mode == "lockstep" else 0.0
        if not (math.isfinite(exit_after) and exit_after >= 0):
            raise NodeConfigError(f"--exit-after: must be >= 0, got {exit_after}")
        if not (math.isfinite(args.boot_wait) and args.boot_wait > 0):
            raise NodeConfigError(f"--boot-wait: must be > 0, got {args.boot_wait}")
        if not 0 <= args.transport_delay <= 10_000:
            raise NodeConfigError(f"--transport-delay: must be within 0..10000 ticks, got {args.transport_delay}")
        seed = args.seed
        if seed is None:
            seed = scenario.seed if scenario is not None else 0
        if seed < 0:
            raise NodeConfigError(f"--seed: must be >= 0, got {seed}")
        return cls(
            plant=args.plant, bus=args.bus, scenario=args.scenario, dbc=args.dbc, mode=args.mode, period=period,
            trace=args.trace, log=args.log, stats=args.stats, time_epoch=args.time_epoch,
            silent_firmware=args.silent_firmware, silent_timeout=args.silent_timeout,
            lockstep_wait=args.lockstep_wait, exit_after=exit_after, boot_wait=args.boot_wait,
            free_run_speedup=args.free_run_speedup, transport_delay=args.transport_delay,
            seed=seed, noise_seed=args.seed, pulse=args.pulse, sync_window=args.sync_window,
            sync_dwell=args.sync_dwell, rx_spin=rx_spin, tick_origin=args.tick_origin,
            exit_at_end=args.exit_at_end, rt_priority=args.rt_priority, cpu=args.cpu,
            late_limit=args.late_limit if args.late_limit is not None else 0.5 * period,
            initial=args.initial if args.initial is not None else (getattr(scenario, "initial", None) or "standstill"))


def _check_plant_events(scenario, plant) -> None:
    """Events the plant model cannot apply, refused before the bus opens."""
    if scenario is None or hasattr(plant, "set_static_head"):
        return
    for e in scenario.plant_events():
        if e.action == "static_head":
            raise NodeConfigError(f"{scenario.path}:{e.line}: static_head needs a nonlinear plant (the linear "
                                  f"model is linearized at its operating point; sweep its coefficients instead)")


def _load_dbc(path: Path | None):
    """The CAN database at ``path`` (None: configs/governor.dbc), checked for what the node uses."""
    if path is None:
        path, db = DEFAULT_DBC, bus_names.database()   # loaded once per process
    else:
        try:
            db = cantools.database.load_file(str(path))
        except (OSError, cantools.database.UnsupportedDatabaseFormatError, ValueError) as exc:
            raise NodeConfigError(f"{path}: cannot load the CAN database: {exc}") from exc
    for name, sigs in REQUIRED_SIGNALS.items():
        try:
            m = db.get_message_by_name(name)
        except KeyError:
            raise NodeConfigError(f"{path}: message {name} is missing") from None
        have = {s.name for s in m.signals}
        for s in sigs:
            if s not in have:
                raise NodeConfigError(f"{path}: message {name} has no signal {s}")
    return db


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        scenario = load_scenario(args.scenario) if args.scenario else None
        settings = NodeSettings.from_args(args, scenario)
        from hil.plant import load_plant
        plant = load_plant(Path(settings.plant))
        if settings.noise_seed is not None:
            plant.transducers.seed = settings.noise_seed   # used by every reset()
        plant.reset(settings.initial)   # refuse a bad operating point before the bus opens
        _check_plant_events(scenario, plant)
        if scenario is not None and Path(settings.plant).resolve() != scenario.plant:
            print(f"hil-plant node: warning: --plant {settings.plant} is not the scenario's plant {scenario.plant}",
                  file=sys.stderr)
        db = _load_dbc(Path(settings.dbc) if settings.dbc else None)
        bus_spec = settings.bus if settings.bus is not None else netns.default_bus_spec()
        netns.bus_kwargs(bus_spec)          # a bad spec is a configuration error
    except (ScenarioError, ValueError) as exc:
        print(f"hil-plant node: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    if netns.bus_namespace(bus_spec) is netns.BusNamespace.TO_MAKE:
        print("hil-plant node: udp_multicast is only used inside a private network namespace "
              "(run it with hil.netns / `ip netns exec`)", file=sys.stderr)
        return EXIT_CONFIG
    # receive acceptance filter: only what the node consumes (a kernel filter on SocketCAN,
    # python-can's software filter elsewhere, where it also drops our own echoed frames)
    consumed = [db.get_message_by_name(n).frame_id for n in (SYNC_NAME, *RPDO_NAMES, FW_HEARTBEAT_NAME)]
    try:
        bus = netns.open_bus(bus_spec, [{"can_id": i, "can_mask": 0x7FF, "extended": False} for i in consumed])
    except OSError as exc:
        print(f"hil-plant node: {exc}", file=sys.stderr)
        return EXIT_CONFIG

    trace_file = log_writer = None
    try:
        trace_file = open(settings.trace, "w", newline="", encoding="utf-8") if settings.trace else None
        log_writer = can.Logger(settings.log) if settings.log else None
    except (OSError, ValueError) as exc:
        # an unwritable --trace / --log path, or a --log suffix python-can cannot write
        what = "--trace" if trace_file is None and settings.trace else "--log"
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        print(f"hil-plant node: {what} {settings.trace if what == '--trace' else settings.log}: {why}"
              + (" (python-can writes .blf, .asc, .log, .csv, .mf4, .trc, .db)" if isinstance(exc, ValueError) else ""),
              file=sys.stderr)
        if trace_file is not None:
            trace_file.close()
        bus.shutdown()
        return EXIT_CONFIG
    node = PlantNode(settings, plant, plant.config, db, scenario, bus, log_writer, trace_file)
    stop = threading.Event()

    def _on_signal(signum, frame):
        stop.set()

    signal.signal(signal.SIGTERM, _on_signal)
    signal.signal(signal.SIGINT, _on_signal)
    hardening = None
    if settings.mode == "realtime":   # before the receive thread starts (it inherits the policy)
        hardening = realtime.harden(settings.rt_priority, settings.cpu)
        print("hil-plant node: realtime: " + "; ".join(f"{k} {v}" for k, v in hardening.items()),
              file=sys.stderr, flush=True)
    listener = _Listener(node)
    status = EXIT_OK
    notifier = None
    try:
        with node.lock:
            node.send_heartbeat(NMT_BOOT)
        notifier = _Receiver(bus, listener, settings.rx_spin, node, timeout=0.05)
        status = supervise(node, settings, stop)
    finally:
        if notifier is not None:
            notifier.stop(timeout=1.0)
        with node.lock:
            node.finish()
            try:
                node.send_heartbeat(NMT_STOPPED)
            except Exception:
                pass
        bus.shutdown()
        if log_writer is not None:
            log_writer.stop()
        if trace_file is not None:
            trace_file.close()
        summary = {"exit": status, "last_tick": node.k, **node.counters.as_dict()}
        summary["cpu_s"] = round(time.process_time(), 3)
        if node.timing is not None:
            summary["timing"] = node.timing.record(node.counters.sync_missed, hardening)
        if node.first_sync_wall is not None:
            # wall s from the first to the last SYNC: lockstep throughput for the benchmarks
            summary["sync_wall_span"] = node.last_sync_wall - node.first_sync_wall
        print("hil-plant node: " + json.dumps(summary), file=sys.stderr)
        if settings.stats:
            Path(settings.stats).write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    return status
