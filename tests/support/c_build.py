"""Builds C sources of ``governor_fw/c/`` with the system compiler into a shared library for
ctypes, with the flags bit-exactness with the Python reference needs (no FMA contraction,
warnings as errors), exactly as a port would be built for the check.

With the environment variable GFW_C_COVERAGE set to a directory (scripts/c_coverage.py sets it),
every build also gets ``--coverage`` and goes into a directory of its own under that one, so the
gcov notes (.gcno) and the counts the loaded library writes at process exit (.gcda) outlive the
test's temporary directory."""
from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from governor_fw.core_c.library import CFLAGS, COVERAGE_ENV  # noqa: F401 (CFLAGS re-exported): the user path's

C_DIR = Path(__file__).resolve().parents[2] / "governor_fw" / "c"
# the stricter warnings every file of governor_fw/c/ also builds clean under (extra= of build_shared)
STRICT_WARNINGS = ("-Wextra", "-Wconversion", "-Wshadow", "-Wdouble-promotion", "-pedantic")
# the law tick (gfw_law.c) and every room it calls: what a firmware with the C law links
LAW_SOURCES = ("gfw_law.c", "gfw_config.c", "gfw_adaptive.c", "gfw_analog.c", "gfw_cam.c", "gfw_bilinear.c",
               "gfw_signal.c", "gfw_modes.c", "governor_pid.c", "gfw_ident.c", "gfw_prbs.c", "gfw_selftune.c",
               "gfw_rls.c", "gfw_tuning.c")


def coverage_flags() -> tuple[str, ...]:
    """("--coverage",) in a coverage run (GFW_C_COVERAGE set), else (): for every C build a test makes."""
    return ("--coverage",) if os.environ.get(COVERAGE_ENV) else ()


def output_dir(out_dir: Path, name: str) -> Path:
    """Where a test's C build goes: ``out_dir``, or in a coverage run a new directory under
    $GFW_C_COVERAGE (one per build: builds of the same name by two tests or two workers do not
    overwrite each other's notes)."""
    cov = os.environ.get(COVERAGE_ENV)
    if not cov:
        return Path(out_dir)
    Path(cov).mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f"{name}-", dir=cov))


def compile_shared(out_dir: Path, sources: list[str], name: str, extra: tuple[str, ...] = ()) -> Path:
    """Compile ``sources`` (file names in governor_fw/c/, or paths) into ``lib<name>.so`` (in
    ``out_dir``, or under $GFW_C_COVERAGE) without loading it; a build error fails the calling test
    with the compiler's output."""
    cc = shutil.which("cc")
    assert cc, "no C compiler 'cc' on PATH (make sysdeps installs gcc)"
    out = output_dir(out_dir, name) / f"lib{name}.so"
    paths = [str(s if Path(s).is_absolute() else C_DIR / s) for s in sources]
    res = subprocess.run([cc, *CFLAGS, *coverage_flags(), *extra, f"-I{C_DIR}", *paths, "-o", str(out), "-lm"],
                         capture_output=True, text=True)
    assert res.returncode == 0, f"C sources {sources} do not build:\n{res.stderr}"
    return out


def build_shared(out_dir: Path, sources: list[str], name: str, extra: tuple[str, ...] = ()) -> ctypes.CDLL:
    """compile_shared, then load the library into this process."""
    return ctypes.CDLL(str(compile_shared(out_dir, sources, name, extra)))
