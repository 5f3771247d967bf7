"""The firmware trace (``governor-fw run --trace``, firmware_trace.csv): one row per tick,
written from one column table (name, how it is written, where its value comes from).

Its columns and their text are a contract (docs/DESIGN.md, "Run directory"): floats as
Python's shortest round-trip repr, flags as 0/1, whole numbers as they are.
"""
from __future__ import annotations

import csv
from operator import attrgetter

FLOAT = 0   # repr(): the shortest text that reads back to the same double
FLAG = 1    # 0 / 1
INT = 2     # a whole number, as is

_WRITE = (repr, int, None)   # per kind (None: as is, csv writes str() of a whole number)

# (column, kind, where its value is: a field of the FirmwareSnapshot (governor_fw/snapshot.py)
# or of the law's SelfTuner)
TRACE_TABLE = (
    ("k", INT, "snapshot.k"),
    ("t", FLOAT, "snapshot.t"),
    ("speed", FLOAT, "snapshot.inputs.speed"),
    ("speed_valid", FLAG, "snapshot.inputs.speed_valid"),
    ("grid_freq", FLOAT, "snapshot.inputs.grid_freq"),
    ("grid_freq_valid", FLAG, "snapshot.inputs.grid_freq_valid"),
    ("gate", FLOAT, "snapshot.inputs.gate"),
    ("gate_valid", FLAG, "snapshot.inputs.gate_valid"),
    ("blade", FLOAT, "snapshot.inputs.blade"),
    ("blade_valid", FLAG, "snapshot.inputs.blade_valid"),
    ("power", FLOAT, "snapshot.inputs.power"),
    ("power_valid", FLAG, "snapshot.inputs.power_valid"),
    ("head", FLOAT, "snapshot.inputs.head"),
    ("head_valid", FLAG, "snapshot.inputs.head_valid"),
    ("power_setpoint", FLOAT, "snapshot.inputs.power_setpoint"),
    ("freq_setpoint", FLOAT, "snapshot.inputs.freq_setpoint"),
    ("di", INT, "snapshot.di_bits"),
    ("command", INT, "snapshot.inputs.command"),
    ("gate_cmd", FLOAT, "snapshot.outputs.gate_cmd"),
    ("blade_cmd", FLOAT, "snapshot.outputs.blade_cmd"),
    ("gate_cmd_count", INT, "snapshot.gate_cmd_count"),
    ("blade_cmd_count", INT, "snapshot.blade_cmd_count"),
    ("do", INT, "snapshot.do_bits"),
    ("mode", INT, "snapshot.outputs.mode"),
    ("error", FLOAT, "snapshot.outputs.error"),
    ("faults", INT, "snapshot.faults"),
    ("law_faults", INT, "snapshot.law_faults"),
    ("events", INT, "snapshot.events"),
    ("fw_events", INT, "snapshot.fw_events"),
    ("rx_present", INT, "snapshot.rx_present"),
)
# appended when the self-tuning governor is enabled at boot (STUNE_ENABLE = 1; without it the
# trace is exactly TRACE_TABLE): its state (selftune.py STUNE_*), the estimated stroke -> power
# model K, tau, T_z, the confidence sigma^2 trace(P), the rule's gains, the active gains, retunes
SELFTUNE_TABLE = (
    ("stune_state", INT, "selftuner.state"),
    ("stune_gain", FLOAT, "selftuner.gain"),
    ("stune_tau", FLOAT, "selftuner.column_time"),
    ("stune_tz", FLOAT, "selftuner.zero_time"),
    ("stune_cov", FLOAT, "selftuner.covariance"),
    ("stune_kp_target", FLOAT, "selftuner.kp_target"),
    ("stune_ki_target", FLOAT, "selftuner.ki_target"),
    ("kp", FLOAT, "snapshot.outputs.kp"),
    ("ti", FLOAT, "snapshot.outputs.ti"),
    ("stune_retunes", INT, "selftuner.retunes"),
)
TRACE_COLUMNS = tuple(c[0] for c in TRACE_TABLE)
SELFTUNE_TRACE_COLUMNS = tuple(c[0] for c in SELFTUNE_TABLE)


class _RowSources:
    """Where the column paths start: ``snapshot.*``, ``selftuner.*``."""

    __slots__ = ("snapshot", "selftuner")

    def __init__(self, selftuner) -> None:
        self.snapshot = None
        self.selftuner = selftuner


class TraceWriter:
    """firmware_trace.csv: the TRACE_TABLE columns (+ SELFTUNE_TABLE with a ``selftune``, the
    law's SelfTuner)."""

    def __init__(self, path: str, selftune=None) -> None:
        self._f = open(path, "w", newline="", encoding="ascii")
        self._w = csv.writer(self._f)
        table = TRACE_TABLE + (SELFTUNE_TABLE if selftune is not None else ())
        self._sources = _RowSources(selftune)
        self._get = attrgetter(*(c[2] for c in table))     # all values of a row, in column order
        self._formats = tuple((i, _WRITE[c[1]]) for i, c in enumerate(table) if c[1] != INT)
        self._values = ()        # the last row's values, not yet written
        self._pending = False
        self._w.writerow([c[0] for c in table])

    def row(self, snapshot) -> None:
        """Take the row of this tick (the values only: formatting and writing wait for
        ``write_pending()``, which the super-loop calls once SYNC(k+1) is out, i.e.
        while the plant computes, not between our outputs and the next SYNC)."""
        if self._pending:
            self.write_pending()
        self._values = self.take(snapshot)
        self._pending = True

    def take(self, snapshot) -> tuple:
        """The values of this tick's row (realtime: written by the background writer, write_values)."""
        self._sources.snapshot = snapshot
        return self._get(self._sources)

    def write_values(self, values: tuple) -> None:
        """Format and write one row taken by ``take()``."""
        row = list(values)
        for i, write in self._formats:
            row[i] = write(row[i])
        self._w.writerow(row)

    def write_pending(self) -> None:
        if not self._pending:
            return
        self._pending = False
        self.write_values(self._values)

    def close(self) -> None:
        self.write_pending()
        if not self._f.closed:
            self._f.flush()
            self._f.close()
