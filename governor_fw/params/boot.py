"""Boot path of the control-law configuration: stored values the law refuses fall back to defaults.

    store = ParamStore.boot(eeprom_path, parm_path)
    config, faults, messages = boot_config(store, period)
    for text in messages: print(f"governor-fw run: {text}", file=sys.stderr)

The parameter table checks each value and its cross-parameter rules when it
is set, but the control law's own rules (``GovernorConfig.validate``) depend
on the control period the firmware boots with: a set saved at T = 20 ms can
be refused at T = 10 ms (e.g. the derivative on the stroke droop,
b_p Kp T_D / T >= 1/2).  Rather than refusing to boot, the firmware boots on
defaults for the offending values, raises a fault and says so:

1. the ConfigFieldError names a GovernorConfig field (``.field``); the EEPROM-saved parameters
   mapped to that field go back to their defaults (defaults file, else the
   table) and the build is retried (each field once);
2. if that is not enough (the same field again, or no saved parameter maps
   to it), every governor parameter saved in the EEPROM goes back to its
   default;
3. if the defaults themselves are refused, that is a configuration error of
   the defaults file (or of the period): ValueError naming the file and the
   field, no boot.

Every fallback sets FAULT_EEPROM_INVALID (reported as PARAMS_FAULT, latched
until a fault reset or a save, see store.py), queues a STATUSTEXT, and
returns a message naming the EEPROM file, the parameter, its refused value
and the default used.  The reverted values are what the store then holds
(what a ground station reads back); their saved records are forgotten, so
the next save writes the image without them.  Run at boot only (allocates).
"""

from __future__ import annotations

from governor_fw.control.config import ConfigFieldError
from governor_fw.params.mapping import governor_config
from governor_fw.params.store import FAULT_EEPROM_INVALID, SEV_ERROR, ParamStore
from governor_fw.params.table import PARAMS

__all__ = ["boot_config"]

_GOV = tuple((i, d) for i, d in enumerate(PARAMS) if d.target == "governor")


def _saved_differing(store: ParamStore, field: str | None) -> list[int]:
    return [i for i, d in _GOV if store.saved[i] and store.values[i] != store.defaults[i]
            and (field is None or d.field.split(".")[0] == field)]


def boot_config(store: ParamStore, period: float):
    """-> (GovernorConfig, store faults, [messages]).  ValueError when even the defaults are refused."""
    messages: list[str] = []
    eeprom = store.path or "(no EEPROM)"
    tried: set[str | None] = set()
    for _ in range(len(_GOV) + 2):
        try:
            config = governor_config(store, period)
            return config, store.faults, messages
        except ValueError as exc:
            reason = str(exc)
            # a rule of the law names its field; any other refusal (a table, the cam) names none
            field = exc.field if isinstance(exc, ConfigFieldError) else None
            if field == "period":
                raise ValueError(f"control period {period!r} s: {reason}") from None
            idx = _saved_differing(store, field) if field is not None and field not in tried else []
            if not idx:
                idx = _saved_differing(store, None)
                if not idx:
                    where = store.parm_path or "table defaults"
                    raise ValueError(f"{where}: the defaults are refused by the control law at "
                                     f"T = {period:g} s: {reason}") from None
            tried.add(field)
            for i in idx:
                d = PARAMS[i]
                bad = store.values[i]
                store.revert(i)
                messages.append(f"{eeprom}: {d.name} = {bad:g} refused by the control law at T = {period:g} s "
                                f"({reason}); booted with its default {store.values[i]:g}")
                store.say(SEV_ERROR, f"EEPROM {d.name} refused at T={period * 1000:g}ms")
            store.faults |= FAULT_EEPROM_INVALID
            store.say(SEV_ERROR, "EEPROM: refused values on defaults")
    raise ValueError(f"{eeprom}: no configuration the control law accepts")  # pragma: no cover
