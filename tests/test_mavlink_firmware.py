"""The real firmware (`governor-fw run`) against the real plant (`hil-plant node`) in a private
network namespace, watched and tuned by a separate pymavlink ground-station process on the
host loopback through hil/mavlink_relay.py -- the path a bench user takes.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from governor_fw.params import COUNT  # noqa: E402
from tests.support.mavlink_gcs import run_gcs  # noqa: E402
from tests.support.ports import free_port  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.dirname(sys.executable)
PLANT = os.path.join(ROOT, "configs", "plants", "francis_medium_head.toml")
USER_1 = 31010

pytestmark = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                reason="needs root and iproute2 for a private network namespace")


TIME_EPOCH = 1_800_000_000.0   # --time-epoch: the tlog is stamped epoch + firmware time

class Bench:
    """Namespace + plant node + firmware + relay; the ground station runs on the host side."""

    def __init__(self, tmp_path, *, key: bytes | None = None, tag: str = "run"):
        from hil.mavlink_relay import MavlinkRelay
        from hil.netns import Namespace
        self.tmp = tmp_path
        self.ns = Namespace().open()
        self.gcs_port = free_port()
        inner = 14560   # inside the namespace: nothing else listens there
        self.tlog = str(tmp_path / f"{tag}.tlog")
        self.err = open(tmp_path / f"{tag}_fw.err", "w")
        self.perr = open(tmp_path / f"{tag}_plant.err", "w")
        self.relay = MavlinkRelay(self.ns.name, inner, f"udpout:127.0.0.1:{self.gcs_port}").start()
        self.plant = self.ns.popen([os.path.join(BIN, "hil-plant"), "node", "--plant", PLANT, "--bus", "udp_multicast",
                                    "--exit-after", "30"], stdout=subprocess.DEVNULL, stderr=self.perr)
        argv = [os.path.join(BIN, "governor-fw"), "run", "--bus", "udp_multicast", "--eeprom", str(tmp_path / "ee.bin"),
                "--params", os.path.join(ROOT, "configs", "params", "default.parm"),
                "--mavlink", f"udpout:127.0.0.1:{inner}", "--tlog", self.tlog, "--speedup", "4", "--duration", "3000",
                "--time-epoch", repr(TIME_EPOCH)]
        if key is not None:
            (tmp_path / "key.hex").write_text(key.hex() + "\n")
            argv += ["--mavlink-key", str(tmp_path / "key.hex")]
        self.fw = self.ns.popen(argv, stdout=subprocess.DEVNULL, stderr=self.err)

    def stop(self) -> int:
        if self.fw.poll() is None:
            self.fw.send_signal(signal.SIGTERM)
        try:
            rc = self.fw.wait(20)
        finally:
            self.relay.stop()
            self.ns.close()
            self.err.close()
            self.perr.close()
        return rc

    def stderr(self) -> str:
        return (self.tmp / f"{os.path.basename(self.tlog)[:-5]}_fw.err").read_text()


def texts(res):
    return res[-1]["texts"]


def test_tune_command_restart_and_tlog(tmp_path):
    ee = tmp_path / "ee.bin"
    b = Bench(tmp_path, tag="first")
    try:
        res = run_gcs(b.gcs_port, [
            {"op": "list"},
            {"op": "set", "name": "GC_BT", "value": 0.6, "type": 9},
            {"op": "set", "name": "OPEN_LIMIT", "value": 0.9, "type": 9},
            {"op": "set", "name": "GC_BT", "value": math.nan, "type": 9},
            {"op": "set", "name": "OPEN_LIMIT", "value": 1.5, "type": 9},
            {"op": "cmd", "command": USER_1, "params": [4]},          # e-stop reset while stopped: refused
            {"op": "cmd", "command": USER_1, "params": [1]},          # start
            {"op": "wait_text", "contains": "mode STARTING", "timeout": 20},
            {"op": "wait_value", "name": "speed", "above": 0.5, "timeout": 60},
            {"op": "collect", "seconds": 1.5, "types": ["HEARTBEAT", "SYSTEM_TIME", "DEBUG_FLOAT_ARRAY"]},
            {"op": "wait_text", "contains": "mode NO_LOAD", "timeout": 60},
            {"op": "wait_value", "name": "kp", "above": 2.1, "timeout": 10},
            {"op": "set", "name": "NL_BT", "value": 0.25, "type": 9},  # live: no-load Kp doubles
            {"op": "wait_value", "name": "kp", "above": 4.3, "timeout": 10},
            {"op": "cmd", "command": USER_1, "params": [2]},          # normal stop
            {"op": "wait_text", "contains": "mode NORMAL_STOP", "timeout": 20},
        ])
    finally:
        rc = b.stop()
    assert rc == 0, b.stderr()
    lst = res[0]
    assert lst["count"] == COUNT and len(lst["params"]) == COUNT
    assert res[1]["value"][1] == pytest.approx(0.6) and res[2]["value"][1] == pytest.approx(0.9)
    assert res[3]["value"][1] == pytest.approx(0.6)              # NaN refused, old value echoed
    assert res[4]["value"][1] == pytest.approx(0.9)              # out of range refused
    assert res[5]["result"] == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert res[6]["result"] == mavlink.MAV_RESULT_ACCEPTED
    assert res[7]["text"] and res[8]["value"] > 0.5, texts(res)
    hb = res[9]["seen"]["HEARTBEAT"][-1]
    assert hb["type"] == mavlink.MAV_TYPE_GENERIC and hb["system_status"] == mavlink.MAV_STATE_ACTIVE
    assert res[9]["seen"]["SYSTEM_TIME"][-1]["time_boot_ms"] > 0
    assert res[10]["text"], texts(res)
    kp0, kp1 = res[11]["value"], res[13]["value"]
    assert kp0 == pytest.approx(5.5 / 2.5, rel=1e-5) and kp1 == pytest.approx(2 * kp0, rel=1e-5)
    assert res[14]["result"] == mavlink.MAV_RESULT_ACCEPTED and res[15]["text"], texts(res)
    assert any("finite" in t for t in texts(res)) and any("outside" in t for t in texts(res))
    # a fresh EEPROM file is a first boot, not a fault
    assert not any("params_fault" in t for t in texts(res)), texts(res)

    # the tlog, read back with pymavlink: both directions, stamped with the run's epoch + firmware time
    log = mavutil.mavlink_connection(b.tlog)
    kinds, stamps, boot_ms = set(), [], []
    while (m := log.recv_match()) is not None:
        kinds.add(m.get_type())
        stamps.append(m._timestamp)
        if m.get_type() == "SYSTEM_TIME":
            boot_ms.append((m._timestamp, m.time_boot_ms))
    assert {"HEARTBEAT", "PARAM_REQUEST_LIST", "PARAM_SET", "PARAM_VALUE", "COMMAND_LONG", "COMMAND_ACK",
            "STATUSTEXT", "NAMED_VALUE_FLOAT", "SYSTEM_TIME"} <= kinds
    assert stamps == sorted(stamps)
    assert boot_ms and all(abs((t - TIME_EPOCH) * 1000.0 - ms) < 1.0 for t, ms in boot_ms)   # epoch + firmware time
    dump = subprocess.run([sys.executable, os.path.join(BIN, "mavlogdump.py"), "--types", "PARAM_VALUE", b.tlog],
                          capture_output=True, text=True, timeout=60)
    assert dump.returncode == 0 and "GC_BT" in dump.stdout

    # restart on the same EEPROM: the saved values are back, the others from the defaults file
    b = Bench(tmp_path, tag="second")
    try:
        res = run_gcs(b.gcs_port, [{"op": "read", "name": "GC_BT"}, {"op": "read", "name": "OPEN_LIMIT"},
                                   {"op": "read", "name": "GC_TDASH"}])
    finally:
        b.stop()
    assert [r["value"][1] for r in res[:3]] == [pytest.approx(0.6), pytest.approx(0.9), 5.0]

    # corrupted EEPROM: boots on defaults, says so, never on garbage
    data = bytearray(ee.read_bytes())
    data[20] ^= 0xFF
    ee.write_bytes(bytes(data))
    b = Bench(tmp_path, tag="third")
    try:
        res = run_gcs(b.gcs_port, [{"op": "read", "name": "GC_BT"}, {"op": "read", "name": "OPEN_LIMIT"},
                                   {"op": "wait_text", "contains": "EEPROM corrupt", "timeout": 5},
                                   {"op": "sleep", "seconds": 3.0},     # > PARAM_SAVE_S: image rewritten
                                   {"op": "collect", "seconds": 2.5, "types": ["NAMED_VALUE_FLOAT", "HEARTBEAT"]},
                                   {"op": "cmd", "command": USER_1, "params": [5]},          # fault reset
                                   {"op": "wait_text", "contains": "EEPROM fault reset", "timeout": 5},
                                   {"op": "wait_text", "contains": "fault cleared params_fault", "timeout": 5},
                                   {"op": "collect", "seconds": 2.5, "types": ["NAMED_VALUE_FLOAT", "HEARTBEAT"]}])
    finally:
        b.stop()
    assert res[0]["value"][1] == pytest.approx(0.5) and res[1]["value"][1] == 1.0
    assert res[2]["text"], texts(res)
    params_fault = 1 << 21
    fw_before = [m["value"] for m in res[4]["seen"]["NAMED_VALUE_FLOAT"] if m["name"] == "fw_faults"]
    fw_after = [m["value"] for m in res[8]["seen"]["NAMED_VALUE_FLOAT"] if m["name"] == "fw_faults"]
    assert fw_before and all(int(v) & params_fault for v in fw_before)     # raised after the rewrite too
    assert res[5]["result"] == mavlink.MAV_RESULT_ACCEPTED and res[6]["text"] and res[7]["text"], texts(res)
    assert fw_after and not any(int(v) & params_fault for v in fw_after)
    # HEARTBEAT says it too: CRITICAL while the store's fault is latched, STANDBY (stopped) once reset
    hb_before = [m["system_status"] for m in res[4]["seen"]["HEARTBEAT"]]
    hb_after = [m["system_status"] for m in res[8]["seen"]["HEARTBEAT"]]
    assert hb_before and all(s == mavlink.MAV_STATE_CRITICAL for s in hb_before), hb_before
    assert hb_after and hb_after[-1] == mavlink.MAV_STATE_STANDBY, hb_after
    assert (tmp_path / "ee.bin.bad").read_bytes() == bytes(data)


def test_signed_link_on_the_real_firmware(tmp_path):
    key = os.urandom(32)
    b = Bench(tmp_path, key=key, tag="signed")
    try:
        res = run_gcs(b.gcs_port, [{"op": "set", "name": "GC_BT", "value": 0.6, "type": 9, "timeout": 2},
                                   {"op": "cmd", "command": USER_1, "params": [1], "timeout": 2},
                                   {"op": "read", "name": "GC_BT"}])
        signed = run_gcs(b.gcs_port, [{"op": "set", "name": "GC_BT", "value": 0.6, "type": 9},
                                      {"op": "cmd", "command": USER_1, "params": [1]}], key=key)
    finally:
        b.stop()
    assert res[0]["value"] is None and res[1]["result"] is None     # unsigned: refused
    assert res[2]["value"][1] == pytest.approx(0.5)                   # reads stay open
    assert signed[0]["value"][1] == pytest.approx(0.6) and signed[1]["result"] == mavlink.MAV_RESULT_ACCEPTED


def test_relay_accepts_only_loopback_endpoints():
    from hil.mavlink_relay import parse_endpoint
    assert parse_endpoint("udpout:127.0.0.1:14550") == ("udpout", "127.0.0.1", 14550)
    assert parse_endpoint("udpin:127.0.0.2:14551") == ("udpin", "127.0.0.2", 14551)
    for bad in ("udpout:192.168.1.5:14550", "udpout:0.0.0.0:14550", "udpout:::1:14550", "tcp:127.0.0.1:1",
                "udpout:127.0.0.1:0"):
        with pytest.raises(ValueError):
            parse_endpoint(bad)


def test_relay_fans_out_to_several_ground_stations_and_back(tmp_path):
    from hil.mavlink_relay import MavlinkRelay
    from hil.netns import Namespace
    with Namespace() as ns:
        with ns.inside():
            fw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)     # stands for the firmware's udpout
            fw.bind(("127.0.0.1", 0))
        fw.settimeout(5)
        gcs = []
        for _ in range(2):
            g = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            g.bind(("127.0.0.1", 0))
            g.settimeout(5)
            gcs.append(g)
        relay = MavlinkRelay(ns.name, 14570, [f"udpout:127.0.0.1:{g.getsockname()[1]}" for g in gcs]).start()
        try:
            # the namespace's 127.0.0.1:14570 is not the host's: only the relay joins them
            fw.sendto(b"from-firmware", ("127.0.0.1", 14570))
            got = [g.recvfrom(100) for g in gcs]
            assert [d for d, _ in got] == [b"from-firmware"] * 2
            gcs[1].sendto(b"from-gcs", got[1][1])
            assert fw.recvfrom(100)[0] == b"from-gcs"
            for _ in range(100):       # the relay thread counts right after its sendto returns
                if relay.counters["to_firmware"]:
                    break
                time.sleep(0.01)
            assert relay.counters == {"to_gcs": 2, "to_firmware": 1, "dropped": 0}
        finally:
            relay.stop()
            fw.close()
            for g in gcs:
                g.close()
