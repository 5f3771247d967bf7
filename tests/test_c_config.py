"""The C configuration record (governor_fw/c/gfw_config.{h,c}) against GovernorConfig
(governor_fw/control/config.py): the same layout of fields, names, defaults, RECONFIGURABLE /
BOOT / SELFTUNE sets, and the same verdict of
validate() on random configurations with several bad fields at once (the same first field).
The adaptive table is checked by gfw_adaptive_validate (tests/test_c_adaptive.py checks it
against adaptive.py), the cam by gfw_cam_config_check (tests/test_c_cam.py), the gain sets
derived by gfw_analog_to_pid (tests/test_c_analog.py checks it bit for bit)."""
from __future__ import annotations

import ctypes as C
import math
import struct
from dataclasses import fields

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from governor_fw.control.adaptive import AdaptiveGainTable
from governor_fw.control.analog import analog_to_pid
from governor_fw.control.cam import KaplanCam
from governor_fw.control.config import (BOOT_FIELDS, RECONFIGURABLE_FIELDS, SELFTUNE_FIELDS,
                                        ConfigFieldError, GovernorConfig)
from tests.support.c_build import build_shared
from tests.support.c_tables import AdaptiveConfig, CamConfig, Config, fill_adaptive, fill_cam

FIELDS = fields(GovernorConfig)


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    d = tmp_path_factory.mktemp("c_config")
    shim = d / "offsets.c"                      # where the compiler puts each field
    shim.write_text('#include <stddef.h>\n#include "gfw_config.h"\n'
                    "const size_t gfw_test_offsets[] = {\n"
                    + "".join(f"    offsetof(gfw_config_t, {f.name}),\n" for f in FIELDS)
                    + "    sizeof(gfw_config_t)\n};\n")
    so = build_shared(d, ["gfw_config.c", "gfw_adaptive.c", "gfw_analog.c", "gfw_cam.c",
                          "gfw_bilinear.c", str(shim)], "gfw_config")
    so.gfw_config_field_name.restype = C.c_char_p
    so.gfw_config_field_name.argtypes = [C.c_int]
    so.gfw_config_field_reconfigurable.restype = C.c_bool
    so.gfw_config_field_reconfigurable.argtypes = [C.c_int]
    so.gfw_config_field_selftune.restype = C.c_bool
    so.gfw_config_field_selftune.argtypes = [C.c_int]
    so.gfw_config_defaults.argtypes = [C.POINTER(Config)]
    so.gfw_config_validate.restype = C.c_int32
    so.gfw_config_validate.argtypes = [C.POINTER(Config), C.POINTER(C.c_int)]
    return so


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def test_the_record_has_governor_configs_fields_in_its_order_and_layout(lib):
    offsets = (C.c_size_t * (len(FIELDS) + 1)).in_dll(lib, "gfw_test_offsets")
    assert [offsets[i] for i in range(len(FIELDS))] == [getattr(Config, f.name).offset for f in FIELDS]
    assert offsets[len(FIELDS)] == C.sizeof(Config)
    assert [lib.gfw_config_field_name(i).decode() for i in range(len(FIELDS))] == [f.name for f in FIELDS]
    assert lib.gfw_config_field_name(len(FIELDS) + 1) == b""


def test_reconfigurable_boot_and_selftune_sets_are_the_pythons(lib):
    rec = {f.name for i, f in enumerate(FIELDS) if lib.gfw_config_field_reconfigurable(i)}
    assert rec == set(RECONFIGURABLE_FIELDS)
    assert {f.name for f in FIELDS} - rec == set(BOOT_FIELDS)
    assert {f.name for i, f in enumerate(FIELDS) if lib.gfw_config_field_selftune(i)} == set(SELFTUNE_FIELDS)


def test_defaults_are_governor_configs_bit_for_bit(lib):
    c = Config()
    lib.gfw_config_defaults(C.byref(c))
    py = GovernorConfig()
    for f in FIELDS:
        v = getattr(py, f.name)
        if f.type == "float":
            assert bits(getattr(c, f.name)) == bits(v), f.name
        elif f.name in ("adaptive_table", "cam"):
            assert getattr(c, f.name) is None and v is None
        else:
            assert getattr(c, f.name) == v, f.name
    code = C.c_int(-7)
    assert lib.gfw_config_validate(C.byref(c), C.byref(code)) == 0
    assert lib.gfw_config_field_name(code.value) == b""


EDGE = st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 1e-310, 0.02, 0.1, 0.5, 0.8, 1.0, 1.2, 1.5, 2.0,
                        100.0, 1e308, -1e308, -1.0, math.inf, -math.inf, math.nan])
WILD_FLOAT = st.one_of(EDGE, st.floats(), st.floats(-3.0, 3.0))
WILD_INT = st.one_of(st.sampled_from([-1, 0, 1, 2, 3, 4, 5, 15, 16, 17, 127, 128, 65535, 65536,
                                      99, 100, 101, 10000, 10001, 100000, 100001]),
                     st.integers(-2**31, 2**31 - 1))
TABLE = AdaptiveGainTable((0.8, 1.0, 1.2), (0.2, 0.6, 1.0), [[2.0, 2.5, 3.0]] * 3,
                          [[0.5, 0.4, 0.3]] * 3, [[0.1, 0.0, 0.2]] * 3)
CAM_BLADE = [[0.0, 0.1], [0.4, 0.5], [0.9, 1.0]]
CAM = KaplanCam((0.0, 0.5, 1.0), (0.8, 1.2), CAM_BLADE)
BAD_GAIN_TABLE = dict(heads=[0.8, 1.0], powers=[0.2, 0.2], kp=[[1.0, 1.0]] * 2, ki=[[0.0] * 2] * 2,
                      kd=[[0.0] * 2] * 2)     # powers not increasing
BAD_CAM = dict(gates=[0.0, 1.0], heads=[0.8, 1.2], blade=[[0.0, 1.5], [0.0, 1.0]])   # blade > 1


PLAIN = [f for f in FIELDS if f.name not in ("adaptive_table", "cam")]


@st.composite
def configs(draw):
    """A GovernorConfig with a few to many fields replaced by wild values (the rest at their
    defaults); the table and the cam None, valid, or not a table ("bad": the C gets an invalid
    one)."""
    kw = {}
    for f in draw(st.lists(st.sampled_from(PLAIN), max_size=draw(st.sampled_from([1, 3, 8, 20])))):
        if f.type == "float":
            kw[f.name] = draw(WILD_FLOAT)
        elif f.type == "int":
            kw[f.name] = draw(WILD_INT)
        else:
            kw[f.name] = draw(st.booleans())
    kw["adaptive_table"] = draw(st.sampled_from([None, TABLE, TABLE, "bad"]))
    kw["cam"] = draw(st.sampled_from([None, CAM, CAM, "bad"]))
    return kw


def python_verdict(kw: dict) -> str | None:
    try:
        GovernorConfig(**kw).validate()
    except ConfigFieldError as e:
        return e.field
    return None


def c_verdict(lib, kw: dict) -> str | None:
    c = Config()
    lib.gfw_config_defaults(C.byref(c))
    keep = []
    for name, v in kw.items():
        if name == "adaptive_table":
            if v is not None:
                t = AdaptiveConfig()
                fill_adaptive(t, **(BAD_GAIN_TABLE if v == "bad" else
                                      dict(heads=v.heads, powers=v.powers,
                                           kp=[[v.cell_value("kp", i, j) for j in range(len(v.powers))] for i in range(len(v.heads))],
                                           ki=[[v.cell_value("ki", i, j) for j in range(len(v.powers))] for i in range(len(v.heads))],
                                           kd=[[v.cell_value("kd", i, j) for j in range(len(v.powers))] for i in range(len(v.heads))])))
                keep.append(t)
                c.adaptive_table = C.cast(C.pointer(t), C.c_void_p)
        elif name == "cam":
            if v is not None:
                m = CamConfig()
                fill_cam(m, **(BAD_CAM if v == "bad" else
                               dict(gates=v.gates, heads=v.heads, blade=CAM_BLADE)))
                keep.append(m)
                c.cam = C.cast(C.pointer(m), C.c_void_p)
        else:
            setattr(c, name, v)
    code = C.c_int(-7)
    status = lib.gfw_config_validate(C.byref(c), C.byref(code))
    name = lib.gfw_config_field_name(code.value).decode()
    assert (status == 0) == (name == ""), (status, name)
    assert status <= 0
    return name or None



@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(configs())
def test_c_and_python_refuse_the_same_configurations_naming_the_same_field(lib, kw):
    assert c_verdict(lib, kw) == python_verdict(kw)


@pytest.mark.parametrize("kw, field", [
    ({}, None),
    (dict(period=0.0, algorithm=7, gate_max=2.0), "period"),                 # three bad: the first
    (dict(algorithm=7, gate_max=2.0, control_mode=0), "algorithm"),
    (dict(gate_min=0.6, gate_max=0.5, full_load_gate=0.1), "gate_max"),     # rules in order too
    (dict(temporary_droop=1e-300, dashpot_time=1e-300), "temporary_droop"),  # b_t T_d underflows
    (dict(temporary_droop=1e-310), "temporary_droop"),                        # Kp overflows
    (dict(acceleration_time=1e308, permanent_droop=0.0), "acceleration_time"),   # T_D overflows
    (dict(power_acceleration_time=1e307), "power_acceleration_time"),       # KD overflows
    (dict(no_load_temporary_droop=5e-324), "no_load_temporary_droop"),
    (dict(acceleration_time=3.0), "acceleration_time"),                      # b_p Kp T_D / T >= 1/2
    (dict(adaptive_enabled=True), "adaptive_enabled"),
    (dict(ident_register_length=4, ident_seed=16), "ident_seed"),
    (dict(selftune_kp_min=5.0, selftune_kp_max=4.0, selftune_ki_max=0.1), "selftune_kp_max"),
    (dict(cam="bad", ident_loop=2), "cam"),
    (dict(adaptive_table="bad", cam="bad"), "adaptive_table"),
])
def test_named_cases_agree(lib, kw, field):
    assert python_verdict(kw) == field
    assert c_verdict(lib, kw) == field


def test_a_gain_set_the_kernels_would_refuse_is_refused_at_validation_not_in_the_tick():
    # before: b_t T_d underflowing raised ZeroDivisionError out of validate(), and a grid set
    # with Kp = inf passed and was refused by set_gains at breaker closing, inside the tick
    for kw in (dict(temporary_droop=1e-300, dashpot_time=1e-300), dict(temporary_droop=1e-310),
               dict(acceleration_time=1e308, permanent_droop=0.0)):
        with pytest.raises(ConfigFieldError):
            GovernorConfig(**kw).validate()
    with pytest.raises(ValueError, match="underflows"):
        analog_to_pid(1e-300, 1e-300, 0.0)


@pytest.mark.parametrize("table", [
    dict(BAD_GAIN_TABLE, powers=[-1e308, 1e308]),    # an axis step beyond the doubles
    dict(BAD_GAIN_TABLE, powers=[0.2, 0.6], kp=[[1.0, 0.0]] * 2),    # kp not > 0
    dict(BAD_GAIN_TABLE, powers=[0.2, 0.6], kd=[[0.0, -1.0]] * 2),   # kd < 0
])
def test_the_config_refuses_what_the_adaptive_table_refuses(lib, table):
    # one check of the table: gfw_config_validate names adaptive_table exactly when
    # gfw_adaptive_validate refuses it (the Python: AdaptiveGainTable raises before validate())
    with pytest.raises(ValueError):
        AdaptiveGainTable(**table)
    c = Config()
    lib.gfw_config_defaults(C.byref(c))
    t = fill_adaptive(AdaptiveConfig(), **table)
    c.adaptive_table = C.cast(C.pointer(t), C.c_void_p)
    code = C.c_int(-7)
    assert lib.gfw_config_validate(C.byref(c), C.byref(code)) < 0
    assert lib.gfw_config_field_name(code.value) == b"adaptive_table"
    fill_adaptive(t, **dict(BAD_GAIN_TABLE, powers=[0.2, 0.6]))     # repaired: accepted
    assert lib.gfw_config_validate(C.byref(c), C.byref(code)) == 0
    t.n_heads = 9                                     # an axis beyond the record: refused
    assert lib.gfw_config_validate(C.byref(c), C.byref(code)) < 0
    assert lib.gfw_config_field_name(code.value) == b"adaptive_table"


def test_every_pair_of_bad_fields_names_the_same_first_field(lib):
    # the order of the checks, pair by pair: NaN in a float field, -5 in an integer one, an
    # invalid table or cam (a bool cannot be bad in C)
    bad = {f.name: (math.nan if f.type == "float" else -5 if f.type == "int" else "bad")
           for f in FIELDS if f.type != "bool"}
    names = list(bad)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            kw = {a: bad[a], b: bad[b]}
            py = python_verdict(kw)
            assert py in (a, b) and c_verdict(lib, kw) == py, kw
