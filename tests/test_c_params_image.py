"""The C parameter image (governor_fw/c/gfw_params_image.c) against the Python store
(governor_fw/params/eeprom.py decode, store.py ParamStore.load, table.py check / canon): images
written by the Python writer, images with records out of range, of the wrong type, unknown, NaN,
duplicated or breaking a cross rule, corrupt images (truncated, bad magic / version / record size /
length / CRC), a missing and an unreadable medium, and every single-bit flip of a small image (with
its CRC as written and recomputed) give the same values bit for bit, the same saved flags, the same
fault bits and the same rewrite decision. The table the C reads is generated from table.py
(scripts/gen_c_params.py): the checked-in header is what the generator writes, row for row the
Python table."""
from __future__ import annotations

import ctypes
import math
import random
import struct
import subprocess
import sys
import zlib
from ctypes import POINTER, c_bool, c_char_p, c_double, c_float, c_int, c_int32, c_uint8, c_uint32

import pytest

from governor_fw.control.config import ConfigFieldError
from governor_fw.params import eeprom, table as T
from governor_fw.params.boot import boot_config
from governor_fw.params.mapping import governor_config
from governor_fw.params.store import FAULT_EEPROM_CORRUPT, FAULT_EEPROM_INVALID, FAULT_EEPROM_MISSING, ParamStore
from scripts import gen_c_params
from tests.support.c_build import STRICT_WARNINGS, build_shared
from tests.support.c_io_records import Params

SOURCES = ["gfw_params_image.c"]
N = T.COUNT
NV_IMAGE, NV_MISSING, NV_UNREADABLE = 0, 1, 2
# gfw_eeprom_error_t -> the start of the Python's EepromError message
ERRORS = {1: "truncated image", 2: "bad magic", 3: "unsupported format version", 4: "bad record size",
          5: "image is", 6: "CRC mismatch"}


class ParamDef(ctypes.Structure):
    _fields_ = [("name", c_char_p), ("type", c_uint8), ("target", c_uint8), ("min_f", c_float), ("max_f", c_float),
                ("min_i", c_int32), ("max_i", c_int32), ("default_i", c_int32), ("default_value", c_double),
                ("options", c_uint32), ("field", c_char_p)]


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    so = build_shared(tmp_path_factory.mktemp("c_params"), SOURCES, "gfw_params_image")
    so.gfw_param_def.argtypes = [c_uint32]
    so.gfw_param_def.restype = POINTER(ParamDef)
    so.gfw_param_find.argtypes = [POINTER(c_uint8)]
    so.gfw_param_find.restype = c_int32
    so.gfw_crc32.argtypes = [POINTER(c_uint8), c_uint32]
    so.gfw_crc32.restype = c_uint32
    so.gfw_params_canon.argtypes = [c_float]
    so.gfw_params_canon.restype = c_double
    so.gfw_param_check.argtypes = [c_uint32, c_double, POINTER(c_double)]
    so.gfw_param_check.restype = c_bool
    so.gfw_params_defaults.argtypes = [POINTER(Params)]
    so.gfw_params_defaults.restype = c_int32
    so.gfw_params_load.argtypes = [POINTER(Params), c_int, POINTER(c_uint8), c_uint32]
    so.gfw_params_load.restype = c_int32
    so.gfw_params_boot_revert.argtypes = [POINTER(Params), c_char_p, c_bool, POINTER(c_uint32)]
    so.gfw_params_boot_revert.restype = c_int32
    so.gfw_param_rule_message.argtypes = [c_int32]
    so.gfw_param_rule_message.restype = c_char_p
    return so


def test_builds_clean_under_the_strict_warnings(tmp_path):
    build_shared(tmp_path, SOURCES, "gfw_params_image_strict", extra=STRICT_WARNINGS)


def test_the_checked_in_table_is_what_the_generator_writes_from_table_py():
    assert gen_c_params.HEADER.read_text(encoding="utf-8") == gen_c_params.render(), \
        "gfw_params_table.h is out of date: run python scripts/gen_c_params.py"
    res = subprocess.run([sys.executable, str(gen_c_params.ROOT / "scripts" / "gen_c_params.py"), "--check"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_the_c_table_is_the_python_table_row_for_row(lib):
    types = {T.FLOAT: 0, T.INT: 1, T.ENUM: 2}
    targets = ("governor", "hal", "kernel", "link", "params")
    for i, d in enumerate(T.PARAMS):
        r = lib.gfw_param_def(i).contents
        assert (r.name.decode(), r.type, targets[r.target], r.field.decode()) == (d.name, types[d.ptype], d.target,
                                                                                   d.field), d.name
        assert struct.pack("<d", r.default_value) == struct.pack("<d", float(d.default)), d.name
        if d.ptype == T.FLOAT:
            assert (r.min_f, r.max_f) == (T.f32(d.min), T.f32(d.max)), d.name
        else:
            assert (r.min_i, r.max_i, r.default_i) == (d.min, d.max, d.default), d.name
            allowed = {d.min + b for b in range(32) if r.options >> b & 1}
            assert allowed == (set(d.options) if d.options else set()), d.name
    assert not lib.gfw_param_def(N)
    for r, (_names, _pred, msg) in enumerate(T.CONSTRAINTS):
        assert lib.gfw_param_rule_message(r).decode() == msg


def buf(data: bytes):
    return (c_uint8 * max(len(data), 1)).from_buffer_copy(data or b"\0")


def test_crc32_is_zlibs(lib):
    rng = random.Random(3)
    for n in (0, 1, 2, 7, 16, 100, 3000):
        data = bytes(rng.randrange(256) for _ in range(n))
        assert lib.gfw_crc32(buf(data), n) == zlib.crc32(data) & 0xFFFFFFFF


def f32_of_bits(b: int) -> float:
    return struct.unpack("<f", struct.pack("<I", b))[0]


def test_canon_is_the_tables_bit_for_bit(lib):
    rng = random.Random(5)
    values = [0.0, -0.0, 0.1, 0.04, 1e-45, -1e-45, 1e-9, 123456.5, 3.4028234663852886e38, 16777216.0,
              math.inf, -math.inf]
    values += [f32_of_bits(rng.getrandbits(32)) for _ in range(20000)]
    values += [T.f32(round(rng.uniform(-10.0, 100.0), rng.randrange(1, 9))) for _ in range(20000)]
    for v in values:
        if v != v:
            continue
        assert struct.pack("<d", lib.gfw_params_canon(v)) == struct.pack("<d", T.canon(v)), repr(v)


def test_check_refuses_and_converts_what_paramdef_check_does(lib):
    rng = random.Random(9)
    out = c_double(-7.0)
    for i, d in enumerate(T.PARAMS):
        cands = [d.min, d.max, d.default, math.nan, math.inf, -math.inf, 1e308, -1e308, 3.5e38, d.min - 1,
                 d.max + 1, d.min + 0.5, T.f32(d.min) if d.ptype == T.FLOAT else d.min,
                 float(rng.randrange(-5, 20))] + [rng.uniform(d.min - 1.0, d.max + 1.0) for _ in range(20)]
        if d.ptype == T.FLOAT:
            cands += [float(T.f32(rng.uniform(d.min, d.max))) for _ in range(20)]
            cands += [math.nextafter(T.f32(d.min), -math.inf), math.nextafter(T.f32(d.max), math.inf)]
        for v in cands:
            want, _reason = d.check(float(v))
            out.value = -7.0
            ok = lib.gfw_param_check(i, float(v), ctypes.byref(out))
            assert ok == (want is not None), f"{d.name} = {v!r}: C {ok}, Python {want}"
            if ok:
                assert struct.pack("<d", out.value) == struct.pack("<d", float(want)), f"{d.name} = {v!r}"
            else:
                assert out.value == -7.0


class Loaded:
    """What one image boots to, in the Python store and in C."""

    def __init__(self, lib, tmp_path, image: bytes | None, read: int = NV_IMAGE) -> None:
        path = tmp_path / "eeprom.bin"
        if path.is_dir():
            path.rmdir()
        elif path.exists():
            path.unlink()
        if read == NV_IMAGE:
            path.write_bytes(image)
        elif read == NV_UNREADABLE:
            path.mkdir()          # open() of a directory: an OSError, as an unreadable medium
        self.py = ParamStore(str(path))
        self.py.load()
        self.c = Params()
        ctypes.memset(ctypes.byref(self.c), 0x5A, ctypes.sizeof(self.c))
        assert lib.gfw_params_defaults(ctypes.byref(self.c)) == 0
        data = image or b""
        assert lib.gfw_params_load(ctypes.byref(self.c), read, buf(data), len(data)) == 0
        self.lib = lib

    def check(self, what: str, fallback: bool = False) -> None:
        """``fallback``: after boot.py's fallback (its FAULT_EEPROM_INVALID has no dropped record)."""
        py, c = self.py, self.c
        for i, d in enumerate(T.PARAMS):
            assert struct.pack("<d", c.value[i]) == struct.pack("<d", float(py.values[i])), \
                f"{what}: {d.name} C {c.value[i]!r} Python {py.values[i]!r}"
            assert c.saved[i] == bool(py.saved[i]), f"{what}: {d.name} saved"
        assert (c.faults, c.sequence, c.dirty, c.keep_bad) == (py.faults, py.sequence, py._dirty, py._keep_bad), what
        texts = [t for _sev, t in py.messages]
        if c.image_error in ERRORS:
            assert any(t.startswith(f"EEPROM corrupt ({ERRORS[c.image_error]}") for t in texts), (what, texts)
        if c.broken_rule >= 0:
            msg = self.lib.gfw_param_rule_message(c.broken_rule).decode()
            assert f"EEPROM: {msg}"[:50] in texts, (what, texts)
        elif py.faults & FAULT_EEPROM_INVALID and not fallback:
            assert c.dropped > 0, what


def random_record(rng: random.Random) -> tuple[str, int, float | int]:
    d = rng.choice(T.PARAMS)
    real = d.ptype == T.FLOAT
    ptype = eeprom.MAV_REAL32 if real else eeprom.MAV_INT32
    r = rng.random()
    if r < 0.04:
        return rng.choice(["GONE_PARAM", "gc_bt", "GC_BTX", "", "A" * 16]), ptype, 1.0
    if r < 0.08:   # the wrong type for the parameter
        return d.name, eeprom.MAV_INT32 if real else eeprom.MAV_REAL32, 1
    if r < 0.14:
        v = rng.choice([math.nan, math.inf, -math.inf, 3e38, -3e38, 1e-40]) if real else \
            rng.choice([-2 ** 31, 2 ** 31 - 1, d.max + 1, d.min - 1])
        return d.name, ptype, v
    if real:
        return d.name, ptype, T.f32(rng.choice([rng.uniform(d.min, d.max), d.min, d.max, d.default,
                                                 rng.uniform(d.min - 0.1, d.max + 0.1)]))
    return d.name, ptype, rng.choice([rng.randint(d.min, d.max), d.min, d.max, d.default])


@pytest.mark.parametrize("seed", range(12))
def test_random_images_of_the_python_writer_boot_the_same(lib, tmp_path, seed):
    rng = random.Random(seed)
    for n in range(25):
        records = [random_record(rng) for _ in range(rng.choice([0, 1, 3, 10, 40, 160]))]
        if rng.random() < 0.15:   # values that break a cross rule
            records += [("GATE_MIN", eeprom.MAV_REAL32, 0.9), ("GATE_MAX", eeprom.MAV_REAL32, 0.2)]
        if rng.random() < 0.15:
            records += [("CAM_GATE_2", eeprom.MAV_REAL32, 0.5), ("CAM_GATE_3", eeprom.MAV_REAL32, 0.5)]
        image = eeprom.encode(records, rng.choice([T.TABLE_VERSION, 0, 7]), rng.getrandbits(32))
        Loaded(lib, tmp_path, image).check(f"seed {seed} image {n}: {records}")


def test_an_image_the_store_saved_boots_the_same(lib, tmp_path):
    """The firmware's own writer: PARAM_SETs saved by the store, then a boot from that file."""
    path = tmp_path / "saved.bin"
    store = ParamStore(str(path))
    rng = random.Random(11)
    for d in rng.sample(T.PARAMS, 60):
        v = rng.uniform(d.min, d.max) if d.ptype == T.FLOAT else \
            rng.choice(sorted(d.options)) if d.options else rng.randint(d.min, d.max)
        store.set(d.name, v)
    assert store.save(0.0)
    boot = Loaded(lib, tmp_path, path.read_bytes())
    boot.check("saved image")
    assert sum(boot.c.saved) == sum(store.saved) > 30 and boot.c.faults == 0


SMALL = [("GC_BT", eeprom.MAV_REAL32, 0.625), ("GOV_ALGO", eeprom.MAV_INT32, 2), ("IN_MISS_S", eeprom.MAV_REAL32, 0.08), ("MAV_SYSID", eeprom.MAV_INT32, 5)]


def test_every_corruption_of_the_header_boots_on_defaults_with_the_python_fault(lib, tmp_path):
    good = eeprom.encode(SMALL, T.TABLE_VERSION, 4)
    bad = {
        "truncated": good[:10], "empty": b"", "header only": good[:20], "one byte short": good[:-1],
        "one byte long": good + b"\0", "magic": b"HGEF" + good[4:],
        "version": good[:4] + struct.pack("<H", 2) + good[6:],
        "record size": good[:14] + struct.pack("<H", 22) + good[16:],
        "count": good[:12] + struct.pack("<H", len(SMALL) + 1) + good[14:],
        "crc": good[:-4] + struct.pack("<I", (zlib.crc32(good[:-4]) + 1) & 0xFFFFFFFF),
    }
    for what, image in bad.items():
        boot = Loaded(lib, tmp_path, image)
        boot.check(what)
        assert boot.c.faults == FAULT_EEPROM_CORRUPT and boot.c.image_error in ERRORS and not any(boot.c.saved), what
    boot = Loaded(lib, tmp_path, good)
    boot.check("good")
    assert boot.c.faults == 0 and sum(boot.c.saved) == 4


def test_a_missing_and_an_unreadable_medium(lib, tmp_path):
    missing = Loaded(lib, tmp_path, None, NV_MISSING)
    missing.check("missing")
    assert missing.c.faults == FAULT_EEPROM_MISSING
    unreadable = Loaded(lib, tmp_path, None, NV_UNREADABLE)
    unreadable.check("unreadable")
    assert unreadable.c.faults == FAULT_EEPROM_CORRUPT


@pytest.mark.parametrize("recompute_crc", [False, True])
def test_every_single_bit_flip_of_a_small_image_is_refused_or_decoded_identically(lib, tmp_path, recompute_crc):
    good = eeprom.encode(SMALL, T.TABLE_VERSION, 4)
    outcomes = set()
    for bit in range(len(good) * 8):
        img = bytearray(good)
        img[bit // 8] ^= 1 << (bit % 8)
        if recompute_crc:
            img[-4:] = struct.pack("<I", zlib.crc32(bytes(img[:-4])) & 0xFFFFFFFF)
        boot = Loaded(lib, tmp_path, bytes(img))
        boot.check(f"bit {bit} flipped")
        outcomes.add((boot.c.faults, boot.c.image_error, sum(boot.c.saved)))
    # the flips reach every path: refused headers, dropped records, values taken
    if recompute_crc:
        assert {f for f, _e, _s in outcomes} >= {0, FAULT_EEPROM_CORRUPT, FAULT_EEPROM_INVALID}, outcomes
    else:
        assert outcomes == {(FAULT_EEPROM_CORRUPT, e, 0) for _f, e, _s in outcomes}, outcomes


def c_boot(lib, c: Params, period: float) -> bool:
    """boot.py's loop with the C fallback round: the configuration is built and validated by the
    Python mapping (the C application's job), each refusal handed to gfw_params_boot_revert.
    -> True when a configuration was accepted, False when C refused to boot."""
    tried = set()
    n = c_uint32()
    while True:
        try:
            governor_config(list(c.value), period)
            return True
        except ValueError as exc:
            field = exc.field if isinstance(exc, ConfigFieldError) else None
        rc = lib.gfw_params_boot_revert(ctypes.byref(c), None if field is None else field.encode(),
                                        field in tried, ctypes.byref(n))
        tried.add(field)
        if rc != 0:
            return False
        assert n.value > 0


@pytest.mark.parametrize("seed", range(6))
def test_values_the_law_refuses_at_the_boot_period_fall_back_as_boot_py_does(lib, tmp_path, seed):
    rng = random.Random(100 + seed)
    governor = [d for d in T.PARAMS if d.target == "governor"]
    booted = refused = 0
    for n in range(30):
        records = [("GC_TN", eeprom.MAV_REAL32, 0.1), ("GC_BT", eeprom.MAV_REAL32, 0.6),
                   ("OPEN_LIMIT", eeprom.MAV_REAL32, 0.9)] if n == 0 else []
        for d in rng.sample(governor, rng.choice([1, 3, 8, 20])):
            v = T.f32(rng.uniform(d.min, d.max)) if d.ptype == T.FLOAT else \
                rng.choice(sorted(d.options)) if d.options else rng.randint(d.min, d.max)
            records.append((d.name, eeprom.MAV_REAL32 if d.ptype == T.FLOAT else eeprom.MAV_INT32, v))
        period = rng.choice([0.02, 0.01, 0.005]) if n else 0.01
        boot = Loaded(lib, tmp_path, eeprom.encode(records, T.TABLE_VERSION, n))
        try:
            boot_config(boot.py, period)
            py_ok = True
        except ValueError:
            py_ok = False
        c_ok = c_boot(lib, boot.c, period)
        assert c_ok == py_ok, f"image {n} at T = {period}: C boots {c_ok}, Python {py_ok}: {records}"
        if py_ok:
            boot.check(f"image {n} at T = {period} after the fallback: {records}", fallback=True)
            booted += boot.c.faults == FAULT_EEPROM_INVALID
        refused += not py_ok
    assert booted >= 3, "no image exercised the fallback"


def test_one_fallback_round_reverts_what_boot_py_reverts_for_each_field(lib, tmp_path):
    """boot.py's choice, field by field (tables and the cam included), tried or not: the saved governor
    values other than their defaults that map to the field, else all of them (boot._saved_differing)."""
    from governor_fw.params import boot as B

    rng = random.Random(7)
    ruled = {name for names, _p, _m in T.CONSTRAINTS for name in names}    # no cross rule broken here
    governor = [d for d in T.PARAMS if d.target == "governor" and d.name not in ruled]
    fields = sorted({d.field.split(".")[0] for d in governor}) + [None, "no_such_field"]
    for n in range(6):
        records = []
        for d in rng.sample(governor, 25):
            v = d.default if rng.random() < 0.3 else T.f32(rng.uniform(d.min, d.max)) if d.ptype == T.FLOAT \
                else rng.choice(sorted(d.options)) if d.options else rng.randint(d.min, d.max)
            records.append((d.name, eeprom.MAV_REAL32 if d.ptype == T.FLOAT else eeprom.MAV_INT32, v))
        records += [("MAV_SYSID", eeprom.MAV_INT32, 7), ("AI_GATE_4MA", eeprom.MAV_REAL32, 0.25)]   # not the law's
        image = eeprom.encode(records, T.TABLE_VERSION, n)
        for field in fields:
            for tried in (False, True):
                boot = Loaded(lib, tmp_path, image)
                assert boot.c.faults == 0, records
                want = (B._saved_differing(boot.py, field) if field is not None and not tried else []) or \
                    B._saved_differing(boot.py, None)
                for i in want:
                    boot.py.revert(i)
                count = c_uint32()
                rc = lib.gfw_params_boot_revert(ctypes.byref(boot.c), None if field is None else field.encode(),
                                                tried, ctypes.byref(count))
                assert (rc, count.value) == (0, len(want)), (field, tried)
                boot.py.faults |= FAULT_EEPROM_INVALID
                boot.check(f"image {n}, field {field}, tried {tried}", fallback=True)


def test_the_fallback_refuses_the_period_and_defaults_it_cannot_revert(lib):
    p = Params()
    n = c_uint32(99)
    assert lib.gfw_params_defaults(ctypes.byref(p)) == 0
    assert lib.gfw_params_boot_revert(ctypes.byref(p), b"period", False, ctypes.byref(n)) < 0 and n.value == 0
    assert lib.gfw_params_boot_revert(ctypes.byref(p), b"acceleration_time", False, ctypes.byref(n)) < 0
    assert lib.gfw_params_boot_revert(ctypes.byref(p), None, True, None) < 0 and p.faults == 0
    assert lib.gfw_params_boot_revert(None, None, False, None) < 0


def test_null_pointers_are_not_dereferenced(lib):
    out = c_double()
    assert lib.gfw_params_defaults(None) < 0
    assert lib.gfw_params_load(None, NV_IMAGE, None, 0) < 0
    p = Params()
    assert lib.gfw_params_defaults(ctypes.byref(p)) == 0
    assert lib.gfw_params_load(ctypes.byref(p), NV_IMAGE, None, 100) == 0 and p.faults == FAULT_EEPROM_CORRUPT
    assert lib.gfw_param_find(None) == -1
    assert lib.gfw_crc32(None, 10) == 0
    assert not lib.gfw_param_check(0, 1.0, None)
    assert not lib.gfw_param_check(N, 1.0, ctypes.byref(out))
