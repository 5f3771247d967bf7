"""The firmware image with the C application in its control path (``governor-fw run --core c``).

The Python super-loop, PIT, bus driver, trace, parameter store and MAVLink link stay as they are
(app.py Firmware); the cycle of each tick -- SYNC and the input window, the control task (input
image, conditioning, supervision, the control law, the output stage) and the background's bus
work -- is the C application's (governor_fw/c/gfw_app.c), called through ctypes on a HAL made of
the Python drivers (board.py). The CAN receive ISR hands every frame of the I/O node to the C
receive entry. What the trace and the ground link read is the C application's own records
(snapshot.inputs / .outputs are views of its law's inputs and outputs), so a run with the C core
writes the same trace as a run with the Python one when the C computes the same bits.
"""
from __future__ import annotations

import ctypes as C
import struct
from functools import partial
from pathlib import Path

from governor_fw.core_c import library
from governor_fw.core_c import records as R
from governor_fw.core_c.board import PythonBoard, frame_buffer
from governor_fw.app import Firmware
from governor_fw.hal import codec
from governor_fw.hal.input_wait import ReceiveMode
from governor_fw.params import mapping
from governor_fw.params.table import COUNT as PARAM_COUNT
from governor_fw.settings import FirmwareSettings
from governor_fw.snapshot import FirmwareSnapshot

_RX_IDS = ((codec.ID_TPDO1, codec.DLC_TPDO1), (codec.ID_TPDO2, codec.DLC_TPDO2), (codec.ID_TPDO3, codec.DLC_TPDO3),
           (codec.ID_TPDO4, codec.DLC_TPDO4), (codec.ID_HB_IO, codec.DLC_HB))
_PEER = {1: True, 0: False, -1: None}


class CoreMailbox:
    """The C application's mailbox as the ground link posts to it (kernel/mailbox.py post)."""

    __slots__ = ("_post", "_app")

    def __init__(self, lib, app) -> None:
        self._post = lib.gfw_app_post
        self._app = app

    def post(self, code: int, value: float = 0.0) -> bool:
        return bool(self._post(self._app, int(code), float(value)))


class CoreWatchdog:
    """What the run's report reads of the watchdog (its trips), from the C application."""

    __slots__ = ("_status",)

    def __init__(self, status) -> None:
        self._status = status

    @property
    def trips(self) -> int:
        return self._status().watchdog_trips


class CoreCFirmware(Firmware):
    """Firmware with the C application: ``boot()``, then ``run()`` or ``cycle()``, ``shutdown()``.
    ``config``: the control law's GovernorConfig the Python boot rule built from ``store`` (its period
    and whether the self-tuner's columns go into the trace); the C application builds its own from
    the store's values. ValueError names what the C init refused."""

    def __init__(self, settings: FirmwareSettings, bus, config, *, trace: str | None = None,
                 log_path: str | None = None, link=None, store=None,
                 receive: ReceiveMode = ReceiveMode.THREADED_ISR, poll=None, wall=None, lib=None,
                 c_build: str = library.DEFAULT_BUILD) -> None:
        self.config = config
        self.law = None
        self.c_build = c_build                       # the C firmware's arithmetic (library.BUILDS)
        self._rec = rec = R.for_build(c_build)      # its records' mirrors
        poll = self._platform(settings, bus, config.period, log_path, link, store, receive, poll, wall)
        self.board = PythonBoard(self.can, self.pic, self.clock, self.pit, poll,
                                 timer_thread=self.receive != ReceiveMode.SINGLE_THREAD, rec=rec)
        lib, size = library.load(c_build=c_build) if lib is None else lib
        self._lib = lib
        self.library_name = Path(lib._name).name     # the shared library the cycle runs in
        self._app = app = (C.c_uint64 * ((size + 7) // 8))()
        self._status = rec.AppStatus()
        self._init_application(settings, store)
        # the receive ISR: every frame of the I/O node to the C receive entry
        self._rx_buf = frame_buffer()
        self.can.set_handlers({i: (dlc, partial(self._rx, i)) for i, dlc in _RX_IDS}, self._rx_bad_length)
        self.can.on_own = self._own
        self.board.on_background = self._board_background
        self.board.on_watchdog_timer = partial(lib.gfw_app_watchdog_timer, app)
        self.snapshot = FirmwareSnapshot(lib.gfw_app_law_inputs(app).contents, lib.gfw_app_law_outputs(app).contents)
        self.snapshot.timing = self.pit.stats
        self._csnap = lib.gfw_app_snapshot(app).contents
        self.selftuner = lib.gfw_app_selftune(app).contents if config.selftune_enabled else None
        self._recorders(settings, trace, log_path, self.selftuner)
        self.mailbox = CoreMailbox(lib, app)
        self.watchdog = CoreWatchdog(self.status)

    def _init_application(self, settings: FirmwareSettings, store) -> None:
        lib = self._lib
        params = self._rec.Params()
        lib.gfw_params_defaults(C.byref(params))
        if store is not None:
            values = self._real_values(store.values)
            for i in range(PARAM_COUNT):
                params.value[i] = values[i]
                params.saved[i] = bool(store.saved[i])
            params.faults = store.faults
        cfg = self._rec.AppCfg(period=settings.period, mode=settings.mode, plant_timeout=settings.plant_timeout,
                       heartbeat_period=settings.heartbeat_period, watchdog_timeout=settings.watchdog_timeout,
                       boot_wait=settings.boot_wait)
        err = self._rec.AppError()
        if lib.gfw_app_init(self._app, C.byref(cfg), C.byref(self.board.hal), C.byref(params), C.byref(err)) != 0:
            text = C.create_string_buffer(96)
            lib.gfw_app_error_text(C.byref(err), text, len(text))
            raise ValueError(f"the C application refused its configuration ({text.value.decode()}, "
                             f"status {err.status})")

    def _real_values(self, values) -> list[float]:
        """The store's binary64 values as the C build holds them: in the float build each converted
        by the firmware's own gfw_real_from_binary64 (rounded to binary32 with integer operations, as
        a target converts a binary64 it is handed), in the double build as they are."""
        if self._rec.REAL is C.c_double:
            return list(values)
        conv = self._lib.gfw_real_from_binary64
        return [conv(struct.unpack("<Q", struct.pack("<d", float(v)))[0]) for v in values]

    def status(self) -> R.AppStatus:
        """The C application's counters now (gfw_app_status)."""
        self._lib.gfw_app_status(self._app, C.byref(self._status))
        return self._status

    # -- the receive ISR (CanController's dispatch, in interrupt context) ---------------------------
    def _rx(self, can_id: int, data) -> None:
        n = len(data)
        C.memmove(self._rx_buf, bytes(data), n)
        self._lib.gfw_app_rx(self._app, can_id, self._rx_buf, n)

    def _rx_bad_length(self, can_id: int) -> None:
        self._lib.gfw_app_rx(self._app, can_id, None, 0)   # the C image counts it (FRAME_LENGTH)

    def _own(self, can_id: int, data) -> None:
        n = len(data)
        C.memmove(self._rx_buf, bytes(data), n)
        self._lib.gfw_app_own_rx(self._app, can_id, self._rx_buf, n)

    # -- boot / shutdown / stop -------------------------------------------------------------------------
    def _boot_application(self) -> None:
        self._lib.gfw_app_boot(self._app)
        self.board.raise_error()
        st = self.status()
        self.peer_heard_at_boot = _PEER.get(st.peer_heard_at_boot)
        self.nmt_state = st.nmt_state

    def _halt_application(self) -> None:
        self._lib.gfw_app_shutdown(self._app)
        self.board.raise_error()

    def stop(self) -> None:
        super().stop()
        self._lib.gfw_app_stop(self._app)

    # -- the cycle ---------------------------------------------------------------------------------------
    def cycle(self, k: int, next_tick: int = -1) -> None:
        """The C application's cycle of tick k (app.py cycle); the Python part of its background runs
        inside it (the board's background hook: _board_background)."""
        if self.store is not None:
            self._lib.gfw_app_set_store_faults(self._app, self.store.faults)
        self._lib.gfw_app_cycle(self._app, k, next_tick)
        self.board.raise_error()
        done = self.status().ticks_run
        if done == self.ticks_run:
            return      # a stop during the window: no control task on partial inputs
        self.pit.cycle_done()
        if self.writer is not None:
            self.writer.kick()
        self.ticks_run = done

    def _board_background(self, k: int) -> None:
        """The board's background hook: publish the C snapshot (app.py _publish), then the trace,
        the parameter store and the ground link (app.py _record_and_serve)."""
        c = self._csnap
        s = self.snapshot
        s.faults = c.faults
        s.k = c.k
        s.t = c.t
        s.law_faults = c.law_faults
        self.alarms.update(c.k, 0, c.faults)
        self.alarms.update(c.k, 1, c.law_faults)
        s.events = c.events
        s.fw_events = c.fw_events
        s.gate_cmd_count = c.gate_cmd_count
        s.blade_cmd_count = c.blade_cmd_count
        s.do_bits = c.do_bits
        s.di_bits = c.di_bits
        s.rx_present = c.rx_present
        self._record_and_serve()

    def _acknowledge_store_faults(self) -> None:
        if self._lib.gfw_app_take_store_reset(self._app):
            self.store.reset_faults()

    def _apply_live_params(self) -> None:
        """A live parameter change into the C law (gfw_app_set_params). A refusal keeps the law as it
        was; its text is the Python mapping's (the same field, tests/test_c_mapping.py)."""
        values = (self._rec.REAL * PARAM_COUNT)(*self._real_values(self.store.values))
        field = C.c_int32(0)
        if self._lib.gfw_app_set_params(self._app, values, C.byref(field)) != 0:
            mapping.governor_config(self.store, self.config.period)    # raises the Python's ValueError
            name = self._lib.gfw_config_field_name(field.value).decode()
            raise ValueError(f"{name}: refused by the C law")
