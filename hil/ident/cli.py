"""`hil-bench identify`: identification of the hydro unit from its own PRBS test data.

    hil-bench identify --plant PLANT.toml --out DIR [--loop open|closed] [--seed N]
                       [--power P] [--validation-seed M] [--bus SPEC] [--wall-timeout S] [--force]
    hil-bench identify --run RUNDIR --out DIR [--force]

--plant: writes the test scenario (hil/ident/scenario.py) to DIR/test_scenario.toml, runs it on the
bench through the firmware and the plant (hil-bench run's own entry point, into DIR/run), then
identifies the unit from DIR/run/trace.csv; a second run with PRBS seed M (default N + 1, 0 = none)
in DIR/validation_run cross-validates the model.  --run: identifies from a recorded run directory.

DIR receives identified.toml (a linear plant file: [plant], [linear], [penstock], [unit], [servo],
[grid], [io]), identify.json (every estimate with its confidence interval, the stages, order tests,
the other estimators, the comparison with the truth the bench knows, cross-validation, tuner), the
plots and report.md.  Bad input or a fit without physical meaning: one line on stderr naming the
problem and what to change, exit 2, and no identified.toml.
"""
from __future__ import annotations

import argparse
import shutil
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

from hil.ident.convert import NonPhysicalFit
from hil.ident.methods import compare_methods, cor_channels
from hil.ident.prbs import excitation_order
from hil.ident.record import RecordError, RunRecord, Segment, read_run
from hil.ident.report import (comparison, identified_values, write_json, write_plant_file, write_plots,
                              write_report)
from hil.ident.scenario import design, scenario_text
from hil.ident.unit_model import IdentificationError, UnitResult, identify_unit
from hil.ident.validate import cross_validate, truth as plant_truth, tuner_comparison
from hil.plant import PlantConfigError, load_plant

PROG = "hil-bench identify"
OUT_MARKERS = ("identify.json", "report.md", "identified.toml", "test_scenario.toml")


class UsageError(ValueError):
    """Bad arguments or input: exit 2."""


def _prepare_out(out: Path, force: bool) -> None:
    if out.exists() and any(out.iterdir()):
        if not force:
            raise UsageError(f"{out} already exists and is not empty (use --force to replace an earlier identification)")
        if not any((out / m).exists() for m in OUT_MARKERS):
            raise UsageError(f"{out} is not empty and does not look like an identification directory: not replacing it")
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)


def check_segment(seg: Segment) -> list[str]:
    """Too short, PRBS period longer than the record, not persistently exciting: IdentificationError.
    Returns notes."""
    notes = []
    T = seg.period
    if seg.ticks < seg.period_ticks:
        raise IdentificationError(
            f"{seg.describe()}: the PRBS period ({seg.period_ticks * T:.1f} s = (2^{seg.n} - 1) x {seg.clock} ticks) "
            f"is longer than the record ({seg.ticks * T:.1f} s): lower IDENT_N or IDENT_CLOCK, or let the test run "
            "(IDENT_PERIODS >= 2, no abort)")
    if seg.whole_periods < 2:
        raise IdentificationError(
            f"{seg.describe()}: too short a record: {seg.ticks / seg.period_ticks:.2f} PRBS periods, at least 2 whole "
            "periods are needed (IDENT_PERIODS >= 2; an aborted test: remove the cause of the abort and repeat)")
    if seg.aborted:
        notes.append(f"{seg.describe()}: the test was aborted; its {seg.whole_periods} whole periods are used")
    u = seg.signals["u"]
    prbs = seg.prbs()
    if seg.loop == "open":
        du = u - seg.before["u"]
        realized = float(abs(du @ prbs) / (prbs @ prbs)) if prbs @ prbs > 0 else 0.0
        if realized < 0.5:
            raise IdentificationError(
                f"{seg.describe()}: not persistently exciting: the gate command carries only {100 * realized:.0f} % "
                "of the PRBS (clipped by the opening limit or the stroke limits?): move the operating point away "
                "from the limits or lower IDENT_AMP")
    clock_samples = u[::seg.clock]
    need = 4
    order = excitation_order(clock_samples, need)
    if order < need:
        raise IdentificationError(
            f"{seg.describe()}: not persistently exciting: the gate command is exciting of order {order} only "
            f"(at least {need} needed): raise IDENT_AMP, check that the gate follows the test signal")
    return notes


def analyse(rec: RunRecord) -> tuple[UnitResult, dict, list[dict], list[str]]:
    """Identify the unit from a run record: (unit, COR results by segment, other estimators, notes)."""
    notes = list(rec.notes)
    usable: list[Segment] = []
    problems = []
    for seg in rec.segments:
        try:
            notes += check_segment(seg)
            usable.append(seg)
        except IdentificationError as exc:
            problems.append(str(exc))
    phases = {s.phase for s in usable}
    if not {"isolated", "grid"} <= phases:
        raise IdentificationError(problems[0] if problems else
                                  "the record needs one isolated and one grid identification test "
                                  f"(found: {', '.join(s.describe() for s in rec.segments)})")
    notes += [f"not used: {p}" for p in problems]
    try:
        unit = identify_unit(usable)
    except (np.linalg.LinAlgError, FloatingPointError, ZeroDivisionError) as exc:
        raise IdentificationError(f"the identification failed numerically ({exc}): the record does not fit the "
                                  "unit's model structure (see docs/IDENTIFICATION.md); check the transducers "
                                  "and the test segments") from exc
    cors: dict = {}
    methods: list[dict] = []
    for seg in usable:
        cor = None
        if seg.loop == "open":
            try:
                cor = cor_channels(seg)
                cors[seg.index] = (seg, cor)
            except ValueError as exc:
                notes.append(f"COR of test {seg.index + 1}: {exc}")
        else:
            notes.append(f"test {seg.index + 1}: closed loop, the gate command is not the PRBS: no COR on the plant")
        try:
            methods.append(compare_methods(seg, cor))
        except (ValueError, NonPhysicalFit, ArithmeticError) as exc:
            notes.append(f"comparison estimators of test {seg.index + 1}: {exc}")
    notes += unit.notes
    return unit, cors, methods, notes


def _stage_doc(s) -> dict:
    est = s.estimates()
    return {"name": s.name, "segment": s.segment, "method": s.method, "values": s.values,
            "ci": {k: e.as_dict() for k, e in est.items()},
            "theta": dict(zip(s.fit.names, s.fit.theta.tolist())), "loss": s.fit.loss,
            "order": None if s.order is None else {"chosen_f": s.order.chosen_f, "chosen_aic": s.order.chosen_aic,
                                                   "table": s.order.rows()},
            "continuous": {"num": s.num.tolist(), "den": s.den.tolist()},
            "whiteness_outside": s.white["fraction_outside"], "whiteness_band": s.white["band"], "notes": s.notes}


def _plant_name(path: Path) -> str:
    try:
        return str(tomllib.loads(path.read_text(encoding="utf-8"))["plant"]["name"])
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        return path.name


def identify_run(run_dir: Path, out: Path, title: str, extra: dict | None = None) -> dict:
    """Identify from run_dir, write every output into out; returns the identify.json document."""
    t0 = time.monotonic()
    rec = read_run(run_dir)
    unit, cors, methods, notes = analyse(rec)
    values = identified_values(unit)
    t_ident = time.monotonic() - t0
    doc: dict = {"plant": str(rec.plant_path) if rec.plant_path else None, "run": str(run_dir),
                 "plant_name": _plant_name(rec.plant_path) if rec.plant_path else run_dir.name,
                 "segments": [s.describe() for s in rec.segments],
                 "physical": {k: e.as_dict() for k, e in unit.physical.items()},
                 "assumptions": unit.assumptions, "operating_point": unit.operating_point,
                 "stages": [_stage_doc(s) for s in unit.stages],
                 "methods": [{k: v for k, v in m.items() if k != "servo_rls_trajectory"} for m in methods],
                 "notes": notes, "wall_time_s": {"identification": t_ident}}
    doc.update(extra or {})
    truth = None
    if rec.plant_path is not None:
        try:
            truth = plant_truth(rec.plant_path, unit.operating_point["gate0"])
            doc["truth"] = truth
            doc["comparison"] = comparison(unit, truth)
            t1 = time.monotonic()
            doc["tuner"] = tuner_comparison(values, truth, rec.period)
            doc["wall_time_s"]["tuner"] = time.monotonic() - t1
        except (PlantConfigError, ValueError) as exc:
            notes.append(f"no comparison with the run's plant file: {exc}")
            truth = None
    summary = f"{title}: " + ", ".join(
        f"{k} = {unit.physical[k].value:.4g}" for k in ("T_w", "T_a", "e_n", "e_y", "e_h", "e_x", "T_y"))
    doc["summary"] = summary
    pngs = write_plots(out, unit, values, truth, cors, methods, rec.period)
    write_plant_file(out / "identified.toml", unit, rec.plant_path, title)
    doc["unit"] = unit
    return doc


def _finish(out: Path, doc: dict, pngs: list[str]) -> None:
    doc.pop("unit", None)
    write_json(out / "identify.json", doc)
    write_report(out, doc, pngs)


def _bench(scenario: Path, run_dir: Path, bus: str | None, duration: float, period: float,
           wall_timeout: float | None) -> tuple[int, float]:
    """hil-bench run's own entry point, lockstep; a wall budget for >= 20 ticks/s (a loaded machine)."""
    from hil.bench import run as bench_run
    budget = wall_timeout if wall_timeout is not None else duration / period / 20.0 + 120.0
    t0 = time.monotonic()
    code = bench_run.run(scenario, run_dir, bus, "lockstep", None, True, wall_budget=budget)
    return code, time.monotonic() - t0


def _print_summary(doc: dict, out: Path) -> None:
    print(doc["summary"])
    cmp_ = doc.get("comparison")
    if cmp_:
        for name, c in cmp_.items():
            if c["bounded"] or name == "e_g":
                err = f"{100 * c['rel_error']:+6.2f} %" if c["rel_error"] is not None else f"{c['abs_error']:+.2g} abs"
                print(f"  {name:5s} {c['identified']:9.4g}  truth {c['truth']:9.4g}  {err}  CI [{c['ci'][0]:.4g}, "
                      f"{c['ci'][1]:.4g}] {'inside' if c['inside_ci'] else 'OUTSIDE'}")
    print(f"identified plant: {out / 'identified.toml'}")
    print(f"report: {out / 'report.md'}")


def run_plant(args) -> int:
    plant = Path(args.plant)
    try:
        load_plant(plant)
        doc_p = tomllib.loads(plant.read_text(encoding="utf-8"))
    except (PlantConfigError, OSError, tomllib.TOMLDecodeError) as exc:
        raise UsageError(f"--plant: {exc}") from exc
    d = design(plant, doc_p, args.loop, args.seed, args.power)
    vseed = args.validation_seed if args.validation_seed is not None else (args.seed % 63) + 1
    if vseed and vseed == args.seed:
        raise UsageError("--validation-seed must differ from --seed (0 = no validation run)")
    if vseed:
        design(plant, doc_p, args.loop, vseed, args.power)      # validated before anything runs
    out = Path(args.out).resolve()
    _prepare_out(out, args.force)
    scen = out / "test_scenario.toml"
    scen.write_text(scenario_text(d, f"ident_{plant.stem}_{args.loop}_seed{args.seed}"), encoding="utf-8")
    print(f"{PROG}: identification test of {plant} ({args.loop} loop, seed {args.seed}): {d.duration:g} s simulated")
    code, wall_run = _bench(scen, out / "run", args.bus, d.duration, d.period, args.wall_timeout)
    notes = []
    if code == 2:
        notes.append(f"the bench run ended with an error (see {out / 'run' / 'report.md'})")
    elif code == 1:
        notes.append(f"the bench run's criterion failed (see {out / 'run' / 'report.md'})")
    title = f"{plant.name}, {args.loop} loop, PRBS seed {args.seed}"
    try:
        doc = identify_run(out / "run", out, title, {"loop": args.loop, "seed": args.seed, "design": {
            "power": d.power, "phases": [vars(p) for p in d.phases], "params": d.params}})
    except (RecordError, IdentificationError, NonPhysicalFit) as exc:
        _fail(out, str(exc) + (f" ({notes[0]})" if notes else ""))
        return 2
    doc["notes"] = notes + doc["notes"]
    doc["wall_time_s"]["bench_run"] = wall_run
    unit = doc["unit"]
    if vseed:
        vscen = out / "validation_scenario.toml"
        vd = design(plant, doc_p, args.loop, vseed, args.power)
        vscen.write_text(scenario_text(vd, f"ident_{plant.stem}_{args.loop}_seed{vseed}"), encoding="utf-8")
        print(f"{PROG}: validation run (PRBS seed {vseed})")
        vcode, vwall = _bench(vscen, out / "validation_run", args.bus, vd.duration, vd.period, args.wall_timeout)
        doc["wall_time_s"]["validation_run"] = vwall
        try:
            vrec = read_run(out / "validation_run")
            values = identified_values(unit)
            cv = {"seed": vseed, "fits": cross_validate(values, vrec.segments),
                  "own_fits": cross_validate(values, read_run(out / "run").segments)}
            try:
                vunit = identify_unit([s for s in vrec.segments if s.whole_periods >= 2])
                cv["parameters"] = {k: e.value for k, e in vunit.physical.items()}
            except (IdentificationError, NonPhysicalFit) as exc:
                cv["parameters_error"] = str(exc)
            doc["cross_validation"] = cv
        except (RecordError, ValueError) as exc:
            doc["notes"].append(f"cross-validation run unusable (bench exit {vcode}): {exc}")
    pngs = sorted(p.name for p in out.glob("*.png"))
    _finish(out, doc, pngs)
    _print_summary(doc, out)
    return 0


def _fail(out: Path, message: str) -> None:
    """No file that looks like an identified plant; the reason in identify.json and on stderr."""
    for name in ("identified.toml",):
        p = out / name
        if p.exists():
            p.unlink()
    write_json(out / "identify.json", {"error": message})
    print(f"{PROG}: {message}", file=sys.stderr)


def run_record(args) -> int:
    run_dir = Path(args.run)
    if not run_dir.is_dir():
        raise UsageError(f"--run {run_dir}: no such run directory")
    out = Path(args.out).resolve()
    if out == run_dir.resolve():
        raise UsageError("--out must not be the run directory itself")
    _prepare_out(out, args.force)
    try:
        doc = identify_run(run_dir, out, f"run {run_dir.name}")
    except (RecordError, IdentificationError, NonPhysicalFit) as exc:
        _fail(out, str(exc))
        return 2
    pngs = sorted(p.name for p in out.glob("*.png"))
    _finish(out, doc, pngs)
    _print_summary(doc, out)
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=PROG, description="identify the hydro unit from its own PRBS test data",
                                 epilog="exit status: 0 identified (identified.toml written), 2 bad input or a test "
                                        "that cannot be identified (what to change on stderr, no identified.toml)")
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--plant", help="plant file: run the identification test on it through the bench, then identify")
    src.add_argument("--run", help="a recorded run directory (hil-bench run) holding identification tests")
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--loop", choices=("open", "closed"), default="open",
                    help="open: PRBS on the gate in opening control; closed: PRBS on the frequency / power set point")
    ap.add_argument("--seed", type=int, default=1, help="PRBS seed (initial register of the tests, 1..63)")
    ap.add_argument("--power", type=float, default=None,
                    help="operating point of a nonlinear plant, pu of rated power (default 0.7)")
    ap.add_argument("--validation-seed", type=int, default=None,
                    help="PRBS seed of the cross-validation run (default seed + 1; 0 = no validation run)")
    ap.add_argument("--bus", default=None, help="bench bus (default: hil.netns's choice)")
    ap.add_argument("--wall-timeout", type=float, default=None, metavar="S",
                    help="wall-time budget of each bench run (default: the run at >= 20 ticks/s, plus 2 min)")
    ap.add_argument("--force", action="store_true", help="replace an earlier identification in --out")
    args = ap.parse_args(argv)
    if args.wall_timeout is not None and not args.wall_timeout > 0:
        print(f"{PROG}: --wall-timeout must be > 0", file=sys.stderr)
        return 2
    if args.run and (args.power is not None or args.validation_seed is not None or args.loop != "open"
                     or args.seed != 1):
        print(f"{PROG}: --run identifies a recorded run: --loop, --seed, --power and --validation-seed "
              "belong to --plant", file=sys.stderr)
        return 2
    try:
        return run_plant(args) if args.plant else run_record(args)
    except UsageError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:          # design(): bad loop, seed or power
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:          # the bench stopped its processes on the way out
        print(f"{PROG}: interrupted (--out may hold a partial run)", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
