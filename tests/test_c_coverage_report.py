"""scripts/c_coverage.py's reading of gcov's counts (make coverage-c): a tiny C program built with
--coverage and run once, gcovr over its counts, and the report names exactly the lines that did not
run, with their source text, and counts the rest as run."""
from __future__ import annotations

import shutil
import subprocess

import pytest

from scripts import c_coverage as cov

TINY = """#include <stdio.h>
static int sign(int x)
{
    if (x > 0) {
        return 1;
    }
    if (x < 0) {
        return -1;   /* never taken below */
    }
    return 0;
}
int main(void)
{
    printf("%d %d\\n", sign(3), sign(0));
    return 0;
}
"""


def test_the_report_lists_the_lines_not_run(tmp_path):
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    src_dir = tmp_path / "src"
    src_dir.mkdir()
    src = src_dir / "tiny.c"
    src.write_text(TINY)
    objects = tmp_path / "objects"
    objects.mkdir()
    exe = objects / "tiny"
    subprocess.run(["cc", "-std=c99", "-O0", "--coverage", str(src), "-o", str(exe)], check=True)
    assert subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout == "1 0\n"
    out = tmp_path / "gcovr.json"
    cov.gcovr(objects, tmp_path, out, [src])
    (fc,) = cov.parse(out, tmp_path, [src])
    assert fc.path == "src/tiny.c" and fc.built
    assert fc.uncovered == [(8, "return -1;   /* never taken below */")]
    assert fc.lines >= 8 and fc.covered == fc.lines - 1
    text = cov.markdown([fc], ["a note"])
    assert "src/tiny.c:8: return -1;" in text and "- a note" in text
    assert f"| `src/tiny.c` | {fc.lines} | {fc.covered} |" in text


def test_a_source_no_build_compiled_is_reported_not_built(tmp_path):
    (tmp_path / "objects").mkdir()
    src = tmp_path / "unbuilt.c"
    src.write_text("int f(void) { return 1; }\n")
    out = tmp_path / "gcovr.json"
    out.write_text('{"gcovr/format_version": "0.6", "files": []}')
    (fc,) = cov.parse(out, tmp_path, [src])
    assert (fc.lines, fc.covered, fc.uncovered, fc.built) == (0, 0, [], False)
    assert "| `unbuilt.c` | 0 | 0 | not built | 0 |" in cov.markdown([fc], [])
