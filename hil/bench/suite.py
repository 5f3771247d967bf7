"""`hil-bench suite DIR_OR_FILES... --out OUT [--jobs N]`: many scenarios in parallel.

Each scenario runs as its own `hil-bench run` process (its own private
network namespace and bus when the bus is udp_multicast; a shared bus such as
socketcan:vcan0 is refused with --jobs > 1) into OUT/<stem>/, without a live
ground station (--gcs none).
A tqdm progress bar counts finished runs; at the end a summary table (also
OUT/summary.md and OUT/summary.json) gives each verdict, the worst margin and
the wall time; `--junit FILE` writes the same verdicts as JUnit XML for a CI system
(hil/bench/junit.py: one testcase per scenario, a failure or an error with its reasons).
Exit status: 0 when all pass, 1 when any fails, 2 when any errors (or a scenario file is invalid: every file is validated before any
run starts).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from tqdm import tqdm

from hil import netns
from hil.bench import c_firmware, files, junit
from hil.bench import report as R
from hil.bench.run import CORE_BUILDS, CORES
from hil.bench.trace_columns import check_signals
from hil.scenario import ScenarioError


def collect(paths: list[Path]) -> list[Path]:
    found: list[Path] = []
    for p in paths:
        if p.is_dir():
            found += sorted(p.glob("*.toml"))
        else:
            found.append(p)
    return found


def worst_margin(metrics: dict[str, Any]) -> tuple[str, float | None]:
    """(criterion, relative margin) of the criterion closest to its limit."""
    best = ("", None)
    for c in metrics.get("criteria", []):
        m = c.get("margin_rel")
        if m is None:
            continue
        if best[1] is None or m < best[1]:
            best = (c["name"], m)
    return best


def run_one(scenario: Path, out: Path, extra: list[str]) -> dict[str, Any]:
    argv = [sys.executable, "-m", "hil.bench.cli", "run", str(scenario), "--out", str(out), "--force", *extra]
    t0 = time.monotonic()
    done = subprocess.run(argv, capture_output=True, text=True)
    wall = time.monotonic() - t0
    metrics: dict[str, Any] = {}
    if (out / "metrics.json").is_file():
        metrics = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    verdict = metrics.get("verdict") or {0: "pass", 1: "fail"}.get(done.returncode, "error")
    name, margin = worst_margin(metrics)
    return {"scenario": scenario.stem, "file": str(scenario), "dir": str(out), "exit_code": done.returncode,
            "verdict": verdict, "reason": metrics.get("reason", "") or (done.stderr.strip().splitlines() or [""])[-1],
            "worst_criterion": name, "worst_margin_rel": margin, "wall_time_s": round(wall, 2),
            "criteria": metrics.get("criteria", [])}


def table(rows: list[dict[str, Any]]) -> list[str]:
    lines = ["| scenario | verdict | closest criterion | its margin | wall s |", "|---|---|---|---|---|"]
    for r in rows:
        m = r["worst_margin_rel"]
        lines.append(f"| {r['scenario']} | {r['verdict'].upper()} | {r['worst_criterion'] or '—'} | "
                     f"{'—' if m is None else f'{m * 100:.0f} %'} | {r['wall_time_s']:.1f} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hil-bench suite", description="run a folder of scenarios in parallel and summarize",
                                 epilog="exit status: 0 every scenario passes, 1 some fail, 2 some error (or a scenario "
                                        "file is invalid, or bad options)")
    ap.add_argument("scenarios", nargs="+", type=Path, help="scenario files or folders of them")
    ap.add_argument("--out", type=Path, required=True, help="folder for the run directories")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parallel runs (default: CPU count)")
    ap.add_argument("--bus", default=None, help="bus spec passed to each run (default: each run's own choice)")
    ap.add_argument("--mode", choices=("lockstep", "realtime"), default="lockstep",
                    help="passed to each run (hil-bench run --mode; default lockstep)")
    ap.add_argument("--speedup", type=float, default=None,
                    help="passed to each run: lockstep pace N x real time (default: each scenario's own)")
    ap.add_argument("--core", choices=CORES, default="python",
                    help="the firmware's control application of every run (hil-bench run --core)")
    ap.add_argument("--c-build", choices=CORE_BUILDS, default="double",
                    help="--core c: the C firmware's arithmetic of every run (hil-bench run --c-build)")
    ap.add_argument("--firmware", choices=("python", "c"), default="python",
                    help="passed to each run: python (`governor-fw run`) or c (the C build `governor-fw-c`: "
                         "SocketCAN only, so --jobs 1; hil-bench run --firmware)")
    ap.add_argument("--junit", type=Path, default=None, metavar="FILE",
                    help="also write the verdicts as JUnit XML to FILE (one testcase per scenario)")
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error("--jobs must be >= 1")
    if args.junit is not None and (args.junit.is_dir() or not args.junit.resolve().parent.is_dir()):
        ap.error(f"--junit {args.junit}: not a file in an existing folder")
    paths = collect(args.scenarios)
    if not paths:
        print(f"hil-bench suite: no scenario files in {', '.join(map(str, args.scenarios))}", file=sys.stderr)
        return 2
    # a scenario that does not validate is that scenario's error row (file:line), the others run
    rows: list[dict[str, Any]] = []
    good = []
    for f in paths:
        try:
            scenario, criteria = R.load_checked(f)
            check_signals(scenario, criteria, R.param_values(scenario))
            if args.firmware == "c":
                c_firmware.check_scenario(scenario)
        except (ScenarioError, ValueError, OSError) as exc:
            print(f"hil-bench suite: {exc}", file=sys.stderr)
            rows.append({"scenario": f.stem, "file": str(f), "dir": "", "exit_code": 2, "verdict": "error",
                         "reason": str(exc), "worst_criterion": "", "worst_margin_rel": None, "wall_time_s": 0.0,
                         "criteria": []})
        else:
            good.append(f)
    stems = [f.stem for f in paths]
    if len(set(stems)) != len(stems):
        print("hil-bench suite: two scenarios share a file name; their run directories would collide", file=sys.stderr)
        return 2
    try:
        bus = args.bus or netns.default_bus_spec()
        kind = netns.parse_bus_spec(bus)["interface"]
    except ValueError as exc:
        print(f"hil-bench suite: --bus: {exc}", file=sys.stderr)
        return 2
    if kind != "udp_multicast" and args.jobs > 1:
        # only udp_multicast gives each run a bus of its own (its private namespace)
        print(f"hil-bench suite: --bus {bus} is one bus shared by every run: parallel runs would mix their frames; "
              "use --jobs 1 or the udp_multicast bus", file=sys.stderr)
        return 2
    if args.firmware == "c":
        try:
            c_firmware.check_run(None, kind)
            c_firmware.program()
        except c_firmware.CFirmwareError as exc:
            print(f"hil-bench suite: {exc}", file=sys.stderr)
            return 2
    args.out.mkdir(parents=True, exist_ok=True)
    extra: list[str] = ["--mode", args.mode, "--gcs", "none", "--bus", bus,  # parallel runs: no live ground station
                        "--firmware", args.firmware]
    if args.core != "python":
        extra += ["--core", args.core]
    if args.c_build != "double":
        extra += ["--c-build", args.c_build]
    if args.speedup is not None:
        extra += ["--speedup", str(args.speedup)]
    t0 = time.monotonic()
    with ThreadPoolExecutor(max_workers=args.jobs) as pool, \
            tqdm(total=len(good), unit="run", desc="hil-bench suite", file=sys.stderr) as bar:
        futures = {pool.submit(run_one, f, args.out / f.stem, extra): f for f in good}
        for fut in as_completed(futures):
            row = fut.result()
            rows.append(row)
            bar.set_postfix_str(f"{row['scenario']}: {row['verdict']}")
            bar.update(1)
    wall = time.monotonic() - t0
    rows.sort(key=lambda r: r["scenario"])
    lines = table(rows)
    counts = {v: sum(r["verdict"] == v for r in rows) for v in ("pass", "fail", "error", "invalid")}
    total = f"{len(rows)} scenarios: {counts['pass']} pass, {counts['fail']} fail, {counts['error']} error" + \
        (f", {counts['invalid']} invalid" if counts["invalid"] else "") + f"; wall time {wall:.1f} s with {args.jobs} job(s)"
    print("\n".join(lines))
    print(total)
    for r in rows:
        if r["verdict"] != "pass":
            where = f" ({r['dir']}/report.md)" if r["dir"] else ""
            print(f"  {r['scenario']}: {r['verdict']}: {r['reason']}{where}")
    files.atomic_write_text(args.out / "summary.md", "# Bench suite\n\n" + "\n".join(lines) + f"\n\n{total}\n")
    R.write_json(args.out / "summary.json", {"wall_time_s": wall, "jobs": args.jobs, "counts": counts, "runs": rows})
    if args.junit is not None:
        junit.write(args.junit, rows, wall)
    if counts["error"] or counts["invalid"]:
        return 2
    return 1 if counts["fail"] else 0


if __name__ == "__main__":
    sys.exit(main())
