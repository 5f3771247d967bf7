"""ctypes mirrors of the C table records (governor_fw/c/gfw_bilinear.h gfw_bilinear_t,
gfw_cam.h gfw_cam_config_t, gfw_adaptive.h gfw_adaptive_cfg_t: the record gfw_config_t's
adaptive_table points to) and fillers from Python lists, for the tests of the C cam, the C
adaptive gain table and the C configuration; and the configuration record itself (gfw_config.h
gfw_config_t) with its filler from a GovernorConfig (the tests of the C configuration and law)."""
from __future__ import annotations

import ctypes as C
import dataclasses

from governor_fw.control.config import GovernorConfig

AXIS_MAX = 8            # GFW_TABLE_AXIS_MAX (gfw_bilinear.h)
_Axis = C.c_double * AXIS_MAX
_Grid = (C.c_double * AXIS_MAX) * AXIS_MAX

# gfw_bilinear_problem_t -> the words of adaptive.py's message (_axis, _grid, the constructors)
BILINEAR_PROBLEMS = {0: None, 1: "at least 2 points", 2: "values must be finite",
                     3: "strictly increasing", 4: "steps must be finite", 5: "must be >= ",
                     6: "must be > "}


class Bilinear(C.Structure):
    """gfw_bilinear_t: the last lookup (BilinearTable._i, _j, _fu, _fv, clamped)."""
    _fields_ = [("i", C.c_uint32), ("j", C.c_uint32), ("fu", C.c_double), ("fv", C.c_double),
                ("clamped", C.c_bool)]


class CamConfig(C.Structure):
    _fields_ = [("n_gates", C.c_uint32), ("n_heads", C.c_uint32), ("gates", _Axis),
                ("heads", _Axis), ("blade", _Grid)]


class AdaptiveConfig(C.Structure):
    """gfw_adaptive_cfg_t: AdaptiveGainTable's constructor arguments, [head][power]."""
    _fields_ = [("n_heads", C.c_uint32), ("n_powers", C.c_uint32), ("heads", _Axis),
                ("powers", _Axis), ("kp", _Grid), ("ki", _Grid), ("kd", _Grid)]


def _axis(dst, values) -> None:
    for i, v in enumerate(values):
        dst[i] = v


def _grid(dst, rows) -> None:
    for i, row in enumerate(rows):
        for j, v in enumerate(row):
            dst[i][j] = v


def fill_cam(c: CamConfig, gates, heads, blade) -> CamConfig:
    """gates (n0), heads (n1), blade (n0 x n1) into c; at most AXIS_MAX points per axis."""
    c.n_gates = len(gates)
    c.n_heads = len(heads)
    _axis(c.gates, gates)
    _axis(c.heads, heads)
    _grid(c.blade, blade)
    return c


def fill_adaptive(t: AdaptiveConfig, heads, powers, kp, ki, kd) -> AdaptiveConfig:
    """heads (n0), powers (n1), kp / ki / kd (n0 x n1) into t; at most AXIS_MAX points per axis."""
    t.n_heads = len(heads)
    t.n_powers = len(powers)
    _axis(t.heads, heads)
    _axis(t.powers, powers)
    _grid(t.kp, kp)
    _grid(t.ki, ki)
    _grid(t.kd, kd)
    return t


_CONFIG_CTYPE = {"float": C.c_double, "int": C.c_int32, "bool": C.c_bool}


class Config(C.Structure):
    """gfw_config_t (gfw_config.h): GovernorConfig's fields in its order (table and cam:
    pointers)."""
    _fields_ = [(f.name, _CONFIG_CTYPE.get(f.type, C.c_void_p)) for f in dataclasses.fields(GovernorConfig)]


def adaptive_record(table) -> AdaptiveConfig:
    """An AdaptiveGainTable's constructor arguments (its working copies as they are now)."""
    n0, n1 = len(table.heads), len(table.powers)
    cells = {k: [[table.cell_value(k, i, j) for j in range(n1)] for i in range(n0)]
             for k in ("kp", "ki", "kd")}
    return fill_adaptive(AdaptiveConfig(), table.heads, table.powers, **cells)


def config_record(cfg: GovernorConfig, keep: list, tables: dict | None = None) -> Config:
    """cfg as a gfw_config_t; the table and cam records it points to are appended to keep (they
    must live as long as the C record is used). tables (id of an AdaptiveGainTable -> its record):
    one C record per Python table object, so a table given again is the same record in C too."""
    c = Config()
    for f in dataclasses.fields(GovernorConfig):
        v = getattr(cfg, f.name)
        if f.name == "adaptive_table":
            if v is not None:
                t = tables.get(id(v)) if tables is not None else None
                if t is None:
                    t = adaptive_record(v)
                    keep.append((v, t))
                    if tables is not None:
                        tables[id(v)] = t
                c.adaptive_table = C.cast(C.pointer(t), C.c_void_p)
        elif f.name == "cam":
            if v is not None:
                m = fill_cam(CamConfig(), v.gates, v.heads, v._table.values)
                keep.append(m)
                c.cam = C.cast(C.pointer(m), C.c_void_p)
        else:
            setattr(c, f.name, v)
    return c
