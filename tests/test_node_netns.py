"""hil/netns.py: private namespaces for udp_multicast, bus specs, clean-up."""
from __future__ import annotations

import os
import signal
import subprocess
import sys

import can
import pytest

from hil import netns

pytestmark = pytest.mark.skipif(os.geteuid() != 0, reason="ip netns needs root")


def _listed() -> set[str]:
    out = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    return {line.split()[0] for line in out.splitlines() if line.split()}


def test_namespace_is_loopback_only_and_carries_multicast():
    with netns.Namespace() as ns:
        assert ns.name in _listed()
        done = ns.run([sys.executable, "-c", "import hil.netns as n; print(n.in_private_namespace())"],
                      capture_output=True, text=True, check=True)
        assert done.stdout.strip() == "True"
        with ns.inside():
            tx = can.Bus(**netns.bus_kwargs("udp_multicast"))
            rx = can.Bus(**netns.bus_kwargs("udp_multicast"))
        try:
            tx.send(can.Message(arbitration_id=0x080, data=b"\x07\x00\x00\x00", is_extended_id=False))
            got = rx.recv(2.0)
            assert got is not None and got.arbitration_id == 0x080 and bytes(got.data) == b"\x07\x00\x00\x00"
        finally:
            tx.shutdown()
            rx.shutdown()
    assert ns.name not in _listed()


def test_two_namespaces_do_not_hear_each_other():
    with netns.Namespace() as a, netns.Namespace() as b:
        assert a.name != b.name
        with a.inside():
            tx = can.Bus(**netns.bus_kwargs("udp_multicast"))
        with b.inside():
            rx = can.Bus(**netns.bus_kwargs("udp_multicast"))
        try:
            tx.send(can.Message(arbitration_id=0x123, data=b"\x01", is_extended_id=False))
            assert rx.recv(0.5) is None
        finally:
            tx.shutdown()
            rx.shutdown()


def test_cleanup_on_exception_kills_processes_even_stopped_ones():
    with pytest.raises(RuntimeError):
        with netns.Namespace(kill_timeout=1.0) as ns:
            sleeper = ns.popen([sys.executable, "-c", "import time; time.sleep(600)"])
            stubborn = ns.popen([sys.executable, "-c",
                                 "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); print('ready', flush=True); time.sleep(600)"],
                                stdout=subprocess.PIPE, text=True)
            assert stubborn.stdout.readline().strip() == "ready"
            os.kill(sleeper.pid, signal.SIGSTOP)
            name = ns.name
            raise RuntimeError("boom")
    assert sleeper.wait(5) != 0
    assert stubborn.wait(5) == -signal.SIGKILL
    assert name not in _listed()


def test_remove_stale_deletes_only_namespaces_of_dead_creators():
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = f"gov-{dead.pid}-0-abcdef"
    subprocess.run(["ip", "netns", "add", stale], check=True)
    with netns.Namespace() as mine:
        removed = netns.remove_stale()
        assert stale in removed
        assert mine.name in _listed()
    assert stale not in _listed()


@pytest.mark.parametrize("spec, expected", [
    ("udp_multicast", {"interface": "udp_multicast", "channel": "239.74.163.2", "port": 43113}),
    ("udp_multicast:239.1.2.3", {"interface": "udp_multicast", "channel": "239.1.2.3", "port": 43113}),
    ("udp_multicast:239.1.2.3:5000", {"interface": "udp_multicast", "channel": "239.1.2.3", "port": 5000}),
    ("socketcan:vcan0", {"interface": "socketcan", "channel": "vcan0"}),
    ("virtual", {"interface": "virtual", "channel": "governor"}),
    ("virtual:x", {"interface": "virtual", "channel": "x"}),
])
def test_parse_bus_spec(spec, expected):
    assert netns.parse_bus_spec(spec) == expected
    kw = netns.bus_kwargs(spec)
    assert kw["ignore_config"] is True
    if expected["interface"] == "udp_multicast":
        assert kw["fd"] is False and kw["hop_limit"] == 0
    assert netns.needs_namespace(spec) == (expected["interface"] == "udp_multicast")


@pytest.mark.parametrize("spec", ["", "can0", "socketcan", "udp_multicast:ff15::1", "udp_multicast:10.0.0.1",
                                  "udp_multicast:239.1.2.3:99999", "udp_multicast:nope"])
def test_bad_bus_specs_are_value_errors(spec):
    with pytest.raises(ValueError, match="bus spec"):
        netns.parse_bus_spec(spec)


def test_default_bus_without_socketcan():
    # This kernel has no CAN stack: the probe must say so without raising.
    if netns.socketcan_available("vcan0"):
        assert netns.default_bus_spec() == "socketcan:vcan0"
    else:
        assert netns.default_bus_spec() == "udp_multicast"
