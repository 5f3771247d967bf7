"""The SocketCAN host build of the C firmware (`governor-fw-c`, governor_fw/c/host/) without a CAN
bus: its build flags (those of tests/support/c_build.py), its command line through the program
itself (options, bad values, bus specs, a bus that cannot be opened: exit 2, nothing run), the
EEPROM file HAL (gfw_nv_file: missing, unreadable and oversized files, the atomic replace, the bad
image kept aside as store.py does), the boot messages of a missing / corrupt / unreadable / good
image through the program, and the names of the fault bits in its exit report. The closed loop on a
kernel bus: tests/test_loop_socketcan.py (make test-vcan)."""
from __future__ import annotations

import ctypes as C
import errno
import re
import subprocess
from pathlib import Path

import pytest

from governor_fw.control import codes
from governor_fw.hal import faults as F
from governor_fw.params import ParamStore, FAULT_EEPROM_CORRUPT, FAULT_EEPROM_MISSING
from tests.support.c_build import C_DIR, CFLAGS, STRICT_WARNINGS, build_shared
from tests.support.c_host import ROOT, governor_fw_c

HOST = C_DIR / "host"
NV_IMAGE, NV_MISSING, NV_UNREADABLE = 0, 1, 2


# -- build ---------------------------------------------------------------------------------------
def test_make_builds_with_the_flags_of_the_c_check():
    """`make governor-fw-c` compiles every room with the flags bit-exactness needs and the strict
    warnings every file of governor_fw/c/ builds clean under (one list each: c_build.py's)."""
    text = (ROOT / "Makefile").read_text(encoding="utf-8")
    flags = re.search(r"^C_HOST_CFLAGS\s*:=\s*((?:.*\\\n)*.*)$", text, re.M).group(1).replace("\\\n", " ").split()
    wanted = [f for f in CFLAGS if f not in ("-shared", "-fPIC")] + ["-Wextra", *STRICT_WARNINGS]
    assert sorted(set(flags)) == sorted(set(wanted))


# -- the fault names of the exit report ----------------------------------------------------------------
@pytest.fixture(scope="module")
def report_lib(tmp_path_factory):
    lib = build_shared(tmp_path_factory.mktemp("report"), [str(HOST / "gfw_host_report.c")], "gfw_host_report",
                       extra=STRICT_WARNINGS)
    lib.gfw_fault_bit_name.restype = C.c_char_p
    lib.gfw_fault_bit_name.argtypes = (C.c_uint32, C.c_uint32)
    lib.gfw_fault_describe.restype = C.c_size_t
    lib.gfw_fault_describe.argtypes = (C.c_uint32, C.c_uint32, C.c_char_p, C.c_size_t)
    return lib


def test_fault_names_are_the_pythons(report_lib):
    for word, table in ((0, F.NAMES), (1, {b: n.lower() for b, n in codes.FAULT_NAMES.items()})):
        for bit in range(32):
            assert report_lib.gfw_fault_bit_name(word, 1 << bit).decode() == table.get(1 << bit, ""), (word, bit)
    buf = C.create_string_buffer(512)
    mask = F.PLANT_LOST | F.PARAMS_FAULT | F.INPUT_MISSING
    assert report_lib.gfw_fault_describe(0, mask, buf, 512) == len(F.describe(mask))
    assert buf.value.decode() == F.describe(mask)
    small = C.create_string_buffer(20)      # too small: what fits, whole names only, and the length needed
    assert report_lib.gfw_fault_describe(0, mask, small, 20) == len(F.describe(mask))
    assert small.value.decode() == "input_missing"


# -- the EEPROM file HAL -----------------------------------------------------------------------------
class NvFile(C.Structure):
    _fields_ = [("path", C.c_char * 4096), ("tmp", C.c_char * 4096), ("bad", C.c_char * 4096),
                ("last_errno", C.c_int), ("last_step", C.c_char_p), ("writes", C.c_uint32),
                ("write_errors", C.c_uint32)]


@pytest.fixture(scope="module")
def nv_lib(tmp_path_factory):
    lib = build_shared(tmp_path_factory.mktemp("nv"), [str(HOST / "gfw_nv_file.c")], "gfw_nv_file",
                       extra=STRICT_WARNINGS)
    lib.gfw_nv_file_init.argtypes = (C.POINTER(NvFile), C.c_char_p)
    lib.gfw_nv_file_read.argtypes = (C.c_void_p, C.POINTER(C.c_uint8), C.c_uint32, C.POINTER(C.c_uint32))
    lib.gfw_nv_file_read.restype = C.c_int
    lib.gfw_nv_file_write.argtypes = (C.c_void_p, C.POINTER(C.c_uint8), C.c_uint32, C.c_bool)
    lib.gfw_nv_file_write.restype = C.c_bool
    return lib


def _nv(lib, path) -> NvFile:
    nv = NvFile()
    assert lib.gfw_nv_file_init(C.byref(nv), str(path).encode()) == 0
    return nv


def _read(lib, nv, cap=4096):
    buf = (C.c_uint8 * max(cap, 1))()
    n = C.c_uint32(99)
    status = lib.gfw_nv_file_read(C.byref(nv), buf, cap, C.byref(n))
    return status, bytes(buf[:n.value])


def _write(lib, nv, data: bytes, move_bad=False) -> bool:
    buf = (C.c_uint8 * max(len(data), 1)).from_buffer_copy(data.ljust(1, b"\0"))
    return lib.gfw_nv_file_write(C.byref(nv), buf, len(data), move_bad)


def test_nv_read_tells_the_cases_apart_as_the_python_store(nv_lib, tmp_path):
    """missing (first boot) / unreadable (a directory; a file larger than the buffer) / an image;
    the Python store reads the same files as missing / corrupt-unreadable / an image."""
    missing = tmp_path / "none.bin"
    assert _read(nv_lib, _nv(nv_lib, missing)) == (NV_MISSING, b"")
    assert ParamStore.boot(str(missing)).faults == FAULT_EEPROM_MISSING
    folder = tmp_path / "adir"
    folder.mkdir()
    nv = _nv(nv_lib, folder)
    assert _read(nv_lib, nv) == (NV_UNREADABLE, b"") and nv.last_errno == errno.EISDIR
    assert ParamStore.boot(str(folder)).faults == FAULT_EEPROM_CORRUPT
    image = ParamStore(None).image()
    good = tmp_path / "good.bin"
    good.write_bytes(image)
    assert _read(nv_lib, _nv(nv_lib, good)) == (NV_IMAGE, image)
    assert _read(nv_lib, _nv(nv_lib, good), cap=len(image)) == (NV_IMAGE, image)      # exactly the buffer
    nv = _nv(nv_lib, good)
    assert _read(nv_lib, nv, cap=len(image) - 1) == (NV_UNREADABLE, b"") and nv.last_errno == errno.EFBIG
    empty = tmp_path / "empty.bin"
    empty.write_bytes(b"")
    assert _read(nv_lib, _nv(nv_lib, empty)) == (NV_IMAGE, b"")      # an empty image: the C decodes it (truncated)


def test_nv_write_is_atomic_and_keeps_the_bad_image_aside(nv_lib, tmp_path):
    """write_atomic: the new image replaces the old through <path>.tmp (none left behind); with
    move_bad the old one goes to <path>.bad first, as ParamStore.save does; a failed write leaves
    the old image as it was and says why."""
    path = tmp_path / "ee.bin"
    nv = _nv(nv_lib, path)
    assert _write(nv_lib, nv, b"first image")
    assert path.read_bytes() == b"first image" and not (tmp_path / "ee.bin.tmp").exists()
    assert _write(nv_lib, nv, b"second", move_bad=True)
    assert path.read_bytes() == b"second" and (tmp_path / "ee.bin.bad").read_bytes() == b"first image"
    assert nv.writes == 2 and nv.write_errors == 0
    gone = _nv(nv_lib, tmp_path / "gone.bin")       # nothing to move aside: the save fails, as store.py's
    assert not _write(nv_lib, gone, b"x", move_bad=True)
    assert gone.last_errno == errno.ENOENT and not (tmp_path / "gone.bin").exists()
    nowhere = _nv(nv_lib, tmp_path / "no" / "such" / "dir" / "ee.bin")
    assert not _write(nv_lib, nowhere, b"x") and nowhere.last_errno == errno.ENOENT
    assert nowhere.last_step == b"open" and nowhere.write_errors == 1
    assert path.read_bytes() == b"second"


# -- the program's command line ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def program():
    return governor_fw_c()


def _run(program, *args, timeout=60):
    return subprocess.run([str(program), *map(str, args)], capture_output=True, text=True, timeout=timeout)


def test_help_and_version(program):
    from hil.cli import version
    done = _run(program, "--help")
    assert done.returncode == 0 and "--eeprom FILE" in done.stdout
    assert "exit status: 0 the run ended" in done.stdout and "2 bad input" in done.stdout
    done = _run(program, "--version")
    assert done.returncode == 0 and done.stdout.strip() == f"governor-fw-c {version()}"


@pytest.mark.parametrize("args, said", [
    (["--frobnicate"], "error: unrecognized arguments: --frobnicate"),
    (["extra"], "error: unrecognized arguments: extra"),
    (["--period", "0"], "error: argument --period: must be a finite number > 0, got '0'"),
    (["--period=abc"], "error: argument --period: must be a finite number > 0, got 'abc'"),
    (["--period", "inf"], "error: argument --period: must be a finite number > 0, got 'inf'"),
    (["--speedup", "-1"], "error: argument --speedup: must be a finite number >= 0, got '-1'"),
    (["--boot-wait", "nan"], "error: argument --boot-wait: must be a finite number >= 0, got 'nan'"),
    (["--ticks", "-3"], "error: argument --ticks: must be a whole number >= 0, got '-3'"),
    (["--ticks", "1.5"], "error: argument --ticks: must be a whole number >= 0, got '1.5'"),
    (["--ticks", "5", "--duration", "1"], "error: argument --duration: not allowed with argument --ticks"),
    (["--mode", "fast"], "error: argument --mode: invalid choice: 'fast' (choose from 'lockstep', 'realtime')"),
    (["--watchdog"], "error: argument --watchdog: expected one argument"),
    (["--cpu", "1"], "error: --rt-priority / --cpu: realtime only"),
    (["--trace", "fw.csv"], "error: argument --trace: not in the C build: the C build writes no firmware trace"),
    (["--params", "x.parm"], "error: argument --params: not in the C build: the C build boots from the EEPROM"),
    (["--mavlink", "none"], "error: argument --mavlink: not in the C build: the C build has no MAVLink link"),
    (["--bus", "udp_multicast"], "--bus 'udp_multicast': the C build opens SocketCAN only"),
    (["--bus", "pcan:PCAN_USBBUS1"], "--bus 'pcan:PCAN_USBBUS1': the C build opens SocketCAN only"),
    (["--bus", "socketcan"], "--bus 'socketcan': expected socketcan:IFACE"),
    (["--bus", "socketcan:vcan0,bitrate=500000"], "the C build takes no bus options"),
    (["--bus", "socketcan:a_very_long_interface_name"], "not an interface name (at most 15 characters"),
    (["--bus", ""], "--bus: empty bus spec"),
])
def test_bad_options_are_named_exit_2(program, args, said):
    done = _run(program, *args)
    assert done.returncode == 2 and said in done.stderr, done.stderr
    assert "ticks, faults" not in done.stderr      # nothing ran


def test_a_bus_that_cannot_be_opened_is_one_line_exit_2(program, tmp_path):
    """No CAN in this kernel (AF_CAN refused), or no such interface: what to do, exit 2."""
    done = _run(program, "--bus", "socketcan:nosuchcan0", "--boot-wait", "0", "--ticks", "1")
    assert done.returncode == 2, done.stderr
    line = done.stderr.strip().splitlines()[-1]
    assert line.startswith("governor-fw-c: --bus 'socketcan:nosuchcan0': cannot open nosuchcan0: ")
    assert "this kernel has no SocketCAN (AF_CAN)" in line or "there is no interface nosuchcan0" in line


def _boot(program, eeprom):
    """The program up to its bus (which cannot be opened here): the EEPROM part of its boot."""
    done = _run(program, "--bus", "socketcan:nosuchcan0", "--eeprom", eeprom, "--boot-wait", "0", "--ticks", "1")
    assert done.returncode == 2 and "cannot open nosuchcan0" in done.stderr, done.stderr
    return done.stderr


def test_boot_messages_of_each_eeprom_case(program, tmp_path):
    """What the Python store queues as STATUSTEXT at boot, said on stderr (the C build has no
    MAVLink): missing (first boot), corrupt (booted on defaults, PARAMS_FAULT latched), unreadable,
    a good image (its values loaded), dropped records; the file itself is never touched at boot."""
    missing = tmp_path / "none.bin"
    assert f"EEPROM {missing} missing (first boot): defaults" in _boot(program, missing)
    assert not missing.exists()
    good = tmp_path / "good.bin"
    store = ParamStore(str(good))
    assert store.set("GC_BT", 0.6)[0] and store.set("CTRL_MODE", 2)[0] and store.save()
    said = _boot(program, good)
    assert f"EEPROM {good}: 2 saved values loaded" in said and "PARAMS_FAULT" not in said
    corrupt = tmp_path / "corrupt.bin"
    image = bytearray(good.read_bytes())
    image[20] ^= 0x01
    corrupt.write_bytes(bytes(image))
    said = _boot(program, corrupt)
    assert f"EEPROM {corrupt} corrupt (CRC mismatch): booted on defaults" in said
    assert "PARAMS_FAULT raised (latched until a fault reset)" in said
    assert corrupt.read_bytes() == bytes(image) and not Path(f"{corrupt}.bad").exists()
    folder = tmp_path / "adir"
    folder.mkdir()
    said = _boot(program, folder)
    assert f"EEPROM {folder} unreadable (read: Is a directory): defaults" in said and "PARAMS_FAULT raised" in said
    unknown = tmp_path / "unknown.bin"
    from governor_fw.params import eeprom
    unknown.write_bytes(eeprom.encode([("GC_BT", eeprom.MAV_REAL32, 0.6), ("NO_SUCH_PARAM", eeprom.MAV_REAL32, 1.0)],
                                      1, 3))
    said = _boot(program, unknown)
    assert "1 record(s) dropped" in said and "1 saved values loaded" in said and "PARAMS_FAULT raised" in said
    py = ParamStore.boot(str(unknown))
    assert py.faults != 0 and sum(py.saved) == 1


# -- the EEPROM file under the application: the boot of the Python store, bit for bit -----------------
@pytest.fixture(scope="module")
def app_lib(tmp_path_factory):
    from governor_fw.core_c import library
    out = tmp_path_factory.mktemp("app_nv")
    built = build_shared(out, [str(p) for p in library.sources()] + [str(HOST / "gfw_nv_file.c")], "gfw_app_nv",
                         extra=STRICT_WARNINGS)
    lib, size = library.load(Path(built._name))   # (a coverage build lands elsewhere: c_build.output_dir)
    lib.size = size
    lib.gfw_app_control_task.argtypes = (C.c_void_p, C.c_int64)
    lib.gfw_app_control_task.restype = None
    lib.gfw_nv_file_init.argtypes = (C.POINTER(NvFile), C.c_char_p)
    return lib


def _c_store(lib, path):
    """(params, app): gfw_app_load_params through the EEPROM file HAL (on the store as constructed,
    as the program does), then gfw_app_init and the first control tasks on a HAL of stand-ins."""
    from governor_fw.core_c import records as R
    from tests.support.c_hal import PythonHal
    nv = NvFile()
    assert lib.gfw_nv_file_init(C.byref(nv), str(path).encode()) == 0
    board = PythonHal()
    board.hal.ctx = C.cast(C.pointer(nv), C.c_void_p)
    board.hal.nv_read = R.NV_READ(("gfw_nv_file_read", lib))
    board.hal.nv_write = R.NV_WRITE(("gfw_nv_file_write", lib))
    params = R.Params()
    assert lib.gfw_params_defaults(C.byref(params)) == 0
    buf = (C.c_uint8 * 8192)()
    assert lib.gfw_app_load_params(C.byref(params), C.byref(board.hal), buf, len(buf)) == 0
    app = (C.c_uint8 * lib.size)()
    cfg = R.AppCfg(period=0.02, mode=0, plant_timeout=5.0, heartbeat_period=0.1, watchdog_timeout=0.5, boot_wait=0.0)
    err = R.AppError()
    assert lib.gfw_app_init(app, C.byref(cfg), C.byref(board.hal), C.byref(params), C.byref(err)) == 0, err.part
    faults = []
    for k in range(5):
        lib.gfw_app_control_task(app, k)
        faults.append(lib.gfw_app_snapshot(app).contents.faults)
    return params, faults, (nv, board, app)


def _images(tmp_path):
    """Every case of store.py load, as files."""
    from governor_fw.params import eeprom
    from governor_fw.params.table import TABLE_VERSION
    saved = ParamStore(str(tmp_path / "saved.bin"))
    for name, v in (("GC_BT", 0.6), ("CTRL_MODE", 2), ("GATE_MIN", 0.05), ("PSP_RAMP", 0.0123456789)):
        assert saved.set(name, v)[0]
    assert saved.save()
    good = (tmp_path / "saved.bin").read_bytes()
    flipped = bytearray(good)
    flipped[40] ^= 0x04
    rec = lambda *r: eeprom.encode(list(r), TABLE_VERSION, 7)   # noqa: E731
    folder = tmp_path / "a_directory"
    folder.mkdir()
    cases = {"missing": None, "good": good, "crc": bytes(flipped), "truncated": good[:10],
             "magic": b"XXEE" + good[4:], "unknown record": rec(("GC_BT", eeprom.MAV_REAL32, 0.7),
                                                               ("NOT_A_PARAM", eeprom.MAV_REAL32, 1.0)),
             "wrong type": rec(("GC_BT", eeprom.MAV_INT32, 1)), "out of range": rec(("GC_BT", eeprom.MAV_REAL32, 1e9)),
             "cross rule": rec(("GATE_MIN", eeprom.MAV_REAL32, 0.9), ("GATE_MAX", eeprom.MAV_REAL32, 0.5)),
             "directory": folder}
    out = {}
    for name, data in cases.items():
        path = tmp_path / f"{name.replace(' ', '_')}.bin"
        if isinstance(data, Path):
            path = data
        elif data is not None:
            path.write_bytes(data)
        out[name] = path
    return out


def test_the_eeprom_file_boots_the_c_store_as_the_python_store(app_lib, tmp_path):
    """The same file read by the C build (the file HAL, gfw_app_load_params) and by the Python store
    (ParamStore.boot): every value bit for bit, the saved flags, the fault bits; and the fault word
    of the C application's first control tasks carries PARAMS_FAULT exactly when the Python store
    reports one (FAULT_REPORTED: corrupt, unreadable, invalid; not a first boot), latched over the
    ticks; the file itself is never written at boot."""
    import struct
    from governor_fw.params import FAULT_REPORTED
    from governor_fw.params.table import PARAMS
    said = {}
    for name, path in _images(tmp_path).items():
        before = path.read_bytes() if path.is_file() else None
        py = ParamStore.boot(str(path))
        c, faults, _keep = _c_store(app_lib, path)
        assert c.faults == py.faults, (name, c.faults, py.faults)
        for i, d in enumerate(PARAMS):
            assert struct.pack("<d", c.value[i]) == struct.pack("<d", float(py.values[i])), (name, d.name)
            assert bool(c.saved[i]) == bool(py.saved[i]), (name, d.name)
        said[name] = reported = bool(py.faults & FAULT_REPORTED)
        assert [bool(f & F.PARAMS_FAULT) for f in faults] == [reported] * 5, (name, faults)
        assert (path.read_bytes() if path.is_file() else None) == before, name
    assert [n for n, r in said.items() if not r] == ["missing", "good"]   # every other case reports
