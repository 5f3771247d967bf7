"""``governor-fw params``: inspect, set, export and wipe the parameter table and its EEPROM file.

    governor-fw params list   [--eeprom FILE] [--defaults FILE.parm] [--period S]
    governor-fw params show   NAME... [--eeprom FILE] [--defaults FILE.parm] [--period S]
    governor-fw params set    NAME VALUE --eeprom FILE [--period S]   (offline edit of the EEPROM)
    governor-fw params import FILE.parm --eeprom FILE [--period S]     (every value of a .parm saved)
    governor-fw params export [--eeprom FILE] [--defaults FILE.parm] [--period S] [-o FILE.parm]

list, show and export give the values the firmware boots with at control
period S (default 0.02 s, as ``governor-fw run --period``): saved values the
control law refuses at that period are shown on their defaults, with the
boot messages on stderr (params/boot.py).  ``set`` checks the law's rules at
that period.
    governor-fw params check  FILE.parm...                  (validate defaults files, each on its own)
    governor-fw params wipe   --eeprom FILE                 (forget every saved value)
    governor-fw params docs   [-o docs/PARAMETERS.md] [--check]
    governor-fw params pdef   [-o configs/params/apm.pdef.xml] [--check]   (ground-station metadata)
"""

from __future__ import annotations

import argparse
import sys

from governor_fw.params import docgen, pdef
from governor_fw.params.parmfile import ParmError, format_parm, format_value, load_parm
from governor_fw.params.store import ParamStore
from governor_fw.params.table import PARAMS, find


EXIT_CODES = """exit status:
  0  done (check: every file accepted)
  1  docs / pdef --check: the file is out of date; set / import / wipe: the EEPROM file cannot be written
  2  bad input: unknown name, bad value, a refused file (the message names the file and line)"""

# files generated from the table: sub-command -> renderer
GENERATED = {"docs": docgen.render, "pdef": pdef.render}


def _emit(text: str, output: str | None) -> None:
    """``text`` into the file ``output`` (-o), else on stdout."""
    if output:
        with open(output, "w", encoding="utf-8") as f:
            f.write(text)
    else:
        sys.stdout.write(text)

def _store(args) -> ParamStore:
    return ParamStore.boot(args.eeprom, args.defaults)


def _report_faults(store: ParamStore, extra: list[str]) -> None:
    for sev, text in store.messages:
        print(f"note: {text}", file=sys.stderr)
    for text in extra:
        print(f"note: {text}", file=sys.stderr)


def _check_file(path: str, period: float) -> int:
    """The parameters of one .parm file as `governor-fw run --params FILE` boots them: the file's
    lines and ranges, the table's cross rules (GATE_MIN < GATE_MAX...) and the control law's rules
    at the period, so that a file that passes here is never refused at boot. Returns how many
    parameters it sets; ParmError / ValueError naming the file (and the line) otherwise."""
    values = load_parm(path)
    from governor_fw.params.boot import boot_config
    try:
        store = ParamStore(None, values)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    store.parm_path = path
    boot_config(store, period)
    return len(values)


def _import(args) -> int:
    """`params import FILE.parm --eeprom FILE`: the file's values saved into the image as one set
    (the table's cross rules and the law's rules at the period checked on the whole set, so the
    order of its lines does not matter); a refused set writes nothing."""
    values = load_parm(args.file)
    store = ParamStore.boot(args.eeprom)
    _report_faults(store, [])
    from governor_fw.params.mapping import validator
    store.validator = validator(args.period)
    ok, reason = store.set_many(values)
    if not ok:
        print(f"error: {args.file}: {reason}", file=sys.stderr)
        return 2
    if not store.save():
        print(f"error: cannot write {args.eeprom}", file=sys.stderr)
        return 1
    print(f"{args.eeprom}: {len(values)} parameters saved from {args.file}")
    return 0


def _period(text: str) -> float:
    v = float(text)
    if not (0.0 < v <= 1.0):
        raise argparse.ArgumentTypeError(f"must be in (0, 1] s, got {text!r}")
    return v


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="governor-fw params", description=__doc__, epilog=EXIT_CODES,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)

    def common(p, eeprom_required=False):
        p.add_argument("--eeprom", required=eeprom_required, help="EEPROM image file")
        p.add_argument("--defaults", help="defaults file (.parm), applies to values never saved")
        p.add_argument("--period", type=_period, default=0.02, help="control period T, s (the law's rules)")
        return p

    common(sub.add_parser("list", help="all parameters with value, default and origin"))
    common(sub.add_parser("show", help="selected parameters")).add_argument(
        "names", nargs="+", metavar="NAME", help="parameter name (docs/PARAMETERS.md)")
    p = common(sub.add_parser("set", help="set a value in the EEPROM file"), True)
    p.add_argument("name", help="parameter name (docs/PARAMETERS.md)")
    p.add_argument("value", help="the new value: a number, or an enum's name (GOV_ALGO incremental)")
    p = sub.add_parser("import", help="save every value of a .parm file into the EEPROM file, in one write (the "
                                      "image a firmware without a defaults file boots from: governor-fw-c --eeprom)")
    p.add_argument("file", metavar="FILE.parm", help="the values to save (its lines checked as `check` does)")
    p.add_argument("--eeprom", required=True, help="EEPROM image file (created, or updated: its other saved values stay)")
    p.add_argument("--period", type=_period, default=0.02, help="control period T, s (the law's rules)")
    common(sub.add_parser("export", help="current values as a .parm file")).add_argument(
        "-o", "--output", help=".parm file to write (default: stdout)")
    p = sub.add_parser("check", help="validate .parm files, each on its own (lines, ranges, the table's cross "
                                     "rules and the control law's rules, as the firmware boots it)")
    p.add_argument("file", nargs="+", help="defaults file(s) to check; one 'error:' line for each refused file")
    p.add_argument("--period", type=_period, default=0.02, help="control period T, s (the law's rules)")
    common(sub.add_parser("wipe", help="forget every saved value"), True)
    for name, what in (("docs", "the parameter reference (docs/PARAMETERS.md)"),
                       ("pdef", "the ground stations' parameter metadata, ArduPilot apm.pdef.xml format "
                                "(configs/params/apm.pdef.xml)")):
        p = sub.add_parser(name, help=f"generate {what}")
        p.add_argument("-o", "--output", help="file to write (default: stdout)")
        p.add_argument("--check", action="store_true", help="write nothing; exit 1 if OUTPUT differs from the table")
    args = ap.parse_args(argv)

    try:
        if args.cmd in GENERATED:
            text = GENERATED[args.cmd]()
            if args.check:
                try:
                    with open(args.output, encoding="utf-8") as f:
                        same = f.read() == text
                except (OSError, TypeError):
                    same = False
                if not same:
                    print(f"{args.output} is out of date: run governor-fw params {args.cmd} -o {args.output}",
                          file=sys.stderr)
                return 0 if same else 1
            _emit(text, args.output)
            return 0
        if args.cmd == "check":
            refused = 0
            for path in args.file:
                try:
                    n = _check_file(path, args.period)
                except (ParmError, ValueError) as exc:
                    print(f"error: {exc}", file=sys.stderr)
                    refused += 1
                else:
                    print(f"{path}: {n} parameters OK")
            return 2 if refused else 0
        if args.cmd == "import":
            return _import(args)
        store = _store(args)
        boot_msgs = []
        if args.cmd in ("list", "show", "export"):
            from governor_fw.params.boot import boot_config
            n = len(store.messages)
            boot_msgs = boot_config(store, args.period)[2]
            while len(store.messages) > n:   # short STATUSTEXT copies: the full texts are printed
                store.messages.pop()
        _report_faults(store, boot_msgs)
        if args.cmd in ("list", "show"):
            names = [d.name for d in PARAMS] if args.cmd == "list" else args.names
            for name in names:
                d = find(name)
                if d is None:
                    print(f"error: unknown parameter {name!r}", file=sys.stderr)
                    return 2
                i = PARAMS.index(d)
                origin = "eeprom" if store.saved[i] else ("defaults-file" if store.defaults[i] != d.default
                                                          else "default")
                print(f"{i:4d} {d.name:<16} {format_value(d, store.values[i]):>12} {d.unit:<5} "
                      f"(default {format_value(d, d.default)}, {origin})")
            return 0
        if args.cmd == "export":
            text = format_parm(store.values, "governor parameters (governor-fw params export)")
            _emit(text, args.output)
            return 0
        if args.cmd == "set":
            d = find(args.name)
            try:
                value = float(args.value)
            except ValueError:
                value = None
            if d is not None and d.options and value is None:
                value = next((float(k) for k, v in d.options.items() if v == args.value.upper()), None)
            if value is None:
                print(f"error: {args.name}: {args.value!r} is not a number", file=sys.stderr)
                return 2
            from governor_fw.params.mapping import validator
            store.validator = validator(args.period)   # the control law's own rules at that period
            ok, reason = store.set(args.name, value)
            if not ok:
                print(f"error: {reason}", file=sys.stderr)
                return 2
            if not store.flush() and store.dirty:
                print(f"error: cannot write {args.eeprom}", file=sys.stderr)
                return 1
            return 0
        if args.cmd == "wipe":
            store.wipe()
            if not store.save():
                print(f"error: cannot write {args.eeprom}", file=sys.stderr)
                return 1
            print(f"{args.eeprom}: wiped, {len(PARAMS)} parameters on defaults")
            return 0
    except (ParmError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 2
