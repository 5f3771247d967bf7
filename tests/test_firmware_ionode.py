"""The fake I/O node of tests/support/fake_io_node.py against the DBC: its frames decode with
cantools, and its fault injection changes what is sent."""
from __future__ import annotations

import can
import cantools
import pytest

from governor_fw.hal import codec
from governor_fw.hal.analog import ma_to_count
from tests.support.fake_io_node import DBC, RATED_COUNT, FakeIoNode


# -- the fake node's own frames agree with the database ------------------------------------
@pytest.fixture(scope="module")
def db():
    return cantools.database.load_file(str(DBC))


def test_fake_node_frames_decode_with_cantools(db):
    node = FakeIoNode("fake-node-selftest")
    rx = can.Bus(interface="virtual", channel="fake-node-selftest", ignore_config=True)
    try:
        node.gate = ma_to_count(12.0)
        node.di = codec.DI_BREAKER_CLOSED | (codec.MODE_REQ_POWER << codec.DI_MODE_SHIFT)
        node.di2 = codec.DI2_ESTOP_RESET
        node.power_sp = codec.power_setpoint_to_raw(0.8)
        node._answer(70000)     # tag wraps: 70000 mod 65536 = 4464
        got = {}
        while (m := rx.recv(0.1)) is not None:
            got[m.arbitration_id] = db.decode_message(m.arbitration_id, m.data)
        assert set(got) == {codec.ID_TPDO1, codec.ID_TPDO2, codec.ID_TPDO3, codec.ID_TPDO4}
        assert all(v["Tick"] == 70000 % 65536 for v in got.values())
        assert got[codec.ID_TPDO1]["GateStroke"] == pytest.approx(12.0, abs=24 / 65535)
        assert got[codec.ID_TPDO2]["UnitFreqCount"] == RATED_COUNT
        t3 = got[codec.ID_TPDO3]
        assert t3["GenBreakerClosed"] == 1 and t3["EstopReset"] == 1 and t3["StartRequest"] == 0
        assert str(t3["ControlModeRequest"]) == "power"
        assert got[codec.ID_TPDO4]["PowerSetpoint"] == pytest.approx(0.8, abs=1 / 16384)
        assert got[codec.ID_TPDO4]["FreqSetpoint"] == pytest.approx(1.0, abs=1 / 32768)
    finally:
        rx.shutdown()
        node.close()


def test_fake_node_fault_injection_changes_what_is_sent():
    node = FakeIoNode("fake-node-faults")
    rx = can.Bus(interface="virtual", channel="fake-node-faults", ignore_config=True)
    try:
        node.drop[1] = {codec.ID_TPDO2}
        node.duplicate[1] = {codec.ID_TPDO4}
        node.bad_length[1] = codec.ID_TPDO3
        node._answer(1)
        frames = []
        while (m := rx.recv(0.05)) is not None:
            frames.append((m.arbitration_id, m.dlc))
        ids = [f[0] for f in frames]
        assert codec.ID_TPDO2 not in ids
        assert ids.count(codec.ID_TPDO4) == 2
        assert (codec.ID_TPDO3, 7) in frames
    finally:
        rx.shutdown()
        node.close()
