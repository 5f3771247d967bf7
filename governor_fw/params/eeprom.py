"""EEPROM emulation: the binary image of the saved parameters and its atomic write.

Image layout (all little-endian)::

    offset  size  field
    0       4     magic b"HGEE"
    4       2     format version (u16) = 1
    6       2     table version (u16)     = governor_fw.params.table.TABLE_VERSION
    8       4     write sequence (u32)    incremented on every save
    12      2     record count N (u16)
    14      2     record size (u16)       = 21
    16      21*N  records: name char[16] (ASCII, NUL padded),
                  type u8 (MAV_PARAM_TYPE: 9 = REAL32, 6 = INT32),
                  value 4 bytes (float32 or int32)
    16+21N  4     CRC-32 (zlib.crc32) of bytes 0 .. 16+21N-1

Only saved parameters have a record (a parameter never saved has none, so
the defaults file still applies to it).  Records are keyed by name, so an
image survives a firmware whose table gained or lost parameters (unknown
names are dropped with a warning); the table version is informational.  :func:`decode` never returns a
partial image: any size, magic, version or CRC mismatch is an
:class:`EepromError` and the caller boots on defaults.
"""

from __future__ import annotations

import os
import struct
import zlib

__all__ = ["MAGIC", "FORMAT_VERSION", "RECORD_SIZE", "MAV_REAL32", "MAV_INT32",
           "EepromError", "encode", "decode", "write_atomic"]

MAGIC = b"HGEE"
FORMAT_VERSION = 1
MAV_REAL32 = 9   # MAV_PARAM_TYPE_REAL32
MAV_INT32 = 6    # MAV_PARAM_TYPE_INT32

_HEADER = struct.Struct("<4sHHIHH")
_RECORD = struct.Struct("<16sB4s")
_CRC = struct.Struct("<I")
RECORD_SIZE = _RECORD.size  # 21
HEADER_SIZE = _HEADER.size  # 16


class EepromError(ValueError):
    """The image is missing, truncated, of another format, or fails its CRC."""


def encode(records: list[tuple[str, int, float | int]], table_version: int, sequence: int) -> bytes:
    """records: (name, MAV_PARAM_TYPE, value) -> the complete image with CRC."""
    parts = [_HEADER.pack(MAGIC, FORMAT_VERSION, table_version, sequence & 0xFFFFFFFF,
                          len(records), RECORD_SIZE)]
    for name, ptype, value in records:
        raw = struct.pack("<f", value) if ptype == MAV_REAL32 else struct.pack("<i", int(value))
        parts.append(_RECORD.pack(name.encode("ascii"), ptype, raw))
    body = b"".join(parts)
    return body + _CRC.pack(zlib.crc32(body) & 0xFFFFFFFF)


def decode(image: bytes) -> tuple[int, int, list[tuple[str, int, float | int]]]:
    """image -> (table_version, sequence, records); EepromError when not a valid image."""
    if len(image) < HEADER_SIZE + _CRC.size:
        raise EepromError(f"truncated image ({len(image)} bytes, header needs {HEADER_SIZE + _CRC.size})")
    magic, version, table_version, sequence, count, rsize = _HEADER.unpack_from(image, 0)
    if magic != MAGIC:
        raise EepromError(f"bad magic {magic!r} (expected {MAGIC!r})")
    if version != FORMAT_VERSION:
        raise EepromError(f"unsupported format version {version} (expected {FORMAT_VERSION})")
    if rsize != RECORD_SIZE:
        raise EepromError(f"bad record size {rsize} (expected {RECORD_SIZE})")
    size = HEADER_SIZE + count * RECORD_SIZE + _CRC.size
    if len(image) != size:
        raise EepromError(f"image is {len(image)} bytes, header says {size} ({count} records)")
    (crc,) = _CRC.unpack_from(image, size - _CRC.size)
    if zlib.crc32(image[:size - _CRC.size]) & 0xFFFFFFFF != crc:
        raise EepromError("CRC mismatch")
    records = []
    for n in range(count):
        raw_name, ptype, raw = _RECORD.unpack_from(image, HEADER_SIZE + n * RECORD_SIZE)
        name = raw_name.rstrip(b"\0").decode("ascii", "replace")
        if ptype == MAV_REAL32:
            value = struct.unpack("<f", raw)[0]
        elif ptype == MAV_INT32:
            value = struct.unpack("<i", raw)[0]
        else:
            value = None  # unknown type: the caller drops the record
        records.append((name, ptype, value))
    return table_version, sequence, records


def write_atomic(path: str, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: temp file, fsync, rename, fsync dir.

    A crash at any point leaves either the old or the new image, never a mix.
    OSError propagates (the store turns it into a fault).
    """
    directory = os.path.dirname(os.path.abspath(path))
    tmp = path + ".tmp"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    try:
        view = memoryview(data)
        while view:
            n = os.write(fd, view)
            view = view[n:]
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)
    dfd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(dfd)
    finally:
        os.close(dfd)
