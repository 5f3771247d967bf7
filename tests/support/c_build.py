"""Builds C sources of ``governor_fw/c/`` with the system compiler into a shared library for
ctypes, with the flags bit-exactness with the Python reference needs (no FMA contraction,
warnings as errors), exactly as a port would be built for the check.

With the environment variable GFW_C_COVERAGE set to a directory (scripts/c_coverage.py sets it),
every build also gets ``--coverage`` and goes into a directory of its own under that one, so the
gcov notes (.gcno) and the counts the loaded library writes at process exit (.gcda) outlive the
test's temporary directory.

Outside a coverage run a library that built is kept under the C core's cache directory
($GOVERNOR_FW_C_CACHE, default ~/.cache/governor-fw), in tests/, by the hash of the compiler, its
arguments and the text of every C file it could read (every .c and .h of governor_fw/c/ and of
each given source's own folder): the next build of the same text, by another test, worker or
run, is a copy of it instead of a compiler run. A change to any of those files is a new build."""
from __future__ import annotations

import ctypes
import hashlib
import platform
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from governor_fw.core_c.library import CFLAGS, COVERAGE_ENV  # noqa: F401 (CFLAGS re-exported): the user path's
# the C core's own cache directory (GOVERNOR_FW_C_CACHE), its compiler-version key and atomic keep
from governor_fw.core_c.library import _cache_dir, compiler_version, keep_built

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
    args = [*CFLAGS, *coverage_flags(), *extra, f"-I{C_DIR}", *paths]
    if coverage_flags():       # a coverage build's notes belong to this build: never shared
        _compile(cc, args, out, sources)
        return out
    # atomic (library.keep_built): two workers building at once both get a whole library
    kept = keep_built(_cache_dir() / "tests" / f"lib{name}-{_digest(cc, args, paths)}.so",
                      lambda tmp: _compile(cc, args, tmp, sources))
    shutil.copyfile(kept, out)     # each build its own file, as a compiler run would leave it
    return out


def _compile(cc: str, args: list[str], out: Path, sources: list[str]) -> None:
    res = subprocess.run([cc, *args, "-o", str(out), "-lm"], capture_output=True, text=True)
    assert res.returncode == 0, f"C sources {sources} do not build:\n{res.stderr}"


def _digest(cc: str, args: list[str], paths: list[str]) -> str:
    """Hash of the compiler, its arguments and the text of every C file the build could read: those
    of governor_fw/c/ and of each source's own folder. A path counts by its name and text only (the
    build has no debug information and no source uses __FILE__), so a test's shim written into a
    new temporary folder each run is the same build when its text is."""
    h = hashlib.sha256(compiler_version(cc))
    where = {p: _source_name(Path(p)) for p in paths}
    h.update("\0".join(where.get(a, a.replace(str(C_DIR), "<C_DIR>")) for a in args).encode())
    folders = {C_DIR} | {Path(p).parent for p in paths if not Path(p).is_relative_to(C_DIR)}
    for folder in sorted(folders):
        for f in sorted(p for p in folder.rglob("*") if p.suffix in (".c", ".h")):
            h.update(f"\0{f.relative_to(folder)}\0".encode() + f.read_bytes())
    return h.hexdigest()[:20]


def _source_name(path: Path) -> str:
    """A source as the digest names it: its place in governor_fw/c/, else its name and text."""
    if path.is_relative_to(C_DIR):
        return f"<C_DIR>/{path.relative_to(C_DIR)}"
    return f"<{path.name} {hashlib.sha256(path.read_bytes()).hexdigest()}>"


def build_shared(out_dir: Path, sources: list[str], name: str, extra: tuple[str, ...] = ()) -> ctypes.CDLL:
    """compile_shared, then load the library into this process."""
    return ctypes.CDLL(str(compile_shared(out_dir, sources, name, extra)))


def fma_flags() -> tuple[str, ...]:
    """The flags that make the compiler fuse a * b + c on this host's CPU, or skip."""
    machine = platform.machine()
    if machine in ("aarch64", "arm64"):
        return ("-ffp-contract=fast",)            # every AArch64 core has fused multiply-add
    if machine in ("x86_64", "AMD64"):
        flags = Path("/proc/cpuinfo").read_text().split() if Path("/proc/cpuinfo").exists() else []
        if "fma" not in flags:
            pytest.skip("this x86-64 CPU has no FMA instructions (no 'fma' in /proc/cpuinfo): "
                        "a contracted build cannot run here")
        return ("-ffp-contract=fast", "-mfma")
    pytest.skip(f"no known FMA flags for {machine}")
