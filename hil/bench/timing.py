"""Did the bench keep time? Each process's own timing figures, copied from its log into run.json
"timing", shown in report.md, and the verdict "invalid" when the bench could not keep time
(DESIGN.md "Verdicts").

* realtime: a missed cycle in either process (the firmware skipped a tick whose deadline had
  passed by a whole period, or the plant never got a SYNC), or a wake-up later than the
  scenario's ``realtime_late_limit`` (default T/4): the run says nothing about the governor;
* lockstep: simulated time does not depend on the wall clock, except through the firmware's
  wall-clock watchdog; a trip of it turns the run into an emergency stop that a stalled machine
  can cause as well as a hung control task, so it is "invalid" too (a real hang trips in every
  run: rerun it);
* realtime without the firmware's timing line (a firmware that is not ours, or one that died):
  the run cannot show that it kept time.

A run judged invalid exits 2 like an error: neither pass nor fail is a statement about the
governor then. The reason names the bench.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

FIRMWARE_TIMING = "governor-fw run: timing "
FIRMWARE_C_TIMING = "governor-fw-c: timing "   # the C build's line (governor_fw/c/host/main.c)
PLANT_SUMMARY = "hil-plant node: {"
PROCESSES = ("firmware", "plant")
REPORT_ALARMS = 200   # rows of the alarm table in report.md (all of them in run.json)


def _last_json(text: str, prefix: str, skip: int) -> dict[str, Any] | None:
    """The JSON of the last line starting with ``prefix`` (``skip`` characters before the JSON)."""
    for line in reversed(text.splitlines()):
        if line.startswith(prefix):
            try:
                value = json.loads(line[skip:])
            except ValueError:
                return None
            return value if isinstance(value, dict) else None
    return None


def read_timing(out: Path) -> dict[str, Any] | None:
    """{"firmware": ..., "plant": ...} from DIR/firmware.log and DIR/plant.log (None: neither)."""
    got: dict[str, Any] = {}
    for name, prefix, skip in (("firmware", FIRMWARE_TIMING, len(FIRMWARE_TIMING)),
                               ("firmware", FIRMWARE_C_TIMING, len(FIRMWARE_C_TIMING)),
                               ("plant", PLANT_SUMMARY, len(PLANT_SUMMARY) - 1)):
        if name in got:
            continue
        try:
            text = (out / f"{name}.log").read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        value = _last_json(text, prefix, skip)
        if name == "plant" and value is not None:
            value = value.get("timing")
        if value is not None:
            got[name] = value
    return got or None


def invalid_reasons(run_info: dict[str, Any] | None, late_limit: float) -> list[str]:
    """Why the bench could not keep time (module doc); [] when it did or nothing says otherwise.
    ``late_limit``: the scenario's bound, wall s."""
    if not run_info:
        return []
    timing = run_info.get("timing") or {}
    reasons = []
    if run_info.get("mode") == "realtime":
        if run_info.get("firmware") in ("python", "c") and "firmware" not in timing:
            reasons.append("the firmware's timing figures are missing (firmware.log has no timing line)")
        for name in PROCESSES:
            t = timing.get(name)
            if not t:
                continue
            if t.get("missed_cycles"):
                reasons.append(f"{name}: {t['missed_cycles']} missed cycle(s)")
            worst = t.get("lateness_max_us")
            if worst is not None and worst > late_limit * 1e6:
                reasons.append(f"{name}: wake-up {worst / 1000:.3g} ms late, beyond the scenario's "
                               f"{late_limit * 1000:g} ms ({t.get('late_cycles', 0)} late cycle(s))")
    elif (timing.get("firmware") or {}).get("watchdog_trips"):
        reasons.append("lockstep: the firmware's wall-clock watchdog tripped (a stalled machine or a hung "
                       "control task; simulated time does not explain it)")
    return reasons


def invalid_reason(reasons: list[str]) -> str:
    return "the bench could not keep time, not the governor: " + "; ".join(reasons)


def _us(v: Any) -> str:
    return "—" if v is None else f"{v:.0f}"


def report_section(run_info: dict[str, Any] | None) -> list[str]:
    """report.md "## Timing": per process lateness p50 / p99 / max, missed and late cycles, the
    hardening steps; then every alarm raised and cleared, with its simulated and wall time."""
    timing = (run_info or {}).get("timing")
    if not timing:
        return []
    lines = ["## Timing", ""]
    rows = [(n, timing[n]) for n in PROCESSES if n in timing and "lateness_max_us" in timing[n]]
    if rows:
        lines += ["| process | lateness p50 | p99 | max | limit | missed cycles | late cycles |",
                  "|---|---|---|---|---|---|---|"]
        for name, t in rows:
            lines.append(f"| {name} | {_us(t.get('lateness_p50_us'))} us | {_us(t.get('lateness_p99_us'))} us "
                         f"| {_us(t.get('lateness_max_us'))} us | {_us(t.get('late_limit_us'))} us "
                         f"| {t.get('missed_cycles', 0)} | {t.get('late_cycles', 0)} |")
        lines.append("")
        for name, t in rows:
            steps = t.get("realtime") or {}
            if steps:
                lines.append(f"- {name} realtime: " + "; ".join(f"{k} {v}" for k, v in steps.items()))
        lines.append("")
    fw = timing.get("firmware") or {}
    if fw.get("watchdog_trips"):
        lines += [f"- firmware watchdog trips: {fw['watchdog_trips']}", ""]
    alarms = fw.get("alarms")
    if alarms is not None:
        lines += [f"### Alarms ({len(alarms)} changes" + (f", {fw['alarms_not_kept']} more not kept"
                                                           if fw.get("alarms_not_kept") else "") + ")", ""]
        if alarms:
            lines += ["| t (simulated s) | wall s | word | raised | cleared |", "|---|---|---|---|---|"]
            for a in alarms[:REPORT_ALARMS]:
                lines.append(f"| {a['t']:g} | {a['wall_s']:.3f} | {a['word']} | {a.get('raised', '')} "
                             f"| {a.get('cleared', '')} |")
            if len(alarms) > REPORT_ALARMS:
                lines.append(f"\n{len(alarms) - REPORT_ALARMS} more in run.json \"timing\" and firmware.log")
        else:
            lines.append("none raised")
        lines.append("")
    return lines
