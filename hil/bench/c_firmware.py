"""The C build of the firmware in a bench run (`hil-bench run ... --firmware c`): the program
`governor-fw-c` (governor_fw/c/host/, `make governor-fw-c`), what a scenario must be for it, the
EEPROM image its parameters become, and its command line. DESIGN.md "Run directory" and
governor_fw/c/README.md, "The SocketCAN host build".

* The program: $GOVERNOR_FW_C_PROGRAM, else build/c-host/governor-fw-c of this checkout; refused when it
  is missing or older than any source of governor_fw/c/ (a stale build would judge old code).
* What it cannot take (refused before anything starts, never skipped): firmware-side events (the
  scenario's `param` / `command` events reach a firmware over MAVLink, which the C build has
  not), a live ground station (--gcs), a bus that is not SocketCAN. A criterion that reads a
  column of the firmware's own trace (the C build writes no firmware_trace.csv) is said before the
  run (trace_columns.firmware_trace_reads) and judged an error, as for --firmware external.
* Its parameters: the scenario's defaults file + [param] (DIR/params.parm, as the Python firmware
  boots them) saved into DIR/eeprom.bin by the firmware's own `governor-fw params import` (the
  bench knows no parameter table or image format: the two sides never import each other), so
  both firmwares boot with the same values.
* The bus log: the C build keeps none; the plant node records DIR/bus.blf (`hil-plant node --log`).
"""
from __future__ import annotations

import hashlib
import os
import subprocess
from pathlib import Path

from hil.bench.commands import FIRMWARE_CPU, python_module, realtime_options
from hil.bench.errors import RunError
from hil.scenario import Scenario

ENV = "GOVERNOR_FW_C_PROGRAM"   # the program to run instead of this checkout's build
ROOT = Path(__file__).resolve().parents[2]
BUILT = ROOT / "build" / "c-host" / "governor-fw-c"
SOURCES = ROOT / "governor_fw" / "c"
EEPROM_NAME = "eeprom.bin"


class CFirmwareError(ValueError):
    """The C build cannot run this (missing, stale, or a scenario it cannot take): one line."""


def program() -> Path:
    """The governor-fw-c to run; CFirmwareError when it is missing or older than its sources."""
    given = os.environ.get(ENV)
    path = Path(given) if given else BUILT
    if not (path.is_file() and os.access(path, os.X_OK)):
        how = f"${ENV} names {path}, which is not an executable file" if given else \
            f"{path.relative_to(ROOT)} is not built: run `make governor-fw-c`"
        raise CFirmwareError(f"--firmware c: {how}")
    if not given and SOURCES.is_dir():
        built = path.stat().st_mtime
        newer = [p for p in _build_inputs() if p.stat().st_mtime > built]
        if newer:
            raise CFirmwareError(f"--firmware c: {path.relative_to(ROOT)} is older than {newer[0].relative_to(ROOT)}: "
                                 "run `make governor-fw-c`")
    return path


def _build_inputs() -> list[Path]:
    """What `make governor-fw-c` compiles: the rooms, the generated codec and the host code."""
    return sorted(p for d in (SOURCES, SOURCES / "gen", SOURCES / "host") for p in d.glob("*.[ch]"))


def identity(path: Path) -> dict[str, str]:
    """run.json "firmware_build": which program ran (its path, --version and SHA-256)."""
    out = {"program": "governor-fw-c", "path": str(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}
    try:
        done = subprocess.run([str(path), "--version"], capture_output=True, text=True, timeout=30)
        out["version"] = done.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def check_scenario(scenario: Scenario) -> None:
    """A scenario the C build cannot play: firmware-side events (module doc); CFirmwareError
    naming the scenario's line."""
    events = scenario.firmware_events()
    if events:
        first = events[0]
        raise CFirmwareError(
            f"{scenario.path}:{first.line}: --firmware c: the scenario has {len(events)} firmware-side event(s) "
            f"({first.action} at t = {first.t:g} s first), which reach the firmware over MAVLink; the C build "
            "(governor-fw-c) has no MAVLink: run this scenario with --firmware python")


def check_run(gcs: list[str] | None, bus_kind: str) -> None:
    """A live ground station, or a bus other than SocketCAN: CFirmwareError (module doc)."""
    if gcs and any(g != "none" for g in gcs):
        raise CFirmwareError("--gcs: the C build (governor-fw-c) has no MAVLink link for a ground station; "
                             "leave --gcs out or give --gcs none")
    if bus_kind != "socketcan":
        raise CFirmwareError(f"--bus: the C build (governor-fw-c) runs on SocketCAN only (socketcan:IFACE, e.g. "
                             f"socketcan:vcan0), not {bus_kind}")


def start_eeprom(scenario: Scenario, params: Path, out: Path) -> subprocess.Popen:
    """Start writing DIR/eeprom.bin: every value of DIR/params.parm saved by `governor-fw params
    import` at the scenario's period (a Python start-up: run while the plant node starts up)."""
    return subprocess.Popen([*python_module("governor_fw.cli"), "params", "import", str(params), "--eeprom",
                             str(out / EEPROM_NAME), "--period", repr(scenario.period)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True)


def finish_eeprom(job: subprocess.Popen, params: Path, timeout: float = 300.0) -> Path:
    """Wait for start_eeprom's job; the image's path, or RunError with the firmware's own words."""
    try:
        stdout, stderr = job.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        job.kill()
        job.communicate()
        raise RunError(f"{params}: `governor-fw params import` did not end within {timeout:g} s") from None
    if job.returncode != 0:   # the values passed `params check` already: a full disk, say
        said = (stderr.strip() or stdout.strip() or f"exit {job.returncode}").splitlines()[-1]
        raise RunError(f"{params}: the EEPROM image for governor-fw-c cannot be written: {said}")
    return Path(job.args[job.args.index("--eeprom") + 1])


def write_eeprom(scenario: Scenario, params: Path, out: Path) -> Path:
    """DIR/eeprom.bin, written now (start_eeprom, then finish_eeprom)."""
    return finish_eeprom(start_eeprom(scenario, params, out), params)


def command(binary: Path, scenario: Scenario, bus: str, mode: str, speedup: float, eeprom: Path) -> list[str]:
    """argv of governor-fw-c, as commands.firmware_command's for the Python firmware (one tick more
    than the scenario: the plant writes the row of tick k when SYNC(k+1) comes)."""
    return [str(binary), "--bus", bus, "--mode", mode, "--speedup", f"{speedup:g}", "--period", f"{scenario.period:g}",
            "--ticks", str(scenario.ticks + 1), "--eeprom", str(eeprom)] + \
        (realtime_options(scenario, FIRMWARE_CPU) if mode == "realtime" else [])
