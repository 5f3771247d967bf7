"""`hil-bench` command."""
from __future__ import annotations

import sys

from hil.cli import dispatch

SUBCOMMANDS = {
    "run": ("hil.bench.run", "run one scenario: plant and firmware processes, record, judge, report"),
    "report": ("hil.bench.report", "re-judge and re-plot an existing run directory"),
    "suite": ("hil.bench.suite", "run a folder of scenarios in parallel and summarize"),
    "tune": ("hil.bench.tune", "offline optimization of the adaptive gain table"),
    "identify": ("hil.ident.cli", "identify the unit from its PRBS test data (a test run on --plant, or --run DIR)"),
    "sweep": ("hil.bench.sweep.cli", "a scenario over a grid / random draws of its inputs, on dask.distributed"),
}


def main(argv: list[str] | None = None) -> int:
    return dispatch("hil-bench", SUBCOMMANDS, argv)


if __name__ == "__main__":
    sys.exit(main())
