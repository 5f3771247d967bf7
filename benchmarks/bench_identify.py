"""Identification figures (the identification issue): `hil-bench identify` through the bench on

* the textbook linear unit with 0.001 pu of noise on every transducer, open and closed loop (with
  the cross-validation run on a second PRBS seed),
* the nonlinear Francis unit at three operating points (its own transducer noise), open loop,
* the Kaplan unit (its own transducer noise), open loop,

printing identified against the truth (relative error, confidence interval, inside or not), open
against closed loop, the cross-validation fits, the tuner distance and the wall time per run and per
identification.  Each case is one `hil-bench identify --plant` (a bench run of ~5 min simulated);
expect several minutes of wall time per case.

    python benchmarks/bench_identify.py [--out DIR] [--cases textbook_open,textbook_closed,francis,kaplan]
                                        [--rerun DIR]   # re-identify the runs kept in DIR (no bench)
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from hil.ident.unit_model import PHYSICAL  # noqa: E402
from tests.support.ident_data import noisy_doc, plant_toml  # noqa: E402

BOUNDS = {"textbook": 0.05, "francis": 0.10, "kaplan": None}


def noisy_textbook(path: Path) -> Path:
    """The textbook unit with 0.001 pu noise on every transducer (as the identification tests)."""
    path.write_text(plant_toml(noisy_doc(0.001)))
    return path


def identify(args: list[str]) -> tuple[int, float, str]:
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "hil.bench.cli", "identify", *args], capture_output=True, text=True,
                       cwd=REPO)
    return p.returncode, time.monotonic() - t0, p.stderr.strip().splitlines()[-1] if p.stderr.strip() else ""


def table(name: str, out: Path, bound: float | None) -> dict:
    doc = json.loads((out / "identify.json").read_text())
    if "error" in doc:
        print(f"{name}: ERROR {doc['error']}")
        return {"name": name, "error": doc["error"]}
    print(f"\n{name}  ({out})")
    print(f"  {'param':6s} {'identified':>11s} {'truth':>10s} {'error':>9s}  {'99 % CI':>22s}  inside")
    worst, all_in = 0.0, True
    for k, c in doc["comparison"].items():
        if not (c["bounded"] or k in ("e_g", "T_p", "e_qh", "r_f")):
            continue
        err = f"{100 * c['rel_error']:+7.2f} %" if c["rel_error"] is not None else f"{c['abs_error']:+.1e}"
        print(f"  {k:6s} {c['identified']:11.5g} {c['truth']:10.5g} {err:>9s}  [{c['ci'][0]:9.5g}, {c['ci'][1]:9.5g}]  "
              f"{'yes' if c['inside_ci'] else 'NO'}")
        if c["bounded"]:
            worst = max(worst, abs(c["rel_error"]))
            all_in &= c["inside_ci"]
    t = doc.get("tuner")
    if t:
        print(f"  tuner ({t['criterion']}): Kp {t['identified']['kp']:.4g} vs {t['true']['kp']:.4g} "
              f"({100 * t['kp_distance']:+.1f} %), T_I {t['identified']['ti']:.4g} vs {t['true']['ti']:.4g} "
              f"({100 * t['ti_distance']:+.1f} %), ITAE on the true plant {t['itae_ratio']:.3f} x optimum")
    cv = doc.get("cross_validation")
    if cv:
        for r in cv["fits"]:
            print(f"  cross-validation (seed {cv['seed']}), {r['phase']}: "
                  + ", ".join(f"{k} {v:.1f} %" for k, v in r["fit_percent"].items()))
        if cv.get("parameters"):
            print("  validation run on its own: " + ", ".join(f"{k} {cv['parameters'][k]:.4g}" for k in PHYSICAL))
    w = doc["wall_time_s"]
    print("  wall time: " + ", ".join(f"{k} {v:.1f} s" for k, v in w.items()))
    verdict = "" if bound is None else (f"  bound {100 * bound:.0f} %: worst {100 * worst:.2f} % -> "
                                        f"{'PASS' if worst <= bound else 'FAIL'}"
                                        + (", all inside their CI" if all_in else ", NOT all inside their CI"))
    if verdict:
        print(verdict)
    return {"name": name, "worst": worst, "all_inside": all_in, "wall": w}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help="keep the runs here (default: a temporary folder)")
    ap.add_argument("--cases", default="textbook_open,textbook_closed,francis,kaplan")
    ap.add_argument("--rerun", type=Path, default=None, help="re-identify the runs kept in this folder")
    args = ap.parse_args()
    base = args.out or args.rerun or Path(tempfile.mkdtemp(prefix="bench_identify_"))
    base.mkdir(parents=True, exist_ok=True)
    cases = args.cases.split(",")
    plant_tb = noisy_textbook(base / "textbook_noisy.toml")
    jobs = []
    if "textbook_open" in cases:
        jobs.append(("textbook, open loop", "textbook", ["--plant", plant_tb, "--loop", "open", "--seed", "1"], "tb_open"))
    if "textbook_closed" in cases:
        jobs.append(("textbook, closed loop", "textbook", ["--plant", plant_tb, "--loop", "closed", "--seed", "1"],
                     "tb_closed"))
    if "francis" in cases:
        for p in (0.4, 0.6, 0.8):
            jobs.append((f"Francis, {p:g} pu, open loop", "francis",
                         ["--plant", REPO / "configs/plants/francis_medium_head.toml", "--power", str(p),
                          "--validation-seed", "0"], f"francis_{p:g}"))
    if "kaplan" in cases:
        jobs.append(("Kaplan, 0.6 pu, open loop", "kaplan",
                     ["--plant", REPO / "configs/plants/kaplan_low_head.toml", "--power", "0.6",
                      "--validation-seed", "0"], "kaplan_0.6"))
    results = []
    for name, kind, argv, sub in jobs:
        out = base / sub
        if args.rerun:
            code, wall, err = identify(["--run", out / "run", "--out", base / f"{sub}_re", "--force"])
            out = base / f"{sub}_re"
        else:
            code, wall, err = identify([*map(str, argv), "--out", str(out), "--force"])
        print(f"{name}: exit {code}, {wall:.0f} s wall" + (f" ({err})" if code else ""))
        if (out / "identify.json").is_file():
            results.append(table(name, out, BOUNDS[kind]))
    print("\nsummary")
    for r in results:
        if "error" in r:
            print(f"  {r['name']:28s} ERROR")
        else:
            w = r["wall"]
            print(f"  {r['name']:28s} worst {100 * r['worst']:5.2f} %  all inside CI: {r['all_inside']}  "
                  f"bench {w.get('bench_run', 0):.0f} s, identification {w['identification']:.1f} s")
    print(f"runs kept in {base}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
