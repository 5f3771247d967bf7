"""`make hil`: its exact command (Makefile `hil` target) on the default scenario passes and prints the verdict,
the key figures and the report's path; the report shows the plot."""
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent

pytestmark = pytest.mark.skipif(os.geteuid() != 0 or shutil.which("ip") is None,
                                reason="needs root and iproute2 for the private network namespace")


def test_make_hil_command_passes_and_prints_figures(tmp_path):
    recipe = re.search(r"^hil:.*\n\t(.+)$", (REPO / "Makefile").read_text(), re.M).group(1)
    argv = recipe.split()
    assert argv[0] == "$(VENV)/bin/hil-bench" and argv[1:3] == ["run", "configs/scenarios/default.toml"]
    out = tmp_path / "default"
    args = [a if a != "runs/default" else str(out) for a in argv[1:]]
    done = subprocess.run([sys.executable, "-m", "hil.bench.cli", *args], capture_output=True, text=True,
                          cwd=REPO, timeout=240)
    assert done.returncode == 0, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == "verdict: PASS"
    metrics = json.loads((out / "metrics.json").read_text())
    for c in metrics["criteria"]:      # every key figure printed with its limit and margin
        assert any(c["name"] in ln and "limit" in ln and "margin" in ln for ln in lines), c["name"]
    assert lines[-1] == f"report: {out / 'report.md'}"
    report = (out / "report.md").read_text()
    assert "![timeseries](timeseries.png)" in report and (out / "timeseries.png").is_file()
    run = json.loads((out / "run.json").read_text())
    assert run["node_ready"]["nmt_state"] in ("boot-up", "pre-operational")
    assert run["mavlink"]["relay_endpoints"] == [run["mavlink"]["bench_link"].replace("udpin", "udpout")]
