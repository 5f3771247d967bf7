"""`governor-fw` command: dispatches to the firmware's sub-commands.

Each sub-command lives in its own module with a ``main(argv) -> int``;
this file only routes, so owners of the modules never edit it.
"""
from __future__ import annotations

import importlib
import sys

SUBCOMMANDS = {
    "run": ("governor_fw.run_cli", "boot the firmware image and run the control loop"),
    "params": ("governor_fw.params.cli", "inspect, export and wipe the parameter table and its EEPROM file"),
}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in SUBCOMMANDS:
        print("usage: governor-fw {%s} ..." % ",".join(SUBCOMMANDS), file=sys.stderr)
        for name, (_, text) in SUBCOMMANDS.items():
            print(f"  {name:8s} {text}", file=sys.stderr)
        return 0 if argv and argv[0] in ("-h", "--help") else 2
    module = importlib.import_module(SUBCOMMANDS[argv[0]][0])
    return int(module.main(argv[1:]) or 0)


if __name__ == "__main__":
    sys.exit(main())
