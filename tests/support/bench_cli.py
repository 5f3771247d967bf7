"""`hil-bench` and `governor-fw` called in this process, through their entry points (what the
installed scripts call): for the many tests of what a command refuses before any process starts,
of what it writes from files (a report, a parameter file), where an interpreter start-up per case
would cost seconds and test nothing more."""
from __future__ import annotations

import contextlib
import io
from types import SimpleNamespace

from governor_fw.cli import main as governor_fw_main
from hil.bench.cli import main


def _call(entry, argv) -> SimpleNamespace:
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        try:
            code = entry([str(a) for a in argv])
        except SystemExit as exc:     # argparse's refusals: the exit status the interpreter would give
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            if isinstance(exc.code, str):
                print(exc.code, file=stderr)
    return SimpleNamespace(returncode=code, stdout=stdout.getvalue(), stderr=stderr.getvalue())


def bench_cli(*argv) -> SimpleNamespace:
    """Run ``hil-bench ARGV...``; ``returncode``, ``stdout``, ``stderr`` as subprocess.run gives them."""
    return _call(main, argv)


def governor_fw_cli(*argv) -> SimpleNamespace:
    """Run ``governor-fw ARGV...``; ``returncode``, ``stdout``, ``stderr`` as subprocess.run gives them."""
    return _call(governor_fw_main, argv)
