"""Firmware-level faults on the virtual bus, with the in-process fake I/O node.

Each fault: detected, named (fault bit), a defined safe action, and the
firmware keeps running (outputs for every later tick). Most tests run the
receive path polled in the test's thread (deterministic); the watchdog-hang
and plant-silent tests use the real receive threads.
"""
from __future__ import annotations

import threading

import can
import pytest

from governor_fw import app, supervision
from governor_fw.app import Firmware, FirmwareSettings
from governor_fw.core_c.firmware import CoreCFirmware
from governor_fw.params.store import ParamStore
from governor_fw.control.governor import (EV_SPEED_SOURCE_GRID, FAULT_GATE_FEEDBACK, FAULT_IO, FAULT_SPEED_SIGNAL,
                                          GovernorConfig, GovernorLaw)
from governor_fw.hal import codec
from governor_fw.hal import faults as F
from governor_fw.hal.analog import count_to_ma, ma_to_count
from governor_fw.hal.input_wait import ReceiveMode
from governor_fw.supervision import EV_ESD_RESET, EV_INPUT_INCOMPLETE, EV_PLANT_LOST, EV_WATCHDOG
from tests.support.fake_io_node import RATED_COUNT, FakeIoNode, pu_to_ma

GATE_CLOSED_COUNT = ma_to_count(4.0)


CORES = ("python", "c")   # the Python control application, or the C one (governor-fw run --core c)


class Rig:
    """Firmware + fake node on one virtual channel; ``tick()`` runs one cycle and records it.
    ``core="c"``: the C application (CoreCFirmware, configured from the parameter table's
    defaults) in place of the Python control path, on the same bus and super-loop."""

    def __init__(self, channel: str, threaded: bool = False, law=None, core: str = "python", miss_param=None,
                 **settings) -> None:
        self.node = FakeIoNode(channel, threaded=threaded)
        bus = can.Bus(interface="virtual", channel=channel, ignore_config=True)
        s = FirmwareSettings()
        for k, v in settings.items():
            setattr(s, k, v)
        receive = dict(receive=ReceiveMode.THREADED_ISR) if threaded else \
            dict(receive=ReceiveMode.SINGLE_THREAD, poll=self._poll)
        if core == "c":
            assert law is None, "the C core builds its own law"
            self.law = None
            store = None
            if miss_param is not None:   # the C core takes IN_MISS_S from the parameter values
                store = ParamStore(parm_defaults={"IN_MISS_S": miss_param})
            self.fw = CoreCFirmware(s, bus, GovernorConfig(period=s.period), store=store, **receive)
        else:
            self.law = law if law is not None else GovernorLaw(GovernorConfig())
            self.fw = Firmware(s, bus, self.law, **receive)
        self.rows: list[dict] = []
        self.fw.boot()

    def _poll(self, timeout: float = 0.0) -> None:
        self.node.poll()
        self.fw.can.poll()

    def tick(self, n: int = 1) -> dict:
        for _ in range(n):
            k = self.fw.pit.wait_tick()
            self.fw.cycle(k)
            if self.fw.receive == ReceiveMode.SINGLE_THREAD:
                self.node.poll()
            s = self.fw.snapshot
            i = s.inputs
            self.rows.append(dict(k=k, faults=s.faults, fw_events=s.fw_events, law_faults=s.law_faults,
                                  events=s.events, speed=i.speed, speed_valid=i.speed_valid, gate=i.gate,
                                  gate_valid=i.gate_valid, power=i.power, power_valid=i.power_valid,
                                  head_valid=i.head_valid, grid_valid=i.grid_freq_valid,
                                  psp_valid=i.power_setpoint_valid, fsp_valid=i.freq_setpoint_valid,
                                  gate_count=s.gate_cmd_count, do=s.do_bits, mode=s.outputs.mode))
        return self.rows[-1]

    def close(self) -> None:
        self.fw.shutdown()
        self.node.close()


def _estop_reset(r: Rig) -> dict:
    """An LCU e-stop reset pulse (DI2 EstopReset) for one tick; that tick's row."""
    r.node.di2 = codec.DI2_ESTOP_RESET
    row = r.tick()
    r.node.di2 = 0
    return row


@pytest.fixture(params=CORES)
def rig(request):
    r = Rig(f"fw-{request.node.name}", core=request.param)
    yield r
    r.close()


def test_healthy_run_has_no_faults_and_answers_every_tick(rig):
    rig.tick(30)
    assert [r["faults"] for r in rig.rows] == [0] * 30
    assert all(r["fw_events"] == 0 for r in rig.rows)
    assert rig.node.syncs == list(range(30))
    assert sorted(rig.node.outputs) == list(range(30)) and sorted(rig.node.status) == list(range(30))
    assert rig.node.heartbeats[0] == codec.NMT_BOOT_UP and codec.NMT_OPERATIONAL in rig.node.heartbeats
    assert rig.rows[-1]["speed"] == 1.0 and rig.rows[-1]["speed_valid"]


def test_missing_frame_invalidates_its_signals_then_raises_input_missing(rig):
    rig.node.drop[5] = {codec.ID_TPDO2}
    for k in (10, 11, 12):
        rig.node.drop[k] = {codec.ID_TPDO1}
    rig.tick(16)
    r5 = rig.rows[5]
    assert r5["fw_events"] & EV_INPUT_INCOMPLETE
    assert not r5["speed_valid"] and not r5["head_valid"] and r5["gate_valid"]   # only TPDO2's signals
    assert r5["speed"] == 1.0                       # last good value handed on, flagged invalid
    assert not r5["faults"] & F.INPUT_MISSING       # one incomplete set is not yet a fault (IN_MISS_S 0.06 s = 3 sets at 20 ms)
    assert rig.rows[6]["speed_valid"] and rig.rows[6]["faults"] == 0
    assert not rig.rows[11]["faults"] & F.INPUT_MISSING
    assert rig.rows[12]["faults"] & F.INPUT_MISSING and rig.rows[12]["law_faults"] & FAULT_IO
    assert rig.rows[12]["do"] & codec.DO_GOVERNOR_FAULT
    assert rig.rows[13]["faults"] == 0
    assert sorted(rig.node.outputs) == list(range(16))    # outputs every tick, also the faulty ones


@pytest.mark.parametrize("core", CORES)
@pytest.mark.parametrize("period, miss_time, sets", [(0.01, 0.06, 6), (0.02, 0.1, 5), (0.02, 0.001, 1)])
def test_input_fault_comes_after_the_signal_loss_time_not_a_tick_count(request, period, miss_time, sets, core):
    """IN_MISS_S is a time: the same 0.06 s is 6 incomplete sets at T = 10 ms (3 at 20 ms, above),
    a longer time more sets; each set before it is only EV_INPUT_INCOMPLETE (a late input).
    (The C core takes IN_MISS_S from its parameter values: the store's.)"""
    law = GovernorLaw(GovernorConfig(period=period)) if core == "python" else None
    r = Rig(f"fw-{request.node.name}", law=law, period=period, input_miss_time=miss_time, core=core,
            miss_param=miss_time)
    try:
        for k in range(2, 2 + sets + 1):
            r.node.drop[k] = {codec.ID_TPDO1}
        r.tick(sets + 4)
        rows = r.rows[2:2 + sets + 1]
        assert all(row["fw_events"] & EV_INPUT_INCOMPLETE for row in rows)
        assert [bool(row["faults"] & F.INPUT_MISSING) for row in rows] == [False] * (sets - 1) + [True] * 2
        assert r.rows[-1]["faults"] == 0
    finally:
        r.close()


def test_input_miss_ticks_rounds_the_time_up_to_whole_ticks():
    assert [supervision.input_miss_ticks(t, 0.02) for t in (0.06, 0.05, 0.061, 0.02, 0.001, 10.0)] == \
        [3, 3, 4, 1, 1, 500]
    assert supervision.input_miss_ticks(0.06, 0.01) == 6


def test_late_frame_is_discarded_and_flagged(rig):
    rig.node.delay[7] = {codec.ID_TPDO3}    # tick 7's TPDO3 goes out after SYNC(8)
    rig.node.di = codec.DI_BREAKER_CLOSED
    rig.tick(3)
    rig.node.di = 0
    rig.tick(7)
    r7, r8 = rig.rows[7], rig.rows[8]
    assert r7["fw_events"] & EV_INPUT_INCOMPLETE and not r7["grid_valid"]
    assert rig.fw.snapshot.inputs.breaker_closed is False
    assert r8["faults"] & F.INPUT_LATE and not r8["fw_events"] & EV_INPUT_INCOMPLETE
    if rig.law is not None:     # the Python input image's counter
        assert rig.fw.inputs.n_late == 1


def test_duplicate_frame_keeps_the_first_copy(rig):
    rig.node.duplicate[4] = {codec.ID_TPDO1}
    rig.tick(6)
    assert rig.rows[4]["faults"] == F.INPUT_DUPLICATE
    assert rig.rows[4]["gate_valid"] and rig.rows[5]["faults"] == 0
    if rig.law is not None:     # the Python input image's counter (the C one's is in its record)
        assert rig.fw.inputs.n_duplicate == 1


def test_stale_tick_tag_is_rejected(rig):
    rig.node.stale[6] = -5                  # TPDO1 of tick 6 carries tag 1
    rig.tick(8)
    r6 = rig.rows[6]
    assert r6["faults"] & F.INPUT_STALE and r6["fw_events"] & EV_INPUT_INCOMPLETE
    assert not r6["gate_valid"] and not r6["power_valid"]
    assert rig.rows[7]["faults"] == 0


def test_wrong_length_frame_is_rejected(rig):
    rig.node.bad_length[3] = codec.ID_TPDO3
    rig.tick(5)
    assert rig.rows[3]["faults"] & F.FRAME_LENGTH and not rig.rows[3]["grid_valid"]
    assert rig.fw.can.rx_bad_length == 1 and rig.rows[4]["faults"] == 0


def test_unknown_identifier_is_flagged(rig):
    rig.node.unknown = {2}
    rig.tick(4)
    assert rig.rows[2]["faults"] == F.FRAME_UNKNOWN_ID
    assert rig.fw.can.last_unknown_id == 0x123 and rig.rows[3]["faults"] == 0


def test_count_beyond_converter_span_invalidates_the_channel(rig):
    rig.node.power = ma_to_count(pu_to_ma(0.5, 0.0, 1.25))
    rig.tick(3)
    good = rig.rows[-1]["power"]
    assert good == pytest.approx(0.5, abs=1e-3)
    rig.node.power = 0xFFFF                 # 24 mA: beyond 21 mA, a short / out of range
    r = rig.tick()
    assert r["faults"] & F.AI_OVERRANGE and r["faults"] & F.POWER_MEAS_FAIL
    assert not r["power_valid"] and r["power"] == good       # last good value held
    rig.node.power = ma_to_count(20.7)      # NAMUR warning band: clamped, still a measurement
    r = rig.tick()
    assert r["faults"] == F.AI_WARNING and r["power_valid"] and r["power"] == 1.25


def test_open_circuit_gate_feedback(rig):
    rig.node.gate = ma_to_count(pu_to_ma(0.3))
    rig.tick(2)
    rig.node.gate = ma_to_count(1.0)        # broken 4-20 mA loop
    rig.tick(10)
    r = rig.rows[-1]
    assert r["faults"] & F.AI_OPEN_CIRCUIT and r["faults"] & F.GATE_FB_FAIL
    assert not r["gate_valid"] and r["gate"] == pytest.approx(0.3, abs=1e-3)
    assert r["law_faults"] & FAULT_GATE_FEEDBACK    # beyond its signal-loss time the law declares it lost
    rig.node.gate = ma_to_count(pu_to_ma(0.3))
    r = rig.tick()
    assert not r["faults"] & F.GATE_FB_FAIL and r["gate_valid"]


def test_unit_frequency_lost_switches_to_grid_frequency(rig):
    rig.node.di = codec.DI_BREAKER_CLOSED
    rig.tick(5)
    rig.node.unit_count = 0                 # residual-voltage signal lost while running
    rig.tick(10)
    r = rig.rows[-1]
    assert r["faults"] & F.UNIT_FREQ_FAIL and not r["speed_valid"]
    assert r["law_faults"] & FAULT_SPEED_SIGNAL
    assert any(row["events"] & EV_SPEED_SOURCE_GRID for row in rig.rows[5:])
    assert not r["do"] & codec.DO_EMERGENCY_SHUTDOWN        # redundant measurement: no trip


def test_frequency_count_zero_from_standstill_is_speed_zero(rig):
    rig.node.unit_count = 0
    r = rig.tick(3)
    assert r["speed"] == 0.0 and r["speed_valid"] and not r["faults"] & F.UNIT_FREQ_FAIL


def test_implausible_frequency_count(rig):
    rig.node.unit_count = 1000              # 200 pu
    r = rig.tick(2)
    assert r["faults"] & F.UNIT_FREQ_FAIL and not r["speed_valid"]


def test_setpoint_out_of_range_is_rejected(rig):
    rig.node.freq_sp = codec.freq_setpoint_to_raw(1.9)
    r = rig.tick(2)
    assert r["faults"] & F.SETPOINT_RANGE and not r["fsp_valid"] and r["psp_valid"]


def test_overrunning_control_task_trips_the_watchdog(request):
    class SlowLaw(GovernorLaw):
        slow_at = 5

        def step(self, inp):
            if self.calls == self.slow_at:
                threading.Event().wait(0.3)     # the task overruns its 0.1 s budget
            self.calls += 1
            return super().step(inp)

    law = SlowLaw(GovernorConfig())
    law.calls = 0
    r = Rig(f"fw-{request.node.name}", law=law, watchdog_timeout=0.1)
    try:
        r.node.gate = ma_to_count(pu_to_ma(0.2))
        r.tick(5)
        assert all(row["faults"] == 0 for row in r.rows)
        r.tick()                                # tick 5 overruns: tripped at its kick
        r.tick(5)                               # and the firmware keeps running
        assert r.fw.watchdog.tripped and r.fw.supervision.latched & F.WATCHDOG
        after = r.rows[6:]
        assert all(row["faults"] & F.WATCHDOG and row["faults"] & F.ESD_LATCHED for row in after)
        assert r.rows[6]["fw_events"] & EV_WATCHDOG
        assert all(row["do"] & codec.DO_EMERGENCY_SHUTDOWN for row in after)
        assert all(row["gate_count"] == GATE_CLOSED_COUNT for row in after)    # gate D/A to the closed end
        assert sorted(r.node.outputs) == list(range(11))
        assert r.node.status[10][0] & codec.DO_EMERGENCY_SHUTDOWN
        # emergency-stop reset (DI pulse) clears the latch: the cause (one overrun) is gone
        row = _estop_reset(r)
        assert row["fw_events"] & EV_ESD_RESET and not row["faults"] & (F.WATCHDOG | F.ESD_LATCHED)
        assert not r.fw.watchdog.tripped
    finally:
        r.close()


class _StallingDriver:
    """The C core's board reads the PIT's counters inside the control task (the supervision's
    overrun check): this one stalls there once, on its ``at``-th read, until ``release`` is set or
    ``seconds`` passed, the way a driver that hangs stalls a task on a board."""

    def __init__(self, pit, at: int, seconds: float, release: threading.Event | None = None) -> None:
        self._pit = pit
        self.at = at
        self.seconds = seconds
        self.release = release if release is not None else threading.Event()
        self.calls = 0

    @property
    def stats(self):
        self.calls += 1
        if self.calls == self.at:
            self.release.wait(self.seconds)
        return self._pit.stats


def test_overrunning_c_control_task_trips_the_watchdog(request):
    """The C application's watchdog (gfw_app.c: the kick of the control task's section) on the same
    path as test_overrunning_control_task_trips_the_watchdog: tripped at the kick, the safe state,
    the firmware keeps running, the e-stop reset clears it."""
    r = Rig(f"fw-{request.node.name}", core="c", watchdog_timeout=0.1)
    try:
        r.fw.board.pit = _StallingDriver(r.fw.pit, at=6, seconds=0.3)   # the control task of tick 5
        r.node.gate = ma_to_count(pu_to_ma(0.2))
        r.tick(5)
        assert all(row["faults"] == 0 for row in r.rows)
        r.tick()
        r.tick(5)
        assert r.fw.watchdog.trips == 1
        after = r.rows[6:]
        assert all(row["faults"] & F.WATCHDOG and row["faults"] & F.ESD_LATCHED for row in after)
        assert r.rows[6]["fw_events"] & EV_WATCHDOG
        assert all(row["do"] & codec.DO_EMERGENCY_SHUTDOWN for row in after)
        assert all(row["gate_count"] == GATE_CLOSED_COUNT for row in after)
        assert sorted(r.node.outputs) == list(range(11))
        row = _estop_reset(r)
        assert row["fw_events"] & EV_ESD_RESET and not row["faults"] & (F.WATCHDOG | F.ESD_LATCHED)
    finally:
        r.close()


@pytest.mark.parametrize("core", CORES)
def test_hung_control_task_is_tripped_by_the_watchdog_thread(request, core):
    """The task hangs; the watchdog's own thread puts the ESD frame on the bus meanwhile (the C
    core: its task hangs in a driver, and the watchdog timer -- a kernel PeriodicTimer raising the C
    timer entry as IRQ_WATCHDOG -- does it)."""
    release = threading.Event()
    seen_esd = threading.Event()

    class HangingLaw(GovernorLaw):
        def step(self, inp):
            if self.calls == 3:
                release.wait(20.0)
            self.calls += 1
            return super().step(inp)

    if core == "c":
        r = Rig(f"fw-{request.node.name}", threaded=True, core="c", watchdog_timeout=0.1)
        stall = _StallingDriver(r.fw.pit, at=4, seconds=20.0, release=release)   # the control task of tick 3
        r.fw.board.pit = stall

        def stuck() -> bool:
            return stall.calls == 4
    else:
        law = HangingLaw(GovernorConfig())
        law.calls = 0
        r = Rig(f"fw-{request.node.name}", threaded=True, law=law, watchdog_timeout=0.1)

        def stuck() -> bool:
            return law.calls == 3
    worker = threading.Thread(target=r.tick, args=(6,))
    worker.start()
    try:
        for _ in range(2000):           # the fake node's receive thread records RPDO2 of tick 3
            st = r.node.status.get(3)
            if st is not None and st[0] & codec.DO_EMERGENCY_SHUTDOWN:
                seen_esd.set()
                break
            release.wait(0.01)
        hung = stuck() and worker.is_alive()
        release.set()
        assert seen_esd.is_set(), "no emergency shutdown frame while the task hung"
        assert hung, "the ESD frame must come while the task is still stuck"
        worker.join(20.0)
        assert not worker.is_alive()
        assert r.fw.watchdog.trips == 1
        if core == "python":
            assert r.fw.watchdog.tripped and r.fw.supervision.latched & F.WATCHDOG
        # the ESD frame was sent while the task was still stuck in tick 3
        assert 3 in r.node.status and r.node.status[3][0] & codec.DO_EMERGENCY_SHUTDOWN
        assert r.node.outputs[3][0] == GATE_CLOSED_COUNT
        assert all(row["faults"] & F.WATCHDOG for row in r.rows[3:])
    finally:
        release.set()
        worker.join(5.0)
        r.close()


def _silence_until_lost(r: Rig) -> None:
    """10 healthy ticks, then the plant process hangs (no frames, no heartbeat) until the firmware
    declares it lost: the trip, the safe state, the heartbeat lost too."""
    r.node.heartbeat_every = 5
    r.tick(10)
    assert all(row["faults"] == 0 for row in r.rows)
    r.node.silent = True
    for _ in range(200):
        row = r.tick()
        if row["faults"] & F.PLANT_LOST:
            break
    assert row["faults"] & F.PLANT_LOST and row["fw_events"] & EV_PLANT_LOST
    assert row["faults"] & F.ESD_LATCHED and row["do"] & codec.DO_EMERGENCY_SHUTDOWN
    assert row["faults"] & F.HEARTBEAT_LOST and row["fw_events"] & EV_INPUT_INCOMPLETE
    assert row["gate_count"] == GATE_CLOSED_COUNT


def test_silent_plant_is_declared_lost_and_shuts_down(request):
    r = Rig(f"fw-{request.node.name}", threaded=True, plant_timeout=0.2, heartbeat_timeout=0.2)
    try:
        _silence_until_lost(r)
        assert r.rows[-1]["faults"] & F.HEARTBEAT_LOST    # (the fault matrix reads it here)
        n = len(r.rows)
        r.tick(2)                           # still running, SYNC keeps going
        for _ in range(200):                # (the node's receive thread may still be on its way)
            if r.node.syncs[-1] == r.rows[-1]["k"]:
                break
            threading.Event().wait(0.01)
        assert r.node.syncs[-1] == r.rows[-1]["k"]
        assert r.rows[-1]["faults"] & F.INPUT_MISSING      # IN_MISS_S of incomplete sets in a row
        r.node.silent = False               # the plant is back: ESD stays latched until reset
        r.tick(3)
        assert r.rows[-1]["faults"] & F.ESD_LATCHED and not r.rows[-1]["faults"] & F.INPUT_MISSING
        assert [bool(row["fw_events"] & supervision.EV_PLANT_BACK) for row in r.rows[-3:]] == [True, False, False]
        before = len(r.rows)
        r.node.silent = True                # silent again before a reset: the latch holds, no new
        for _ in range(200):                # PLANT_LOST event, and the next frames are "back" again
            row = r.tick()
            if r.fw.inputs.plant_timer.expired():
                break
        assert r.fw.inputs.plant_timer.expired() and not any(x["fw_events"] & EV_PLANT_LOST for x in r.rows[n:])
        r.node.silent = False
        r.tick(3)
        assert [bool(row["fw_events"] & supervision.EV_PLANT_BACK) for row in r.rows[-3:]] == [True, False, False]
        n += len(r.rows) - before
        row = _estop_reset(r)
        assert row["fw_events"] & EV_ESD_RESET and not row["faults"] & (F.PLANT_LOST | F.ESD_LATCHED)
        assert len(r.rows) == n + 6
    finally:
        r.close()


def test_silent_plant_is_declared_lost_by_the_c_core(request):
    """test_silent_plant_is_declared_lost_and_shuts_down with the C application: its plant and
    heartbeat timers on the board's wall clock, the trip, the frames back, the reset."""
    r = Rig(f"fw-{request.node.name}", threaded=True, core="c", plant_timeout=0.2, heartbeat_timeout=0.2)
    try:
        _silence_until_lost(r)
        r.tick(2)
        assert r.rows[-1]["faults"] & F.INPUT_MISSING
        r.node.silent = False
        r.tick(3)
        assert r.rows[-1]["faults"] & F.ESD_LATCHED and not r.rows[-1]["faults"] & F.INPUT_MISSING
        assert [bool(row["fw_events"] & supervision.EV_PLANT_BACK) for row in r.rows[-3:]] == [True, False, False]
        row = _estop_reset(r)
        assert row["fw_events"] & EV_ESD_RESET and not row["faults"] & (F.PLANT_LOST | F.ESD_LATCHED)
    finally:
        r.close()


def test_mailbox_command_reaches_the_law(rig):
    from governor_fw.control.governor import CMD_START
    rig.node.unit_count = 0
    rig.tick(2)
    assert rig.fw.mailbox.post(CMD_START)
    r = rig.tick()
    assert r["fw_events"] & supervision.EV_COMMAND and rig.fw.snapshot.inputs.command == CMD_START
    rig.tick()
    assert rig.fw.snapshot.inputs.command == 0


@pytest.mark.parametrize("core", CORES)
def test_receive_errors_are_flagged_and_the_receive_thread_survives(request, core):
    r = Rig(f"fw-{request.node.name}", threaded=True, core=core)
    try:
        r.tick(3)
        real = r.fw.can.bus._recv_internal
        state = {"n": 0}

        def flaky(timeout):
            if state["n"] < 2:
                state["n"] += 1
                raise can.CanOperationError("malformed datagram")
            return real(timeout)

        r.fw.can.bus._recv_internal = flaky
        rows = [r.tick() for _ in range(5)]
        assert any(row["faults"] & F.CAN_RX_ERROR for row in rows)
        assert rows[-1]["faults"] == 0 and r.fw.can.rx_errors == 2
        assert r.fw.can._notifier._readers[0].is_alive()
    finally:
        r.close()


@pytest.mark.parametrize("core", CORES)
def test_lockstep_burst_ends_at_its_last_frame_without_a_wall_window(request, core):
    """A frame the plant withholds is known missing when the burst's last frame (TPDO4) comes:
    with a 30 s plant timeout this test would hang if the firmware waited on the wall clock."""
    r = Rig(f"fw-{request.node.name}", threaded=True, plant_timeout=30.0, core=core)
    try:
        for k in range(2, 8):
            r.node.drop[k] = {codec.ID_TPDO3}
        r.tick(10)
        assert all(row["fw_events"] & EV_INPUT_INCOMPLETE for row in r.rows[2:8])
        assert r.rows[7]["faults"] & F.INPUT_MISSING and r.rows[9]["faults"] == 0
        assert not any(row["faults"] & F.PLANT_LOST for row in r.rows)
    finally:
        r.close()


@pytest.mark.parametrize("core", CORES)
def test_lockstep_lost_last_frame_ends_at_the_next_heartbeat(request, core):
    """TPDO4 lost: the node's heartbeat, sent after its burst, closes the set (no wall window)."""
    r = Rig(f"fw-{request.node.name}", threaded=True, plant_timeout=30.0, core=core)
    r.node.heartbeat_every = 1
    try:
        r.node.drop[4] = {codec.ID_TPDO4}
        r.node.drop[5] = {codec.ID_TPDO2, codec.ID_TPDO4}
        r.tick(8)
        assert [bool(row["fw_events"] & EV_INPUT_INCOMPLETE) for row in r.rows] == \
            [False] * 4 + [True, True] + [False] * 2
        assert not r.rows[4]["psp_valid"] and r.rows[4]["speed_valid"]
        assert not r.rows[5]["speed_valid"] and r.rows[5]["gate_valid"]
        assert r.rows[7]["faults"] == 0
    finally:
        r.close()


@pytest.mark.parametrize("core", CORES)
def test_lockstep_whole_burst_withheld_node_alive_is_missing_not_plant_lost(request, core):
    """No TPDO at all for some ticks while the node's heartbeat runs: those sets are
    incomplete (INPUT_MISSING after IN_MISS_S), the plant is not lost, the loop goes on."""
    r = Rig(f"fw-{request.node.name}", threaded=True, plant_timeout=30.0, core=core)
    r.node.start_heartbeat(0.01)
    try:
        all_ids = {codec.ID_TPDO1, codec.ID_TPDO2, codec.ID_TPDO3, codec.ID_TPDO4}
        for k in (3, 4, 5):
            r.node.drop[k] = all_ids
        r.tick(8)
        assert [bool(row["fw_events"] & EV_INPUT_INCOMPLETE) for row in r.rows] == \
            [False] * 3 + [True] * 3 + [False] * 2
        assert r.rows[5]["faults"] & F.INPUT_MISSING and not r.rows[5]["faults"] & F.PLANT_LOST
        assert r.rows[7]["faults"] == 0
        assert core == "c" or r.fw.inputs.n_no_answer == 3    # the Python input image's counter
    finally:
        r.close()


@pytest.mark.parametrize("core", CORES)
def test_lockstep_node_stopped_heartbeat_is_plant_lost_at_once(request, core):
    """The I/O node says NMT 'stopped' (it is leaving): PLANT_LOST without waiting for the timeout."""
    r = Rig(f"fw-{request.node.name}", threaded=True, plant_timeout=30.0, core=core)
    try:
        r.tick(3)

        def stopping(node, k):
            if k == 3:
                node.silent = True
                node.bus.send(can.Message(arbitration_id=codec.ID_HB_IO, is_extended_id=False,
                                          data=bytes([codec.NMT_STOPPED])))
        r.node.hook = stopping
        row = r.tick()
        assert row["faults"] & F.PLANT_LOST and row["fw_events"] & EV_PLANT_LOST
        assert row["do"] & codec.DO_EMERGENCY_SHUTDOWN
        r.tick(2)                            # keeps running (the plant timer expires later)
        assert len(r.rows) == 6
    finally:
        r.close()


def test_ground_station_setpoint_overrides_the_lcu_until_it_changes(rig):
    rig.node.power_sp = codec.power_setpoint_to_raw(0.3)
    rig.tick(2)
    assert rig.fw.snapshot.inputs.power_setpoint == pytest.approx(0.3, abs=1e-4)
    assert rig.fw.mailbox.post(app.CMD_POWER_SETPOINT, 0.7)
    rig.tick()
    assert rig.fw.snapshot.inputs.power_setpoint == 0.7 and rig.fw.snapshot.inputs.command == 0    # not passed on as a law command
    rig.tick(3)
    assert rig.fw.snapshot.inputs.power_setpoint == 0.7                                 # the LCU still sends 0.3
    rig.node.power_sp = codec.power_setpoint_to_raw(0.5)                    # the LCU moves: it wins
    rig.tick()
    assert rig.fw.snapshot.inputs.power_setpoint == pytest.approx(0.5, abs=1e-4)
    assert rig.fw.mailbox.post(app.CMD_FREQ_SETPOINT, 1.01)
    rig.tick()
    assert rig.fw.snapshot.inputs.freq_setpoint == 1.01 and rig.fw.snapshot.inputs.freq_setpoint_valid


def test_tick_tags_wrap_without_faults(rig):
    rig.fw.pit.start(65530)                 # jump close to the 16-bit tag wrap
    rig.tick(12)
    assert [r["k"] for r in rig.rows] == list(range(65530, 65542))
    assert all(r["faults"] == 0 for r in rig.rows)
    assert sorted(rig.node.outputs) == sorted(k & 0xFFFF for k in range(65530, 65542))
    rig.node.stale[65545] = -65536          # the same 16-bit tag one wrap ago is NOT detectable by the tag...
    rig.node.stale[65546] = -1              # ...but one tick old is (a second copy of tick k-1's TPDO1)
    rig.tick(5)
    by_k = {r["k"]: r for r in rig.rows}
    assert by_k[65545]["faults"] == 0       # documented limit: a tag 65536 ticks (21.8 min at 20 ms) old aliases
    assert by_k[65546]["faults"] == F.INPUT_DUPLICATE and by_k[65546]["fw_events"] & EV_INPUT_INCOMPLETE


@pytest.mark.parametrize("core", CORES)
def test_lockstep_stopped_node_that_answers_again_is_taken_up_and_reset(request, core):
    """One 'stopped' heartbeat, then the node answers as before (a spoofed frame, or a restart):
    PLANT_LOST at once, the next bursts are taken up again (the window waits for them), and the
    LCU's e-stop reset clears the latch (issue 17, point 3)."""
    r = Rig(f"fw-{request.node.name}", threaded=True, plant_timeout=30.0, core=core)
    try:
        r.tick(3)

        def script(node, k):
            if k == 3:
                node.bus.send(can.Message(arbitration_id=codec.ID_HB_IO, is_extended_id=False,
                                          data=bytes([codec.NMT_STOPPED])))
            node.di2 = codec.DI2_ESTOP_RESET if 8 <= k < 10 else 0
        r.node.hook = script
        r.tick(12)
        assert r.rows[3]["faults"] & F.PLANT_LOST
        assert core == "c" or (r.fw.inputs.n_peer_back == 1 and not r.fw.inputs.peer_stopped)
        assert all(not row["fw_events"] & EV_INPUT_INCOMPLETE for row in r.rows[5:])
        assert any(row["fw_events"] & EV_ESD_RESET for row in r.rows[8:11])
        assert not r.rows[-1]["faults"] & (F.PLANT_LOST | F.ESD_LATCHED)
    finally:
        r.close()


def test_head_blade_and_grid_signals_lost_are_flagged_and_invalid(request):
    """Open-circuit head and blade transducers (Kaplan: blade feedback supervised) and a lost
    grid frequency capture: each channel invalid with its own fault bit, last good value held."""
    r = Rig(f"fw-{request.node.name}", blade_used=True)
    try:
        r.tick(3)
        r.node.head = ma_to_count(1.0)
        r.node.blade = ma_to_count(1.0)
        r.node.grid_count = 0
        row = r.tick()
        assert row["faults"] & F.HEAD_MEAS_FAIL and not row["head_valid"]
        assert row["faults"] & F.BLADE_FB_FAIL and row["faults"] & F.AI_OPEN_CIRCUIT
        assert row["faults"] & F.GRID_FREQ_FAIL and not row["grid_valid"]
        assert not r.fw.gin.blade_valid
    finally:
        r.close()


def test_failed_transmit_is_flagged_and_the_firmware_keeps_running(rig):
    """The controller refuses sends (bus off, a full adapter queue): CAN_TX_ERROR, the frames stay
    queued and go out once the bus takes them again."""
    rig.tick(3)
    real_send = rig.fw.can.bus.send

    def refuse(msg, timeout=None):
        raise can.CanOperationError("bus off")
    rig.fw.can.bus.send = refuse
    try:
        row = rig.tick()
    finally:
        rig.fw.can.bus.send = real_send
    assert row["faults"] & F.CAN_TX_ERROR and rig.fw.can.tx_errors > 0
    rig.tick(3)
    assert not rig.rows[-1]["faults"] & F.CAN_TX_ERROR
    assert len(rig.rows) == 7


def test_realtime_cycle_longer_than_the_period_is_an_overrun(request):
    from governor_fw.kernel import REALTIME

    class SlowLaw(GovernorLaw):
        def step(self, inp):
            if self.calls == 4:
                threading.Event().wait(0.035)   # one cycle longer than T (20 ms)
            self.calls += 1
            return super().step(inp)

    law = SlowLaw(GovernorConfig())
    law.calls = 0
    r = Rig(f"fw-{request.node.name}", law=law, mode=REALTIME)
    try:
        r.tick(8)
        assert r.fw.pit.stats.overruns + r.fw.pit.stats.missed >= 1
        assert any(row["faults"] & F.OVERRUN for row in r.rows[5:])
        assert not any(row["faults"] & F.ESD_LATCHED for row in r.rows)   # reported, no trip
    finally:
        r.close()
