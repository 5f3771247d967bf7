"""The golden vectors as C arrays, for the bare-metal runner (governor_fw/c/mcu/).

``c/pid_<form>_<arith>.h`` holds one JSON file (``pid_<form>_<arith>.json``)
as const arrays of the types in ``governor_fw/c/mcu/golden_types.h``: the
cases (name, parameters, first op, op count), the ops (op code, expected
fault, gains index, arguments, expected result and state) and the gain sets
of the set_gains ops.  Every signal is its raw bit pattern (double: uint64,
float32: uint32, Q2.29: the int32 as uint32), so the runner compares bits,
never values.  Fixed-point parameters are stored as the precomputed
``gpid_config_q_t`` / ``gpid_gains_q_t`` (:mod:`tests.golden.qconfig`): the
fixed build gets no float at all.

Written by ``make golden`` together with the JSON; a test checks that the
checked-in headers equal what this module makes of the checked-in JSON.
"""

from __future__ import annotations

import struct

from tests.golden import generate as g
from tests.golden import qconfig

OPS = {"step": "GV_STEP", "set_gains": "GV_SET_GAINS", "track": "GV_TRACK", "reset": "GV_RESET"}
PARAM_ORDER = ("kp", "ti", "td", "period", "out_min", "out_max", "rate_max", "follow_band")


def header_name(form: str, arith: str) -> str:
    return f"c/pid_{form}_{arith}.h"


def bits(arith: str, stored) -> str:
    """C constant of the raw bit pattern of a stored signal value."""
    if arith == "fixed":
        return "0x%08xu" % (int(stored) & 0xFFFFFFFF)
    x = g.unhex(stored)
    if arith == "float32":
        return "0x%08xu" % struct.unpack("<I", struct.pack("<f", x))[0]
    return "0x%016xull" % struct.unpack("<Q", struct.pack("<d", x))[0]


def _params_initializer(form: str, arith: str, params: dict) -> str:
    p = g.decode_params(params)
    if arith == "fixed":
        kw = {k: p[k] for k in ("out_min", "out_max", "rate_max")}
        if form == "pseudo":
            kw["follow_band"] = p["follow_band"]
        return qconfig.config_initializer(qconfig.config_q(form, p["kp"], p["ti"], p["td"],
                                                           p["period"], **kw))
    values = [params.get(k, g.fhex(float("inf"))) for k in PARAM_ORDER]
    return "{" + ", ".join(bits(arith, v) for v in values) + "}"


def _gains_initializer(arith: str, args: list, period: float) -> str:
    if arith == "fixed":
        kp, ti, td = (g.unhex(a) for a in args)
        return qconfig.gains_initializer(qconfig.gains_q(kp, ti, td, period))
    return "{" + ", ".join(bits(arith, a) for a in args) + "}"


def header_text(doc: dict) -> str:
    form, arith = doc["form"], doc["arith"]
    guard = f"GV_PID_{form.upper()}_{arith.upper()}_H"
    zero = bits(arith, 0 if arith == "fixed" else "0x0.0p+0")
    cases, ops, gains = [], [], []
    for case in doc["cases"]:
        period = g.unhex(case["params"]["period"])
        first = len(ops)
        for name, args, result, state in case["ops"]:
            gi = 0
            a = [zero, zero]
            if name == "set_gains":
                gi = len(gains)
                gains.append(_gains_initializer(arith, args, period))
            else:
                for i, v in enumerate(args):
                    a[i] = bits(arith, v)
            res = zero if result is None else bits(arith, result)
            s0 = bits(arith, state[0])
            s1 = bits(arith, state[1]) if len(state) == 3 else zero
            ops.append("    {%s, %du, %du, {%s, %s}, %s, {%s, %s}}," % (
                OPS[name], state[-1], gi, a[0], a[1], res, s0, s1))
        cases.append('    {"%s", %s, %du, %du},' % (
            case["name"], _params_initializer(form, arith, case["params"]), first,
            len(ops) - first))
    if not gains:
        gains.append(_gains_initializer(arith, [g.fhex(1.0), g.fhex(float("inf")), g.fhex(0.0)], 1.0))
    lines = [
        f"/* Generated from tests/golden/{g.file_name(form, arith)} by `make golden`"
        " (tests/golden/c_vectors.py): do not edit. */",
        f"#ifndef {guard}",
        f"#define {guard}",
        "",
        f"#define GV_FORM_{form.upper()} 1",
        f"#define GV_ARITH_{arith.upper()} 1",
        '#define GV_NAME "%s/%s"' % (form, arith),
        '#include "golden_types.h"',
        "",
        f"#define GV_N_CASES {len(cases)}u",
        f"#define GV_N_OPS {len(ops)}u",
        "",
        "static const gv_gains_t gv_gains[] = {",
        *("    %s," % x for x in gains),
        "};",
        "",
        "static const gv_op_t gv_ops[] = {",
        *ops,
        "};",
        "",
        "static const gv_case_t gv_cases[] = {",
        *cases,
        "};",
        "",
        f"#endif /* {guard} */",
    ]
    return "\n".join(lines) + "\n"
