"""The firmware trace (``governor-fw run --trace``, firmware_trace.csv): one row per tick,
written from one column table (name, how it is written, where its value comes from).

Its columns and their text are a contract (docs/DESIGN.md, "Run directory"): floats as
Python's shortest round-trip repr, flags as 0/1, whole numbers as they are.
"""
from __future__ import annotations

import csv

FLOAT = 0   # repr(): the shortest text that reads back to the same double
FLAG = 1    # 0 / 1
INT = 2     # a whole number, as is

_WRITE = (repr, int, lambda v: v)

# (column, kind, value(snapshot, selftuner)); the snapshot is governor_fw/snapshot.py's
TRACE_TABLE = (
    ("k", INT, lambda s, st: s.k),
    ("t", FLOAT, lambda s, st: s.t),
    ("speed", FLOAT, lambda s, st: s.inputs.speed),
    ("speed_valid", FLAG, lambda s, st: s.inputs.speed_valid),
    ("grid_freq", FLOAT, lambda s, st: s.inputs.grid_freq),
    ("grid_freq_valid", FLAG, lambda s, st: s.inputs.grid_freq_valid),
    ("gate", FLOAT, lambda s, st: s.inputs.gate),
    ("gate_valid", FLAG, lambda s, st: s.inputs.gate_valid),
    ("blade", FLOAT, lambda s, st: s.inputs.blade),
    ("blade_valid", FLAG, lambda s, st: s.inputs.blade_valid),
    ("power", FLOAT, lambda s, st: s.inputs.power),
    ("power_valid", FLAG, lambda s, st: s.inputs.power_valid),
    ("head", FLOAT, lambda s, st: s.inputs.head),
    ("head_valid", FLAG, lambda s, st: s.inputs.head_valid),
    ("power_setpoint", FLOAT, lambda s, st: s.inputs.power_setpoint),
    ("freq_setpoint", FLOAT, lambda s, st: s.inputs.freq_setpoint),
    ("di", INT, lambda s, st: s.di_bits),
    ("command", INT, lambda s, st: s.inputs.command),
    ("gate_cmd", FLOAT, lambda s, st: s.outputs.gate_cmd),
    ("blade_cmd", FLOAT, lambda s, st: s.outputs.blade_cmd),
    ("gate_cmd_count", INT, lambda s, st: s.gate_cmd_count),
    ("blade_cmd_count", INT, lambda s, st: s.blade_cmd_count),
    ("do", INT, lambda s, st: s.do_bits),
    ("mode", INT, lambda s, st: s.outputs.mode),
    ("error", FLOAT, lambda s, st: s.outputs.error),
    ("faults", INT, lambda s, st: s.faults),
    ("law_faults", INT, lambda s, st: s.law_faults),
    ("events", INT, lambda s, st: s.events),
    ("fw_events", INT, lambda s, st: s.fw_events),
    ("rx_present", INT, lambda s, st: s.rx_present),
)
# appended when the self-tuning governor is enabled at boot (STUNE_ENABLE = 1; without it the
# trace is exactly TRACE_TABLE): its state (selftune.py STUNE_*), the estimated stroke -> power
# model K, tau, T_z, the confidence sigma^2 trace(P), the rule's gains, the active gains, retunes
SELFTUNE_TABLE = (
    ("stune_state", INT, lambda s, st: st.state),
    ("stune_gain", FLOAT, lambda s, st: st.gain),
    ("stune_tau", FLOAT, lambda s, st: st.column_time),
    ("stune_tz", FLOAT, lambda s, st: st.zero_time),
    ("stune_cov", FLOAT, lambda s, st: st.covariance),
    ("stune_kp_target", FLOAT, lambda s, st: st.kp_target),
    ("stune_ki_target", FLOAT, lambda s, st: st.ki_target),
    ("kp", FLOAT, lambda s, st: s.outputs.kp),
    ("ti", FLOAT, lambda s, st: s.outputs.ti),
    ("stune_retunes", INT, lambda s, st: st.retunes),
)
TRACE_COLUMNS = tuple(c[0] for c in TRACE_TABLE)
SELFTUNE_TRACE_COLUMNS = tuple(c[0] for c in SELFTUNE_TABLE)


class TraceWriter:
    """firmware_trace.csv: the TRACE_TABLE columns (+ SELFTUNE_TABLE with a ``selftune``, the
    law's SelfTuner)."""

    def __init__(self, path: str, selftune=None) -> None:
        self._f = open(path, "w", newline="", encoding="ascii")
        self._w = csv.writer(self._f)
        self._stune = selftune
        self._table = TRACE_TABLE + (SELFTUNE_TABLE if selftune is not None else ())
        self._values = [None] * len(self._table)   # the last row's values, not yet written
        self._pending = False
        self._w.writerow([c[0] for c in self._table])

    def row(self, snapshot) -> None:
        """Take the row of this tick (the values only: formatting and writing wait for
        ``write_pending()``, which the super-loop calls once SYNC(k+1) is out, i.e.
        while the plant computes, not between our outputs and the next SYNC)."""
        if self._pending:
            self.write_pending()
        st = self._stune
        values = self._values
        for i, column in enumerate(self._table):
            values[i] = column[2](snapshot, st)
        self._pending = True

    def write_pending(self) -> None:
        if not self._pending:
            return
        self._pending = False
        self._w.writerow([_WRITE[column[1]](v) for column, v in zip(self._table, self._values)])

    def close(self) -> None:
        self.write_pending()
        if not self._f.closed:
            self._f.flush()
            self._f.close()
