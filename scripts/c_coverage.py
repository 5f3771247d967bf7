#!/usr/bin/env python3
"""Line coverage of the C firmware (governor_fw/c/*.c, gen/*.c) by the tests and the closed-loop
runs, with gcov (``make coverage-c``; minutes, not part of ``make test``).

    scripts/c_coverage.py [--out build/c_coverage.md] [--jobs 2] [--no-loop] [--scenario FILE ...]

1. The C tests with every C build a --coverage build: tests/test_c_*.py, tests/test_mcu_golden.py
   (the golden vectors through the host runner), tests/test_core_c.py, tests/test_firmware_faults.py and
   tests/test_firmware_run.py
   (the ctypes core in the loop) under ``GFW_C_COVERAGE=DIR``, which tests/support/c_build.py and
   governor_fw/core_c/library.py read (same sources and flags as the suite, plus ``--coverage``,
   each build in a directory under DIR, where gcov's notes and counts stay).
2. The in-loop runs with the C application: ``hil-bench suite --core c`` of every shipped scenario
   (configs/scenarios/*.toml; each a ``hil-bench run`` whose firmware is ``governor-fw run --core
   c``), which builds the ctypes core's library with ``--coverage`` under the same variable
   (governor_fw/core_c/library.py). Skipped, with a line in the report, while ``governor-fw run``
   has no ``--core c``.
3. gcovr merges the counts of every build of each source file; the report (markdown) gives per
   C file its executable lines, those run and the percentage (and the percentage the in-loop runs
   ran alone), then every line not run as ``file:line`` with its source text. The summary is
   printed.

A run that fails (a test, a scenario) is reported and makes the exit status 1; the coverage of
what did run is still written.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from governor_fw.core_c.library import COVERAGE_ENV   # read by it and by tests/support/c_build.py

ROOT = Path(__file__).resolve().parents[1]
C_DIR = ROOT / "governor_fw" / "c"
BUILD = ROOT / "build" / "c_coverage"
REPORT = ROOT / "build" / "c_coverage.md"
VENV_BIN = Path(sys.executable).parent
# besides tests/test_c_*.py: the golden vectors' host runner, and the suite's tests of the ctypes core
# (the C application in the loop, its faults on both cores)
LOOP_TESTS = ["tests/test_mcu_golden.py", "tests/test_core_c.py", "tests/test_firmware_faults.py",
              "tests/test_firmware_run.py"]


@dataclass
class FileCoverage:
    path: str                                 # relative to the repository
    lines: int = 0                            # executable lines (gcov's)
    covered: int = 0
    uncovered: list[tuple[int, str]] = field(default_factory=list)   # (line, source text)
    built: bool = True                        # False: no coverage build compiled it (no notes)
    loop_percent: float | None = None         # % of its lines the in-loop runs alone ran

    @property
    def percent(self) -> float:
        return 100.0 * self.covered / self.lines if self.lines else 100.0


def firmware_sources(c_dir: Path = C_DIR) -> list[Path]:
    """The C files whose coverage counts: the firmware's own (not the bare-metal test harness mcu/)."""
    return sorted(c_dir.glob("*.c")) + sorted((c_dir / "gen").glob("*.c"))


def gcovr(search: Path, root: Path, out_json: Path, sources: list[Path]) -> None:
    """gcovr over every .gcda under ``search``, merged per source file, into gcovr's JSON."""
    exe = shutil.which("gcovr", path=f"{VENV_BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    if exe is None:
        raise RuntimeError("gcovr missing: pip install -e '.[dev]' (make .venv/.installed)")
    filters = [a for s in sources for a in ("--filter", str(s.resolve()).replace("\\", "/"))]
    res = subprocess.run([exe, "--root", str(root), *filters, "--merge-mode-functions", "merge-use-line-max",
                          "--gcov-ignore-parse-errors", "negative_hits.warn_once_per_file",
                          "--json", "-o", str(out_json), str(search)], capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"gcovr failed:\n{res.stdout}{res.stderr}")


def parse(report_json: Path, root: Path, sources: list[Path]) -> list[FileCoverage]:
    """Per source file (every one of ``sources``, those no build compiled with 0 lines) its
    executable, covered and uncovered lines from gcovr's JSON."""
    doc = json.loads(report_json.read_text())
    seen: dict[str, dict[int, int]] = {}
    for f in doc["files"]:
        counts = seen.setdefault(Path(f["file"]).as_posix(), {})
        for ln in f["lines"]:
            if ln.get("gcovr/noncode") or ln.get("gcovr/excluded"):
                continue
            n = ln["line_number"]
            counts[n] = counts.get(n, 0) + int(ln["count"])
    out = []
    for src in sources:
        rel = src.resolve().relative_to(root.resolve()).as_posix()
        counts = seen.get(rel, {})
        text = src.read_text().splitlines()
        fc = FileCoverage(rel, lines=len(counts), covered=sum(1 for c in counts.values() if c > 0),
                          built=rel in seen)
        fc.uncovered = [(n, text[n - 1].strip() if n <= len(text) else "") for n, c in sorted(counts.items()) if c == 0]
        out.append(fc)
    return out


def markdown(files: list[FileCoverage], notes: list[str]) -> str:
    total = sum(f.lines for f in files)
    cov = sum(f.covered for f in files)
    rows = ["# Line coverage of the C firmware (gcov)", "",
            "Generated by `scripts/c_coverage.py` (`make coverage-c`).", ""]
    rows += [f"- {n}" for n in notes] + [""]
    loop = any(f.loop_percent is not None for f in files)
    rows += ["| C file | lines | run | % | not run |" + (" % in the loop alone |" if loop else ""),
             "|---|---:|---:|---:|---:|" + ("---:|" if loop else "")]
    for f in files:
        pct = f"{f.percent:.1f}" if f.built else "not built"
        lp = (f" {f.loop_percent:.1f} |" if f.loop_percent is not None else " – |") if loop else ""
        rows.append(f"| `{f.path}` | {f.lines} | {f.covered} | {pct} | {len(f.uncovered)} |{lp}")
    rows.append(f"| **total** | {total} | {cov} | {100.0 * cov / total if total else 100.0:.1f} | {total - cov} |"
                + (" |" if loop else ""))
    rows += ["", "## Lines not run", ""]
    for f in files:
        if f.uncovered:
            rows += [f"### `{f.path}`", "", "```"]
            rows += [f"{f.path}:{n}: {t}" for n, t in f.uncovered]
            rows += ["```", ""]
    return "\n".join(rows) + "\n"


def summary(files: list[FileCoverage]) -> str:
    total = sum(f.lines for f in files)
    cov = sum(f.covered for f in files)
    lines = [f"{f.path:<40s} {f.covered:5d} / {f.lines:5d}  " + (f"{f.percent:5.1f} %" if f.built else "not built")
             + (f"   (in the loop alone {f.loop_percent:5.1f} %)" if f.loop_percent is not None else "")
             for f in files]
    lines.append(f"{'total':<40s} {cov:5d} / {total:5d}  {100.0 * cov / total if total else 100.0:5.1f} %")
    return "\n".join(lines)


# -- the runs -------------------------------------------------------------------------------------

def run_tests(objects: Path, jobs: int, tests: list[str]) -> tuple[bool, str]:
    env = dict(os.environ, **{COVERAGE_ENV: str(objects)})
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-m", "not socketcan and not e2e",
           *(["-n", str(jobs)] if jobs > 1 else ["-p", "no:xdist"]), *tests]
    t0 = time.monotonic()
    res = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    last = (res.stdout.strip().splitlines() or [""])[-1]
    ok = res.returncode == 0
    if not ok:
        sys.stderr.write(res.stdout[-4000:] + res.stderr[-2000:])
    return ok, f"C tests ({len(tests)} files): {last} ({time.monotonic() - t0:.0f} s)"


def core_c_available() -> bool:
    res = subprocess.run([str(VENV_BIN / "governor-fw"), "run", "--help"], capture_output=True, text=True)
    return res.returncode == 0 and "--core" in res.stdout


def run_scenarios(objects: Path, scenarios: list[Path], work: Path, jobs: int) -> tuple[bool, list[str]]:
    """hil-bench suite --core c of ``scenarios`` (each a hil-bench run, its firmware governor-fw run
    --core c); a failed criterion is still a run (exit 1), an error is not (exit 2)."""
    env = dict(os.environ, **{COVERAGE_ENV: str(objects)})
    t0 = time.monotonic()
    res = subprocess.run([str(VENV_BIN / "hil-bench"), "suite", *map(str, scenarios), "--core", "c", "--out",
                          str(work), "--jobs", str(jobs)], cwd=ROOT, env=env, capture_output=True, text=True)
    if res.returncode not in (0, 1):
        sys.stderr.write(res.stdout[-4000:] + res.stderr[-2000:])
    last = (res.stdout.strip().splitlines() or ["(no output)"])[-1]
    names = " ".join(s.stem for s in scenarios)
    return res.returncode in (0, 1), [f"in-loop runs: `hil-bench suite --core c` of {len(scenarios)} scenarios "
                                      f"({names}): exit {res.returncode}, {last} ({time.monotonic() - t0:.0f} s)"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=REPORT, help="the report (markdown)")
    ap.add_argument("--jobs", type=int, default=2, help="pytest workers for the C tests, parallel in-loop runs")
    ap.add_argument("--no-loop", action="store_true", help="only the tests, no in-loop runs")
    ap.add_argument("--scenario", type=Path, action="append", default=None,
                    help="in-loop run of this scenario only (repeatable; default every configs/scenarios/*.toml)")
    args = ap.parse_args(argv)
    shutil.rmtree(BUILD, ignore_errors=True)
    objects = BUILD / "objects"
    (objects / "tests").mkdir(parents=True)
    (objects / "loop").mkdir()
    tests = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "tests").glob("test_c_*.py"))
    tests += LOOP_TESTS
    ok, note = run_tests(objects / "tests", args.jobs, tests)
    notes = [note]
    loop = None
    if args.no_loop:
        notes.append("in-loop runs: not run (--no-loop)")
    elif not core_c_available():
        notes.append("in-loop runs: not run (`governor-fw run` has no `--core c` in this tree)")
    else:
        scen = args.scenario or sorted((ROOT / "configs" / "scenarios").glob("*.toml"))
        ok_loop, loop_notes = run_scenarios(objects / "loop", [s.resolve() for s in scen], BUILD / "runs", args.jobs)
        ok = ok and ok_loop
        notes += loop_notes
        loop = objects / "loop"
    sources = firmware_sources()
    gcovr(objects, ROOT, BUILD / "gcovr.json", sources)
    files = parse(BUILD / "gcovr.json", ROOT, sources)
    if loop is not None:      # the in-loop runs alone: a column of their own
        gcovr(loop, ROOT, BUILD / "gcovr_loop.json", sources)
        for f, lf in zip(files, parse(BUILD / "gcovr_loop.json", ROOT, sources)):
            f.loop_percent = lf.percent if lf.built else None
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(markdown(files, notes))
    print("\n".join(notes))
    print(summary(files))
    print(f"report: {args.out}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
