"""The MAVLink endpoint URLs, parsed twice on purpose: by the firmware's link
(governor_fw/telemetry/udp.py, ``governor-fw run --mavlink``) and by the relay out of the bench's
private namespace (hil/mavlink_relay.py, ``--gcs``), which never import each other. This contract
pins both parsers to the same cases, as tests/test_bus_spec_contract.py does for bus specs."""
from __future__ import annotations

import pytest

from governor_fw.telemetry import udp
from hil import mavlink_relay

GOOD = [
    ("udpout:127.0.0.1:14550", ("udpout", "127.0.0.1", 14550)),
    ("udpin:127.0.0.1:14551", ("udpin", "127.0.0.1", 14551)),
    ("udpin:127.0.0.2:14551", ("udpin", "127.0.0.2", 14551)),
    ("udpout:127.255.255.254:1", ("udpout", "127.255.255.254", 1)),
    ("udpout:127.0.0.1:65535", ("udpout", "127.0.0.1", 65535)),
]

BAD = [
    "", "x", "udpout", "udpout:127.0.0.1", "udpout:127.0.0.1:", "udpout:127.0.0.1:14550:1",
    "tcp:127.0.0.1:5760", "udp:127.0.0.1:14550", "UDPOUT:127.0.0.1:14550",
    "udpout:localhost:14550", "udpout:10.0.0.1:14550", "udpout:192.168.1.5:14550", "udpout:0.0.0.0:14550",
    "udpout:::1:14550", "udpout:[::1]:14550", "udpout:127.1:14550", "udpout:127.0.0.01:14550",
    "udpin:127.0.0.1:0", "udpout:127.0.0.1:65536", "udpout:127.0.0.1:-1", "udpout:127.0.0.1:port",
    "udpout:127.0.0.1:0x10",
]


@pytest.mark.parametrize("url, expected", GOOD)
def test_both_parsers_agree_on_good_urls(url, expected):
    assert udp.parse_url(url) == expected
    assert mavlink_relay.parse_endpoint(url) == expected


@pytest.mark.parametrize("url", BAD)
def test_both_parsers_refuse_bad_urls(url):
    with pytest.raises(ValueError):
        udp.parse_url(url)
    with pytest.raises(ValueError):
        mavlink_relay.parse_endpoint(url)


@pytest.mark.parametrize("url, why", [("udpout:10.0.0.1:14550", "loopback"), ("tcp:127.0.0.1:1", "udpout or udpin"),
                                      ("udpin:127.0.0.1:0", "1..65535"), ("x", "udpout:HOST:PORT")])
def test_both_parsers_say_why(url, why):
    for parse in (udp.parse_url, mavlink_relay.parse_endpoint):
        with pytest.raises(ValueError, match=why):
            parse(url)
