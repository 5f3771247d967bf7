"""Parameter store: the live values, their origin, and the EEPROM emulation.

Value precedence at boot (ArduPilot semantics): a value saved in the EEPROM
wins; a parameter never saved takes the defaults file (``.parm``) value if
the file names it, else the table default.  A missing, truncated or
corrupted EEPROM boots on defaults (+ defaults file) with a fault bit set
and a status message queued; the next background save moves the bad image
aside to ``<path>.bad`` and writes a fresh one (nothing touches the file before).

Fault rule (``faults``; ``FAULT_REPORTED`` = the bits the firmware reports as
PARAMS_FAULT):

* ``FAULT_EEPROM_MISSING``: no image (first boot, or the file was deleted):
  one STATUSTEXT "EEPROM missing (first boot): defaults"; not a reported
  fault; the bit clears at the first successful save (the background formats
  a fresh image ``PARAM_SAVE_S`` after boot).
* ``FAULT_EEPROM_CORRUPT`` (unreadable, truncated, bad magic/version/record
  size, CRC) and ``FAULT_EEPROM_INVALID`` (a record dropped: unknown name,
  wrong type, out of range, inconsistent; or a value the control law refuses
  at the running period, see ``params.boot_config``): reported and *latched*:
  they stay raised, also after the background rewrote the image, until the
  operator acts -- a fault reset (:meth:`ParamStore.reset_faults`, which the
  MAVLink link calls on a fault / e-stop reset) or a successful save of the
  operator's own changes (an accepted PARAM_SET, a wipe, an explicit
  ``save(acknowledge=True)`` such as MAV_CMD_PREFLIGHT_STORAGE).
* ``FAULT_EEPROM_WRITE``: the last save failed (retried every 5 s); reported
  while it lasts, cleared by the next successful save.

Writes are debounced and done only from :meth:`ParamStore.service` (the
super-loop's background work, never the control tick): a change marks the
store dirty; once no parameter changed for ``PARAM_SAVE_S`` (firmware time)
the saved values are written atomically.  A value written equal to the
saved one writes nothing.

Explicit saves (MAV_CMD_PREFLIGHT_STORAGE) are coalesced: :meth:`ParamStore.request_save`
writes at once only when the last write is at least ``SAVE_MIN_INTERVAL_S`` (or
``PARAM_SAVE_S`` when longer) of firmware time ago, else it marks one save due that
:meth:`ParamStore.service` does when the interval has passed; an image identical to the one
last written (nothing dirty, no fault to repair) is not written at all.  So a burst of
thousands of save requests costs at most one write per interval (``save_requests``,
``saves_coalesced`` count them); no path writes more often, the debounced save included.
"""

from __future__ import annotations

import os
from collections import deque

from governor_fw.params import eeprom
from governor_fw.params.parmfile import load_parm
from governor_fw.params.table import (CONSTRAINTS, COUNT, FLOAT, INDEX, PARAMS, TABLE_VERSION)

__all__ = ["ParamStore", "FAULT_EEPROM_MISSING", "FAULT_EEPROM_CORRUPT", "FAULT_EEPROM_INVALID",
           "FAULT_EEPROM_WRITE", "FAULT_NAMES", "FAULT_REPORTED", "FAULT_LATCHED", "SEV_INFO", "SEV_NOTICE", "SEV_WARNING", "SEV_ERROR",
           "SEV_CRITICAL", "SAVE_MIN_INTERVAL_S", "SAVE_WRITTEN", "SAVE_IDENTICAL", "SAVE_QUEUED", "SAVE_FAILED"]

# fault bits of the parameter subsystem (ParamStore.faults)
FAULT_EEPROM_MISSING = 1 << 0   # no image: booted on defaults (first boot or file deleted)
FAULT_EEPROM_CORRUPT = 1 << 1   # truncated / bad magic / bad version / CRC: booted on defaults
FAULT_EEPROM_INVALID = 1 << 2   # image valid but a record is unknown, mistyped or out of range
FAULT_EEPROM_WRITE = 1 << 3     # the last save failed (retried)
# reported as the firmware's PARAMS_FAULT (a missing image is a normal first boot)
FAULT_REPORTED = FAULT_EEPROM_CORRUPT | FAULT_EEPROM_INVALID | FAULT_EEPROM_WRITE
# held until a fault reset or a save of the operator's changes
FAULT_LATCHED = FAULT_EEPROM_CORRUPT | FAULT_EEPROM_INVALID
FAULT_NAMES = {FAULT_EEPROM_MISSING: "EEPROM_MISSING", FAULT_EEPROM_CORRUPT: "EEPROM_CORRUPT",
               FAULT_EEPROM_INVALID: "EEPROM_INVALID", FAULT_EEPROM_WRITE: "EEPROM_WRITE"}

# MAV_SEVERITY values, so the link forwards messages without translation
SEV_CRITICAL, SEV_ERROR, SEV_WARNING, SEV_NOTICE, SEV_INFO = 2, 3, 4, 5, 6

_SAVE_IDX = INDEX["PARAM_SAVE_S"]
_WRITE_RETRY_S = 5.0
SAVE_MIN_INTERVAL_S = 1.0      # at most one EEPROM write per this much firmware time

# request_save() results
SAVE_WRITTEN = 0     # written now
SAVE_IDENTICAL = 1   # the image would be the one already written: nothing to do
SAVE_QUEUED = 2      # one write is due at the end of the interval (coalesced)
SAVE_FAILED = 3      # the write failed (FAULT_EEPROM_WRITE, retried)


class ParamStore:
    """Live parameter values, indexed like ``table.PARAMS``.

    ``values[i]``      current value (float32-exact float or int)
    ``defaults[i]``    table default overridden by the defaults file
    ``saved[i]``       1 when the value is held in the EEPROM
    ``generation``     incremented on every accepted change (consumers
                       compare it to re-apply parameters at the next tick)
    ``faults``         FAULT_EEPROM_* bits (rule in the module docstring)
    ``messages``       bounded queue of (severity, text) for STATUSTEXT
    """

    __slots__ = ("path", "values", "defaults", "saved", "generation", "faults", "messages",
                 "sequence", "saves", "_dirty", "_changed", "_last_change", "_retry_at", "dropped_messages",
                 "_keep_bad", "validator", "parm_path", "_operator", "_last_write", "_save_due", "_ack_due",
                 "save_requests", "saves_coalesced")

    def __init__(self, path: str | None = None, parm_defaults: dict[str, float | int] | None = None) -> None:
        self.path = None if path is None else str(path)
        self.defaults = [d.default for d in PARAMS]
        for name, v in (parm_defaults or {}).items():
            self.defaults[INDEX[name]] = v
        bad = self._violations(self.defaults)
        if bad:
            raise ValueError(f"defaults violate: {'; '.join(bad)}")
        self.values = list(self.defaults)
        self.saved = bytearray(COUNT)
        self.generation = 0
        self.faults = 0
        self.messages: deque[tuple[int, str]] = deque(maxlen=32)
        self.dropped_messages = 0
        self.sequence = 0
        self.saves = 0
        self._dirty = False
        self._changed = False
        self._last_change = 0.0
        self._retry_at = 0.0
        self._keep_bad = False
        self.validator = None   # optional callable(values) -> "" or a reason (e.g. the law's rules)
        self.parm_path = None   # the defaults file the defaults came from (for messages)
        self._operator = False  # unsaved changes made by the operator (set, wipe)
        self._last_write = -1.0e30  # firmware time of the last write attempt
        self._save_due = False  # an explicit save waits for the end of the write interval
        self._ack_due = False   # ... and it acknowledges the latched faults
        self.save_requests = 0  # explicit save requests received
        self.saves_coalesced = 0  # of them, answered without a write of their own

    # -- boot ----------------------------------------------------------------
    @classmethod
    def boot(cls, path: str | None, parm_path: str | None = None) -> "ParamStore":
        """Build the store: defaults file (ParmError on a bad line), then the EEPROM."""
        parm = load_parm(parm_path) if parm_path else None
        try:
            store = cls(path, parm)
        except ValueError as exc:
            raise ValueError(f"{parm_path}: {exc}") from None
        store.parm_path = None if parm_path is None else str(parm_path)
        if path is not None:
            store.load()
        return store

    def say(self, severity: int, text: str) -> None:
        """Queue a status message (MAV_SEVERITY, <= 50 characters for STATUSTEXT); bounded."""
        if len(self.messages) == self.messages.maxlen:
            self.dropped_messages += 1
        self.messages.append((severity, text))

    def load(self) -> None:
        """Read the EEPROM image; on any problem keep defaults and raise a fault."""
        try:
            with open(self.path, "rb") as f:
                image = f.read()
        except FileNotFoundError:
            self.faults |= FAULT_EEPROM_MISSING
            self.say(SEV_NOTICE, "EEPROM missing (first boot): defaults")
            self._dirty = True  # format a fresh image in the background
            return
        except OSError as exc:
            self.faults |= FAULT_EEPROM_CORRUPT
            self.say(SEV_ERROR, f"EEPROM unreadable ({exc.strerror}): defaults")
            return
        try:
            _, self.sequence, records = eeprom.decode(image)
        except eeprom.EepromError as exc:
            self.faults |= FAULT_EEPROM_CORRUPT
            self.say(SEV_CRITICAL, f"EEPROM corrupt ({exc})"[:50])
            self.say(SEV_CRITICAL, "EEPROM corrupt: booted on defaults")
            self._keep_bad = True   # moved aside by the first save, not before
            self._dirty = True
            return
        values = list(self.defaults)
        saved = bytearray(COUNT)
        invalid = 0
        for name, ptype, value in records:
            i = INDEX.get(name)
            d = None if i is None else PARAMS[i]
            want = eeprom.MAV_REAL32 if d is not None and d.ptype == FLOAT else eeprom.MAV_INT32
            if d is None or value is None or ptype != want:
                invalid += 1
                self.say(SEV_WARNING, f"EEPROM: dropped {name[:16]}")
                continue
            checked, _reason = d.check(value)
            if checked is None:
                invalid += 1
                self.say(SEV_WARNING, f"EEPROM: {name} out of range, default")
                continue
            values[i] = checked
            saved[i] = 1
        bad = self._violations(values)
        if bad:
            self.faults |= FAULT_EEPROM_INVALID
            self.say(SEV_ERROR, f"EEPROM: {bad[0]}"[:50])
            self.say(SEV_ERROR, "EEPROM inconsistent: booted on defaults")
            self._dirty = True
            return
        if invalid:
            self.faults |= FAULT_EEPROM_INVALID
            self._dirty = True  # rewrite without the dropped records
        self.values = values
        self.saved = saved
        self.say(SEV_INFO, f"EEPROM: {sum(saved)} saved values loaded")

    # -- access --------------------------------------------------------------
    @staticmethod
    def _violations(values) -> list[str]:
        v = {name: values[INDEX[name]] for names, _p, _m in CONSTRAINTS for name in names}
        return [msg for _names, pred, msg in CONSTRAINTS if not pred(v)]

    def get(self, name: str):
        return self.values[INDEX[name]]

    def set(self, key: int | str, value) -> tuple[bool, str]:
        """Validate and set one value -> (accepted, reason).  Refusal leaves it unchanged."""
        i = INDEX.get(key) if isinstance(key, str) else key
        if i is None or not (0 <= i < COUNT):
            return False, f"unknown parameter {key!r}"
        d = PARAMS[i]
        checked, reason = d.check(value)
        if checked is None:
            return False, reason
        old = self.values[i]
        if checked == old and self.saved[i]:
            return True, ""
        self.values[i] = checked
        bad = self._violations(self.values)
        if bad:
            self.values[i] = old
            return False, bad[0]
        if self.validator is not None:
            reason = self.validator(self.values)
            if reason:
                self.values[i] = old
                return False, reason
        self.saved[i] = 1
        self._dirty = True
        self._changed = True
        self._operator = True
        if checked != old:
            self.generation += 1
        return True, ""

    def set_many(self, values: dict[str, float | int]) -> tuple[bool, str]:
        """Validate and set several values at once -> (accepted, reason), checking the table's cross
        rules and the validator on the whole new set (so the order of the names does not matter, as
        it would for one set() after another); a refusal leaves every value unchanged."""
        new = list(self.values)
        for name, value in values.items():
            i = INDEX.get(name)
            if i is None:
                return False, f"unknown parameter {name!r}"
            checked, reason = PARAMS[i].check(value)
            if checked is None:
                return False, reason
            new[i] = checked
        bad = self._violations(new)
        if bad:
            return False, bad[0]
        if self.validator is not None:
            reason = self.validator(new)
            if reason:
                return False, reason
        if new != self.values:
            self.generation += 1
        self.values = new
        for name in values:
            self.saved[INDEX[name]] = 1
        self._dirty = True
        self._changed = True
        self._operator = True
        return True, ""

    def revert(self, key: int | str) -> None:
        """Boot fallback: back to the default (defaults file / table) and forget the saved value."""
        i = INDEX[key] if isinstance(key, str) else key
        if self.values[i] != self.defaults[i]:
            self.generation += 1
        self.values[i] = self.defaults[i]
        self.saved[i] = 0

    def reset_faults(self) -> bool:
        """Fault reset: acknowledge a corrupt / invalid image (FAULT_LATCHED). -> True if any cleared."""
        if not self.faults & FAULT_LATCHED:
            return False
        self.faults &= ~FAULT_LATCHED
        self.say(SEV_NOTICE, "EEPROM fault reset")
        return True

    def wipe(self) -> None:
        """Forget every saved value: back to defaults file / table defaults (saved empty)."""
        self.values = list(self.defaults)
        self.saved = bytearray(COUNT)
        self.generation += 1
        self._dirty = True
        self._changed = True
        self._operator = True
        self.say(SEV_NOTICE, "parameters wiped to defaults")

    # -- background work -----------------------------------------------------
    @property
    def dirty(self) -> bool:
        return self._dirty

    def _interval(self) -> float:
        d = float(self.values[_SAVE_IDX])
        return d if d > SAVE_MIN_INTERVAL_S else SAVE_MIN_INTERVAL_S

    def _needs_write(self) -> bool:
        """The image on file differs from what a save would write (or is not ours)."""
        return self._dirty or bool(self.faults & (FAULT_LATCHED | FAULT_EEPROM_WRITE | FAULT_EEPROM_MISSING))

    def request_save(self, now: float, *, acknowledge: bool = False) -> int:
        """An explicit save (MAV_CMD_PREFLIGHT_STORAGE), coalesced (module doc) -> SAVE_*."""
        self.save_requests += 1
        if self.path is None:
            return SAVE_FAILED
        if not self._needs_write():
            self.saves_coalesced += 1
            return SAVE_IDENTICAL
        if self._save_due or now - self._last_write < self._interval() or now < self._retry_at:
            if self._save_due:
                self.saves_coalesced += 1
            self._save_due = True
            self._ack_due = self._ack_due or acknowledge
            return SAVE_QUEUED
        return SAVE_WRITTEN if self.save(now, acknowledge=acknowledge) else SAVE_FAILED

    def service(self, now: float) -> bool:
        """Super-loop background work: a due explicit save once its interval has passed, else
        save when changes have settled; never more than one write per interval. -> True if saved."""
        if self._changed:
            self._changed = False
            self._last_change = now
        if self.path is None or now < self._retry_at or now - self._last_write < self._interval():
            return False
        if self._save_due:
            ack = self._ack_due
            self._save_due = False
            self._ack_due = False
            if not self._needs_write():
                return False
            return self.save(now, acknowledge=ack)
        if not self._dirty:
            return False
        if now - self._last_change < float(self.values[_SAVE_IDX]):
            return False
        return self.save(now)

    def image(self) -> bytes:
        records = [(d.name, eeprom.MAV_REAL32 if d.ptype == FLOAT else eeprom.MAV_INT32, self.values[i])
                   for i, d in enumerate(PARAMS) if self.saved[i]]
        return eeprom.encode(records, TABLE_VERSION, self.sequence + 1)

    def save(self, now: float = 0.0, *, acknowledge: bool = False) -> bool:
        """Write the image now (atomic).  A failure sets FAULT_EEPROM_WRITE and retries later.

        A successful save clears FAULT_EEPROM_MISSING, and FAULT_LATCHED when it carries the
        operator's changes (accepted set, wipe) or ``acknowledge`` (an explicit save command).
        """
        if self.path is None:
            return False
        self._last_write = now
        data = self.image()
        try:
            if self._keep_bad:
                os.replace(self.path, self.path + ".bad")
                self._keep_bad = False
            eeprom.write_atomic(self.path, data)
        except OSError as exc:
            if not self.faults & FAULT_EEPROM_WRITE:
                self.say(SEV_ERROR, f"EEPROM write failed: {exc.strerror}"[:50])
            self.faults |= FAULT_EEPROM_WRITE
            self._retry_at = now + _WRITE_RETRY_S
            return False
        self.sequence += 1
        self.saves += 1
        self._dirty = False
        self.faults &= ~FAULT_EEPROM_MISSING
        if (self._operator or acknowledge) and self.faults & FAULT_LATCHED:
            self.faults &= ~FAULT_LATCHED
            self.say(SEV_NOTICE, "EEPROM fault cleared by a save")
        self._operator = False
        if self.faults & FAULT_EEPROM_WRITE:
            self.faults &= ~FAULT_EEPROM_WRITE
            self.say(SEV_NOTICE, "EEPROM write recovered")
        return True

    def flush(self) -> bool:
        """Shutdown: save pending changes (or a due explicit save) regardless of the debounce."""
        due = self._dirty or (self._save_due and self._needs_write())
        return self.save(self._last_write, acknowledge=self._ack_due) if due and self.path is not None else False
