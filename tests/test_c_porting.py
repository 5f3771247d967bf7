"""governor_fw/c/PORTING.md cannot drift from the code: its table of the Python module each C file
mirrors is what the files' first comments say, its memory table is what the compilers say (x86-64
always, the Cortex-M4F column where arm-none-eabi-gcc is installed), and its HAL table names every
member of gfw_hal_t (scripts/c_porting.py)."""
from __future__ import annotations

import re
import shutil

import pytest

from scripts import c_porting as P

ROOT = P.ROOT


def test_the_mirror_table_is_what_the_first_comments_say():
    assert P.section(P.PORTING.read_text(), "mirrors") == P.mirrors_table(), \
        "PORTING.md's mirror table is out of date: run `python scripts/c_porting.py`"


def test_every_mirrored_module_exists_and_the_rooms_are_all_listed():
    rs = P.rooms()
    stems = {r.stem for r in rs}
    assert {"gfw_law", "gfw_app", "gfw_platform", "governor_pid", "gen/governor_can"} <= stems
    for r in rs:
        for m in r.mirrors:
            assert (ROOT / m).is_file(), f"{r.stem}: its first comment mirrors {m}, which does not exist"
    by_stem = {r.stem: r.mirrors for r in rs}
    assert by_stem["gfw_law"] == ("governor_fw/control/governor.py",)
    assert by_stem["governor_pid_q"] == ("governor_fw/control/pid_fixed.py",)
    assert by_stem["gfw_platform"] == () and by_stem["gfw_hal"] == ()


@pytest.mark.parametrize("comment, want", [
    # the clause ends with the parenthesis "mirrors" stands in: the cam is not the adaptive table
    ("gfw_cam.h -- the Kaplan cam (mirrors governor_fw/control/cam.py), a bilinear table (gfw_bilinear, "
     "BilinearTable of governor_fw/control/adaptive.py) over gate x head.", ("governor_fw/control/cam.py",)),
    # ... or with a colon or a full stop outside parentheses; parentheses inside do not end it
    ("x.h -- mirrors governor_fw/a.py (the image: layout) and the boot half of governor_fw/b.py (c: d).\n"
     "On governor_fw/c.py", ("governor_fw/a.py", "governor_fw/b.py")),
    ("x.h -- mirrors governor_fw/a.py: one tick, over governor_fw/b.py", ("governor_fw/a.py",)),
    ("x.h -- the HAL. Mirrors what governor_fw/ takes from governor_fw/kernel/", ()),
    ("x.h -- no python here", ()),
])
def test_the_mirrors_clause(comment, want):
    assert P.mirrored_modules(comment) == want


def test_code_line_counts(tmp_path):
    c = tmp_path / "a.c"
    c.write_text('/* head\n * more */\n#include "a.h"\n\nint x; /* tail */\n// only\nconst char *s = "/* no */";\n')
    assert P.c_code_lines(c) == 3
    py = tmp_path / "a.py"
    py.write_text('"""Doc\n\nstring."""\nimport os\n\n# comment\n\nclass A:\n    """Doc."""\n\n'
                  '    def f(self):\n        return """not a doc\n        string"""\n')
    assert P.python_code_lines(py) == 5


def test_the_memory_table_is_current_on_x86_64():
    if not P.host_is_x86_64():
        pytest.skip("the memory table's host column is x86-64")
    table = P.parse_memory_table(P.PORTING.read_text())
    recs = [r for _, r in P.all_records()]
    assert list(table) == recs, "PORTING.md's memory table lists other records: run `python scripts/c_porting.py`"
    x86 = P.sizes("cc")
    assert "gfw_app_t" in table and "gfw_law_t" in table
    stale = [(r, table[r][0], n) for r, n in zip(recs, x86) if table[r][0] != str(n)]
    assert not stale, f"x86-64 sizes out of date (record, table, now): {stale}: run `python scripts/c_porting.py`"


def test_the_memory_table_is_current_on_the_cortex_m4f():
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip("arm-none-eabi-gcc missing (make mcu-sysdeps): the Cortex-M4F column is not checked")
    table = P.parse_memory_table(P.PORTING.read_text())
    m4f = P.sizes("arm-none-eabi-gcc", P.M4F_FLAGS)
    stale = [(r, table[r][1], n) for (_, r), n in zip(P.all_records(), m4f) if table.get(r, ("", ""))[1] != str(n)]
    assert not stale, f"Cortex-M4F sizes out of date (record, table, now): {stale}: run `python scripts/c_porting.py`"


def test_the_hal_table_names_every_member():
    text = (P.C_DIR / "gfw_hal.h").read_text()
    body = P.strip_c_comments(text).split("typedef struct {", 2)[2].split("} gfw_hal_t;")[0]
    members = re.findall(r"\(\s*\*\s*(\w+)\s*\)", body) + re.findall(r"void\s*\*\s*(ctx)\s*;", body)
    assert "can_send" in members and "nv_write" in members and "ctx" in members
    doc = P.PORTING.read_text()
    hal = doc.split("## The HAL a board writes", 1)[1].split("\n## ", 1)[0]
    missing = [m for m in members if f"`{m}`" not in hal]
    assert not missing, f"PORTING.md's HAL table does not describe gfw_hal_t's {missing}"
