"""A C ``*_init(record, cfg, &field)`` checked against the Python constructor it mirrors: the same
configurations accepted, the same refused naming the same field, and a refused init writing
nothing of its record (gfw_types.h). Used by the tests of governor_fw/c's I/O layer."""
from __future__ import annotations

import ctypes


def python_error(make, *args) -> str | None:
    """The text of the ValueError ``make(*args)`` raises, or None when it accepts them."""
    try:
        make(*args)
    except ValueError as exc:
        return str(exc)
    return None


def check_init_like_python(init, field_name, record_type, cfg, py_error: str | None, message_prefix) -> None:
    """Calls ``init`` on a ``record_type`` filled with a byte pattern. ``py_error``: the Python's
    outcome for the same configuration (python_error). Accepted: status 0 and no field. Refused:
    a negative status, the record byte for byte as before, and the Python message starting with
    ``message_prefix(name)``, ``name`` being the field C names (``field_name(field)``)."""
    rec = record_type()
    ctypes.memset(ctypes.byref(rec), 0xA5, ctypes.sizeof(rec))
    before = bytes(rec)
    field = ctypes.c_int(-1)
    rc = init(ctypes.byref(rec), ctypes.byref(cfg), ctypes.byref(field))
    if py_error is None:
        assert rc == 0 and field.value == 0, f"C refuses (status {rc}, field {field.value}) what the Python accepts"
    else:
        assert rc < 0, f"C accepts what the Python refuses: {py_error}"
        name = field_name(field.value).decode()
        assert py_error.startswith(message_prefix(name)), f"C names {name!r}, the Python says {py_error!r}"
        assert bytes(rec) == before, "a refused init wrote the record"
