"""`governor-fw` command: dispatches to the firmware's sub-commands.

Each sub-command lives in its own module with a ``main(argv) -> int`` and its own argparse
parser; this file only routes (argparse sub-commands: ``-h`` lists them with the exit codes,
``--version`` prints the installed package's version, an unknown name is an error naming it,
exit 2), so owners of the modules never edit it. (hil/cli.py is the HIL side's copy: the
firmware and the HIL side never import each other.)
"""
from __future__ import annotations

import argparse
import importlib
import sys
from importlib import metadata

DISTRIBUTION = "hydro-governor-emulator"   # pyproject.toml [project] name

SUBCOMMANDS = {
    "run": ("governor_fw.run_cli", "boot the firmware image and run the control loop"),
    "params": ("governor_fw.params.cli", "inspect, export and wipe the parameter table and its EEPROM file"),
}

DESCRIPTION = "The governor firmware image: run it on a CAN bus, or work on its parameter table and EEPROM."
EPILOG = """exit status:
  0  done (run: the ticks ran or the run was stopped by SIGTERM / SIGINT)
  1  params: a generated file is out of date (docs / pdef --check), the EEPROM cannot be written
  2  bad input: a bad option, bus, parameter file or value (the message names the file and line)"""


def version() -> str:
    """The installed package's version (its metadata), 'unknown' when it is not installed."""
    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        return "unknown"


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="governor-fw", description=DESCRIPTION, epilog=EPILOG,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=f"%(prog)s {version()}",
                    help="print the installed version and exit")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True,
                            help="one of the sub-commands below; `governor-fw COMMAND -h` for its options")
    for name, (_, text) in SUBCOMMANDS.items():
        sub.add_parser(name, help=text, add_help=False)
    return ap


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = parser().parse_args(argv[:1])
    except SystemExit as exc:     # -h / --version: 0; no or an unknown sub-command: 2 (argparse said why)
        return int(exc.code or 0)
    module = importlib.import_module(SUBCOMMANDS[args.command][0])
    return int(module.main(argv[1:]) or 0)


if __name__ == "__main__":
    sys.exit(main())
