"""Sub-command routing shared by the `hil-plant` and `hil-bench` commands.

Each sub-command lives in its own module with a ``main(argv) -> int`` and its own argparse
parser; this one parses only the sub-command's name (argparse sub-commands: ``-h`` lists them
with the exit codes, ``--version`` prints the installed package's version, an unknown name is an
error naming it, exit 2). (The firmware has its own copy in governor_fw/cli.py: the firmware
and the HIL side never import each other.)
"""
from __future__ import annotations

import argparse
import importlib
import sys
from importlib import metadata

DISTRIBUTION = "hydro-governor-emulator"   # pyproject.toml [project] name


def version() -> str:
    """The installed package's version (its metadata), 'unknown' when it is not installed."""
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return "unknown"


def parser(prog: str, table: dict[str, tuple[str, str]], description: str, epilog: str) -> argparse.ArgumentParser:
    """The command's parser: --version and one sub-command per ``table`` entry (its arguments are
    its own module's, so each is added without -h of its own)."""
    ap = argparse.ArgumentParser(prog=prog, description=description, epilog=epilog,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=f"%(prog)s {version()}",
                    help="print the installed version and exit")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True,
                            help=f"one of the sub-commands below; `{prog} COMMAND -h` for its options")
    for name, (_, text) in table.items():
        sub.add_parser(name, help=text, add_help=False)
    return ap


def dispatch(prog: str, table: dict[str, tuple[str, str]], argv: list[str] | None, description: str = "",
             epilog: str = "") -> int:
    """Run ``table[argv[0]]``'s module ``main(argv[1:])``; argparse's usage and error otherwise."""
    argv = sys.argv[1:] if argv is None else list(argv)
    ap = parser(prog, table, description, epilog)
    try:
        args = ap.parse_args(argv[:1])
    except SystemExit as exc:     # -h / --version: 0; no or an unknown sub-command: 2 (argparse said why)
        return int(exc.code or 0)
    module = importlib.import_module(table[args.command][0])
    return int(module.main(argv[1:]) or 0)
