"""`hil-plant simulate`: open-loop run of a plant file driven by an input CSV.

    hil-plant simulate --plant configs/plants/X.toml --input in.csv --out out.csv
                       [--period 0.02] [--initial steady|no_load|standstill|operating_point]

Input CSV (header row; '#' comment lines and blank lines skipped):
    t          s, strictly increasing (required)
    gate_cmd   pu guide-vane stroke command (required)
    load       pu isolated-grid / local load m_g0 (optional; default: the
               load that holds the initial state steady)
    breaker    0/1, generator breaker closed = on the infinite bus (optional, 0)
    grid_freq  pu (optional, 1.0)
    blade_cmd  pu runner-blade command (optional; Kaplan units)
Inputs are held (zero-order) from their row's t until the next row, exactly:
a row whose t falls inside a period splits that period there (the plant is
stepped to the row's t with the previous inputs, then on with the new ones),
so a row shorter than one period still acts for its own duration and
--period only sets the output sampling. The run covers t0 .. t_last of the
file; one output row per period (t = t0 + k T), with every State field
(hil/plant/records.py) and the transducer readings as meas_<channel>.

Initial state ("steady", default): rated speed (grid_freq if the breaker is
closed at t0), gate = the first gate_cmd, water column and servomotors at
rest, i.e. the start of an identification experiment (seed 001).

Exit status: 0 done; 2 bad plant file, bad input CSV or bad option (message
on stderr names the file and key or line), or a run of more than
MAX_OUTPUT_ROWS (1,000,000) output rows (refused before anything is written); 3 the state left the model's
domain (PlantDomainError on stderr; the rows computed so far are written).
"""
from __future__ import annotations

import argparse
import csv
import math
import sys

from hil.plant import READING_FIELDS, STATE_FIELDS, PlantConfigError, PlantDomainError, load_plant

MAX_OUTPUT_ROWS = 1_000_000   # one output row per period; more is refused before anything is written
INPUT_REQUIRED = ("t", "gate_cmd")
INPUT_OPTIONAL = ("load", "breaker", "grid_freq", "blade_cmd")


class InputError(ValueError):
    """A bad input CSV; the message names the file and the line."""


def read_inputs(path: str):
    """Parse the input CSV -> (columns, rows as lists of floats). InputError on any problem."""
    try:
        fh = open(path, newline="", encoding="utf-8-sig")  # a spreadsheet's BOM is not part of 't'
    except OSError as exc:
        raise InputError(f"{path}: cannot read input CSV: {exc.strerror or exc}") from exc
    with fh:
        try:
            text = fh.read()
        except UnicodeDecodeError as exc:
            raise InputError(f"{path}: the input CSV is not UTF-8 text (byte {exc.start})") from None
        lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines())]
    lines = [(n, ln) for n, ln in lines if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"{path}: empty input CSV (a header row and at least one data row are needed)")
    head_no, head_line = lines[0]
    header = [h.strip() for h in next(csv.reader([head_line]))]
    for col in INPUT_REQUIRED:
        if col not in header:
            raise InputError(f"{path}:{head_no}: missing column '{col}' (header: {', '.join(header)})")
    for col in header:
        if col not in INPUT_REQUIRED + INPUT_OPTIONAL:
            raise InputError(f"{path}:{head_no}: unknown column '{col}' (known: {', '.join(INPUT_REQUIRED + INPUT_OPTIONAL)})")
    if len(set(header)) != len(header):
        raise InputError(f"{path}:{head_no}: duplicate column in header")
    rows = []
    last_t = -math.inf
    for n, ln in lines[1:]:
        cells = next(csv.reader([ln]))
        if len(cells) != len(header):
            raise InputError(f"{path}:{n}: expected {len(header)} cells, got {len(cells)}")
        vals = []
        for col, cell in zip(header, cells):
            try:
                v = float(cell)
            except ValueError:
                raise InputError(f"{path}:{n}: column '{col}': not a number: {cell.strip()!r}") from None
            if not math.isfinite(v):
                raise InputError(f"{path}:{n}: column '{col}': not finite: {cell.strip()!r}")
            if col == "breaker" and v not in (0.0, 1.0):
                raise InputError(f"{path}:{n}: column 'breaker' must be 0 or 1, got {cell.strip()!r}")
            if col == "grid_freq" and v <= 0:
                raise InputError(f"{path}:{n}: column 'grid_freq' must be > 0 pu, got {cell.strip()!r}")
            vals.append(v)
        t = vals[header.index("t")]
        if not t > last_t:
            raise InputError(f"{path}:{n}: time not increasing (t = {t} after {last_t})")
        last_t = t
        rows.append(vals)
    if not rows:
        raise InputError(f"{path}: no data rows")
    return header, rows


def _parser():
    p = argparse.ArgumentParser(prog="hil-plant simulate", description=__doc__.split("\n")[0],
                                epilog="exit status: 0 done; 2 bad plant file, input CSV or option (nothing written); "
                                       "3 the state left the model's domain (the rows so far are written)")
    p.add_argument("--plant", required=True, help="plant file (configs/plants/*.toml)")
    p.add_argument("--input", required=True, help="input CSV (t, gate_cmd[, load, breaker, grid_freq, blade_cmd])")
    p.add_argument("--out", required=True, help="output CSV")
    p.add_argument("--period", type=float, default=0.02, help="step T in s (default 0.02)")
    p.add_argument("--initial", default="steady", choices=("steady", "no_load", "standstill", "operating_point"),
                   help="initial state (default: steady at the first row's inputs)")
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:  # argparse already printed the usage
        return int(exc.code or 0)
    if not (args.period > 0 and math.isfinite(args.period)):
        print(f"hil-plant simulate: --period must be a positive time in s, got {args.period}", file=sys.stderr)
        return 2
    try:
        plant = load_plant(args.plant)
        header, rows = read_inputs(args.input)
    except (PlantConfigError, InputError) as exc:
        print(f"hil-plant simulate: {exc}", file=sys.stderr)
        return 2
    idx = {c: header.index(c) for c in header}
    first = rows[0]

    def inputs_of(row):
        d = {"gate_cmd": row[idx["gate_cmd"]]}
        for col in INPUT_OPTIONAL:
            if col in idx:
                v = row[idx[col]]
                d[col] = bool(v) if col == "breaker" else v
        return d

    try:
        if args.initial == "steady":
            inp0 = inputs_of(first)
            lo, hi = plant.config.sections["servo"]["stroke_min"], plant.config.sections["servo"]["stroke_max"]
            op = {"gate": min(max(inp0["gate_cmd"], lo), hi), "t": first[idx["t"]]}
            breaker = inp0.get("breaker", False)
            op["breaker"] = breaker
            op["grid_freq"] = inp0.get("grid_freq", 1.0)
            op["speed"] = op["grid_freq"] if breaker else 1.0
            if "load" in inp0:
                op["load"] = inp0["load"]
            if plant.kind == "nonlinear" and plant.kaplan and "blade_cmd" in inp0:
                op["blade"] = inp0["blade_cmd"]
            plant.reset(op)
        else:
            plant.reset(args.initial, t=first[idx["t"]])
    except ValueError as exc:
        print(f"hil-plant simulate: {args.plant}: cannot set the initial state: {exc}", file=sys.stderr)
        return 2

    T = args.period
    t0 = first[idx["t"]]
    t_end = rows[-1][idx["t"]]
    n_steps = int(math.floor((t_end - t0) / T + 1e-9))
    if n_steps + 1 > MAX_OUTPUT_ROWS:
        print(f"hil-plant simulate: {args.input}: t = {t0:g} .. {t_end:g} s at --period {T:g} s is "
              f"{n_steps + 1} output rows, more than {MAX_OUTPUT_ROWS} (~{MAX_OUTPUT_ROWS * 400 // 10**6} MB); "
              "use a larger --period or a shorter input", file=sys.stderr)
        return 2
    times = [r[idx["t"]] for r in rows]
    cols = list(STATE_FIELDS) + ["meas_" + f for f in READING_FIELDS if f != "t"]
    try:
        out = open(args.out, "w", newline="", encoding="utf-8")
    except OSError as exc:
        print(f"hil-plant simulate: {args.out}: cannot write: {exc.strerror or exc}", file=sys.stderr)
        return 2
    status = 0
    with out:
        w = csv.writer(out)
        w.writerow(cols)

        def emit(st):
            r = plant.measure(st)
            vals = [getattr(st, f) for f in STATE_FIELDS] + [getattr(r, f) for f in READING_FIELDS if f != "t"]
            w.writerow([int(v) if isinstance(v, bool) else repr(float(v)) for v in vals])

        st = plant.state
        row_i = 0
        emit(st)
        tol = 1e-9 * T  # a row this close to a period boundary is on it
        try:
            for k in range(n_steps):
                ta = t0 + k * T
                tb = t0 + (k + 1) * T  # no drift from summing T
                while row_i + 1 < len(rows) and times[row_i + 1] <= ta + tol:
                    row_i += 1
                # rows starting inside (ta, tb): step to each with the inputs in force
                while row_i + 1 < len(rows) and times[row_i + 1] < tb - tol:
                    t_next = times[row_i + 1]
                    plant.step(t_next - ta, inputs_of(rows[row_i]))
                    ta = t_next
                    row_i += 1
                st = plant.step(tb - ta, inputs_of(rows[row_i]))
                st.t = tb
                plant.t = tb
                emit(st)
        except PlantDomainError as exc:
            print(f"hil-plant simulate: {args.plant}: {exc}", file=sys.stderr)
            status = 3
    return status


if __name__ == "__main__":
    sys.exit(main())
