"""Closed loop, two processes, realtime PIT: the firmware ticks on the wall clock,
the node follows SYNC (catching up missed ticks) and the loop closes.
No timing assertion here: jitter is a benchmark figure (benchmarks/bench_realtime_jitter.py)."""
from __future__ import annotations

import os
import re

import pytest

from tests.support.loop_harness import read_rows, run_loop
from tests.support.node_harness import ROOT, write_scenario

pytestmark = [pytest.mark.slow, pytest.mark.wallclock, pytest.mark.skipif(os.geteuid() != 0, reason="ip netns needs root")]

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
    s = run.stats()
    # One row per period from tick 0 on, whatever the scheduler did: a SYNC the firmware
    # skipped (realtime missed cycle) is integrated through with held outputs, never skipped.
    assert [int(r["k"]) for r in rows] == list(range(s["last_tick"] + 1))
    assert s["last_tick"] <= ticks - 1 and s["ticks"] == s["last_tick"]
    assert s["malformed"] == 0 and s["bus_errors"] == 0 and s["outputs_stale"] == 0
    # Both processes agree on what happened: every tick the firmware ran was answered, and the
    # ticks it skipped are exactly the SYNCs the node saw missing (and held outputs for).
    fw_ticks = int(re.search(r"run: (\d+) ticks", run.fw_err).group(1))
    fw_missed = int(re.search(r"missed (\d+)", run.fw_err).group(1))
    assert s["sync_received"] == fw_ticks
    assert s["sync_missed"] == fw_missed
    assert all(r["outputs"] in ("ok", "missing") for r in rows)
    assert sum(r["outputs"] == "missing" for r in rows) == s["rpdo1_missing"]
    # The firmware's commands reached the plant: the gate opened and the unit turns.
    assert max(float(r["gate_cmd"]) for r in rows) > 0.05
    assert float(rows[-1]["speed"]) > float(rows[0]["speed"]) + 0.05
    fw = read_rows(run.fw_trace)
    assert len(fw) == fw_ticks
