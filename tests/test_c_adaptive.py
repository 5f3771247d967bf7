"""gfw_adaptive.c on gfw_bilinear.c (governor_fw/c) against the adaptive gain table of governor_fw/control/adaptive.py.

Built as a port would be built for the check (tests/support/c_build.py), driven through ctypes
with the same tables and operating points as the Python AdaptiveGainTable (hypothesis: random
tables, points on and off the grid, NaN, +-inf, 1e308): the validation names the same table and
the same problem, the gains, the located cell and the retuned cells are bit-identical after every
update and retune, and no update hands out gains a kernel would refuse.
"""

from __future__ import annotations

import ctypes as C
import math
import random
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from governor_fw.control.adaptive import AdaptiveGainTable
from tests.support.c_build import STRICT_WARNINGS, build_shared
from tests.support.c_tables import AXIS_MAX as N
from tests.support.c_tables import BILINEAR_PROBLEMS, Bilinear
from tests.support.c_tables import AdaptiveConfig as Cfg

_D = C.c_double
_GRID = (_D * N) * N


class State(C.Structure):
    _fields_ = [("kp_cells", _GRID), ("ki_cells", _GRID), ("kd_cells", _GRID), ("cell", Bilinear),
                ("kp", _D), ("ti", _D), ("td", _D), ("clamped", C.c_bool)]


# adaptive.py's message -> the problem (gfw_bilinear_problem_t) gfw_adaptive names
_PROBLEMS = tuple((text, p) for p, text in BILINEAR_PROBLEMS.items() if text is not None)


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("gfw_adaptive"), ["gfw_adaptive.c", "gfw_bilinear.c"],
                      "gfw_adaptive", extra=STRICT_WARNINGS)
    P = C.POINTER
    so.gfw_adaptive_validate.argtypes = [P(Cfg), P(C.c_int), P(C.c_int)]
    so.gfw_adaptive_validate.restype = C.c_int32
    so.gfw_adaptive_init.argtypes = [P(State), P(Cfg), P(C.c_int), P(C.c_int)]
    so.gfw_adaptive_init.restype = C.c_int32
    so.gfw_adaptive_update.argtypes = [P(State), P(Cfg), _D, _D]
    so.gfw_adaptive_update.restype = C.c_bool
    so.gfw_adaptive_retune.argtypes = [P(State), P(Cfg)] + [_D] * 9
    so.gfw_adaptive_field_name.argtypes = [C.c_int]
    so.gfw_adaptive_field_name.restype = C.c_char_p
    so.gfw_bilinear_problem_text.argtypes = [C.c_int]
    so.gfw_bilinear_problem_text.restype = C.c_char_p
    return so


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def _cfg(heads, powers, kp, ki, kd) -> Cfg:
    c = Cfg(n_heads=len(heads), n_powers=len(powers))
    for k, v in enumerate(heads):
        c.heads[k] = v
    for k, v in enumerate(powers):
        c.powers[k] = v
    for name, t in (("kp", kp), ("ki", ki), ("kd", kd)):
        for i, row in enumerate(t):
            for j, v in enumerate(row):
                getattr(c, name)[i][j] = v
    return c


def _assert_same(py: AdaptiveGainTable, s: State, where: str) -> None:
    n0, n1 = len(py.heads), len(py.powers)
    for key in ("kp", "ki", "kd"):
        cells = getattr(s, f"{key}_cells")
        for i in range(n0):
            for j in range(n1):
                assert _bits(py.cell_value(key, i, j)) == _bits(cells[i][j]), f"{where}: {key}[{i}][{j}]"
    g = py._grid
    assert (g._i, g._j, g.clamped) == (s.cell.i, s.cell.j, s.cell.clamped), where
    assert (_bits(g._fu), _bits(g._fv)) == (_bits(s.cell.fu), _bits(s.cell.fv)), where
    assert (_bits(py.kp), _bits(py.ti), _bits(py.td), py.clamped) == \
        (_bits(s.kp), _bits(s.ti), _bits(s.td), s.clamped), where


_special = st.sampled_from((math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, 0.0, -0.0))
_axis = st.one_of(
    st.lists(st.floats(-3.0, 3.0), min_size=2, max_size=N, unique=True).map(sorted),
    st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=2, max_size=N,
             unique=True).map(sorted),
    st.lists(st.one_of(st.floats(-3.0, 3.0), _special), min_size=0, max_size=N))  # mostly bad
_value = st.one_of(st.floats(0.0, 20.0), st.floats(1e-3, 1e3), _special,
                   st.floats(allow_nan=False, allow_infinity=False, min_value=0.0))
_point = st.one_of(st.floats(-4.0, 4.0), _special, st.floats(allow_nan=False))


def _table(draw, n0: int, n1: int, lo_ok: bool):
    return [[draw(_value if lo_ok else st.floats(-2.0, 2.0)) for _ in range(n1)] for _ in range(n0)]


@st.composite
def _tables(draw):
    heads = draw(_axis)
    powers = draw(_axis)
    n0, n1 = max(len(heads), 1), max(len(powers), 1)
    # now and then a table with negative values (refused)
    return heads, powers, *(_table(draw, n0, n1, draw(st.integers(0, 9)) > 0) for _ in range(3))


def _py_table(heads, powers, kp, ki, kd):
    try:
        return AdaptiveGainTable(heads, powers, kp, ki, kd), "", 0
    except ValueError as exc:
        msg = str(exc)
        field, text = msg.split(": ", 1)
        problems = [p for t, p in _PROBLEMS if t in text]
        assert len(problems) == 1, msg
        return None, field, problems[0]


@settings(max_examples=200, deadline=None)
@given(tab=_tables(), points=st.lists(st.tuples(_point, _point), min_size=1, max_size=30),
       retunes=st.lists(st.tuples(st.floats(0.01, 20.0), st.floats(0.0, 5.0),
                                  st.sampled_from((0.05, 0.2, 1.0))), max_size=30))
def test_tables_bit_identical(lib, tab, points, retunes):
    heads, powers, kp, ki, kd = tab
    py, py_field, py_problem = _py_table(heads, powers, kp, ki, kd)
    cfg = _cfg(heads, powers, kp, ki, kd)
    s = State()
    C.memset(C.byref(s), 0x5A, C.sizeof(s))
    before = bytes(s)
    bad, prob = C.c_int(-1), C.c_int(-1)
    rc = lib.gfw_adaptive_init(s, cfg, C.byref(bad), C.byref(prob))
    assert lib.gfw_adaptive_field_name(bad.value).decode() == py_field
    assert prob.value == py_problem
    if py is None:
        assert rc in (-2, -3) and bytes(s) == before, "a refused init wrote the state"
        assert lib.gfw_bilinear_problem_text(prob.value)
        return
    assert rc == 0
    _assert_same(py, s, "init")
    for k, (h, p) in enumerate(points):
        ok = py.update(h, p)
        assert lib.gfw_adaptive_update(s, cfg, h, p) == ok
        _assert_same(py, s, f"update {k} at {(h, p)}")
        if ok:  # only gains a kernel takes
            assert 0.0 < py.kp < math.inf and py.ti > 0.0 and 0.0 <= py.td < math.inf
        if k < len(retunes) and math.isfinite(h) and math.isfinite(p):
            kt, it, step = retunes[k]
            py.retune(h, p, kt, it, step, 0.05, 20.0, 0.0, 5.0)
            lib.gfw_adaptive_retune(s, cfg, h, p, kt, it, step, 0.05, 20.0, 0.0, 5.0)
            _assert_same(py, s, f"retune {k} at {(h, p)}")


def test_grid_points_edges_and_outside(lib):
    """A 3 x 3 table: every grid point, the edges, points outside (clamped) and a non-finite
    input (kept): bit-identical gains and cells."""
    heads, powers = (0.8, 1.0, 1.2), (0.2, 0.6, 1.0)
    kp = [[1.0, 1.5, 2.0], [1.2, 1.7, 2.2], [1.4, 1.9, 2.4]]
    ki = [[0.1, 0.0, 0.3], [0.2, 0.25, 0.3], [0.0, 0.0, 0.0]]
    kd = [[0.0, 0.1, 0.2], [0.3, 0.0, 0.1], [0.0, 0.5, 0.0]]
    py = AdaptiveGainTable(heads, powers, kp, ki, kd)
    cfg, s = _cfg(heads, powers, kp, ki, kd), State()
    assert lib.gfw_adaptive_init(s, cfg, None, None) == 0
    pts = [(h, p) for h in (0.5, 0.8, 0.9, 1.0, 1.2, 1.3) for p in (0.0, 0.2, 0.45, 0.6, 1.0, 1.1)]
    pts += [(math.nan, 0.5), (1.0, math.inf), (1e308, -1e308), (-0.0, 0.0)]
    for h, p in pts:
        assert lib.gfw_adaptive_update(s, cfg, h, p) == py.update(h, p)
        _assert_same(py, s, f"{(h, p)}")
    assert py.update(1.2, 0.6) and py.ti == math.inf  # the head 1.2 row has Ki = 0: no integral


def test_rounding_to_zero_gain_is_refused_not_raised(lib):
    """An extreme but valid table: at the edge, 1 + 1.0 * (5e-324 - 1) rounds to Kp = 0; the
    Python raised ZeroDivisionError in the tick (Kd / Kp), C would hand out T_D = NaN. Both now
    keep the last gains."""
    heads, powers = (0.0, 1.0), (0.0, 1.0)
    kp = [[1.0, 1.0], [5e-324, 5e-324]]
    ki = [[0.5, 0.5], [0.5, 0.5]]
    kd = [[0.0, 0.0], [0.0, 0.0]]
    py = AdaptiveGainTable(heads, powers, kp, ki, kd)
    cfg, s = _cfg(heads, powers, kp, ki, kd), State()
    assert lib.gfw_adaptive_init(s, cfg, None, None) == 0
    assert py.update(1.0, 0.5) is False
    assert lib.gfw_adaptive_update(s, cfg, 1.0, 0.5) is False
    _assert_same(py, s, "kp rounds to 0")
    assert (py.kp, py.ti, py.td) == (1.0, 2.0, 0.0)
    # T_I underflows to 0 and T_D overflows: refused as well
    for kp2, ki2, kd2 in (([[1e-300] * 2] * 2, [[1e300] * 2] * 2, [[0.0] * 2] * 2),
                          ([[1e-300] * 2] * 2, [[0.0] * 2] * 2, [[1e300] * 2] * 2)):
        py = AdaptiveGainTable(heads, powers, kp2, ki2, kd2)
        cfg, s = _cfg(heads, powers, kp2, ki2, kd2), State()
        assert lib.gfw_adaptive_init(s, cfg, None, None) == 0
        assert py.update(0.5, 0.5) is False and lib.gfw_adaptive_update(s, cfg, 0.5, 0.5) is False
        _assert_same(py, s, "extreme table")


@pytest.mark.parametrize("heads, powers, field, problem", [
    ((-1e308, 1e308), (0.0, 1.0), "adaptive.kp.heads", 4),      # the step overflows: NaN fractions
    ((0.8, 1.2), (-1e308, 1e308, 1.5e308), "adaptive.kp.powers", 4),
    ((0.8, math.nan), (-1e308, 1e308), "adaptive.kp.heads", 2),  # values before steps
    ((1e308, -1e308), (0.0, 1.0), "adaptive.kp.heads", 3),      # order before steps
])
def test_an_axis_step_beyond_the_doubles_is_refused_as_in_python(lib, heads, powers, field, problem):
    # gfw_adaptive once checked its axes without the step: it took a table adaptive.py refuses
    n0, n1 = len(heads), len(powers)
    kp, ki, kd = [[1.0] * n1] * n0, [[0.1] * n1] * n0, [[0.0] * n1] * n0
    assert _py_table(heads, powers, kp, ki, kd)[1:] == (field, problem)
    bad, prob = C.c_int(-1), C.c_int(-1)
    rc = lib.gfw_adaptive_validate(_cfg(heads, powers, kp, ki, kd), C.byref(bad), C.byref(prob))
    assert rc < 0 and lib.gfw_adaptive_field_name(bad.value).decode() == field
    assert prob.value == problem


def test_axis_beyond_the_build_capacity_is_refused(lib):
    heads = [0.1 * k for k in range(N + 1)]
    cfg = Cfg(n_heads=N + 1, n_powers=2)
    bad, prob = C.c_int(), C.c_int()
    assert lib.gfw_adaptive_validate(cfg, C.byref(bad), C.byref(prob)) == -2
    assert lib.gfw_adaptive_field_name(bad.value) == b"adaptive.kp.heads" and prob.value == 1
    assert len(heads) == N + 1
    assert lib.gfw_adaptive_validate(None, None, None) == -1


def test_retune_sequence_bit_identical(lib):
    """The self-tuner's path: a seeded walk of the operating point, each tick an update and a
    retune towards drifting targets (the step limit and the [lo, hi] clamps both active)."""
    rng = random.Random(11)
    heads, powers = (0.6, 0.8, 1.0, 1.2), (0.2, 0.6, 1.0)
    kp = [[rng.uniform(0.5, 3.0) for _ in powers] for _ in heads]
    ki = [[rng.uniform(0.0, 1.0) for _ in powers] for _ in heads]
    kd = [[rng.uniform(0.0, 0.5) for _ in powers] for _ in heads]
    py = AdaptiveGainTable(heads, powers, kp, ki, kd)
    cfg, s = _cfg(heads, powers, kp, ki, kd), State()
    assert lib.gfw_adaptive_init(s, cfg, None, None) == 0
    h, p = 1.0, 0.5
    for k in range(3000):
        h = min(max(h + rng.gauss(0.0, 0.02), 0.5), 1.3)
        p = min(max(p + rng.gauss(0.0, 0.03), 0.1), 1.1)
        kt, it = rng.uniform(0.0, 6.0), rng.uniform(-0.5, 2.0)
        step = rng.choice((0.02, 0.1, 1.0))
        assert lib.gfw_adaptive_update(s, cfg, h, p) == py.update(h, p)
        py.retune(h, p, kt, it, step, 0.3, 4.0, 0.0, 1.5)
        lib.gfw_adaptive_retune(s, cfg, h, p, kt, it, step, 0.3, 4.0, 0.0, 1.5)
        _assert_same(py, s, f"tick {k}")
    assert any(py.cell_value("kp", i, j) in (0.3, 4.0) for i in range(4) for j in range(3))
