"""The command line both C header generators share (scripts/gen_c_codes.py, gen_c_params.py):
write the header from its Python source, or with --check exit 1 when the checked-in one differs."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable


def main(description: str, render: Callable[[], str], header: Path, script: str,
         argv: list[str] | None = None) -> int:
    """``render()``: the header's text now; ``script``: the command that rewrites it (for the message)."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--check", action="store_true", help="exit 1 when the header is out of date")
    args = ap.parse_args(argv)
    text = render()
    if args.check:
        current = header.read_text(encoding="utf-8") if header.exists() else ""
        if current != text:
            print(f"{header} is out of date: run python {script}", file=sys.stderr)
            return 1
        return 0
    header.write_text(text, encoding="utf-8")
    return 0
