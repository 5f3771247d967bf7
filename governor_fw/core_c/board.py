"""The "board" of the ctypes core: a gfw_hal_t (governor_fw/c/gfw_hal.h) whose members are the
Python firmware's own drivers and kernel, so the C application runs on the same bus, clock,
interrupt controller and PIT as the Python one (PORTING.md, "The ctypes core").

    member                 what it does here
    can_send / can_flush   CanController.transmit / flush (one TxMailbox per identifier we send)
    counters               the controller's counters, the receive line's ISR faults, PIT overruns
    tick_wait, cycle_done  NULL: the Python super-loop and PIT run the loop (app.py run)
    wall_now               Clock.wall
    wait_wake              polled receive: CanController.poll (the receive ISR runs in it);
                           threaded: the PIC's WFI
    wake                   InterruptController.wake
    critical_enter / exit  the PIC's global interrupt disable (its re-entrant lock)
    di_read / do_write     the DI come with the I/O node's TPDO3, the DO go out on RPDO2: nothing local
    watchdog timer         a thread raising IRQ_WATCHDOG every period (the C timer entry runs as its ISR)
    nv_read / nv_write     none: the Python ParamStore keeps the EEPROM (the values reach init)
    background             the firmware's trace, parameter store and ground link (``on_background``)
"""
from __future__ import annotations

import ctypes as C

from governor_fw.core_c import records as R
from governor_fw.hal import codec
from governor_fw.hal.can_controller import CanController, TxMailbox
from governor_fw.kernel import IRQ_CAN_RX, IRQ_WATCHDOG, Clock, InterruptController, IntervalTimer, PeriodicTimer

NV_MISSING = 1   # gfw_nv_status_t GFW_NV_MISSING
_U32 = 0xFFFFFFFF


class PythonBoard:
    """The HAL record over the Python drivers. ``hal`` is what C gets; keep this object alive as long
    as the application may call it (it holds the callbacks). ``poll``: the polled receive (None:
    threaded ISR, wait in the PIC's WFI); ``timer_thread``: whether the watchdog gets its timer."""

    def __init__(self, can: CanController, pic: InterruptController, clock: Clock, pit: IntervalTimer,
                 poll=None, timer_thread: bool = True, rec=R) -> None:
        self.can = can
        self.pic = pic
        self.clock = clock
        self.pit = pit
        self.poll = poll
        self.timer_thread = timer_thread
        self.on_background = None          # on_background(k): the Python part of the background
        self.on_watchdog_timer = None      # the C timer entry (IRQ_WATCHDOG's handler)
        self._tx = {i: TxMailbox(i, dlc) for i, dlc in ((codec.ID_SYNC, codec.DLC_SYNC),
                                                        (codec.ID_RPDO1, codec.DLC_RPDO1),
                                                        (codec.ID_RPDO2, codec.DLC_RPDO2),
                                                        (codec.ID_HB_FW, codec.DLC_HB))}
        self._timer: PeriodicTimer | None = None
        self.refused_frames = 0            # can_send calls with an identifier we do not send
        # an exception in a callback cannot cross C: kept here, raised by the caller after the C call
        self.error: BaseException | None = None
        # wall time for the C application: the clock's, or in the float build the time since this
        # board began (binary32 keeps 1 ms there for hours, not on a machine's uptime; gfw_hal.h)
        origin = clock.wall() if rec.REAL is C.c_float else 0.0
        wall = (lambda _c: clock.wall() - origin) if origin else (lambda _c: clock.wall())
        cb = (rec.CAN_SEND(self._can_send), rec.CAN_FLUSH(self._can_flush), rec.COUNTERS(self._counters),
              rec.WALL_NOW(wall), rec.WAIT_WAKE(self._wait_wake), rec.VOID(lambda _c: pic.wake()),
              rec.CRIT_ENTER(self._enter), rec.CRIT_EXIT(self._exit), rec.DI_READ(lambda _c, _b, _b2: False),
              rec.DO_WRITE(lambda _c, _b: None), rec.TIMER_START(self._timer_start), rec.VOID(self._timer_end),
              rec.VOID(lambda _c: None), rec.NV_READ(lambda _c, _b, _n, _l: NV_MISSING),
              rec.NV_WRITE(lambda _c, _i, _n, _m: False), rec.BACKGROUND(self._background))
        self._keep = cb
        self.hal = rec.Hal(ctx=None, can_send=cb[0], can_flush=cb[1], counters=cb[2], wall_now=cb[3],
                         wait_wake=cb[4], wake=cb[5], critical_enter=cb[6], critical_exit=cb[7], di_read=cb[8],
                         do_write=cb[9], watchdog_timer_start=cb[10], watchdog_timer_stop=cb[11],
                         watchdog_kick=cb[12], nv_read=cb[13], nv_write=cb[14], background=cb[15])
        pic.register(IRQ_WATCHDOG, self._watchdog_irq, priority=0)

    # -- CAN ---------------------------------------------------------------------------------------
    def _can_send(self, _ctx, frame) -> bool:
        f = frame.contents
        mb = self._tx.get(f.id)
        if mb is None or f.dlc != len(mb.data):
            self.refused_frames += 1
            return False
        mb.data[:] = bytes(f.data[:f.dlc])
        return self.can.transmit(mb)

    def _can_flush(self, _ctx) -> int:
        return self.can.flush() if self.can.tx_pending else 0

    def _counters(self, _ctx, out) -> None:
        c = self.can
        o = out.contents
        st = self.pit.stats
        o.rx_unknown = c.rx_unknown & _U32
        o.rx_errors = (c.rx_errors + c.rx_error_frames + self.pic.stats(IRQ_CAN_RX)[3]) & _U32
        o.tx_errors = (c.tx_errors + c.tx_overflow) & _U32
        o.rx_conflict = c.rx_conflict & _U32
        o.overruns = (st.overruns + st.missed) & _U32

    # -- waits and the critical section -----------------------------------------------------------------
    def _wait_wake(self, _ctx, timeout: float) -> bool:
        try:
            if self.poll is not None:
                return bool(self.poll(max(timeout, 0.0)))   # frames handled (None: a poll that does not count)
            return self.pic.wait_for_interrupt(max(timeout, 0.0))
        except BaseException as exc:   # noqa: BLE001 (kept and raised after the C call)
            self.error = self.error or exc
            return False

    def _enter(self, _ctx) -> int:
        self.pic.disable_irq()
        return 0

    def _exit(self, _ctx, _state) -> None:
        self.pic.enable_irq()

    # -- watchdog timer ----------------------------------------------------------------------------------
    def _timer_start(self, _ctx, period: float) -> bool:
        if not self.timer_thread:
            return False
        if self._timer is None:     # the timer's "interrupt": IRQ_WATCHDOG, serialised with the ISRs
            self._timer = PeriodicTimer(period, lambda: self.pic.request(IRQ_WATCHDOG, None), "watchdog")
            self._timer.start()
        return True

    def _timer_end(self, _ctx) -> None:
        if self._timer is not None:
            self._timer.stop()
            self._timer = None

    def _watchdog_irq(self, _arg) -> None:
        if self.on_watchdog_timer is not None:
            self.on_watchdog_timer()

    def _background(self, _ctx, k: int) -> None:
        if self.on_background is not None:
            try:
                self.on_background(k)
            except BaseException as exc:   # noqa: BLE001 (kept and raised after the C call)
                self.error = self.error or exc

    def raise_error(self) -> None:
        """Raise what a callback kept (after the C call returned)."""
        exc, self.error = self.error, None
        if exc is not None:
            raise exc


def frame_buffer() -> C.Array:
    """A receive buffer for the C receive entry (8 bytes)."""
    return (C.c_uint8 * 8)()
