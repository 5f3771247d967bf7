"""Defaults files in the ArduPilot ``.parm`` format.

One parameter per line, ``NAME VALUE`` (whitespace or a comma between),
``#`` starts a comment (whole line or after the value).  An enum value may be
given by its name (``GOV_ALGO INCREMENTAL``).  Every error is a
:class:`ParmError` (a ValueError) naming the file and the line.
"""

from __future__ import annotations

import math

from governor_fw.params.table import ENUM, PARAMS, f32, find

__all__ = ["ParmError", "parse_parm", "load_parm", "format_parm"]


class ParmError(ValueError):
    """A bad line in a .parm file: ``path:line: reason``."""


def parse_parm(text: str, path: str = "<string>") -> dict[str, float | int]:
    """Parse .parm text -> {name: checked value}; ParmError on the first bad line."""
    out: dict[str, float | int] = {}
    first_line: dict[str, int] = {}
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        fields = line.replace(",", " ").split()
        where = f"{path}:{lineno}"
        if len(fields) != 2:
            raise ParmError(f"{where}: expected 'NAME VALUE', got {raw.strip()!r}")
        name, text_value = fields
        d = find(name)
        if d is None:
            raise ParmError(f"{where}: unknown parameter {name!r}")
        if name in first_line:
            raise ParmError(f"{where}: {name} already set on line {first_line[name]}")
        value: float | None = None
        if d.ptype == ENUM and d.options is not None:
            for k, label in d.options.items():
                if label == text_value.upper():
                    value = float(k)
        if value is None:
            try:
                value = float(text_value)
            except ValueError:
                raise ParmError(f"{where}: {name}: {text_value!r} is not a number") from None
        if not math.isfinite(value):
            raise ParmError(f"{where}: {name}: value must be finite, got {text_value!r}")
        checked, reason = d.check(value)
        if checked is None:
            raise ParmError(f"{where}: {reason}")
        out[name] = checked
        first_line[name] = lineno
    return out


def load_parm(path: str) -> dict[str, float | int]:
    """Read and parse a .parm file (ParmError names the file on any error)."""
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as exc:
        raise ParmError(f"{path}: cannot read parameter defaults file: {exc}") from None
    return parse_parm(text, str(path))


def format_value(d, value) -> str:
    """Shortest text that reads back to the same float32 (or the integer)."""
    if d.ptype == "float32":
        for digits in range(6, 10):
            text = f"{value:.{digits}g}"
            if f32(float(text)) == f32(value):
                return text
        return repr(value)
    return str(int(value))


def format_parm(values, header: str = "") -> str:
    """values indexed like PARAMS -> .parm text (one line per parameter)."""
    lines = [f"# {h}" for h in header.splitlines()] if header else []
    for d, v in zip(PARAMS, values):
        lines.append(f"{d.name:<16} {format_value(d, v)}")
    return "\n".join(lines) + "\n"
