"""Offline configuration of the integer-only fixed-point kernels (C: gpid_config_q_t).

    python -m tests.golden.qconfig --form positional --kp 2 --ti 5 --td 0.5 --period 0.02 \\
        [--out-min 0 --out-max 1 --rate-max 0.1 --follow-band 0.05] [--name NAME]

prints a ``static const gpid_config_q_t NAME = {...};`` for a port: the
coefficients (mantissa, shift), limits, slew per step and follow band in
Q2.29, computed by the Python fixed-point kernels
(:mod:`governor_fw.control.pid_fixed`: KI, KD in double exactly as the
double kernels, then quantized), so the target never touches a float.
The golden-vector headers (:mod:`tests.golden.c_vectors`) use the same
functions.  Bad parameters raise the kernels' ``ValueError`` naming the
parameter.
"""

from __future__ import annotations

import argparse
import math

from governor_fw.control.pid import pid_coefficients
from governor_fw.control.pid_fixed import (
    IncrementalPIDFixed,
    PositionalPIDFixed,
    PseudoIncrementalPIDFixed,
    Q_MAX,
    coef_q,
)

FIXED = {"positional": PositionalPIDFixed, "incremental": IncrementalPIDFixed,
         "pseudo": PseudoIncrementalPIDFixed}


def config_q(form: str, kp: float, ti: float, td: float, period: float, *,
             out_min: float = -math.inf, out_max: float = math.inf, rate_max: float = math.inf,
             follow_band: float = math.inf) -> dict:
    """gpid_config_q_t as a dict of ints (gains: ((m, s) x 3), out_min, out_max, dmax, follow_band)."""
    kw = dict(out_min=out_min, out_max=out_max, rate_max=rate_max)
    if form == "pseudo":
        kw["follow_band"] = follow_band
    k = FIXED[form](kp, ti, td, period, **kw)       # the kernels' own checks and quantization
    return dict(gains=((k.kp_m, k.kp_s), (k.ki_m, k.ki_s), (k.kd_m, k.kd_s)),
                out_min=k.out_min, out_max=k.out_max, dmax=k.dmax,
                follow_band=k.follow_band if form == "pseudo" else Q_MAX)


def gains_q(kp: float, ti: float, td: float, period: float) -> tuple:
    """gpid_gains_q_t of a set_gains() call: ((m, s) x 3) for Kp, KI, KD (as the kernels compute them)."""
    return tuple(coef_q(c) for c in pid_coefficients(kp, ti, td, period))


def _int32(x: int) -> str:
    """An int32 as a C constant that stays int32 (INT32_MIN is not a literal)."""
    return "(-2147483647 - 1)" if x == -(1 << 31) else str(x)


def gains_initializer(gains) -> str:
    return "{" + ", ".join("{%s, %d}" % (_int32(m), s) for m, s in gains) + "}"


def config_initializer(cfg: dict) -> str:
    return "{%s, %s, %s, %s, %s}" % (gains_initializer(cfg["gains"]), _int32(cfg["out_min"]),
                                     _int32(cfg["out_max"]), _int32(cfg["dmax"]),
                                     _int32(cfg["follow_band"]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--form", choices=sorted(FIXED), required=True)
    for name in ("kp", "ti", "td", "period"):
        ap.add_argument(f"--{name}", type=float, required=True)
    for name in ("out-min", "out-max", "rate-max", "follow-band"):
        default = -math.inf if name == "out-min" else math.inf
        ap.add_argument(f"--{name}", type=float, default=default)
    ap.add_argument("--name", default="gpid_config", help="C identifier of the const")
    ns = ap.parse_args(argv)
    try:
        cfg = config_q(ns.form, ns.kp, ns.ti, ns.td, ns.period, out_min=ns.out_min,
                       out_max=ns.out_max, rate_max=ns.rate_max, follow_band=ns.follow_band)
    except ValueError as exc:
        ap.error(str(exc))
    print(f"/* {ns.form}: kp={ns.kp!r} ti={ns.ti!r} td={ns.td!r} period={ns.period!r} "
          f"out_min={ns.out_min!r} out_max={ns.out_max!r} rate_max={ns.rate_max!r} "
          f"follow_band={ns.follow_band!r} (python -m tests.golden.qconfig) */")
    print(f"static const gpid_config_q_t {ns.name} = {config_initializer(cfg)};")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
