"""Private network namespaces for the `udp_multicast` CAN bus, and bus selection.

This machine has no SocketCAN; python-can's `udp_multicast` bus links the
firmware and the plant process instead. It is only ever used inside a
private network namespace whose only interface is loopback, with the
multicast route on `lo`, so no datagram can leave the host (we also set the
IPv4 TTL to 0 as a second guarantee, see `bus_kwargs`).

API
---

``with Namespace() as ns:``  (or ``private_namespace()``)
    Creates ``gov-<pid>-<n>-<random>`` (unique per process and call, so
    parallel pytest workers never collide), brings ``lo`` up and adds
    ``224.0.0.0/4 dev lo``. On exit -- normal, exception, or interpreter exit
    via ``atexit`` -- every process still running inside the namespace is
    terminated (SIGTERM, then SIGKILL after ``kill_timeout`` s; by pid, only
    processes inside this namespace) and the namespace is deleted.

``ns.name``                      the namespace name (``ip netns exec NAME ...``)
``ns.wrap(argv) -> list``        ``["ip", "netns", "exec", NAME, *argv]``
``ns.popen(argv, **kw)``         ``subprocess.Popen`` of ``argv`` inside the namespace
``ns.run(argv, **kw)``           ``subprocess.run`` of ``argv`` inside the namespace
``ns.inside()``                  context manager: the *calling thread* enters the
                                 namespace (``setns``) and returns to its own
                                 on exit; sockets created meanwhile (e.g. a
                                 ``can.Bus``) stay in the namespace for life.
``ns.pids() -> list[int]``       processes currently inside the namespace
``ns.close()``                   idempotent clean-up (what ``__exit__`` does)
``ns.open()``                    create without a ``with`` (then ``close()`` yourself; an
                                 ``atexit`` hook closes what is left open)
``remove_stale()``               delete ``gov-<pid>-...`` namespaces whose creating
                                 process is dead (a SIGKILLed run cannot clean up)

Relaying a UDP link (e.g. MAVLink) from inside the namespace to the host
loopback: a process started with ``ns.popen`` only sees the namespace's own
``lo``. Run the relay's namespace-side socket with ``ns.inside()`` in one
thread and its host-side socket in another thread of the same process (a
socket keeps the namespace it was created in), or use ``ns.wrap`` to put a
forwarder like ``socat`` on one side only.

Bus selection
-------------

``socketcan_available(channel="vcan0") -> bool``   probes with python-can (OSError = no)
``default_bus_spec() -> str``   ``"socketcan:vcan0"`` when present, else ``"udp_multicast"``
``needs_namespace(spec) -> bool``   True for ``udp_multicast`` specs
``bus_namespace(spec) -> BusNamespace``   HOST (not udp_multicast), INSIDE (udp_multicast, this
    process already in a private namespace) or TO_MAKE (udp_multicast, a namespace to make)
``parse_bus_spec(spec) -> dict`` / ``bus_kwargs(spec) -> dict``
    parse ``INTERFACE:CHANNEL[,key=value...]`` (any python-can interface:
    ``socketcan:vcan0``, ``pcan:PCAN_USBBUS1,bitrate=500000``...),
    ``udp_multicast[:GROUP[:PORT]]`` (IPv4 group,
    default ``239.74.163.2:43113``), ``virtual[:CHANNEL]`` into keyword
    arguments for ``can.Bus(**kw)`` (``ignore_config=True``; ``fd=False``
    and TTL 0 for udp_multicast). ``ValueError`` names the bad part.
``in_private_namespace() -> bool``   True when the calling process's network
    namespace has only the loopback interface (what a udp_multicast user
    should check before opening the bus).

Commands need root (``ip netns``); ``NamespaceError`` (an ``OSError``) says
which command failed and why.

Without root: ``run_in_user_namespace(argv)`` runs a whole command (e.g. ``hil-bench run``)
in a new unprivileged user + network namespace (``unshare --user --map-root-user --net``,
where the kernel allows it: ``userns_available()``), with ``lo`` up and the multicast route;
inside, ``in_private_namespace()`` is True and everything runs as plain child processes.
Host-side loopback sockets (live ground stations) are handed in as inherited descriptors
(``host_udp_sockets``, ``inherited_host_sockets``).
"""
from __future__ import annotations

import atexit
import contextlib
import ctypes
import enum
import ipaddress
import itertools
import os
import secrets
import signal
import socket
import subprocess
import threading
import time
from collections.abc import Iterator, Sequence
from typing import Any

NAME_PREFIX = "gov"
DEFAULT_GROUP = "239.74.163.2"
DEFAULT_PORT = 43113
MULTICAST_ROUTE = "224.0.0.0/4"

_counter = itertools.count()
_live: set["Namespace"] = set()
_live_lock = threading.Lock()
_CLONE_NEWNET = 0x40000000


class NamespaceError(OSError):
    """A namespace could not be created, entered or removed."""


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    try:
        done = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=20)
    except FileNotFoundError as exc:
        raise NamespaceError(f"'ip' (iproute2) is not installed: {exc}") from exc
    if check and done.returncode != 0:
        raise NamespaceError(f"ip {' '.join(args)} failed (exit {done.returncode}): {done.stderr.strip()}")
    return done


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale(prefix: str = NAME_PREFIX) -> list[str]:
    """Delete namespaces ``<prefix>-<pid>-...`` whose creating process is dead.

    Only our own naming scheme is touched, and only when the creator is gone
    (a SIGKILLed test run cannot clean up after itself). Returns the names removed.
    """
    listed = _ip("netns", "list", check=False)
    removed = []
    for line in listed.stdout.splitlines():
        name = line.split()[0] if line.split() else ""
        parts = name.split("-")
        if len(parts) >= 4 and parts[0] == prefix and parts[1].isdigit() and not _pid_alive(int(parts[1])):
            if _ip("netns", "delete", name, check=False).returncode == 0:
                removed.append(name)
    return removed


class Namespace:
    """A private, loopback-only network namespace (context manager)."""

    def __init__(self, prefix: str = NAME_PREFIX, kill_timeout: float = 3.0) -> None:
        self.name = f"{prefix}-{os.getpid()}-{next(_counter)}-{secrets.token_hex(3)}"
        self.kill_timeout = kill_timeout
        self._open = False
        self._children: list[subprocess.Popen] = []

    # -- life cycle -------------------------------------------------------
    def open(self) -> "Namespace":
        if self._open:
            return self
        _ip("netns", "add", self.name)
        self._open = True
        with _live_lock:
            _live.add(self)
        try:
            _ip("netns", "exec", self.name, "ip", "link", "set", "lo", "up")
            _ip("netns", "exec", self.name, "ip", "route", "add", MULTICAST_ROUTE, "dev", "lo")
        except BaseException:
            self.close()
            raise
        return self

    def __enter__(self) -> "Namespace":
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def pids(self) -> list[int]:
        """Pids of every process inside the namespace (``ip netns pids``)."""
        if not self._open:
            return []
        done = _ip("netns", "pids", self.name, check=False)
        return [int(p) for p in done.stdout.split() if p.isdigit()]

    def close(self) -> None:
        """Stop what still runs inside, then delete the namespace. Idempotent."""
        if not self._open:
            return
        try:
            self._stop_processes()
        finally:
            _ip("netns", "delete", self.name, check=False)
            self._open = False
            with _live_lock:
                _live.discard(self)

    def _stop_processes(self) -> None:
        me = os.getpid()
        for sig in (signal.SIGTERM, signal.SIGKILL):
            pids = [p for p in self.pids() if p != me]
            if not pids:
                break
            for pid in pids:
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.kill(pid, sig)
                    if sig == signal.SIGTERM:
                        # a stopped process only acts on SIGTERM once continued
                        os.kill(pid, signal.SIGCONT)
            deadline = time.monotonic() + (self.kill_timeout if sig == signal.SIGTERM else 2.0)
            while time.monotonic() < deadline and any(p != me for p in self.pids()):
                self._reap()
                time.sleep(0.02)
        self._reap()

    def _reap(self) -> None:
        for child in self._children:
            with contextlib.suppress(Exception):
                child.poll()

    # -- running things inside --------------------------------------------
    def wrap(self, argv: Sequence[str]) -> list[str]:
        """The command line that runs ``argv`` inside the namespace."""
        return ["ip", "netns", "exec", self.name, *[str(a) for a in argv]]

    def popen(self, argv: Sequence[str], **kwargs: Any) -> subprocess.Popen:
        """Start ``argv`` inside the namespace (``ip netns exec`` execs it: same pid)."""
        if not self._open:
            raise NamespaceError(f"namespace {self.name} is not open")
        child = subprocess.Popen(self.wrap(argv), **kwargs)
        self._children.append(child)
        return child

    def run(self, argv: Sequence[str], **kwargs: Any) -> subprocess.CompletedProcess:
        """Run ``argv`` inside the namespace to completion (``subprocess.run``)."""
        if not self._open:
            raise NamespaceError(f"namespace {self.name} is not open")
        return subprocess.run(self.wrap(argv), **kwargs)

    @contextlib.contextmanager
    def inside(self) -> Iterator["Namespace"]:
        """Move the calling thread into the namespace for the ``with`` body.

        Sockets created in the body belong to the namespace for their whole
        life; the thread returns to its previous namespace on exit.
        """
        if not self._open:
            raise NamespaceError(f"namespace {self.name} is not open")
        libc = ctypes.CDLL(None, use_errno=True)
        tid = threading.get_native_id()
        own = os.open(f"/proc/self/task/{tid}/ns/net", os.O_RDONLY)
        target = os.open(f"/run/netns/{self.name}", os.O_RDONLY)
        try:
            if libc.setns(target, _CLONE_NEWNET) != 0:
                err = ctypes.get_errno()
                raise NamespaceError(err, f"setns into {self.name}: {os.strerror(err)}")
            try:
                yield self
            finally:
                if libc.setns(own, _CLONE_NEWNET) != 0:
                    err = ctypes.get_errno()
                    raise NamespaceError(err, f"setns back from {self.name}: {os.strerror(err)}")
        finally:
            os.close(own)
            os.close(target)

    def __repr__(self) -> str:
        return f"Namespace({self.name!r}, open={self._open})"


def private_namespace(prefix: str = NAME_PREFIX, kill_timeout: float = 3.0) -> Namespace:
    """``with private_namespace() as ns:`` -- same as ``Namespace(...)``."""
    return Namespace(prefix, kill_timeout)


@atexit.register
def _close_all() -> None:
    with _live_lock:
        live = list(_live)
    for ns in live:
        with contextlib.suppress(Exception):
            ns.close()


# -- bus specs ----------------------------------------------------------------
# The firmware parses the same strings in governor_fw/hal/busspec.py (the two sides never
# import each other); tests/test_bus_spec_contract.py pins both parsers to the same cases.
def _option_value(text: str) -> Any:
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    for conv in (lambda t: int(t, 0), float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def parse_bus_spec(spec: str) -> dict[str, Any]:
    """``INTERFACE:CHANNEL[,key=value...]`` (any python-can interface, e.g. ``socketcan:vcan0``,
    ``pcan:PCAN_USBBUS1,bitrate=500000``) | ``udp_multicast[:GROUP[:PORT]]`` | ``virtual[:CHANNEL]``.

    Returns ``{"interface": ..., "channel": ..., ["port": ...], **options}``; ValueError otherwise.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ValueError(f"bus spec: expected a string like 'udp_multicast' or 'socketcan:vcan0', got {spec!r}")
    head, *options = spec.strip().split(",")
    kind, _, rest = head.partition(":")
    if kind == "udp_multicast":
        if options:
            raise ValueError(f"bus spec {spec!r}: udp_multicast takes no options (udp_multicast[:GROUP[:PORT]])")
        group, _, port_text = rest.partition(":")
        group = group or DEFAULT_GROUP
        try:
            address = ipaddress.ip_address(group)
        except ValueError as exc:
            raise ValueError(f"bus spec {spec!r}: group {group!r} is not an IP address") from exc
        if address.version != 4 or not address.is_multicast:
            raise ValueError(f"bus spec {spec!r}: group {group} must be an IPv4 multicast address (224.0.0.0/4)")
        port = DEFAULT_PORT
        if port_text:
            if not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
                raise ValueError(f"bus spec {spec!r}: port {port_text!r} must be an integer in 1..65535")
            port = int(port_text)
        return {"interface": "udp_multicast", "channel": str(address), "port": port}
    if kind == "virtual":
        if options or ":" in rest:
            raise ValueError(f"bus spec {spec!r}: expected virtual[:CHANNEL]")
        return {"interface": "virtual", "channel": rest or "governor"}
    from can.interfaces import VALID_INTERFACES
    if kind not in VALID_INTERFACES:
        raise ValueError(f"bus spec {spec!r}: python-can has no interface {kind!r} "
                         f"(known: {', '.join(sorted(VALID_INTERFACES))})")
    if not rest:
        raise ValueError(f"bus spec {spec!r}: expected {kind}:CHANNEL[,key=value...] "
                         "(e.g. socketcan:vcan0, pcan:PCAN_USBBUS1,bitrate=500000)")
    kw: dict[str, Any] = {"interface": kind, "channel": rest}
    for opt in options:
        key, eq, value = opt.partition("=")
        key = key.strip()
        if not eq or not key.isidentifier() or not value.strip():
            raise ValueError(f"bus spec {spec!r}: option {opt!r} is not key=value")
        if key in kw or key in ("ignore_config", "can_filters", "receive_own_messages"):
            raise ValueError(f"bus spec {spec!r}: option {key!r} cannot be set here")
        kw[key] = _option_value(value.strip())
    return kw


def bus_kwargs(spec: str) -> dict[str, Any]:
    """Keyword arguments for ``can.Bus(**kw)`` for a bus spec (config files ignored)."""
    kw = parse_bus_spec(spec)
    kw["ignore_config"] = True
    if kw["interface"] == "udp_multicast":
        kw["fd"] = False
        kw["hop_limit"] = 0  # TTL 0: a second guarantee nothing leaves the host
    return kw


class BusOpenError(OSError):
    """A valid bus spec whose bus cannot be opened here (the message says what to do)."""


def open_bus(spec: str, can_filters: list | None = None):
    """``can.Bus`` for ``spec`` with receive filters ``can_filters`` (kernel filters on SocketCAN);
    BusOpenError with a hint (no AF_CAN, no such interface, adapter or driver missing)."""
    import can
    kw = bus_kwargs(spec)
    try:
        return can.Bus(can_filters=can_filters, **kw)
    except Exception as exc:   # drivers raise OSError, CanError, ImportError, even NameError (kvaser)
        errno = getattr(exc, "errno", None) or getattr(exc.__cause__, "errno", None)
        hint = f"is the {kw['interface']} adapter connected and its driver / vendor library installed?"
        if kw["interface"] == "socketcan" and errno == 97:
            hint = ("this kernel has no SocketCAN (AF_CAN): use a Linux kernel with CAN "
                    "(`make test-vcan` boots one in a VM) or udp_multicast in a private namespace")
        elif kw["interface"] == "socketcan" and errno == 19:
            hint = f"there is no interface {kw['channel']}: create it (ip link add dev {kw['channel']} type vcan)"
        elif kw["interface"] == "udp_multicast":
            hint = "udp_multicast runs only inside a private network namespace"
        raise BusOpenError(f"cannot open bus {spec}: {exc}; {hint}") from exc


# -- unprivileged user namespace ---------------------------------------------------
USERNS_ENV = "HIL_NETNS"          # "userns": this process runs in run_in_user_namespace's namespace;
                                  # "root": skip the user namespace, use ip netns
HOST_SOCKETS_ENV = "HIL_HOST_SOCKETS"   # spec=fd,... host-side sockets handed into it


def userns_available() -> bool:
    """True when an unprivileged user + network namespace can be made here (util-linux unshare,
    a kernel that allows it), probed with ``unshare --user --map-root-user --net true``."""
    try:
        done = subprocess.run(["unshare", "--user", "--map-root-user", "--net", "true"], capture_output=True,
                              timeout=20)
    except (OSError, subprocess.SubprocessError):
        return False
    return done.returncode == 0


def host_udp_sockets(specs: Sequence[str]) -> dict[str, socket.socket]:
    """Host-namespace UDP sockets for loopback endpoints (``udpin:`` bound to its port,
    ``udpout:`` to an ephemeral one), to hand into a user namespace (they keep this namespace)."""
    out = {}
    for spec in specs:
        kind, host, port = spec.split(":")
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind((host, int(port)) if kind == "udpin" else (host, 0))
        out[spec] = s
    return out


def inherited_host_sockets() -> dict[str, int]:
    """{endpoint spec: fd} handed to this process by run_in_user_namespace (empty elsewhere)."""
    text = os.environ.get(HOST_SOCKETS_ENV, "")
    out = {}
    for item in filter(None, text.split(",")):
        spec, _, fd = item.rpartition("=")
        out[spec] = int(fd)
    return out


def run_in_user_namespace(argv: Sequence[str], host_sockets: dict[str, socket.socket] | None = None) -> int:
    """Run ``argv`` in a new unprivileged user + network namespace (``unshare --user
    --map-root-user --net``) with ``lo`` up and the multicast route, no root needed; returns its
    exit status. ``host_sockets`` are passed in (inherited fds, named in HIL_HOST_SOCKETS). SIGINT
    and SIGTERM are forwarded to it; this process waits for it to finish its clean-up."""
    host_sockets = host_sockets or {}
    env = dict(os.environ)
    env[USERNS_ENV] = "userns"
    env[HOST_SOCKETS_ENV] = ",".join(f"{spec}={s.fileno()}" for spec, s in host_sockets.items())
    script = f'ip link set lo up && ip route add {MULTICAST_ROUTE} dev lo && exec "$@"'
    child = subprocess.Popen(["unshare", "--user", "--map-root-user", "--net", "--", "sh", "-c", script, "sh",
                              *[str(a) for a in argv]], env=env, pass_fds=[s.fileno() for s in host_sockets.values()])
    forward = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}

    def _forward(signum, frame):
        with contextlib.suppress(ProcessLookupError):
            child.send_signal(signum)
    if threading.current_thread() is threading.main_thread():
        for sig in forward:
            signal.signal(sig, _forward)
    try:
        return child.wait()
    finally:
        if threading.current_thread() is threading.main_thread():
            for sig, handler in forward.items():
                signal.signal(sig, handler)
        for s in host_sockets.values():
            s.close()


def needs_namespace(spec: str) -> bool:
    return parse_bus_spec(spec)["interface"] == "udp_multicast"


class BusNamespace(enum.Enum):
    """Where the traffic of a bus lives, seen from this process (``bus_namespace``)."""
    HOST = "host"            # not udp_multicast: the bus is opened where this process runs
    INSIDE = "inside"        # udp_multicast, and this process already runs in a private namespace
    TO_MAKE = "to make"      # udp_multicast from a namespace with more than loopback: one must be made


def bus_namespace(spec: str) -> BusNamespace:
    """The namespace switch of a bus spec, decided in one place (``needs_namespace`` and
    ``in_private_namespace``); ValueError for a bad spec."""
    if not needs_namespace(spec):
        return BusNamespace.HOST
    return BusNamespace.INSIDE if in_private_namespace() else BusNamespace.TO_MAKE


def socketcan_available(channel: str = "vcan0") -> bool:
    """True when a SocketCAN interface ``channel`` can be opened (OSError/CanError = no)."""
    try:
        import can
    except ImportError:
        return False
    try:
        bus = can.Bus(interface="socketcan", channel=channel, ignore_config=True)
    except (OSError, can.CanError, ImportError, ValueError):
        return False
    bus.shutdown()
    return True


def default_bus_spec(channel: str = "vcan0") -> str:
    """``socketcan:<channel>`` when it exists, else ``udp_multicast`` (run it in a Namespace)."""
    return f"socketcan:{channel}" if socketcan_available(channel) else "udp_multicast"


def namespace_id(name: str | None = None) -> str:
    """The kernel's identity of a network namespace, ``net:[inode]``: the ip netns ``name``, or
    this process's own (two runs in the same namespace would share their bus)."""
    path = f"/run/netns/{name}" if name is not None else "/proc/thread-self/ns/net"
    try:
        return f"net:[{os.stat(path).st_ino}]"
    except OSError as exc:
        raise NamespaceError(f"cannot read the network namespace {name or 'of this process'}: {exc}") from exc


def in_private_namespace() -> bool:
    """True when this process's network namespace has only the loopback interface."""
    try:
        with open("/proc/thread-self/net/dev", encoding="ascii") as f:
            lines = f.read().splitlines()[2:]
    except OSError:
        return False
    return [line.split(":")[0].strip() for line in lines] == ["lo"]
