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


DESCRIPTION = "The HIL bench: the plant and the firmware processes on a CAN bus, scenarios, judging, reports."
EPILOG = """exit status (run, report, suite, sweep):
  0  pass: every criterion met (every run of a suite / point of a sweep passes)
  1  fail: a criterion not met (some run or point fails)
  2  error: bad input (named with file:line, nothing started), a run that could not be
     judged, or a bad command line; or invalid: the bench could not keep time (a missed
     realtime cycle, a wake-up beyond the scenario's realtime_late_limit, a lockstep
     watchdog trip): the run judges the bench, not the governor
tune, identify: 0 done, 2 bad input."""


def main(argv: list[str] | None = None) -> int:
    return dispatch("hil-bench", SUBCOMMANDS, argv, DESCRIPTION, EPILOG)


if __name__ == "__main__":
    sys.exit(main())
