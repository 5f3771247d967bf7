"""The C firmware's SocketCAN host build for the tests: `make governor-fw-c` (incremental, under a
file lock: parallel test workers share build/c-host/), and the path of the program."""
from __future__ import annotations

import fcntl
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PROGRAM = ROOT / "build" / "c-host" / "governor-fw-c"


def governor_fw_c() -> Path:
    """Build (or bring up to date) governor-fw-c and return its path; a build error fails the
    calling test with make's output."""
    PROGRAM.parent.mkdir(parents=True, exist_ok=True)
    with open(PROGRAM.parent / ".build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done = subprocess.run(["make", "-s", "governor-fw-c"], cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, f"make governor-fw-c failed:\n{done.stdout}\n{done.stderr}"
    return PROGRAM
