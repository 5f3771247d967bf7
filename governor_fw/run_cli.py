"""`governor-fw run`: the command line that boots the firmware image (governor_fw/app.py) on a
bus, with its parameter store, control law, trace, bus log and MAVLink link; prints the run's
summary lines on stderr. What the loop does each tick: docs/DESIGN.md "Firmware application"."""
from __future__ import annotations

import argparse
import json
import math
import signal
import sys

from governor_fw.app import Firmware
from governor_fw.control import codes
from governor_fw.control.governor import GovernorConfig, GovernorLaw
from governor_fw.hal import codec
from governor_fw.hal import faults as F
from governor_fw.hal.busspec import BusOpenError, BusSpecError, default_bus_spec, open_bus
from governor_fw.hal.input_wait import ReceiveMode
from governor_fw.kernel import LOCKSTEP, MODE_NAMES, REALTIME, SoftTimer, realtime
from governor_fw.settings import LOCKSTEP_PLANT_TIMEOUT, RX_SPIN, build_settings
from governor_fw.telemetry.interface import NullLink

BOOT_WAIT = 60.0               # s of wall time: default --boot-wait (a slow VM needs ~20 s to start a node)

USAGE = """Boot the governor firmware image on a CAN bus and run its control loop.

    governor-fw run --bus SPEC [--params FILE.parm] [--eeprom FILE]
                    [--mode lockstep|realtime] [--speedup N] [--period 0.02]
                    [--ticks N | --duration S] [--trace firmware_trace.csv]
                    [--log bus.blf] [--mavlink URL|none] [--lockstep-hold]

Lockstep (default): one tick per complete input set of the I/O node, bit-for-bit
repeatable; realtime: one tick per period T of wall time. The super-loop, its faults
and safe actions are described in docs/DESIGN.md, "Firmware application"."""


def _positive(text: str) -> float:
    v = float(text)
    if not (math.isfinite(v) and v > 0.0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return v


def _nonneg(text: str) -> float:
    v = float(text)
    if not (math.isfinite(v) and v >= 0.0):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return v


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="governor-fw run", description=USAGE,
                                 epilog="exit status: 0 the run ended (its ticks ran, or SIGTERM / SIGINT); 2 bad "
                                        "input (option, bus, parameter or EEPROM file), nothing run",
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bus", default=None,
                    help="socketcan:IFACE | udp_multicast[:GROUP[:PORT]] | virtual[:CHANNEL] "
                         "(default: socketcan:vcan0 where it exists, else udp_multicast, "
                         "which needs a private network namespace)")
    ap.add_argument("--params", "--defaults", dest="params", metavar="FILE.parm",
                    help="parameter defaults file (applies to values never saved in the EEPROM)")
    ap.add_argument("--eeprom", metavar="FILE", help="EEPROM image file (emulated non-volatile storage)")
    ap.add_argument("--mode", choices=sorted(MODE_NAMES), default="lockstep",
                    help="lockstep: one tick per plant answer, as fast as allowed (repeatable); realtime: the PIT "
                         "ticks on wall time (default lockstep)")
    ap.add_argument("--speedup", type=_nonneg, default=0.0,
                    help="lockstep pacing relative to real time (0 = as fast as the plant answers; "
                         "ignored in realtime, where T is wall time)")
    ap.add_argument("--period", type=_positive, default=0.02, help="control period T, s")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--ticks", type=int, help="number of ticks to run")
    g.add_argument("--duration", type=_nonneg, help="simulated duration, s")
    ap.add_argument("--trace", metavar="CSV", help="firmware trace (one row per tick)")
    ap.add_argument("--log", metavar="FILE", help="bus log (python-can writer by suffix: .blf, .asc, .log, .csv)")
    ap.add_argument("--mavlink", default="udpout:127.0.0.1:14550", metavar="URL|none",
                    help="MAVLink endpoint (default udpout:127.0.0.1:14550, the ground-station port; none = no link)")
    ap.add_argument("--tlog", metavar="FILE", help="MAVLink telemetry log (.tlog, firmware time stamps)")
    ap.add_argument("--time-epoch", type=_nonneg, default=None, metavar="UNIX_S",
                    help="time origin of the bus log and the tlog, s since the Unix epoch (default: wall time "
                         "at boot); in lockstep both are stamped epoch + simulated time, in realtime the bus "
                         "log keeps wall time")
    ap.add_argument("--mavlink-key", metavar="FILE", help="MAVLink 2 signing key (32 raw bytes or 64 hex digits)")
    ap.add_argument("--plant-timeout", type=_positive, default=None,
                    help=f"lockstep: wall s without any frame from the I/O node before PLANT_LOST "
                         f"(default {LOCKSTEP_PLANT_TIMEOUT:g}; realtime uses the parameter PEER_HB_MS)")
    ap.add_argument("--boot-wait", type=_nonneg, default=BOOT_WAIT, metavar="S",
                    help=f"wall s to wait at boot for the I/O node's heartbeat before SYNC(0), sending "
                         f"pre-operational heartbeats meanwhile (default {BOOT_WAIT:g}; 0 = start at once). "
                         f"A kernel CAN bus drops frames sent before the peer's socket is bound")
    ap.add_argument("--rx-thread", action="store_true",
                    help="lockstep: receive in a Notifier thread (the receive ISR of realtime) instead of "
                         "polling the controller from the super-loop while it waits (default, faster)")
    ap.add_argument("--rx-spin", type=int, default=None, metavar="N",
                    help=f"lockstep polled receive: poll the controller up to N times without blocking "
                         f"(yielding the core between polls) before sleeping in it; the number adapts between "
                         f"2 and N, growing while the plant's answers come during the spin, shrinking while "
                         f"they do not (a loaded machine); 0 = never spin (default {RX_SPIN}). Only wall time "
                         f"and CPU use change, never the frames or the trace")
    ap.add_argument("--lockstep-hold", action="store_true",
                    help="lockstep: hold before tick 0, and before every tick a ground station names with "
                         "MAV_CMD_DO_PAUSE_CONTINUE, servicing only MAVLink until it releases the hold: what it "
                         "sends meanwhile reaches exactly that tick (docs/MAVLINK.md, \"Lockstep hold\")")
    ap.add_argument("--watchdog", type=_positive, default=None,
                    help="control task / super-loop watchdog timeout, wall s (default 0.5)")
    ap.add_argument("--rt-priority", type=int, default=0, metavar="N",
                    help="realtime: run under SCHED_FIFO at priority N (1..99; 0 = the normal scheduler, "
                         "default). With it, and always in realtime: mlockall and the garbage collector "
                         "frozen after boot; a step the system refuses is reported, not fatal")
    ap.add_argument("--cpu", type=int, default=None, metavar="N",
                    help="realtime: pin the process to CPU N (firmware and plant on different cores)")
    ap.add_argument("--late-limit", type=_positive, default=None, metavar="S",
                    help="realtime: a tick that wakes up later than S wall s counts as a late cycle "
                         "(default T/2)")
    ap.add_argument("--core", choices=("python", "c"), default="python",
                    help="the control application that runs each tick: python (governor_fw/, default) or c "
                         "(the C port, governor_fw/c/, built with the system compiler on first use and called "
                         "through ctypes; the super-loop, bus, trace and link stay Python)")
    ap.add_argument("--c-build", choices=("double", "float32"), default="double",
                    help="--core c: the C firmware's arithmetic: double (default, bit-identical with the Python) or "
                         "float32 (the GFW_FLOAT32 build for single-precision FPUs; governor_fw/c/PORTING.md)")
    return ap


def _load_store(args):
    """Parameter store (EEPROM + defaults file); ValueError names the file."""
    from governor_fw.params import ParamStore
    return ParamStore.boot(args.eeprom, args.params)


def build_config(store, period: float) -> GovernorConfig:
    """GovernorConfig from the parameter table, by the parameter store's boot rule
    (governor_fw.params.boot_config): EEPROM values the law refuses at this period boot on
    their defaults with FAULT_EEPROM_INVALID (reported as PARAMS_FAULT, messages on stderr);
    refused defaults are a ValueError naming the defaults file."""
    if store is None:
        return GovernorConfig(period=period).validate()
    from governor_fw.params import boot_config
    config, _faults, messages = boot_config(store, period)
    for m in messages:
        print(f"governor-fw run: {m}", file=sys.stderr)
    return config


def open_link(args, store, firmware: Firmware):
    """The MAVLink endpoint for ``--mavlink URL`` (None for 'none')."""
    if args.mavlink == "none":
        return None
    from governor_fw.telemetry import link as tlink
    # the receive work of one pass is bounded in wall time by a kernel timer (and in packets)
    budget = SoftTimer(firmware.clock, tlink.RX_BUDGET_S)
    return tlink.open_link(args.mavlink, store=store, mailbox=firmware.mailbox,
                           tlog_path=args.tlog, key_path=args.mavlink_key, tlog_epoch=args.time_epoch,
                           budget=budget, hold=firmware.hold)


LAW_FAULT_NAMES = {bit: name.lower() for bit, name in codes.FAULT_NAMES.items()}
ALARM_WORDS = (("faults", F.describe),
               ("law_faults", lambda m: "|".join(n for b, n in LAW_FAULT_NAMES.items() if m & b)))


def alarm_list(fw: Firmware) -> list[dict]:
    """Every alarm raised and cleared in the run (kernel/alarms.py), with its simulated and wall time."""
    out = []
    for k, wall, word, raised, cleared in fw.alarms.entries():
        name, describe = ALARM_WORDS[word]
        entry = {"k": k, "t": round(fw.clock.time_of(k), 6), "wall_s": round(wall, 6), "word": name}
        if raised:
            entry["raised"] = describe(raised)
        if cleared:
            entry["cleared"] = describe(cleared)
        out.append(entry)
    return out


def timing_record(fw: Firmware, settings) -> dict:
    """What the bench copies into run.json "timing.firmware": wake-up lateness, missed and late
    cycles (realtime), the hardening report, every alarm."""
    st = fw.pit.stats.summary()
    rec: dict = {"mode": "realtime" if settings.mode == REALTIME else "lockstep", "ticks": fw.ticks_run}
    if settings.mode == REALTIME:
        rec.update({"lateness_p50_us": round(st.get("jitter_p50", 0.0) * 1e6, 1),
                    "lateness_p99_us": round(st.get("jitter_p99", 0.0) * 1e6, 1),
                    "lateness_max_us": round(st["jitter_max"] * 1e6, 1),
                    "late_limit_us": round(fw.pit.late_limit * 1e6, 1),
                    "missed_cycles": st["missed_cycles"], "late_cycles": st["late_cycles"],
                    "overruns": st["overruns"], "exec_max_us": round(st["exec_max"] * 1e6, 1),
                    "realtime": dict(fw.realtime), "gc_objects_at_exit": realtime.gc_objects()})
    if fw.writer is not None:
        w = fw.writer
        rec["background_writer"] = {"written": w.written, "errors": w.errors, "max_backlog": w.max_backlog}
        if w.last_error is not None:
            rec["background_writer"]["last_error"] = str(w.last_error)
    rec["watchdog_trips"] = fw.watchdog.trips
    rec["alarms"] = alarm_list(fw)
    if fw.alarms.not_kept:
        rec["alarms_not_kept"] = fw.alarms.not_kept
    return rec


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.c_build != "double" and args.core != "c":
        print(f"governor-fw run: --c-build {args.c_build}: only with --core c", file=sys.stderr)
        return 2
    hardening = None
    if args.mode == "realtime":
        # before any thread starts (the receive ISR and the watchdog inherit the policy)
        hardening = realtime.harden(args.rt_priority, args.cpu)
        print(f"governor-fw run: realtime: {realtime.summary(hardening)}", file=sys.stderr, flush=True)
    elif args.rt_priority or args.cpu is not None:
        print("governor-fw run: --rt-priority / --cpu: realtime only (lockstep keeps no wall-clock period)",
              file=sys.stderr)
        return 2
    try:
        store = _load_store(args)
        settings = build_settings(args, store)
        config = build_config(store, args.period)
        settings.blade_used = config.cam is not None
        law = GovernorLaw(config) if args.core == "python" else None
    except (ValueError, OSError) as exc:
        print(f"governor-fw run: {exc}", file=sys.stderr)
        return 2
    try:
        if args.bus is None:
            args.bus = default_bus_spec()
        bus = open_bus(args.bus, list(codec.FW_RX_FILTERS))
    except (BusSpecError, BusOpenError) as exc:
        print(f"governor-fw run: {exc}", file=sys.stderr)
        return 2
    try:
        polled = settings.mode == LOCKSTEP and not args.rx_thread
        receive = ReceiveMode.POLLED if polled else ReceiveMode.THREADED_ISR
        if args.core == "c":
            from governor_fw.core_c.firmware import CoreCFirmware
            fw = CoreCFirmware(settings, bus, config, trace=args.trace, log_path=args.log, store=store,
                               receive=receive, c_build=args.c_build)
        else:
            fw = Firmware(settings, bus, law, trace=args.trace, log_path=args.log, store=store, receive=receive)
    except (ValueError, OSError, RuntimeError) as exc:
        bus.shutdown()
        print(f"governor-fw run: {exc}", file=sys.stderr)
        return 2
    if hardening is not None:
        fw.realtime.update(hardening)
    if args.core == "c":
        print(f"governor-fw run: control application: C ({fw.library_name})", file=sys.stderr, flush=True)
    if args.time_epoch is None:
        args.time_epoch = fw.clock.wall_epoch()
    if settings.mode == LOCKSTEP:
        fw.clock.log_epoch = args.time_epoch
    try:
        fw.link = open_link(args, store, fw) or NullLink()
    except (ValueError, OSError) as exc:
        fw.shutdown()
        print(f"governor-fw run: {exc}", file=sys.stderr)
        return 2

    def _on_signal(signum, frame):
        fw.stop()

    old = {sig: signal.signal(sig, _on_signal) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        fw.boot()
        if fw.peer_heard_at_boot is False:
            print(f"governor-fw run: no I/O node heartbeat within --boot-wait {settings.boot_wait:g} s; "
                  "starting anyway", file=sys.stderr)
        rc = fw.run()
    finally:
        fw.shutdown()
        for sig, h in old.items():
            signal.signal(sig, h)
    st = fw.pit.stats.summary()
    c = fw.can
    msg = (f"governor-fw run: {fw.ticks_run} ticks, faults 0x{fw.faults:08x} ({F.describe(fw.faults)}), "
           f"rx {c.rx_frames} tx {c.tx_frames} own-echo dropped {c.rx_own} unknown {c.rx_unknown} "
           f"rx errors {c.rx_errors} bus conflicts {c.rx_conflict}")
    if settings.mode == REALTIME:
        msg += (f", jitter p50 {st.get('jitter_p50', 0) * 1e6:.0f} us p99 {st.get('jitter_p99', 0) * 1e6:.0f} us"
                f" max {st['jitter_max'] * 1e6:.0f} us, missed {st['missed_cycles']}, overruns {st['overruns']}")
    print(msg, file=sys.stderr)
    timing = timing_record(fw, settings)
    for a in timing["alarms"]:
        what = "; ".join(f"{key} {a[key]}" for key in ("raised", "cleared") if key in a)
        print(f"governor-fw run: alarm {a['word']} {what} at t = {a['t']:g} s (wall {a['wall_s']:.3f} s)",
              file=sys.stderr)
    if settings.mode == REALTIME:
        print(f"governor-fw run: realtime: {realtime.summary(fw.realtime)}", file=sys.stderr)
    print(f"governor-fw run: timing {json.dumps(timing)}", file=sys.stderr)
    summary = fw.link.summary()
    if summary:
        print(f"governor-fw run: {summary}", file=sys.stderr)
    return rc


if __name__ == "__main__":
    sys.exit(main())
