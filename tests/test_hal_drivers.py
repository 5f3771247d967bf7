"""HAL: A/D (NAMUR NE 43), D/A, frequency capture, DI/DO, input process image
(tick tags, double buffer), bus specs, CAN controller (own-frame filter,
error survival, bounded transmit queue, bus log), socketcan (gated)."""
from __future__ import annotations

import os
import threading

import can
import pytest

from governor_fw.hal import codec
from governor_fw.hal import faults as F
from governor_fw.hal.analog import (AI_OK, AI_OPEN, AI_OVERRANGE, AI_WARNING, AnalogInput, AnalogOutput,
                                    count_to_ma, ma_to_count)
from governor_fw.hal.busspec import BusOpenError, BusSpecError, open_bus, parse_bus_spec
from governor_fw.hal.can_controller import CanController, TxMailbox
from governor_fw.hal.conditioning import SignalConditioning, ai_fault_bits
from governor_fw.hal.dio import DigitalInputs, DigitalOutputs
from governor_fw.hal.freq import FC_IMPLAUSIBLE, FC_NO_SIGNAL, FC_OK, FrequencyCapture
from governor_fw.hal.input_wait import InputWait
from governor_fw.hal.inputs import PDO1, PDO2, PDO3, PDO4, PDO_ALL, InputImage, InputRecord
from governor_fw.kernel import LOCKSTEP, Clock, InterruptController, IntervalTimer, SoftTimer
from tests.support.fake_wall_clock import FakeWall


# -- A/D ---------------------------------------------------------------------------------
@pytest.mark.parametrize("ma,status", [(0.0, AI_OPEN), (3.5, AI_OPEN), (3.6, AI_OPEN), (3.7, AI_WARNING),
                                       (3.9, AI_OK), (4.0, AI_OK), (12.0, AI_OK), (20.0, AI_OK),
                                       (20.4, AI_OK), (20.7, AI_WARNING), (21.0, AI_OVERRANGE),
                                       (24.0, AI_OVERRANGE)])
def test_adc_namur_bands(ma, status):
    ch = AnalogInput("gate", 0.0, 1.0)
    assert ch.update(ma_to_count(ma)) == status
    assert ch.valid == (status in (AI_OK, AI_WARNING))


def test_adc_scaling_and_clamping_to_span():
    ch = AnalogInput("power", 0.0, 1.25)
    ch.update(ma_to_count(12.0))
    assert ch.value == pytest.approx(0.625, abs=2e-4)
    ch.update(ma_to_count(20.3))       # above 20 mA but a measurement: clamped to the span
    assert ch.value == 1.25
    ch.update(ma_to_count(3.9))
    assert ch.value == 0.0
    ch.update(ma_to_count(4.0 + 16.0 * 0.8 / 1.25))
    assert ch.value == pytest.approx(0.8, abs=2e-4)


def test_adc_invalid_sample_holds_last_good_value():
    ch = AnalogInput("head", 0.0, 1.5)
    ch.update(ma_to_count(4.0 + 16.0 / 1.5))
    good = ch.value
    assert ch.update(ma_to_count(1.0)) == AI_OPEN
    assert ch.value == good and not ch.valid
    assert ch.update(0xFFFF) == AI_OVERRANGE
    assert ch.value == good


def test_adc_rejects_bad_span():
    with pytest.raises(ValueError, match="gate"):
        AnalogInput("gate", 1.0, 1.0)


def test_dac_counts_and_saturation():
    ao = AnalogOutput("gate", 0.0, 1.0)
    assert count_to_ma(ao.write(0.0)) == pytest.approx(4.0, abs=1e-3)
    assert count_to_ma(ao.write(1.0)) == pytest.approx(20.0, abs=1e-3)
    assert count_to_ma(ao.write(0.5)) == pytest.approx(12.0, abs=1e-3)
    assert ao.write(2.0) == ao.write(1.0) and ao.write(-1.0) == ao.write(0.0)
    c = ao.write(0.3)
    assert ao.write(float("nan")) == c and ao.write(float("inf")) == c   # non-finite: hold
    assert ao.to_pu(ao.write(0.3)) == pytest.approx(0.3, abs=1e-4)


# -- frequency capture -----------------------------------------------------------------
def test_frequency_capture():
    fc = FrequencyCapture("unit", 10e6, 50.0)
    assert fc.update(200_000) == FC_OK and fc.value == 1.0
    assert fc.update(fc.pu_to_count(0.5)) == FC_OK and fc.value == pytest.approx(0.5)
    assert fc.update(0) == FC_NO_SIGNAL and not fc.valid and fc.value == pytest.approx(0.5)
    assert fc.update(1000) == FC_IMPLAUSIBLE and not fc.valid    # 200 pu: garbage
    assert fc.pu_to_count(0.0) == 0
    with pytest.raises(ValueError, match="rated_hz"):
        FrequencyCapture("unit", 10e6, 0.0)


# -- DI / DO -----------------------------------------------------------------------------
def test_digital_inputs_decode():
    di = DigitalInputs()
    di.update(codec.DI_BREAKER_CLOSED | codec.DI_ESTOP | (codec.MODE_REQ_FREQUENCY << codec.DI_MODE_SHIFT),
              codec.DI2_ESTOP_RESET)
    assert di.breaker_closed and di.estop_request and di.estop_reset and not di.start_request
    assert di.control_mode_request == codec.MODE_REQ_FREQUENCY


def test_digital_outputs_esd_latch():
    do = DigitalOutputs()
    b = do.write(False, True, False, False, True, True)
    assert b == codec.DO_SPEED_RELAY_95 | codec.DO_READY | codec.DO_SYNC_PERMIT
    do.trip()
    b = do.write(False, True, False, False, True, True)     # the task cannot clear the latch
    assert b & codec.DO_EMERGENCY_SHUTDOWN and not b & (codec.DO_READY | codec.DO_SYNC_PERMIT)
    do.reset_latch()
    assert not do.write(False, False, False, False, False, False) & codec.DO_EMERGENCY_SHUTDOWN


# -- input process image ---------------------------------------------------------------
def _image():
    pic = InterruptController()
    img = InputImage(pic, Clock(0.02), plant_timeout=0.0, heartbeat_timeout=0.0)
    return img, img.handlers()


def _frames(k, gate=100):
    b1, b2, b3, b4 = bytearray(8), bytearray(8), bytearray(8), bytearray(6)
    codec.pack_tpdo1(b1, k, gate, 2, 3)
    codec.pack_tpdo2(b2, k, 200000, 4)
    codec.pack_tpdo3(b3, k, 200001, codec.DI_START, 0)
    codec.pack_tpdo4(b4, k, 100, 32768)
    return {codec.ID_TPDO1: b1, codec.ID_TPDO2: b2, codec.ID_TPDO3: b3, codec.ID_TPDO4: b4}


def test_image_complete_set_and_double_buffer():
    img, h = _image()
    img.open_window(7)
    fr = _frames(7, gate=1234)
    for cid in (codec.ID_TPDO1, codec.ID_TPDO2, codec.ID_TPDO3):
        h[cid][1](fr[cid])
    assert not img.complete
    h[codec.ID_TPDO4][1](fr[codec.ID_TPDO4])
    assert img.complete
    front, fault = img.latch()
    assert fault == 0 and front.present == PDO_ALL and front.tick == 7
    assert (front.gate, front.unit_count, front.grid_count, front.di, front.power_sp, front.freq_sp) == \
        (1234, 200000, 200001, codec.DI_START, 100, 32768)
    # the next window writes the other buffer: the control task's front stays intact
    img.open_window(8)
    h[codec.ID_TPDO1][1](_frames(8, gate=999)[codec.ID_TPDO1])
    assert front.gate == 1234 and img.back.gate == 999


def test_image_duplicate_late_stale_and_missing():
    img, h = _image()
    img.open_window(10)
    fr = _frames(10)
    for cid, f in fr.items():
        h[cid][1](f)
    h[codec.ID_TPDO2][1](fr[codec.ID_TPDO2])                # duplicate within the window
    _, fault = img.latch()
    assert fault == F.INPUT_DUPLICATE and img.n_duplicate == 1
    img.open_window(11)
    h[codec.ID_TPDO1][1](_frames(9)[codec.ID_TPDO1])         # two ticks old: stale
    h[codec.ID_TPDO1][1](_frames(1000)[codec.ID_TPDO1])      # from the future / another run: stale
    fr11 = _frames(11)
    h[codec.ID_TPDO1][1](fr11[codec.ID_TPDO1])
    front, fault = img.latch()                               # window closes with 3 frames missing
    assert fault == F.INPUT_MISSING | F.INPUT_STALE and front.present == PDO1
    h[codec.ID_TPDO2][1](fr11[codec.ID_TPDO2])               # tick 11 frame after its window: late
    img.open_window(12)
    h[codec.ID_TPDO3][1](fr11[codec.ID_TPDO3])               # tick 11 frame during window 12: late
    h[codec.ID_TPDO1][1](fr11[codec.ID_TPDO1])               # tick 11 TPDO1 again: duplicate
    _, fault = img.latch()
    assert fault & F.INPUT_LATE and fault & F.INPUT_DUPLICATE and fault & F.INPUT_MISSING
    assert img.n_late == 2 and img.n_stale == 2


def test_image_tick_tags_wrap():
    img, h = _image()
    for k in (65534, 65535, 65536, 65537):
        img.open_window(k)
        for cid, f in _frames(k).items():
            h[cid][1](f)
        front, fault = img.latch()
        assert fault == 0 and front.present == PDO_ALL and front.tick == k
    img.open_window(65538)
    h[codec.ID_TPDO1][1](_frames(65537)[codec.ID_TPDO1])     # tag 1 after the wrap = k - 1: duplicate
    h[codec.ID_TPDO2][1](_frames(65535)[codec.ID_TPDO2])     # tag 65535 = k - 3: stale
    _, fault = img.latch()
    assert fault & F.INPUT_DUPLICATE and fault & F.INPUT_STALE


# -- bus specs ---------------------------------------------------------------------------
def test_bus_specs():
    assert parse_bus_spec("socketcan:vcan0") == {"interface": "socketcan", "channel": "vcan0"}
    assert parse_bus_spec("virtual") == {"interface": "virtual", "channel": "governor"}
    assert parse_bus_spec("virtual:x") == {"interface": "virtual", "channel": "x"}
    assert parse_bus_spec("udp_multicast") == {"interface": "udp_multicast", "channel": "239.74.163.2",
                                               "port": 43113, "fd": False, "hop_limit": 0}
    assert parse_bus_spec("udp_multicast:239.1.2.3:5000")["port"] == 5000
    for bad in ("", "pcan", "socketcan", "udp_multicast:10.0.0.1", "udp_multicast:ff02::1",
                "udp_multicast:239.1.2.3:0", "udp_multicast:239.1.2.3:x", "virtual:a:b"):
        with pytest.raises(BusSpecError):
            parse_bus_spec(bad)


def test_open_bus_ignores_python_can_config(monkeypatch, tmp_path):
    monkeypatch.setenv("CAN_INTERFACE", "socketcan")
    monkeypatch.setenv("CAN_CHANNEL", "vcan9")
    monkeypatch.setenv("CAN_CONFIG", '{"receive_own_messages": true}')
    bus = open_bus("virtual:cfg-test")
    try:
        assert isinstance(bus, can.interfaces.virtual.VirtualBus) and bus.channel_id == "cfg-test"
        assert not bus.receive_own_messages
    finally:
        bus.shutdown()


def test_socketcan_unavailable_is_a_clear_error():
    if os.environ.get("TEST_SOCKETCAN"):
        pytest.skip("TEST_SOCKETCAN is set: the interface exists here")
    with pytest.raises(BusOpenError, match="socketcan"):
        open_bus("socketcan:vcan_nonexistent0")


@pytest.mark.socketcan
def test_socketcan_round_trip():
    iface = os.environ.get("TEST_SOCKETCAN")
    if not iface:
        pytest.skip("set TEST_SOCKETCAN=vcan0 (a SocketCAN interface) to run the socketcan tests")
    a = open_bus(f"socketcan:{iface}")
    b = open_bus(f"socketcan:{iface}")
    try:
        a.send(can.Message(arbitration_id=codec.ID_SYNC, is_extended_id=False, data=b"\x01\x00\x00\x00"))
        m = b.recv(2.0)
        assert m is not None and m.arbitration_id == codec.ID_SYNC
    finally:
        a.shutdown()
        b.shutdown()


# -- CAN controller ----------------------------------------------------------------------
class _Box:
    def __init__(self):
        self.got = []
        self.bad = []


def _controller(channel, threaded=False, log=None, tx_depth=16):
    pic = InterruptController()
    bus = can.Bus(interface="virtual", channel=channel, ignore_config=True)
    ctrl = CanController(bus, pic, Clock(0.02), codec.FW_TX_IDS, tx_depth=tx_depth, log_path=log)
    box = _Box()
    ctrl.set_handlers({codec.ID_TPDO4: (codec.DLC_TPDO4, lambda d: box.got.append(bytes(d)))},
                      on_bad_length=box.bad.append)
    ctrl.start(threaded)
    return ctrl, box


def test_controller_dispatch_own_unknown_length_and_special_frames():
    ctrl, box = _controller("ctl-dispatch")
    peer = can.Bus(interface="virtual", channel="ctl-dispatch", ignore_config=True)
    try:
        peer.send(can.Message(arbitration_id=codec.ID_TPDO4, is_extended_id=False, data=bytes(6)))
        peer.send(can.Message(arbitration_id=codec.ID_TPDO4, is_extended_id=False, data=bytes(5)))
        peer.send(can.Message(arbitration_id=0x555, is_extended_id=False, data=b"\x01"))
        peer.send(can.Message(arbitration_id=codec.ID_TPDO4, is_extended_id=True, data=bytes(6)))
        peer.send(can.Message(arbitration_id=codec.ID_TPDO4, is_extended_id=False, is_remote_frame=True, dlc=6))
        peer.send(can.Message(arbitration_id=codec.ID_SYNC, is_extended_id=False, data=bytes(4)))  # our id, not ours
        peer.send(can.Message(is_error_frame=True))
        ctrl.poll()
        assert box.got == [bytes(6)] and box.bad == [codec.ID_TPDO4]
        # the virtual bus never echoes: a frame with our own identifier is another sender's
        assert ctrl.rx_unknown == 3 and ctrl.rx_own == 0 and ctrl.rx_conflict == 1 and ctrl.rx_error_frames == 1
        assert ctrl.rx_bad_length == 1
    finally:
        peer.shutdown()
        ctrl.shutdown()


def test_controller_survives_receive_errors():
    """A bus whose recv() raises (a malformed datagram) must not kill the receive thread."""
    ctrl, box = _controller("ctl-errors", threaded=True)
    peer = can.Bus(interface="virtual", channel="ctl-errors", ignore_config=True)
    real_recv = ctrl.bus._recv_internal
    state = {"n": 0}

    def flaky(timeout):
        state["n"] += 1
        if state["n"] <= 3:
            raise can.CanOperationError("malformed datagram")
        return real_recv(timeout)

    ctrl.bus._recv_internal = flaky
    try:
        peer.send(can.Message(arbitration_id=codec.ID_TPDO4, is_extended_id=False, data=bytes(6)))
        done = threading.Event()
        for _ in range(200):
            if box.got:
                break
            done.wait(0.02)
        assert box.got == [bytes(6)], "receive thread died after an error"
        assert ctrl.rx_errors == 3 and isinstance(ctrl.last_error, can.CanOperationError)
        assert ctrl._notifier._readers[0].is_alive()
    finally:
        peer.shutdown()
        ctrl.shutdown()


def test_controller_isr_exception_does_not_kill_thread():
    ctrl, box = _controller("ctl-isr-bug", threaded=True)
    peer = can.Bus(interface="virtual", channel="ctl-isr-bug", ignore_config=True)

    def buggy(data):
        raise ZeroDivisionError("bug in a handler")

    ctrl.rx_table[codec.ID_TPDO1] = (8, buggy)
    try:
        peer.send(can.Message(arbitration_id=codec.ID_TPDO1, is_extended_id=False, data=bytes(8)))
        peer.send(can.Message(arbitration_id=codec.ID_TPDO4, is_extended_id=False, data=bytes(6)))
        ev = threading.Event()
        for _ in range(200):
            if box.got:
                break
            ev.wait(0.02)
        assert box.got == [bytes(6)]
        assert ctrl.pic.stats(2)[3] == 1
    finally:
        peer.shutdown()
        ctrl.shutdown()


class _FailingBus(can.BusABC):
    """A bus whose transmit buffer is full until told otherwise."""

    def __init__(self):
        super().__init__(channel="fail")
        self.full = True
        self.sent = []

    def send(self, msg, timeout=None):
        if self.full:
            raise can.CanOperationError("transmit buffer full")
        self.sent.append((msg.arbitration_id, bytes(msg.data)))

    def _recv_internal(self, timeout):
        return None, False


def test_transmit_queue_is_bounded_and_retries():
    bus = _FailingBus()
    ctrl = CanController(bus, InterruptController(), Clock(0.02), codec.FW_TX_IDS, tx_depth=2)
    a = TxMailbox(codec.ID_RPDO1, 6)
    b = TxMailbox(codec.ID_RPDO2, 8)
    c = TxMailbox(codec.ID_HB_FW, 1)
    try:
        assert ctrl.transmit(a) and ctrl.transmit(b)
        a.data[0] = 0x55                       # updated in place while waiting: not queued twice
        assert ctrl.transmit(a) and ctrl.tx_pending == 2
        assert not ctrl.transmit(c) and ctrl.tx_overflow == 1
        assert ctrl.tx_errors >= 1
        bus.full = False
        assert ctrl.flush() == 0
        assert [s[0] for s in bus.sent] == [codec.ID_RPDO1, codec.ID_RPDO2]
        assert bus.sent[0][1][0] == 0x55       # the newest data went out
    finally:
        ctrl.shutdown()


@pytest.mark.parametrize("suffix", [".blf", ".asc"])
def test_bus_log_reads_back_with_python_can(tmp_path, suffix):
    path = tmp_path / f"bus{suffix}"
    ctrl, box = _controller(f"ctl-log{suffix}", log=str(path))
    peer = can.Bus(interface="virtual", channel=f"ctl-log{suffix}", ignore_config=True)
    try:
        mb = TxMailbox(codec.ID_SYNC, 4)
        codec.pack_sync(mb.data, 42)
        ctrl.transmit(mb)
        peer.send(can.Message(arbitration_id=codec.ID_TPDO4, is_extended_id=False, data=bytes(range(6))))
        ctrl.poll()
    finally:
        peer.shutdown()
        ctrl.shutdown()
    msgs = list(can.LogReader(str(path)))
    assert [(m.arbitration_id, bytes(m.data), m.is_rx) for m in msgs] == \
        [(codec.ID_SYNC, bytes([42, 0, 0, 0]), False), (codec.ID_TPDO4, bytes(range(6)), True)]


def test_udp_multicast_refused_outside_a_private_namespace():
    from governor_fw.hal.busspec import loopback_only
    if loopback_only():
        pytest.skip("this process already runs in a loopback-only namespace")
    with pytest.raises(BusOpenError, match="private network namespace"):
        open_bus("udp_multicast")


def test_reverse_acting_spans():
    ai = AnalogInput("gate", 1.0, 0.0)            # 4 mA = fully open, 20 mA = closed
    ai.update(ma_to_count(4.0))
    assert ai.value == pytest.approx(1.0, abs=1e-4)
    ai.update(ma_to_count(16.0))
    assert ai.value == pytest.approx(0.25, abs=1e-4)
    ao = AnalogOutput("gate", 1.0, 0.0)
    assert count_to_ma(ao.write(0.0)) == pytest.approx(20.0, abs=1e-3)
    assert count_to_ma(ao.write(1.0)) == pytest.approx(4.0, abs=1e-3)
    assert ao.write(-0.5) == ao.write(0.0) and ao.write(7.0) == ao.write(1.0)


# -- end of the I/O node's burst (lockstep, no wall-clock window) -----------------------------
def _hb(h, state=codec.NMT_OPERATIONAL):
    h[codec.ID_HB_IO][1](bytes([state]))


def _sync_echo(img, k):
    b = bytearray(4)
    codec.pack_sync(b, k)
    img.own_frame(codec.ID_SYNC, b)


def test_burst_ends_at_the_last_tpdo_or_a_heartbeat_after_part_of_it():
    img, h = _image()
    img.open_window(5)
    fr = _frames(5)
    h[codec.ID_TPDO1][1](fr[codec.ID_TPDO1])
    assert not img.burst_over()
    h[codec.ID_TPDO4][1](fr[codec.ID_TPDO4])      # TPDO2, TPDO3 lost: the last frame came
    assert img.burst_over() and not img.complete
    img.latch()
    img.open_window(6)
    fr = _frames(6)
    h[codec.ID_TPDO1][1](fr[codec.ID_TPDO1])
    assert not img.burst_over()
    _hb(h)                                         # sent after the whole burst: TPDO2..4 lost
    assert img.burst_over()
    img.latch()
    img.open_window(7)
    h[codec.ID_TPDO4][1](_frames(6)[codec.ID_TPDO4])   # a late TPDO4 of tick 6 ends nothing
    _hb(h)
    assert not img.burst_over()
    for cid, data in _frames(7).items():
        h[cid][1](data)
    assert img.complete and img.latch()[1] & F.INPUT_LATE


def test_no_answer_needs_heartbeats_sent_after_our_sync():
    img, h = _image()
    img.own_frame(codec.ID_HB_FW, bytes([codec.NMT_OPERATIONAL]))   # the bus echoes our frames
    img.open_window(9)
    for _ in range(10):        # heartbeats queued before the echo of SYNC(9): e.g. we were stopped
        _hb(h)
    assert not img.burst_over()
    _sync_echo(img, 9)
    _hb(h)
    _hb(h)
    assert not img.burst_over()
    _hb(h)                     # 3 heartbeats after our SYNC and no TPDO: the node did not answer
    assert img.burst_over() and img.n_no_answer == 1
    img.latch()
    img.open_window(10)
    _hb(h, codec.NMT_STOPPED)  # the node says it stopped: over at once
    assert img.burst_over()


def test_firmware_spins_only_on_a_bus_between_processes():
    """--rx-spin is the polls of a waiting poll() on a bus whose peer runs in another process; on
    python-can's virtual bus the peers share this interpreter and run only while we block: 0."""
    from governor_fw.app import Firmware, FirmwareSettings
    from governor_fw.control.governor import GovernorConfig, GovernorLaw
    from governor_fw.hal.input_wait import ReceiveMode

    class OtherProcessBus(can.BusABC):
        def __init__(self) -> None:
            super().__init__(channel="x")

        def send(self, msg, timeout=None) -> None:
            pass

        def _recv_internal(self, timeout):
            return None, False

    for bus, spin in ((can.Bus(interface="virtual", channel="fw-spin", ignore_config=True), 0),
                      (OtherProcessBus(), 37)):
        s = FirmwareSettings(ticks=1)
        s.rx_spin = 37
        fw = Firmware(s, bus, GovernorLaw(GovernorConfig()), receive=ReceiveMode.POLLED)
        try:
            assert fw.can.poll_spin == spin, type(bus).__name__
        finally:
            fw.can.shutdown()


def test_controller_poll_spins_then_blocks():
    """poll_spin = N: a waiting poll() polls without blocking, then blocks for its timeout; the
    number of polls adapts between SPIN_MIN and N (doubled after a spin that found its frame,
    halved after one that did not); a frame found while spinning or while blocked is handled
    the same way; the drain after the first frame does not spin; poll_spin = 0 never spins;
    an error while spinning is counted."""
    from governor_fw.hal.can_controller import SPIN_MIN
    ctrl, box = _controller("ctl-spin")
    peer = can.Bus(interface="virtual", channel="ctl-spin", ignore_config=True)
    real_recv = ctrl.bus._recv_internal
    calls = []

    def counting(timeout):
        calls.append(timeout)
        return real_recv(timeout)

    def spins() -> int:
        n = 0
        while n < len(calls) and calls[n] == 0.0:
            n += 1
        return n

    ctrl.bus._recv_internal = counting
    ctrl.poll_spin = 8
    frame = can.Message(arbitration_id=codec.ID_TPDO4, is_extended_id=False, data=bytes(6))
    try:
        assert ctrl.poll(0.01) == 0
        assert spins() == SPIN_MIN == 2 and calls[2] > 0.0   # SPIN_MIN spins at first, then blocked
        got = 0
        for budget in (2, 4, 8, 8):                          # each spin that finds its frame doubles, up to N
            calls.clear()
            peer.send(frame)
            peer.send(frame)
            got += 2
            assert ctrl.poll(0.01) == 2 and len(box.got) == got
            assert calls[0] == 0.0 and len(calls) == 3      # found on the first spin, drained, none left
            assert ctrl.spin_budget == min(2 * budget, 8)
        calls.clear()
        timer = threading.Timer(0.05, peer.send, (frame,))
        timer.start()
        assert ctrl.poll(2.0) == 1 and len(box.got) == got + 1   # arrived while blocked
        timer.join()
        assert spins() == 8 and calls[8] > 0.0
        assert ctrl.spin_budget == 4                         # a spin that found nothing halves
        calls.clear()
        assert ctrl.poll(0.01) == 0 and spins() == 4 and ctrl.spin_budget == 2
        calls.clear()
        assert ctrl.poll(0.01) == 0 and spins() == 2 and ctrl.spin_budget == SPIN_MIN   # never below
        calls.clear()
        assert ctrl.poll(0.0) == 0 and calls == [0.0]       # no wait, no spin
        ctrl.poll_spin = 0
        calls.clear()
        assert ctrl.poll(0.01) == 0 and calls[0] > 0.0       # --rx-spin 0: blocks at once
        ctrl.poll_spin = 8
        state = {"n": 0}

        def failing(timeout):
            state["n"] += 1
            raise can.CanOperationError("malformed datagram")

        ctrl.bus._recv_internal = failing
        assert ctrl.poll(0.01) == 0 and ctrl.rx_errors == 1 and state["n"] == 1
    finally:
        peer.shutdown()
        ctrl.shutdown()


def test_controller_tells_its_own_echo_from_another_sender_with_its_identifier():
    """On a bus that echoes (udp_multicast; here a virtual bus with receive_own_messages), the
    echo of each frame sent is expected in order; a frame with our identifier that we did not
    send is a bus conflict, never an echo, and a lost echo does not make the next one a conflict."""
    from governor_fw.hal.can_controller import TxMailbox
    from governor_fw.kernel import Clock, InterruptController
    bus = can.Bus(interface="virtual", channel="ctl-echo", ignore_config=True, receive_own_messages=True)
    peer = can.Bus(interface="virtual", channel="ctl-echo", ignore_config=True)
    pic = InterruptController()
    ctrl = CanController(bus, pic, Clock(0.02), codec.FW_TX_IDS)
    own = []
    ctrl.on_own = lambda i, d: own.append((i, bytes(d)))
    try:
        assert ctrl.echoes
        mb = TxMailbox(codec.ID_SYNC, codec.DLC_SYNC)
        for k in (1, 2):
            codec.pack_sync(mb.data, k)
            assert ctrl.transmit(mb)
        ctrl.poll()
        assert own == [(codec.ID_SYNC, (1).to_bytes(4, "little")), (codec.ID_SYNC, (2).to_bytes(4, "little"))]
        peer.send(can.Message(arbitration_id=codec.ID_SYNC, is_extended_id=False, data=(5000).to_bytes(4, "little")))
        ctrl.poll()
        assert ctrl.rx_conflict == 1 and ctrl.last_conflict_id == codec.ID_SYNC and ctrl.rx_own == 2
        ctrl._echo_expect(mb)            # an echo that will never come (lost on the bus) ...
        codec.pack_sync(mb.data, 3)
        assert ctrl.transmit(mb)
        ctrl.poll()                      # ... does not turn the next one into a conflict
        assert ctrl.rx_conflict == 1 and ctrl.rx_own == 3
    finally:
        peer.shutdown()
        ctrl.shutdown()


# -- input waits (hal/input_wait.py) --------------------------------------------------------------
def _polled_wait():
    wall = FakeWall()
    clock = Clock(0.02, wall=wall)
    pit = IntervalTimer(clock, LOCKSTEP)
    pit.start()
    pit.wait_tick()
    state = {"n": 0}

    def poll(timeout=0.0):
        state["n"] += 1
        wall.t += 0.001

    return InputWait(InterruptController(), clock, pit, poll), wall, state


def test_wait_window_returns_when_complete_or_window_closes():
    wait, wall, state = _polled_wait()
    assert wait.wait_window(lambda: state["n"] >= 3, 1.0) is True
    assert state["n"] == 3
    state["n"] = -10**9
    assert wait.wait_window(lambda: False, 0.005) is False   # window closes on the fake clock


def test_wait_event_has_no_window_only_the_silence_timer_ends_it():
    wait, wall, state = _polled_wait()
    timer = SoftTimer(wait.clock, 5.0)
    timer.restart()
    assert wait.wait_event(lambda: state["n"] >= 400, timer) is True   # 0.4 s of polls: no window
    state["n"] = -10**9
    assert wait.wait_event(lambda: False, timer) is False    # ends when the peer was silent 5 s
    assert timer.expired() and wall.t > 100.0 + 5.0
    t_stop = wall.t
    wait.pit.stop()
    assert wait.wait_for(lambda: False, 1.0) is False and wall.t == t_stop   # a stop request ends it at once


# -- signal conditioning (hal/conditioning.py) ------------------------------------------------------
class _LawInputs:
    """The fields of GovernorInputs the conditioning fills (hal does not import the law)."""

    def __init__(self) -> None:
        self.power_setpoint = 0.0
        self.freq_setpoint = 1.0


def _conditioning():
    spans = {"gate": (0.0, 1.0), "blade": (0.0, 1.0), "power": (0.0, 1.25), "head": (0.0, 1.5)}
    return SignalConditioning(_LawInputs(), spans, 10e6, 50.0, blade_used=False)


def test_conditioning_status_to_fault_bits():
    assert ai_fault_bits(AI_OK, F.GATE_FB_FAIL) == 0
    assert ai_fault_bits(AI_WARNING, F.GATE_FB_FAIL) == F.AI_WARNING
    assert ai_fault_bits(AI_OPEN, F.HEAD_MEAS_FAIL) == F.AI_OPEN_CIRCUIT | F.HEAD_MEAS_FAIL
    assert ai_fault_bits(AI_OVERRANGE, F.POWER_MEAS_FAIL) == F.AI_OVERRANGE | F.POWER_MEAS_FAIL


def test_conditioning_standstill_rule_and_missing_frames():
    c = _conditioning()
    rec = InputRecord()
    rec.gate = rec.blade = rec.power = rec.head = ma_to_count(12.0)
    rec.unit_count = 0                     # no residual voltage from standstill: speed 0, valid
    rec.grid_count = 200_000
    assert c.measurements(rec, PDO_ALL) == 0
    c.publish()
    assert c.law_inputs.speed == 0.0 and c.law_inputs.speed_valid
    assert c.law_inputs.gate == pytest.approx(0.5, abs=1e-4)   # 12 mA: mid-span, to one count
    rec.unit_count = 200_000
    c.measurements(rec, PDO_ALL)
    rec.unit_count = 0                     # lost while turning: a fault, and sticky
    assert c.measurements(rec, PDO_ALL) == F.UNIT_FREQ_FAIL
    c.fc_unit.value = 0.0
    assert c.measurements(rec, PDO_ALL) == F.UNIT_FREQ_FAIL
    rec.unit_count = 200_000
    assert c.measurements(rec, PDO_ALL) == 0 and not c.unit_lost
    assert c.measurements(rec, PDO_ALL & ~PDO2) == 0    # TPDO2 missing: its signals invalid, held
    c.publish()
    assert not c.law_inputs.speed_valid and not c.law_inputs.head_valid and c.law_inputs.gate_valid
    assert c.law_inputs.speed == 1.0


def test_conditioning_setpoint_override_holds_until_the_lcu_moves():
    c = _conditioning()
    rec = InputRecord()
    rec.power_sp = int(round(0.5 / codec.POWER_SETPOINT_LSB))
    rec.freq_sp = int(round(1.0 / codec.FREQ_SETPOINT_LSB))
    assert c.setpoints(rec, PDO_ALL) == 0 and c.law_inputs.power_setpoint == pytest.approx(0.5)
    c.override_power_setpoint(0.7, rec, PDO_ALL)
    assert c.setpoints(rec, PDO_ALL) == 0 and c.law_inputs.power_setpoint == 0.7
    rec.power_sp += 1                      # the LCU sends a different value: it wins again
    assert c.setpoints(rec, PDO_ALL) == 0 and c.law_inputs.power_setpoint == pytest.approx(0.5, abs=1e-3)
    c.override_freq_setpoint(1.5, rec, PDO_ALL)        # implausible: flagged, last good held
    assert c.setpoints(rec, PDO_ALL) == F.SETPOINT_RANGE
    assert not c.law_inputs.freq_setpoint_valid and c.law_inputs.freq_setpoint == pytest.approx(1.0)
    assert c.setpoints(rec, PDO_ALL & ~PDO4) == 0 and not c.law_inputs.power_setpoint_valid
