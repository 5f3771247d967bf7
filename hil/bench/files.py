"""Files of a run directory: written atomically, never through a link, inputs read safely.

Every file the bench leaves in a run directory is written to a temporary file in the same
directory and renamed over its name: a reader never sees half a file, a full disk or a crash
leaves the previous version (or none), and a symbolic link planted under that name is
replaced, never followed out of the directory. Inputs named by a scenario (plant, parameter
defaults) are read only when they are regular files, and their copies are never more
readable than the originals.
"""
from __future__ import annotations

import contextlib
import json
import os
import stat
import tempfile
from pathlib import Path


class RunFileError(OSError):
    """A run-directory file that cannot be read or written safely (the message says which)."""


def atomic_write_bytes(path: Path, data: bytes, mode: int = 0o644) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same directory + rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: Path, text: str, mode: int = 0o644) -> None:
    atomic_write_bytes(path, text.encode("utf-8"), mode)


def atomic_savefig(fig, path: Path, **kw) -> None:
    """matplotlib ``savefig`` through a temporary file + rename (no link followed)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, **kw)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def read_regular_text(path: Path, what: str) -> str:
    """Text of ``path`` if it is a regular file (a link is resolved first, so a link to a
    device or a directory is refused), as UTF-8; RunFileError naming it otherwise."""
    path = Path(path)
    try:
        st = os.stat(path)
    except OSError as exc:
        raise RunFileError(f"{path}: cannot read the {what}: {exc.strerror}") from exc
    if not stat.S_ISREG(st.st_mode):
        raise RunFileError(f"{path}: the {what} is not a regular file")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise RunFileError(f"{path}: the {what} is not UTF-8 text (byte {exc.start})") from exc
    except OSError as exc:
        raise RunFileError(f"{path}: cannot read the {what}: {exc.strerror}") from exc


def copy_input(src: Path, dst: Path, what: str) -> None:
    """Copy a scenario-named input into the run directory: a regular file only, the copy no
    more readable than the original (its permission bits, never wider than 0644)."""
    text = read_regular_text(src, what)
    mode = stat.S_IMODE(os.stat(src).st_mode) & 0o644
    atomic_write_text(dst, text, mode)


def inside(path: Path, directory: Path) -> bool:
    """True when ``path`` (resolved) lies in ``directory`` (resolved)."""
    try:
        Path(path).resolve().relative_to(Path(directory).resolve())
    except ValueError:
        return False
    return True


def no_link(path: Path) -> Path:
    """``path`` if it is not a symbolic link; RunFileError otherwise (nothing is read or
    written through a link planted in a run directory)."""
    if Path(path).is_symlink():
        raise RunFileError(f"{path}: is a symbolic link; a run directory's files are never followed out of it")
    return Path(path)


def read_run_json(path: Path) -> dict | None:
    """run.json of a run directory, or None when absent; RunFileError when it is a link or
    not a JSON object."""
    path = no_link(Path(path))
    if not path.exists():
        return None
    try:
        info = json.loads(read_regular_text(path, "run record"))
    except json.JSONDecodeError as exc:
        raise RunFileError(f"{path}: not a run record (JSON error at line {exc.lineno})") from exc
    if not isinstance(info, dict):
        raise RunFileError(f"{path}: not a run record (not a JSON object)")
    return info
