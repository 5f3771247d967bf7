"""`hil-bench report DIR`: re-judge and re-plot a recorded run without rerunning it.

Reads DIR/scenario.toml (the copy the run saved, with its plant and
parameter files beside it) and DIR/trace.csv; writes metrics.json, the
PNG plots and report.md, whatever the trace holds: a criterion that cannot be
computed is an error row with its reason, a run that cannot be judged at all is
verdict error with the reason, a run whose bench could not keep time is verdict invalid
(hil/bench/timing.py). Exit status 0 pass, 1 fail, 2 error or invalid.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from hil.bench import audit
from hil.bench import criteria as C
from hil.bench import files
from hil.bench import timing as T
from hil.bench.tracefile import TraceFileError, numeric, read_csv
from hil.scenario import Scenario, ScenarioError, load_scenario

# 2 for both: neither an error nor an invalid run (the bench could not keep time) judges the governor
EXIT = {"pass": 0, "fail": 1, "error": 2, "invalid": 2}
# what `report` reads in a run directory (the copies `run` made, and what the run recorded)
READ_FILES = ("scenario.toml", "plant.toml", "params_defaults.parm", "trace.csv", "run.json")


def read_parm_values(path: Path | None) -> dict[str, float]:
    """NAME VALUE lines of a .parm defaults file (numbers only; enum names are skipped)."""
    out: dict[str, float] = {}
    if path is None:
        return out
    try:
        text = files.read_regular_text(path, "parameter defaults file")
    except files.RunFileError as exc:
        raise ScenarioError(str(exc)) from exc
    for raw in text.splitlines():
        fields = raw.split("#", 1)[0].replace(",", " ").split()
        if len(fields) == 2:
            try:
                out[fields[0]] = float(fields[1])
            except ValueError:
                pass
    return out


def param_values(scenario: Scenario) -> dict[str, float]:
    """Parameter values known to the bench: the params file, overridden by the scenario's [param] table."""
    values = read_parm_values(scenario.params)
    values.update(scenario.param_overrides)
    return values


def load_checked(path: str | Path) -> tuple[Scenario, list[C.Criterion]]:
    """Scenario + validated criteria; ScenarioError (file:line) on any problem."""
    scenario = load_scenario(path)
    from hil.bench.link import COMMANDS  # firmware-side commands the ground link can send
    for e in scenario.firmware_events():
        if e.action == "command" and e.fields["name"] not in COMMANDS:
            raise ScenarioError(f"{scenario.path}:{e.line}: command {e.fields['name']!r}: the bench sends only "
                                f"{', '.join(COMMANDS)} (MAV_CMD_USER_1..5, docs/MAVLINK.md)")
    crits = C.parse_criteria(scenario, param_values(scenario))
    if not crits:
        raise ScenarioError(f"{scenario.path}: the scenario has no [[criterion]]: nothing to judge")
    return scenario, crits


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    return obj


def write_json(path: Path, obj: Any) -> None:
    files.atomic_write_text(path, json.dumps(_json_safe(obj), indent=2, allow_nan=False) + "\n")


def error_metrics(name: str, reason: str, criteria: list | None = None) -> dict[str, Any]:
    return {"scenario": name, "verdict": "error", "reason": reason, "criteria": criteria or []}


def _fmt(v: Any, unit: str = "") -> str:
    if v is None:
        return "—"
    if isinstance(v, list):
        return " .. ".join(_fmt(x) for x in v)
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def write_report(out: Path, scenario: Scenario | None, result: dict[str, Any], pngs: list[Path],
                 run_info: dict[str, Any] | None) -> Path:
    lines = [f"# Bench run: {result.get('scenario', '?')}", ""]
    if scenario is not None and scenario.description:
        lines += [scenario.description, ""]
    verdict = result["verdict"].upper()
    modified = audit.verdict_words(run_info)   # a change from outside the scenario (audit trail)
    lines += [f"**Verdict: {verdict}**" + (f" — {result['reason']}" if result.get("reason") else "")
              + (f" — **{modified}**" if modified else ""), ""]
    if scenario is not None:
        lines += [f"Plant `{scenario.plant.name}`, {scenario.duration:g} s simulated, T = {scenario.period * 1000:g} ms"
                  + (f", parameters `{scenario.params.name}`" if scenario.params else "")
                  + (", overrides " + ", ".join(f"`{k}={v:g}`" for k, v in scenario.param_overrides.items())
                     if scenario.param_overrides else ""), ""]
    if result.get("criteria"):
        lines += ["| criterion | value | limit | unit | margin | result | source of the limit |",
                  "|---|---|---|---|---|---|---|"]
        for r in result["criteria"]:
            bound = {"max": "≤ ", "min": "≥ "}.get(r.get("bound", ""), "")
            res = "pass" if r.get("passed") else ("ERROR" if r.get("error") else "**FAIL**")
            value = _fmt(r.get("value"))
            if r.get("values"):
                value += " (" + ", ".join(_fmt(v) for v in r["values"]) + ")"
            if r.get("note"):
                value += f" ({r['note']})"
            if r.get("error"):
                value += f" ({r['error']})".replace("|", "/")
            margin = _fmt(r.get("margin"))
            if r.get("margin_rel") is not None:
                margin += f" ({r['margin_rel'] * 100:.0f} %)"
            lines.append(f"| {r['name']} | {value} | {bound}{_fmt(r.get('limit'))} | {r.get('unit', '')} | {margin} "
                         f"| {res} | {r.get('source', '').replace('|', '/')} |")
        lines.append("")
    for note in result.get("notes", []):
        lines += [f"- note: {note}"]
    if result.get("notes"):
        lines.append("")
    for p in pngs:
        lines += [f"![{p.stem}]({p.name})", ""]
    lines += audit.report_section(run_info)
    lines += T.report_section(run_info)
    if run_info:
        lines += ["## Run", ""]
        for key in ("firmware", "mode", "bus", "speedup", "wall_time_s", "started"):
            if key in run_info:
                lines.append(f"- {key}: {run_info[key]}")
        build = run_info.get("firmware_build")
        if build:
            lines.append(f"- firmware build: the C build `{build.get('program')}` ({build.get('version', '?')}), "
                         f"`{build.get('path')}`, SHA-256 {build.get('sha256')}")
        for proc in run_info.get("processes", []):
            lines.append(f"- `{proc.get('name')}` exit {proc.get('exit_code')}: `{' '.join(proc.get('argv', []))}`")
        for ev in run_info.get("firmware_events", []):
            what = f"{ev.get('action')} {ev.get('name')}" + (f" = {ev['value']:g}" if isinstance(ev.get("value"), (int, float)) else "")
            lines.append(f"- MAVLink event at t = {ev.get('t'):g} s: {what}, "
                         f"{'accepted' if ev.get('accepted') else '**refused**'} (firmware time {ev.get('ack_sim_t'):g} s)")
        for note in run_info.get("notes", []):
            lines.append(f"- note: {note}")
        lines.append("")
    path = out / "report.md"
    files.atomic_write_text(path, "\n".join(lines))
    return path


def judge_dir(out: Path, run_info: dict[str, Any] | None = None) -> dict[str, Any]:
    """Judge DIR/trace.csv against DIR/scenario.toml, plot, write metrics.json and report.md."""
    out = Path(out)
    scenario = None
    pngs: list[Path] = []
    try:
        for name in READ_FILES:   # nothing is read through a link out of DIR (writes replace links)
            p = out / name
            if p.is_symlink() and not files.inside(p, out):
                raise files.RunFileError(f"{p}: a link out of the run directory: not followed")
        scenario, crits = load_checked(out / "scenario.toml")
        trace = numeric(read_csv(out / "trace.csv"))
        if "t" not in trace or trace["t"].size < 2:
            raise TraceFileError(f"{out / 'trace.csv'}: fewer than 2 samples recorded")
        result = C.judge(crits, scenario, trace)
        recorded = float(trace["t"][-1])
        if recorded < scenario.duration - 2 * scenario.period - 1e-9:
            result["verdict"] = "error"
            result["reason"] = (f"the trace ends at t = {recorded:g} s, before the scenario's {scenario.duration:g} s"
                                + ("; " + result["reason"] if result.get("reason") else ""))
        try:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")   # NaN or constant traces plot as they are
                # matplotlib is imported only to judge a run: the checks before a run and the
                # namespace switch (the run's first process) start without it
                from hil.bench import plots
                pngs = plots.all_plots(trace, scenario, crits, out)
        except Exception as exc:   # noqa: BLE001 -- a plot that fails is a note, the report is still written
            result.setdefault("notes", []).append(f"plotting failed: {type(exc).__name__}: {exc}")
    except (ScenarioError, TraceFileError, ValueError, OSError) as exc:
        result = error_metrics(scenario.name if scenario else out.name, str(exc))
    except Exception as exc:   # noqa: BLE001 -- the judge never crashes: verdict error with the reason
        result = error_metrics(scenario.name if scenario else out.name, f"the judge failed: {type(exc).__name__}: {exc}")
    if run_info is None:
        try:
            run_info = files.read_run_json(out / "run.json")
        except files.RunFileError as exc:
            result["verdict"] = "error"
            result["reason"] = str(exc) + ("; " + result["reason"] if result.get("reason") else "")
    if run_info and run_info.get("error"):
        # the run itself failed: that is the reason, whatever the partial trace says
        result["verdict"] = "error"
        result["reason"] = run_info["error"] + ("; " + result["reason"] if result.get("reason") else "")
    reasons = T.invalid_reasons(run_info, scenario.late_limit) if scenario is not None else []
    if reasons and result["verdict"] != "error":
        # the bench could not keep time: whatever the criteria say is not the governor's
        judged = result["verdict"]
        result["verdict"] = "invalid"
        result["reason"] = T.invalid_reason(reasons) + f" (the criteria alone: {judged}" + \
            (f", {result['reason']}" if result.get("reason") else "") + ")"
    write_json(out / "metrics.json", result)
    write_report(out, scenario, result, pngs, run_info)
    return result


def summary_lines(result: dict[str, Any]) -> list[str]:
    """Verdict and key figures, one line each (what `make hil` prints)."""
    lines = [f"verdict: {result['verdict'].upper()}" + (f" ({result['reason']})" if result.get("reason") else "")]
    for r in result.get("criteria", []):
        bound = {"max": "<=", "min": ">="}.get(r.get("bound", ""), "in")
        flag = "ok  " if r.get("passed") else ("ERR " if r.get("error") else "FAIL")
        lines.append(f"  {flag} {r['name']:32s} {_fmt(r.get('value')):>10s} {r.get('unit', ''):5s} "
                     f"(limit {bound} {_fmt(r.get('limit'))}, margin {_fmt(r.get('margin'))})")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hil-bench report", description=__doc__.splitlines()[0],
                                 epilog="exit status: 0 pass, 1 fail, 2 error (not a run directory, or a run that "
                                        "could not be judged) or invalid (the bench could not keep time)")
    ap.add_argument("dir", type=Path, help="run directory written by hil-bench run")
    args = ap.parse_args(argv)
    if not (args.dir / "scenario.toml").is_file():
        print(f"hil-bench report: {args.dir}: not a run directory (no scenario.toml)", file=sys.stderr)
        return 2
    result = judge_dir(args.dir)
    for line in summary_lines(result):
        print(line)
    print(f"report: {args.dir / 'report.md'}")
    return EXIT[result["verdict"]]


if __name__ == "__main__":
    sys.exit(main())
