"""`hil-plant` command."""
from __future__ import annotations

import sys

from hil.cli import dispatch

SUBCOMMANDS = {
    "simulate": ("hil.plant.simulate", "open-loop simulation of a plant file driven by an input CSV"),
    "node": ("hil.node", "the plant process: emulate the I/O boards on the CAN bus"),
}


DESCRIPTION = "The simulated hydro unit: open-loop simulation of a plant file, or the plant process on the bus."
EPILOG = """exit status:
  0  done (node: the run ended, also on SIGTERM / SIGINT)
  2  bad configuration or command line (the message names the file and key or line)
  3  simulate: the state left the model's domain; node: the firmware is gone
  4  node: the plant left its model's domain"""


def main(argv: list[str] | None = None) -> int:
    return dispatch("hil-plant", SUBCOMMANDS, argv, DESCRIPTION, EPILOG)


if __name__ == "__main__":
    sys.exit(main())
