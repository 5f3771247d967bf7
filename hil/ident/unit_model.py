r"""The hydro unit identified stage by stage from its test segments (seed 001 ch. 1, 3, 4, 8).

The unit's linear structure (seed 001 ch. 1 sec. 3, the plant files'
`[linear]` model) is a chain of first-order blocks whose intermediate
signals the governor measures:

    u = gate command --servo--> y = gate stroke --water column--> h = head
    m_t = e_y y + e_h h                         (turbine, x held on the grid)
    T_a dx/dt = m_t - e_n x - dm_g0              (rotor, isolated; e_n = e_g - e_x)
    m_g = m_g0 + e_g x                           (load self-regulation)

so each block is identified from its own input and output (a multi-stage
grey box), each stage with the estimator its noise calls for:

* servo (u -> y, per tick): the command is exact and held over the tick, the
  stroke is measured with white noise -> maximum likelihood (output error,
  ch. 5) started from ARMAX by extended least squares, orders 1..3 by the
  F-test/AIC, delay nk by the loss; discrete -> continuous by the ZOH
  inverse (matrix logarithm): T_y (and the converter lag T_p when the second
  order is chosen and resolved), static gain K_s.
* water column (y -> h): the stroke is a measured, smooth signal -> ARX
  h(k) + a_1 h(k-1) = b_0 y(k) + b_1 y(k-1) by instrumental variables
  (instruments: the servo model's noise-free stroke and the auxiliary
  model's head), Tustin inverse -> W(s) = -e_qy (T_w s + r_f)/(e_qh T_w s + 1 + e_qh r_f)
  (rigid column h = -T_w dq/dt - r_f q, q = e_qy y + e_qh h; r_f is the
  linearized head loss).  The flow is not measured, so the flow scale is
  fixed by the orifice law of the guide vanes, e_qy = sqrt(h0) (the IEEE
  1992 turbine; the seed's ideal turbine has e_qy = 1 at rated head).
* turbine (grid segment: the electrical power is the turbine's): static
  power = e_y y + e_h h + c by instrumental variables.
* rotor (isolated segment): x(k) + a_1 x(k-1) = b (m(k) + m(k-1)) + c with
  m = e_y y + e_h h, by maximum likelihood for the white speed noise (output
  error, ch. 5) started from instrumental variables delayed one tick (in
  closed loop the command of tick k already reacts to the speed noise of
  tick k); the slow pole makes the IV equation error a near-difference of the
  noise, which ML avoids.  Tustin inverse -> 1/(T_a s + e_n).
* load: the electrical torque m_g = P/n against the speed (isolated) -> e_g;
  e_x = e_g - e_n.

Each stage's covariance (Newey-West for the IV stages, white for ELS) goes
through its conversion by the delta method; the rotor's also through its
dependence on (e_y, e_h).  The servo and column estimates of the two
segments are combined by inverse-variance weighting.  Confidence intervals
are normal at ``CONFIDENCE``.  Direct closed-loop identification works
because each stage regresses on signals whose noise does not feed back
into its own instruments (the governor reads speed and power, not stroke or
head; and the rotor's instruments are one tick older than the command
that reacts to the speed noise).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

from hil.ident.convert import NonPhysicalFit, propagate, tustin_to_continuous, zoh_to_continuous
from hil.ident.least_squares import Fit, els, iv, ls, regression, simulate, source_covariance
from hil.ident.order import OrderTable, select_order, whiteness
from hil.ident.output_error import output_error
from hil.ident.record import Segment

__all__ = ["CONFIDENCE", "Estimate", "StageResult", "UnitResult", "IdentificationError", "identify_unit",
           "servo_stage", "column_stage", "turbine_stage", "rotor_stage", "load_stage", "PHYSICAL"]

CONFIDENCE = 0.99
ORDER_RISK = 1.0 - CONFIDENCE       # the F-test's risk of a higher order the data do not need
PHYSICAL = ("T_w", "T_a", "e_n", "e_h", "e_x", "e_y", "T_y")   # the parameters the bounds apply to


class IdentificationError(ValueError):
    """The record cannot give a model; the message names the problem and what to change."""


@dataclass
class Estimate:
    value: float
    std: float
    confidence: float = CONFIDENCE

    @property
    def half_width(self) -> float:
        return float(stats.norm.ppf(0.5 + self.confidence / 2.0) * self.std)

    @property
    def ci(self) -> tuple[float, float]:
        return self.value - self.half_width, self.value + self.half_width

    def as_dict(self) -> dict:
        lo, hi = self.ci
        return {"value": self.value, "std": self.std, "ci": [lo, hi], "confidence": self.confidence}


@dataclass
class StageResult:
    name: str
    segment: int
    method: str
    fit: Fit
    order: OrderTable | None
    num: np.ndarray
    den: np.ndarray
    values: dict[str, float]
    cov: np.ndarray                 # over `values` in order
    sim: np.ndarray                 # noise-free model output over the segment
    measured: np.ndarray            # the stage's output as measured
    white: dict
    notes: list[str] = field(default_factory=list)

    def estimates(self) -> dict[str, Estimate]:
        sd = np.sqrt(np.maximum(np.diag(self.cov), 0.0))
        return {k: Estimate(v, float(s)) for (k, v), s in zip(self.values.items(), sd)}


@dataclass
class UnitResult:
    physical: dict[str, Estimate]
    stages: list[StageResult]
    assumptions: dict[str, float]
    operating_point: dict[str, float]
    notes: list[str]


# -- helpers -----------------------------------------------------------------------------------------------
def _check_finite(seg: Segment, *names: str) -> None:
    for n in names:
        v = seg.signals[n]
        bad = ~np.isfinite(v)
        if bad.any():
            raise IdentificationError(f"{seg.describe()}: {int(bad.sum())} samples of {n} are not numbers "
                                      "(a lost signal during the test): repeat the test with the transducer working")


def _theta_index(fit: Fit, prefixes: tuple[str, ...]) -> list[int]:
    return [i for i, n in enumerate(fit.names) if n.startswith(prefixes)]


def _noise_variance(r: np.ndarray, rows=None) -> float:
    """White measurement-noise variance of an output-error residual: half the variance of its first
    difference (slow model mismatch, e.g. the initial transient, does not count as noise)."""
    r = np.asarray(r, float) if rows is None else np.asarray(r, float)[rows]
    return float(np.var(np.diff(r)) / 2.0)


def _aux_iv(y: np.ndarray, x: np.ndarray, xh: np.ndarray, na: int, nb: int, nk: int, *, delay: int = 0,
            iterations: int = 4, x_noise=()) -> Fit:
    """IV fit of A y = B x + c with instruments from the noise-free xh and the auxiliary model's output
    (bootstrap from LS); `delay` extra ticks on the instruments.

    Covariance from the noise sources of the equation error e = A v_y - B v_x: v_y white with the
    variance of the output-error residual y - y_model, v_x = sum_c P_c(q^-1) v_c with white v_c of
    variance var_c (x_noise = [(P_c, var_c), ...], the measurement noise of the input signals)."""
    first = na + nb + nk + delay + 2
    reg = regression(y, [x], na, nb, nk, offset=True, first=first)
    fit = ls(reg)
    Z = reg.Phi
    for _ in range(iterations):
        if np.any(np.abs(np.roots(fit.a)) >= 1.0):
            break       # an unstable auxiliary model gives no instruments: keep the last estimate
        yh = simulate(fit.a, [fit.b(0)], [xh], fit.constant)
        Z = regression(yh, [xh], na, nb, nk + delay, offset=True, first=first).Phi.copy()
        if delay:
            # the past-output instruments one tick older as well
            for i in range(na):
                Z[:, i] = -yh[reg.rows - 1 - i - delay]
        fit = iv(reg, Z, lags=2)
    stable = not np.any(np.abs(np.roots(fit.a)) >= 1.0)
    fit.extra["stable"] = stable
    if not stable:
        fit.extra["sim"] = np.full(y.size, np.nan)
        return fit
    sim = simulate(fit.a, [fit.b(0)], [xh], fit.constant)
    fit.extra["sim"] = sim
    var_y = _noise_variance(y - sim, reg.rows)
    fit.extra["var_output"] = var_y
    b = fit.b(0)
    sources = [(fit.a, var_y)] + [(-np.convolve(b, np.atleast_1d(P)), var) for P, var in x_noise]
    fit.cov = source_covariance(reg.Phi, Z, sources)
    return fit


# -- stages ---------------------------------------------------------------------------------------------------
def servo_stage(seg: Segment, max_order: int = 3) -> StageResult:
    """u -> gate stroke: ARMAX by ELS at the tick rate, order by F-test, ZOH inverse."""
    _check_finite(seg, "u", "gate")
    u, y, T = seg.signals["u"], seg.signals["gate"], seg.period
    first = 2 * max_order + 2
    # maximum likelihood (output error) from ELS estimates: the command is exact and the stroke's
    # noise white, and a slow servomotor sampled per tick moves little against that noise

    def ml(na: int, nk: int) -> Fit:
        f0 = els(y, [u], na, na, nk, na, offset=True, first=first + 3)
        f = output_error(y, u, na, na, nk, np.r_[f0.theta[:2 * na], f0.constant], first=first + 3)
        return f if f.extra["converged"] else f0

    # delay: 1 (the command of tick k acts from k to k+1) or more, by the loss of a second-order model
    # (a first-order one would take an unmodelled lag for dead time)
    by_nk = {nk: ml(2, nk) for nk in (1, 2, 3)}
    nk = min(by_nk, key=lambda d: by_nk[d].loss)
    fits = {na: (by_nk[nk] if na == 2 else ml(na, nk)) for na in range(1, max_order + 1)}
    N = min(f.residuals.size for f in fits.values())     # the same rows for the order test
    for f in fits.values():
        f.residuals = f.residuals[-N:]
    table = select_order(fits, N, alpha=ORDER_RISK)
    notes = []
    z = stats.norm.ppf(0.5 + CONFIDENCE / 2.0)

    def physical_of(order):
        def physical(v):
            a = np.r_[1.0, v[:order]]
            b = np.r_[np.zeros(nk), v[order:]]
            num_, den_, _ = zoh_to_continuous(a, b, T)
            taus = np.sort(-1.0 / np.roots(den_).real)[::-1]
            return np.r_[taus[0], num_[-1] / den_[-1], taus[1:]]
        return physical

    chosen = None
    # the F-test's order, or lower when its poles are not real stable lags or an extra time constant
    # is not significantly above 0 (a second lag the data do not resolve)
    for cand in range(table.chosen_f, 0, -1):
        f = fits[cand]
        try:
            num, den, dead = zoh_to_continuous(f.a, f.b(0), T)
            poles = np.roots(den)
            if np.any(np.abs(poles.imag) > 1e-9) or np.any(poles.real >= 0):
                raise NonPhysicalFit(f"servo poles {np.round(poles, 4)} are not real, stable lags")
            idx = _theta_index(f, ("a", "b"))
            vals, cov = propagate(physical_of(cand), f.theta[idx], f.cov[np.ix_(idx, idx)])
            sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
            if cand > 1 and np.any(vals[2:] <= z * sd[2:]):
                raise NonPhysicalFit(f"its extra time constant(s) {np.round(vals[2:], 4)} s are not resolved "
                                     f"(within their {CONFIDENCE:.0%} CI of 0)")
            chosen = (cand, f, num, den, vals, cov)
            break
        except NonPhysicalFit as exc:
            notes.append(f"servo order {cand}: {exc}; order {cand - 1} used")
    if chosen is None:
        raise NonPhysicalFit(f"{seg.describe()}: the servomotor model (gate command -> gate stroke) has no "
                             "stable real lag: check the gate transducer and that the gate follows its command "
                             "(opening limit, stroke limits)")
    na, fit, num, den, vals, cov = chosen
    names = ["T_y", "K_s"] + (["T_p"] if na >= 2 else []) + [f"T_{i}" for i in range(3, na + 1)]
    sim = fit.extra["sim"] if "sim" in fit.extra else simulate(fit.a, [fit.b(0)], [u], fit.constant)
    method = (f"ML (output error) ({na},{na}), nk = {nk}, from ELS ARMAX({na},{na},{na})" if fit.method == "oe"
              else f"ELS ARMAX({na},{na},{na}), nk = {nk}")
    return StageResult("servo", seg.index, method, fit, table, num, den,
                       dict(zip(names, map(float, vals))), cov, sim, y, whiteness(fit.residuals), notes)


def column_stage(seg: Segment, servo: StageResult, e_qy: float) -> StageResult:
    """gate -> head: IV ARX(1, 2) with the servo model's stroke as instrument, Tustin inverse."""
    _check_finite(seg, "gate", "head")
    y, h, T = seg.signals["gate"], seg.signals["head"], seg.period
    var_gate = _noise_variance(y - servo.sim)
    fits = {na: _aux_iv(h, y, servo.sim, na, na + 1, 0, x_noise=[([1.0], var_gate)]) for na in (1, 2)}
    if not fits[1].extra["stable"]:
        raise IdentificationError(
            f"{seg.describe()}: the water-column model (stroke -> head) comes out unstable: the head does not "
            "follow the stroke as a rigid column does (check the head transducer; a Kaplan unit's blade channel or "
            "an elastic penstock is outside this model)")
    fits = {k: f for k, f in fits.items() if f.extra["stable"]}
    N = min(f.residuals.size for f in fits.values())
    for f in fits.values():
        f.residuals = f.residuals[-N:]
    table = select_order(fits, N, alpha=ORDER_RISK)
    fit = fits[1]
    notes = []
    if table.chosen_f != 1:
        notes.append(f"water column: the F-test prefers order {table.chosen_f} (unmodelled dynamics, e.g. an "
                     "elastic penstock); the rigid column (order 1) gives the physical parameters")
    idx = _theta_index(fit, ("a", "b"))

    def physical(v):
        num_, den_ = tustin_to_continuous(np.r_[1.0, v[:1]], v[1:3], T)
        n1, n0 = (num_[-2], num_[-1]) if num_.size > 1 else (0.0, num_[-1])
        d1, d0 = den_[-2], den_[-1]
        w_inf, w_0, p_w = n1 / d1, n0 / d0, d0 / d1
        e_qh = -e_qy / w_inf
        rho = -w_0 / e_qy
        r_f = rho / (1.0 - e_qh * rho)
        D = 1.0 + e_qh * r_f
        return np.array([D / (e_qh * p_w), e_qh, r_f, 1.0 / p_w])

    vals, cov = propagate(physical, fit.theta[idx], fit.cov[np.ix_(idx, idx)])
    num, den = tustin_to_continuous(fit.a, fit.b(0), T)
    return StageResult("water column", seg.index, "IV ARX(1,2) + Tustin inverse", fit, table, num, den,
                       dict(zip(["T_w", "e_qh", "r_f", "T_column"], map(float, vals))), cov,
                       fit.extra["sim"], h, whiteness(fit.residuals), notes)


def turbine_stage(seg: Segment, servo: StageResult, column: StageResult) -> StageResult:
    """power = e_y y + e_h h + c on the grid, IV with the models' stroke and head as instruments."""
    _check_finite(seg, "gate", "head", "power")
    y, h, p = seg.signals["gate"], seg.signals["head"], seg.signals["power"]
    Z = np.column_stack([servo.sim, column.sim, np.ones(y.size)])
    reg = regression(p, [y, h], 0, (1, 1), (0, 0), offset=True)
    fit = iv(reg, Z[reg.rows], lags=0)
    vals = {"e_y": float(fit.theta[0]), "e_h": float(fit.theta[1])}
    cov = fit.cov[:2, :2]
    sim = Z @ fit.theta
    return StageResult("turbine", seg.index, "IV static p = e_y y + e_h h", fit, None, np.array([fit.theta[0]]),
                       np.array([1.0]), vals, cov, sim, p, whiteness(fit.residuals))


def rotor_stage(seg: Segment, servo: StageResult, column: StageResult, turbine: dict[str, Estimate],
                turbine_cov: np.ndarray) -> StageResult:
    """m = e_y y + e_h h -> speed (isolated): x(k) + a x(k-1) = b (m(k) + m(k-1)) + c by maximum
    likelihood (output error, started from IV; the order test on IV fits), Tustin -> 1/(T_a s + e_n)."""
    _check_finite(seg, "gate", "head", "speed")
    y, h, x, T = seg.signals["gate"], seg.signals["head"], seg.signals["speed"], seg.period
    yh, hh = servo.sim, column.sim
    var_gate = _noise_variance(y - yh)
    var_head = _noise_variance(h - hh)

    def trapezoid(m):
        return np.r_[m[0] * 2.0, m[1:] + m[:-1]]

    def iv_for(e_y: float, e_h: float, na: int = 1) -> Fit:
        noise = [([e_y, e_y], var_gate), ([e_h, e_h], var_head)]
        return _aux_iv(x, trapezoid(e_y * y + e_h * h), trapezoid(e_y * yh + e_h * hh), na, na, 0, delay=1,
                       x_noise=noise)

    def ml_for(e_y: float, e_h: float, start: Fit) -> Fit:
        return output_error(x, trapezoid(e_y * y + e_h * h), 1, 1, 0, start.theta, first=2,
                            input_sources=[([e_y, e_y], var_gate), ([e_h, e_h], var_head)])

    e_y, e_h = turbine["e_y"].value, turbine["e_h"].value
    fits = {}
    for na in (1, 2):
        try:
            f = iv_for(e_y, e_h, na)
        except np.linalg.LinAlgError:
            continue
        if np.all(np.isfinite(f.theta)) and f.extra["stable"]:
            fits[na] = f
    if 1 not in fits:
        raise IdentificationError(f"{seg.describe()}: the rotor model (turbine torque -> speed) cannot be fitted: "
                                  "the speed does not follow the turbine torque as a rigid rotor does (check the "
                                  "speed and power transducers)")
    N = min(f.residuals.size for f in fits.values())
    for f in fits.values():
        f.residuals = f.residuals[-N:]
    table = select_order(fits, N, alpha=ORDER_RISK)
    notes = []
    if table.chosen_f != 1:
        notes.append(f"rotor: the F-test prefers order {table.chosen_f}; the rigid rotor (order 1) gives T_a, e_n")
    start = fits[1]
    fit = ml_for(e_y, e_h, start)
    if not fit.extra["converged"]:
        notes.append("rotor: the output-error optimization did not converge; the IV estimate is used")
        fit = start

    def conv(a1: float, b: float) -> np.ndarray:
        num_, den_ = tustin_to_continuous(np.r_[1.0, a1], np.r_[b, b], T)
        n0 = num_[-1]
        return np.array([den_[-2] / n0, den_[-1] / n0])     # T_a, e_n

    idx = _theta_index(fit, ("a", "b"))
    vals, cov_theta = propagate(lambda v: conv(v[0], v[1]), fit.theta[idx], fit.cov[np.ix_(idx, idx)])

    def via_turbine(v):
        f = ml_for(v[0], v[1], fit)
        return conv(f.theta[0], f.theta[1])

    _, cov_turb = propagate(via_turbine, np.array([e_y, e_h]), turbine_cov, rel_step=1e-4)
    num, den = tustin_to_continuous(fit.a, fit.b(0), T)
    return StageResult("rotor", seg.index, "ML (output error) ARX(1,1) on (m(k) + m(k-1)) + Tustin inverse", fit,
                       table, num, den, {"T_a": float(vals[0]), "e_n": float(vals[1])}, cov_theta + cov_turb,
                       fit.extra["sim"], x, whiteness(fit.residuals), notes)


def load_stage(seg: Segment, rotor: StageResult) -> StageResult:
    """electrical torque P/n = m_g0 + e_g (n - 1) (isolated), IV with the rotor model's speed."""
    _check_finite(seg, "power", "speed")
    x, p = seg.signals["speed"], seg.signals["power"]
    me = p / np.where(x > 0.1, x, 0.1)
    reg = regression(me, [x - 1.0], 0, 1, 0, offset=True)
    Z = np.column_stack([rotor.sim - 1.0, np.ones(x.size)])[reg.rows]
    fit = iv(reg, Z, lags=0)
    return StageResult("load", seg.index, "IV static P/n = m_g0 + e_g x", fit, None, np.array([fit.theta[0]]),
                       np.array([1.0]), {"e_g": float(fit.theta[0])}, fit.cov[:1, :1],
                       Z @ fit.theta, me, whiteness(fit.residuals))


# -- the whole unit ---------------------------------------------------------------------------------------------
def _combine(estimates: list[Estimate]) -> Estimate:
    """Inverse-variance weighted mean of independent estimates."""
    ok = [e for e in estimates if e.std > 0 and math.isfinite(e.std)]
    if not ok:
        return estimates[0]
    w = np.array([1.0 / e.std ** 2 for e in ok])
    v = float(np.sum(w * np.array([e.value for e in ok])) / np.sum(w))
    return Estimate(v, float(1.0 / math.sqrt(np.sum(w))))


def identify_unit(segments: list[Segment]) -> UnitResult:
    """Identify the physical parameters from one isolated and one grid segment (see the module doc)."""
    iso = [s for s in segments if s.phase == "isolated"]
    grid = [s for s in segments if s.phase == "grid"]
    if not grid:
        raise IdentificationError("no identification test on the grid (breaker closed): the turbine's "
                                  "e_y and e_h need one, the electrical power is the turbine's only on the bus")
    if not iso:
        raise IdentificationError("no identification test of the isolated unit (breaker open): T_a and e_n "
                                  "need one, the speed does not move on the infinite bus")
    g, i = grid[-1], iso[-1]
    notes: list[str] = []
    stages: list[StageResult] = []
    h0 = g.before["head"]
    e_qy = math.sqrt(max(h0, 1e-6))
    servo_g = servo_stage(g)
    column_g = column_stage(g, servo_g, e_qy)
    turb = turbine_stage(g, servo_g, column_g)
    servo_i = servo_stage(i)
    try:
        column_i = column_stage(i, servo_i, math.sqrt(max(i.before["head"], 1e-6)))
    except IdentificationError as exc:
        # the slow isolated test may not determine the column (a Kaplan's slow blades move the flow too):
        # the grid test's column model, driven by this test's stroke, stands in for it
        notes.append(f"water column (test {i.index + 1}): {exc}; the grid test's column model is used there")
        f = column_g.fit
        hh = simulate(f.a, [f.b(0)], [servo_i.sim], f.constant)
        hh += float(np.mean(i.signals["head"]) - np.mean(hh))
        column_i = StageResult("water column", i.index, "the grid test's model (this test's did not fit)", f,
                               None, column_g.num, column_g.den, {}, np.zeros((0, 0)), hh, i.signals["head"],
                               whiteness(i.signals["head"] - hh), [])
    te = turb.estimates()
    rotor = rotor_stage(i, servo_i, column_i, te, turb.cov)
    load = load_stage(i, rotor)
    stages += [servo_g, column_g, turb, servo_i, column_i, rotor, load]
    for s in stages:
        notes += [f"{s.name} (test {s.segment + 1}): {n}" for n in s.notes]
    phys: dict[str, Estimate] = {}
    sg, si = servo_g.estimates(), servo_i.estimates()
    z = stats.norm.ppf(0.5 + CONFIDENCE / 2.0)
    if abs(sg["T_y"].value - si["T_y"].value) > z * math.hypot(sg["T_y"].std, si["T_y"].std) \
            or ("T_p" in sg) != ("T_p" in si):
        # the two tests disagree on the servomotor (a test that hardly excites it, e.g. a smooth
        # closed-loop command, can trade T_y against a second lag): the better determined one is used
        best = min((sg, si), key=lambda e: e["T_y"].std / e["T_y"].value)
        which = "grid" if best is sg else "isolated"
        notes.append(f"servo: the two tests disagree (T_y {sg['T_y'].value:.4g} s on the grid, "
                     f"{si['T_y'].value:.4g} s isolated); the better determined {which} test is used")
        for key in ("T_y", "K_s", "T_p"):
            if key in best:
                phys[key] = best[key]
    else:
        for key in ("T_y", "K_s"):
            phys[key] = _combine([sg[key], si[key]])
        if "T_p" in sg:
            phys["T_p"] = _combine([sg["T_p"], si["T_p"]])
    cg, ci = column_g.estimates(), column_i.estimates()
    for key in ("T_w", "e_qh", "r_f"):
        phys[key] = _combine([cg[key]] + ([ci[key]] if key in ci else []))
    phys["e_y"], phys["e_h"] = te["e_y"], te["e_h"]
    re = rotor.estimates()
    phys["T_a"], phys["e_n"] = re["T_a"], re["e_n"]
    phys["e_g"] = load.estimates()["e_g"]
    phys["e_x"] = Estimate(phys["e_g"].value - phys["e_n"].value,
                           math.sqrt(phys["e_g"].std ** 2 + phys["e_n"].std ** 2))
    for key, lo in (("T_w", 0.0), ("T_a", 0.0), ("T_y", 0.0), ("e_qh", 0.0), ("e_y", 0.0)):
        if not phys[key].value > lo:
            raise NonPhysicalFit(f"non-physical fit: {key} = {phys[key].value:.4g} (must be > {lo:g}); the test "
                                 "did not excite the unit enough or a transducer is wrong: check the gate, head, "
                                 "power and speed signals, raise IDENT_AMP or run more IDENT_PERIODS")
    for key in PHYSICAL:
        e = phys[key]
        if e.value != 0 and e.half_width > 0.5 * abs(e.value):
            raise IdentificationError(
                f"{key} = {e.value:.4g} +- {e.half_width:.3g} ({CONFIDENCE:.0%} CI): the record does not determine "
                f"it (not persistently exciting enough): raise IDENT_AMP, run more IDENT_PERIODS or a longer "
                "register (IDENT_N)")
    op = {"gate0": float(np.mean(i.signals["gate"])), "head0": h0, "power0": float(np.mean(g.signals["power"])),
          "gate_grid": float(np.mean(g.signals["gate"])), "load0": float(i.before["power"])}
    assumptions = {"e_qy": e_qy, "e_qx": 0.0}
    return UnitResult(phys, stages, assumptions, op, notes)
