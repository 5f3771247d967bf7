"""The C firmware's HAL record (governor_fw/c/gfw_hal.h gfw_hal_t; its ctypes mirror is
governor_fw/core_c/records.py) and a HAL implemented in Python with ctypes callbacks: the shape of the ctypes core (the Python
super-loop and bus under the C application); and the Python side's stand-in, a CAN controller that
records what the Python rooms transmit. Used by the tests of the C rooms that call the HAL."""
from __future__ import annotations

from governor_fw.core_c.records import CAN_FLUSH, CAN_SEND, COUNTERS, CRIT_ENTER, CRIT_EXIT, DI_READ, DO_WRITE, \
    NV_READ, NV_WRITE, TIMER_START, VOID, WAIT_WAKE, WALL_NOW, Counters, Hal  # noqa: F401 (re-exported)


class RecordingCan:
    """The CAN controller as OutputStage uses it: transmit(mailbox) -> accepted unless ``refuse(n)``
    for the n-th frame offered; keeps the bytes sent."""

    def __init__(self, refuse=lambda n: False) -> None:
        self.sent: list[tuple[int, bytes]] = []
        self.offered = 0
        self.refuse = refuse

    def transmit(self, mb) -> bool:
        self.offered += 1
        if self.refuse(self.offered):
            return False
        self.sent.append((mb.msg.arbitration_id, bytes(mb.data)))
        return True


class PythonHal:
    """A gfw_hal_t whose CAN send appends (id, payload) to ``sent`` (refusing when ``refuse(n)``
    says so for the n-th frame), with a nestable critical section that counts its depth; the other
    members do what a ctypes core with the Python bus does (nothing board-specific). ``hal`` is
    the record to hand to C; keep this object alive as long as C may call it."""

    def __init__(self, refuse=lambda n: False) -> None:
        self.sent: list[tuple[int, bytes]] = []
        self.offered = 0
        self.depth = 0
        self.refuse = refuse

        def can_send(_ctx, frame):
            f = frame.contents
            self.offered += 1
            if self.refuse(self.offered):
                return False
            self.sent.append((f.id, bytes(f.data[:f.dlc])))
            return True

        self.entries = 0

        def enter(_ctx):
            self.entries += 1
            self.depth += 1
            return self.depth - 1

        def leave(_ctx, state):
            self.depth = state

        self._keep = [CAN_SEND(can_send), CAN_FLUSH(lambda _c: 0), COUNTERS(lambda _c, _o: None),
                      WALL_NOW(lambda _c: 0.0), WAIT_WAKE(lambda _c, _t: False), VOID(lambda _c: None),
                      CRIT_ENTER(enter), CRIT_EXIT(leave), DI_READ(lambda _c, _b, _b2: False),
                      DO_WRITE(lambda _c, _b: None), TIMER_START(lambda _c, _p: False), VOID(lambda _c: None),
                      VOID(lambda _c: None), NV_READ(lambda _c, _b, _n, _l: 1), NV_WRITE(lambda _c, _i, _n, _m: False)]
        k = self._keep
        self.hal = Hal(ctx=None, can_send=k[0], can_flush=k[1], counters=k[2], wall_now=k[3], wait_wake=k[4],
                       wake=k[5], critical_enter=k[6], critical_exit=k[7], di_read=k[8], do_write=k[9],
                       watchdog_timer_start=k[10], watchdog_timer_stop=k[11], watchdog_kick=k[12],
                       nv_read=k[13], nv_write=k[14])
