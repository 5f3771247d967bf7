"""The audit trail of a bench run: every parameter change and command that reached the firmware,
from the scenario (the bench's own ground link) or from any other ground station (one on the
MAVLink relay, --gcs), with the tick at which it took effect and who sent it.

The firmware tells each accepted PARAM_SET and command in a STATUSTEXT (its
governor_fw/telemetry/audit.py; formats in docs/MAVLINK.md, "Audit"); the bench's link
(hil/bench/link.py) collects them, this module turns them into run.json "audit" and the report's
section, and says when a run was modified from outside its scenario. The bench's link is
system 255 (the firmware's MAV_GCS_SYSID), component BENCH_COMPONENT: a ground station on the
same system has its own component (190 QGroundControl / Mission Planner, 230 MAVProxy).
"""
from __future__ import annotations

import os
import re
from typing import Any

BENCH_COMPONENT = 25     # MAV_COMP_ID_USER1: the bench's scenario player
SCENARIO = "scenario"

# "k150 255/25 set NL_BT=0.6", "k200 255/190 cmd 31013 1[ 0.9]" (the firmware's audit.py)
_TEXT = re.compile(r"^k(\d+) (\d+)/(\d+) (?:set ([A-Za-z0-9_]+)=(\S+)|cmd (\d+) (\S+)(?: (\S+))?)$")


def parse_text(text: str) -> dict[str, Any] | None:
    """One audit STATUSTEXT -> {tick, system, component, what, name | command, value[, value2]}; None
    for any other text."""
    m = _TEXT.match(text)
    if m is None:
        return None
    tick, sysid, compid, name, value, command, p1, p2 = m.groups()
    out: dict[str, Any] = {"tick": int(tick), "system": int(sysid), "component": int(compid)}
    try:
        if name is not None:
            out.update(what="param", name=name, value=float(value))
        else:
            out.update(what="command", command=int(command), value=float(p1))
            if p2 is not None:
                out["value2"] = float(p2)
    except ValueError:
        return None
    return out


def _command_name(command: int, named: dict[str, int]) -> str:
    """The scenario's name of a command (user_1..5), else MAVLink's (MAV_CMD_...), else its number."""
    for name, cid in named.items():
        if cid == command:
            return name
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil   # here: judging a run without commands, and the checks, need no MAVLink
    entry = mavutil.mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else str(command)


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-5 * max(1.0, abs(b))   # the audit text carries 6 significant digits


def trail(texts: list[dict[str, Any]], period: float, sent: list[dict[str, Any]], named: dict[str, int],
          bench_system: int = 255, bench_component: int = BENCH_COMPONENT) -> list[dict[str, Any]]:
    """run.json "audit": one entry per audit text, in the order the firmware sent them:
    {tick, t, source, what, name, value}; ``source`` "scenario" for what the bench's own link sent
    (matched to its event: ``line``, the event's ``t`` as ``scheduled_t``), else "ground station S/C".
    ``sent``: the link's log of the events it played; ``named``: the scenario's command names."""
    unmatched = list(sent)
    out = []
    for e in texts:
        name = e["name"] if e["what"] == "param" else _command_name(e["command"], named)
        entry: dict[str, Any] = {"tick": e["tick"], "t": round(e["tick"] * period, 9),
                                 "source": f"ground station {e['system']}/{e['component']}",
                                 "what": e["what"], "name": name, "value": e["value"]}
        if "value2" in e:
            entry["value2"] = e["value2"]
        if (e["system"], e["component"]) == (bench_system, bench_component):
            entry["source"] = SCENARIO
            for ev in unmatched:
                if ev.get("action") == e["what"] and ev.get("name") == name and ev.get("accepted") \
                        and _close(e["value"], float(ev.get("value") or 0.0)):
                    unmatched.remove(ev)
                    entry["scheduled_t"] = ev["t"]
                    if "line" in ev:
                        entry["line"] = ev["line"]
                    ev["applied_tick"] = e["tick"]
                    break
        out.append(entry)
    return out


def from_outside(audit: list[dict[str, Any]] | None) -> list[dict[str, Any]]:
    """The audit entries that did not come from the scenario."""
    return [e for e in audit or [] if e.get("source") != SCENARIO]


def _what(e: dict[str, Any]) -> str:
    value = f"{e['value']:g}" + (f", {e['value2']:g}" if "value2" in e else "")
    return f"{e['name']} = {value}" if e["what"] == "param" else f"command {e['name']} {value}"


def verdict_words(run_info: dict[str, Any] | None) -> str:
    """"judged on a modified run: ..." when a change came from outside the scenario, else ""."""
    outside = from_outside((run_info or {}).get("audit"))
    if not outside:
        return ""
    first = outside[0]
    more = f" and {len(outside) - 1} more" if len(outside) > 1 else ""
    return (f"judged on a modified run: {len(outside)} change(s) from outside the scenario "
            f"({_what(first)} at tick {first['tick']} from {first['source']}{more}; see the audit trail)")


def report_section(run_info: dict[str, Any] | None) -> list[str]:
    """The report's "Audit trail" section (markdown lines), or none when the run recorded no trail."""
    info = run_info or {}
    audit = info.get("audit")
    if audit is None:
        return []
    lines = ["## Audit trail", "",
             "Every parameter change and command the firmware accepted during the run, at the tick of the "
             "first control task that saw it (the firmware's audit texts, docs/MAVLINK.md \"Audit\").", ""]
    if not audit:
        lines += ["None.", ""]
    else:
        lines += ["| tick | t (s) | source | change |", "|---|---|---|---|"]
        for e in audit:
            source = e["source"] if e["source"] != SCENARIO else \
                "scenario" + (f" (line {e['line']})" if "line" in e else "")
            lines.append(f"| {e['tick']} | {e['t']:g} | {source if e['source'] == SCENARIO else '**' + source + '**'} "
                         f"| {_what(e)} |")
        lines.append("")
    if info.get("audit_not_kept"):
        lines += [f"{info['audit_not_kept']} more audit text(s) not kept (the bench keeps the first entries).", ""]
    dropped = ((info.get("mavlink") or {}).get("firmware_link_counters") or {}).get("status_dropped")
    if dropped:
        lines += [f"The firmware dropped {dropped} status text(s) (its queue was full): the trail may be incomplete.",
                  ""]
    return lines
