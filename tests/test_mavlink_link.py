"""The MAVLink endpoint against a separate pymavlink ground-station process.

Here the endpoint is driven by a small service loop in the test (firmware time
advanced 20 ms per call), so that each protocol rule is checked in isolation;
tests/test_mavlink_firmware.py runs the same ground station against the real
`governor-fw run` process.
"""

from __future__ import annotations

import math
import os
import socket
import threading
import time

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

from governor_fw.control.governor import CMD_ALGORITHM_ANALOG, CMD_START, EV_RECONFIGURED, \
    GovernorInputs, GovernorLaw, GovernorOutputs  # noqa: E402
from governor_fw.control import modes  # noqa: E402
from governor_fw.kernel.mailbox import Mailbox  # noqa: E402
from governor_fw.params import COUNT, PARAMS, ParamStore  # noqa: E402
from governor_fw.params.mapping import apply_live, governor_config, validator  # noqa: E402
from governor_fw.telemetry.link import (CMD_POWER_SETPOINT, FirmwareSnapshot, MavlinkLink, load_key,  # noqa: E402
                                        parse_url)
from tests.support.mavlink_gcs import run_gcs  # noqa: E402
from tests.support.ports import free_port  # noqa: E402

USER_1, USER_2, USER_3, USER_4 = 31010, 31011, 31012, 31013


class Loop:
    """The endpoint plus a stand-in super-loop in a thread (firmware time +20 ms per call). With a
    law it does what the firmware does: the law's validator on the store at boot, the live
    parameters into the law when the store's generation moves (app.Firmware.background)."""

    def __init__(self, tmp_path, *, key=None, law=False, parm=None, hold=None):
        self.port = free_port()
        self.hold = hold       # a kernel TickHold: the loop holds before its tick as Firmware.hold_before
        self.store = ParamStore.boot(str(tmp_path / "ee.bin"), parm)
        self.mailbox = Mailbox(8)
        self.law = GovernorLaw(governor_config(self.store)) if law else None
        if self.law is not None:
            self.store.validator = validator(self.law.config.period)
        self.generation = self.store.generation
        keyfile = None
        if key is not None:
            keyfile = tmp_path / "key.bin"
            keyfile.write_bytes(key)
        self.tlog = str(tmp_path / "t.tlog")
        self.link = MavlinkLink(self.store, f"udpout:127.0.0.1:{self.port}", post_command=self.mailbox.post,
                                tlog_path=self.tlog, key_path=str(keyfile) if keyfile else None, hold=hold)
        self.snap = FirmwareSnapshot(GovernorInputs(), GovernorOutputs())
        self.now = 0.0
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        passes = 0
        while not self._stop.is_set():
            if self.hold is not None and self.hold.due(self.snap.k + 1):
                self.hold.held_at = self.snap.k + 1       # held: time stands still, only the link runs
                self.link.service(self.now, self.snap)
                time.sleep(0.002)
                passes += 1
                if passes % 100 == 0:                     # Firmware.hold_before's heartbeat while held
                    self.link.request_heartbeat()
                continue
            if self.hold is not None:
                self.hold.held_at = -1
            self.now += 0.02
            self.snap.k += 1
            self.link.service(self.now, self.snap)
            if self.law is not None and self.store.generation != self.generation:
                self.generation = self.store.generation
                apply_live(self.law, self.store)
            self.store.service(self.now)
            time.sleep(0.002)

    def fetch(self) -> tuple[int, float]:
        """What the control task takes from the mailbox: (code, value)."""
        code = self.mailbox.fetch()
        return code, (self.mailbox.value if code else 0.0)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self.thread.join(5)
        self.link.close()


def texts(res):
    return res[-1]["texts"]


def test_url_and_key_validation(tmp_path):
    assert parse_url("udpout:127.0.0.1:14550") == ("udpout", "127.0.0.1", 14550)
    for bad in ("udpout:10.0.0.1:14550", "tcp:127.0.0.1:5760", "udpout:localhost:1", "udpin:127.0.0.1:0", "x"):
        with pytest.raises(ValueError):
            parse_url(bad)
    (tmp_path / "k").write_bytes(b"\x01" * 32)
    assert load_key(str(tmp_path / "k")) == b"\x01" * 32
    (tmp_path / "h").write_text("ab" * 32 + "\n")
    assert load_key(str(tmp_path / "h")) == b"\xab" * 32
    (tmp_path / "bad").write_text("short")
    with pytest.raises(ValueError, match="bad"):
        load_key(str(tmp_path / "bad"))


def test_the_real_link_and_the_null_link_implement_the_declared_link_protocol():
    """telemetry/interface.py holds the contract: what the firmware calls on its link, and the
    snapshot record the link reads (the firmware's one snapshot, governor_fw/snapshot.py)."""
    from governor_fw import app
    from governor_fw.telemetry.interface import Link, NullLink
    link = MavlinkLink(ParamStore(), f"udpout:127.0.0.1:{free_port()}")
    try:
        assert isinstance(link, Link) and "mavlink rx 0 tx 0" in link.summary()
    finally:
        link.close()
    null = NullLink()
    assert isinstance(null, Link)
    null.service(0.0, FirmwareSnapshot(GovernorInputs(), GovernorOutputs()))
    null.close()
    assert null.summary() == ""
    assert not isinstance(object(), Link)
    assert app.NullLink is NullLink and app.FirmwareSnapshot is FirmwareSnapshot   # one of each, not two


def test_param_protocol_list_read_set(tmp_path):
    with Loop(tmp_path) as lp:
        res = run_gcs(lp.port, [
            {"op": "list"},
            {"op": "read", "name": "GC_BT"},
            {"op": "read", "index": 0},
            {"op": "set", "name": "GC_BT", "value": 0.7, "type": 9},
            {"op": "read", "name": "GC_BT"},
            {"op": "set", "name": "GOV_ALGO", "value": 2, "type": 6},
            {"op": "set", "name": "CTRL_MODE", "value": 2, "type": 9},   # REAL32 for an int: integral, taken
        ])
    lst = res[0]
    assert lst["count"] == COUNT and len(lst["params"]) == COUNT
    for i, d in enumerate(PARAMS):
        name, value, ptype, count = lst["params"][str(i)]
        assert name == d.name and count == COUNT
        assert ptype == (mavlink.MAV_PARAM_TYPE_REAL32 if d.ptype == "float32" else mavlink.MAV_PARAM_TYPE_INT32)
        assert value == pytest.approx(d.default, rel=1e-6, abs=1e-9)
    gc = PARAMS.index(next(d for d in PARAMS if d.name == "GC_BT"))
    assert res[1]["value"][0] == "GC_BT" and res[1]["value"][4] == gc
    assert res[2]["value"][0] == PARAMS[0].name and res[2]["value"][4] == 0
    assert res[3]["value"][1] == pytest.approx(0.7) and res[4]["value"][1] == pytest.approx(0.7)
    assert res[5]["value"][1] == 2.0 and res[5]["value"][2] == mavlink.MAV_PARAM_TYPE_INT32
    assert res[6]["value"][1] == 2.0 and res[6]["value"][2] == mavlink.MAV_PARAM_TYPE_INT32
    assert lp.store.get("GC_BT") == 0.7 and lp.store.get("GOV_ALGO") == 2 and lp.store.get("CTRL_MODE") == 2
    assert ParamStore.boot(str(tmp_path / "ee.bin")).get("GC_BT") == 0.7  # saved by the background work


@pytest.mark.parametrize("name,value,ptype,why", [
    ("GC_BT", math.nan, 9, "finite"),
    ("GC_BT", math.inf, 9, "finite"),
    ("GC_BT", 99.0, 9, "outside"),
    ("GC_BT", 0.7, 6, "type must be REAL32"),
    ("GOV_ALGO", 1.5, 6, "not an integer"),
    ("GOV_ALGO", 7, 6, "outside"),
    ("GATE_MIN", 1.0, 9, "GATE_MIN must be < GATE_MAX"),
    ("GOV_ALGO", 1, 2, "type must be INT32"),          # MAV_PARAM_TYPE_UINT16
    ("GOV_ALGO", 2.5, 9, "not an integer"),
])
def test_param_set_refused_echoes_old_value(tmp_path, name, value, ptype, why):
    with Loop(tmp_path) as lp:
        old = lp.store.get(name)
        res = run_gcs(lp.port, [{"op": "set", "name": name, "value": value, "type": ptype},
                                {"op": "wait_text", "contains": why, "timeout": 3}])
        assert lp.link.counters["param_set_refused"] == 1
    assert res[0]["value"][0] == name and res[0]["value"][1] == pytest.approx(old)
    assert res[1]["text"] is not None, texts(res)
    assert lp.store.get(name) == old and not lp.store.saved[PARAMS.index(next(d for d in PARAMS if d.name == name))]


def test_unknown_param_and_law_rules(tmp_path):
    with Loop(tmp_path, law=True) as lp:
        res = run_gcs(lp.port, [
            {"op": "set", "name": "NO_SUCH_PARAM", "value": 1.0, "type": 9, "timeout": 1.0},
            {"op": "wait_text", "contains": "unknown NO_SUCH_PARAM", "timeout": 3},
            # the law's own cross-field rule (derivative on the stroke droop) refuses this one
            {"op": "set", "name": "GC_TN", "value": 20.0, "type": 9},
        ])
        assert lp.store.get("GC_TN") == 0.0
    assert res[0]["value"] is None and res[1]["text"]
    assert res[2]["value"][1] == 0.0
    assert any("GovernorConfig" in t for t in texts(res)), texts(res)


def test_commands_and_refusals(tmp_path):
    with Loop(tmp_path) as lp:
        res = run_gcs(lp.port, [
            {"op": "cmd", "command": USER_1, "params": [1]},          # start: stopped -> accepted
            {"op": "cmd", "command": USER_2, "params": [2]},          # power control: breaker open
            {"op": "cmd", "command": USER_3, "params": [0.5, 0.0]},   # Pc with breaker open (X0 0: unchanged)
            {"op": "cmd", "command": USER_1, "params": [9]},          # unknown unit command
            {"op": "cmd", "command": USER_4, "params": [3]},          # algorithm -> accepted
            {"op": "cmd", "command": 42424, "params": [0]},           # not a command of ours
            {"op": "cmd", "command": USER_1, "params": [1], "target_system": 7, "timeout": 1.0},  # foreign
        ])
        codes = [lp.fetch() for _ in range(3)]
        lp.snap.outputs.mode = modes.MODE_GRID_OPENING
        res2 = run_gcs(lp.port, [{"op": "cmd", "command": USER_1, "params": [1]},     # start while running
                                 {"op": "cmd", "command": USER_3, "params": [0.5, math.nan]}])
        pc = lp.fetch()
        assert lp.link.counters["rx_foreign"] >= 1
    r = [x.get("result") for x in res[:7]]
    assert r == [mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_TEMPORARILY_REJECTED,
                 mavlink.MAV_RESULT_TEMPORARILY_REJECTED, mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_ACCEPTED,
                 mavlink.MAV_RESULT_UNSUPPORTED, None]
    assert codes == [(CMD_START, 0.0), (CMD_ALGORITHM_ANALOG, 0.0), (0, 0.0)]
    assert [x["result"] for x in res2[:2]] == [mavlink.MAV_RESULT_TEMPORARILY_REJECTED, mavlink.MAV_RESULT_ACCEPTED]
    assert pc == (CMD_POWER_SETPOINT, 0.5)
    assert any("breaker open" in t for t in texts(res))


def test_full_mailbox_is_temporarily_rejected(tmp_path):
    with Loop(tmp_path) as lp:
        while lp.mailbox.post(CMD_START):
            pass
        res = run_gcs(lp.port, [{"op": "cmd", "command": USER_1, "params": [1]}])
    assert res[0]["result"] == mavlink.MAV_RESULT_TEMPORARILY_REJECTED


def test_malformed_and_foreign_packets_are_ignored_and_counted(tmp_path):
    other = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    foreign_set = other.param_set_encode(9, 1, b"GC_BT", 0.9, 9).pack(other).hex()
    with Loop(tmp_path) as lp:
        res = run_gcs(lp.port, [
            {"op": "raw", "hex": "fd" + "ff" * 30},           # a MAVLink 2 start byte, then garbage
            {"op": "raw", "hex": "00112233445566778899"},
            {"op": "raw", "hex": foreign_set},                 # PARAM_SET for system 9
            {"op": "set", "name": "GC_BT", "value": 0.6, "type": 9},
        ])
        c = dict(lp.link.counters)
    assert c["rx_malformed"] >= 2 and c["rx_foreign"] == 1
    assert res[3]["value"][1] == pytest.approx(0.6)    # the link still works
    assert lp.store.get("GC_BT") == 0.6


def test_ground_station_sysid_filter(tmp_path):
    parm = tmp_path / "d.parm"
    parm.write_text("MAV_GCS_SYSID 200\n")
    with Loop(tmp_path, parm=str(parm)) as lp:
        res = run_gcs(lp.port, [{"op": "set", "name": "GC_BT", "value": 0.6, "type": 9, "timeout": 1.5}], sysid=255)
        assert res[0]["value"] is None and lp.store.get("GC_BT") == 0.5 and lp.link.counters["rx_foreign"] >= 1
        res = run_gcs(lp.port, [{"op": "set", "name": "GC_BT", "value": 0.6, "type": 9}], sysid=200)
        assert res[0]["value"][1] == pytest.approx(0.6)


def test_signing_refuses_unsigned_set_and_command(tmp_path):
    key = bytes(range(32))
    with Loop(tmp_path, key=key) as lp:
        unsigned = run_gcs(lp.port, [
            {"op": "list"},                                                          # reads stay open
            {"op": "set", "name": "GC_BT", "value": 0.6, "type": 9, "timeout": 1.5},
            {"op": "cmd", "command": USER_1, "params": [1], "timeout": 1.5}])
        assert lp.link.counters["rx_unsigned_refused"] == 2
        assert unsigned[0]["count"] == COUNT
        assert unsigned[1]["value"] is None and unsigned[2]["result"] is None
        assert lp.store.get("GC_BT") == 0.5 and len(lp.mailbox) == 0
        signed = run_gcs(lp.port, [{"op": "set", "name": "GC_BT", "value": 0.6, "type": 9},
                                   {"op": "cmd", "command": USER_1, "params": [1]}], key=key)
        assert signed[0]["value"][1] == pytest.approx(0.6) and signed[1]["result"] == mavlink.MAV_RESULT_ACCEPTED
        wrong = run_gcs(lp.port, [{"op": "set", "name": "GC_BT", "value": 0.8, "type": 9, "timeout": 1.5}],
                        key=b"\x07" * 32)
        assert wrong[0]["value"] is None and lp.store.get("GC_BT") == 0.6


def test_telemetry_status_heartbeat_and_tlog(tmp_path):
    with Loop(tmp_path) as lp:
        lp.snap.inputs.speed = lp.snap.outputs.speed = 1.02

        def trip():
            lp.snap.outputs.faults = 1 << 10            # overspeed latched, while the GCS listens
        timer = threading.Timer(1.5, trip)
        timer.start()
        res = run_gcs(lp.port, [{"op": "collect", "seconds": 2.0,
                                 "types": ["HEARTBEAT", "SYSTEM_TIME", "NAMED_VALUE_FLOAT", "DEBUG_FLOAT_ARRAY",
                                           "STATUSTEXT"]},
                                {"op": "wait_text", "contains": "FAULT OVERSPEED", "timeout": 5},
                                {"op": "wait_field", "type": "HEARTBEAT", "field": "system_status",
                                 "value": mavlink.MAV_STATE_CRITICAL, "timeout": 5},
                                {"op": "set", "name": "TLM_RATE_HZ", "value": 0.0, "type": 9},
                                {"op": "sleep", "seconds": 0.3},
                                {"op": "collect", "seconds": 1.0, "types": ["NAMED_VALUE_FLOAT"]}])
        now = lp.now
    timer.join()
    seen, counts = res[0]["seen"], res[0]["counts"]
    # the heartbeat after the trip says CRITICAL: waited for after the FAULT text, not taken from a
    # wall-clock window (a loaded machine fired the 1.5 s trip timer after the 2 s collect ended)
    hb = res[2]["message"]
    assert hb is not None and hb["type"] == mavlink.MAV_TYPE_GENERIC
    assert 1 <= counts["HEARTBEAT"] < 30          # 1 Hz of firmware time (10x faster than wall here)
    st = seen["SYSTEM_TIME"][-1]
    assert st["time_boot_ms"] % 20 == 0 and st["time_unix_usec"] == st["time_boot_ms"] * 1000
    nvf = {m["name"] for m in seen["NAMED_VALUE_FLOAT"]}
    assert {"speed", "gate", "gate_cmd", "blade", "power", "head", "error", "mode", "faults"} <= nvf
    assert seen["DEBUG_FLOAT_ARRAY"][-1]["array_id"] == 1
    assert any("FAULT OVERSPEED" in t for t in texts(res))
    assert res[5]["counts"].get("NAMED_VALUE_FLOAT", 0) == 0     # rate 0 = telemetry off, applied live

    # the tlog: both directions, firmware time stamps, readable by pymavlink
    log = mavutil.mavlink_connection(lp.tlog)
    types, stamps, from_gcs = set(), [], 0
    while True:
        m = log.recv_match()
        if m is None:
            break
        types.add(m.get_type())
        stamps.append(m._timestamp)
        from_gcs += m.get_srcSystem() == 255
    assert {"HEARTBEAT", "SYSTEM_TIME", "NAMED_VALUE_FLOAT", "STATUSTEXT", "PARAM_SET", "PARAM_VALUE"} <= types
    assert from_gcs >= 1 and stamps == sorted(stamps) and 0 <= stamps[0] and stamps[-1] <= now + 1e-6


def test_slow_link_drops_and_counts_never_queues(tmp_path):
    store = ParamStore()
    store.set("TLM_RATE_HZ", 50.0)
    port = free_port()
    link = MavlinkLink(store, f"udpout:127.0.0.1:{port}")
    snap = FirmwareSnapshot(GovernorInputs(), GovernorOutputs())
    for i in range(200):       # nobody listens: sends fail or go nowhere, never block
        link.statustext(6, f"event {i}")
        link.service(i * 0.02, snap)
    assert link.counters["status_dropped"] == 0
    for i in range(100):       # a burst beyond the fixed queue: oldest dropped, counted
        link.statustext(6, f"burst {i}")
    assert link.counters["status_dropped"] == 100 - 32
    link.close()


def test_live_parameter_takes_effect_bumplessly_at_next_tick(tmp_path):
    """A gain change on a running law: the gate command stays continuous, the new gain acts."""
    slew = tmp_path / "slew.parm"
    slew.write_text("GATE_RATE_MAX 0.2\n")        # the crude rig has no servomotor: a 5 s stroke keeps it quiet
    with Loop(tmp_path, law=True, parm=str(slew)) as lp:
        law = lp.law
        inp = GovernorInputs(speed=0.0, gate=0.0, breaker_closed=False)
        cmd = []
        # start the unit in open loop: speed follows the gate crudely
        for k in range(3000):
            inp.start_request = k == 1
            out = law.step(inp)
            inp.gate = out.gate_cmd
            inp.speed = min(1.2, inp.speed + 0.02 * (out.gate_cmd * 4.0 - inp.speed) * 0.5)
            if out.mode == modes.MODE_NO_LOAD and k > 2000:
                break
        assert out.mode == modes.MODE_NO_LOAD
        kp_before = out.kp
        y_before = out.gate_cmd
        stop = threading.Event()
        res = run_gcs(lp.port, [{"op": "set", "name": "NL_BT", "value": 0.25, "type": 9}])
        assert res[0]["value"][1] == pytest.approx(0.25)
        deadline = time.monotonic() + 5
        while not law.reconfigure_pending and time.monotonic() < deadline:
            time.sleep(0.01)          # the background pass stages it through law.reconfigure
        assert law.reconfigure_pending and law.config.no_load_temporary_droop == 0.5
        out = law.step(inp)           # ... and the next tick takes it over
        stop.set()
    assert out.events & EV_RECONFIGURED and law.config.no_load_temporary_droop == 0.25
    assert out.kp == pytest.approx(2.0 * kp_before)        # Kp = (T_d + T_n)/(b_t T_d)
    assert abs(out.gate_cmd - y_before) < 0.01             # bumpless: no jump at the change


def test_storage_commands_save_and_wipe(tmp_path):
    with Loop(tmp_path) as lp:
        res = run_gcs(lp.port, [
            {"op": "set", "name": "GC_BT", "value": 0.6, "type": 9},
            {"op": "cmd", "command": 245, "params": [1]},     # MAV_CMD_PREFLIGHT_STORAGE: save now
        ])
        assert ParamStore.boot(str(tmp_path / "ee.bin")).get("GC_BT") == 0.6
        lp.snap.outputs.mode = modes.MODE_NO_LOAD
        res += run_gcs(lp.port, [{"op": "cmd", "command": 245, "params": [2]}])      # wipe while running
        lp.snap.outputs.mode = modes.MODE_STOPPED
        res += run_gcs(lp.port, [{"op": "cmd", "command": 245, "params": [2]},       # wipe when stopped
                                 {"op": "read", "name": "GC_BT"}])
        deadline = time.monotonic() + 5
        while lp.store.dirty and time.monotonic() < deadline:
            time.sleep(0.05)
    assert [res[1]["result"], res[3]["result"], res[5]["result"]] == [
        mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_TEMPORARILY_REJECTED, mavlink.MAV_RESULT_ACCEPTED]
    assert res[6]["value"][1] == pytest.approx(0.5)
    s = ParamStore.boot(str(tmp_path / "ee.bin"))
    assert s.get("GC_BT") == 0.5 and not any(s.saved) and s.faults == 0


def test_heartbeat_status_follows_mode_and_faults(tmp_path):
    """system_status: STANDBY stopped, ACTIVE running, CRITICAL with a governor fault or a latched
    firmware fault, EMERGENCY in emergency stop; custom_mode = the governor mode."""
    from governor_fw.hal import faults as hal_faults
    cases = [  # (mode, law faults, governor_fault DO, firmware faults) -> system_status
        (modes.MODE_STOPPED, 0, False, 0, mavlink.MAV_STATE_STANDBY),
        (modes.MODE_NO_LOAD, 0, False, 0, mavlink.MAV_STATE_ACTIVE),
        (modes.MODE_GRID_POWER, 0, False, hal_faults.AI_WARNING, mavlink.MAV_STATE_ACTIVE),   # not a fault state
        (modes.MODE_GRID_POWER, 1 << 2, True, 0, mavlink.MAV_STATE_CRITICAL),                 # gate feedback lost
        (modes.MODE_NO_LOAD, 0, False, hal_faults.PLANT_LOST, mavlink.MAV_STATE_CRITICAL),
        (modes.MODE_EMERGENCY_STOP, 0, False, 0, mavlink.MAV_STATE_EMERGENCY),
    ]
    store = ParamStore()
    link = MavlinkLink(store, f"udpout:127.0.0.1:{free_port()}")
    snap = FirmwareSnapshot(GovernorInputs(), GovernorOutputs())
    got = []
    for mode, lf, gf, fw, _want in cases:       # the encoded HEARTBEAT of each state
        o = snap.outputs
        o.mode, o.faults, o.governor_fault, o.emergency_shutdown = mode, lf, gf, mode == modes.MODE_EMERGENCY_STOP
        snap.faults = fw
        got.append(link.stream.heartbeat(snap).to_dict())
    link.close()
    # and over the wire, as a ground station sees it, for the two states no other test reaches
    with Loop(tmp_path) as lp:
        for mode, lf, gf, fw, _want in (cases[0], cases[-1]):
            o = lp.snap.outputs
            o.mode, o.emergency_shutdown = mode, mode == modes.MODE_EMERGENCY_STOP
            res = run_gcs(lp.port, [{"op": "collect", "seconds": 0.5, "types": ["HEARTBEAT"]}])
            assert res[0]["seen"]["HEARTBEAT"][-1] == {k: v for k, v in got[cases.index((mode, lf, gf, fw, _want))].items()
                                                       if k in res[0]["seen"]["HEARTBEAT"][-1]}
    for (mode, _lf, _gf, _fw, want), hb in zip(cases, got):
        assert (hb["custom_mode"], hb["system_status"]) == (mode, want), (mode, hb)
        armed = bool(hb["base_mode"] & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        assert armed == (mode not in (modes.MODE_STOPPED, modes.MODE_EMERGENCY_STOP))
        assert hb["type"] == mavlink.MAV_TYPE_GENERIC


def test_every_law_event_has_a_status_text():
    from governor_fw.control import governor as gov
    from governor_fw.telemetry.link import EVENT_TEXT
    texted = {bit for bit, _sev, _text in EVENT_TEXT}
    # reported otherwise: the mode change as "mode X", faults as "FAULT x" / "fault cleared x",
    # an accepted command by its COMMAND_ACK, a self-tuning retune (up to one per RLS sample, too
    # many for text) by the active gains kp/ti in the DEBUG_FLOAT_ARRAY telemetry
    other = {modes.EV_MODE_CHANGE, gov.EV_FAULT_RAISED, gov.EV_FAULT_CLEARED, gov.EV_COMMAND_ACCEPTED,
             gov.EV_STUNE_RETUNED}
    for mod in (modes, gov):
        for name in dir(mod):
            if name.startswith("EV_"):
                bit = getattr(mod, name)
                assert bit in texted or bit in other, name


def _flood(link, snap, ticks: int, *, request_list=None) -> list[int]:
    """Drive the link as a super-loop would, with more to send than a slow link can carry:
    telemetry at 50 Hz (NAMED_VALUE_FLOAT + DEBUG_FLOAT_ARRAY every tick), 60 status texts and
    (optionally) a parameter-list request every tick.  Returns the packets handed to the socket
    per service call (the tlog records every one)."""
    per_call = []
    for k in range(ticks):
        for n in range(60):
            link.statustext(6, f"event {k}.{n}")
        if request_list is not None:
            request_list()
        before = link.transport.tlog.records - link.counters["rx_packets"]
        snap.k = k
        link.service(k * 0.02, snap)
        per_call.append(link.transport.tlog.records - link.counters["rx_packets"] - before)
        assert len(link._status) <= 32 and len(link._replies) <= 32
    return per_call


def test_receiver_that_never_reads_does_not_block_or_queue(tmp_path):
    """A ground station that never reads (its socket buffer full after a few packets): each
    service call hands at most its budget to the socket and returns, the queues stay at their
    fixed size, what does not fit is dropped and counted."""
    from governor_fw.telemetry import link as tlink
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 2048)
    rx.bind(("127.0.0.1", 0))                         # bound, never read
    store = ParamStore()
    store.set("TLM_RATE_HZ", 50.0)
    link = MavlinkLink(store, f"udpout:127.0.0.1:{rx.getsockname()[1]}", tlog_path=str(tmp_path / "t.tlog"))
    snap = FirmwareSnapshot(GovernorInputs(), GovernorOutputs())
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    req = gcs.param_request_list_encode(1, 1).pack(gcs)
    try:
        per_call = _flood(link, snap, 300, request_list=lambda: rx.sendto(req, link.transport.sock.getsockname()))
    finally:
        link.close()
        rx.close()
    c = link.counters
    assert max(per_call) == tlink._MAX_TX_PACKETS and min(per_call) > 0
    assert c["status_dropped"] >= 300 * (60 - 32) and c["tx_dropped"] > 0
    assert c["tx_packets"] == sum(per_call)          # the socket took them; the receiver drops them
    assert c["rx_packets"] == 300                    # and the link still hears the ground station


def test_socket_refusing_to_send_is_dropped_and_counted(tmp_path):
    """The socket's own buffer full (EAGAIN): a never-reading receiver on an AF_UNIX datagram
    socket backs up after a few packets; every refused send is dropped and counted, none raises."""
    path = str(tmp_path / "gcs.sock")
    rx = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    rx.bind(path)                                     # never read
    store = ParamStore()
    store.set("TLM_RATE_HZ", 50.0)
    link = MavlinkLink(store, "udpout:127.0.0.1:9", tlog_path=str(tmp_path / "t.tlog"))
    link.transport.sock.close()
    tx = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    tx.setblocking(False)
    link.transport.sock, link.transport.peer = tx, path
    snap = FirmwareSnapshot(GovernorInputs(), GovernorOutputs())
    try:
        per_call = _flood(link, snap, 100)
    finally:
        link.close()
        rx.close()
    c = link.counters
    refused = sum(per_call) - c["tx_packets"]        # handed to the socket, refused by it
    assert max(per_call) <= 48 and c["tx_packets"] > 0
    assert refused > sum(per_call) // 2, (refused, c)
    assert c["tx_dropped"] >= refused                # each one counted (plus the budget's drops)


def test_forged_far_future_packet_does_not_lock_out_the_signed_station(tmp_path):
    """A packet on the ground station's stream (link 0, system 255, component 190), signed with a
    wrong key and stamped ten years ahead, sent to the link's socket: refused, and the legitimate
    signed station is still heard afterwards (pymavlink stores the stream timestamp before it
    checks the signature; issue 17, point 6). A *valid* signature still moves the stream on:
    a replay of an older timestamp is refused."""
    import time as _time
    key = bytes(range(32))
    with Loop(tmp_path, key=key) as lp:
        forger = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        forger.signing.secret_key = b"\x07" * 32
        forger.signing.link_id = 0
        forger.signing.timestamp = int((_time.time() + 10 * 365 * 86400 - 1420070400) * 100000)
        forger.signing.sign_outgoing = True
        target = ("127.0.0.1", lp.link.transport.sock.getsockname()[1])
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            for _ in range(3):
                tx.sendto(forger.param_set_encode(1, 1, b"GC_BT", 0.9, 9).pack(forger), target)
            _time.sleep(0.3)
            assert lp.store.get("GC_BT") == 0.5
            signed = run_gcs(lp.port, [{"op": "set", "name": "GC_BT", "value": 0.6, "type": 9},
                                       {"op": "cmd", "command": USER_1, "params": [1]}], key=key)
            assert signed[0]["value"] is not None and signed[0]["value"][1] == pytest.approx(0.6)
            assert signed[1]["result"] == mavlink.MAV_RESULT_ACCEPTED
            # a correctly signed packet with an old timestamp (a replay) is still refused
            replay = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
            replay.signing.secret_key = key
            replay.signing.link_id = 0
            replay.signing.timestamp = int((_time.time() - 30 - 1420070400) * 100000)
            replay.signing.sign_outgoing = True
            tx.sendto(replay.param_set_encode(1, 1, b"GC_BT", 0.7, 9).pack(replay), target)
            _time.sleep(0.3)
            assert lp.store.get("GC_BT") == 0.6
        finally:
            tx.close()


def test_flight_termination_is_an_estop_only_with_param1_exactly_1(tmp_path):
    """MAV_CMD_DO_FLIGHTTERMINATION: param1 = 1 is the emergency stop; 0.6 (or anything else but 1)
    is refused, as docs/MAVLINK.md says (issue 17, point 8)."""
    from governor_fw.control.governor import CMD_ESTOP
    with Loop(tmp_path) as lp:
        res = run_gcs(lp.port, [{"op": "cmd", "command": 185, "params": [0.6]},
                                {"op": "cmd", "command": 185, "params": [2]},
                                {"op": "cmd", "command": 185, "params": [1]}])
        first = lp.fetch()
        second = lp.fetch()
    assert [r["result"] for r in res[:3]] == [mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_DENIED,
                                              mavlink.MAV_RESULT_ACCEPTED]
    assert first == (CMD_ESTOP, 0.0) and second == (0, 0.0)


AUDIT = r"^k(\d+) 255/190 "


def test_every_accepted_change_and_command_is_told_with_its_tick_and_sender(tmp_path):
    """The audit texts (telemetry/audit.py): accepted PARAM_SET and commands, never refused ones."""
    import re
    with Loop(tmp_path, law=True) as loop:
        res = run_gcs(loop.port, [
            {"op": "set", "name": "NL_BT", "value": 0.6},
            {"op": "set", "name": "NL_BT", "value": 99.0},              # out of range: refused
            {"op": "cmd", "command": USER_4, "params": [1]},            # incremental: accepted
            {"op": "cmd", "command": USER_2, "params": [2]},            # breaker open: refused
            {"op": "cmd", "command": USER_3, "params": [float("nan"), 1.02]},
            {"op": "wait_text", "contains": "cmd 31012"},
        ])
    said = texts(res)
    sets = [t for t in said if re.match(AUDIT + "set ", t)]
    cmds = [t for t in said if re.match(AUDIT + "cmd ", t)]
    assert [t.split(" ", 2)[2] for t in sets] == ["set NL_BT=0.6"], said
    assert [t.split(" ", 2)[2] for t in cmds] == ["cmd 31013 1", "cmd 31012 nan 1.02"], said
    ticks = [int(re.match(AUDIT, t).group(1)) for t in sets + cmds]
    assert ticks == sorted(ticks) and ticks[0] >= 1      # the next tick of the pass that took each


def test_lockstep_hold_moves_on_command_and_acknowledges_the_tick_it_holds_at(tmp_path):
    """MAV_CMD_DO_PAUSE_CONTINUE against the hold record (kernel/hold.py): held before tick 0 at boot;
    continue to K answers IN_PROGRESS, then ACCEPTED with result_param2 = K once held there."""
    from governor_fw.kernel import TickHold
    pause = mavlink.MAV_CMD_DO_PAUSE_CONTINUE
    hold = TickHold(True)
    with Loop(tmp_path, hold=hold) as loop:
        res = run_gcs(loop.port, [
            {"op": "cmd", "command": pause, "params": [0]},            # pause: already held before 0
            {"op": "cmd", "command": pause, "params": [1, 25]},        # on to tick 25
            {"op": "collect", "types": ["COMMAND_ACK"], "seconds": 3.0},
            {"op": "cmd", "command": pause, "params": [1, 3]},         # tick 3 passed
            {"op": "cmd", "command": pause, "params": [1, 25.5]},      # not a tick
            {"op": "cmd", "command": pause, "params": [1, -1]},        # run free
        ])
    assert res[0]["result"] == mavlink.MAV_RESULT_ACCEPTED
    assert res[1]["result"] == mavlink.MAV_RESULT_IN_PROGRESS
    final = [(a["result"], a["result_param2"]) for a in res[2]["seen"]["COMMAND_ACK"]]
    assert final == [(mavlink.MAV_RESULT_ACCEPTED, 25)]
    assert res[3]["result"] == res[4]["result"] == mavlink.MAV_RESULT_DENIED
    assert res[5]["result"] == mavlink.MAV_RESULT_ACCEPTED and hold.at == -1
    # without --lockstep-hold the command is not one of the firmware's
    with Loop(tmp_path) as loop:
        res = run_gcs(loop.port, [{"op": "cmd", "command": pause, "params": [1, 100]}])
    assert res[0]["result"] == mavlink.MAV_RESULT_UNSUPPORTED
