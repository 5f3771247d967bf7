"""`hil-bench tune`: offline optimization of the adaptive gain table (seed 000, 离线按子域优化).

At every point of a head x power grid the plant is linearized
(hil.plant: `linearize` + `state_space`, servomotor in its linear range),
discretized exactly (ZOH) at the control period T, and closed with the
firmware's positional PID exactly as the firmware computes it
(trapezoidal integral, backward-difference derivative, error
e = -x - b_p (y - y0) with the permanent droop b_p on the measured stroke).
The gains (Kp, T_I, T_D) minimize the criterion

    J = ITAE of the speed deviation after a step of the isolated load,
        ∫ t |x(t)| dt over the horizon, normalized by the step size,

subject to a stability-margin constraint: every closed-loop pole z has a
continuous-equivalent damping ratio zeta = -Re(s)/|s| >= zeta_min,
s = ln(z)/T (default 0.5), and |z| < 1. scipy.optimize.minimize
(Nelder-Mead on log-gains, constraint as a penalty) starts from Kundur's
temporary-droop rule (Power System Stability and Control, 9.1.4, after
Hovey): R_T = [2.3 - (T_w - 1) 0.15] T_w / T_M, T_R = [5.0 - (T_w - 1) 0.5] T_w,
i.e. Kp = 1/R_T, T_I = T_R.

Output: a .parm defaults file with ADT_ENABLE, the grid breakpoints
ADT_HEAD_i / ADT_PWR_j and ADT_KP/KI/KD_HiPj (Ki = Kp/T_I, Kd = Kp T_D: the
format governor_fw/params' table accepts), and beside it a JSON file with
each point's linearization, ITAE, damping and the Kundur reference.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import optimize

from hil.plant import PlantConfigError, discretize_zoh, load_plant

DEFAULT_HEADS = (0.8, 1.0, 1.2)    # = ADT_HEADS of the firmware's parameter table
DEFAULT_POWERS = (0.2, 0.6, 1.0)   # = ADT_POWERS
BOUNDS = {"kp": (0.05, 50.0), "ti": (0.2, 100.0), "td": (0.0, 2.0)}


def kundur_rule(T_w: float, T_M: float) -> tuple[float, float]:
    """Kundur's temporary droop R_T and reset time T_R (s) for a rigid water column."""
    R_T = (2.3 - (T_w - 1.0) * 0.15) * T_w / T_M
    T_R = (5.0 - (T_w - 1.0) * 0.5) * T_w
    return R_T, T_R


def hovey_stable(kp: float, ki: float, T_w: float, T_M: float) -> bool:
    """Routh-Hurwitz (Hovey) stability of the ideal unit with a PI governor, continuous time.

    Ideal turbine (1 - T_w s)/(1 + T_w s / 2), rigid column, generator 1/(T_M s),
    no self-regulation, no servomotor lag, b_p = 0: characteristic polynomial
    (T_M T_w / 2) s^3 + (T_M - Kp T_w) s^2 + (Kp - Ki T_w) s + Ki.
    """
    a3, a2, a1, a0 = T_M * T_w / 2.0, T_M - kp * T_w, kp - ki * T_w, ki
    return a2 > 0 and a1 > 0 and a0 > 0 and a2 * a1 > a3 * a0


@dataclass
class LoopModel:
    """Discrete plant (Phi, Gamma_u, Gamma_d) and the rows of x (speed) and y (stroke)."""

    Phi: np.ndarray
    Gu: np.ndarray
    Gd: np.ndarray
    cx: np.ndarray
    cy: np.ndarray
    cm: np.ndarray  # turbine torque m_t (= power at rated speed)
    dy: float  # direct feedthrough of the command to the stroke (T_y = 0)
    period: float
    criterion: str = "speed"
    droop: float = 0.0


def loop_model(ss, period: float, criterion: str = "speed", droop: float = 0.0) -> LoopModel:
    """From hil.plant's StateSpace (inputs y_cmd|y, m_g0; outputs x, y, h, q, m_t).

    criterion "speed": isolated unit, e = -x - b_p y, disturbance = load step, output x.
    criterion "power": infinite bus (ss built with bus=True), power control
    e = e_p (Pc - P), disturbance = set-point step Pc, output P - Pc.
    """
    A, B, C = ss.A, ss.B, ss.C
    if criterion == "power":
        # on the infinite bus the speed is held: its state has no dynamics (a pole at s = 0
        # that neither the gate nor the set point reaches) -- drop it
        keep = [i for i, name in enumerate(ss.states) if name != "x"]
        A, B, C = A[np.ix_(keep, keep)], B[keep], C[:, keep]
    Phi, Gam = discretize_zoh(A, B, period)
    ix, iy, im = ss.outputs.index("x"), ss.outputs.index("y"), ss.outputs.index("m_t")
    return LoopModel(Phi, Gam[:, 0].copy(), Gam[:, 1].copy(), C[ix].copy(), C[iy].copy(),
                     C[im].copy(), float(ss.D[iy, 0]), period, criterion, droop)


def closed_loop(m: LoopModel, kp: float, ti: float, td: float, droop: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(A_cl, b, c_out, offset) of the discrete closed loop over z = (plant states, I[k-1], e[k-1]).

    Positional PID of the firmware: u = Kp e + I + KD (e - e_prev), I = I_prev + KI (e + e_prev),
    KI = Kp T / (2 T_I), KD = Kp T_D / T (deviations from the operating point).
    The disturbance (unit step) enters through b; the judged output is c_out . z + offset.
    """
    if m.dy != 0.0:
        raise ValueError("tuning needs a servomotor state (T_y > 0): with an ideal servomotor the stroke is the command")
    droop = m.droop if droop is None else droop
    T = m.period
    KI = kp * T / (2.0 * ti) if math.isfinite(ti) else 0.0
    KD = kp * td / T
    n = m.Phi.shape[0]
    if m.criterion == "speed":
        ce = -(m.cx + droop * m.cy)              # e[k] = ce . xp[k]
        r_gain = 0.0
        c_out, offset = m.cx, 0.0
    else:
        ce = -droop * m.cm                       # e = e_p (Pc - P), Pc steps by 1
        r_gain = droop
        c_out, offset = m.cm, -1.0
    # u[k] = (Kp + KI + KD) e[k] + I_prev + (KI - KD) e_prev
    ku = kp + KI + KD
    A = np.zeros((n + 2, n + 2))
    A[:n, :n] = m.Phi + np.outer(m.Gu, ku * ce)
    A[:n, n] = m.Gu
    A[:n, n + 1] = m.Gu * (KI - KD)
    A[n, :n] = KI * ce                           # I[k] = I_prev + KI (e[k] + e_prev)
    A[n, n] = 1.0
    A[n, n + 1] = KI
    A[n + 1, :n] = ce                            # e_prev' = e[k]
    b = np.zeros(n + 2)
    if m.criterion == "speed":
        b[:n] = m.Gd
    else:
        b[:n] = m.Gu * ku * r_gain
        b[n] = KI * r_gain
        b[n + 1] = r_gain
    cz = np.zeros(n + 2)
    cz[:n] = c_out
    return A, b, cz, offset


def damping(A: np.ndarray, period: float) -> tuple[float, float]:
    """(spectral radius, smallest continuous-equivalent damping ratio) of a discrete system."""
    z = np.linalg.eigvals(A)
    rho = float(np.max(np.abs(z)))
    zs = z[np.abs(z) > 1e-9]
    s = np.log(zs.astype(complex)) / period
    zeta = -s.real / np.maximum(np.abs(s), 1e-12)
    # the integrator's pole at z = 1 of a b_p = 0 loop is cancelled by nothing: keep it honest
    return rho, float(np.min(zeta)) if zeta.size else 1.0


def load_step_response(A: np.ndarray, b: np.ndarray, cx: np.ndarray, steps: int, size: float = 1.0,
                       stride: int = 1, offset: float = 0.0) -> np.ndarray:
    """Output c.z + offset after a unit disturbance step at k = 0 (speed deviation after a load
    step, or power error after a set-point step), sampled every `stride` ticks.

    Exact at the samples: z[k+s] = A^s z[k] + (A^(s-1) + ... + I) b.
    """
    n = A.shape[0]
    As = np.linalg.matrix_power(A, stride)
    bs = np.zeros(n)
    Ak = np.eye(n)
    for _ in range(stride):
        bs += Ak @ b
        Ak = Ak @ A
    bs *= size
    cxz = np.zeros(n)
    cxz[: cx.size] = cx
    count = steps // stride
    out = np.empty(count)
    z = np.zeros(n)
    for k in range(count):
        out[k] = cxz @ z + offset * size
        z = As @ z + bs
    return out


def itae_of(x: np.ndarray, dt: float) -> float:
    """∫ t |x| dt of samples x[k] at t = k dt (trapezoidal rule)."""
    f = np.arange(x.size) * dt * np.abs(x)
    return float((np.sum(f) - 0.5 * (f[0] + f[-1])) * dt)


def _stride(period: float) -> int:
    return max(1, int(round(0.05 / period)))


def evaluate(m: LoopModel, kp: float, ti: float, td: float, horizon: float, zeta_min: float) -> dict[str, float]:
    A, b, c, off = closed_loop(m, kp, ti, td)
    rho, zeta = damping(A, m.period)
    steps = int(round(horizon / m.period))
    st = _stride(m.period)
    x = load_step_response(A, b, c, steps, stride=st, offset=off) if rho < 1.0 else np.full(steps, np.nan)
    return {"kp": kp, "ti": ti, "td": td, "rho": rho, "zeta": zeta,
            "itae": itae_of(x, m.period * st) if rho < 1.0 else math.inf,
            "max_dev": float(np.max(np.abs(x))) if rho < 1.0 else math.inf,
            "stable": rho < 1.0, "meets_margin": rho < 1.0 and zeta >= zeta_min - 1e-9}


def optimize_gains(m: LoopModel, T_w: float, T_M: float, zeta_min: float = 0.5,
                   form: str = "pid", horizon: float | None = None) -> dict[str, Any]:
    """Minimize the ITAE of the judged output after a unit step with zeta >= zeta_min. Returns the best point."""
    horizon = horizon if horizon is not None else max(40.0, 15.0 * T_w + 10.0 * T_M / max(T_w, 0.5) / 2.0)
    R_T, T_R = kundur_rule(T_w, T_M)
    kp0, ti0 = 1.0 / R_T, T_R

    def unpack(v):
        kp = float(np.clip(math.exp(v[0]), *BOUNDS["kp"]))
        ti = float(np.clip(math.exp(v[1]), *BOUNDS["ti"]))
        td = float(np.clip(v[2], *BOUNDS["td"])) if form == "pid" else 0.0
        return kp, ti, td

    def cost(v):
        kp, ti, td = unpack(v)
        A, b, c, off = closed_loop(m, kp, ti, td)
        rho, zeta = damping(A, m.period)
        if rho >= 1.0:
            return 1e9 * rho
        st = _stride(m.period)
        x = load_step_response(A, b, c, int(round(horizon / m.period)), stride=st, offset=off)
        j = itae_of(x, m.period * st)
        if zeta < zeta_min:
            j *= 1.0 + 50.0 * (zeta_min - zeta)  # soft wall: the margin constraint
        return j

    starts = [[math.log(kp0), math.log(ti0)] + ([0.0] if form == "pid" else [])]
    starts.append([math.log(kp0 * 0.6), math.log(ti0 * 1.5)] + ([0.2 * T_w] if form == "pid" else []))
    best = None
    for x0 in starts:
        res = optimize.minimize(cost, x0, method="Nelder-Mead",
                                options={"xatol": 1e-3, "fatol": 1e-6, "maxiter": 600})
        if best is None or res.fun < best.fun:
            best = res
    kp, ti, td = unpack(best.x)
    out = evaluate(m, kp, ti, td, horizon, zeta_min)
    kund = evaluate(m, kp0, ti0, 0.0, horizon, zeta_min)
    out.update({"ki": kp / ti, "kd": kp * td, "horizon_s": horizon, "zeta_min": zeta_min,
                "kundur": {"R_T": R_T, "T_R": T_R, "kp": kp0, "ti": ti0, "itae": kund["itae"], "zeta": kund["zeta"]},
                "optimizer": {"nfev": int(best.nfev), "success": bool(best.success), "message": str(best.message)}})
    return out


def operating_gate(plant, head: float, power: float) -> tuple[float | None, str]:
    """Gate stroke that gives `power` at `head` and rated speed (nonlinear plants); None for linear ones."""
    if not hasattr(plant, "torque"):
        return None, "linear plant: the same coefficients everywhere"
    lo, hi = 1e-4, float(getattr(plant.gate_servo, "hi", 1.0))

    def f(g):
        return plant.torque(g, head, g * math.sqrt(head), 1.0) - power

    if f(hi) < 0.0:
        return hi, f"power {power} not reachable at head {head}: gate at its stroke limit {hi}"
    if f(lo) > 0.0:
        return lo, f"power {power} below the no-load power at head {head}"
    return float(optimize.brentq(f, lo, hi, xtol=1e-9)), ""


def plant_times(plant) -> tuple[float, float]:
    """(T_w, T_a) of a plant (the tuner's reference for Kundur's rule)."""
    return float(plant.T_w), float(plant.T_a)


def tune_table(plant_path: Path, period: float, heads, powers, droop: float, zeta_min: float, form: str,
               criterion: str = "speed") -> dict[str, Any]:
    plant = load_plant(plant_path)
    T_w, T_a = plant_times(plant)
    points = []
    cache: dict[tuple, dict[str, Any]] = {}
    for i, h in enumerate(heads):
        row = []
        for j, p in enumerate(powers):
            g, note = operating_gate(plant, h, p)
            op = None if g is None else {"gate": g, "speed": 1.0, "head": h}
            coeffs = plant.linearize(op)
            ss = plant.state_space(op, bus=criterion == "power")
            m = loop_model(ss, period, criterion, droop)
            key = tuple(np.round(np.concatenate([ss.A.ravel(), ss.B.ravel()]), 12))
            if key not in cache:
                cache[key] = optimize_gains(m, T_w, T_a, zeta_min, form)
            best = dict(cache[key])
            best.update({"head": h, "power": p, "gate": g, "note": note, "coefficients": dict(coeffs._asdict())})
            row.append(best)
        points.append(row)
    text = {"speed": "ITAE of the speed deviation after an isolated load step (e = -x - b_p y)",
            "power": "ITAE of the power error after a power set-point step on the infinite bus (e = e_p (Pc - P))"}[criterion]
    return {"plant": str(plant_path), "period": period, "T_w": T_w, "T_a": T_a, "droop": droop, "form": form,
            "zeta_min": zeta_min, "heads": list(heads), "powers": list(powers), "points": points,
            "criterion": text + ", closed-loop damping >= zeta_min"}


def write_parm(table: dict[str, Any], path: Path) -> None:
    lines = [f"# Adaptive gain table (seed 000: offline per sub-region, interpolated on line),",
             f"# written by hil-bench tune for {table['plant']}",
             f"# criterion: {table['criterion']} (zeta_min = {table['zeta_min']}), T = {table['period']} s,",
             f"# droop = {table['droop']}, form {table['form']}; Ki = Kp/T_I [1/s], Kd = Kp*T_D [s]",
             "ADT_ENABLE 1                     # ON"]
    for i, h in enumerate(table["heads"]):
        lines.append(f"ADT_HEAD_{i + 1} {h:.6g}")
    for j, p in enumerate(table["powers"]):
        lines.append(f"ADT_PWR_{j + 1} {p:.6g}")
    for key in ("kp", "ki", "kd"):
        for i, row in enumerate(table["points"]):
            for j, pt in enumerate(row):
                lines.append(f"ADT_{key.upper()}_H{i + 1}P{j + 1} {pt[key]:.6g}"
                             + (f"  # T_I {pt['ti']:.3g} s, T_D {pt['td']:.3g} s, zeta {pt['zeta']:.3f}, ITAE {pt['itae']:.4g}"
                                if key == "kp" else ""))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="hil-bench tune", description="offline optimization of the adaptive gain table",
                                 epilog="exit status: 0 the table was written, 2 bad input (plant file or options)")
    ap.add_argument("--plant", type=Path, required=True, help="plant file (configs/plants/*.toml)")
    ap.add_argument("--out", type=Path, required=True, help="the .parm file to write (a .json report goes beside it)")
    ap.add_argument("--period", type=float, default=0.02, help="control period T, s (default 0.02)")
    ap.add_argument("--heads", type=float, nargs=3, default=DEFAULT_HEADS, help="head breakpoints, pu (3, increasing)")
    ap.add_argument("--powers", type=float, nargs=3, default=DEFAULT_POWERS, help="power breakpoints, pu (3, increasing)")
    ap.add_argument("--criterion", choices=("speed", "power"), default="power",
                    help="speed: ITAE of the speed after an isolated load step (b_p = --droop); power: ITAE of the "
                         "power error after a set-point step on the infinite bus (e_p = --droop), what the "
                         "firmware's grid-connected gain table serves (default)")
    ap.add_argument("--droop", type=float, default=0.04, help="permanent droop in the loop: b_p (speed) or e_p (power); GOV_BP / GOV_EP")
    ap.add_argument("--zeta-min", type=float, default=0.5, help="minimum closed-loop damping ratio")
    ap.add_argument("--form", choices=("pi", "pid"), default="pid",
                    help="controller form tuned: pi (T_D = 0) or pid (default)")
    args = ap.parse_args(argv)
    for name in ("heads", "powers"):
        v = getattr(args, name)
        if not all(a < b for a, b in zip(v, v[1:])) or not all(math.isfinite(x) and x > 0 for x in v):
            ap.error(f"--{name}: three positive, strictly increasing values")
    if not 0.001 <= args.period <= 0.1:
        ap.error("--period: 0.001..0.1 s")
    if not 0.0 < args.zeta_min < 1.0:
        ap.error("--zeta-min: within (0, 1)")
    try:
        table = tune_table(args.plant, args.period, args.heads, args.powers, args.droop, args.zeta_min, args.form,
                           args.criterion)
    except (PlantConfigError, ValueError, OSError) as exc:
        print(f"hil-bench tune: {exc}", file=sys.stderr)
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_parm(table, args.out)
    args.out.with_suffix(".json").write_text(json.dumps(table, indent=1, default=float) + "\n", encoding="utf-8")
    speed = args.criterion == "speed"
    print(f"{'head':>5s} {'power':>5s} {'gate':>6s} {'Kp':>7s} {'T_I':>7s} {'T_D':>6s} {'zeta':>6s} {'ITAE':>9s}"
          + (" | Kundur Kp T_I" if speed else ""))
    for row in table["points"]:
        for pt in row:
            g = "-" if pt["gate"] is None else f"{pt['gate']:.3f}"
            k = pt["kundur"]
            print(f"{pt['head']:5.2f} {pt['power']:5.2f} {g:>6s} {pt['kp']:7.3f} {pt['ti']:7.2f} {pt['td']:6.2f} "
                  f"{pt['zeta']:6.3f} {pt['itae']:9.4g}" + (f" | {k['kp']:.3f} {k['ti']:.2f}" if speed else "")
                  + (f"  ({pt['note']})" if pt["note"] else ""))
    print(f"wrote {args.out} and {args.out.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
