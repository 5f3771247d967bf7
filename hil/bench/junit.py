"""`hil-bench suite --junit FILE`: the suite's verdicts as JUnit XML, the report format CI systems
read (GitLab, Jenkins, GitHub actions' test reporters).

One ``<testcase>`` per scenario (classname ``hil-bench.suite``, name the scenario's file stem,
time its wall time): a scenario that fails has a ``<failure>`` (message: the verdict's reason;
text: each criterion that did not pass, with its value and limit), one that errors (a bad file, a
run that could not be judged, and an "invalid" run: the bench could not keep time) an ``<error>``
with its reason and its verdict as the type; ``<system-out>`` names the run's
report.md. Written with xml.etree, atomically (hil.bench.files).
"""
from __future__ import annotations

import datetime as dt
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from hil.bench import files

SUITE_NAME = "hil-bench suite"
CLASSNAME = "hil-bench.suite"


def _criterion_line(c: dict[str, Any]) -> str:
    """One criterion that did not pass: name, value and limit, or why it has no value."""
    why = c.get("error") or c.get("reason")
    if why and c.get("value") is None:
        return f"{c.get('name', '?')}: error: {why}"
    unit = f" {c['unit']}" if c.get("unit") else ""
    return f"{c.get('name', '?')}: {c.get('value')}{unit}, limit {c.get('limit')}{unit} ({c.get('source') or 'no source'})"


def render(rows: list[dict[str, Any]], wall_time_s: float, timestamp: str | None = None) -> str:
    """The JUnit XML text of the suite's ``rows`` (hil/bench/suite.py run_one / error rows)."""
    # every verdict but pass and fail is an <error> (error; invalid: the bench could not keep time)
    counts = {"fail": sum(r["verdict"] == "fail" for r in rows),
              "error": sum(r["verdict"] not in ("pass", "fail") for r in rows)}
    stamp = timestamp or dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    attrs = {"name": SUITE_NAME, "tests": str(len(rows)), "failures": str(counts["fail"]),
             "errors": str(counts["error"]), "skipped": "0", "time": f"{wall_time_s:.3f}"}
    root = ET.Element("testsuites", attrs)
    suite = ET.SubElement(root, "testsuite", {**attrs, "timestamp": stamp})
    for r in rows:
        case = ET.SubElement(suite, "testcase", {"classname": CLASSNAME, "name": r["scenario"], "file": r["file"],
                                                 "time": f"{float(r.get('wall_time_s') or 0.0):.3f}"})
        reason = r.get("reason") or r["verdict"]
        if r["verdict"] == "fail":
            failed = [_criterion_line(c) for c in r.get("criteria", []) if not c.get("passed")]
            ET.SubElement(case, "failure", {"message": reason, "type": "fail"}).text = "\n".join(failed) or reason
        elif r["verdict"] != "pass":
            ET.SubElement(case, "error", {"message": reason, "type": r["verdict"]}).text = reason
        if r.get("dir"):
            ET.SubElement(case, "system-out").text = f"report: {Path(r['dir']) / 'report.md'}"
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def write(path: Path, rows: list[dict[str, Any]], wall_time_s: float) -> None:
    files.atomic_write_text(Path(path), render(rows, wall_time_s))
