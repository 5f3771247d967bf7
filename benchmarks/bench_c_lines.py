"""Code lines of the C firmware per room against the Python module(s) each room mirrors.

The rooms and what they mirror are PORTING.md's table (scripts/c_porting.py: the first comment of
each header). Code lines: neither blank nor comment only; Python also without docstrings. A
module two rooms mirror in part (adaptive.py: gfw_adaptive and gfw_bilinear) counts in both rows
and once in the total. Not a speed figure: the size of the port beside its reference.

Run: .venv/bin/python benchmarks/bench_c_lines.py
"""
from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from scripts import c_porting as P  # noqa: E402


def main() -> int:
    rooms = P.rooms()
    print("C code lines per room (.h + .c) against the Python module(s) it mirrors")
    print(f"  {'room':<22s} {'C .h + .c':>13s} {'C':>6s} {'Python':>7s} {'C / Py':>7s}  mirrors")
    c_total, py_seen = 0, {}
    for r in rooms:
        parts = [P.c_code_lines(f) for f in r.files]
        c = sum(parts)
        c_total += c
        py = 0
        for m in r.mirrors:
            py_seen.setdefault(m, P.python_code_lines(ROOT / m))
            py += py_seen[m]
        split = " + ".join(str(n) for n in parts)
        ratio = f"{c / py:7.2f}" if py else "      -"
        names = ", ".join(m.removeprefix("governor_fw/") for m in r.mirrors) or "C only"
        print(f"  {r.stem:<22s} {split:>13s} {c:6d} {py or '-':>7} {ratio}  {names}")
    py_total = sum(py_seen.values())
    c_mirroring = sum(sum(P.c_code_lines(f) for f in r.files) for r in rooms if r.mirrors)
    print(f"  {'total':<22s} {'':>13s} {c_total:6d} {py_total:7d}   (C of the rooms that mirror a module: "
          f"{c_mirroring}, {c_mirroring / py_total:.2f} x the Python)")
    fw = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "governor_fw").rglob("*.py")
                if p.name != "__init__.py" and "core_c" not in p.parts)
    unported = [m for m in fw if m not in py_seen]
    print(f"  Python modules of governor_fw/ no C file mirrors ({len(unported)}): "
          + ", ".join(m.removeprefix("governor_fw/") for m in unported))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
