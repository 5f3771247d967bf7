"""Sub-command routing shared by the `hil-plant` and `hil-bench` commands.

Each sub-command lives in its own module with a ``main(argv) -> int``.
(The firmware has its own copy in governor_fw/cli.py: the firmware and
the HIL side never import each other.)
"""
from __future__ import annotations

import importlib
import sys


def dispatch(prog: str, table: dict[str, tuple[str, str]], argv: list[str] | None) -> int:
    """Run ``table[argv[0]]``'s module ``main(argv[1:])``; usage on stderr otherwise."""
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in table:
        asked_help = bool(argv) and argv[0] in ("-h", "--help")
        print(f"usage: {prog} {{{','.join(table)}}} ...", file=sys.stderr)
        for name, (_, text) in table.items():
            print(f"  {name:8s} {text}", file=sys.stderr)
        return 0 if asked_help else 2
    module = importlib.import_module(table[argv[0]][0])
    return int(module.main(argv[1:]) or 0)
