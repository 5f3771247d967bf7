"""The MAVLink wiring of a bench run: the firmware's udpout endpoint, the relay's host-side
endpoints (the bench's own ground link, then every live ground station, --gcs) and the defaults
of --gcs. DESIGN.md "Run directory"; the relay itself: hil/mavlink_relay.py."""
from __future__ import annotations

import dataclasses
import socket
from typing import Any

INNER_MAVLINK_PORT = 14550  # the firmware's udpout port inside the run's namespace
LIVE_GCS = "udpout:127.0.0.1:14550"  # default live ground station in realtime (MAVProxy --master=udpin:...)


def resolve_gcs(gcs: list[str] | None, mode: str) -> list[str]:
    """Live ground-station endpoints of the relay: --gcs as given ('none' = none); default: the
    usual udpout:127.0.0.1:14550 in realtime, none in lockstep. ValueError names a bad one."""
    from hil.mavlink_relay import parse_endpoint
    if gcs is None:
        return [LIVE_GCS] if mode == "realtime" else []
    specs = [g for g in gcs if g != "none"]
    for g in specs:
        parse_endpoint(g)
    return specs


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclasses.dataclass(frozen=True)
class FirmwareWiring:
    """Where the bench's own firmware sends its MAVLink and where the relay forwards it."""
    inner_port: int        # the firmware's udpout port: the usual one inside the namespace, else a free one
    bench_port: int        # host port of the bench's ground link (udpin)
    gcs: tuple[str, ...]   # live ground stations (host loopback)
    in_namespace: bool

    @property
    def firmware_url(self) -> str:
        return f"udpout:127.0.0.1:{self.inner_port}"

    @property
    def bench_link_url(self) -> str:
        return f"udpin:127.0.0.1:{self.bench_port}"

    @property
    def relay_endpoints(self) -> list[str]:
        return [f"udpout:127.0.0.1:{self.bench_port}", *self.gcs]

    def as_record(self) -> dict[str, Any]:
        """run.json "mavlink" (the relay's counters are added when it stops)."""
        return {"firmware": self.firmware_url + (" (inside the namespace)" if self.in_namespace else ""),
                "relay_endpoints": self.relay_endpoints, "bench_link": self.bench_link_url}


def wire_firmware(bench_port: int, gcs: list[str], in_namespace: bool) -> FirmwareWiring:
    """The firmware's MAVLink goes to the relay's inner socket (inside the namespace: its own
    loopback, so the usual port; without a namespace: a free host port). The relay's host-side
    endpoints: the bench's own ground link (``bench_port``, 0 = a free port), which plays the
    firmware-side events and gives the firmware's telemetry a peer, then every live ground station."""
    bench_port = bench_port or _free_udp_port()
    inner_port = INNER_MAVLINK_PORT if in_namespace else _free_udp_port()
    return FirmwareWiring(inner_port, bench_port, tuple(gcs), in_namespace)
