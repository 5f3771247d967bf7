"""Harness for the plant node: the test process plays the SYNC master (tests/test_node_cli.py).

`Master` opens a udp_multicast bus inside a private namespace and talks to a
`hil-plant node` started through its real command line in the same
namespace. Frames are built with cantools from configs/governor.dbc.
"""
from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import can
import cantools

from hil import netns

ROOT = Path(__file__).resolve().parents[2]
DBC = ROOT / "configs" / "governor.dbc"
VENV_BIN = Path(sys.executable).parent
HIL_PLANT = str(VENV_BIN / "hil-plant") if (VENV_BIN / "hil-plant").exists() else "hil-plant"
GOVERNOR_FW = str(VENV_BIN / "governor-fw") if (VENV_BIN / "governor-fw").exists() else "governor-fw"
DB = cantools.database.load_file(str(DBC))
TPDO_IDS = [DB.get_message_by_name(n).frame_id for n in
            ("IO_TPDO1_Analog", "IO_TPDO2_UnitFreqHead", "IO_TPDO3_GridFreqDI", "IO_TPDO4_LcuSetpoints")]
SYNC = DB.get_message_by_name("SYNC")
RPDO1 = DB.get_message_by_name("FW_RPDO1_Actuators")
RPDO2 = DB.get_message_by_name("FW_RPDO2_DigitalOut")
FW_HB = DB.get_message_by_name("FW_Heartbeat")
IO_HB = DB.get_message_by_name("IO_Heartbeat")


def stroke_ma(pu: float) -> float:
    return 4.0 + 16.0 * pu


def write_scenario(path: Path, plant: Path, duration: float, events: list[dict], period: float = 0.02,
                   seed: int = 0) -> Path:
    lines = ["[scenario]", f'name = "{path.stem}"', f'plant = "{plant}"', f"duration = {duration}",
             f"period = {period}", f"seed = {seed}", ""]
    for e in events:
        lines.append("[[event]]")
        for key, value in e.items():
            lines.append(f"{key} = {json.dumps(value)}")
        lines.append("")
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def read_trace(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


class Master:
    """The test's SYNC master on a udp_multicast bus inside `ns`."""

    def __init__(self, ns: netns.Namespace) -> None:
        with ns.inside():
            self.bus = can.Bus(**netns.bus_kwargs("udp_multicast"))
        self.pending: list[can.Message] = []
        self.heartbeats: list[int] = []

    def close(self) -> None:
        self.bus.shutdown()

    def send(self, m, fields: dict) -> None:
        self.bus.send(can.Message(arbitration_id=m.frame_id, data=m.encode(fields), is_extended_id=False))

    def send_raw(self, arbitration_id: int, data: bytes) -> None:
        self.bus.send(can.Message(arbitration_id=arbitration_id, data=data, is_extended_id=False))

    def sync(self, k: int, timeout: float = 3.0, expect: int = 4) -> dict[int, dict]:
        """Send SYNC(k); return {frame_id: decoded} of the TPDOs tagged k that came."""
        self.send(SYNC, {"SyncTick": k})
        return self.collect(k, timeout, expect)

    def collect(self, k: int, timeout: float, expect: int) -> dict[int, dict]:
        got: dict[int, dict] = {}
        deadline = time.monotonic() + timeout
        while len(got) < expect:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            try:
                msg = self.bus.recv(left)
            except can.CanOperationError:
                continue   # a datagram that is not a frame (a test injected it)
            if msg is None:
                break
            if msg.arbitration_id == IO_HB.frame_id:
                self.heartbeats.append(IO_HB.decode(bytes(msg.data))["NmtState"])
                continue
            if msg.arbitration_id in TPDO_IDS:
                try:
                    d = DB.get_message_by_frame_id(msg.arbitration_id).decode(bytes(msg.data), decode_choices=False)
                except Exception:
                    got.setdefault("garbage", []).append(bytes(msg.data))
                    continue
                if d["Tick"] == (k & 0xFFFF):
                    got[msg.arbitration_id] = d
        return got

    def outputs(self, k: int, gate: float = 0.0, blade: float = 0.0, **do) -> None:
        self.send(RPDO1, {"Tick": k & 0xFFFF, "GateCmd": stroke_ma(gate), "BladeCmd": stroke_ma(blade)})
        bits = {"Tick": k & 0xFFFF, "EmergencyShutdown": 0, "SpeedRelay95": 0, "SpeedRelay5": 0,
                "GovernorFault": 0, "Ready": 1, "SyncPermit": 0, "GovernorMode": 0, "FaultMask": 0}
        bits.update(do)
        self.send(RPDO2, bits)


def start_node(ns: netns.Namespace, tmp: Path, plant: Path, *extra: str, scenario: Path | None = None,
               trace: bool = True, log: str | None = "bus_plant.blf") -> tuple[subprocess.Popen, dict]:
    files = {"trace": tmp / "plant_trace.csv", "stats": tmp / "stats.json", "stderr": tmp / "node.err"}
    argv = [HIL_PLANT, "node", "--plant", str(plant), "--bus", "udp_multicast", "--stats", str(files["stats"])]
    if trace:
        argv += ["--trace", str(files["trace"])]
    if log:
        files["log"] = tmp / log
        argv += ["--log", str(files["log"])]
    if scenario is not None:
        argv += ["--scenario", str(scenario)]
    argv += list(extra)
    err = open(files["stderr"], "w")
    proc = ns.popen(argv, stdout=subprocess.DEVNULL, stderr=err)
    err.close()
    return proc, files


def wait_ready(master: Master, proc: subprocess.Popen, timeout: float = 20.0) -> None:
    """Wait for the node's boot-up / pre-operational heartbeat."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, "node exited during start-up"
        try:
            msg = master.bus.recv(0.2)
        except can.CanOperationError:
            continue
        # boot-up or pre-operational (a 'stopped' one is a previous node saying goodbye)
        if msg is not None and msg.arbitration_id == IO_HB.frame_id and msg.data[0] in (0, 127):
            return
    raise AssertionError("no heartbeat from the node")


def stop(proc: subprocess.Popen, timeout: float = 10.0, settle: float = 0.3) -> int:
    """SIGTERM the node once the last frames sent to it had time to arrive."""
    time.sleep(settle)
    if proc.poll() is None:
        os.kill(proc.pid, signal.SIGTERM)
    return proc.wait(timeout)


def stats(files: dict) -> dict:
    return json.loads(files["stats"].read_text())
