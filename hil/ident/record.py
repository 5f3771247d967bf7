r"""A recorded run as identification data: the firmware's test segments and their signals.

Reads a bench run directory (``hil-bench run``): ``trace.csv`` (merged on
tick k), ``params.parm`` (what the firmware booted with), ``run.json`` (the
parameter events and when the firmware acknowledged them) and, when
present, ``plant.toml`` (the plant the bench ran: the truth to compare
with).  Only what the firmware itself knows is used for identification:
its gate command ``gate_cmd`` (the input u) and its measurements
``fw_gate``, ``fw_head``, ``fw_power``, ``fw_speed`` (transducer readings
after the A/D and the frequency capture).

A test segment runs from the tick the law reports EV_IDENT_STARTED to the
tick of EV_IDENT_DONE / EV_IDENT_ABORTED (the law's event word, column
``fw_events`` of the merged trace).  The bit numbers below are those of
governor_fw/control/ident_test.py (the two sides share no code; a test
checks they agree), as are the parameter defaults.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hil.bench.tracefile import TraceFileError, read_csv
from hil.ident.prbs import period_bits, signal

__all__ = ["RecordError", "Segment", "RunRecord", "read_run", "EV_IDENT_STARTED", "EV_IDENT_DONE",
           "EV_IDENT_ABORTED", "IDENT_DEFAULTS", "MODE_NO_LOAD", "GRID_MODES"]

EV_IDENT_STARTED = 1 << 26
EV_IDENT_DONE = 1 << 27
EV_IDENT_ABORTED = 1 << 28
IDENT_DEFAULTS = {"IDENT_N": 7, "IDENT_CLOCK": 5, "IDENT_AMP": 0.02, "IDENT_SEED": 1, "IDENT_LOOP": 0,
                  "IDENT_PERIODS": 3, "IDENT_SPD_BAND": 0.05}
LOOP_LABELS = {"GATE_OPEN_LOOP": 0, "SETPOINT_CLOSED_LOOP": 1}
MODE_NO_LOAD = 2
MODE_GRID_POWER = 4
GRID_MODES = (3, 4, 5)
SIGNALS = {"u": "gate_cmd", "gate": "fw_gate", "head": "fw_head", "power": "fw_power", "speed": "fw_speed"}


class RecordError(ValueError):
    """A run directory that cannot be identified from; the message says what to change."""


@dataclass
class Segment:
    """One identification test of the run."""

    index: int
    phase: str                 # "isolated" (breaker open) or "grid"
    loop: str                  # "open" (PRBS on the gate) or "closed" (PRBS on a set point)
    target: str                # "gate", "frequency set point" or "power set point"
    k0: int                    # first tick of the test (first PRBS bit)
    k1: int                    # tick the test ended (exclusive)
    period: float              # control period T, s
    n: int
    clock: int
    amplitude: float
    seed: int
    periods_asked: int
    aborted: bool
    signals: dict[str, np.ndarray] = field(default_factory=dict)
    before: dict[str, float] = field(default_factory=dict)   # mean of each signal over 2 s before the test
    abort_reason: str = ""

    @property
    def ticks(self) -> int:
        return self.k1 - self.k0

    @property
    def period_ticks(self) -> int:
        return period_bits(self.n) * self.clock

    @property
    def whole_periods(self) -> int:
        return self.ticks // self.period_ticks

    def prbs(self) -> np.ndarray:
        """The test signal of each tick (regenerated from the M-sequence's parameters)."""
        return signal(self.n, self.clock, self.amplitude, self.seed, self.ticks)

    def describe(self) -> str:
        return (f"test {self.index + 1} ({self.phase}, {self.loop} loop, PRBS on the {self.target}: n = {self.n}, "
                f"clock {self.clock} ticks, a = {self.amplitude:g} pu, seed {self.seed}; ticks {self.k0}..{self.k1}, "
                f"{self.ticks * self.period:.1f} s = {self.ticks / self.period_ticks:.2f} periods"
                + (f", ABORTED: {self.abort_reason}" if self.aborted else "") + ")")


@dataclass
class RunRecord:
    path: Path
    period: float
    segments: list[Segment]
    plant_path: Path | None
    params: dict[str, float]
    notes: list[str] = field(default_factory=list)


def read_parm(path: Path) -> dict[str, float]:
    """NAME VALUE lines of a .parm file ('#' comments; enum labels of IDENT_LOOP accepted)."""
    out: dict[str, float] = {}
    for raw in path.read_text(encoding="utf-8").splitlines():
        fields = raw.split("#", 1)[0].replace(",", " ").split()
        if len(fields) < 2:
            continue
        name, value = fields[0], fields[1]
        if name == "IDENT_LOOP" and value in LOOP_LABELS:
            out[name] = float(LOOP_LABELS[value])
            continue
        try:
            out[name] = float(value)
        except ValueError:
            continue       # an enum label of another parameter: not needed here
    return out


def _column(trace: dict, name: str, path: Path) -> np.ndarray:
    if name not in trace:
        raise RecordError(f"{path}: trace.csv has no column {name!r}: not a bench run of this project "
                          "(hil-bench run writes it)")
    return np.asarray(trace[name], float)


MODE_NAMES = ("stopped", "starting", "no load", "grid opening", "grid power", "grid frequency",
              "load rejection", "normal stop", "emergency stop")


def _abort_reason(trace: dict, ev: np.ndarray, mode: np.ndarray, e: int, t: np.ndarray, n: int) -> str:
    """Why a test ended early, from the trace around its end (fault words as hex: the firmware's
    names are in governor_fw/hal/faults.py and governor_fw/control/codes.py)."""
    if e >= n:
        return f"the record ends at t = {t[-1]:.1f} s before the test's end"
    parts = [f"at t = {t[e]:.2f} s"]
    i = min(e + 1, n - 1)
    for col, what in (("law_faults", "law faults"), ("faults", "firmware faults")):
        if col in trace:
            v = int(np.nan_to_num(np.asarray(trace[col], float)[e:i + 1]).max())
            if v:
                parts.append(f"{what} 0x{v:X}")
    m0, m1 = int(mode[max(0, e - 1)]), int(mode[i])
    if m1 != m0:
        name = MODE_NAMES[m1] if 0 <= m1 < len(MODE_NAMES) else str(m1)
        parts.append(f"mode change to {name}")
    if len(parts) == 1:
        parts.append("speed outside IDENT_SPD_BAND or a stop command")
    return ", ".join(parts)


def read_run(run_dir: str | Path) -> RunRecord:
    """Segments of a run directory; RecordError naming the problem and what to change."""
    run_dir = Path(run_dir)
    trace_path = run_dir / "trace.csv"
    if not trace_path.is_file():
        raise RecordError(f"{run_dir}: no trace.csv: not a run directory (run hil-bench run or "
                          "hil-bench identify --plant first)")
    try:
        trace = read_csv(trace_path)
    except TraceFileError as exc:
        raise RecordError(str(exc)) from exc
    k = _column(trace, "k", trace_path).astype(np.int64)
    t = _column(trace, "t", trace_path)
    if k.size < 3:
        raise RecordError(f"{trace_path}: {k.size} samples: too short a record to identify anything")
    period = float(np.median(np.diff(t)))
    ev = _column(trace, "fw_events", trace_path)
    ev = np.where(np.isfinite(ev), ev, 0).astype(np.int64)
    mode = _column(trace, "mode", trace_path)
    sig = {key: _column(trace, col, trace_path) for key, col in SIGNALS.items()}
    params = dict(IDENT_DEFAULTS)
    if (run_dir / "params.parm").is_file():
        params.update(read_parm(run_dir / "params.parm"))
    events = []
    if (run_dir / "run.json").is_file():
        try:
            info = json.loads((run_dir / "run.json").read_text(encoding="utf-8"))
            events = [e for e in info.get("firmware_events", []) if e.get("action") == "param" and e.get("accepted")]
        except (OSError, ValueError) as exc:
            raise RecordError(f"{run_dir / 'run.json'}: unreadable ({exc})") from exc
    starts = np.nonzero(ev & EV_IDENT_STARTED)[0]
    if starts.size == 0:
        raise RecordError(f"{trace_path}: no identification test in this run (no EV_IDENT_STARTED in fw_events): "
                          "run one with hil-bench identify --plant PLANT.toml, or add a `command` event "
                          "name = \"user_1\", value = 6 to the scenario")
    ends = np.nonzero(ev & (EV_IDENT_DONE | EV_IDENT_ABORTED))[0]
    segments: list[Segment] = []
    notes: list[str] = []
    for i, s in enumerate(starts):
        later = ends[ends >= s]
        # a start and an abort in the same tick: the test never ran
        if later.size and later[0] == s and ev[s] & EV_IDENT_ABORTED:
            notes.append(f"test at tick {k[s]} was refused by the firmware at its start (fault or mode change)")
            continue
        later = later[later > s]
        e = int(later[0]) if later.size else k.size
        aborted = bool(later.size and ev[e] & EV_IDENT_ABORTED) or not later.size
        t_start = t[s]
        p = dict(params)
        for pe in events:
            if pe.get("ack_sim_t", math.inf) <= t_start + 1e-9:
                p[pe["name"]] = float(pe["value"])
        n = int(p["IDENT_N"])
        clock = int(p["IDENT_CLOCK"])
        loop = "open" if int(p["IDENT_LOOP"]) == 0 else "closed"
        m = int(round(float(np.median(mode[s:e])))) if e > s else int(mode[s])
        phase = "isolated" if m == MODE_NO_LOAD else ("grid" if m in GRID_MODES else f"mode {m}")
        target = "gate" if loop == "open" else ("power set point" if m == MODE_GRID_POWER else "frequency set point")
        b0 = max(0, s - int(round(2.0 / period)))
        seg = Segment(len(segments), phase, loop, target, int(s), int(e), period, n, clock, float(p["IDENT_AMP"]),
                      int(p["IDENT_SEED"]), int(p["IDENT_PERIODS"]), aborted,
                      {key: v[s:e].copy() for key, v in sig.items()},
                      {key: float(np.mean(v[b0:s])) if s > b0 else float(v[s]) for key, v in sig.items()})
        if aborted:
            seg.abort_reason = _abort_reason(trace, ev, mode, e, t, k.size)
        segments.append(seg)
    plant_path = run_dir / "plant.toml"
    return RunRecord(run_dir, period, segments, plant_path if plant_path.is_file() else None, params, notes)
