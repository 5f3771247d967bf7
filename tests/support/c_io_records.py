"""ctypes mirrors of the C I/O layer's records (governor_fw/c/gfw_types.h CAN frame, gfw_hal_analog.h,
gfw_hal_freq.h, gfw_inputs.h, gfw_dio.h DO port, gfw_conditioning.h configuration, gfw_output_stage.h,
gfw_params_image.h), field for field in the headers' order: the C A/D, D/A and capture channels, the
input record and the input image, the conditioning's and the output stage's configuration, the
output stage, shared by tests/test_c_analog_in.py, test_c_inputs.py, test_c_conditioning.py,
test_c_output_stage.py, test_c_params_image.py, test_c_supervision.py and test_c_mapping.py."""
from __future__ import annotations

import ctypes
from ctypes import c_bool, c_double, c_int, c_int16, c_int32, c_int64, c_uint8, c_uint16, c_uint32

from governor_fw.params.table import COUNT as _PARAM_COUNT


class AiCfg(ctypes.Structure):
    _fields_ = [("lo_pu", c_double), ("hi_pu", c_double), ("initial", c_double)]


class Ai(ctypes.Structure):
    _fields_ = [("lo_pu", c_double), ("hi_pu", c_double), ("open_max", c_int32), ("warn_lo", c_int32),
                ("warn_hi", c_int32), ("short_min", c_int32), ("c4", c_double), ("c20", c_double),
                ("pu_per_count", c_double), ("value", c_double), ("valid", c_bool), ("status", c_int),
                ("count", c_int32)]


class AoCfg(ctypes.Structure):
    _fields_ = [("lo_pu", c_double), ("hi_pu", c_double)]


class Ao(ctypes.Structure):
    _fields_ = [("lo_pu", c_double), ("hi_pu", c_double), ("c4", c_double), ("counts_per_pu", c_double),
                ("min_pu", c_double), ("max_pu", c_double), ("count", c_int32)]


class FcCfg(ctypes.Structure):
    _fields_ = [("clock_hz", c_double), ("rated_hz", c_double), ("max_pu", c_double), ("initial", c_double)]


class Fc(ctypes.Structure):
    _fields_ = [("num", c_double), ("min_count", c_double), ("value", c_double), ("valid", c_bool),
                ("status", c_int), ("count", c_uint32)]


class InputRecord(ctypes.Structure):
    """gfw_input_record_t: one buffer of the input image."""
    _fields_ = [("tick", c_int64), ("present", c_uint8), ("di", c_uint8), ("di2", c_uint8),
                ("gate", c_uint16), ("blade", c_uint16), ("power", c_uint16), ("head", c_uint16),
                ("unit_count", c_uint32), ("grid_count", c_uint32), ("power_sp", c_int16), ("freq_sp", c_uint16)]


# the counters and flags of gfw_inputs_t after its buffers, in the C record's order (the Python
# InputImage's names; seen_* are its private _seen_*)
IMAGE_STATE = ("k", "tag", "open", "complete", "n_frames", "n_late", "n_duplicate", "n_stale", "n_length",
               "n_heartbeat", "hb_state", "seen_late", "seen_dup", "seen_stale", "seen_length", "seen_frames",
               "frames_this_window", "n_tpdo", "seen_tpdo", "over", "in_burst", "win_heartbeats", "n_no_answer",
               "echo_known", "sync_echoed", "peer_stopped", "n_peer_back", "n_stopped")
_IMAGE_TYPES = {"k": c_int64, "tag": c_int32, "hb_state": c_int32, "open": c_bool, "complete": c_bool,
                "over": c_bool, "in_burst": c_bool, "echo_known": c_bool, "sync_echoed": c_bool,
                "peer_stopped": c_bool}


class InputImage(ctypes.Structure):
    """gfw_inputs_t: the double buffer, the front index, then IMAGE_STATE."""
    _fields_ = [("buf", InputRecord * 2), ("front_ix", c_uint8)] + \
        [(n, _IMAGE_TYPES.get(n, c_uint32)) for n in IMAGE_STATE]


class CanFrame(ctypes.Structure):
    """gfw_can_frame_t (gfw_types.h): identifier, length, payload."""
    _fields_ = [("id", c_uint32), ("dlc", c_uint8), ("data", c_uint8 * 8)]


class Do(ctypes.Structure):
    """gfw_do_t (gfw_dio.h)."""
    _fields_ = [("bits", c_uint8), ("esd_latched", c_bool)]


class CondCfg(ctypes.Structure):
    """gfw_cond_cfg_t (gfw_conditioning.h): the four A/D spans, the capture clock, the rated frequency."""
    _fields_ = [(f"{ch}_{end}", c_double) for ch in ("gate", "blade", "power", "head") for end in ("lo", "hi")] + \
        [("fcap_clock_hz", c_double), ("rated_hz", c_double), ("blade_used", c_bool)]


class OutCfg(ctypes.Structure):
    """gfw_out_cfg_t (gfw_output_stage.h): the two D/A spans."""
    _fields_ = [("gate", AoCfg), ("blade", AoCfg)]


# gfw_out_law_outputs_t: the GovernorOutputs fields the output stage reads
LAW_OUTPUT_FIELDS = ("gate_cmd", "blade_cmd", "emergency_shutdown", "speed_relay_95", "speed_relay_5", "ready",
                     "sync_permit")


class LawOutputs(ctypes.Structure):
    _fields_ = [(n, c_double if n.endswith("_cmd") else c_bool) for n in LAW_OUTPUT_FIELDS]


class Out(ctypes.Structure):
    """gfw_out_t (gfw_output_stage.h)."""
    _fields_ = [("ao_gate", Ao), ("ao_blade", Ao), ("dout", Do), ("tx_rpdo1", CanFrame), ("tx_rpdo2", CanFrame),
                ("gate_count", c_int32), ("blade_count", c_int32), ("do_bits", c_uint8)]


class Params(ctypes.Structure):
    """gfw_params_t (gfw_params_image.h): the parameter store after boot, indexed like the table."""
    _fields_ = [("value", c_double * _PARAM_COUNT), ("saved", c_bool * _PARAM_COUNT), ("faults", c_uint32),
                ("sequence", c_uint32), ("table_version", c_uint16), ("image_error", c_int), ("loaded", c_uint32),
                ("dropped", c_uint32), ("broken_rule", c_int32), ("dirty", c_bool), ("keep_bad", c_bool)]
