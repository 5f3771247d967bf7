"""What the two processes recorded in the run directory, read back by the bench: the tick a
growing trace has reached, the merged trace.csv (on tick k, from plant_trace.csv and
firmware_trace.csv) and the firmware's MAVLink link counters (its last line in firmware.log).
DESIGN.md "Run directory"."""
from __future__ import annotations

import contextlib
import os
import re
import tomllib
from pathlib import Path

from hil.bench.tracefile import TraceFileError, add_cam_reference, merge, read_csv, write_csv
from hil.scenario import Scenario


def last_tick(trace: Path) -> int:
    """Tick k of the last complete row of a growing trace CSV (-1 if none yet)."""
    try:
        with trace.open("rb") as fh:
            fh.seek(0, os.SEEK_END)
            size = fh.tell()
            fh.seek(max(0, size - 4096))
            tail = fh.read().decode("utf-8", "replace")
    except OSError:
        return -1
    lines = tail.split("\n")
    for line in reversed(lines[:-1]):  # the text after the last newline may be a partial row
        head = line.split(",", 1)[0]
        if head.isdigit():
            return int(head)
    return -1


def merge_traces(scenario: Scenario, out: Path) -> list[str]:
    """Write DIR/trace.csv, cut to the scenario's ticks; returns the merge's notes (run.json)."""
    plant_path, fw_path = out / "plant_trace.csv", out / "firmware_trace.csv"
    if not plant_path.is_file():
        raise TraceFileError(f"{plant_path}: the plant process wrote no trace")
    plant = read_csv(plant_path)
    firmware = read_csv(fw_path) if fw_path.is_file() else {}
    merged, notes = merge(plant, firmware, scenario.period)
    keep = merged["k"] <= scenario.ticks  # the processes run a few ticks past the end until stopped
    merged = {name: col[keep] for name, col in merged.items()}
    with contextlib.suppress(OSError, ValueError):
        add_cam_reference(merged, tomllib.loads(scenario.plant.read_text(encoding="utf-8")))
    write_csv(out / "trace.csv", merged)
    return notes


# The firmware's MAVLink link counters, its last stderr line (governor_fw/telemetry/link.py
# MavlinkLink.summary(); tests/test_mavlink_flood.py pins the two together).
LINK_SUMMARY = re.compile(
    r"governor-fw run: mavlink rx (\d+) tx (\d+) dropped (\d+) \(rx (\d+): excess (\d+) overflow (\d+) malformed "
    r"(\d+); tx (\d+): socket (\d+) status (\d+) replies (\d+) refusal texts (\d+)\), deferred (\d+), "
    r"budget-limited passes (\d+), refused unsigned (\d+), eeprom save requests (\d+) coalesced (\d+) writes (\d+)")
LINK_SUMMARY_KEYS = ("rx_packets", "tx_packets", "dropped", "rx_dropped", "rx_excess_dropped", "rx_overflow",
                     "rx_malformed", "tx_dropped", "tx_socket_dropped", "status_dropped", "reply_dropped",
                     "refusal_dropped", "rx_deferred", "rx_budget_passes", "rx_unsigned_refused",
                     "eeprom_save_requests", "eeprom_saves_coalesced", "eeprom_writes")


def firmware_link_counters(text: str) -> dict[str, int] | None:
    """The link counters of the firmware's summary line in ``text`` (firmware.log), or None."""
    found = None
    for found in LINK_SUMMARY.finditer(text):
        pass
    return None if found is None else dict(zip(LINK_SUMMARY_KEYS, (int(g) for g in found.groups())))
