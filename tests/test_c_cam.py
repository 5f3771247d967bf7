"""The C Kaplan cam (governor_fw/c/gfw_cam.{h,c} on gfw_bilinear.{h,c}) against governor_fw/control/cam.py: the same
tables refused (naming the same part), the same blade commands and state bit for bit for random
tables and random gates and heads (NaN, +-inf, 1e308 included); the blade never leaves the
table's values with the fault flag clear."""
from __future__ import annotations

import ctypes as C
import math
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control.cam import KaplanCam
from tests.support.c_build import build_shared
from tests.support.c_tables import Bilinear, CamConfig, fill_cam


class Cam(C.Structure):
    _fields_ = [("table", Bilinear), ("head", C.c_double), ("last", C.c_double),
                ("fault", C.c_bool), ("clamped", C.c_bool)]


PART = {0: None, 1: "cam.blade.gates", 2: "cam.blade.heads", 3: "cam.blade"}


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("c_cam"), ["gfw_cam.c", "gfw_bilinear.c"],
                      "gfw_cam")
    so.gfw_cam_init.restype = C.c_int32
    so.gfw_cam_init.argtypes = [C.POINTER(Cam), C.POINTER(CamConfig), C.POINTER(C.c_int)]
    so.gfw_cam_blade.restype = C.c_double
    so.gfw_cam_blade.argtypes = [C.POINTER(Cam), C.POINTER(CamConfig), C.c_double, C.c_double]
    return so


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


EDGE = st.sampled_from([0.0, -0.0, 5e-324, 0.5, 1.0, 1.2, -1.0, 1e308, -1e308, math.inf, -math.inf,
                        math.nan])
VALUE = st.one_of(EDGE, st.floats(-0.5, 1.5), st.floats())


@st.composite
def cams(draw):
    n0 = draw(st.integers(2, 5))
    n1 = draw(st.integers(2, 5))

    def axis(n):
        return draw(st.one_of(
            st.lists(st.floats(-0.2, 1.5), min_size=n, max_size=n, unique=True).map(sorted),
            st.lists(st.sampled_from([-1e308, -1.0, 0.0, 0.5, 1.0, 1e308]), min_size=n, max_size=n, unique=True).map(sorted),
            st.lists(VALUE, min_size=n, max_size=n)))
    cell = st.one_of(st.floats(0.0, 1.0), st.floats(0.0, 1.0), EDGE)
    return axis(n0), axis(n1), [draw(st.lists(cell, min_size=n1, max_size=n1)) for _ in range(n0)]


@settings(max_examples=400, deadline=None)
@given(cams(), st.lists(st.tuples(VALUE, VALUE), max_size=25))
def test_the_c_cam_is_the_python_cam(lib, table, points):
    gates, heads, blade = table
    cfg = fill_cam(CamConfig(), gates, heads, blade)
    c = Cam(head=-7.0, last=-7.0)
    part = C.c_int(-1)
    status = lib.gfw_cam_init(C.byref(c), C.byref(cfg), C.byref(part))
    try:
        py = KaplanCam(gates, heads, blade)
        want = None
    except ValueError as e:
        want = str(e).split(":", 1)[0]
    assert PART[part.value] == want
    if want is not None:
        assert status < 0 and (c.head, c.last) == (-7.0, -7.0)         # nothing written
        return
    lo = min(min(r) for r in blade)
    hi = max(max(r) for r in blade)
    for gate, head in [(None, None)] + points:
        if gate is not None:
            y = lib.gfw_cam_blade(C.byref(c), C.byref(cfg), gate, head)
            assert bits(y) == bits(py.blade(gate, head))
            # never NaN or inf; inside the table's range up to the rounding of the bilinear
            # weights (a few ulp: the interpolation is not monotone in floating point)
            slack = 4 * max(math.ulp(lo), math.ulp(hi))
            assert math.isfinite(y) and lo - slack <= y <= hi + slack, (lo, y, hi)
        assert (bits(c.last), bits(c.head), c.fault, c.clamped) == \
            (bits(py.last), bits(py._head), py.fault, py.clamped)


def test_an_axis_wider_than_the_doubles_is_refused():
    # (-1e308, 1e308): the step overflows, the fractions were NaN and the blade NaN, fault clear
    with pytest.raises(ValueError, match="cam.blade.gates: axis steps must be finite"):
        KaplanCam((-1e308, 1e308), (0.8, 1.2), [[0.0, 0.0], [1.0, 1.0]])
