"""ctypes mirrors of the PID kernel records of governor_fw/c/governor_pid.h (double, float32,
Q2.29), field for field, and the build of the three kernel files with their signatures, shared by
tests/test_c_reference.py (golden vectors) and tests/test_c_pid_derivative.py (the derivative on
measurement of the double kernels)."""
from __future__ import annotations

import ctypes as C
from pathlib import Path

from tests.support.c_build import build_shared

SRCS = ["governor_pid.c", "governor_pid_f32.c", "governor_pid_q.c"]


class Coef(C.Structure):
    _fields_ = [("m", C.c_int32), ("s", C.c_int32)]


class GainsQ(C.Structure):
    _fields_ = [("kp", Coef), ("ki", Coef), ("kd", Coef)]


class ConfigQ(C.Structure):
    _fields_ = [("gains", GainsQ)] + [(n, C.c_int32) for n in ("out_min", "out_max", "dmax",
                                                               "follow_band")]


_D = C.c_double
_F = C.c_float
_I32 = C.c_int32
_B = C.c_bool


# the derivative on measurement's fields of the double core (pid.py's d_filter .. d_state)
DERIVATIVE_FIELDS = ("d_filter", "d_pole", "d_gain", "m_prev", "d_state")


def _core(real, derivative=False):
    class Core(C.Structure):
        _fields_ = [(n, real) for n in ("kp", "ki", "kd", "period", "out_min", "out_max", "dmax",
                                        "e_prev", "de_prev")] + [("fault", _B), ("fresh", _B)] + \
                   [(n, real) for n in (DERIVATIVE_FIELDS if derivative else ())]
    return Core


def _records(core, sig):
    class Pos(C.Structure):
        _fields_ = [("core", core), ("integral", sig), ("output", sig)]

    class Inc(C.Structure):
        _fields_ = [("core", core), ("accumulator", sig)]

    class Pse(C.Structure):
        _fields_ = [("y0", Pos), ("follow_band", sig)]
    return Pos, Inc, Pse


class CoreQ(C.Structure):
    _fields_ = [("gains", GainsQ)] + \
               [(n, _I32) for n in ("out_min", "out_max", "dmax", "e_prev", "de_prev")] + \
               [("fault", _B), ("fresh", _B)]


Pos, Inc, Pse = _records(_core(_D, derivative=True), _D)
PosF, IncF, PseF = _records(_core(_F), _F)
PosQ, IncQ, PseQ = _records(CoreQ, _I32)

# form, arith -> (C prefix, record type, signal ctype)
KINDS = {
    ("positional", "double"): ("gpid_pos", Pos, _D),
    ("incremental", "double"): ("gpid_inc", Inc, _D),
    ("pseudo", "double"): ("gpid_pse", Pse, _D),
    ("positional", "fixed"): ("gpid_pos_q", PosQ, _I32),
    ("incremental", "fixed"): ("gpid_inc_q", IncQ, _I32),
    ("pseudo", "fixed"): ("gpid_pse_q", PseQ, _I32),
    ("positional", "float32"): ("gpid_pos_f", PosF, _F),
    ("incremental", "float32"): ("gpid_inc_f", IncF, _F),
    ("pseudo", "float32"): ("gpid_pse_f", PseF, _F),
}
# gpid_sizeof* index -> record
SIZE_INDEX = {0: Pos, 1: Inc, 2: Pse, 3: PosQ, 4: IncQ, 5: PseQ, 6: Coef, 7: PosF, 8: IncF, 9: PseF,
              10: ConfigQ}


def build_lib(out_dir: Path, extra_flags=()) -> C.CDLL:
    """The three kernel files as one shared library, with their ctypes signatures."""
    so = build_shared(out_dir, SRCS, "governor_pid", tuple(extra_flags))
    for (form, arith), (pre, rec, sig) in KINDS.items():
        P = C.POINTER(rec)
        n_limits = 4 if form == "pseudo" else 3
        if arith == "fixed":
            getattr(so, pre + "_init").argtypes = [P, C.POINTER(ConfigQ)]
            getattr(so, pre + "_set_gains").argtypes = [P, C.POINTER(GainsQ)]
        else:
            getattr(so, pre + "_init").argtypes = [P] + [sig] * (4 + n_limits)
            getattr(so, pre + "_set_gains").argtypes = [P, sig, sig, sig]
        getattr(so, pre + "_init").restype = _I32
        getattr(so, pre + "_set_gains").restype = _I32
        getattr(so, pre + "_reset").argtypes = [P]
        getattr(so, pre + "_reset").restype = None
        getattr(so, pre + "_track").argtypes = [P, sig]
        getattr(so, pre + "_track").restype = None
        getattr(so, pre + "_step").argtypes = [P] + [sig] * (2 if form == "pseudo" else 1)
        getattr(so, pre + "_step").restype = sig
    so.gpid_sat32.argtypes = [C.c_int64]
    so.gpid_sat32.restype = _I32
    so.gpid_mulq.argtypes = [Coef, _I32]
    so.gpid_mulq.restype = _I32
    so.gpid_mul32.argtypes = [_I32, _I32]
    so.gpid_mul32.restype = C.c_int64
    for name in ("gpid_sizeof", "gpid_sizeof_f", "gpid_sizeof_q"):
        getattr(so, name).argtypes = [_I32]
        getattr(so, name).restype = _I32
    return so
