"""ctypes mirrors of the records of governor_fw/c/gfw_prbs.h, gfw_rls.h, gfw_selftune.h and
gfw_ident.h (field for field, in the headers' order), the build of those rooms, and the
field-by-field comparison of a C record with the Python state record it mirrors (doubles bit for
bit), shared by tests/test_c_prbs.py, test_c_rls.py, test_c_selftune.py and test_c_ident.py."""
from __future__ import annotations

import ctypes as C
import struct

from governor_fw.core_c.records import RLS_N_MAX, SELFTUNE_SCALARS, Prbs, Rls, Selftune  # noqa: F401 (shared)
from tests.support.c_build import STRICT_WARNINGS, build_shared

_D = C.c_double
_B = C.c_bool
_I32 = C.c_int32
_U32 = C.c_uint32

# PrbsState field -> gfw_prbs_t field ("register" is a C keyword)
PRBS_MAP = tuple((n, n) for n in ("register_length", "mask", "tap_mask", "seed")) + (("register", "reg"),) + \
    tuple((n, n) for n in ("clock_ticks", "tick", "bits", "period_bits", "amplitude", "value"))


RLS_FIELDS = ("n", "theta", "P", "phi", "pphi", "forgetting", "p0", "trace_max", "sigma2", "eps", "updates")

SELFTUNE_SETTINGS = ("enabled", "period", "forgetting", "decimation", "excitation_min", "covariance_max",
                     "min_updates", "zeta", "servo_time", "kp_min", "kp_max", "ki_min", "ki_max", "step_max",
                     "prbs_amplitude", "prbs_clock")
_SETTING_TYPES = {"enabled": _B, "decimation": _I32, "min_updates": _I32, "prbs_clock": _I32}


class SelftuneParams(C.Structure):
    _fields_ = [(n, _SETTING_TYPES.get(n, _D)) for n in SELFTUNE_SETTINGS]


IDENT_SETTINGS = ("register_length", "clock_ticks", "amplitude", "seed", "loop", "periods", "speed_band",
                  "fault_mask", "fault_hold")


class IdentParams(C.Structure):
    _fields_ = [(n, {"amplitude": _D, "speed_band": _D, "fault_mask": _U32}.get(n, _I32)) for n in IDENT_SETTINGS]


IDENT_SCALARS = ("loop", "periods", "speed_band", "_next_loop", "_next_periods", "_next_band", "state", "request",
                 "mode", "hold", "x0_offset", "pc_offset", "fault_mask", "fault_hold", "_fault_ticks")
_IDENT_TYPES = {"speed_band": _D, "_next_band": _D, "hold": _D, "x0_offset": _D, "pc_offset": _D,
                "fault_mask": _U32, "_fault_ticks": _U32}


class Ident(C.Structure):
    _fields_ = [("prbs", Prbs), ("staged", Prbs)] + \
               [(n.lstrip("_"), _IDENT_TYPES.get(n, _I32)) for n in IDENT_SCALARS]


def build_tune(tmp_dir, rooms=("prbs", "rls", "tuning", "selftune", "ident")) -> C.CDLL:
    """The rooms ``gfw_<room>.c`` in one library (strict warnings), with the argument types set."""
    so = build_shared(tmp_dir, [f"gfw_{r}.c" for r in rooms], "gfw_tune", extra=STRICT_WARNINGS)
    P, R, S, I = C.POINTER(Prbs), C.POINTER(Rls), C.POINTER(Selftune), C.POINTER(Ident)
    pd, pi = C.POINTER(_D), C.POINTER(C.c_int)
    sig = {
        "gfw_prbs_field_name": ([C.c_int], C.c_char_p), "gfw_prbs_construct": ([P], None),
        "gfw_prbs_period_bits": ([_U32], _U32),
        "gfw_prbs_check": ([_I32, _I32, _D, _I32, pi], _I32),
        "gfw_prbs_init": ([P, _I32, _I32, _D, _I32, pi], _I32), "gfw_prbs_reset": ([P], None),
        "gfw_prbs_step": ([P], _D), "gfw_prbs_copy": ([P, P], None),
        "gfw_rls_field_name": ([C.c_int], C.c_char_p), "gfw_rls_construct": ([R], None),
        "gfw_rls_check": ([_I32, _D, _D, _D, pi], _I32),
        "gfw_rls_init": ([R, _I32, _D, _D, _D, pd, pi], _I32), "gfw_rls_reset": ([R, pd], None),
        "gfw_rls_trace": ([R], _D), "gfw_rls_step": ([R, _D], _I32),
        "gfw_tuning_field_name": ([C.c_int], C.c_char_p),
        "gfw_tuning_power_loop_gain": ([_D, _D, _D], _D),
        "gfw_tuning_power_pi_gains": ([_D] * 6 + [pd, pd, pi], _I32),
        "gfw_tuning_power_model_of_linearization": ([_D] * 5 + [pd, pd, pd], None),
        "gfw_selftune_field_name": ([C.c_int], C.c_char_p), "gfw_selftune_construct": ([S], None),
        "gfw_selftune_configure": ([S, C.POINTER(SelftuneParams), pi], _I32),
        "gfw_selftune_configure_prbs": ([S, _D, _I32, pi], _I32),
        "gfw_selftune_reset": ([S], None), "gfw_selftune_idle": ([S], None),
        "gfw_selftune_tick": ([S, _D, _D, _D, _D], _B),
        "gfw_ident_field_name": ([C.c_int], C.c_char_p), "gfw_ident_construct": ([I], None),
        "gfw_ident_configure": ([I, C.POINTER(IdentParams), pi], _I32),
        "gfw_ident_reset": ([I], None), "gfw_ident_command": ([I, _B, _I32], _B),
        "gfw_ident_busy": ([I], _B), "gfw_ident_tick": ([I, _I32, _U32, _D, _D, _D], _U32),
        "gfw_ident_gate": ([I, _D, _D], _D),
    }
    for name, (args, res) in sig.items():
        if name.split("_")[1] not in rooms:
            continue
        fn = getattr(so, name)
        fn.argtypes = args
        fn.restype = res
    return so


def bits(v) -> bytes:
    """The bit pattern of a double (0.0 != -0.0), else the value itself."""
    if isinstance(v, float):
        return struct.pack("<d", v)
    return v


def same(py_value, c_value) -> bool:
    """A Python field equals the C field: doubles bit for bit (any NaN equals any NaN: which
    operand's NaN an x86 operation propagates depends on the operand order a compiler may swap
    in a commutative operation), ints and bools by value."""
    if isinstance(py_value, float):
        if py_value != py_value:
            return c_value != c_value
        return bits(py_value) == bits(float(c_value))
    if isinstance(py_value, bool):
        return py_value == bool(c_value)
    return py_value == c_value


def assert_prbs(py, c: Prbs, where: str) -> None:
    for pn, cn in PRBS_MAP:
        assert same(getattr(py, pn), getattr(c, cn)), f"{where}: prbs {pn} {getattr(py, pn)!r} != C {getattr(c, cn)!r}"


def assert_rls(py, c: Rls, where: str) -> None:
    for n in RLS_FIELDS:
        pv, cv = getattr(py, n), getattr(c, n)
        if n == "P":
            for i in range(RLS_N_MAX):
                for j in range(RLS_N_MAX):
                    assert same(pv[i][j], cv[i][j]), f"{where}: rls P[{i}][{j}] {pv[i][j]!r} != C {cv[i][j]!r}"
        elif isinstance(pv, list):
            for i in range(RLS_N_MAX):
                assert same(pv[i], cv[i]), f"{where}: rls {n}[{i}] {pv[i]!r} != C {cv[i]!r}"
        else:
            assert same(pv, cv), f"{where}: rls {n} {pv!r} != C {cv!r}"


def assert_selftune(py, c: Selftune, where: str) -> None:
    assert_rls(py.turbine, c.turbine, f"{where} turbine")
    assert_rls(py.column, c.column, f"{where} column")
    assert_prbs(py.prbs, c.prbs, f"{where} prbs")
    for n in SELFTUNE_SCALARS:
        pv, cv = getattr(py, n), getattr(c, n.lstrip("_"))
        assert same(pv, cv), f"{where}: selftune {n} {pv!r} != C {cv!r}"
    for n in ("_theta_turbine", "_theta_column"):
        for i in range(3):
            assert same(getattr(py, n)[i], getattr(c, n.lstrip("_"))[i]), f"{where}: selftune {n}[{i}]"


def assert_ident(py, c: Ident, where: str) -> None:
    assert_prbs(py.prbs, c.prbs, f"{where} prbs")
    assert_prbs(py._staged, c.staged, f"{where} staged")
    for n in IDENT_SCALARS:
        pv, cv = getattr(py, n), getattr(c, n.lstrip("_"))
        assert same(pv, cv), f"{where}: ident {n} {pv!r} != C {cv!r}"
