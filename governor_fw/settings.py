"""FirmwareSettings: everything the firmware image needs besides the law's configuration,
from the command line (``governor-fw run``) and the parameter table's ``hal`` and ``kernel``
entries (through params/mapping.py ``settings()``; the defaults are the table's)."""
from __future__ import annotations

import math

from governor_fw.kernel import LOCKSTEP, MODE_NAMES, REALTIME, SPIN_TAIL_S
from governor_fw.params.mapping import settings as param_settings

RX_SPIN = 100   # polls at most before the polled receive blocks (--rx-spin; hal/can_controller.py poll)

LOCKSTEP_PLANT_TIMEOUT = 5.0   # s of wall time: default --plant-timeout in lockstep
AI_CHANNELS = ("gate", "blade", "power", "head")   # A/D inputs with a span (AI_*_4MA / AI_*_20MA)
AO_CHANNELS = ("gate", "blade")                    # D/A outputs with a span (AO_*_4MA / AO_*_20MA)


def _span(values: dict, prefix: str, source: str) -> tuple[float, float]:
    """(value at 4 mA, value at 20 mA) of the parameters ``prefix``_4MA / _20MA, pu."""
    lo = values[f"{prefix.lower()}_4ma"]
    hi = values[f"{prefix.lower()}_20ma"]
    if not (math.isfinite(lo) and math.isfinite(hi) and hi != lo):
        raise ValueError(f"{prefix}_4MA / {prefix}_20MA ({source}): the 4 mA and 20 mA values must be finite "
                         f"and differ, got {lo!r} and {hi!r}")
    return float(lo), float(hi)


class FirmwareSettings:
    """Everything the firmware needs besides the law configuration.

    Units: s unless named otherwise; spans in pu at 4 mA / 20 mA."""

    __slots__ = ("period", "mode", "speedup", "ticks", "input_window",
                 "plant_timeout", "heartbeat_timeout", "heartbeat_period", "watchdog_timeout",
                 "input_miss_time", "tx_depth", "ai_spans", "ao_spans", "fcap_clock_hz", "rated_hz",
                 "blade_used", "rx_spin", "boot_wait", "lockstep_hold", "spin_tail", "late_limit", "freeze_gc")

    def __init__(self, period: float = 0.02, mode: int = LOCKSTEP, speedup: float = 0.0,
                 ticks: int | None = None) -> None:
        self.period = period
        self.mode = mode
        self.speedup = speedup
        self.ticks = ticks                 # None: run until stopped
        # no frame at all from the I/O node for this long -> PLANT_LOST (realtime: PEER_HB_MS;
        # lockstep: a long silence, the only wall-clock limit on the wait for the plant)
        self.plant_timeout = LOCKSTEP_PLANT_TIMEOUT
        self.heartbeat_timeout = self.plant_timeout   # I/O node heartbeat consumer time (after a first one)
        self.heartbeat_period = 0.1        # our heartbeat, simulated s
        self.watchdog_timeout = 0.5        # control task budget, wall s
        self.tx_depth = 16
        self.blade_used = False            # Kaplan: runner-blade feedback supervised
        # polled receive: recv(0) polls before poll() blocks (CanController.poll_spin, --rx-spin)
        self.rx_spin = RX_SPIN
        # boot: wall s to wait for the I/O node's heartbeat before SYNC(0) (0 = start at once);
        # pre-operational heartbeats go out meanwhile, like a CANopen master's boot-up
        self.boot_wait = 0.0
        # lockstep: hold before tick 0 and wherever the ground station asks (kernel/hold.py)
        self.lockstep_hold = False
        # realtime: busy-wait this long before each deadline (kernel SPIN_TAIL_S from the command
        # line), a wake-up later than late_limit is a late cycle (None: T / 2), the collector frozen
        self.spin_tail = 0.0
        self.late_limit: float | None = None
        self.freeze_gc = False
        self.input_window = 0.0            # realtime input window (IN_WINDOW_MS), clamped to T/2
        self.input_miss_time = 0.0         # IN_MISS_S, simulated s
        self.ai_spans = {}
        self.ao_spans = {}
        self.fcap_clock_hz = 0.0
        self.rated_hz = 0.0
        self.apply_params(None)

    def apply_params(self, values, source: str = "table defaults") -> "FirmwareSettings":
        """Take the ``hal`` and ``kernel`` parameters of ``values`` (a ParamStore; None = the
        table's defaults). ValueError names the parameters and ``source`` (the file)."""
        hal = param_settings(values, "hal")
        kernel = param_settings(values, "kernel")
        self.input_window = float(kernel["input_window_ms"]) / 1000.0
        self.input_miss_time = float(kernel["input_miss_time"])
        if self.mode != LOCKSTEP:
            self.plant_timeout = float(kernel["peer_heartbeat_ms"]) / 1000.0
            self.heartbeat_timeout = self.plant_timeout
        for chan in AI_CHANNELS:
            self.ai_spans[chan] = _span(hal, f"AI_{chan.upper()}", source)
        for chan in AO_CHANNELS:
            self.ao_spans[chan] = _span(hal, f"AO_{chan.upper()}", source)
        self.fcap_clock_hz = float(hal["fcap_clock_hz"])
        self.rated_hz = float(hal["rated_frequency_hz"])
        return self

    def check(self) -> "FirmwareSettings":
        for name in ("period", "input_window", "watchdog_timeout", "heartbeat_period", "input_miss_time"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name}: must be a finite number > 0 s, got {v!r}")
        for name in ("plant_timeout", "heartbeat_timeout", "speedup", "boot_wait"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name}: must be a finite number >= 0, got {v!r}")
        if self.ticks is not None and self.ticks < 0:
            raise ValueError(f"ticks: must be >= 0, got {self.ticks!r}")
        if not (isinstance(self.rx_spin, int) and 0 <= self.rx_spin <= 1_000_000):
            raise ValueError(f"rx_spin: must be a whole number of polls in 0..1000000, got {self.rx_spin!r}")
        if self.mode not in (LOCKSTEP, REALTIME):
            raise ValueError(f"mode: must be lockstep or realtime, got {self.mode!r}")
        if self.lockstep_hold and self.mode != LOCKSTEP:
            raise ValueError("lockstep hold: only in lockstep (realtime ticks follow the wall clock)")
        return self


def build_settings(args, store) -> FirmwareSettings:
    """``governor-fw run`` options + the parameter store -> checked FirmwareSettings."""
    s = FirmwareSettings(period=args.period, mode=MODE_NAMES[args.mode], speedup=args.speedup)
    if args.ticks is not None:
        s.ticks = args.ticks
    elif args.duration is not None:
        s.ticks = int(round(args.duration / args.period))
    if s.mode == LOCKSTEP and args.plant_timeout is not None:
        s.plant_timeout = s.heartbeat_timeout = args.plant_timeout
    if args.rx_spin is not None:
        if not 0 <= args.rx_spin <= 1_000_000:
            raise ValueError(f"--rx-spin: must be within 0..1000000 polls, got {args.rx_spin}")
        s.rx_spin = args.rx_spin
    if args.watchdog is not None:
        s.watchdog_timeout = args.watchdog
    s.boot_wait = args.boot_wait
    if s.mode == REALTIME:
        s.spin_tail = SPIN_TAIL_S
        s.freeze_gc = True
    if getattr(args, "late_limit", None) is not None:
        s.late_limit = args.late_limit
    s.lockstep_hold = bool(args.lockstep_hold)
    if s.lockstep_hold and args.mavlink == "none":
        raise ValueError("--lockstep-hold: needs a ground station to release the hold (--mavlink URL, not none)")
    s.apply_params(store, args.eeprom or args.params or "table defaults")
    return s.check()
