"""`hil-bench run SCENARIO.toml --out DIR`: the command of one bench run -- its options, the checks
made before any process starts or anything is written (a bad input: one line, exit 2), the
namespace switch for udp_multicast (an unprivileged user namespace, else ip netns), then the run
itself (hil/bench/session.py), run.json and the verdict (hil/bench/report.py).

Exit status: 0 pass, 1 fail, 2 error or invalid (the bench could not keep time; a run that errors still writes DIR with what was recorded
and metrics.json "verdict": "error" with the reason). DESIGN.md "Run directory" and "CAN bus"
(bus specs, the private namespace of a udp_multicast run).
"""
from __future__ import annotations

import argparse
import contextlib
import datetime as dt
import os
import signal
import sys
import threading
import time
from pathlib import Path

from hil import netns
from hil.bench import audit, c_firmware, files
from hil.bench import report as R
from hil.bench.errors import Interrupted, RunError
from hil.bench.inputs import check_inputs, save_scenario_copy
from hil.bench.mavlink_wiring import LIVE_GCS, resolve_gcs
from hil.bench.outdir import prepare_out
from hil.bench.ready import READY_TIMEOUT
from hil.bench.recording import merge_traces
from hil.bench.run_record import RunRecord, versions
from hil.bench.trace_columns import check_signals, firmware_trace_reads
from hil.bench.tracefile import TraceFileError
from hil.scenario import Scenario, ScenarioError

# names importers of the single-file run.py still take from here (hil/bench/sweep/check.py,
# tests/test_loop_socketcan.py, tests/test_mavlink_flood.py); their homes are the modules above

FIRMWARES = ("python", "c", "external")   # --firmware: who runs the governor
CORES = ("python", "c")                # --core: the control application of `governor-fw run`
CORE_BUILDS = ("double", "float32")     # --c-build: the arithmetic of --core c (governor_fw/core_c/library.py)


def _interrupt(signum, frame) -> None:
    # once: a second Ctrl-C must not cut the clean-up (processes, relay, namespace) short
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Interrupted(f"interrupted by {signal.Signals(signum).name}")


def check_bus(bus: str, firmware: str) -> str:
    """The bus of a bench run; ValueError for one the bench cannot use (bad spec, the
    in-process virtual bus, udp_multicast with a controller outside the run's namespace)."""
    kind = netns.parse_bus_spec(bus)["interface"]
    if kind == "virtual":
        raise ValueError(f"{bus!r}: the virtual bus lives inside one process; the bench runs the plant and "
                         "the firmware as two (use udp_multicast or socketcan)")
    if firmware == "external" and kind == "udp_multicast":
        raise ValueError(f"{bus!r}: an external controller cannot join the run's private namespace; use the "
                         "bus it is on (socketcan:can0, socketcan:vcan0, pcan:..., ...)")
    return bus


def _merge(scenario: Scenario, out: Path, record: RunRecord) -> None:
    """DIR/trace.csv; the merge's notes go to the run record."""
    notes = merge_traces(scenario, out)
    if notes:
        record.add_notes(notes)


def run(scenario_path: Path, out: Path, bus: str | None, mode: str, speedup: float | None, force: bool,
        gcs: list[str] | None = None, bench_port: int = 0, ready_timeout: float = READY_TIMEOUT,
        firmware: str = "python", wall_budget: float | None = None, argv: list[str] | None = None,
        core: str = "python", core_build: str = "double") -> int:
    """One bench run (module doc). ``argv``: this command's own arguments, so that a run on
    udp_multicast without root can start itself again inside an unprivileged user namespace."""
    out = out.resolve()  # the processes run with the run directory as their working directory
    try:
        scenario, criteria = R.load_checked(scenario_path)
        check_signals(scenario, criteria, R.param_values(scenario))
    except ScenarioError as exc:
        print(f"hil-bench run: {exc}", file=sys.stderr)
        return 2
    try:       # every input before anything is written: a plant file the node would refuse, a
        check_inputs(scenario)   # parameter file that is not text, a system file named as either
    except (files.RunFileError, ValueError) as exc:
        print(f"hil-bench run: {exc}", file=sys.stderr)
        return 2
    if firmware not in FIRMWARES:
        print(f"hil-bench run: --firmware {firmware!r}: expected one of {', '.join(FIRMWARES)}", file=sys.stderr)
        return 2
    if core not in CORES:
        print(f"hil-bench run: --core {core!r}: expected one of {', '.join(CORES)}", file=sys.stderr)
        return 2
    if core_build not in CORE_BUILDS:
        print(f"hil-bench run: --c-build {core_build!r}: expected one of {', '.join(CORE_BUILDS)}", file=sys.stderr)
        return 2
    if core_build != "double" and core != "c":
        print(f"hil-bench run: --c-build {core_build}: only with --core c", file=sys.stderr)
        return 2
    if core != "python" and firmware != "python":
        print(f"hil-bench run: --core {core}: only with --firmware python (the bench starts `governor-fw run "
              f"--core {core}`); --firmware {firmware} is not started by the bench's firmware command", file=sys.stderr)
        return 2
    try:
        bus = check_bus(bus or netns.default_bus_spec(), firmware)
    except ValueError as exc:
        print(f"hil-bench run: --bus: {exc}", file=sys.stderr)
        return 2
    c_build, unjudged = None, []
    if firmware == "c":
        try:   # what the C build cannot take, and the program itself (hil/bench/c_firmware.py)
            c_firmware.check_scenario(scenario)
            c_firmware.check_run(gcs, netns.parse_bus_spec(bus)["interface"])
            c_build = c_firmware.program()
        except c_firmware.CFirmwareError as exc:
            print(f"hil-bench run: {exc}", file=sys.stderr)
            return 2
        gcs = ["none"]   # no MAVLink: no live ground station by default either
        unjudged = firmware_trace_reads(scenario, criteria, R.param_values(scenario))
        for line in unjudged:
            print(f"hil-bench run: note: {line}", file=sys.stderr)
    try:
        gcs = resolve_gcs(gcs, mode)
    except ValueError as exc:
        print(f"hil-bench run: --gcs: {exc}", file=sys.stderr)
        return 2
    where = netns.bus_namespace(bus)
    if where is netns.BusNamespace.HOST:
        try:       # a bus the bench cannot open: one line and exit 2, before any file is written
            netns.open_bus(bus, []).shutdown()
        except OSError as exc:
            print(f"hil-bench run: --bus: {exc}", file=sys.stderr)
            return 2
    elif where is netns.BusNamespace.TO_MAKE:
        # realtime as root: ip netns, where SCHED_FIFO and mlockall are allowed (an unprivileged
        # user namespace refuses both: the run would only report them refused)
        rt_root = mode == "realtime" and os.geteuid() == 0
        if argv is not None and os.environ.get(netns.USERNS_ENV) != "root" and not rt_root \
                and netns.userns_available():
            print("hil-bench run: private network namespace: unprivileged user namespace "
                  "(unshare --user --map-root-user --net)", file=sys.stderr, flush=True)
            sockets = netns.host_udp_sockets(gcs)   # live ground stations stay on the host loopback
            return netns.run_in_user_namespace([sys.executable, "-m", "hil.bench.run", *argv, "--bus", bus], sockets)
        print("hil-bench run: private network namespace: ip netns (root)", file=sys.stderr, flush=True)
    try:
        prepare_out(out, force, tuple(p for p in (scenario.path, scenario.plant, scenario.params) if p is not None))
    except FileExistsError as exc:
        print(f"hil-bench run: {exc}", file=sys.stderr)
        return 2
    if speedup is None:
        speedup = scenario.speedup
    try:
        save_scenario_copy(scenario, out)
    except OSError as exc:
        print(f"hil-bench run: cannot copy the run's inputs into {out}: {exc}", file=sys.stderr)
        return 2
    record = RunRecord(scenario=str(scenario.path),
                       started=dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
                       argv=sys.argv, bus=bus, mode=mode, speedup=speedup, firmware=firmware, core=core,
                       time_epoch=round(time.time(), 6), versions=versions(),
                       core_build=core_build if core == "c" else None,
                       firmware_build=c_firmware.identity(c_build) if c_build is not None else None)
    if unjudged:
        record.add_notes(unjudged)
    from hil.bench.session import execute   # the run's processes and links: not needed for the checks above
    try:
        execute(scenario, out, bus, where, mode, speedup, record, gcs=gcs, bench_port=bench_port,
                ready_timeout=ready_timeout, firmware=firmware, wall_budget=wall_budget, core=core, c_build=c_build,
                core_build=core_build)
        _merge(scenario, out, record)
    except (RunError, TraceFileError, OSError) as exc:
        record.error = str(exc)
        with contextlib.suppress(RunError, TraceFileError, OSError):
            if not (out / "trace.csv").exists():
                _merge(scenario, out, record)  # keep what was recorded
    try:
        info = record.as_json()
        R.write_json(out / "run.json", info)
        result = R.judge_dir(out, info)
    except OSError as exc:   # e.g. a full disk: what was written stays, each file whole or absent
        kept = sorted(p.name for p in out.iterdir()) if out.is_dir() else []
        print(f"hil-bench run: verdict: ERROR: cannot write the run's results in {out}: {exc.strerror or exc}; "
              f"kept: {', '.join(kept) or 'nothing'}", file=sys.stderr)
        return 2
    for line in R.summary_lines(result):
        print(line)
    modified = audit.verdict_words(info)
    if modified:
        print(modified)
    print(f"report: {out / 'report.md'}")
    return R.EXIT[result["verdict"]]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hil-bench run", description="run one scenario: plant and firmware processes, record, judge, report",
                                 epilog="exit status: 0 pass, 1 fail, 2 error (bad input: one line naming the file and line, nothing started; a run that could not be judged) or invalid (the bench could not keep time: hil/bench/timing.py)")
    ap.add_argument("scenario", type=Path, help="scenario file (configs/scenarios/*.toml)")
    ap.add_argument("--out", type=Path, required=True, help="run directory to create")
    ap.add_argument("--bus", default=None,
                    help="INTERFACE:CHANNEL[,key=value...] for any python-can interface (socketcan:vcan0, "
                         "socketcan:can0, pcan:PCAN_USBBUS1,bitrate=500000, kvaser:0, ...) | udp_multicast"
                         "[:GROUP[:PORT]] (default: socketcan:vcan0 where it exists, else udp_multicast in a "
                         "private network namespace)")
    ap.add_argument("--firmware", choices=FIRMWARES, default="python",
                    help="python: the bench starts `governor-fw run`; c: the C build `governor-fw-c` (make "
                         "governor-fw-c; SocketCAN only, no MAVLink: a scenario with firmware-side events is refused, "
                         "no firmware_trace.csv, the plant node records bus.blf); external: a governor controller "
                         "already on the bus (the bench starts only the plant, waits for the controller's heartbeat "
                         "0x701; firmware-side events go to its MAVLink endpoint, the first --gcs URL)")
    ap.add_argument("--core", choices=CORES, default="python",
                    help="the firmware's control application: python (default) or c, the C port of governor_fw/c/ "
                         "(`governor-fw run --core c`: the same super-loop, bus, trace and link, the C code each tick)")
    ap.add_argument("--c-build", choices=CORE_BUILDS, default="double",
                    help="--core c: the C firmware's arithmetic, double (default, bit-identical with the Python) or "
                         "float32 (`governor-fw run --c-build float32`)")
    ap.add_argument("--wall-timeout", type=float, default=None, metavar="S",
                    help="wall s the run may take before it is stopped with verdict error (default: from the "
                         "scenario, for lockstep at >= 100 ticks/s; raise it on a slow machine)")
    ap.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                    help="lockstep: the firmware ticks when the plant has answered (repeatable; default); realtime: "
                         "both processes on wall time")
    ap.add_argument("--speedup", type=float, default=None, help="pace lockstep at N x real time (0 = as fast as possible; default: the scenario's)")
    ap.add_argument("--force", action="store_true", help="replace an existing run directory")
    ap.add_argument("--gcs", action="append", metavar="URL",
                    help="live ground station on the host loopback, repeatable: udpout:127.0.0.1:PORT (a GCS listens "
                         "there, e.g. MAVProxy --master=udpin:127.0.0.1:PORT) or udpin:127.0.0.1:PORT; 'none' = none "
                         f"(default: {LIVE_GCS} in realtime, none in lockstep)")
    ap.add_argument("--bench-port", type=int, default=0,
                    help="host port of the bench's own ground link (udpin; default 0 = a free port)")
    ap.add_argument("--ready-timeout", type=float, default=READY_TIMEOUT,
                    help="wall s to wait for the plant node's heartbeat before starting the firmware (error after)")
    argv = list(sys.argv[1:] if argv is None else argv)
    args = ap.parse_args(argv)
    if args.speedup is not None and args.speedup < 0:
        ap.error("--speedup must be >= 0")
    if not 0 <= args.bench_port < 65536:
        ap.error("--bench-port must be 0..65535")
    if args.ready_timeout <= 0:
        ap.error("--ready-timeout must be > 0")
    if args.wall_timeout is not None and not args.wall_timeout > 0:
        ap.error("--wall-timeout must be > 0")
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    if threading.current_thread() is threading.main_thread():
        for sig in previous:
            signal.signal(sig, _interrupt)
    try:
        return run(args.scenario, args.out, args.bus, args.mode, args.speedup, args.force, args.gcs, args.bench_port,
                   args.ready_timeout, args.firmware, args.wall_timeout, argv, args.core, args.c_build)
    finally:
        if threading.current_thread() is threading.main_thread():
            for sig, handler in previous.items():
                signal.signal(sig, handler)


if __name__ == "__main__":
    sys.exit(main())
