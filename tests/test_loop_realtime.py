"""Closed loop, two processes, realtime PIT: the firmware ticks on the wall clock,
the node follows SYNC (catching up missed ticks) and the loop closes.
No timing assertion here: jitter is a benchmark figure (benchmarks/bench_realtime_jitter.py)."""
from __future__ import annotations

import os

import pytest

from tests.test_loop_harness import read_rows, run_loop
from tests.test_node_harness import ROOT, write_scenario

pytestmark = [pytest.mark.slow, pytest.mark.skipif(os.geteuid() != 0, reason="ip netns needs root")]

FRANCIS = ROOT / "configs" / "plants" / "francis_medium_head.toml"


@pytest.mark.parametrize("period", [0.02, 0.01])
def test_realtime_closed_loop(tmp_path, period):
    duration = 6.0
    scen = write_scenario(tmp_path / "rt.toml", FRANCIS, duration, [{"t": 0.2, "action": "start"}], period=period)
    run = run_loop(tmp_path / "run", scen, mode="realtime", duration=duration, period=period, timeout=60)
    assert run.fw_rc == 0, run.fw_err
    assert run.node_rc == 0, run.node_err
    rows = read_rows(run.plant_trace)
    ticks = int(round(duration / period))
    # One row per period from tick 0 on, whatever the scheduler did: a missed SYNC is
    # integrated through (held outputs), never skipped.
    assert [int(r["k"]) for r in rows] == list(range(len(rows)))
    assert ticks - 2 <= len(rows) <= ticks
    s = run.stats()
    assert s["ticks"] == len(rows) - 1
    assert s["malformed"] == 0 and s["bus_errors"] == 0
    ok = sum(r["outputs"] == "ok" for r in rows)
    assert ok >= 0.9 * len(rows), f"only {ok} of {len(rows)} ticks had fresh outputs"
    # The firmware's commands reached the plant: the gate opened and the unit turns.
    assert max(float(r["gate_cmd"]) for r in rows) > 0.05
    assert float(rows[-1]["speed"]) > float(rows[0]["speed"]) + 0.05
    fw = read_rows(run.fw_trace)
    assert len(fw) >= 0.9 * ticks
