"""Behaviour preservation: the 30 s default-run trace (`hil-bench run`, lockstep) is byte-identical
to the checked-in one (tests/golden/default_trace.py says how it is made and when to regenerate)."""
import gzip
import os
import shutil

import pytest

from tests.golden.default_trace import GOLDEN, first_difference, run_default

pytestmark = pytest.mark.skipif(os.geteuid() != 0 and shutil.which("unshare") is None,
                                reason="needs a private network namespace for the udp_multicast bus")


def test_default_run_trace_is_byte_identical_to_the_golden_one(tmp_path):
    want = gzip.decompress(GOLDEN.read_bytes())
    got = run_default(tmp_path)
    assert len(got.splitlines()) == 1502          # the header, then ticks 0 .. 1500
    assert got == want, first_difference(got, want) + " (regenerate only on purpose: make golden)"


def test_a_changed_trace_is_reported_at_its_first_differing_column():
    want = gzip.decompress(GOLDEN.read_bytes())
    lines = want.decode().splitlines()
    cols = lines[700].split(",")
    cols[2] = "0.5"
    got = "\n".join(lines[:700] + [",".join(cols)] + lines[701:]).encode()
    assert first_difference(got, want).startswith("first difference at line 701: speed: '0.5' != ")
