"""The run record of `hil-bench run`, written to DIR/run.json: what ran (command lines, versions,
bus, namespace, MAVLink wiring), how each process ended, and what the bench noted. DESIGN.md
"Run directory" (run.json, time_epoch)."""
from __future__ import annotations

import contextlib
import dataclasses
import enum
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any


class _Unrecorded(enum.Enum):
    UNRECORDED = "unrecorded"


# a process field not recorded (yet): left out of run.json
UNRECORDED = _Unrecorded.UNRECORDED


@dataclasses.dataclass
class ProcessRecord:
    """One process of the run (run.json "processes"): its command line, or ``external`` for a
    controller the bench did not start; how it ended and its exit code once known. A field left
    UNRECORDED is not written; None is null (an exit code taken while the process still ran)."""
    name: str
    argv: list[str] | _Unrecorded = UNRECORDED
    external: bool | _Unrecorded = UNRECORDED
    exit_code: int | None | _Unrecorded = UNRECORDED
    ended: str | _Unrecorded = UNRECORDED  # exited / terminated / killed / not started / not started by the bench

    def as_json(self) -> dict[str, Any]:
        return {f.name: v for f in dataclasses.fields(self) if (v := getattr(self, f.name)) is not UNRECORDED}


@dataclasses.dataclass
class RunRecord:
    """run.json, in this key order; a field left None is not written."""
    scenario: str
    started: str                  # UTC, ISO 8601 to the second
    argv: list[str]
    bus: str
    mode: str
    speedup: float
    firmware: str
    core: str                     # the firmware's control application: python or c (--core)
    # the recordings' common time origin (Unix s): bus.blf and telemetry.tlog are stamped
    # epoch + simulated time in lockstep (the bus log keeps wall time in realtime)
    time_epoch: float
    versions: dict[str, str]
    core_build: str | None = None   # --core c: the C firmware's arithmetic, double or float32 (--c-build)
    # --firmware c: which program ran (hil/bench/c_firmware.py identity: path, version, SHA-256)
    firmware_build: dict[str, str] | None = None
    mavlink: dict[str, Any] | None = None
    processes: list[ProcessRecord] | None = None
    namespace: str | None = None            # the ip netns this run made
    network_namespace: str | None = None    # net:[inode] of the bus's namespace (udp_multicast)
    node_ready: dict[str, Any] | None = None
    controller_ready: dict[str, Any] | None = None
    wall_time_s: float | None = None
    # each process's own timing (hil/bench/timing.py): realtime wake-up lateness, missed and late
    # cycles, the hardening report; every alarm the firmware raised and cleared
    timing: dict[str, Any] | None = None
    notes: list[str] | None = None
    firmware_events: list[dict[str, Any]] | None = None
    # every parameter change and command the firmware accepted, whoever sent it (hil/bench/audit.py)
    audit: list[dict[str, Any]] | None = None
    audit_not_kept: int | None = None
    link_errors: list[str] | None = None
    error: str | None = None

    def add_notes(self, lines: list[str]) -> None:
        """Append to "notes" (the key exists from the first call on, even with no line)."""
        if self.notes is None:
            self.notes = []
        self.notes.extend(lines)

    def as_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is not None:
                out[f.name] = [p.as_json() for p in value] if f.name == "processes" else value
        return out


def ready_record(nmt_state: str, waited: float) -> dict[str, Any]:
    """run.json "node_ready" / "controller_ready": the heartbeat's NMT state, wall s waited for it."""
    return {"nmt_state": nmt_state, "wall_s": round(waited, 3)}


def versions() -> dict[str, str]:
    """Python, the packages a run depends on and the git commit of this code."""
    out = {"python": sys.version.split()[0]}
    for dist in ("hydro-governor-emulator", "python-can", "pymavlink", "cantools", "numpy", "scipy", "matplotlib"):
        with contextlib.suppress(metadata.PackageNotFoundError):
            out[dist] = metadata.version(dist)
    with contextlib.suppress(OSError, subprocess.SubprocessError):
        rev = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5,
                             cwd=Path(__file__).resolve().parent)
        if rev.returncode == 0:
            out["git"] = rev.stdout.strip()
    return out
