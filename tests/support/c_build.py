"""Builds C sources of ``governor_fw/c/`` with the system compiler into a shared library for
ctypes, with the flags bit-exactness with the Python reference needs (no FMA contraction,
warnings as errors), exactly as a port would be built for the check."""
from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

C_DIR = Path(__file__).resolve().parents[2] / "governor_fw" / "c"
CFLAGS = ("-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Werror", "-shared", "-fPIC")
# the stricter warnings every file of governor_fw/c/ also builds clean under (extra= of build_shared)
STRICT_WARNINGS = ("-Wextra", "-Wconversion", "-Wshadow", "-Wdouble-promotion", "-pedantic")
# the law tick (gfw_law.c) and every room it calls: what a firmware with the C law links
LAW_SOURCES = ("gfw_law.c", "gfw_config.c", "gfw_adaptive.c", "gfw_analog.c", "gfw_cam.c", "gfw_bilinear.c",
               "gfw_signal.c", "gfw_modes.c", "governor_pid.c", "gfw_ident.c", "gfw_prbs.c", "gfw_selftune.c",
               "gfw_rls.c", "gfw_tuning.c")


def build_shared(out_dir: Path, sources: list[str], name: str, extra: tuple[str, ...] = ()) -> ctypes.CDLL:
    """Compile ``sources`` (file names in governor_fw/c/, or paths) into ``out_dir/lib<name>.so``
    and load it; a build error fails the calling test with the compiler's output."""
    cc = shutil.which("cc")
    assert cc, "no C compiler 'cc' on PATH (make sysdeps installs gcc)"
    out = Path(out_dir) / f"lib{name}.so"
    paths = [str(s if Path(s).is_absolute() else C_DIR / s) for s in sources]
    res = subprocess.run([cc, *CFLAGS, *extra, f"-I{C_DIR}", *paths, "-o", str(out), "-lm"],
                         capture_output=True, text=True)
    assert res.returncode == 0, f"C sources {sources} do not build:\n{res.stderr}"
    return ctypes.CDLL(str(out))
