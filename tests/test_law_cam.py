"""Kaplan cam: blade = f(gate, head), bilinear, clamped, validated; the law
drives blade_cmd through it."""

from __future__ import annotations

import math

import pytest

from governor_fw.control import modes as M
from governor_fw.control.cam import KaplanCam

from tests.support.law_rig import Rig

GATES = [0.0, 0.5, 1.0]
HEADS = [0.8, 1.2]
BLADE = [[0.0, 0.0],
         [0.4, 0.2],
         [1.0, 0.8]]


def test_cam_interpolation_and_clamping():
    cam = KaplanCam(GATES, HEADS, BLADE)
    assert cam.blade(0.25, 0.8) == pytest.approx(0.2)
    assert cam.blade(0.5, 1.0) == pytest.approx(0.3)
    assert cam.blade(0.75, 1.0) == pytest.approx(0.5 * (0.3 + 0.9))
    assert not cam.clamped
    assert cam.blade(1.5, 2.0) == 0.8 and cam.clamped
    assert cam.blade(-1.0, 0.0) == 0.0 and cam.clamped


def test_cam_bad_inputs():
    cam = KaplanCam(GATES, HEADS, BLADE)
    v = cam.blade(0.5, 1.2)
    assert cam.blade(math.nan, 1.0) == v and cam.fault
    # bad head: last good head is used
    assert cam.blade(1.0, math.nan) == pytest.approx(0.8) and cam.fault
    assert cam.blade(1.0, 0.8) == 1.0 and not cam.fault


@pytest.mark.parametrize("gates, heads, blade, word", [
    ([0.0, 1.0, 0.5], HEADS, BLADE, "increasing"),
    (GATES, [1.0], [[0.0], [0.0], [0.0]], "at least 2"),
    (GATES, HEADS, [[0.0, 0.0], [0.0, 0.0]], "shape"),
    (GATES, HEADS, [[0.0, 0.0], [0.4, 1.2], [1.0, 0.8]], r"\[0, 1\]"),
    (GATES, HEADS, [[0.0, -0.1], [0.4, 0.2], [1.0, 0.8]], ">= 0"),
    (GATES, HEADS, [[0.0, 0.0], [math.nan, 0.2], [1.0, 0.8]], "finite"),
])
def test_cam_validation(gates, heads, blade, word):
    with pytest.raises(ValueError, match=word):
        KaplanCam(gates, heads, blade)


def test_law_blade_cmd_follows_cam_of_measured_gate():
    cam = KaplanCam(GATES, HEADS, BLADE)
    r = Rig(cam=cam)
    r.grid(M.CONTROL_OPENING, power=0.5)
    out = r.step(head=1.0)
    assert out.blade_cmd == pytest.approx(cam.blade(r.law._gate.value, 1.0))
    # without a cam (Francis) the blade command is 0
    r2 = Rig()
    r2.grid(M.CONTROL_OPENING, power=0.5)
    assert r2.out.blade_cmd == 0.0
