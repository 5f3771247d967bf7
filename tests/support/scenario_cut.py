"""A shipped scenario cut to its first D seconds: for slow machines (the SocketCAN VM runs
Python several times slower), keeping what lies inside the cut exactly as shipped.

Events after D are dropped, criteria whose window starts at or after D (or that judge the
end of the whole run, or the settled end of a window that D clips) are dropped, and any other
window that runs past D ends at D. Plant and parameter paths become absolute so the cut can
live anywhere."""
from __future__ import annotations

import tomllib
from pathlib import Path


# metrics that need the settled end of their window (hil/bench/criteria.py)
WINDOW_END_METRICS = frozenset(("final_value", "overshoot", "overshoots", "peaks_above", "settling_time",
                                "settling_ratio", "rise_time", "droop_error", "permanent_droop", "dead_band",
                                "nonlinearity"))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def cut_scenario(src: Path, duration: float, dst: Path) -> Path:
    """Write ``src`` cut to ``duration`` s as ``dst``; returns ``dst``."""
    src = Path(src)
    data = tomllib.loads(src.read_text(encoding="utf-8"))
    head = dict(data["scenario"])
    for key in ("plant", "params"):
        if key in head:
            head[key] = str((src.parent / head[key]).resolve())
    head["duration"] = float(duration)
    head["name"] = f"{head.get('name', src.stem)}_cut{duration:g}"
    lines = ["[scenario]"] + [f"{k} = {_toml_value(v)}" for k, v in head.items()]
    if data.get("param"):
        lines += ["", "[param]"] + [f"{k} = {_toml_value(v)}" for k, v in data["param"].items()]
    for ev in data.get("event", []):
        if ev["t"] <= duration:
            lines += ["", "[[event]]"] + [f"{k} = {_toml_value(v)}" for k, v in ev.items()]
    kept = 0
    for cr in data.get("criterion", []):
        if cr.get("from", 0.0) >= duration or ("from" not in cr and cr.get("to", 1e300) > duration):
            continue          # about a later phase, or about the end of the whole run
        cr = dict(cr)
        if cr.get("to", 1e300) > duration:
            if cr["metric"] in WINDOW_END_METRICS:
                continue      # judged on where the window ends: meaningless on a clipped one
            cr["to"] = float(duration)
        lines += ["", "[[criterion]]"] + [f"{k} = {_toml_value(v)}" for k, v in cr.items()]
        kept += 1
    if not kept:
        raise ValueError(f"{src}: no criterion starts before {duration:g} s")
    dst = Path(dst)
    dst.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return dst
