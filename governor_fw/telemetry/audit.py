"""The audit texts: one STATUSTEXT (NOTICE) for every accepted PARAM_SET and every accepted
command that acts on the unit, naming the tick of the first control task that sees it and the
sender (system/component), so that a ground station or the bench can log who changed what,
when (docs/MAVLINK.md, "Audit"). Formats, within STATUSTEXT's 50 characters:

    k150 255/25 set NL_BT=0.6            PARAM_SET (the value as stored, 6 significant digits)
    k200 255/190 cmd 31013 1             COMMAND_LONG id, param1 (and param2 where it is used)

hil/bench/link.py parses them (its own pattern: the firmware and the bench never import
each other; tests/test_bench_audit.py runs both ends).
"""

from __future__ import annotations

__all__ = ["param_text", "command_text"]


def param_text(tick: int, sysid: int, compid: int, name: str, value: float) -> str:
    return f"k{tick} {sysid}/{compid} set {name}={value:.6g}"


def command_text(tick: int, sysid: int, compid: int, command: int, param1: float, param2: float | None) -> str:
    text = f"k{tick} {sysid}/{compid} cmd {command} {param1:.6g}"
    return text if param2 is None else f"{text} {param2:.6g}"
