"""`hil-plant` command."""
from __future__ import annotations

import sys

from hil.cli import dispatch

SUBCOMMANDS = {
    "simulate": ("hil.plant.simulate", "open-loop simulation of a plant file driven by an input CSV"),
    "node": ("hil.node", "the plant process: emulate the I/O boards on the CAN bus"),
}


def main(argv: list[str] | None = None) -> int:
    return dispatch("hil-plant", SUBCOMMANDS, argv)


if __name__ == "__main__":
    sys.exit(main())
