"""`hil-bench` called in this process, through its entry point (what the installed script calls):
for the many tests of what it refuses before any process starts, where an interpreter start-up
per case would cost seconds and test nothing more."""
from __future__ import annotations

import contextlib
import io
from types import SimpleNamespace

from hil.bench.cli import main


def bench_cli(*argv) -> SimpleNamespace:
    """Run ``hil-bench ARGV...``; ``returncode``, ``stdout``, ``stderr`` as subprocess.run gives them."""
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main([str(a) for a in argv])
    return SimpleNamespace(returncode=code, stdout=stdout.getvalue(), stderr=stderr.getvalue())
