"""Parameter table, EEPROM emulation and ``.parm`` defaults files.

    from governor_fw.params import ParamStore, PARAMS
    store = ParamStore.boot("var/eeprom.bin", "configs/params/default.parm")
    store.get("GC_BT"); store.set("GC_BT", 0.6) -> (ok, reason)
    store.service(now)      # super-loop background work: debounced atomic save
    config, faults, messages = boot_config(store, period)   # the law's config at boot (boot.py)
"""

from governor_fw.params.parmfile import ParmError, load_parm, parse_parm
from governor_fw.params.store import (FAULT_EEPROM_CORRUPT, FAULT_EEPROM_INVALID, FAULT_EEPROM_MISSING,
                                      FAULT_EEPROM_WRITE, FAULT_LATCHED, FAULT_NAMES, FAULT_REPORTED,
                                      ParamStore)
from governor_fw.params.table import COUNT, ENUM, FLOAT, INDEX, INT, PARAMS, ParamDef, find

__all__ = ["ParamStore", "ParamDef", "PARAMS", "INDEX", "COUNT", "FLOAT", "INT", "ENUM", "find",
           "ParmError", "load_parm", "parse_parm", "FAULT_EEPROM_MISSING", "FAULT_EEPROM_CORRUPT",
           "FAULT_EEPROM_INVALID", "FAULT_EEPROM_WRITE", "FAULT_NAMES", "FAULT_REPORTED", "FAULT_LATCHED",
           "boot_config"]


def boot_config(store, period):
    """The control law's GovernorConfig at boot -> (config, faults, messages); see params/boot.py."""
    from governor_fw.params.boot import boot_config as _boot_config   # imports the control law
    return _boot_config(store, period)
