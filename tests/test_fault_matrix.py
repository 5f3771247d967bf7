"""docs/FAULTS.md, the fault matrix, checked against the code and the tests: every firmware
fault bit has a row, every row names at least one test, every test named exists (a function
of that name in that file), and the tests of a firmware-bit row mention that bit."""
from __future__ import annotations

import ast
import re
from pathlib import Path

from governor_fw.hal import faults as F

ROOT = Path(__file__).resolve().parents[1]
MATRIX = ROOT / "docs" / "FAULTS.md"


def _rows() -> list[tuple[str, str, str, list[str]]]:
    rows = []
    for line in MATRIX.read_text(encoding="utf-8").splitlines():
        if not line.startswith("| ") or line.startswith("| fault ") or line.startswith("|---"):
            continue
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        assert len(cells) == 4, line
        tests = [t.strip() for t in cells[3].split(",") if t.strip()]
        rows.append((cells[0], cells[1], cells[2], tests))
    return rows


def _functions(path: Path) -> dict[str, str]:
    """The source text of each top-level function, as ast.get_source_segment gives it (which
    splits the whole file again for each function: seconds on the long test files)."""
    src = path.read_text(encoding="utf-8")
    lines = [line.encode() for line in src.splitlines(keepends=True)]

    def segment(n: ast.FunctionDef) -> str:    # offsets in UTF-8 bytes, as the ast gives them
        text = b"".join(lines[n.lineno - 1:n.end_lineno])
        cut = len(text) - len(lines[n.end_lineno - 1]) + n.end_col_offset
        return text[n.col_offset:cut].decode()

    return {n.name: segment(n) for n in ast.parse(src).body if isinstance(n, ast.FunctionDef)}


def test_every_firmware_fault_bit_has_a_row_with_detection_reaction_and_a_test():
    rows = _rows()
    named = {re.fullmatch(r"`(\w+)`", r[0]).group(1) for r in rows if re.fullmatch(r"`(\w+)`", r[0])}
    assert set(F.NAMES.values()) <= named, set(F.NAMES.values()) - named
    for fault, detection, reaction, tests in rows:
        assert detection and reaction and tests, fault


def test_every_test_in_the_matrix_exists_and_checks_its_bit():
    cache: dict[Path, dict[str, str]] = {}
    bits = {name: bit for bit, name in F.NAMES.items()}
    consts = {getattr(F, c): c for c in dir(F) if c.isupper() and isinstance(getattr(F, c), int)}
    n = 0
    for fault, _d, _r, tests in _rows():
        m = re.fullmatch(r"`(\w+)`", fault)
        for ref in tests:
            file, _, func = ref.partition("::")
            path = ROOT / file
            assert path.is_file() and func, f"{fault}: {ref}: no such test file"
            funcs = cache.setdefault(path, _functions(path))
            assert func in funcs, f"{fault}: {ref}: no such test"
            n += 1
        if m and m.group(1) in bits:
            const = consts[bits[m.group(1)]]
            assert any(const in cache[ROOT / t.partition("::")[0]][t.partition("::")[2]] or m.group(1) in
                       cache[ROOT / t.partition("::")[0]][t.partition("::")[2]] for t in tests), \
                f"{fault}: none of its tests mentions F.{const}"
    assert n >= 60
