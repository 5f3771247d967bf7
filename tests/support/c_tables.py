"""ctypes mirrors of the C table records (governor_fw/c/gfw_cam.h gfw_cam_config_t,
gfw_config.h gfw_config_gain_table_t) and fillers from Python lists, for the tests of the C cam
and the C configuration."""
from __future__ import annotations

import ctypes as C

AXIS_MAX = 8            # GFW_TABLE_AXIS_MAX
_Axis = C.c_double * AXIS_MAX
_Grid = (C.c_double * AXIS_MAX) * AXIS_MAX


class CamConfig(C.Structure):
    _fields_ = [("n_gates", C.c_uint32), ("n_heads", C.c_uint32), ("gates", _Axis),
                ("heads", _Axis), ("blade", _Grid)]


class GainTableConfig(C.Structure):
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


def fill_gain_table(t: GainTableConfig, heads, powers, kp, ki, kd) -> GainTableConfig:
    """heads (n0), powers (n1), kp / ki / kd (n0 x n1) into t; at most AXIS_MAX points per axis."""
    t.n_heads = len(heads)
    t.n_powers = len(powers)
    _axis(t.heads, heads)
    _axis(t.powers, powers)
    _grid(t.kp, kp)
    _grid(t.ki, ki)
    _grid(t.kd, kd)
    return t
