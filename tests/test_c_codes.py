"""governor_fw/c/gfw_codes.h is generated from governor_fw/control/codes.py
(scripts/gen_c_codes.py): the checked-in header is up to date, and it compiles to codes.py's
numbers and name tables."""
from __future__ import annotations

import ctypes as C
import subprocess
import sys

from governor_fw.control import codes
from scripts import gen_c_codes
from tests.support.c_build import build_shared


def test_the_checked_in_header_is_what_the_generator_writes_from_codes_py():
    assert gen_c_codes.HEADER.read_text(encoding="utf-8") == gen_c_codes.render(), \
        "gfw_codes.h is out of date: run python scripts/gen_c_codes.py"
    res = subprocess.run([sys.executable, str(gen_c_codes.ROOT / "scripts" / "gen_c_codes.py"), "--check"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr


def test_the_header_compiles_to_codes_py_numbers_and_names(tmp_path):
    numbers = [n for n in codes.__all__ if isinstance(getattr(codes, n), int)]
    tables = [n for n in codes.__all__ if isinstance(getattr(codes, n), tuple)]
    src = tmp_path / "codes_shim.c"
    src.write_text('#include <stdint.h>\n#include "gfw_codes.h"\n'
                   "const int64_t gfw_test_numbers[] = {"
                   + ", ".join(f"(int64_t)GFW_{n}" for n in numbers) + "};\n"
                   + "".join(f"const char *const gfw_test_{n.lower()}[GFW_{n}_COUNT] = GFW_{n}_INIT;\n"
                             for n in tables))
    lib = build_shared(tmp_path, [str(src)], "codes")
    got = (C.c_int64 * len(numbers)).in_dll(lib, "gfw_test_numbers")
    assert dict(zip(numbers, got)) == {n: getattr(codes, n) for n in numbers}
    for n in tables:
        arr = (C.c_char_p * len(getattr(codes, n))).in_dll(lib, f"gfw_test_{n.lower()}")
        assert tuple(s.decode() for s in arr) == getattr(codes, n)
