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
from governor_fw.control.governor import RECONFIGURABLE_FIELDS, GovernorConfig
from governor_fw.params.table import (ADT_HEADS, ADT_POWERS, CAM_GATES, CAM_HEADS, PARAMS)

__all__ = ["governor_config", "settings", "BOOL_FIELDS", "LIVE_FIELDS", "live_kind", "validator", "apply_live"]

_CFG_FIELDS = {f.name: f for f in fields(GovernorConfig)}
BOOL_FIELDS = frozenset(name for name, f in _CFG_FIELDS.items() if isinstance(f.default, bool))
_GOV = tuple((i, d) for i, d in enumerate(PARAMS) if d.target == "governor")
_DEFAULTS = tuple(d.default for d in PARAMS)


def _grid(n0: int, n1: int) -> list[list[float]]:
    return [[0.0] * n1 for _ in range(n0)]


def governor_config(values, period: float = 0.02) -> GovernorConfig:
    """A ParamStore (or values indexed like PARAMS) -> a validated GovernorConfig.

    ValueError names the GovernorConfig field (cross-field rules of the law).
    """
    values = getattr(values, "values", values)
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
    """{field: value} of the parameters of one target ("hal", "kernel", "link", "params");
    ``values`` a ParamStore, values indexed like PARAMS, or None (the table's defaults)."""
    values = _DEFAULTS if values is None else getattr(values, "values", values)
    return {d.field: values[i] for i, d in enumerate(PARAMS) if d.target == target}


# GovernorConfig fields a running law takes over at its next tick through its public
# GovernorLaw.reconfigure(config) (limits, thresholds, droops, dead bands, gain sets through
# the kernels' bumpless set_gains, the adaptive table); the others wait for the next boot.
LIVE_FIELDS = frozenset(RECONFIGURABLE_FIELDS)
# the gain sets among them (re-applied through the kernels' bumpless set_gains)
GAIN_FIELDS = (("no_load", ("no_load_temporary_droop", "no_load_dashpot_time", "no_load_acceleration_time")),
               ("grid", ("temporary_droop", "dashpot_time", "acceleration_time")),
               ("power", ("power_temporary_droop", "power_dashpot_time", "power_acceleration_time")))
# parameters that act through a law command (bumpless take-over inside the law)
COMMAND_PARAMS = ("GOV_ALGO", "ADT_ENABLE")


def live_kind(d) -> str:
    """How a change of parameter ``d`` takes effect in a running firmware:
    ``live`` (next tick), ``command`` (posted to the law as a command), ``boot`` (next boot)."""
    if d.target in ("link", "params"):
        return "boot" if d.name == "MAV_SYSID" else "live"
    if d.target != "governor":
        return "boot"
    if d.name in COMMAND_PARAMS:
        return "command"
    field = d.field.split(".")[0]
    if field in LIVE_FIELDS or any(field in names for _s, names in GAIN_FIELDS):
        return "live"
    return "boot"


def validator(period: float):
    """A ParamStore.validator: refuse a value set the control law's own rules reject."""
    def check(values) -> str:
        try:
            governor_config(values, period)
        except ValueError as exc:
            return str(exc)
        return ""
    return check


def apply_live(law, store) -> None:
    """Super-loop background: carry the live parameters into a running GovernorLaw.

    Builds the GovernorConfig of the store at the law's period and hands it to
    ``law.reconfigure`` (validated first; a ValueError leaves the law as it was;
    the next tick takes over the live fields bumplessly, the boot fields wait
    for the next boot).
    """
    law.reconfigure(governor_config(store, law.config.period))
