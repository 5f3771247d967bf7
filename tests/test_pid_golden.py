"""Python PID kernels against the stored golden vectors (bit for bit), and
the vectors against a fresh regeneration (byte for byte)."""

from __future__ import annotations

import pytest

from governor_fw.control.pid_fixed import Q_INVALID
from tests.golden import generate as g


@pytest.mark.parametrize("arith", g.ARITHS)
@pytest.mark.parametrize("form", g.FORMS)
def test_python_matches_golden_bit_for_bit(form, arith):
    doc = g.load(form, arith)
    for case in doc["cases"]:
        got = g.run_python(form, arith, case)
        for i, (want, have) in enumerate(zip(case["ops"], got)):
            assert have == want, f"{form}/{arith} {case['name']!r} op {i}: {have} != {want}"


def test_regeneration_is_byte_identical(tmp_path):
    g.generate(tmp_path)
    for form in g.FORMS:
        for arith in g.ARITHS:
            name = g.file_name(form, arith)
            assert (tmp_path / name).read_bytes() == (g.HERE / name).read_bytes(), \
                f"{name} differs from a fresh `make golden`"


@pytest.mark.parametrize("arith", g.ARITHS)
@pytest.mark.parametrize("form", g.FORMS)
def test_vectors_cover_the_firmware_paths(form, arith):
    """The vectors must keep exercising limits, slew, gain changes, track, faults."""
    doc = g.load(form, arith)
    names = {c["name"] for c in doc["cases"]}
    for need in ("seed_equations", "saturation_both_limits", "rate_limit", "gain_changes",
                 "track_form_switch", "nan_inputs", "reset_midway"):
        assert need in names
    ops = [op for c in doc["cases"] for op in c["ops"]]
    kinds = {op[0] for op in ops}
    assert kinds == {"step", "set_gains", "track", "reset"}
    assert any(op[3][-1] == 1 for op in ops), "no fault in the vectors"
    bad = Q_INVALID if arith == "fixed" else "nan"
    assert any(op[0] == "step" and bad in op[1] for op in ops)
    assert any(op[0] == "track" and bad in op[1] for op in ops)
    sat = next(c for c in doc["cases"] if c["name"] == "saturation_both_limits")
    first_state = [op[3][0] for op in sat["ops"]]
    hi = g.enc(arith, 1 << 29 if arith == "fixed" else 1.0)
    lo = g.enc(arith, 0 if arith == "fixed" else 0.0)
    assert hi in first_state and lo in first_state, "saturation case never reached both limits"
