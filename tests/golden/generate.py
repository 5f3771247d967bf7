"""Generate the PID golden vectors from the Python kernels.

    python -m tests.golden.generate [--out DIR]      (``make golden``)

Writes ``pid_<form>_<arith>.json`` (form: positional, incremental, pseudo;
arith: double, fixed, float32) into DIR (default: this directory), and the
same vectors as C arrays for the target runner (``c/pid_<form>_<arith>.h``,
:mod:`tests.golden.c_vectors`).  The format is in
README.md.  Everything here is deterministic (fixed seeds, ``random.Random``
draws only ``random()``), so regenerating gives byte-identical files; a test
checks that.

The same op-replay driver (:func:`run_python`) is used by the tests to
replay the stored vectors against the Python kernels.
"""

from __future__ import annotations

import argparse
import json
import math
import random
from pathlib import Path

from governor_fw.control.pid import IncrementalPID, PositionalPID, PseudoIncrementalPID
from governor_fw.control.pid_float32 import (
    IncrementalPIDFloat32,
    PositionalPIDFloat32,
    PseudoIncrementalPIDFloat32,
    f32,
)
from governor_fw.control.pid_fixed import (
    IncrementalPIDFixed,
    PositionalPIDFixed,
    PseudoIncrementalPIDFixed,
    to_q,
)

FORMAT = "governor-pid-golden/1"
HERE = Path(__file__).resolve().parent
FORMS = ("positional", "incremental", "pseudo")
ARITHS = ("double", "fixed", "float32")
INF = math.inf
NAN = math.nan

CLASSES = {
    ("positional", "double"): PositionalPID,
    ("incremental", "double"): IncrementalPID,
    ("pseudo", "double"): PseudoIncrementalPID,
    ("positional", "fixed"): PositionalPIDFixed,
    ("incremental", "fixed"): IncrementalPIDFixed,
    ("pseudo", "fixed"): PseudoIncrementalPIDFixed,
    ("positional", "float32"): PositionalPIDFloat32,
    ("incremental", "float32"): IncrementalPIDFloat32,
    ("pseudo", "float32"): PseudoIncrementalPIDFloat32,
}

PARAM_KEYS = ("kp", "ti", "td", "period", "out_min", "out_max", "rate_max")


# ---------------------------------------------------------------- encoding

def fhex(x: float) -> str:
    """Exact text of a double: float.hex ('inf', '-inf', 'nan' for the specials)."""
    return float(x).hex()


def unhex(s: str) -> float:
    return float.fromhex(s)


def enc(arith: str, x):
    """Signal value as stored: hex string (double; float32 widened exactly) or int (fixed, Q2.29)."""
    return int(x) if arith == "fixed" else fhex(float(x))


def dec(arith: str, x):
    if arith == "fixed":
        return int(x)
    return f32(unhex(x)) if arith == "float32" else unhex(x)


# ---------------------------------------------------------------- kernels

def make_kernel(form: str, arith: str, params: dict):
    """Construct the Python kernel from decoded float params."""
    cls = CLASSES[(form, arith)]
    kw = dict(out_min=params["out_min"], out_max=params["out_max"], rate_max=params["rate_max"])
    if form == "pseudo":
        kw["follow_band"] = params["follow_band"]
    return cls(params["kp"], params["ti"], params["td"], params["period"], **kw)


def state_of(form: str, arith: str, k) -> list:
    """Observable state after an op, as stored in the vectors."""
    f = 1 if k.fault else 0
    if form == "positional":
        return [enc(arith, k.output), enc(arith, k.integral), f]
    if form == "incremental":
        return [enc(arith, k.accumulator), f]
    return [enc(arith, k.command), enc(arith, k.integral), f]


def apply_op(form: str, arith: str, k, name: str, args: list):
    """Apply one op with decoded args; returns the step output (decoded) or None."""
    if name == "step":
        return k.step(*args)
    if name == "set_gains":
        k.set_gains(*args)
    elif name == "track":
        k.track(args[0])
    elif name == "reset":
        k.reset()
    else:
        raise ValueError(f"unknown op {name!r}")
    return None


def decode_args(arith: str, name: str, args: list) -> list:
    if name == "set_gains":
        return [unhex(a) for a in args]          # gains are floats in both arithmetics
    return [dec(arith, a) for a in args]


def decode_params(p: dict) -> dict:
    return {key: unhex(v) for key, v in p.items()}


def run_python(form: str, arith: str, case: dict) -> list:
    """Replay a stored case on the Python kernel; returns ops with fresh results."""
    k = make_kernel(form, arith, decode_params(case["params"]))
    out = []
    for name, args, _res, _state in case["ops"]:
        r = apply_op(form, arith, k, name, decode_args(arith, name, args))
        out.append([name, args, None if r is None else enc(arith, r), state_of(form, arith, k)])
    return out


# ---------------------------------------------------------------- scenarios

def _params(kp=2.0, ti=5.0, td=0.5, period=0.02, out_min=-INF, out_max=INF,
            rate_max=INF, follow_band=INF) -> dict:
    return dict(kp=kp, ti=ti, td=td, period=period, out_min=out_min, out_max=out_max,
                rate_max=rate_max, follow_band=follow_band)


def _noise(rng: random.Random, n: int, amp: float) -> list[float]:
    return [amp * (2.0 * rng.random() - 1.0) for _ in range(n)]


def _stroke_follow(es: list[float], y0: float = 0.5) -> list[float]:
    """An open-loop stroke sequence for the pseudo form: a slow triangle wave.

    Only + - * / on exactly representable steps (no libm call such as sin,
    whose last bit may differ between C libraries), so the vectors
    regenerate bit for bit on any IEEE-754 machine.
    """
    ys = []
    y = y0
    for k, _e in enumerate(es):
        phase = k % 120                       # period 120 steps
        slope = 1.0 if phase < 60 else -1.0
        y = y + 0.002 * slope
        ys.append(y)
    return ys


def scenarios(form: str) -> list[dict]:
    """Input scenarios for one form: name, float params, and ops with float args."""
    rng = random.Random(0x6A0E + FORMS.index(form))
    cases = []

    def add(name, params, es, ys=None, extra=None):
        """es: error sequence; ys: strokes (pseudo); extra: {index: [(op, args), ...]} before step index."""
        if ys is None:
            ys = _stroke_follow(es)
        ops = []
        extra = extra or {}
        for i, e in enumerate(es):
            for op in extra.get(i, ()):
                ops.append(op)
            ops.append(("step", [e, ys[i]] if form == "pseudo" else [e]))
        cases.append(dict(name=name, params=params, ops=ops))

    n = 160
    add("seed_equations", _params(), _noise(rng, n, 0.05))
    add("no_integral", _params(ti=INF), _noise(rng, n, 0.05))
    add("no_derivative", _params(td=0.0), _noise(rng, n, 0.05))
    add("p_only", _params(kp=1.5, ti=INF, td=0.0), _noise(rng, 60, 0.2))
    add("negative_gain", _params(kp=-0.8, ti=3.0, td=0.2), _noise(rng, 80, 0.05))
    add("period_10ms_high_gain", _params(kp=20.0, ti=2.0, td=1.0, period=0.01),
        _noise(rng, n, 0.01))
    steps = [0.3] * 120 + [-0.3] * 120 + [0.0] * 60
    add("saturation_both_limits", _params(out_min=0.0, out_max=1.0), steps,
        ys=[0.5] * len(steps))
    add("rate_limit", _params(rate_max=0.1), [0.2] * 80 + [-0.2] * 80 + [0.0] * 40)
    add("rate_and_limits", _params(kp=3.0, ti=2.0, td=0.3, out_min=0.05, out_max=0.95,
                                   rate_max=0.5),
        [0.4] * 60 + _noise(rng, 80, 0.5) + [-0.4] * 60)
    add("initial_clamp", _params(out_min=0.2, out_max=0.8, rate_max=2.0), _noise(rng, 60, 0.05))
    gains = {
        40: [("set_gains", [4.0, 2.0, 0.1])],
        80: [("set_gains", [1.0, INF, 0.0])],
        120: [("set_gains", [2.5, 8.0, 0.8]), ("set_gains", [2.0, 5.0, 0.5])],
    }
    add("gain_changes", _params(out_min=-0.5, out_max=0.5), _noise(rng, n, 0.08), extra=gains)
    add("gain_change_saturated", _params(out_min=0.0, out_max=0.4),
        [0.3] * 60 + [-0.05] * 60, extra={30: [("set_gains", [6.0, 1.0, 0.2])],
                                          70: [("set_gains", [1.0, 10.0, 0.0])]})
    tracks = {
        0: [("track", [0.6])],
        50: [("track", [0.25])],
        51: [("track", [0.3])],
        100: [("track", [1.7])],          # beyond out_max: clamped
        130: [("track", [-0.4])],         # below out_min: clamped
    }
    add("track_form_switch", _params(out_min=0.0, out_max=1.0, rate_max=1.0),
        _noise(rng, n, 0.05), extra=tracks)
    es = _noise(rng, 120, 0.05)
    for i in (10, 11, 12, 40, 70, 71):
        es[i] = NAN
    es[55] = INF
    es[56] = -INF
    add("nan_inputs", _params(out_min=-1.0, out_max=1.0), es,
        extra={90: [("track", [NAN])], 100: [("track", [0.2])]})
    add("reset_midway", _params(), _noise(rng, 100, 0.05), extra={50: [("reset", [])]})
    if form == "pseudo":
        es = [0.2] * 200
        ys = [0.3] * 120 + [0.3 + 0.01 * i for i in range(80)]   # stuck, then released
        add("servo_cannot_follow", _params(out_min=0.0, out_max=1.0, follow_band=0.05), es, ys=ys)
        es = _noise(rng, 100, 0.05)
        ys = _stroke_follow(es)
        for i in (20, 21, 60):
            ys[i] = NAN
        ys[30] = INF
        add("nan_stroke", _params(out_min=0.0, out_max=1.0, follow_band=0.1), es, ys=ys)
    return cases


# ---------------------------------------------------------------- generation

def _to_arith(arith: str, name: str, args: list) -> list:
    if arith == "float32":
        return [float(f32(a)) for a in args]   # the C API takes float: rounded once here
    if name == "set_gains" or arith == "double":
        return [float(a) for a in args]
    return [to_q(a) for a in args]


def build(form: str, arith: str) -> dict:
    cases = []
    for sc in scenarios(form):
        params = dict(sc["params"])
        if form != "pseudo":
            params.pop("follow_band")
        if arith == "float32":
            params = {key: float(f32(v)) for key, v in params.items()}
        k = make_kernel(form, arith, params)
        ops = []
        for name, args in sc["ops"]:
            a = _to_arith(arith, name, args)
            r = apply_op(form, arith, k, name, a)
            stored_args = [fhex(x) for x in a] if (name == "set_gains") else [enc(arith, x) for x in a]
            ops.append([name, stored_args, None if r is None else enc(arith, r),
                        state_of(form, arith, k)])
        cases.append(dict(name=sc["name"], params={key: fhex(v) for key, v in params.items()},
                          ops=ops))
    return dict(format=FORMAT, form=form, arith=arith, cases=cases)


def dumps(doc: dict) -> str:
    """Stable text: header keys, then one op per line."""
    lines = ["{",
             f'"format": {json.dumps(doc["format"])},',
             f'"form": {json.dumps(doc["form"])},',
             f'"arith": {json.dumps(doc["arith"])},',
             '"cases": [']
    for ci, case in enumerate(doc["cases"]):
        lines.append("{")
        lines.append(f'"name": {json.dumps(case["name"])},')
        lines.append(f'"params": {json.dumps(case["params"], sort_keys=True)},')
        lines.append('"ops": [')
        ops = case["ops"]
        for oi, op in enumerate(ops):
            lines.append(json.dumps(op, separators=(",", ":")) + ("," if oi + 1 < len(ops) else ""))
        lines.append("]")
        lines.append("}" + ("," if ci + 1 < len(doc["cases"]) else ""))
    lines.append("]")
    lines.append("}")
    return "\n".join(lines) + "\n"


def file_name(form: str, arith: str) -> str:
    return f"pid_{form}_{arith}.json"


def load(form: str, arith: str, directory: Path = HERE) -> dict:
    doc = json.loads((directory / file_name(form, arith)).read_text())
    if doc.get("format") != FORMAT or doc.get("form") != form or doc.get("arith") != arith:
        raise ValueError(f"{directory / file_name(form, arith)}: not a {FORMAT} {form}/{arith} file")
    return doc


def generate(out: Path = HERE) -> list[Path]:
    from tests.golden import c_vectors      # it reads this module's files: imported late

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for form in FORMS:
        for arith in ARITHS:
            path = out / file_name(form, arith)
            doc = build(form, arith)
            path.write_text(dumps(doc))
            written.append(path)
            cpath = out / c_vectors.header_name(form, arith)
            cpath.parent.mkdir(parents=True, exist_ok=True)
            cpath.write_text(c_vectors.header_text(doc))
            written.append(cpath)
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=HERE, help="output directory (default: tests/golden)")
    ns = ap.parse_args(argv)
    for path in generate(ns.out):
        print(f"wrote {path} ({path.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
