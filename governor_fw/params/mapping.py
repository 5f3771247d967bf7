"""Parameter table -> the records the firmware parts are built from.

``governor_config(values, period)`` builds the control law's
:class:`GovernorConfig` from the ``target="governor"`` entries (scalars by
``field``; ``adaptive_table.*`` / ``cam.*`` indexed entries into an
:class:`AdaptiveGainTable` / :class:`KaplanCam`).  ``settings(values,
target)`` returns ``{field: value}`` for the other targets (``hal``,
``kernel``, ``link``, ``params``).  Run in the super-loop's background work
(it allocates), never inside the control tick.
"""

from __future__ import annotations

from dataclasses import fields

from governor_fw.control.adaptive import AdaptiveGainTable
from governor_fw.control.cam import KaplanCam
from governor_fw.control.governor import GovernorConfig
from governor_fw.params.table import (ADT_HEADS, ADT_POWERS, CAM_GATES, CAM_HEADS, PARAMS)

__all__ = ["governor_config", "settings", "BOOL_FIELDS"]

_CFG_FIELDS = {f.name: f for f in fields(GovernorConfig)}
BOOL_FIELDS = frozenset(name for name, f in _CFG_FIELDS.items() if isinstance(f.default, bool))
_GOV = tuple((i, d) for i, d in enumerate(PARAMS) if d.target == "governor")


def _grid(n0: int, n1: int) -> list[list[float]]:
    return [[0.0] * n1 for _ in range(n0)]


def governor_config(values, period: float = 0.02) -> GovernorConfig:
    """values (indexed like PARAMS) -> a validated GovernorConfig (ValueError names the field)."""
    kw: dict[str, object] = {"period": float(period)}
    adt = {"heads": [0.0] * len(ADT_HEADS), "powers": [0.0] * len(ADT_POWERS),
           "kp": _grid(len(ADT_HEADS), len(ADT_POWERS)), "ki": _grid(len(ADT_HEADS), len(ADT_POWERS)),
           "kd": _grid(len(ADT_HEADS), len(ADT_POWERS))}
    cam = {"gates": [0.0] * len(CAM_GATES), "heads": [0.0] * len(CAM_HEADS),
           "blade": _grid(len(CAM_GATES), len(CAM_HEADS))}
    cam_on = False
    for i, d in _GOV:
        v = values[i]
        if d.field == "cam":
            cam_on = bool(v)
            continue
        table, _, part = d.field.partition(".")
        if part:
            dest = (adt if table == "adaptive_table" else cam)[part]
            if len(d.index) == 1:
                dest[d.index[0]] = float(v)
            else:
                dest[d.index[0]][d.index[1]] = float(v)
            continue
        if d.field in BOOL_FIELDS:
            kw[d.field] = bool(v)
        elif d.ptype == "float32":
            kw[d.field] = float(v)
        else:
            kw[d.field] = int(v)
    kw["adaptive_table"] = AdaptiveGainTable(adt["heads"], adt["powers"], adt["kp"], adt["ki"], adt["kd"])
    kw["cam"] = KaplanCam(cam["gates"], cam["heads"], cam["blade"]) if cam_on else None
    return GovernorConfig(**kw).validate()


def settings(values, target: str) -> dict[str, float | int]:
    """{field: value} of the parameters of one target ("hal", "kernel", "link", "params")."""
    return {d.field: values[i] for i, d in enumerate(PARAMS) if d.target == target}
