"""Two-process closed loop through the real command lines (used by tests/test_loop_*.py
and benchmarks/): `hil-plant node` and `governor-fw run` in one private namespace."""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import can

from hil import netns
from tests.support.node_harness import GOVERNOR_FW, HIL_PLANT, IO_HB, ROOT, RPDO1, RPDO2, SYNC, TPDO_IDS, read_trace

PARAMS = ROOT / "configs" / "params" / "default.parm"
TAGGED_IDS = {SYNC.frame_id, RPDO1.frame_id, RPDO2.frame_id, *TPDO_IDS}


@dataclass
class LoopRun:
    dir: Path
    node_rc: int | None = None
    fw_rc: int | None = None
    node_err: str = ""
    fw_err: str = ""
    notes: dict = field(default_factory=dict)

    @property
    def plant_trace(self) -> Path:
        return self.dir / "plant_trace.csv"

    @property
    def fw_trace(self) -> Path:
        return self.dir / "firmware_trace.csv"

    @property
    def plant_log(self) -> Path:
        return self.dir / "bus_plant.blf"

    @property
    def fw_log(self) -> Path:
        return self.dir / "bus_fw.blf"

    def stats(self) -> dict:
        return json.loads((self.dir / "node_stats.json").read_text())


def wait_for_heartbeat(ns: netns.Namespace, proc: subprocess.Popen, frame_id: int, timeout: float = 30.0) -> None:
    """Block until a heartbeat `frame_id` is heard on the namespace's bus."""
    with ns.inside():
        bus = can.Bus(**netns.bus_kwargs("udp_multicast"))
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                raise RuntimeError(f"process exited with {proc.returncode} during start-up")
            try:
                msg = bus.recv(0.2)
            except can.CanOperationError:
                continue
            if msg is not None and msg.arbitration_id == frame_id:
                return
        raise RuntimeError(f"no heartbeat 0x{frame_id:03x} within {timeout} s")
    finally:
        bus.shutdown()


def run_loop(tmp: Path, scenario: Path, *, mode: str = "lockstep", speedup: float = 0.0, duration: float,
             period: float = 0.02, node_args: tuple = (), fw_args: tuple = (), bus: str = "udp_multicast",
             during=None, timeout: float = 120.0, trace: bool = True, log: bool = True,
             fw_cmd: tuple = (GOVERNOR_FW,), node_cmd: tuple = (HIL_PLANT,)) -> LoopRun:
    """Start the node, wait for its heartbeat, start the firmware; `during(ns, node, fw, run)`
    runs while both are up; then wait for both to end (SIGTERM after `timeout`). `fw_cmd`,
    `node_cmd`: the command that stands for `governor-fw` / `hil-plant` (a probe wrapper)."""
    tmp.mkdir(parents=True, exist_ok=True)
    run = LoopRun(tmp)
    node_argv = [*node_cmd, "node", "--plant", str(_scenario_plant(scenario)), "--bus", bus,
                 "--scenario", str(scenario), "--mode", mode, "--stats", str(tmp / "node_stats.json")]
    fw_argv = [*fw_cmd, "run", "--bus", bus, "--mode", mode, "--speedup", str(speedup),
               "--period", str(period), "--duration", str(duration), "--params", str(PARAMS),
               "--eeprom", str(tmp / "eeprom.bin"), "--mavlink", "none"]
    if trace:
        node_argv += ["--trace", str(run.plant_trace)]
        fw_argv += ["--trace", str(run.fw_trace)]
    if log:
        node_argv += ["--log", str(run.plant_log)]
        fw_argv += ["--log", str(run.fw_log)]
    node_argv += list(node_args)
    fw_argv += list(fw_args)
    ns_ctx = netns.Namespace() if netns.needs_namespace(bus) else None
    ns = ns_ctx.open() if ns_ctx else None
    try:
        spawn = ns.popen if ns else subprocess.Popen
        node_err = open(tmp / "node.err", "w")
        fw_err = open(tmp / "fw.err", "w")
        node = spawn(node_argv, stdout=subprocess.DEVNULL, stderr=node_err)
        if ns is not None:
            wait_for_heartbeat(ns, node, IO_HB.frame_id)
        else:
            time.sleep(2.0)
        fw = spawn(fw_argv, stdout=subprocess.DEVNULL, stderr=fw_err)
        node_err.close()
        fw_err.close()
        try:
            if during is not None:
                during(ns, node, fw, run)
            deadline = time.monotonic() + timeout
            for proc in (fw, node):
                left = max(0.1, deadline - time.monotonic())
                try:
                    proc.wait(left)
                except subprocess.TimeoutExpired:
                    os.kill(proc.pid, signal.SIGCONT)
                    os.kill(proc.pid, signal.SIGTERM)
                    proc.wait(10)
        finally:
            for proc in (fw, node):
                if proc.poll() is None:
                    proc.kill()
                    proc.wait(5)
        run.node_rc, run.fw_rc = node.returncode, fw.returncode
        run.node_err = (tmp / "node.err").read_text()
        run.fw_err = (tmp / "fw.err").read_text()
    finally:
        if ns_ctx:
            ns_ctx.close()
    return run


def _scenario_plant(scenario: Path) -> Path:
    from hil.scenario import load_scenario
    return load_scenario(scenario).plant


def tagged_frames(log: Path) -> list[tuple[int, int, bytes]]:
    """(tick, id, data) of every tick-tagged frame of a log, in recorded order.

    The tick is the frame's own tag (SYNC: k; PDOs: k mod 65536, unwrapped
    against the latest SYNC), not its position: a writer may record a frame
    it received before the SYNC it sent (two threads)."""
    out = []
    k = 0
    for m in can.BLFReader(str(log)):
        if m.arbitration_id not in TAGGED_IDS or m.is_error_frame:
            continue
        data = bytes(m.data)
        if m.arbitration_id == SYNC.frame_id:
            k = SYNC.decode(data)["SyncTick"]
            tick = k
        else:
            tag = int.from_bytes(data[:2], "little") if len(data) >= 2 else -1
            tick = k - ((k - tag) & 0xFFFF) if tag >= 0 else -1
            if tick < k - 0x8000:
                tick += 0x10000
        out.append((tick, m.arbitration_id, data))
    return out


def by_tick(frames: list[tuple[int, int, bytes]]) -> list[tuple[int, int, bytes]]:
    """Frames ordered by (tick, id): the order inside a tick is not part of the contract."""
    return sorted(frames)


def read_rows(path: Path) -> list[dict]:
    return read_trace(path)


def csv_rows(path: Path) -> list[list[str]]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.reader(f))
