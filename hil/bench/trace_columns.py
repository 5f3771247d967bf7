"""The columns of a run's trace.csv, from the code that writes them: the plant node's trace
(hil/node/cycle.py TRACE_COLUMNS) merged with the firmware's (firmware_trace.csv, whose header is
the contract below: the bench and the firmware never import each other, so the firmware's columns
are stated here and tests/test_bench_trace_columns.py pins them to governor_fw/trace.py) by the
bench's own merge (hil/bench/tracefile.py); and the check of a scenario's criterion signals
against them, before any process starts. README.md's column list is tested against ``columns()``.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from hil.bench.criteria import STEADY_SPEED_SIGNAL
from hil.node.cycle import TRACE_COLUMNS as PLANT_COLUMNS
from hil.scenario import Scenario, ScenarioError, did_you_mean, key_line

# firmware_trace.csv's header (governor_fw/trace.py TRACE_TABLE), and the columns it appends when
# the self-tuning governor is enabled at boot (SELFTUNE_TABLE, STUNE_ENABLE = 1)
FIRMWARE_COLUMNS = (
    "k", "t", "speed", "speed_valid", "grid_freq", "grid_freq_valid", "gate", "gate_valid", "blade", "blade_valid",
    "power", "power_valid", "head", "head_valid", "power_setpoint", "freq_setpoint", "di", "command", "gate_cmd",
    "blade_cmd", "gate_cmd_count", "blade_cmd_count", "do", "mode", "error", "faults", "law_faults", "events",
    "fw_events", "rx_present")
SELFTUNE_COLUMNS = ("stune_state", "stune_gain", "stune_tau", "stune_tz", "stune_cov", "stune_kp_target",
                    "stune_ki_target", "kp", "ti", "stune_retunes")
# added by the bench for a Kaplan unit (tracefile.add_cam_reference; `blade_cam` is in every run)
CAM_COLUMNS = ("blade_cam_error",)
# a criterion's options that name a trace column (hil/bench/criteria.py), besides `signal`
SIGNAL_OPTIONS = ("droop_signal", "stroke", "final_signal")


def columns(selftune: bool = False, kaplan: bool = False, firmware_trace: bool = True) -> tuple[str, ...]:
    """trace.csv's columns in order, as the bench's merge makes them from the two traces
    (``firmware_trace`` False: a firmware that writes none, the C build: the plant's alone)."""
    from hil.bench.tracefile import merge
    plant = {name: np.zeros(0) for name in PLANT_COLUMNS}
    firmware = {name: np.zeros(0) for name in FIRMWARE_COLUMNS + (SELFTUNE_COLUMNS if selftune else ())} \
        if firmware_trace else {}
    merged, _ = merge(plant, firmware, 0.02)
    return tuple(merged) + (CAM_COLUMNS if kaplan else ())


def _read_columns(crit) -> list[tuple[str, str]]:
    """(key, column) of every trace column ``crit`` reads: its signal, the options that name one,
    and the steady-state speed a settling_ratio reads unless it is given (criteria.py)."""
    read = [("signal", crit.signal), *((k, crit.options[k]) for k in SIGNAL_OPTIONS if k in crit.options)]
    if crit.metric == "settling_ratio" and "final" not in crit.options and "final_signal" not in crit.options:
        read.append(("metric", STEADY_SPEED_SIGNAL))
    return read


def _is_kaplan(plant: Path) -> bool:
    """The plant file has the cam the bench's `blade_cam_error` is computed from."""
    try:
        doc = tomllib.loads(Path(plant).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    k = doc.get("kaplan")
    return isinstance(k, dict) and all(n in k for n in ("cam_gate", "cam_head", "cam_blade"))


def check_signals(scenario: Scenario, criteria, param_values: dict[str, float]) -> None:
    """Every column a criterion reads exists in this run's trace.csv; ScenarioError at the line
    of the key that names it (with the nearest column names) otherwise."""
    known = columns(selftune=param_values.get("STUNE_ENABLE", 0) == 1, kaplan=_is_kaplan(scenario.plant))
    text = scenario.path.read_text(encoding="utf-8")
    for crit in criteria:
        for key, name in _read_columns(crit):
            if name in known:
                continue
            line = key_line(text, crit.line, key) if crit.line else 0
            hint = did_you_mean(name, known)
            if not hint and name in SELFTUNE_COLUMNS:
                hint = " (a self-tuning column: only with STUNE_ENABLE = 1 at boot)"
            elif not hint and name in CAM_COLUMNS:
                hint = " (only for a Kaplan unit: the plant file's [kaplan] cam)"
            raise ScenarioError(f"{scenario.path}:{line}: criterion {crit.name!r}: {key} = {name!r} is not a column "
                                f"of the run's trace.csv{hint}; the columns: README.md, \"Run directory\"")


def firmware_trace_reads(scenario: Scenario, criteria, param_values: dict[str, float]) -> list[str]:
    """For a firmware that writes no trace (the C build): one line per criterion column that only
    the firmware's trace has (the judge will make that criterion an error row), at its line."""
    selftune, kaplan = param_values.get("STUNE_ENABLE", 0) == 1, _is_kaplan(scenario.plant)
    plant_only = columns(selftune, kaplan, firmware_trace=False)
    text = scenario.path.read_text(encoding="utf-8")
    out = []
    for crit in criteria:
        for key, name in _read_columns(crit):
            if name not in plant_only:
                line = key_line(text, crit.line, key) if crit.line else 0
                out.append(f"{scenario.path}:{line}: criterion {crit.name!r}: {key} = {name!r} is a column of the "
                           "firmware's own trace (firmware_trace.csv), which the C build does not write: the judge "
                           "gives this criterion an error")
    return out
