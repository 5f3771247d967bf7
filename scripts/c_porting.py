#!/usr/bin/env python3
"""The generated tables of governor_fw/c/PORTING.md: which Python module each C file mirrors, and
the memory of every record (sizeof on x86-64 and on the Cortex-M4F).

    scripts/c_porting.py            rewrite the tables in PORTING.md
    scripts/c_porting.py --check    exit 1 when a table is out of date (tests/test_c_porting.py)

Mirrors: a room is a file stem of governor_fw/c/ (and gen/): its header and its .c. The Python
modules are the ``governor_fw/...py`` paths that follow the word "mirrors" in the first comment
of the header (or, when the header says none, of the .c), up to the end of that clause (a colon
or a full stop outside parentheses, or the parenthesis that "mirrors" stands in). A room whose
comments name none has no Python counterpart (C only); the generated frame codec is the one
named exception (GENERATED: its comment is cantools').

Memory: every ``typedef struct/union { } name_t`` and every ``struct name`` of the headers, sizeof
in bytes, by a translation unit that includes every header and puts the sizes into an array,
compiled to assembly (``-S``) with the host compiler and with arm-none-eabi-gcc for the Cortex-M4F
(scripts/mcu.py's flags); the array's ``.long`` / ``.word`` values are the sizes. Nothing runs.
The M4F column needs ``make mcu-sysdeps``.

The line counts (code lines of each C room against those of the Python modules it mirrors) are
``make bench``'s figure (benchmarks/bench_c_lines.py), from the same table.
"""
from __future__ import annotations

import argparse
import ast
import io
import re
import shutil
import subprocess
import sys
import tempfile
import tokenize
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
C_DIR = ROOT / "governor_fw" / "c"
PORTING = C_DIR / "PORTING.md"
M4F_FLAGS = ("-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard")   # scripts/mcu.py CORES
SIZE_FLAGS = ("-std=c99", "-O2", "-ffp-contract=off")
# the generated codec's first comment is cantools' licence: its Python twin is named here
GENERATED = {"gen/governor_can": (("governor_fw/hal/codec.py",),
                                  "generated from configs/governor.dbc by cantools (`make cgen`); "
                                  "the Python decodes with the same database")}
PY_PATH = re.compile(r"governor_fw/[\w/]+\.py")


@dataclass(frozen=True)
class Room:
    stem: str                      # "gfw_law", "gen/governor_can"
    files: tuple[Path, ...]        # the header first, then the .c
    mirrors: tuple[str, ...]       # repository paths of the Python modules, () = C only
    note: str = ""

    @property
    def names(self) -> str:
        return ", ".join(f"`{f.relative_to(C_DIR).as_posix()}`" for f in self.files)


# -- reading C ------------------------------------------------------------------------------------

def first_comment(text: str) -> str:
    """The first /* */ comment of a C file, its leading `*` columns removed."""
    m = re.search(r"/\*(.*?)\*/", text, re.S)
    if not m:
        return ""
    return "\n".join(re.sub(r"^\s*\*+ ?", "", ln) for ln in m.group(1).splitlines())


def mirrored_modules(comment: str) -> tuple[str, ...]:
    """The Python paths of the clause that starts at "mirrors" (see the module doc)."""
    m = re.search(r"\bmirrors\b", comment, re.I)
    if not m:
        return ()
    depth, out, i, text = 0, [], m.end(), comment
    while i < len(text):
        ch = text[i]
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth < 0:
                break
        elif depth == 0 and (ch == ":" or (ch == "." and text[i + 1:i + 2] in ("", " ", "\n"))):
            break
        i += 1
    clause = text[m.end():i]
    for p in PY_PATH.findall(clause):
        if p not in out:
            out.append(p)
    return tuple(out)


def strip_c_comments(text: str) -> str:
    """The text with every comment replaced by spaces (newlines kept), string literals intact."""
    out, i, n = [], 0, len(text)
    while i < n:
        if text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text[i] in "\"'":
            q, j = text[i], i + 1
            while j < n and text[j] != q:
                j += 2 if text[j] == "\\" else 1
            out.append(text[i:j + 1])
            i = j + 1
        else:
            out.append(text[i])
            i += 1
    return "".join(out)


def c_code_lines(path: Path) -> int:
    """Lines of a C file that are neither blank nor comment only."""
    return sum(1 for ln in strip_c_comments(path.read_text()).splitlines() if ln.strip())


def python_code_lines(path: Path) -> int:
    """Lines of a Python module that hold code: no blank, comment-only or docstring lines."""
    src = path.read_text()
    doc = set()
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                doc.update(range(first.lineno, first.end_lineno + 1))
    lines = set()
    skip = (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
            tokenize.ENCODING, tokenize.ENDMARKER)
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type not in skip:
            lines.update(range(tok.start[0], tok.end[0] + 1))
    return len(lines - doc)


def rooms() -> list[Room]:
    """Every room of governor_fw/c/ and gen/, sorted by stem."""
    stems = sorted({p.relative_to(C_DIR).with_suffix("").as_posix()
                    for d in (C_DIR, C_DIR / "gen") for p in d.glob("*.[ch]")})
    out = []
    for stem in stems:
        files = tuple(p for p in (C_DIR / f"{stem}.h", C_DIR / f"{stem}.c") if p.exists())
        if stem in GENERATED:
            out.append(Room(stem, files, *GENERATED[stem]))
            continue
        mirrors: tuple[str, ...] = ()
        for f in files:
            mirrors = mirrored_modules(first_comment(f.read_text()))
            if mirrors:
                break
        out.append(Room(stem, files, mirrors))
    return out


def mirrors_table(rs: list[Room] | None = None) -> str:
    rs = rooms() if rs is None else rs
    rows = ["| C file | mirrors (Python) |", "|---|---|"]
    for r in rs:
        py = ", ".join(f"`{m}`" for m in r.mirrors) if r.mirrors else "C only"
        rows.append(f"| {r.names} | {py}{' (' + r.note + ')' if r.note else ''} |")
    return "\n".join(rows)


# -- sizeof of the records --------------------------------------------------------------------------

def headers() -> list[Path]:
    return sorted(C_DIR.glob("*.h")) + sorted((C_DIR / "gen").glob("*.h"))


def records(header: Path) -> list[str]:
    """The C type names of the records a header defines, in file order: ``name_t`` for a typedef'd
    struct or union, ``struct name`` for a tagged struct without typedef."""
    text = strip_c_comments(header.read_text())
    out, i = [], 0
    pat = re.compile(r"\b(typedef\s+)?(struct|union)\s*(\w+)?\s*\{")
    while True:
        m = pat.search(text, i)
        if not m:
            return out
        depth, j = 1, m.end()
        while depth:
            depth += {"{": 1, "}": -1}.get(text[j], 0)
            j += 1
        if m.group(1):
            name = re.match(r"\s*(\w+)\s*;", text[j:])
            if name:
                out.append(name.group(1))
        elif m.group(3) and re.match(r"\s*;", text[j:]):
            out.append(f"{m.group(2)} {m.group(3)}")
        i = j


def all_records() -> list[tuple[Path, str]]:
    return [(h, r) for h in headers() for r in records(h)]


def sizes(compiler: str, flags: tuple[str, ...] = ()) -> list[int]:
    """sizeof of every record of all_records(), compiled by ``compiler`` with ``flags``."""
    recs = all_records()
    src = "".join(f'#include "{h.relative_to(C_DIR).as_posix()}"\n' for h in headers())
    src += "#include <stdint.h>\nconst uint32_t gfw_record_sizes[] = {\n"
    src += "".join(f"    (uint32_t)sizeof({r}),\n" for _, r in recs) + "};\n"
    with tempfile.TemporaryDirectory() as tmp:
        c = Path(tmp) / "sizes.c"
        c.write_text(src)
        res = subprocess.run([compiler, *SIZE_FLAGS, *flags, f"-I{C_DIR}", "-S", str(c), "-o", "-"],
                             capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"{compiler} could not compile the sizeof table:\n{res.stderr}")
    asm = res.stdout.split("gfw_record_sizes:", 1)[1].splitlines()[1:]
    vals = []
    for ln in asm:
        m = re.match(r"\s*\.(?:long|word|4byte|int)\s+(\d+)", ln)
        if not m:
            break
        vals.append(int(m.group(1)))
    if len(vals) != len(recs):
        raise RuntimeError(f"{compiler}: {len(vals)} sizes for {len(recs)} records")
    return vals


def host_is_x86_64() -> bool:
    res = subprocess.run(["cc", "-dumpmachine"], capture_output=True, text=True)
    return res.returncode == 0 and res.stdout.startswith("x86_64")


def memory_table(x86: list[int], m4f: list[int] | None) -> str:
    rows = ["| header | record | x86-64 (B) | Cortex-M4F (B) |", "|---|---|---:|---:|"]
    last = None
    for i, (h, r) in enumerate(all_records()):
        name = h.relative_to(C_DIR).as_posix()
        rows.append(f"| {'`' + name + '`' if name != last else ''} | `{r}` | {x86[i]} | "
                    f"{m4f[i] if m4f is not None else '?'} |")
        last = name
    return "\n".join(rows)


def parse_memory_table(text: str) -> dict[str, tuple[str, str]]:
    """record -> (x86-64, M4F) cells of the memory table in ``text``."""
    out = {}
    for ln in section(text, "memory").splitlines()[2:]:
        cells = [c.strip() for c in ln.strip().strip("|").split("|")]
        out[cells[1].strip("`")] = (cells[2], cells[3])
    return out


# -- PORTING.md ---------------------------------------------------------------------------------

def markers(name: str) -> tuple[str, str]:
    return (f"<!-- generated by scripts/c_porting.py: {name} -->", f"<!-- end of {name} -->")


def section(text: str, name: str) -> str:
    begin, end = markers(name)
    if begin not in text or end not in text:
        raise ValueError(f"{PORTING.name}: no '{begin}' ... '{end}' section")
    return text.split(begin, 1)[1].split(end, 1)[0].strip("\n")


def replace(text: str, name: str, body: str) -> str:
    begin, end = markers(name)
    head, rest = text.split(begin, 1)
    return f"{head}{begin}\n{body}\n{end}{rest.split(end, 1)[1]}"


def m4f_sizes() -> list[int] | None:
    return sizes("arm-none-eabi-gcc", M4F_FLAGS) if shutil.which("arm-none-eabi-gcc") else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="exit 1 when PORTING.md's tables are out of date")
    args = ap.parse_args(argv)
    if not host_is_x86_64():
        print("c_porting: the memory table's host column is x86-64; this host compiler is not", file=sys.stderr)
        return 2
    m4f = m4f_sizes()
    if m4f is None:
        print("c_porting: arm-none-eabi-gcc missing (make mcu-sysdeps): the Cortex-M4F column is not "
              + ("checked" if args.check else "written"), file=sys.stderr)
        if not args.check:
            return 2
    text = PORTING.read_text()
    want = replace(replace(text, "mirrors", mirrors_table()), "memory", memory_table(sizes("cc"), m4f))
    if args.check:
        if m4f is None:     # compare the x86-64 column and the record list only
            old, new = parse_memory_table(text), parse_memory_table(want)
            ok = section(text, "mirrors") == section(want, "mirrors") and \
                {k: v[0] for k, v in old.items()} == {k: v[0] for k, v in new.items()}
        else:
            ok = text == want
        if not ok:
            print(f"{PORTING.relative_to(ROOT)} is out of date: run `python scripts/c_porting.py`", file=sys.stderr)
            return 1
        return 0
    PORTING.write_text(want)
    print(f"wrote {PORTING.relative_to(ROOT)}: {len(rooms())} rooms, {len(all_records())} records")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
