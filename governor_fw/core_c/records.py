"""ctypes mirrors of the C application's records that the Python side reads or fills (governor_fw/c/:
gfw_types.h CAN frame, gfw_hal.h HAL record and counters, gfw_app.h settings, error and snapshot,
gfw_params_image.h store, gfw_law.h law inputs and outputs, gfw_prbs.h / gfw_rls.h / gfw_selftune.h
the self-tuner), member for member in the headers' order. ``check_layout`` compares their sizes
with the library's own (``gfw_app_layout``), so a header change that is not mirrored here is a
clear error at load, not a wrong field."""
from __future__ import annotations

import ctypes as C
import dataclasses
from types import SimpleNamespace
from ctypes import CFUNCTYPE, POINTER, c_bool, c_double, c_float, c_int, c_int32, c_int64, c_uint8, c_uint16, c_uint32, \
    c_uint64, c_void_p

from governor_fw.control.governor import GovernorInputs, GovernorOutputs
from governor_fw.params.table import COUNT as PARAM_COUNT

def define(real) -> SimpleNamespace:
    """The mirrors of one build of the C firmware, whose real type (gfw_real_t, gfw_platform.h) is the
    ctypes type ``real``: c_double for the default build, c_float for GFW_FLOAT32."""
    _D, _B, _I32, _U32 = real, c_bool, c_int32, c_uint32


    class CanFrame(C.Structure):
        """gfw_can_frame_t (gfw_types.h): identifier, length, payload."""
        _fields_ = [("id", c_uint32), ("dlc", c_uint8), ("data", c_uint8 * 8)]


    class Counters(C.Structure):
        """gfw_hal_counters_t (gfw_hal.h)."""
        _fields_ = [("rx_unknown", c_uint32), ("rx_errors", c_uint32), ("tx_errors", c_uint32),
                    ("rx_conflict", c_uint32), ("overruns", c_uint32)]


    CAN_SEND = CFUNCTYPE(c_bool, c_void_p, POINTER(CanFrame))
    CAN_FLUSH = CFUNCTYPE(c_uint32, c_void_p)
    COUNTERS = CFUNCTYPE(None, c_void_p, POINTER(Counters))
    TICK_WAIT = CFUNCTYPE(c_int64, c_void_p)
    VOID = CFUNCTYPE(None, c_void_p)
    WALL_NOW = CFUNCTYPE(_D, c_void_p)
    WAIT_WAKE = CFUNCTYPE(c_bool, c_void_p, _D)
    CRIT_ENTER = CFUNCTYPE(c_uint32, c_void_p)
    CRIT_EXIT = CFUNCTYPE(None, c_void_p, c_uint32)
    DI_READ = CFUNCTYPE(c_bool, c_void_p, POINTER(c_uint8), POINTER(c_uint8))
    DO_WRITE = CFUNCTYPE(None, c_void_p, c_uint8)
    TIMER_START = CFUNCTYPE(c_bool, c_void_p, _D)
    NV_READ = CFUNCTYPE(c_int, c_void_p, POINTER(c_uint8), c_uint32, POINTER(c_uint32))
    NV_WRITE = CFUNCTYPE(c_bool, c_void_p, POINTER(c_uint8), c_uint32, c_bool)
    BACKGROUND = CFUNCTYPE(None, c_void_p, c_int64)


    class Hal(C.Structure):
        """gfw_hal_t (gfw_hal.h): the board's function pointers, in the header's order."""
        _fields_ = [("ctx", c_void_p), ("can_send", CAN_SEND), ("can_flush", CAN_FLUSH), ("counters", COUNTERS),
                    ("tick_wait", TICK_WAIT), ("cycle_done", VOID), ("wall_now", WALL_NOW), ("wait_wake", WAIT_WAKE),
                    ("wake", VOID), ("critical_enter", CRIT_ENTER), ("critical_exit", CRIT_EXIT),
                    ("di_read", DI_READ), ("do_write", DO_WRITE), ("watchdog_timer_start", TIMER_START),
                    ("watchdog_timer_stop", VOID), ("watchdog_kick", VOID), ("nv_read", NV_READ),
                    ("nv_write", NV_WRITE), ("background", BACKGROUND)]


    class AppCfg(C.Structure):
        """gfw_app_cfg_t (gfw_app.h): the command line's settings."""
        _fields_ = [("period", _D), ("mode", _I32), ("plant_timeout", _D), ("heartbeat_period", _D),
                    ("watchdog_timeout", _D), ("boot_wait", _D)]


    class AppError(C.Structure):
        """gfw_app_error_t (gfw_app.h): the refusal of gfw_app_init."""
        _fields_ = [("status", _I32), ("part", c_int), ("field", _I32)]


    class AppStatus(C.Structure):
        """gfw_app_status_t (gfw_app.h)."""
        _fields_ = [("ticks_run", c_uint64), ("watchdog_trips", _U32), ("peer_heard_at_boot", _I32),
                    ("mailbox_dropped", _U32), ("rx_isr_faults", _U32), ("nmt_state", c_uint8)]


    class AppSnapshot(C.Structure):
        """gfw_app_snapshot_t (gfw_app.h): the FirmwareSnapshot's own fields (snapshot.py)."""
        _fields_ = [("k", c_int64), ("t", _D), ("faults", _U32), ("law_faults", _U32), ("events", _U32),
                    ("fw_events", _U32), ("gate_cmd_count", _I32), ("blade_cmd_count", _I32), ("do_bits", c_uint8),
                    ("di_bits", c_uint8), ("rx_present", c_uint8)]


    class Params(C.Structure):
        """gfw_params_t (gfw_params_image.h): the parameter store after boot, indexed like the table."""
        _fields_ = [("value", _D * PARAM_COUNT), ("saved", c_bool * PARAM_COUNT), ("faults", c_uint32),
                    ("sequence", c_uint32), ("table_version", c_uint16), ("image_error", c_int), ("loaded", c_uint32),
                    ("dropped", c_uint32), ("broken_rule", c_int32), ("dirty", c_bool), ("keep_bad", c_bool)]


    # gfw_law_inputs_t / gfw_law_outputs_t mirror GovernorInputs / GovernorOutputs field for field
    # (gfw_law.h), so their ctypes records are built from the dataclasses: the same names, the C types
    _PY_CTYPE = {"float": _D, "bool": _B, "int": _I32}
    _UNSIGNED = {"io_faults", "faults", "events"}


    def _mirror(name: str, cls) -> type:
        return type(name, (C.Structure,), {"_fields_": [
            (f.name, _U32 if f.name in _UNSIGNED else _PY_CTYPE[f.type]) for f in dataclasses.fields(cls)]})


    LawInputs = _mirror("LawInputs", GovernorInputs)
    LawOutputs = _mirror("LawOutputs", GovernorOutputs)

    RLS_N_MAX = 4


    class Prbs(C.Structure):
        """gfw_prbs_t (gfw_prbs.h); PrbsState's ``register`` is ``reg`` (a C keyword)."""
        _fields_ = [(n, _U32) for n in ("register_length", "mask", "tap_mask", "seed", "reg", "clock_ticks",
                                        "tick", "bits", "period_bits")] + [("amplitude", _D), ("value", _D)]


    class Rls(C.Structure):
        """gfw_rls_t (gfw_rls.h)."""
        _fields_ = [("n", _U32), ("theta", _D * RLS_N_MAX), ("P", (_D * RLS_N_MAX) * RLS_N_MAX),
                    ("phi", _D * RLS_N_MAX), ("pphi", _D * RLS_N_MAX)] + \
                   [(n, _D) for n in ("forgetting", "p0", "trace_max", "sigma2", "eps")] + [("updates", _U32)]


    # SelfTuner's scalar fields after turbine, column, prbs, in the C record's order (Python name)
    SELFTUNE_SCALARS = ("enabled", "decimation", "period", "excitation_min", "covariance_max", "min_updates", "zeta",
                        "servo_time", "kp_min", "kp_max", "ki_min", "ki_max", "step_max", "prbs_amplitude", "state",
                        "_n", "_sum_y", "_sum_h", "_sum_p", "_have_prev", "_y1", "_h1", "_y_slow", "_h_slow",
                        "_p_slow", "_yf1", "_hf1", "excitation", "covariance", "gain", "head_gain", "column_time",
                        "zero_time", "kp_target", "ki_target", "retunes", "pc_offset")
    _SCALAR_TYPES = {"enabled": _B, "decimation": _U32, "min_updates": _U32, "state": _I32, "_n": _U32,
                     "_have_prev": _B, "retunes": _U32}


    class Selftune(C.Structure):
        """gfw_selftune_t (gfw_selftune.h): SelfTuner's fields (private ones without the underscore)."""
        _fields_ = [("turbine", Rls), ("column", Rls), ("prbs", Prbs)] + \
                   [(n.lstrip("_"), _SCALAR_TYPES.get(n, _D)) for n in SELFTUNE_SCALARS] + \
                   [("theta_turbine", _D * 3), ("theta_column", _D * 3)]


    # the order of gfw_app_layout's sizes; None: the record is opaque here (only its size matters)
    LAYOUT = (("gfw_app_t", None), ("gfw_law_inputs_t", LawInputs), ("gfw_law_outputs_t", LawOutputs),
              ("gfw_selftune_t", Selftune), ("gfw_app_snapshot_t", AppSnapshot), ("gfw_hal_t", Hal),
              ("gfw_can_frame_t", CanFrame), ("gfw_hal_counters_t", Counters), ("gfw_params_t", Params),
              ("gfw_app_cfg_t", AppCfg), ("gfw_app_status_t", AppStatus), ("gfw_app_error_t", AppError))
    return SimpleNamespace(REAL=real, AppCfg=AppCfg, AppError=AppError, AppSnapshot=AppSnapshot, AppStatus=AppStatus, BACKGROUND=BACKGROUND, CAN_FLUSH=CAN_FLUSH, CAN_SEND=CAN_SEND, COUNTERS=COUNTERS, CRIT_ENTER=CRIT_ENTER, CRIT_EXIT=CRIT_EXIT, CanFrame=CanFrame, Counters=Counters, DI_READ=DI_READ, DO_WRITE=DO_WRITE, Hal=Hal, LAYOUT=LAYOUT, LawInputs=LawInputs, LawOutputs=LawOutputs, NV_READ=NV_READ, NV_WRITE=NV_WRITE, Params=Params, Prbs=Prbs, RLS_N_MAX=RLS_N_MAX, Rls=Rls, SELFTUNE_SCALARS=SELFTUNE_SCALARS, Selftune=Selftune, TICK_WAIT=TICK_WAIT, TIMER_START=TIMER_START, VOID=VOID, WAIT_WAKE=WAIT_WAKE, WALL_NOW=WALL_NOW)


# the real type of each build of the C firmware (library.BUILDS: the same names)
BUILDS = {"double": define(c_double), "float32": define(c_float)}
globals().update(vars(BUILDS["double"]))   # R.Hal, R.Params...: the default build's mirrors


def for_build(c_build: str = "double") -> SimpleNamespace:
    """The mirrors of build ``c_build`` ("double" or "float32"); ValueError for another name."""
    if c_build not in BUILDS:
        raise ValueError(f"unknown C build {c_build!r} (known: {', '.join(BUILDS)})")
    return BUILDS[c_build]


def check_layout(lib, rec: SimpleNamespace | None = None) -> int:
    """The library's record sizes against the mirrors ``rec`` (default: the double build's); returns
    sizeof(gfw_app_t). ValueError names the record whose mirror differs."""
    layout = (rec if rec is not None else BUILDS["double"]).LAYOUT
    n = len(layout)
    sizes = (c_uint32 * n)()
    got = lib.gfw_app_layout(sizes, n)
    if got != n:
        raise ValueError(f"C library: gfw_app_layout reports {got} records, the Python mirrors know {n}")
    for (name, mirror), size in zip(layout, sizes):
        if mirror is not None and C.sizeof(mirror) != size:
            raise ValueError(f"C library: {name} is {size} bytes, its ctypes mirror (governor_fw/core_c/records.py) "
                             f"{C.sizeof(mirror)}: the header changed without the mirror")
    return sizes[0]
