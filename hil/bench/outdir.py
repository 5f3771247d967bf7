"""The run directory of `hil-bench run --out DIR`: created, or replaced with --force only when it
is a run directory of this bench; nothing else is ever deleted. DESIGN.md "Run directory"."""
from __future__ import annotations

import os
import shutil
from pathlib import Path

from hil.bench import files


def is_run_dir(out: Path) -> bool:
    """True when ``out`` holds a run record written by this bench (run.json with its keys)."""
    try:
        info = files.read_run_json(out / "run.json")
    except files.RunFileError:
        return False
    return info is not None and "scenario" in info and "versions" in info


def prepare_out(out: Path, force: bool, inputs: tuple[Path, ...] = ()) -> None:
    """Create the run directory. An existing one is replaced only with ``force``, only when it
    is a run directory of this bench (its run.json is a run record), and never when it holds
    one of this run's own ``inputs`` (scenario, plant, parameter files): nothing else is ever
    deleted. FileExistsError says why not."""
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise FileExistsError(f"--out {out}: is {'a link' if out.is_symlink() else 'a file'}, not a directory")
    if out.exists() and any(out.iterdir()):
        if not force:
            raise FileExistsError(f"{out} already holds a run (use --force to replace it)")
        if not is_run_dir(out):
            raise FileExistsError(f"{out} is not empty and does not look like a run directory (no run record "
                                  "run.json of hil-bench): not replacing it")
        held = [p for p in inputs if files.inside(p, out)]
        if held:
            raise FileExistsError(f"{out} holds this run's own input {held[0]}: --force would delete it; "
                                  "run a copy kept elsewhere, or choose another --out")
        shutil.rmtree(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FileExistsError(f"--out {out}: cannot create the run directory: {exc.strerror}") from exc
    if not os.access(out, os.W_OK | os.X_OK):
        raise FileExistsError(f"--out {out}: the run directory is not writable")
