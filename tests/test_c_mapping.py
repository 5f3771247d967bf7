"""The C parameter mapping (governor_fw/c/gfw_mapping.c) against the Python it mirrors:
params/mapping.py governor_config, params/boot.py boot_config and the parameter part of settings.py
FirmwareSettings.apply_params.

For the table's defaults, every shipped parameter file, seeded random valid values and
hypothesis-drawn wild ones (NaN, +-inf, 1e308, integers beyond int32, values of no integer, equal
span ends) at many periods: the C configuration is the Python GovernorConfig field for field (bit
for bit for doubles, the adaptive table's and the cam's axes and grids too, the table and cam
pointers into the record's own storage), a refusal names the same field (the table's and the cam's
constructors as adaptive_table / cam, int() of NaN / inf as no field) and writes nothing.
gfw_mapping_boot reverts the same values, forgets the same saved flags and raises the same faults
as boot_config on images whose values the law refuses at the boot period, and refuses the same
periods and defaults. gfw_mapping_settings gives apply_params' spans, capture clock, rated
frequency, input window, miss time and peer timeout, and names the same refused span."""
from __future__ import annotations

import ctypes
import math
import random
import re
import struct
from ctypes import POINTER, byref, c_bool, c_char_p, c_double, c_int, c_int32, c_size_t
from dataclasses import fields
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from governor_fw.control.config import ConfigFieldError, GovernorConfig
from governor_fw.kernel import REALTIME
from governor_fw.params import eeprom, table as T
from governor_fw.params.boot import boot_config
from governor_fw.params.mapping import governor_config
from governor_fw.params.store import FAULT_EEPROM_INVALID, ParamStore
from governor_fw.settings import FirmwareSettings
from scripts import gen_c_params
from tests.support.c_build import STRICT_WARNINGS, build_shared
from tests.support.c_io_records import CondCfg, OutCfg, Params
from tests.support.c_tables import AXIS_MAX, AdaptiveConfig, CamConfig, Config

ROOT = Path(__file__).resolve().parents[1]
N = T.COUNT
FIELDS = fields(GovernorConfig)
GOVERNOR = [i for i, d in enumerate(T.PARAMS) if d.target == "governor"]
SPAN_PARAMS = [i for i, d in enumerate(T.PARAMS) if d.name.startswith(("AI_", "AO_"))]
SETTINGS_PARAMS = SPAN_PARAMS + [T.INDEX[n] for n in ("FCAP_CLK_HZ", "FREQ_RATED", "IN_WINDOW_MS", "IN_MISS_S",
                                                      "PEER_HB_MS")]
PARM_FILES = sorted(ROOT.glob("configs/**/*.parm"))
NV_IMAGE = 0
GFW_E_RANGE, GFW_E_STATE = -2, -5


class LawParams(ctypes.Structure):
    """gfw_law_params_t (gfw_mapping.h)."""
    _fields_ = [("law", Config), ("adaptive", AdaptiveConfig), ("cam", CamConfig)]


class HwSettings(ctypes.Structure):
    """gfw_hw_settings_t (gfw_mapping.h)."""
    _fields_ = [("cond", CondCfg), ("out", OutCfg), ("input_window", c_double), ("input_miss_time", c_double),
                ("peer_timeout", c_double)]


LAYOUT = [("gfw_law_params_t", LawParams), ("gfw_hw_settings_t", HwSettings), ("gfw_cond_cfg_t", CondCfg)]


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    d = tmp_path_factory.mktemp("c_mapping")
    shim = d / "layout.c"                      # where the compiler puts each member of the records
    shim.write_text('#include <stddef.h>\n#include "gfw_mapping.h"\nconst size_t gfw_test_layout[] = {\n'
                    + "".join(f"    offsetof({name}, {f}),\n" for name, rec in LAYOUT for f, _t in rec._fields_)
                    + "".join(f"    sizeof({name}),\n" for name, _rec in LAYOUT) + "};\n")
    so = build_shared(d, ["gfw_mapping.c", "gfw_params_image.c", "gfw_config.c", "gfw_adaptive.c", "gfw_analog.c",
                          "gfw_cam.c", "gfw_bilinear.c", str(shim)], "gfw_mapping", extra=STRICT_WARNINGS)
    so.gfw_mapping_law.argtypes = [POINTER(LawParams), POINTER(c_double), c_double, POINTER(c_int)]
    so.gfw_mapping_law.restype = c_int32
    so.gfw_mapping_law_rebase.argtypes = [POINTER(LawParams)]
    so.gfw_mapping_law_rebase.restype = None
    so.gfw_mapping_boot.argtypes = [POINTER(LawParams), POINTER(Params), c_double, POINTER(c_int)]
    so.gfw_mapping_boot.restype = c_int32
    so.gfw_mapping_settings.argtypes = [POINTER(HwSettings), POINTER(c_double), c_bool, POINTER(c_int)]
    so.gfw_mapping_settings.restype = c_int32
    so.gfw_mapping_field_name.argtypes = [c_int]
    so.gfw_mapping_field_name.restype = c_char_p
    so.gfw_config_field_name.argtypes = [c_int]
    so.gfw_config_field_name.restype = c_char_p
    so.gfw_params_defaults.argtypes = [POINTER(Params)]
    so.gfw_params_defaults.restype = c_int32
    so.gfw_params_load.argtypes = [POINTER(Params), c_int, POINTER(ctypes.c_uint8), ctypes.c_uint32]
    so.gfw_params_load.restype = c_int32
    return so


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def test_the_records_layout_is_the_ctypes_mirrors(lib):
    want = [getattr(rec, f).offset for _n, rec in LAYOUT for f, _t in rec._fields_] + \
        [ctypes.sizeof(rec) for _n, rec in LAYOUT]
    got = (c_size_t * len(want)).in_dll(lib, "gfw_test_layout")
    assert list(got) == want


# ---- gfw_mapping_law against governor_config ------------------------------------------------------

def python_law(values, period):
    """(GovernorConfig, None) or (None, the field C must name: a ConfigFieldError's field,
    adaptive_table / cam for their constructors' ValueError, "" for int() of NaN / inf)."""
    try:
        return governor_config(list(values), period), None
    except ConfigFieldError as exc:
        return None, exc.field
    except (ValueError, OverflowError) as exc:
        text = str(exc)
        if text.startswith("adaptive."):
            return None, "adaptive_table"
        if text.startswith("cam."):
            return None, "cam"
        assert re.match(r"cannot convert float (NaN|infinity) to integer", text), text
        return None, ""


def c_call(record_type, call, field_name):
    """``call(&record, &field)`` on a record filled with a byte pattern -> (record, status, the name
    of the field, the record's bytes before the call)."""
    rec = record_type()
    ctypes.memset(byref(rec), 0xA5, ctypes.sizeof(rec))
    before = bytes(rec)
    field = c_int(-1)
    rc = call(byref(rec), byref(field))
    return rec, rc, field_name(field.value).decode(), before


def c_law(lib, values, period):
    """(the C record, None) or (None, the field C names); a refusal must leave the record as it was."""
    out, rc, name, before = c_call(LawParams, lambda r, f: lib.gfw_mapping_law(r, (c_double * N)(*values), period, f),
                                   lib.gfw_config_field_name)
    if rc == 0:
        assert name == "", name
        return out, None
    assert rc < 0 and bytes(out) == before, "a refused mapping wrote its record"
    return None, name


def raw_tables(values):
    """The axes and grids as the parameters give them (table.py's field and index: the other home of
    the generated rows), every point the parameters leave out 0.0."""
    parts = {p: [[0.0] * AXIS_MAX for _ in range(AXIS_MAX)] for p in
             ("adaptive_table.heads", "adaptive_table.powers", "adaptive_table.kp", "adaptive_table.ki",
              "adaptive_table.kd", "cam.gates", "cam.heads", "cam.blade")}
    for i, d in enumerate(T.PARAMS):
        if d.field in parts:
            ix = (*d.index, 0)[:2]
            parts[d.field][ix[0]][ix[1]] = float(values[i])
    return parts


def c_axis(a):
    return [[a[i] if j == 0 else 0.0 for j in range(AXIS_MAX)] for i in range(AXIS_MAX)]


def c_grid(g):
    return [[g[i][j] for j in range(AXIS_MAX)] for i in range(AXIS_MAX)]


def same_grid(c, want) -> bool:
    return [[bits(v) for v in row] for row in c] == [[bits(v) for v in row] for row in want]


def check_same_config(out: LawParams, cfg: GovernorConfig, values, what: str) -> None:
    law = out.law
    for f in FIELDS:
        v = getattr(cfg, f.name)
        if f.name == "adaptive_table":
            assert law.adaptive_table == ctypes.addressof(out.adaptive), what
        elif f.name == "cam":
            assert (law.cam == ctypes.addressof(out.cam)) if v is not None else not law.cam, (what, v)
        elif f.type == "float":
            assert bits(getattr(law, f.name)) == bits(v), (what, f.name, getattr(law, f.name), v)
        else:
            assert type(v) is (bool if f.type == "bool" else int) and getattr(law, f.name) == v, (what, f.name)
    raw = raw_tables(values)
    t = cfg.adaptive_table
    n0, n1 = len(t.heads), len(t.powers)
    assert (out.adaptive.n_heads, out.adaptive.n_powers) == (n0, n1) == (len(T.ADT_HEADS), len(T.ADT_POWERS))
    py = {"heads": [[h] + [0.0] * (AXIS_MAX - 1) for h in t.heads], "powers": [[p] + [0.0] * (AXIS_MAX - 1) for p in t.powers]}
    for k in ("kp", "ki", "kd"):
        py[k] = [[t.cell_value(k, i, j) for j in range(n1)] for i in range(n0)]
    for part in ("heads", "powers", "kp", "ki", "kd"):
        c = c_axis(getattr(out.adaptive, part)) if part in ("heads", "powers") else c_grid(getattr(out.adaptive, part))
        assert same_grid(c, raw[f"adaptive_table.{part}"]), (what, part)
        want = [row + [0.0] * (AXIS_MAX - len(row)) for row in py[part]] + \
            [[0.0] * AXIS_MAX] * (AXIS_MAX - len(py[part]))
        if part in ("heads", "powers"):
            want = [[r[0]] + [0.0] * (AXIS_MAX - 1) for r in want]
        assert same_grid(c, want), (what, part)
    # the cam's storage holds the CAM_* values whether the cam is on or not
    assert (out.cam.n_gates, out.cam.n_heads) == (len(T.CAM_GATES), len(T.CAM_HEADS))
    assert same_grid(c_axis(out.cam.gates), raw["cam.gates"]) and same_grid(c_axis(out.cam.heads), raw["cam.heads"])
    assert same_grid(c_grid(out.cam.blade), raw["cam.blade"]), what
    if cfg.cam is not None:
        assert list(cfg.cam.gates) == list(out.cam.gates)[:len(cfg.cam.gates)]
        assert list(cfg.cam.heads) == list(out.cam.heads)[:len(cfg.cam.heads)]
        assert [list(r) for r in cfg.cam._table.values] == \
            [list(out.cam.blade[i])[:len(cfg.cam.heads)] for i in range(len(cfg.cam.gates))]


def check_law_like_python(lib, values, period, what: str) -> str | None:
    """-> the refused field (None: accepted)."""
    cfg, py_field = python_law(values, period)
    out, c_field = c_law(lib, values, period)
    assert c_field == py_field, f"{what} at T = {period!r}: C names {c_field!r}, the Python {py_field!r}"
    if cfg is not None:
        check_same_config(out, cfg, values, what)
    return py_field


def defaults() -> list:
    return list(ParamStore().values)


def test_the_table_defaults_map_to_the_pythons_configuration(lib):
    for period in (0.02, 0.01, 0.005, 0.05, 0.1, 1.0):
        assert check_law_like_python(lib, defaults(), period, "defaults") is None
    values = defaults()
    values[T.INDEX["CAM_ENABLE"]] = 1                          # a Kaplan unit: the cam built
    assert check_law_like_python(lib, values, 0.02, "defaults with the cam") is None


@pytest.mark.parametrize("path", PARM_FILES, ids=lambda p: p.name)
def test_every_shipped_parameter_file_maps_to_the_pythons_configuration(lib, path):
    store = ParamStore.boot(None, str(path))
    for period in (0.02, 0.01, 0.005):
        check_law_like_python(lib, store.values, period, path.name)
    assert check_law_like_python(lib, store.values, 0.02, path.name) is None, "a shipped file the law refuses"


def random_valid(rng: random.Random, d):
    if d.ptype == T.FLOAT:
        return T.canon(T.f32(rng.choice([rng.uniform(d.min, d.max), d.min, d.max, d.default])))
    return rng.choice(sorted(d.options)) if d.options else rng.choice([rng.randint(d.min, d.max), d.min, d.max])


@pytest.mark.parametrize("seed", range(4))
def test_seeded_random_valid_values_map_like_python(lib, seed):
    rng = random.Random(seed)
    outcomes = {}
    for n in range(150):
        values = defaults()
        for i in rng.sample(GOVERNOR, rng.choice([1, 3, 8, 20, len(GOVERNOR)])):
            values[i] = random_valid(rng, T.PARAMS[i])
        if rng.random() < 0.3:
            values[T.INDEX["CAM_ENABLE"]] = 1
        period = rng.choice([0.02, 0.01, 0.005, 0.05, 0.001])
        field = check_law_like_python(lib, values, period, f"seed {seed} set {n}")
        outcomes[field] = outcomes.get(field, 0) + 1
    assert outcomes.get(None, 0) >= 10 and len(outcomes) >= 4, outcomes    # accepted, and several refusals


EDGE = [0.0, -0.0, 5e-324, 1e-300, 0.5, 1.0, 1.5, 2.5, -0.5, -1.0, 3.0, 7.9, 16.0, 65535.0, 65536.0, 1e10, -1e10,
        2.0 ** 31, 2.0 ** 31 - 0.5, -2.0 ** 31, -2.0 ** 31 - 1.0, -2.0 ** 31 - 0.5, 1e308, -1e308,
        math.inf, -math.inf, math.nan]
WILD = st.one_of(st.sampled_from(EDGE), st.floats(), st.floats(-3.0, 3.0), st.integers(-5, 20).map(float))
PERIODS = st.one_of(st.sampled_from([0.02, 0.01, 0.005, 0.001, 1.0, 1e-310, 0.0, -0.02, 1.5, math.nan, math.inf]),
                    st.floats(1e-4, 0.2))


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.sampled_from(GOVERNOR), WILD, min_size=1, max_size=12), PERIODS, st.booleans())
def test_wild_values_map_or_are_refused_like_python(lib, wild, period, cam):
    values = defaults()
    values[T.INDEX["CAM_ENABLE"]] = int(cam)
    for i, v in wild.items():
        values[i] = v
    check_law_like_python(lib, values, period, f"wild {wild}")


@pytest.mark.parametrize("changes, period, field", [
    ({}, 0.0, "period"),
    ({"GOV_ALGO": math.nan, "ADT_HEAD_2": 0.5}, 0.02, ""),                  # int() of NaN, before the table
    ({"IDENT_N": math.inf}, 0.02, ""),
    ({"GOV_ALGO": 1e10}, 0.02, "algorithm"),                                # beyond int32: refused, same field
    ({"IDENT_SEED": -3e9}, 0.02, "ident_seed"),
    ({"IDENT_PERIODS": 10000.9}, 0.02, None),                              # truncated, as int()
    ({"ADT_HEAD_2": 0.5, "CAM_ENABLE": 1, "CAM_GATE_2": 2.0, "GC_BT": -1.0}, 0.02, "adaptive_table"),
    ({"CAM_ENABLE": 1, "CAM_BL_G2H2": 1.5, "GC_BT": -1.0}, 0.02, "cam"),   # constructors before validate
    ({"CAM_ENABLE": 0, "CAM_BL_G2H2": 1.5}, 0.02, None),                   # the cam off: its grid not checked
    ({"FTRK_ENABLE": math.nan, "CAM_ENABLE": math.nan}, 0.02, None),       # bool(NaN) is True
    ({"GC_TN": 0.1, "GC_BT": 0.6}, 0.01, "acceleration_time"),
])
def test_named_cases(lib, changes, period, field):
    values = defaults()
    for name, v in changes.items():
        values[T.INDEX[name]] = v
    assert check_law_like_python(lib, values, period, str(changes)) == field


def test_rebase_points_a_copy_at_its_own_storage(lib):
    for cam in (0, 1):
        values = defaults()
        values[T.INDEX["CAM_ENABLE"]] = cam
        out, _f = c_law(lib, values, 0.02)
        copy = LawParams.from_buffer_copy(out)
        assert copy.law.adaptive_table == ctypes.addressof(out.adaptive)
        lib.gfw_mapping_law_rebase(byref(copy))
        assert copy.law.adaptive_table == ctypes.addressof(copy.adaptive)
        assert (copy.law.cam == ctypes.addressof(copy.cam)) if cam else not copy.law.cam
    lib.gfw_mapping_law_rebase(None)


@pytest.mark.parametrize("field, index", [("no_such_field", None), ("period", None), ("adaptive_table", None),
                                          ("adaptive_table.kp", (0, 3)), ("adaptive_table.kp", (1,)),
                                          ("cam.knee", (0,)), ("cam.gates", (5,))])
def test_the_generator_refuses_a_governor_parameter_that_sets_no_field_or_point(monkeypatch, field, index):
    bad = T.ParamDef("GOV_BAD", T.FLOAT, 0.5, 0.0, 1.0, "pu", "a parameter of nothing", field, index=index)
    monkeypatch.setattr(gen_c_params.T, "PARAMS", T.PARAMS + (bad,))
    with pytest.raises(SystemExit, match="GOV_BAD"):
        gen_c_params._governor()


# ---- gfw_mapping_boot against boot_config --------------------------------------------------------

class Booted:
    """One image booted by the Python store and by the C (gfw_params_load), before the mapping."""

    def __init__(self, lib, tmp_path: Path, records, seq: int) -> None:
        path = tmp_path / "eeprom.bin"
        path.write_bytes(eeprom.encode(records, T.TABLE_VERSION, seq))
        self.py = ParamStore(str(path))
        self.py.load()
        self.c = Params()
        assert lib.gfw_params_defaults(byref(self.c)) == 0
        data = path.read_bytes()
        assert lib.gfw_params_load(byref(self.c), NV_IMAGE, (ctypes.c_uint8 * len(data)).from_buffer_copy(data),
                                   len(data)) == 0

    def check_store(self, what: str) -> None:
        for i, d in enumerate(T.PARAMS):
            assert bits(self.c.value[i]) == bits(float(self.py.values[i])), (what, d.name)
            assert self.c.saved[i] == bool(self.py.saved[i]), (what, d.name)
        assert self.c.faults == self.py.faults, what


def python_boot(store, period):
    """(GovernorConfig, None) or (None, (status, field) C must return)."""
    try:
        return boot_config(store, period)[0], None
    except ValueError as exc:
        text = str(exc)
        if text.startswith("control period"):
            return None, (GFW_E_RANGE, "period")
        reason = text.split(" s: ", 1)[1]
        m = re.match(r"GovernorConfig\.(\w+):", reason)
        return None, (GFW_E_STATE, m.group(1) if m else "adaptive_table" if reason.startswith("adaptive.") else "cam")


def check_boot_like_python(lib, boot: Booted, period: float, what: str):
    cfg, py_err = python_boot(boot.py, period)
    out, rc, name, before = c_call(LawParams, lambda r, f: lib.gfw_mapping_boot(r, byref(boot.c), period, f),
                                   lib.gfw_config_field_name)
    boot.check_store(what)
    if cfg is not None:
        assert (rc, name) == (0, ""), (what, rc, name)
        check_same_config(out, cfg, list(boot.py.values), what)
        return "booted"
    assert (rc, name) == py_err, (what, rc, name, py_err)
    assert bytes(out) == before, f"{what}: a refused boot wrote the record"
    return name


def test_boot_py_cases(lib, tmp_path):
    """tests/test_params_store.py's cases of boot_config, without a defaults file (the C has none)."""
    r32 = eeprom.MAV_REAL32
    fast = [("GC_TN", r32, 0.1), ("GC_BT", r32, 0.6), ("OPEN_LIMIT", r32, 0.9)]
    boot = Booted(lib, tmp_path, fast, 1)
    assert check_boot_like_python(lib, boot, 0.02, "fine at 20 ms") == "booted" and boot.c.faults == 0
    boot = Booted(lib, tmp_path, fast, 2)
    assert check_boot_like_python(lib, boot, 0.01, "GC_TN refused at 10 ms") == "booted"
    assert boot.c.faults == FAULT_EEPROM_INVALID and not boot.c.saved[T.INDEX["GC_TN"]]
    assert boot.c.saved[T.INDEX["GC_BT"]] and boot.c.saved[T.INDEX["OPEN_LIMIT"]]
    for period in (0.0, 1.5, -0.01, math.nan, math.inf):
        boot = Booted(lib, tmp_path, fast, 3)
        assert check_boot_like_python(lib, boot, period, f"T = {period}") == "period"
        assert boot.c.faults == 0
    # at 1e-310 s the defaults' no-load KD overflows: the saved values go, then no boot
    boot = Booted(lib, tmp_path, fast + [("NL_TN", r32, 0.25), ("IDENT_N", eeprom.MAV_INT32, 4)], 4)
    assert check_boot_like_python(lib, boot, 1e-310, "defaults refused") == "no_load_acceleration_time"
    assert boot.c.faults == FAULT_EEPROM_INVALID and not any(boot.c.saved)
    # the seed refused for the register: the seed reverted, the register kept
    boot = Booted(lib, tmp_path, [("IDENT_N", eeprom.MAV_INT32, 3), ("IDENT_SEED", eeprom.MAV_INT32, 9)], 5)
    assert check_boot_like_python(lib, boot, 0.02, "ident seed") == "booted"
    assert boot.c.saved[T.INDEX["IDENT_N"]] and not boot.c.saved[T.INDEX["IDENT_SEED"]]


@pytest.mark.parametrize("seed", range(4))
def test_images_the_law_refuses_at_the_boot_period_fall_back_like_boot_py(lib, tmp_path, seed):
    rng = random.Random(300 + seed)
    outcomes = {}
    for n in range(25):
        records = []
        for i in rng.sample(GOVERNOR, rng.choice([1, 3, 8, 20])):
            d = T.PARAMS[i]
            records.append((d.name, eeprom.MAV_REAL32 if d.ptype == T.FLOAT else eeprom.MAV_INT32,
                            random_valid(rng, d)))
        period = rng.choice([0.02, 0.01, 0.005, 0.002, 1e-310, 1.5])
        boot = Booted(lib, tmp_path, records, n)
        got = check_boot_like_python(lib, boot, period, f"seed {seed} image {n} at T = {period}: {records}")
        key = "fallback" if got == "booted" and boot.c.faults & FAULT_EEPROM_INVALID else got
        outcomes[key] = outcomes.get(key, 0) + 1
    assert {"booted", "fallback"} <= set(outcomes), outcomes


class HandMade(Booted):
    """A store whose values did not come through the table's checks (a caller's own record): the
    constructors of the table and the cam, and int(), can refuse them."""

    def __init__(self, lib, saved: dict) -> None:  # noqa: super().__init__ boots an image
        self.py = ParamStore()
        self.c = Params()
        assert lib.gfw_params_defaults(byref(self.c)) == 0
        for name, v in saved.items():
            i = T.INDEX[name]
            self.py.values[i] = self.c.value[i] = v
            self.py.saved[i] = 1
            self.c.saved[i] = True


@pytest.mark.parametrize("saved", [
    {"CAM_ENABLE": 1, "CAM_GATE_3": 0.25, "GC_BT": 0.6, "IDENT_N": 5},     # the cam's gates not increasing
    {"ADT_HEAD_2": 0.7, "GC_BT": 0.6, "PW_BT": 0.2},                       # the table's heads
    {"GOV_ALGO": math.nan, "GC_BT": 0.6},                                  # int() of NaN
    {"CAM_ENABLE": 1, "CAM_BL_G3H3": 1.5, "GC_TN": 0.1, "GC_BT": 0.6},     # the cam's blade > 1, then T_n at 10 ms
])
def test_refusals_that_name_no_field_revert_every_saved_value_like_boot_py(lib, saved):
    boot = HandMade(lib, saved)
    assert check_boot_like_python(lib, boot, 0.01, str(saved)) == "booted"
    assert boot.c.faults == FAULT_EEPROM_INVALID and not any(boot.c.saved)


# ---- gfw_mapping_settings against FirmwareSettings.apply_params ---------------------------------

def check_settings_like_python(lib, values, blade_used: bool, what: str) -> str | None:
    py = FirmwareSettings(mode=REALTIME)
    try:
        py.apply_params(list(values))
        py_error = None
    except ValueError as exc:
        py_error = str(exc)
    s, rc, name, before = c_call(HwSettings,
                                 lambda r, f: lib.gfw_mapping_settings(r, (c_double * N)(*values), blade_used, f),
                                 lib.gfw_mapping_field_name)
    if py_error is None:
        assert (rc, name) == (0, ""), (what, rc, name)
        for ch in ("gate", "blade", "power", "head"):
            assert (bits(getattr(s.cond, f"{ch}_lo")), bits(getattr(s.cond, f"{ch}_hi"))) == \
                tuple(map(bits, py.ai_spans[ch])), (what, ch)
        for ch in ("gate", "blade"):
            ao = getattr(s.out, ch)
            assert (bits(ao.lo_pu), bits(ao.hi_pu)) == tuple(map(bits, py.ao_spans[ch])), (what, ch)
        assert bits(s.cond.fcap_clock_hz) == bits(py.fcap_clock_hz) and bits(s.cond.rated_hz) == bits(py.rated_hz)
        assert s.cond.blade_used == blade_used, what
        assert bits(s.input_window) == bits(py.input_window), what
        assert bits(s.input_miss_time) == bits(py.input_miss_time), what
        assert bits(s.peer_timeout) == bits(py.plant_timeout) == bits(py.heartbeat_timeout), what
        return None
    assert rc < 0 and name and py_error.startswith(f"{name}_4MA / {name}_20MA ("), (what, name, py_error)
    assert bytes(s) == before, f"{what}: a refused call wrote its record"
    return name


def test_the_defaults_and_every_shipped_file_give_the_pythons_settings(lib):
    assert check_settings_like_python(lib, defaults(), False, "defaults") is None
    for path in PARM_FILES:
        store = ParamStore.boot(None, str(path))
        cfg = governor_config(store, 0.02)
        out, _f = c_law(lib, store.values, 0.02)
        blade_used = cfg.cam is not None                           # run_cli's rule
        assert bool(out.law.cam) == blade_used, path.name
        assert check_settings_like_python(lib, store.values, blade_used, path.name) is None


@pytest.mark.parametrize("seed", range(2))
def test_seeded_random_valid_settings_are_the_pythons(lib, seed):
    rng = random.Random(500 + seed)
    outcomes = {}
    for n in range(200):
        values = defaults()
        for i in rng.sample(SETTINGS_PARAMS, rng.choice([1, 4, len(SETTINGS_PARAMS)])):
            values[i] = random_valid(rng, T.PARAMS[i])     # both ends at a limit: a zero span, refused
        got = check_settings_like_python(lib, values, rng.random() < 0.5, f"seed {seed} set {n}")
        outcomes[got] = outcomes.get(got, 0) + 1
    assert outcomes.get(None, 0) >= 150 and len(outcomes) >= 2, outcomes


SPAN_EDGE = st.sampled_from([0.0, -0.0, 1.0, 0.25, -5.0, 5.0, 1e308, -1e308, math.inf, -math.inf, math.nan])


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.dictionaries(st.sampled_from(SETTINGS_PARAMS), st.one_of(SPAN_EDGE, st.floats()), min_size=1,
                       max_size=8), st.booleans())
def test_wild_settings_are_taken_or_refused_like_python(lib, wild, blade_used):
    values = defaults()
    for i, v in wild.items():
        values[i] = v
    check_settings_like_python(lib, values, blade_used, f"wild {wild}")


@pytest.mark.parametrize("prefix", ["AI_GATE", "AI_BLADE", "AI_POWER", "AI_HEAD", "AO_GATE", "AO_BLADE"])
def test_each_span_is_refused_by_its_own_name_and_the_first_in_order_wins(lib, prefix):
    values = defaults()
    values[T.INDEX[f"{prefix}_20MA"]] = values[T.INDEX[f"{prefix}_4MA"]]          # equal ends
    assert check_settings_like_python(lib, values, False, prefix) == prefix
    values[T.INDEX["AO_BLADE_4MA"]] = math.nan                                    # a later one too: the first named
    assert check_settings_like_python(lib, values, False, prefix) == prefix


def test_field_names_and_null_records(lib):
    assert [lib.gfw_mapping_field_name(i).decode() for i in range(8)] == \
        ["", "AI_GATE", "AI_BLADE", "AI_POWER", "AI_HEAD", "AO_GATE", "AO_BLADE", ""]
    assert lib.gfw_mapping_field_name(-1) == b""
    values = (c_double * N)(*defaults())
    out = LawParams()
    field = c_int(-1)
    assert lib.gfw_mapping_law(None, values, 0.02, byref(field)) < 0 and lib.gfw_config_field_name(field.value) == b""
    ctypes.memset(byref(out), 0xA5, ctypes.sizeof(out))
    before = bytes(out)
    assert lib.gfw_mapping_law(byref(out), None, 0.02, None) < 0 and bytes(out) == before
    assert lib.gfw_mapping_law(byref(out), values, 0.02, None) == 0
    p = Params()
    assert lib.gfw_params_defaults(byref(p)) == 0
    assert lib.gfw_mapping_boot(None, byref(p), 0.02, byref(field)) < 0
    assert lib.gfw_mapping_boot(byref(out), None, 0.02, None) < 0
    assert lib.gfw_mapping_boot(byref(out), byref(p), 0.02, None) == 0
    s = HwSettings()
    assert lib.gfw_mapping_settings(None, values, False, byref(field)) < 0 and field.value == 0
    assert lib.gfw_mapping_settings(byref(s), None, False, None) < 0
    assert lib.gfw_mapping_settings(byref(s), values, True, None) == 0 and s.cond.blade_used
