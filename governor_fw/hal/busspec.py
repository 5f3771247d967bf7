"""Bus spec strings -> python-can ``can.Bus`` arguments (docs/DESIGN.md, "CAN bus").

``socketcan:vcan0``, ``udp_multicast[:GROUP[:PORT]]`` (IPv4 group, default
239.74.163.2:43113, only inside a private network namespace), ``virtual[:CHANNEL]``.
Every bus is opened with ``ignore_config=True`` so that python-can config
files and ``CAN_*`` environment variables cannot change what the firmware
decided.
"""
from __future__ import annotations

import ipaddress

import can

DEFAULT_GROUP = "239.74.163.2"
DEFAULT_PORT = 43113
DEFAULT_VIRTUAL_CHANNEL = "governor"


class BusSpecError(ValueError):
    """A malformed --bus spec string."""


class BusOpenError(OSError):
    """The bus named by a valid spec cannot be opened on this machine."""


def parse_bus_spec(spec: str) -> dict:
    """Spec string -> keyword arguments of ``can.Bus`` (without ignore_config)."""
    if not isinstance(spec, str) or not spec.strip():
        raise BusSpecError(f"--bus: empty bus spec {spec!r}")
    parts = spec.strip().split(":")
    kind = parts[0]
    if kind == "socketcan":
        if len(parts) != 2 or not parts[1]:
            raise BusSpecError(f"--bus {spec!r}: expected socketcan:IFACE (e.g. socketcan:vcan0)")
        return {"interface": "socketcan", "channel": parts[1]}
    if kind == "virtual":
        if len(parts) > 2:
            raise BusSpecError(f"--bus {spec!r}: expected virtual[:CHANNEL]")
        chan = parts[1] if len(parts) == 2 and parts[1] else DEFAULT_VIRTUAL_CHANNEL
        return {"interface": "virtual", "channel": chan}
    if kind == "udp_multicast":
        if len(parts) > 3:
            raise BusSpecError(f"--bus {spec!r}: expected udp_multicast[:GROUP[:PORT]] (IPv4 group)")
        group = parts[1] if len(parts) >= 2 and parts[1] else DEFAULT_GROUP
        try:
            addr = ipaddress.ip_address(group)
        except ValueError:
            raise BusSpecError(f"--bus {spec!r}: group {group!r} is not an IP address") from None
        if addr.version != 4 or not addr.is_multicast:
            raise BusSpecError(f"--bus {spec!r}: group {group!r} must be an IPv4 multicast address (224.0.0.0/4)")
        port = DEFAULT_PORT
        if len(parts) == 3:
            try:
                port = int(parts[2])
            except ValueError:
                raise BusSpecError(f"--bus {spec!r}: port {parts[2]!r} is not an integer") from None
            if not 1 <= port <= 65535:
                raise BusSpecError(f"--bus {spec!r}: port {port} outside 1..65535")
        return {"interface": "udp_multicast", "channel": group, "port": port, "fd": False, "hop_limit": 0}
    raise BusSpecError(f"--bus {spec!r}: unknown bus kind {kind!r} "
                       "(socketcan:IFACE, udp_multicast[:GROUP[:PORT]], virtual[:CHANNEL])")


def loopback_only() -> bool:
    """True when this thread's network namespace has no interface but ``lo``."""
    try:
        with open("/proc/thread-self/net/dev", encoding="ascii") as f:
            lines = f.read().splitlines()[2:]
    except OSError:
        return False
    return [line.split(":")[0].strip() for line in lines] == ["lo"]


def socketcan_available(channel: str = "vcan0") -> bool:
    """True when SocketCAN interface ``channel`` can be opened (a kernel without
    AF_CAN raises a plain OSError, not a CanError)."""
    try:
        can.Bus(interface="socketcan", channel=channel, ignore_config=True).shutdown()
    except (OSError, can.CanError, ImportError, ValueError):
        return False
    return True


def default_bus_spec(channel: str = "vcan0") -> str:
    """The bus when --bus is not given: ``socketcan:vcan0`` where it exists,
    else ``udp_multicast`` (which open_bus allows only in a private namespace)."""
    return f"socketcan:{channel}" if socketcan_available(channel) else "udp_multicast"


def open_bus(spec: str) -> can.BusABC:
    """Open the bus named by ``spec``; BusSpecError / BusOpenError on failure.

    ``udp_multicast`` is refused outside a private network namespace (one
    whose only interface is loopback), so no datagram can leave the host."""
    kw = parse_bus_spec(spec)
    if kw["interface"] == "udp_multicast" and not loopback_only():
        raise BusOpenError(f"--bus {spec!r}: udp_multicast is only used inside a private network namespace "
                           "(unshare -n / ip netns, lo up, route 224.0.0.0/4 dev lo); this one has other "
                           "interfaces")
    try:
        return can.Bus(ignore_config=True, **kw)
    except OSError as exc:          # socketcan without kernel support raises a plain OSError
        raise BusOpenError(f"--bus {spec!r}: cannot open {kw['interface']} bus: {exc}") from exc
    except can.CanError as exc:
        raise BusOpenError(f"--bus {spec!r}: cannot open {kw['interface']} bus: {exc}") from exc
    except ImportError as exc:      # e.g. msgpack missing for udp_multicast
        raise BusOpenError(f"--bus {spec!r}: interface support not installed: {exc}") from exc
