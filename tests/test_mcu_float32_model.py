"""The float32 model (governor_fw/control/pid_float32.py): the same law as the double kernels.

The float32 golden vectors and the C float build agree with this model bit
for bit (tests/test_pid_golden.py, tests/test_c_reference.py, make
test-mcu); these tests pin the model itself to the double kernels: every
value stays binary32, the outputs track the double law within float32
round-off on random runs with limits, slew, gain changes and track(), the
configuration refuses what the double kernels refuse, and the documented
limit of 24 bits near 0.5 pu is real.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from governor_fw.control import pid, pid_float32 as p32
from tests.golden import generate as g

EPS = 2.0 ** -24                     # float32 relative round-off


def _pair(form: str, **params):
    return g.make_kernel(form, "double", params), g.make_kernel(form, "float32", params)


def _base(**over):
    p = dict(kp=2.0, ti=5.0, td=0.5, period=0.02, out_min=0.0, out_max=1.0, rate_max=0.5,
             follow_band=0.05)
    p.update(over)
    return p


@pytest.mark.parametrize("form", g.FORMS)
def test_float32_model_tracks_the_double_law(form):
    rng = random.Random(12 + g.FORMS.index(form))
    kd_, kf = _pair(form, **_base())
    y = 0.5
    worst = 0.0
    for k in range(600):
        e = float(np.float32(0.05 * (2.0 * rng.random() - 1.0)))
        if k == 200:
            kd_.set_gains(3.0, 2.0, 0.2)
            kf.set_gains(3.0, 2.0, 0.2)
        if k == 400:
            kd_.track(0.3)
            kf.track(0.3)
        args = (e, y) if form == "pseudo" else (e,)
        ud = kd_.step(*args)
        uf = kf.step(*args)
        assert isinstance(uf, np.float32)
        worst = max(worst, abs(float(uf) - ud))
        y = float(np.float32(min(1.0, max(0.0, y + 0.3 * (ud if form != "positional" else ud - y)))))
    # errors of float32 round-off (of ~1 pu sums) accumulate in the integral, a few hundred steps
    assert worst < 600 * 8 * EPS, worst
    state = kf.accumulator if form == "incremental" else kf.integral
    assert isinstance(state, np.float32)


@pytest.mark.parametrize("form", g.FORMS)
def test_float32_config_refuses_what_the_double_kernels_refuse(form):
    bad = [dict(kp=math.nan), dict(ti=0.0), dict(td=-1.0), dict(period=0.0),
           dict(out_min=1.0, out_max=0.0), dict(rate_max=0.0),
           dict(kp=1e38, td=100.0),          # KD overflows float32 only
           dict(ti=1e-50)]                   # rounds to 0 in float32
    if form == "pseudo":
        bad.append(dict(follow_band=1e-50))
    for over in bad:
        with pytest.raises(ValueError):
            g.make_kernel(form, "float32", _base(**over))
    with pytest.raises(ValueError, match="KD = kp\\*td/period overflows float32"):
        g.make_kernel(form, "float32", _base(kp=1e38, td=100.0))
    g.make_kernel(form, "double", _base(kp=1e38, td=100.0))      # fine in double


def test_float32_integrator_near_half_loses_small_increments():
    """The documented limit: near 0.5 pu an increment below half an ulp (3e-8 pu) is lost."""
    kd_, kf = pid.PositionalPID(1.0, 10.0, 0.0, 0.02), p32.PositionalPIDFloat32(1.0, 10.0, 0.0, 0.02)
    for k in (kd_, kf):
        k.track(0.5)
        k.step(0.0)                   # integral re-based to 0.5
    e = 2e-6                          # KI (e + e1) = 1e-3 * 4e-6 = 4e-9 pu per step
    for _ in range(1000):
        ud = kd_.step(e)
        uf = kf.step(e)
    assert ud - 0.5 > 3.9e-6          # the double integral moved by ~4e-6 pu
    assert float(kf.integral) == 0.5  # the float32 one never moved
    assert abs(float(uf) - ud) > 3e-6
