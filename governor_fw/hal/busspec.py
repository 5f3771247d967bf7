"""Bus spec strings -> python-can ``can.Bus`` arguments (docs/DESIGN.md, "CAN bus").

``INTERFACE:CHANNEL[,key=value...]`` for any python-can interface
(``socketcan:vcan0``, ``pcan:PCAN_USBBUS1,bitrate=500000``, ``kvaser:0``),
``udp_multicast[:GROUP[:PORT]]`` (IPv4 group, default 239.74.163.2:43113, only
inside a private network namespace), ``virtual[:CHANNEL]``.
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


def _option_value(text: str):
    """``key=value`` option value: int (decimal or 0x hex), float, true/false, else the text."""
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    for conv in (lambda t: int(t, 0), float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def parse_bus_spec(spec: str) -> dict:
    """Spec string -> keyword arguments of ``can.Bus`` (without ignore_config).

    ``INTERFACE:CHANNEL[,key=value...]`` for every python-can interface
    (``socketcan:can0,bitrate=500000``, ``pcan:PCAN_USBBUS1,bitrate=500000``,
    ``slcan:/dev/ttyACM0,bitrate=500000``, ``kvaser:0``); ``udp_multicast[:GROUP[:PORT]]``
    and ``virtual[:CHANNEL]`` keep their own short forms."""
    if not isinstance(spec, str) or not spec.strip():
        raise BusSpecError(f"--bus: empty bus spec {spec!r}")
    head, *options = spec.strip().split(",")
    kind, sep, channel = head.partition(":")
    if kind == "udp_multicast":
        if options:
            raise BusSpecError(f"--bus {spec!r}: udp_multicast takes no options (udp_multicast[:GROUP[:PORT]])")
        return _udp_multicast(spec, channel)
    if kind == "virtual":
        if options or ":" in channel:
            raise BusSpecError(f"--bus {spec!r}: expected virtual[:CHANNEL]")
        return {"interface": "virtual", "channel": channel or DEFAULT_VIRTUAL_CHANNEL}
    from can.interfaces import VALID_INTERFACES
    if kind not in VALID_INTERFACES:
        raise BusSpecError(f"--bus {spec!r}: python-can has no interface {kind!r} "
                           f"(known: {', '.join(sorted(VALID_INTERFACES))})")
    if not channel:
        raise BusSpecError(f"--bus {spec!r}: expected {kind}:CHANNEL[,key=value...] (e.g. socketcan:vcan0, "
                           "pcan:PCAN_USBBUS1,bitrate=500000)")
    kw: dict = {"interface": kind, "channel": channel}
    for opt in options:
        key, eq, value = opt.partition("=")
        key = key.strip()
        if not eq or not key.isidentifier() or not value.strip():
            raise BusSpecError(f"--bus {spec!r}: option {opt!r} is not key=value")
        if key in kw or key in ("ignore_config", "can_filters", "receive_own_messages"):
            raise BusSpecError(f"--bus {spec!r}: option {key!r} cannot be set here")
        kw[key] = _option_value(value.strip())
    return kw


def _udp_multicast(spec: str, rest: str) -> dict:
    group, _, port_text = rest.partition(":")
    if ":" in port_text:
        raise BusSpecError(f"--bus {spec!r}: expected udp_multicast[:GROUP[:PORT]] (IPv4 group)")
    group = group or DEFAULT_GROUP
    try:
        addr = ipaddress.ip_address(group)
    except ValueError:
        raise BusSpecError(f"--bus {spec!r}: group {group!r} is not an IP address") from None
    if addr.version != 4 or not addr.is_multicast:
        raise BusSpecError(f"--bus {spec!r}: group {group!r} must be an IPv4 multicast address (224.0.0.0/4)")
    port = DEFAULT_PORT
    if port_text:
        try:
            port = int(port_text)
        except ValueError:
            raise BusSpecError(f"--bus {spec!r}: port {port_text!r} is not an integer") from None
        if not 1 <= port <= 65535:
            raise BusSpecError(f"--bus {spec!r}: port {port} outside 1..65535")
    return {"interface": "udp_multicast", "channel": group, "port": port, "fd": False, "hop_limit": 0}


def open_error_hint(kw: dict, exc: BaseException) -> str:
    """What to do when ``can.Bus(**kw)`` failed with ``exc``: one short sentence."""
    errno = getattr(exc, "errno", None)
    if errno is None and isinstance(getattr(exc, "__cause__", None), OSError):
        errno = exc.__cause__.errno
    if kw["interface"] == "socketcan":
        if errno == 97:      # EAFNOSUPPORT
            return ("this kernel has no SocketCAN (AF_CAN): use a Linux kernel with CAN "
                    "(`make test-vcan` boots one in a VM) or --bus udp_multicast in a private namespace")
        if errno == 19:      # ENODEV
            ch = kw["channel"]
            return (f"there is no interface {ch}: create it (ip link add dev {ch} type vcan; ip link set up {ch}) "
                    "or plug in the adapter")
        if errno == 100:     # ENETDOWN
            return f"interface {kw['channel']} is down: ip link set up {kw['channel']}"
    if kw["interface"] == "udp_multicast":
        return "udp_multicast runs only inside a private network namespace"
    return f"is the {kw['interface']} adapter connected and its driver / vendor library installed?"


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


def open_bus(spec: str, can_filters: list | None = None) -> can.BusABC:
    """Open the bus named by ``spec``; BusSpecError / BusOpenError on failure.

    ``can_filters`` are the identifiers this node consumes (python-can filter dicts: a kernel
    receive filter on SocketCAN, in software elsewhere). ``udp_multicast`` is refused outside
    a private network namespace (one whose only interface is loopback), so no datagram can
    leave the host."""
    kw = parse_bus_spec(spec)
    if kw["interface"] == "udp_multicast" and not loopback_only():
        raise BusOpenError(f"--bus {spec!r}: udp_multicast is only used inside a private network namespace "
                           "(unshare -n / ip netns, lo up, route 224.0.0.0/4 dev lo); this one has other "
                           "interfaces")
    try:
        return can.Bus(ignore_config=True, can_filters=can_filters, **kw)
    except Exception as exc:   # drivers raise OSError, CanError, ImportError, even NameError (kvaser)
        raise BusOpenError(f"--bus {spec!r}: cannot open the {kw['interface']} bus: {exc}; "
                           f"{open_error_hint(kw, exc)}") from exc
