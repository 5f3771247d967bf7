"""Defaults files in the ArduPilot ``.parm`` format.

One parameter per line, ``NAME VALUE`` (whitespace or a comma between),
``#`` starts a comment (whole line or after the value).  Every value the
firmware writes is a number, an enum's name in the comment
(``GOV_ALGO 1  # INCREMENTAL``), so the files load in MAVProxy and pymavlink's
``mavparm``; for files written before that, an enum value is still accepted by
its name (``GOV_ALGO INCREMENTAL``).  Every error is a :class:`ParmError` (a
ValueError) naming the file and the line.
"""

from __future__ import annotations

import difflib
import math

from governor_fw.params.table import ENUM, INDEX, PARAMS, f32, find

__all__ = ["ParmError", "parse_parm", "load_parm", "format_parm", "format_line", "format_value", "did_you_mean"]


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
            raise ParmError(f"{where}: unknown parameter {name!r}{did_you_mean(name)}")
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


def did_you_mean(name: str) -> str:
    """'; did you mean 'X'?' for the table's closest names to a misspelled ``name`` ('' if none)."""
    close = difflib.get_close_matches(name.upper(), INDEX, n=3, cutoff=0.75)
    return f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""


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


def format_line(d, value) -> str:
    """``NAME VALUE`` of one parameter, an enum's name as a comment (``GOV_ALGO 1  # INCREMENTAL``)."""
    text = f"{d.name:<16} {format_value(d, value)}"
    if d.ptype == ENUM and d.options is not None and int(value) in d.options:
        text = f"{text:<31}  # {d.options[int(value)]}"
    return text


def format_parm(values, header: str = "") -> str:
    """values indexed like PARAMS -> .parm text (one line per parameter, numbers only)."""
    lines = [f"# {h}" for h in header.splitlines()] if header else []
    for d, v in zip(PARAMS, values):
        lines.append(format_line(d, v))
    return "\n".join(lines) + "\n"
