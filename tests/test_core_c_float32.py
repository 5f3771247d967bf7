"""The float32 build of the C firmware in the loop: `hil-bench run --core c --c-build float32` starts
`governor-fw run --core c --c-build float32`, whose every tick is the GFW_FLOAT32 build's cycle.

In `make test`: the default scenario's first 30 s pass their criteria with it, and its trace stays
within a stated bound of the double build's (the golden trace, byte for byte the Python core's):
every analog column within 2e-3 pu (measured: 2.7e-4 pu on the gate command, 5e-6 pu on the speed),
every flag, mode, mask and event column equal, the gate command's count within 64 counts (measured
12). In `make test-e2e`: every shipped scenario with the float build (tests/test_bench_suite.py).
"""
from __future__ import annotations

import gzip
import json
import os
import shutil

import pytest

from tests.golden.default_trace import GOLDEN, ROOT
from tests.support.bench_cli import bench_cli
from tests.support.scenario_cut import cut_scenario

pytestmark = pytest.mark.skipif(os.geteuid() != 0 and shutil.which("unshare") is None,
                                reason="needs a private network namespace for the udp_multicast bus")

ANALOG_BOUND = 2e-3     # pu (and Hz, s: the trace's analog columns)
COUNT_BOUND = 64        # the 16-bit command counts (*_count)


def _column_differences(got: str, want: str) -> dict[str, float]:
    """The largest |got - want| of each column of two traces of the same header and length."""
    g, w = got.splitlines(), want.splitlines()
    assert g[0] == w[0] and len(g) == len(w), (len(g), len(w))
    header = w[0].split(",")
    worst = dict.fromkeys(header, 0.0)
    for lg, lw in zip(g[1:], w[1:]):
        for name, a, b in zip(header, lg.split(","), lw.split(",")):
            if a != b:
                try:
                    d = abs(float(a) - float(b))
                except ValueError:
                    d = float("inf")
                worst[name] = max(worst[name], d)
    return worst


def test_default_run_with_the_float32_build_passes_and_stays_near_the_double(tmp_path):
    scen = cut_scenario(ROOT / "configs" / "scenarios" / "default.toml", 30.0, tmp_path / "default_30s.toml")
    out = tmp_path / "f32"
    done = bench_cli("run", scen, "--out", out, "--force", "--mode", "lockstep", "--gcs", "none",
                     "--core", "c", "--c-build", "float32")
    assert done.returncode == 0, done.stdout + done.stderr        # every criterion passed
    info = json.loads((out / "run.json").read_text())
    assert info["core"] == "c" and info["core_build"] == "float32"
    assert "control application: C (libgfw-float32-" in (out / "firmware.log").read_text()
    got = (out / "trace.csv").read_text()
    want = gzip.decompress(GOLDEN.read_bytes()).decode()
    assert got != want                                             # the float build ran, not the double
    worst = _column_differences(got, want)
    over = {c: d for c, d in worst.items() if d > (COUNT_BOUND if c.endswith("_count") else ANALOG_BOUND)}
    assert not over, f"float32 trace beyond its bound of the double's: {over}"


def test_c_build_without_the_c_core_is_refused(tmp_path, capsys):
    from governor_fw.run_cli import main as fw_main
    assert fw_main(["--c-build", "float32", "--ticks", "1"]) == 2
    assert "--c-build float32: only with --core c" in capsys.readouterr().err
    done = bench_cli("run", ROOT / "configs" / "scenarios" / "default.toml", "--out", tmp_path / "x",
                     "--c-build", "float32")
    assert done.returncode == 2 and "--c-build float32: only with --core c" in done.stderr
    assert not (tmp_path / "x").exists()
