"""The private network namespace of a udp_multicast bench run: an unprivileged user namespace
where the kernel allows it (`unshare --user --map-root-user --net`, no root needed), else the
root path (`ip netns`); the run says which one in one line, and both give the same trace."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from hil import netns

REPO = Path(__file__).resolve().parent.parent
PLANT = REPO / "configs/plants/francis_medium_head.toml"
PARAMS = REPO / "configs/params/default.parm"

SCENARIO = f'''[scenario]
name = "netns_short"
plant = "{PLANT}"
params = "{PARAMS}"
duration = 8.0
period = 0.02
initial = "no_load"

[param]
CTRL_MODE = 2
PSP_RAMP = 0.2

[[event]]
t = 0.0
action = "start"
[[event]]
t = 1.0
action = "breaker_close"
[[event]]
t = 2.0
action = "power_setpoint"
value = 0.3

[[criterion]]
name = "speed_held"
metric = "max_deviation"
signal = "speed"
from = 2.0
reference = 1.0
unit = "%"
max = 1.0
source = "test"
'''

USERNS_LINE = "hil-bench run: private network namespace: unprivileged user namespace"
ROOT_LINE = "hil-bench run: private network namespace: ip netns (root)"


def _run(tmp: Path, name: str, env_extra: dict) -> subprocess.CompletedProcess:
    path = tmp / "s.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    env = {**os.environ, **env_extra}
    env.pop(netns.HOST_SOCKETS_ENV, None)
    return subprocess.run([sys.executable, "-m", "hil.bench.cli", "run", str(path), "--out", str(tmp / name),
                           "--bus", "udp_multicast", "--gcs", "none"], capture_output=True, text=True, cwd=REPO,
                          timeout=180, env=env)


@pytest.mark.skipif(not netns.userns_available(), reason="this kernel allows no unprivileged user namespace")
@pytest.mark.skipif(os.geteuid() != 0, reason="the root path needs root")
def test_user_namespace_and_root_path_give_the_same_run(tmp_path):
    user = _run(tmp_path, "userns", {netns.USERNS_ENV: ""})
    # a namespace left by a bench killed with SIGKILL: the next root-path run removes it
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = f"{netns.NAME_PREFIX}-{dead.pid}-0-deadbe"
    subprocess.run(["ip", "netns", "add", stale], check=True)
    root = _run(tmp_path, "root", {netns.USERNS_ENV: "root"})
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    if stale in listed:
        subprocess.run(["ip", "netns", "delete", stale])
        pytest.fail(f"the stale namespace {stale} of a killed run was not removed")
    assert user.returncode == 0, user.stdout + user.stderr
    assert root.returncode == 0, root.stdout + root.stderr
    assert user.stderr.count(USERNS_LINE) == 1 and ROOT_LINE not in user.stderr
    assert root.stderr.count(ROOT_LINE) == 1 and USERNS_LINE not in root.stderr
    assert (tmp_path / "userns" / "trace.csv").read_bytes() == (tmp_path / "root" / "trace.csv").read_bytes()
    assert "namespace" not in json.loads((tmp_path / "userns" / "run.json").read_text())   # no ip netns made
    info = json.loads((tmp_path / "root" / "run.json").read_text())
    assert info["namespace"].startswith("gov-") and any(stale in n for n in info.get("notes", []))


def test_inherited_host_sockets_round_trip(monkeypatch):
    socks = netns.host_udp_sockets(["udpin:127.0.0.1:0", "udpout:127.0.0.1:14550"])
    try:
        monkeypatch.setenv(netns.HOST_SOCKETS_ENV, ",".join(f"{k}={s.fileno()}" for k, s in socks.items()))
        assert netns.inherited_host_sockets() == {k: s.fileno() for k, s in socks.items()}
    finally:
        for s in socks.values():
            s.close()
    monkeypatch.delenv(netns.HOST_SOCKETS_ENV)
    assert netns.inherited_host_sockets() == {}


@pytest.mark.skipif(os.geteuid() != 0, reason="ip netns needs root")
def test_bus_namespace_is_decided_by_the_bus_and_where_this_process_runs():
    """The one namespace switch of a run (netns.bus_namespace): a non-multicast bus stays where the
    bench runs; udp_multicast needs a namespace made from the host, none from inside a private one."""
    assert netns.bus_namespace("socketcan:vcan0") is netns.BusNamespace.HOST
    assert netns.bus_namespace("virtual") is netns.BusNamespace.HOST
    if not netns.in_private_namespace():
        assert netns.bus_namespace("udp_multicast:239.74.163.9:43200") is netns.BusNamespace.TO_MAKE
    with netns.Namespace() as ns:
        done = ns.run([sys.executable, "-c", "import hil.netns as n; print(n.bus_namespace('udp_multicast').name)"],
                      capture_output=True, text=True, check=True, cwd=REPO)
    assert done.stdout.strip() == "INSIDE"
    with pytest.raises(ValueError):
        netns.bus_namespace("nosuchbus")
