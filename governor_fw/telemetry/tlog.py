"""Telemetry log (``.tlog``): every MAVLink packet, both directions, stamped with firmware time.

Record = 8-byte big-endian timestamp in microseconds + the raw packet (the
format MAVProxy writes and ``mavutil.mavlink_connection(path)`` /
``mavlogdump.py`` read).  The timestamp is the run's epoch (``epoch_us``,
the bus log's too) plus the firmware's own (simulated) time since boot, so a
lockstep run gives the same log at any speed-up.

Writes go to a bounded in-memory buffer flushed from the super-loop's
background work; when the buffer is full (disk stalled) packets are dropped
and counted, never queued without bound.
"""

from __future__ import annotations

import struct

__all__ = ["TlogWriter"]

_TS = struct.Struct(">Q")


class TlogWriter:
    __slots__ = ("path", "_f", "_buf", "_limit", "records", "dropped", "errors", "epoch_us")

    def __init__(self, path: str, buffer_limit: int = 1 << 20, epoch_us: int = 0) -> None:
        self.path = str(path)
        self.epoch_us = int(epoch_us)   # the run's epoch (Unix us), shared with the bus log
        self._f = open(self.path, "wb")
        self._buf = bytearray()
        self._limit = int(buffer_limit)
        self.records = 0
        self.dropped = 0
        self.errors = 0

    def write(self, t_us: int, packet: bytes) -> None:
        """Append one record (t_us: firmware time, microseconds)."""
        if len(self._buf) + 8 + len(packet) > self._limit:
            self.dropped += 1
            return
        self._buf += _TS.pack(max(0, self.epoch_us + int(t_us)))
        self._buf += packet
        self.records += 1

    def flush(self) -> None:
        if self._f is None or not self._buf:
            return
        try:
            self._f.write(self._buf)
            self._f.flush()
        except OSError:
            self.errors += 1
        self._buf.clear()

    def close(self) -> None:
        if self._f is not None:
            self.flush()
            self._f.close()
            self._f = None
