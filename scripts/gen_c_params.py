"""Writes governor_fw/c/gfw_params_table.h from governor_fw/params/table.py, so the parameter
table (names, types, defaults, ranges, enum values, cross-parameter rules) has one home
(table.py) and the C port takes it from there.

    python scripts/gen_c_params.py            # rewrite the header
    python scripts/gen_c_params.py --check    # exit 1 when the checked-in header is out of date

The header is macros only: GFW_PARAM_COUNT, GFW_PARAM_TABLE_VERSION, one index GFW_PARAM_<NAME> per
parameter (its MAVLink param_index), GFW_PARAM_DEFS_INIT (a brace initializer of
gfw_param_def_t rows, gfw_params_image.h), and the rules of table.CONSTRAINTS as
GFW_PARAM_RULE_PAIRS_INIT (a strictly increasing chain is one rule of several pairs) with their
messages GFW_PARAM_RULE_MSGS_INIT, and what params/mapping.py governor_config does with each
target="governor" parameter: GFW_PARAM_GOVERNOR_FIELDS_INIT (a scalar into its gfw_config_t field,
as a bool, a float or an int by mapping.py's rule, or the cam's enable) and
GFW_PARAM_GOVERNOR_GRIDS_INIT (a point of the adaptive table's or the cam's axes and grids), for
gfw_mapping.c. Float limits are written as float32 literals (what a value in
the EEPROM is compared with), float defaults as the double the Python holds (table.canon), both
with enough digits to round-trip.
"""
from __future__ import annotations

import sys
from dataclasses import fields
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from governor_fw.control.config import GovernorConfig  # noqa: E402  (after the path: run as a script)
from governor_fw.params import table as T  # noqa: E402
from governor_fw.params.mapping import BOOL_FIELDS  # noqa: E402
from scripts import header_gen  # noqa: E402

HEADER = ROOT / "governor_fw" / "c" / "gfw_params_table.h"
TYPES = {T.FLOAT: "GFW_PARAM_FLOAT", T.INT: "GFW_PARAM_INT", T.ENUM: "GFW_PARAM_ENUM"}
TARGETS = ("governor", "hal", "kernel", "link", "params")
OPS = {"<": "GFW_PARAM_OP_LT", "<=": "GFW_PARAM_OP_LE", "!=": "GFW_PARAM_OP_NE"}
AXIS_MAX = 8            # GFW_TABLE_AXIS_MAX (gfw_bilinear.h): points per axis of a C table
# the indexed parts of governor_config's adaptive table and cam: table -> (C prefix, {part: its shape})
GRIDS = {"adaptive_table": ("ADT", {"heads": (len(T.ADT_HEADS),), "powers": (len(T.ADT_POWERS),),
                                    "kp": (len(T.ADT_HEADS), len(T.ADT_POWERS)),
                                    "ki": (len(T.ADT_HEADS), len(T.ADT_POWERS)),
                                    "kd": (len(T.ADT_HEADS), len(T.ADT_POWERS))}),
         "cam": ("CAM", {"gates": (len(T.CAM_GATES),), "heads": (len(T.CAM_HEADS),),
                         "blade": (len(T.CAM_GATES), len(T.CAM_HEADS))})}


def _f32(x: float) -> str:
    """A float32 literal that the compiler rounds to float32(x) exactly (9 digits round-trip)."""
    text = f"{T.f32(x):.9g}"
    return (text if any(c in text for c in ".en") else text + ".0") + "f"


def _f64(x: float) -> str:
    text = repr(float(x))
    return text if any(c in text for c in ".en") else text + ".0"


def _options(d) -> str:
    if d.options is None:
        return "0x00000000U"
    span = d.max - d.min
    if span >= 32:
        raise SystemExit(f"{d.name}: enum values {sorted(d.options)} span more than 32 (the C mask)")
    return f"0x{sum(1 << (k - d.min) for k in d.options):08X}U"


def _row(d) -> str:
    if d.ptype == T.FLOAT:
        # the default in both builds: the canon double, or (GFW_FLOAT32) its float32 literal
        nums = f"{_f32(d.min)}, {_f32(d.max)}, 0, 0, 0, GFW_PARAM_REAL({_f64(d.default)}, {_f32(d.default)})"
    else:
        nums = f"0.0f, 0.0f, {d.min}, {d.max}, {d.default}, GFW_R({_f64(d.default)})"
    target = f"GFW_PARAM_TARGET_{d.target.upper()}"
    return f'{{ "{d.name}", {TYPES[d.ptype]}, {target}, {nums}, {_options(d)}, "{d.field}" }}'


def _pairs() -> list[tuple[int, str, str, str]]:
    out = []
    for rule, (names, pred, _msg) in enumerate(T.CONSTRAINTS):
        if pred.op == "increasing":
            out += [(rule, a, "<", b) for a, b in zip(names, names[1:])]
        else:
            out.append((rule, names[0], pred.op, names[1]))
    return out


def _governor() -> tuple[list[str], list[str]]:
    """The rows of GFW_PARAM_GOVERNOR_FIELDS_INIT and _GRIDS_INIT (governor_config's loop, in table order)."""
    config_fields = {f.name for f in fields(GovernorConfig)}
    scalars, grids = [], []
    for d in T.PARAMS:
        if d.target != "governor":
            continue
        table, _, part = d.field.partition(".")
        if part:
            prefix, shapes = GRIDS.get(table, (None, {}))
            shape = shapes.get(part)
            if shape is None or len(d.index) != len(shape) or \
                    not all(0 <= k < min(n, AXIS_MAX) for k, n in zip(d.index, shape)):
                raise SystemExit(f"{d.name}: {d.field}{list(d.index)} is no point of governor_config's tables")
            i, j = (*d.index, 0)[:2]
            grids.append(f"{{ GFW_PARAM_{d.name}, GFW_PARAM_GRID_{prefix}_{part.upper()}, {i}U, {j}U }}")
            continue
        if d.field not in config_fields or d.field in ("period", "adaptive_table"):
            raise SystemExit(f"{d.name}: field {d.field!r} is no GovernorConfig field a parameter sets")
        kind = "CAM" if d.field == "cam" else "BOOL" if d.field in BOOL_FIELDS else \
            "FLOAT" if d.ptype == T.FLOAT else "INT"
        scalars.append(f"{{ GFW_PARAM_{d.name}, GFW_CFG_{d.field.upper()}, GFW_PARAM_MAP_{kind} }}")
    return scalars, grids


def render() -> str:
    """The header's text, from table.py as it is now."""
    if not 0 <= T.TABLE_VERSION <= 65535 or T.COUNT > 65535:
        raise SystemExit("table version / count beyond the image's u16 fields")
    out = [
        "/* gfw_params_table.h -- the firmware's parameter table (mirrors governor_fw/params/table.py).",
        " *",
        " * GENERATED by scripts/gen_c_params.py from table.py: do not edit; change table.py and run",
        " * `python scripts/gen_c_params.py` (tests/test_c_params_image.py fails when this file is out of",
        " * date). Macros only: gfw_params_image.h defines the row type (gfw_param_def_t) and the",
        " * operators; gfw_params_image.c instantiates the tables once.",
        " */",
        "#ifndef GFW_PARAMS_TABLE_H",
        "#define GFW_PARAMS_TABLE_H",
        "",
        f"#define GFW_PARAM_COUNT          {T.COUNT}U",
        f"#define GFW_PARAM_TABLE_VERSION  {T.TABLE_VERSION}U   /* EEPROM header field (informational) */",
        f"#define GFW_PARAM_NAME_MAX       {T.NAME_MAX}U   /* MAVLink param_id is char[16] */",
        "",
        "/* parameter indices: the position in table.PARAMS (the MAVLink param_index) */",
    ]
    for i, d in enumerate(T.PARAMS):
        out.append(f"#define {'GFW_PARAM_' + d.name:<36} {i}U")
    out += ["", "/* one row per parameter, in table order:",
            " * { name, type, target, min_f, max_f, min_i, max_i, default_i, default_value, options, field }",
            " * FLOAT: min_f / max_f (float32); INT / ENUM: min_i / max_i / default_i; default_value: the",
            " * default as the firmware holds it (a float's table.canon double, an int's value); options:",
            " * ENUM bit (v - min_i) set for each named value v. */",
            "#define GFW_PARAM_DEFS_INIT { \\"]
    out += [f"    {_row(d)}, \\" for d in T.PARAMS]
    out += ["}", ""]
    pairs = _pairs()
    out += ["/* cross-parameter rules (table.CONSTRAINTS), in order: { rule, a, op, b }: value a op value b;",
            " * a strictly increasing chain is one rule of consecutive < pairs */",
            f"#define GFW_PARAM_RULE_COUNT        {len(T.CONSTRAINTS)}U",
            f"#define GFW_PARAM_RULE_PAIR_COUNT   {len(pairs)}U",
            "#define GFW_PARAM_RULE_PAIRS_INIT { \\"]
    out += [f"    {{ {r}U, GFW_PARAM_{a}, {OPS[op]}, GFW_PARAM_{b} }}, \\" for r, a, op, b in pairs]
    out += ["}",
            "#define GFW_PARAM_RULE_MSGS_INIT { \\"]
    out += [f'    "{msg}", \\' for _n, _p, msg in T.CONSTRAINTS]
    out += ["}", ""]
    scalars, grids = _governor()
    out += ["/* params/mapping.py governor_config: the target \"governor\" parameters, in table order (the",
            " * fallback of boot.py tries at most GFW_PARAM_GOVERNOR_COUNT + 2 times). gfw_mapping.c defines",
            " * the row types and the kinds. */",
            f"#define GFW_PARAM_GOVERNOR_COUNT        {len(scalars) + len(grids)}U",
            "/* a scalar: { parameter, its gfw_config_t field (gfw_config.h), kind }; kind as mapping.py takes the",
            " * value: GFW_PARAM_MAP_BOOL (a bool field: value != 0), _FLOAT (a float32 parameter: the value),",
            " * _INT (int(value), truncated), _CAM (field cam: value != 0 builds the cam from the CAM_* grid) */",
            f"#define GFW_PARAM_GOVERNOR_FIELD_COUNT  {len(scalars)}U",
            "#define GFW_PARAM_GOVERNOR_FIELDS_INIT { \\"]
    out += [f"    {r}, \\" for r in scalars]
    out += ["}",
            "/* the axes and grids of the adaptive table (ADT, [head][power]) and the cam (CAM, [gate][head]):",
            " * { parameter, GFW_PARAM_GRID_<table>_<part>, i, j } (an axis point: j = 0); every point the",
            " * rows leave out is 0.0, as in governor_config */"]
    for table, (prefix, shapes) in GRIDS.items():
        for part, shape in shapes.items():
            if len(shape) == 1:
                out.append(f"#define GFW_PARAM_{prefix}_N_{part.upper():<12} {shape[0]}U   /* {table}.{part} points */")
    out += [f"#define GFW_PARAM_GOVERNOR_GRID_COUNT   {len(grids)}U",
            "#define GFW_PARAM_GOVERNOR_GRIDS_INIT { \\"]
    out += [f"    {r}, \\" for r in grids]
    out += ["}", "", "#endif /* GFW_PARAMS_TABLE_H */", ""]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    return header_gen.main(__doc__.splitlines()[0], render, HEADER, "scripts/gen_c_params.py", argv)


if __name__ == "__main__":
    sys.exit(main())
