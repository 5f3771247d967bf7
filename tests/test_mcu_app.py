"""The whole C firmware against the Python firmware's golden frames (tests/golden/app_vectors.py).

On the host: the replay runner (governor_fw/c/mcu/app_runner.c) linked with the firmware's shared
library (governor_fw/core_c/library.py, the suite's cached build) sends every frame the Python
firmware sent, and fails on one flipped bit of one expected frame, naming the tick, the
identifier and both payloads (``make test-mcu`` runs the same replay on both cores, and checks
that a corrupted copy fails there too).  The header is what the generator makes of the recording.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from governor_fw.core_c import library
from tests.golden import app_vectors as av

ROOT = Path(__file__).resolve().parents[1]
MCU_DIR = ROOT / "governor_fw" / "c" / "mcu"
ID_HB_IO = 0x702

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")


@pytest.mark.parametrize("build", av.BUILDS)
def test_header_is_what_the_generator_makes_of_the_recording(build):
    doc = av.read_recording(build=build)
    assert doc["format"] == av.FORMAT and doc.get("build", "double") == build
    assert av.header_path(build).read_text() == av.header_text(doc)
    # a recording worth replaying: every tick's SYNC and RPDOs, a start, a fault and a trip
    rx, rx_start, tx, tx_start = av.groups(doc)
    assert doc["ticks"] == 401 and len(tx_start) == doc["ticks"] + 3
    assert sum(1 for i, _ in tx if i == av.ID_SYNC) == doc["ticks"]


def test_generator_refuses_a_recording_that_lost_a_frame():
    doc = av.read_recording()
    frames = [f for f in doc["frames"] if not (f[0] == "tx" and f[1] == av.ID_SYNC and f[2] == "05000000")]
    with pytest.raises(ValueError, match="SYNC"):
        av.groups({**doc, "frames": frames})


def _flip_one_bit(tmp: Path, build: str, tick: int = 200) -> tuple[Path, int, bytes]:
    """A copy of the header whose expected RPDO1 of ``tick`` has one payload bit flipped."""
    doc, data = av.flip_bit(av.read_recording(build=build), tick)
    out = tmp / av.header_path(build).name
    out.write_text(av.header_text(doc))
    return out, tick, data


def _host_runner(tmp: Path, header: Path, build: str) -> Path:
    """The replay runner on the host, linked with the firmware's library of ``build``."""
    lib = library.build(c_build=build)
    exe = tmp / "app_runner"
    subprocess.run(["cc", "-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror",
                    "-Wdouble-promotion", "-Wfloat-conversion", *library.build_flags(build),
                    f"-I{ROOT / 'governor_fw' / 'c'}", f"-I{MCU_DIR}", f"-I{header.parent}",
                    f'-DGA_HEADER="{header.name}"', f'-DGA_BUILD="{build}"',
                    str(MCU_DIR / "app_runner.c"), str(MCU_DIR / "host_platform.c"), str(lib),
                    f"-Wl,-rpath,{lib.parent}", "-o", str(exe)], check=True, capture_output=True, text=True)
    return exe


@needs_cc
@pytest.mark.parametrize("build", av.BUILDS)
def test_whole_firmware_sends_the_recorded_frames_on_the_host(tmp_path, build):
    """double: the frames the Python firmware sent; float32: the frames the float32 build sent in its
    own closed-loop recording (the same replay on the target must give them too)."""
    res = subprocess.run([str(_host_runner(tmp_path, av.header_path(build), build))], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.strip().splitlines()[-1] == f"PASS app/{build} 401 ticks, 1286 frames sent as recorded"


@needs_cc
@pytest.mark.parametrize("build", av.BUILDS)
def test_one_flipped_bit_of_one_expected_frame_fails_on_the_host(tmp_path, build):
    header, tick, data = _flip_one_bit(tmp_path, build)
    res = subprocess.run([str(_host_runner(tmp_path, header, build))], capture_output=True, text=True, timeout=60)
    assert res.returncode == 1, res.stdout
    first = res.stdout.splitlines()[0]
    assert first.startswith(f"FAIL tick {tick}: id 0x202 expected 0x202 [{data.hex()}], firmware sent 0x202 [")
    assert re.search(r"firmware sent 0x202 \[[0-9a-f]{12}\]$", first)


@pytest.mark.e2e
@pytest.mark.parametrize("build", av.BUILDS)
def test_the_recording_is_what_the_bench_records_today(build):
    """``make golden`` again gives the checked-in frames: the lockstep run is repeatable bit for bit
    and the Python firmware still sends what the target replay expects (a behaviour change shows
    here first; re-record with ``make golden`` when it is meant). All but the I/O node's heartbeats:
    the node sends them on its wall clock, so how many fall in a run depends on its speed."""
    doc = av.record(build=build)
    old = av.read_recording(build=build)

    def tick_bound(d):
        return [f for f in d["frames"] if not (f[0] == "rx" and f[1] == ID_HB_IO)]

    assert doc["image"] == old["image"]
    assert doc["ticks"] == old["ticks"]
    assert tick_bound(doc) == tick_bound(old)


def test_bench_counts_what_the_linker_kept_per_module(tmp_path):
    """benchmarks/bench_mcu.py's per-module flash and RAM: the sections of the memory map (after the
    discarded ones), one-line and two-line entries, objects and archive members."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_mcu", ROOT / "benchmarks" / "bench_mcu.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    m = tmp_path / "app.map"
    m.write_text("\n".join([
        "Discarded input sections",
        " .text.gone     0x00000000       0x40 /b/gfw_law.o",
        "Linker script and memory map",
        " .text.gfw_law_tick",
        "                0x00000100      0x1a0 /b/gfw_law.o",
        " .rodata.tbl    0x000002a0       0x20 /b/gfw_law.o",
        " .text          0x000002c0       0x30 /usr/lib/gcc/arm-none-eabi/12/libgcc.a(_arm_addsubdf3.o)",
        " .bss.ga_app    0x20000000     0x4340 /b/app_runner.o",
        " .data.x        0x20004340        0x8 /b/app_runner.o",
        " *(.text*)",
    ]) + "\n")
    mods = bench.linked_per_module(m)
    assert mods["gfw_law"] == {"flash": 0x1a0 + 0x20, "data": 0, "bss": 0}
    assert mods["libgcc.a"] == {"flash": 0x30, "data": 0, "bss": 0}
    assert mods["app_runner"] == {"flash": 0, "data": 8, "bss": 0x4340}
