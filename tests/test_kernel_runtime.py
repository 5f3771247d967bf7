"""Kernel: clock, PIT (lockstep / realtime with a fake wall clock), PIC
(priorities, masking, critical section, ISR faults), watchdog, soft timer,
mailbox. No wall-clock deadline is asserted: time is a fake clock the test
advances."""
from __future__ import annotations

import threading

import pytest

from governor_fw.kernel import (IRQ_CAN_ERROR, IRQ_CAN_RX, IRQ_PIT, IRQ_WATCHDOG, LOCKSTEP, REALTIME, Clock,
                                InterruptController, IntervalTimer, Mailbox, SoftTimer, Watchdog)
from tests.support.fake_wall_clock import FakeStop, FakeWall


def test_clock_is_k_times_t():
    c = Clock(0.02)
    c.tick = 150
    assert c.now() == 150 * 0.02 and c.time_of(7) == 7 * 0.02
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="control period"):
            Clock(bad)


def test_lockstep_unpaced_fires_immediately_in_sequence():
    wall = FakeWall()
    pit = IntervalTimer(Clock(0.02, wall=wall), LOCKSTEP, speedup=0.0)
    pit.start()
    ks = []
    for _ in range(5):
        ks.append(pit.wait_tick())
        wall.t += 0.5          # a slow plant: time is still k*T
        pit.cycle_done()
    assert ks == [0, 1, 2, 3, 4]
    assert pit.clock.now() == pytest.approx(4 * 0.02)
    assert pit.stats.missed == 0 and pit.stats.overruns == 0   # lockstep never counts overruns


def test_lockstep_speedup_paces_at_absolute_deadlines():
    wall = FakeWall(10.0)
    clock = Clock(0.02, wall=wall)
    pit = IntervalTimer(clock, LOCKSTEP, speedup=4.0)
    pit._stop = FakeStop(wall)
    pit.start()
    for k in range(4):
        assert pit.wait_tick() == k
        wall.t += 0.001        # the cycle takes 1 ms
        pit.cycle_done()
    # ticks fire at t0 + k*T/4 = 10.0, 10.005, 10.010, 10.015: the waits fill up to the deadline
    assert pit.deadline(3) == pytest.approx(10.015)
    assert wall.t == pytest.approx(10.016)
    assert all(w == pytest.approx(0.004) for w in pit._stop.waits)


def test_realtime_absolute_deadlines_no_drift_and_missed_cycles():
    wall = FakeWall(0.0)
    clock = Clock(0.01, wall=wall)
    pit = IntervalTimer(clock, REALTIME)
    pit._stop = FakeStop(wall)
    pit.start()
    assert pit.wait_tick() == 0
    wall.t += 0.002
    pit.cycle_done()
    assert pit.wait_tick() == 1 and wall.t == pytest.approx(0.01)   # slept to the deadline, not 10 ms after the end
    wall.t += 0.035            # an overrun of 3.5 periods
    assert pit.cycle_done() == pytest.approx(0.035)
    assert pit.stats.overruns == 1
    k = pit.wait_tick()        # deadlines of 2, 3, 4 passed by a whole period: skipped
    assert k == 4 and pit.stats.missed == 2
    assert clock.tick == 4 and clock.now() == pytest.approx(0.04)
    pit.cycle_done()
    s = pit.stats.summary()
    assert s["missed_cycles"] == 2 and s["overruns"] == 1 and s["ticks"] == 3
    assert s["exec_max"] == pytest.approx(0.035) and "jitter_p99" in s


def test_pit_rejects_bad_mode_and_speedup():
    with pytest.raises(ValueError, match="mode"):
        IntervalTimer(Clock(0.02), mode=7)
    with pytest.raises(ValueError, match="speedup"):
        IntervalTimer(Clock(0.02), LOCKSTEP, speedup=-1.0)


def test_pit_stop_returns_minus_one():
    pit = IntervalTimer(Clock(0.02), LOCKSTEP)
    pit.start()
    pit.stop()
    assert pit.wait_tick() == -1


def test_pic_runs_handler_and_counts():
    pic = InterruptController()
    got = []
    pic.register(IRQ_CAN_RX, got.append, priority=2)
    pic.request(IRQ_CAN_RX, "a")
    assert got == ["a"] and pic.stats(IRQ_CAN_RX) == (1, 0, 0, 0)


def test_pic_masked_requests_pend_and_run_by_priority_on_unmask():
    pic = InterruptController()
    order = []
    pic.register(IRQ_PIT, lambda a: order.append(("pit", a)), priority=3)
    pic.register(IRQ_CAN_RX, lambda a: order.append(("rx", a)), priority=2)
    pic.register(IRQ_WATCHDOG, lambda a: order.append(("wdt", a)), priority=0)
    with pic.critical_section():
        for irq in (IRQ_PIT, IRQ_CAN_RX, IRQ_WATCHDOG):
            pic.mask(irq)
    pic.request(IRQ_PIT, 1)
    pic.request(IRQ_CAN_RX, 2)
    pic.request(IRQ_CAN_RX, 3)
    pic.request(IRQ_WATCHDOG, 4)
    assert order == [] and pic.stats(IRQ_CAN_RX)[1] == 2
    pic.unmask(IRQ_PIT)        # only PIT unmasked: it runs
    assert order == [("pit", 1)]
    with pic.critical_section():
        pic._lines[IRQ_CAN_RX].masked = False
        pic._lines[IRQ_WATCHDOG].masked = False
        pic._service_pending()
    # highest priority first, FIFO within a line
    assert order == [("pit", 1), ("wdt", 4), ("rx", 2), ("rx", 3)]


def test_pic_pending_fifo_is_bounded_and_counts_overflow():
    from governor_fw.kernel.pic import PENDING_DEPTH
    pic = InterruptController()
    got = []
    pic.register(IRQ_CAN_RX, got.append, priority=2)
    pic.mask(IRQ_CAN_RX)
    for i in range(PENDING_DEPTH + 5):
        pic.request(IRQ_CAN_RX, i)
    assert pic.stats(IRQ_CAN_RX)[2] == 5
    pic.unmask(IRQ_CAN_RX)
    assert got == list(range(PENDING_DEPTH))


def test_pic_handler_exception_is_counted_not_raised():
    pic = InterruptController()

    def bad(arg):
        raise RuntimeError("ISR bug")

    pic.register(IRQ_CAN_ERROR, bad, priority=1)
    pic.request(IRQ_CAN_ERROR, None)           # must not raise into the hardware thread
    assert pic.stats(IRQ_CAN_ERROR)[3] == 1
    assert isinstance(pic.last_exception(IRQ_CAN_ERROR), RuntimeError)


def test_critical_section_excludes_isr_from_another_thread():
    pic = InterruptController()
    shared = {"a": 0, "b": 0}
    torn = []

    def isr(_):
        # the ISR sees both halves updated together or not at all
        if shared["a"] != shared["b"]:
            torn.append((shared["a"], shared["b"]))

    pic.register(IRQ_CAN_RX, isr, priority=2)
    stop = threading.Event()

    def hw():
        while not stop.is_set():
            pic.request(IRQ_CAN_RX, None)

    t = threading.Thread(target=hw)
    t.start()
    try:
        for i in range(20000):
            with pic.critical_section():
                shared["a"] = i
                shared["b"] = i
    finally:
        stop.set()
        t.join()
    assert torn == []
    assert pic.stats(IRQ_CAN_RX)[0] > 0


def test_wait_for_interrupt_woken_by_isr():
    pic = InterruptController()
    pic.register(IRQ_CAN_RX, lambda a: pic.wake(), priority=2)
    t = threading.Thread(target=pic.request, args=(IRQ_CAN_RX, None))
    t.start()
    assert pic.wait_for_interrupt(10.0) is True
    t.join()


def test_register_rejects_bad_line():
    with pytest.raises(ValueError, match="interrupt line"):
        InterruptController().register(99, print, 0)


def test_watchdog_trips_on_overrun_and_latches():
    wall = FakeWall()
    clock = Clock(0.02, wall=wall)
    pic = InterruptController()
    trips = []
    pic.register(IRQ_WATCHDOG, trips.append, priority=0)
    wdt = Watchdog(clock, pic, timeout=0.1)
    wdt.start(thread=False)
    for _ in range(10):        # a healthy task: 5 ms per cycle, long idle waits between
        wdt.begin()
        wall.t += 0.005
        assert wdt.kick() is False
        wall.t += 3.0          # waiting for the plant is not supervised
    assert trips == []
    wdt.begin()
    wall.t += 0.25             # the task overran the 100 ms budget
    assert wdt.kick() is True
    assert trips == [1] and wdt.tripped
    wdt.begin()
    wall.t += 0.001
    assert wdt.kick() is True   # latched: a good cycle does not clear it
    assert trips == [1]         # and the interrupt is raised once
    wdt.reset()
    wdt.begin()
    assert wdt.kick() is False


def test_watchdog_timer_thread_trips_a_hung_task():
    clock = Clock(0.02)
    pic = InterruptController()
    fired = threading.Event()
    pic.register(IRQ_WATCHDOG, lambda a: fired.set(), priority=0)
    wdt = Watchdog(clock, pic, timeout=0.05)
    wdt.start(thread=True)
    try:
        wdt.begin()            # the task starts and never kicks: hung
        assert fired.wait(10.0), "watchdog thread did not trip a hung task"
        assert wdt.tripped and wdt.trips == 1
    finally:
        wdt.stop()


def test_watchdog_is_frozen_while_the_process_is_halted():
    """Debug freeze: a wall-clock gap the timer thread did not live through (SIGSTOP of the
    whole process, emulated by a jump of the wall clock between two of its wake-ups) is not
    counted; the same gap with the thread running is."""
    wall = FakeWall()
    clock = Clock(0.02, wall=wall)
    pic = InterruptController()
    trips = []
    pic.register(IRQ_WATCHDOG, trips.append, priority=0)
    wdt = Watchdog(clock, pic, timeout=0.4)      # the thread wakes every 0.1 s of real time
    wdt.start(thread=True)
    try:
        wdt.begin()
        wall.t += 5.0                            # halted 5 s inside the control task
        threading.Event().wait(0.35)             # the thread wakes ~3 times, each worth <= 0.1 s
        assert wdt.kick() is False and trips == []
        assert wdt.last_gap <= 0.2 + 1e-9
        wdt.begin()                              # a task that really runs long: the wall clock
        for _ in range(60):                      # advances with the thread's wake-ups
            wall.t += 0.05
            threading.Event().wait(0.05)
            if trips:
                break
        assert trips == [1] and wdt.tripped
    finally:
        wdt.stop()


def test_watchdog_rejects_bad_timeout():
    with pytest.raises(ValueError, match="watchdog timeout"):
        Watchdog(Clock(0.02), InterruptController(), 0.0)


def test_soft_timer():
    wall = FakeWall()
    t = SoftTimer(Clock(0.02, wall=wall), 1.5)
    assert not t.expired()         # not started: never expires
    t.restart()
    wall.t += 1.4
    assert not t.expired()
    wall.t += 0.2
    assert t.expired() and t.elapsed() == pytest.approx(1.6)
    t.restart()
    assert not t.expired()
    off = SoftTimer(Clock(0.02, wall=wall), 0.0)
    off.restart()
    wall.t += 100
    assert not off.expired()       # timeout 0 = disabled


def test_mailbox_bounded_fifo():
    mb = Mailbox(2)
    assert mb.fetch() == 0
    assert mb.post(5, 1.5) and mb.post(6)
    assert not mb.post(7) and mb.dropped == 1
    assert not mb.post(0)          # 0 = no command
    assert mb.fetch() == 5 and mb.value == 1.5
    assert mb.fetch() == 6 and mb.value == 0.0
    assert mb.fetch() == 0 and len(mb) == 0


def test_background_writer_keeps_order_survives_an_error_and_drains_at_close():
    """kernel/writer.py: what the ticks hand over is written in order, off the caller's thread;
    a failing write is counted and the rest still written; close() leaves nothing behind."""
    import threading as th
    from governor_fw.kernel import BackgroundWriter
    got, threads = [], set()

    def write(x):
        if x == 3:
            raise OSError("disk full")
        got.append(x)
        threads.add(th.current_thread().name)

    w = BackgroundWriter()
    for i in range(5):
        w.put(write, i)
    w.kick()
    for i in range(5, 2000):
        w.put(write, i)
    w.close()
    assert got == [i for i in range(2000) if i != 3]
    assert w.errors == 1 and isinstance(w.last_error, OSError) and w.written == 1999
    assert "fw.writer" in threads
