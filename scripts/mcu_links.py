#!/usr/bin/env python3
"""Which floating-point runtime helpers the float32 build of the C firmware needs on a Cortex-M4F.

    scripts/mcu_links.py [--out DIR]

Compiles every governor_fw/c/*.c and governor_fw/c/gen/*.c with the float32 build's flags for the
Cortex-M4F (single-precision FPU; ``M4F_FLOAT32_FLAGS``) into objects, then lists with
``arm-none-eabi-nm -u`` the soft-double helpers (``__aeabi_d*``) each object references: the float
build must reference none (issue 12). Exit 1 naming each object and helper when one does, 2 when the
cross compiler is missing (``make mcu-sysdeps`` installs it) or a file does not compile.

The flags, the sources and the helper pattern are ``make test-mcu``'s (``scripts/mcu.py``: the M4F
core's flags, CFLAGS and the float32 row's defines of APP_BUILDS), so this quick per-object check
(``tests/test_mcu_links.py``) and the image check there judge the same build.
``build_float32_m4f(out)`` gives the objects, ``double_helpers(objects)`` the helpers per object
(empty: the build is clean).
"""
from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import mcu  # noqa: E402  (the target builds' flags, sources and helper patterns: one home)

C_DIR = mcu.CDIR
CC = "arm-none-eabi-gcc"
NM = "arm-none-eabi-nm"
# make test-mcu's flags for the whole firmware's float32 build on the Cortex-M4F
M4F_FLOAT32_FLAGS = (*mcu.CORES["m4f"]["cflags"], *mcu.CFLAGS, *mcu.APP_BUILDS["float32"]["defs"])


class LinkCheckError(RuntimeError):
    """No cross compiler, or a source that does not compile (the compiler's message)."""


def sources() -> list[Path]:
    """Every C file of the firmware: the rooms, the kernels, the generated codec."""
    return list(mcu.APP_SOURCES)


def build_float32_m4f(out: Path, files: list[Path] | None = None) -> list[Path]:
    """Compile ``files`` (default: every source) for the Cortex-M4F float32 build into ``out``; the
    object paths. LinkCheckError when the compiler is missing or a file does not compile."""
    if shutil.which(CC) is None:
        raise LinkCheckError(f"{CC} not found (make mcu-sysdeps installs gcc-arm-none-eabi)")
    out.mkdir(parents=True, exist_ok=True)
    objects = []
    for src in files if files is not None else sources():
        obj = out / f"{src.stem}.o"
        res = subprocess.run([CC, *M4F_FLOAT32_FLAGS, f"-I{C_DIR}", "-c", str(src), "-o", str(obj)],
                             capture_output=True, text=True)
        if res.returncode != 0:
            raise LinkCheckError(f"{src.name} does not compile for the M4F float32 build:\n{res.stderr}")
        objects.append(obj)
    return objects


def double_helpers(objects: list[Path]) -> dict[str, list[str]]:
    """{object name: the soft-double helpers it references (sorted; mcu.DOUBLE_HELPER)} for each
    object that references one; {} when none does."""
    if shutil.which(NM) is None:
        raise LinkCheckError(f"{NM} not found (make mcu-sysdeps installs binutils-arm-none-eabi)")
    found = {}
    for obj in objects:
        names = sorted(n for n in mcu.undefined_symbols(obj) if mcu.DOUBLE_HELPER.search(n))
        if names:
            found[Path(obj).name] = names
    return found


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="where the objects go (default: a temporary directory)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        try:
            objects = build_float32_m4f(args.out or Path(tmp))
            found = double_helpers(objects)
        except LinkCheckError as exc:
            print(f"mcu_links: {exc}", file=sys.stderr)
            return 2
    if found:
        for name, helpers in found.items():
            print(f"FAIL {name}: {', '.join(helpers)}")
        return 1
    print(f"M4F float32 build: {len(objects)} objects, no __aeabi_d* helper referenced")
    return 0


if __name__ == "__main__":
    sys.exit(main())
