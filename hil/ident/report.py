"""Outputs of an identification: identified.toml (a plant file), identify.json, the plots and report.md."""
from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import tomlkit
from scipy import signal

from hil.ident import plots
from hil.ident.unit_model import CONFIDENCE, PHYSICAL
from hil.ident.validate import identified_state_space, true_state_space
from hil.plant import load_plant

__all__ = ["identified_values", "write_plant_file", "write_json", "write_plots", "write_report", "comparison"]

IO_IDEAL = {"seed": 1, "counter_clock_hz": 10e6,
            "gate": {"range": [0.0, 1.0], "resolution": 0.0, "offset": 0.0, "noise_std": 0.0},
            "power": {"range": [0.0, 1.25], "resolution": 0.0, "offset": 0.0, "noise_std": 0.0},
            "head": {"range": [0.0, 1.5], "resolution": 0.0, "offset": 0.0, "noise_std": 0.0},
            "unit_freq": {"pulses_per_revolution": 10, "resolution": 0.0, "offset": 0.0, "noise_std": 0.0},
            "grid_freq": {"pulses_per_cycle": 1, "resolution": 0.0, "offset": 0.0, "noise_std": 0.0}}


def identified_values(unit) -> dict[str, float]:
    """Flat name -> value of everything the plant file and the state space need."""
    v = {k: e.value for k, e in unit.physical.items()}
    v.update(unit.assumptions)
    v.setdefault("T_p", 0.0)
    return v


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, Path):
        return str(x)
    return x


def write_json(path: Path, doc: dict) -> None:
    path.write_text(json.dumps(_jsonable(doc), indent=1) + "\n", encoding="utf-8")


def write_plant_file(path: Path, unit, source_plant: Path | None, title: str) -> None:
    """identified.toml in the plant-file format of configs/plants/textbook_linear.toml (a linear plant)."""
    v = identified_values(unit)
    op = unit.operating_point
    src = tomllib.loads(source_plant.read_text(encoding="utf-8")) if source_plant else {}
    rated_rpm = float(src.get("unit", {}).get("rated_speed_rpm", 300.0))
    rated_hz = float(src.get("grid", {}).get("rated_frequency_hz", 50.0))
    io = src.get("io", IO_IDEAL)
    io = {k: io[k] for k in ("seed", "counter_clock_hz", "gate", "power", "head", "unit_freq", "grid_freq") if k in io}
    doc = tomlkit.document()
    doc.add(tomlkit.comment(f"Identified by hil-bench identify: {title}"))
    doc.add(tomlkit.comment(f"physical parameters with their {CONFIDENCE:.0%} confidence intervals in identify.json;"))
    doc.add(tomlkit.comment("e_qy (flow scale) and e_qx are assumptions, not measurements (the flow is not measured)"))
    doc.add(tomlkit.nl())

    def table(items: list[tuple[str, Any, str]]):
        t = tomlkit.table()
        for key, val, comment in items:
            t.add(key, val)
            if comment:
                t[key].comment(comment)
        return t

    def ci(name):
        e = unit.physical.get(name)
        if e is None:
            return ""
        lo, hi = e.ci
        return f"identified, {CONFIDENCE:.0%} CI [{lo:.4g}, {hi:.4g}]"

    doc.add("plant", table([("name", f"identified_{(source_plant.stem if source_plant else 'unit')}", ""),
                            ("model", "linear", ""),
                            ("description", f"identified from its PRBS tests ({title})", "")]))
    doc.add("linear", table([
        ("e_y", float(v["e_y"]), ci("e_y")), ("e_x", float(v["e_x"]), ci("e_x") + " (e_g - e_n)"),
        ("e_h", float(v["e_h"]), ci("e_h")),
        ("e_qy", float(v["e_qy"]), "ASSUMED: sqrt(h0), orifice law of the guide vanes (flow not measured)"),
        ("e_qx", float(v["e_qx"]), "ASSUMED: the flow does not depend on the speed"),
        ("e_qh", float(v["e_qh"]), ci("e_qh")),
        ("gate0", round(float(op["gate0"]), 6), "pu stroke at the test's operating point (measured)"),
        ("torque0", round(float(op["power0"]), 6), "pu turbine torque there (grid power, measured)"),
        ("flow0", round(float(op["gate0"] * math.sqrt(max(op["head0"], 0.0))), 6),
         "ASSUMED: gate0 sqrt(h0), as e_qy")]))
    doc.add("penstock", table([("type", "rigid", "identified structure: first-order column"),
                               ("T_w", float(v["T_w"]), ci("T_w") + " s")]))
    doc.add("unit", table([("T_a", float(v["T_a"]), ci("T_a") + " s"), ("e_g", float(v["e_g"]), ci("e_g")),
                           ("rated_speed_rpm", rated_rpm, "not identified (from the bench's plant file or default)")]))
    doc.add("servo", table([("T_p", float(max(v.get("T_p", 0.0), 0.0)), ci("T_p") or "not excited / not resolved"),
                            ("T_y", float(v["T_y"]), ci("T_y") + " s"),
                            ("opening_time", 0.0, "not identified (linear range)"),
                            ("closing_time", 0.0, "not identified (linear range)"),
                            ("dead_zone", 0.0, "not identified"), ("stroke_min", 0.0, ""), ("stroke_max", 1.0, "")]))
    doc.add("grid", table([("rated_frequency_hz", rated_hz, "")]))
    io_t = tomlkit.table()
    for k, val in io.items():
        if isinstance(val, dict):
            sub = tomlkit.table()
            for kk, vv in val.items():
                sub.add(kk, vv)
            io_t.add(k, sub)
        else:
            io_t.add(k, val)
    io_t.comment("transducers: those of the tested unit (not identified)")
    doc.add("io", io_t)
    path.write_text(tomlkit.dumps(doc), encoding="utf-8")
    load_plant(path)     # the file must be a valid plant file


def comparison(unit, truth: dict) -> dict:
    """identified vs truth per parameter: relative error (or absolute where the truth is 0) and CI."""
    out = {}
    for name, e in unit.physical.items():
        if name not in truth:
            continue
        tr = float(truth[name])
        lo, hi = e.ci
        rel = (e.value - tr) / abs(tr) if abs(tr) > 1e-9 else None
        out[name] = {"identified": e.value, "truth": tr, "rel_error": rel, "abs_error": e.value - tr,
                     "ci": [lo, hi], "inside_ci": bool(lo <= tr <= hi), "bounded": name in PHYSICAL}
    return out


def _pulse(ss, out: str, dt: float, n: int) -> np.ndarray:
    k = ss.outputs.index(out)
    sysd = signal.cont2discrete((ss.A, ss.B[:, :1], ss.C[k:k + 1], ss.D[k:k + 1, :1]), dt, method="zoh")
    _, y = signal.dimpulse(sysd[:4] + (dt,), n=n)
    return np.asarray(y[0]).ravel()


def write_plots(out: Path, unit, values: dict, truth: dict | None, cors: dict, methods: list,
                period: float) -> list[str]:
    names = []
    idf = lambda bus: identified_state_space(values, bus)   # noqa: E731
    trf = (lambda bus: true_state_space(truth, bus)) if truth else None
    names.append(plots.bode_plot(idf, trf, out / "bode.png").name)
    names.append(plots.step_plot(idf, trf, out / "step.png").name)
    names.append(plots.residual_plot(unit.stages, out / "residuals.png").name)
    for seg_index, (seg, cor) in cors.items():
        bus = seg.phase == "grid"
        n = next(iter(cor.values())).g.size
        dt = seg.clock * seg.period
        omap = {"gate": "y", "head": "h", "power": "m_t", "speed": "x"}
        models = {k: _pulse(identified_state_space(values, bus), omap[k], dt, n) for k in cor}
        truths = {k: _pulse(true_state_space(truth, bus), omap[k], dt, n) for k in cor} if truth else {}
        p = plots.impulse_plot(cor, models, truths, out / f"impulse_test{seg_index + 1}.png",
                               f"pulse responses by correlation, test {seg_index + 1} ({seg.phase}), clock {dt:g} s")
        names.append(p.name)
    for m in methods:
        if "servo_rls_trajectory" in m:
            names.append(plots.rls_plot(m["servo_rls_trajectory"], period,
                                        out / f"rls_test{m['segment'] + 1}.png").name)
            break
    return names


def _f(x, digits=4) -> str:
    if x is None:
        return "-"
    if isinstance(x, str):
        return x
    if isinstance(x, dict):
        return ", ".join(f"{k} {_f(v, digits)}" for k, v in x.items())
    if isinstance(x, (list, tuple)):
        return ", ".join(_f(v, digits) for v in x)
    return f"{x:.{digits}g}"


def write_report(out: Path, doc: dict, pngs: list[str]) -> None:
    L = [f"# Identification of {doc.get('plant_name', 'the unit')}", ""]
    L.append(f"{doc['summary']}")
    L.append("")
    L.append(f"Confidence intervals: {CONFIDENCE:.0%}, normal, from each stage's estimator covariance through "
             "its conversion (delta method).")
    L.append("")
    L.append("## Test segments")
    L.append("")
    for s in doc["segments"]:
        L.append(f"- {s}")
    L.append("")
    cmp_ = doc.get("comparison")
    L.append("## Physical parameters")
    L.append("")
    if cmp_:
        L.append("| parameter | identified | CI | truth | error | inside CI |")
        L.append("|---|---|---|---|---|---|")
        for name, c in cmp_.items():
            err = f"{100 * c['rel_error']:+.2f} %" if c["rel_error"] is not None else f"{c['abs_error']:+.2g} (abs)"
            L.append(f"| {name}{' *' if c['bounded'] else ''} | {c['identified']:.4g} | [{c['ci'][0]:.4g}, {c['ci'][1]:.4g}] | "
                     f"{c['truth']:.4g} | {err} | {'yes' if c['inside_ci'] else 'NO'} |")
        L.append("")
        L.append("\\* the parameters the acceptance bounds apply to. Truth: the plant file's own linearization at "
                 f"the test's operating point ({_f(doc.get('truth', {}).get('operating_point'))}).")
    else:
        L.append("| parameter | identified | CI |")
        L.append("|---|---|---|")
        for name, e in doc["physical"].items():
            L.append(f"| {name} | {e['value']:.4g} | [{e['ci'][0]:.4g}, {e['ci'][1]:.4g}] |")
    L.append("")
    L.append(f"Assumed (not identifiable without a flow measurement): {_f(doc['assumptions'])}.")
    L.append("")
    L.append("## Stages")
    L.append("")
    L.append("| stage | test | method | estimates | order test (F / AIC) | residuals outside band |")
    L.append("|---|---|---|---|---|---|")
    for s in doc["stages"]:
        o = s.get("order")
        ot = f"{o['chosen_f']} / {o['chosen_aic']}" if o else "-"
        L.append(f"| {s['name']} | {s['segment'] + 1} | {s['method']} | "
                 + ", ".join(f"{k} = {v:.4g}" for k, v in s["values"].items())
                 + f" | {ot} | {100 * s['whiteness_outside']:.0f} % |")
    L.append("")
    if doc.get("methods"):
        L.append("## Other estimators (same segments)")
        L.append("")
        for m in doc["methods"]:
            items = {k: v for k, v in m.items() if k not in ("segment", "phase", "loop")}
            L.append(f"- test {m['segment'] + 1} ({m['phase']}, {m['loop']} loop): " + "; ".join(
                f"{k} = {_f(v)}" for k, v in items.items()))
        L.append("")
    if doc.get("cross_validation"):
        L.append("## Cross-validation")
        L.append("")
        cv = doc["cross_validation"]
        L.append(f"Model of this run on the validation run (PRBS seed {cv['seed']}): fit = 100 (1 - |y - y_model| / "
                 "|y - mean y|) %.")
        L.append("")
        for r in cv["fits"]:
            L.append(f"- {r['phase']} test: " + ", ".join(f"{k} {v:.1f} %" for k, v in r["fit_percent"].items()))
        if cv.get("own_fits"):
            L.append("- on its own run: " + "; ".join(", ".join(f"{k} {v:.1f} %" for k, v in r["fit_percent"].items())
                                                       for r in cv["own_fits"]))
        if cv.get("parameters"):
            L.append("- validation run identified on its own: " + ", ".join(
                f"{k} {v:.4g}" for k, v in cv["parameters"].items()))
        L.append("")
    if doc.get("tuner"):
        t = doc["tuner"]
        L.append("## Tuner on the identified model")
        L.append("")
        L.append(f"hil-bench tune's optimizer ({t['criterion']} criterion, {t['form'].upper()}, zeta >= {t['zeta_min']}): "
                 f"identified Kp {t['identified']['kp']:.4g}, T_I {t['identified']['ti']:.4g} s against true "
                 f"Kp {t['true']['kp']:.4g}, T_I {t['true']['ti']:.4g} s: distance {100 * t['kp_distance']:+.1f} % / "
                 f"{100 * t['ti_distance']:+.1f} % (stated bound {100 * t['bound']:.0f} %: "
                 f"{'within' if t['within_bound'] else 'OUTSIDE'}); the identified gains on the true plant: ITAE "
                 f"{t['itae_ratio']:.3f} x the true optimum, damping {t['identified_gains_on_true_plant']['zeta']:.3f}.")
        L.append("")
    if doc.get("notes"):
        L.append("## Notes")
        L.append("")
        for n in doc["notes"]:
            L.append(f"- {n}")
        L.append("")
    L.append("## Wall time")
    L.append("")
    L.append(", ".join(f"{k} {v:.1f} s" for k, v in doc["wall_time_s"].items()))
    L.append("")
    L.append("## Plots")
    L.append("")
    for p in pngs:
        L.append(f"![{p}]({p})")
        L.append("")
    (out / "report.md").write_text("\n".join(L), encoding="utf-8")
