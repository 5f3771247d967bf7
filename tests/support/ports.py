"""A free UDP port on the loopback (for a ground station or a bench endpoint of a test)."""
from __future__ import annotations

import socket


def free_port() -> int:
    """A UDP port on 127.0.0.1 nobody holds now (the OS's pick)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
