"""The C application's entries (governor_fw/c/gfw_app.{h,c}) through ctypes, beside the in-loop proof
(tests/test_core_c.py): the init refuses what FirmwareSettings and the law refuse, names the part
and the field, and writes nothing of the record; every entry takes NULL; the mailbox holds 8 codes
and counts what it drops; the record sizes the Python side mirrors are the library's."""
from __future__ import annotations

import ctypes as C

import pytest

from governor_fw.core_c import library
from governor_fw.core_c import records as R
from governor_fw.params.table import PARAMS
from tests.support.c_build import STRICT_WARNINGS, fma_flags

INDEX = {d.name: i for i, d in enumerate(PARAMS)}


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    # the user path's build (library.build), with the stricter warnings every file builds clean under
    path = library.build(flags=STRICT_WARNINGS, out_dir=tmp_path_factory.mktemp("gfw"))
    lib, size = library.load(path)
    lib.size = size
    return lib


class Hal:
    """A HAL that records what the application sends; wall time moves only when the test says."""

    def __init__(self) -> None:
        self.sent: list[tuple[int, bytes]] = []
        self.now = 0.0
        cb = (R.CAN_SEND(self._send), R.CAN_FLUSH(lambda _c: 0), R.COUNTERS(lambda _c, _o: None),
              R.WALL_NOW(lambda _c: self.now), R.WAIT_WAKE(lambda _c, _t: False), R.VOID(lambda _c: None),
              R.CRIT_ENTER(lambda _c: 0), R.CRIT_EXIT(lambda _c, _s: None), R.DI_READ(lambda _c, _b, _b2: False),
              R.DO_WRITE(lambda _c, _b: None), R.TIMER_START(lambda _c, _p: False), R.VOID(lambda _c: None),
              R.VOID(lambda _c: None), R.NV_READ(lambda _c, _b, _n, _l: 1), R.NV_WRITE(lambda _c, _i, _n, _m: False))
        self._keep = cb
        self.hal = R.Hal(ctx=None, can_send=cb[0], can_flush=cb[1], counters=cb[2], wall_now=cb[3],
                         wait_wake=cb[4], wake=cb[5], critical_enter=cb[6], critical_exit=cb[7], di_read=cb[8],
                         do_write=cb[9], watchdog_timer_start=cb[10], watchdog_timer_stop=cb[11],
                         watchdog_kick=cb[12], nv_read=cb[13], nv_write=cb[14])

    def _send(self, _ctx, frame) -> bool:
        f = frame.contents
        self.sent.append((f.id, bytes(f.data[:f.dlc])))
        return True


def _cfg(**kw) -> R.AppCfg:
    base = dict(period=0.02, mode=0, plant_timeout=5.0, heartbeat_period=0.1, watchdog_timeout=0.5, boot_wait=0.0)
    base.update(kw)
    return R.AppCfg(**base)


def _params(lib, **values) -> R.Params:
    p = R.Params()
    assert lib.gfw_params_defaults(C.byref(p)) == 0
    for name, v in values.items():
        p.value[INDEX[name]] = v
    return p


def _init(lib, hal, cfg, params):
    app = (C.c_uint8 * lib.size)(*([0xA5] * lib.size))
    err = R.AppError()
    st = lib.gfw_app_init(app, C.byref(cfg), C.byref(hal.hal), C.byref(params), C.byref(err))
    text = C.create_string_buffer(96)
    lib.gfw_app_error_text(C.byref(err), text, len(text))
    return st, app, text.value.decode()


def test_the_ctypes_mirrors_match_the_library(lib):
    assert lib.size == R.check_layout(lib) > 0


def test_init_with_the_table_defaults_and_the_boot_heartbeat(lib):
    hal = Hal()
    st, app, text = _init(lib, hal, _cfg(), _params(lib))
    assert st == 0 and text == ""
    lib.gfw_app_boot(app)
    assert hal.sent == [(0x701, bytes([0x00]))]            # boot-up (NMT 0x00)
    status = R.AppStatus()
    lib.gfw_app_status(app, C.byref(status))
    assert status.nmt_state == 0x05 and status.peer_heard_at_boot == -1 and status.ticks_run == 0
    lib.gfw_app_shutdown(app)
    lib.gfw_app_shutdown(app)                              # once
    assert hal.sent[-1] == (0x701, bytes([0x04])) and len(hal.sent) == 2


@pytest.mark.parametrize("cfg, want", [
    (dict(period=0.0), "settings: period"), (dict(period=float("nan")), "settings: period"),
    (dict(mode=7), "settings: mode"), (dict(plant_timeout=-1.0), "settings: plant_timeout"),
    (dict(heartbeat_period=0.0), "settings: heartbeat_period"),
    (dict(watchdog_timeout=float("inf")), "settings: watchdog_timeout"), (dict(boot_wait=-0.5), "settings: boot_wait"),
])
def test_refused_settings_are_named_and_nothing_is_written(lib, cfg, want):
    st, app, text = _init(lib, Hal(), _cfg(**cfg), _params(lib))
    assert st < 0 and text == want
    assert bytes(app) == bytes([0xA5] * lib.size)


@pytest.mark.parametrize("values, want", [
    (dict(AI_GATE_4MA=0.5, AI_GATE_20MA=0.5), "spans: AI_GATE"),     # FirmwareSettings: the 4 / 20 mA values differ
    (dict(AO_BLADE_4MA=float("nan")), "spans: AO_BLADE"),
])
def test_refused_parameters_are_named_and_nothing_is_written(lib, values, want):
    st, app, text = _init(lib, Hal(), _cfg(), _params(lib, **values))
    assert st < 0 and text == want
    assert bytes(app) == bytes([0xA5] * lib.size)


def test_a_hal_with_a_member_missing_is_refused(lib):
    hal = Hal()
    hal.hal.wall_now = R.WALL_NOW()        # NULL
    st, app, text = _init(lib, hal, _cfg(), _params(lib))
    assert st < 0 and text == "hal" and bytes(app) == bytes([0xA5] * lib.size)


def test_every_entry_takes_null(lib):
    for name in ("gfw_app_boot", "gfw_app_shutdown", "gfw_app_stop", "gfw_app_watchdog_timer"):
        getattr(lib, name)(None)
    lib.gfw_app_cycle(None, 0, -1)
    assert lib.gfw_app_rx(None, 0x182, None, 0) == 0
    lib.gfw_app_own_rx(None, 0x080, None, 0)
    assert not lib.gfw_app_post(None, 1, 0.0)
    assert lib.gfw_app_set_params(None, None, None) < 0
    assert not lib.gfw_app_take_store_reset(None)
    assert not lib.gfw_app_snapshot(None) and not lib.gfw_app_law_inputs(None)
    assert not lib.gfw_app_law_outputs(None) and not lib.gfw_app_selftune(None)
    lib.gfw_app_error_text(None, None, 0)


def test_the_mailbox_holds_eight_codes_and_counts_the_dropped(lib):
    hal = Hal()
    st, app, _ = _init(lib, hal, _cfg(), _params(lib))
    assert st == 0
    assert not lib.gfw_app_post(app, 0, 0.0)               # code 0 is no command
    assert all(lib.gfw_app_post(app, 1, 0.0) for _ in range(8))
    assert not lib.gfw_app_post(app, 1, 0.0)
    status = R.AppStatus()
    lib.gfw_app_status(app, C.byref(status))
    assert status.mailbox_dropped == 1


def test_a_receive_call_without_data_is_counted_not_read(lib):
    hal = Hal()
    st, app, _ = _init(lib, hal, _cfg(), _params(lib))
    assert lib.gfw_app_rx(app, 0x182, None, 8) == 0
    status = R.AppStatus()
    lib.gfw_app_status(app, C.byref(status))
    assert status.rx_isr_faults == 1


def test_a_live_parameter_change_the_law_refuses_leaves_the_law_as_it_was(lib):
    hal = Hal()
    p = _params(lib)
    st, app, _ = _init(lib, hal, _cfg(), p)
    before = bytes(app)
    values = (C.c_double * len(PARAMS))(*p.value)
    values[INDEX["GATE_MIN"]] = 1.0                       # not below GATE_MAX: the law refuses it
    field = C.c_int32(-1)
    assert lib.gfw_app_set_params(app, values, C.byref(field)) < 0
    assert lib.gfw_config_field_name(field.value) == b"gate_max"     # as the Python names it
    assert bytes(app) == before


def _load(lib, image):
    """gfw_app_load_params on a HAL whose nv_read gives ``image`` (bytes), None = no image."""
    hal = Hal()

    def nv_read(_c, buf, cap, length):
        if image is None:
            return 1                                   # GFW_NV_MISSING
        C.memmove(buf, image, len(image))
        length[0] = len(image)
        return 0                                       # GFW_NV_IMAGE
    hal._nv = R.NV_READ(nv_read)
    hal.hal.nv_read = hal._nv
    p = R.Params()
    for i in range(len(PARAMS)):
        p.value[i] = 12345.0                           # what the record held before: overwritten
    buf = (C.c_uint8 * 4096)()
    assert lib.gfw_app_load_params(C.byref(p), C.byref(hal.hal), buf, len(buf)) == 0
    return p


def test_the_store_at_boot_is_the_python_stores(lib, tmp_path):
    """gfw_app_load_params (defaults, then the image the HAL reads) against ParamStore.boot."""
    from governor_fw.params.store import ParamStore
    path = tmp_path / "eeprom.bin"
    py = ParamStore(str(path))
    assert py.set("GOV_BP", 0.03)[0] and py.set("GOV_ALGO", 2)[0] and py.save()
    cases = [(path.read_bytes(), str(path)), (None, str(tmp_path / "none.bin")), (b"garbage" * 9, None)]
    for image, where in cases:
        if where is None:
            (tmp_path / "bad.bin").write_bytes(image)
            where = str(tmp_path / "bad.bin")
        want = ParamStore.boot(where)
        got = _load(lib, image)
        assert list(got.value) == list(want.values), where
        assert list(got.saved) == list(want.saved) and got.faults == want.faults, where


def test_a_build_that_breaks_a_build_rule_does_not_boot(tmp_path):
    """gfw_app_init runs the build rules' self-test first: a library built with FMA contraction
    (which the ctypes core's loader refuses before any init) refuses to boot, naming the rule."""
    path = library.build(flags=fma_flags(), out_dir=tmp_path)
    lib = library.declare(C.CDLL(str(path)))     # not load(): it refuses such a build before any init
    lib.size = R.check_layout(lib)
    st, app, text = _init(lib, Hal(), _cfg(), _params(lib))
    assert st < 0 and text == "platform: " + lib.gfw_platform_rule_name(0x04).decode()
    assert bytes(app) == bytes([0xA5] * lib.size)
