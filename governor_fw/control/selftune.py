"""Self-tuning governor (seed 001 ch. 12, real-time identification with an adaptive
governor; seed 000, the adaptive sampling regulator): on-line RLS identification
of the unit at its operating point, retuning the adaptive gain table's cell.

While the unit is grid-connected in power control with the adaptive gain table
on, every tick adds the measured guide-vane stroke y, head h and power P to a
block average of ``decimation`` ticks (the same box filter on every signal
keeps their transfer functions; it takes the transducer noise down and makes
the sample period T_s = decimation T).  The unit's structure (seed 001 ch. 1,
the linear turbine m_t = e_y y + e_h h and the rigid water column, the blocks
the bench's identification uses too) gives two regressions on the samples,
each estimated by its own RLS with forgetting (rls.py):

    turbine, static:  P(k) = e_y y(k) + e_h h(k) + c1             theta1 = (e_y, e_h, c1)
    water column:     h(k) = p h(k-1) + b [y(k) - y(k-1)] + c2     theta2 = (p, b, c2)

The column model is the Tustin discretization of h/y = beta s / (1 + tau s)
(beta = -e_qy T_w, tau = e_qh T_w); its offset c2 takes the static head,
which a scenario may move.  Back to continuous time (Tustin inverse):

    tau = T_s (1 + p) / (2 (1 - p)),   beta = b T_s / (1 - p)

and the stroke -> power model of the tuning rule (tuning.py):
K = e_y, T_z = -tau - e_h beta / e_y.

Safeguards, in the order they act:

* excitation check: an exponentially weighted mean (about 10 samples) of the
  squared stroke increments; below ``excitation_min`` (pu^2) no RLS step is
  taken (the unit sits still: the data carry no information, nothing drifts or
  winds up; rls.py also bounds trace(P)) and no retune is made;
* confidence: at least ``min_updates`` RLS steps since the reset, and the
  parameter covariance sigma^2 trace(P) of each estimator (sigma^2 its
  prediction-error variance) at most ``covariance_max``;
* plausibility: 0 < p < 1, beta < 0, K, tau, T_z inside MODEL_BOUNDS;
* bounds: the retuned gains are clamped to [kp_min, kp_max], [ki_min, ki_max]
  and each retune moves the table by at most ``step_max`` (relative).

A retune is requested (``tick`` returns True) at most once per sample; the
law then moves the table cell of the operating point towards (kp_target,
ki_target) (AdaptiveGainTable.retune) and applies the interpolated gains
through the kernel's bumpless ``set_gains``, the way the table always does.

Optional excitation: with ``prbs_amplitude`` > 0 a small M-sequence (prbs.py,
n = PRBS_REGISTER bits, each bit ``prbs_clock`` ticks) is added to the power
set point while self-tuning runs (``pc_offset``).

C equivalent: ``selftune_t`` holding two ``rls_t`` and a ``prbs_t``; ``selftune_tick``
takes and returns scalars; nothing is allocated, no exception in the tick.  The C port:
governor_fw/c/gfw_selftune.{h,c}.
"""

from __future__ import annotations

import math

from governor_fw.control.codes import EV_STUNE_RETUNED  # re-exported
from governor_fw.control.prbs import PrbsState, prbs_init, prbs_reset, prbs_step
from governor_fw.control.rls import RlsState, rls_check, rls_init, rls_reset, rls_step, rls_trace
from governor_fw.control.tuning import power_loop_gain

__all__ = ["SelfTuner", "STUNE_OFF", "STUNE_IDLE", "STUNE_ESTIMATING", "STUNE_CONFIDENT",
           "STUNE_STATE_NAMES", "MODEL_BOUNDS", "PRBS_REGISTER", "EV_STUNE_RETUNED"]

STUNE_OFF = 0          # disabled (parameter)
STUNE_IDLE = 1         # enabled, not in power control with valid signals and the table on
STUNE_ESTIMATING = 2   # estimating, not (yet) confident or not excited
STUNE_CONFIDENT = 3    # the last sample gave a confident, plausible model
STUNE_STATE_NAMES = ("off", "idle", "estimating", "confident")

# plausible stroke -> power models: (lo, hi) of K [pu/pu], tau [s], T_z [s]
MODEL_BOUNDS = {"gain": (0.1, 5.0), "column_time": (0.01, 10.0), "zero_time": (0.0, 20.0)}
_K_LO, _K_HI = MODEL_BOUNDS["gain"]
_TAU_LO, _TAU_HI = MODEL_BOUNDS["column_time"]
_TZ_LO, _TZ_HI = MODEL_BOUNDS["zero_time"]

PRBS_REGISTER = 7      # n of the optional excitation: period 127 bits
_P0 = 1.0e4            # RLS P(0) = p0 I (a weak prior: the data decide within a few samples)
_N = 3                 # parameters of each regression
_EXC_MEMORY = 0.9      # excitation measure: EW mean over about 10 samples
_HP = 0.02             # high-pass of the column regression: EW mean over about 50 samples


def _check_prbs(amplitude: float, clock: int) -> None:
    """The checks of SelfTuner.configure_prbs (ValueError), writing nothing."""
    if isinstance(clock, bool) or not isinstance(clock, int) or clock < 1:
        raise ValueError(f"selftune prbs_clock: must be an integer >= 1, got {clock!r}")
    if not (isinstance(amplitude, (int, float)) and math.isfinite(amplitude) and 0.0 <= amplitude <= 0.1):
        raise ValueError(f"selftune prbs_amplitude: must be in [0, 0.1] pu, got {amplitude!r}")


class SelfTuner:
    """State record of the self-tuning governor (see the module docstring)."""

    __slots__ = ("turbine", "column", "prbs", "enabled", "decimation", "period", "excitation_min",
                 "covariance_max", "min_updates", "zeta", "servo_time", "kp_min", "kp_max", "ki_min",
                 "ki_max", "step_max", "prbs_amplitude", "state", "_n", "_sum_y", "_sum_h", "_sum_p",
                 "_have_prev", "_y1", "_h1", "_y_slow", "_h_slow", "_p_slow", "_yf1", "_hf1", "excitation", "covariance", "gain", "head_gain",
                 "column_time", "zero_time", "kp_target", "ki_target", "retunes", "pc_offset",
                 "_theta_turbine", "_theta_column")

    def __init__(self) -> None:
        self.turbine = RlsState()       # theta1 = (e_y, e_h, c1)
        self.column = RlsState()        # theta2 = (p, b, c2)
        self.prbs = PrbsState()
        self.enabled = False
        self.decimation = 5             # ticks per RLS sample
        self.period = 0.02              # control period T, s
        self.excitation_min = 1e-6      # pu^2
        self.covariance_max = 0.01      # sigma^2 trace(P)
        self.min_updates = 20
        self.zeta = 0.8                 # target damping of the power loop
        self.servo_time = 0.55          # T_y + lags, s
        self.kp_min = 0.2
        self.kp_max = 20.0
        self.ki_min = 0.2
        self.ki_max = 40.0
        self.step_max = 0.05            # relative table change per retune
        self.prbs_amplitude = 0.0       # pu of power; 0 = no PRBS
        self.state = STUNE_OFF
        self._n = 0                     # ticks in the current block
        self._sum_y = 0.0
        self._sum_h = 0.0
        self._sum_p = 0.0
        self._have_prev = False
        self._y1 = 0.0                  # previous block's stroke average y(k-1), pu
        self._h1 = 0.0                  # previous block's head average h(k-1), pu
        self._y_slow = 0.0              # slow EW means of stroke, head, power (the high-pass of the
        self._h_slow = 0.0              # regressions), pu
        self._p_slow = 0.0
        self._yf1 = 0.0                 # previous high-passed stroke and head, pu
        self._hf1 = 0.0
        self.excitation = 0.0           # EW mean square of the stroke increments, pu^2
        self.covariance = 0.0           # the larger sigma^2 trace(P) of the two estimators
        self.gain = 0.0                 # K = e_y, pu/pu
        self.head_gain = 0.0            # e_h, pu/pu
        self.column_time = 0.0          # tau = e_qh T_w, s
        self.zero_time = 0.0            # T_z, s
        self.kp_target = 0.0            # the rule's gains for the estimated model
        self.ki_target = 0.0            # 1/s
        self.retunes = 0                # retunes requested since boot (uint32, wraps)
        self.pc_offset = 0.0            # PRBS on Pc this tick, pu
        # initial estimates (weak): the ideal turbine at rated head, a column of tau = 2 T_s
        self._theta_turbine = [1.0, 1.5, 0.0]
        self._theta_column = [0.6, -0.5, 0.0]

    def configure(self, enabled: bool, period: float, forgetting: float, decimation: int,
                  excitation_min: float, covariance_max: float, min_updates: int, zeta: float,
                  servo_time: float, kp_min: float, kp_max: float, ki_min: float, ki_max: float,
                  step_max: float, prbs_amplitude: float, prbs_clock: int) -> None:
        """Settings (outside the tick; ValueError names the bad one, and a refusal writes
        nothing: every setting is checked before the first is stored).  Resets the estimators."""
        if not isinstance(enabled, bool):
            raise ValueError(f"selftune enabled: must be a bool, got {enabled!r}")
        for name, v in (("decimation", decimation), ("min_updates", min_updates)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"selftune {name}: must be an integer >= 1, got {v!r}")
        for name, v in (("period", period), ("excitation_min", excitation_min),
                        ("covariance_max", covariance_max), ("servo_time", servo_time),
                        ("kp_min", kp_min), ("ki_min", ki_min), ("step_max", step_max)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"selftune {name}: must be a finite number > 0, got {v!r}")
        if not (math.isfinite(zeta) and 0.0 < zeta <= 1.0):
            raise ValueError(f"selftune zeta: must be in (0, 1], got {zeta!r}")
        if not (math.isfinite(kp_max) and kp_max >= kp_min):
            raise ValueError(f"selftune kp_max: must be >= kp_min {kp_min!r}, got {kp_max!r}")
        if not (math.isfinite(ki_max) and ki_max >= ki_min):
            raise ValueError(f"selftune ki_max: must be >= ki_min {ki_min!r}, got {ki_max!r}")
        rls_check(_N, forgetting, _P0, _N * _P0)
        _check_prbs(prbs_amplitude, prbs_clock)
        rls_init(self.turbine, _N, forgetting, _P0, _N * _P0, self._theta_turbine)
        rls_init(self.column, _N, forgetting, _P0, _N * _P0, self._theta_column)
        self.configure_prbs(prbs_amplitude, prbs_clock)
        self.enabled = enabled
        self.period = float(period)
        self.decimation = decimation
        self.excitation_min = float(excitation_min)
        self.covariance_max = float(covariance_max)
        self.min_updates = min_updates
        self.zeta = float(zeta)
        self.servo_time = float(servo_time)
        self.kp_min = float(kp_min)
        self.kp_max = float(kp_max)
        self.ki_min = float(ki_min)
        self.ki_max = float(ki_max)
        self.step_max = float(step_max)
        self.reset()

    def configure_prbs(self, amplitude: float, clock: int) -> None:
        """The optional PRBS on Pc (outside the tick; ValueError): amplitude in [0, 0.1] pu,
        clock >= 1 ticks a bit.  The estimates are kept."""
        _check_prbs(amplitude, clock)
        prbs_init(self.prbs, PRBS_REGISTER, clock, float(amplitude), 1)
        self.prbs_amplitude = float(amplitude)
        self.pc_offset = 0.0

    def reset(self) -> None:
        """Forget the estimates (P = p0 I, theta = the initial guesses) and the block."""
        rls_reset(self.turbine, self._theta_turbine)
        rls_reset(self.column, self._theta_column)
        prbs_reset(self.prbs)
        self.excitation = 0.0
        self.covariance = 0.0
        self.gain = 0.0
        self.head_gain = 0.0
        self.column_time = 0.0
        self.zero_time = 0.0
        self.kp_target = 0.0
        self.ki_target = 0.0
        self.idle()
        self.state = STUNE_IDLE if self.enabled else STUNE_OFF

    def idle(self) -> None:
        """A tick in which self-tuning cannot run (another mode, a signal fault, the table
        off): the block and the sample chain restart; the estimates are kept."""
        self._n = 0
        self._sum_y = 0.0
        self._sum_h = 0.0
        self._sum_p = 0.0
        self._have_prev = False
        self.pc_offset = 0.0
        if self.enabled:
            self.state = STUNE_IDLE

    def tick(self, gate: float, head: float, power: float, power_droop: float) -> bool:
        """One tick in power control with valid signals: measured stroke ``gate``, ``head``
        and ``power`` (pu), the power droop e_p.  Returns True when this tick's sample gave a
        confident, plausible model: kp_target / ki_target are then the gains to retune to."""
        if self.prbs_amplitude > 0.0:
            self.pc_offset = prbs_step(self.prbs)
        self._sum_y += gate
        self._sum_h += head
        self._sum_p += power
        self._n += 1
        if self._n < self.decimation:
            return False
        inv = 1.0 / self._n
        y = self._sum_y * inv
        h = self._sum_h * inv
        p = self._sum_p * inv
        self._n = 0
        self._sum_y = 0.0
        self._sum_h = 0.0
        self._sum_p = 0.0
        if not self._have_prev:
            self._have_prev = True
            self._y1 = y
            self._h1 = h
            self._y_slow = y
            self._h_slow = h
            self._p_slow = p
            self._yf1 = 0.0
            self._hf1 = 0.0
            self.state = STUNE_ESTIMATING
            return False
        dy = y - self._y1
        # both regressions run on high-passed signals (the same filter on all of them keeps
        # their transfer functions): the regressors are zero-mean, and a drifting operating
        # point (the static head) becomes a constant, which the offsets c1, c2 take
        self._y_slow += _HP * (y - self._y_slow)
        self._h_slow += _HP * (h - self._h_slow)
        self._p_slow += _HP * (p - self._p_slow)
        yf = y - self._y_slow
        hf = h - self._h_slow
        pf = p - self._p_slow
        self.excitation = _EXC_MEMORY * self.excitation + (1.0 - _EXC_MEMORY) * dy * dy
        ok = False
        if self.excitation >= self.excitation_min:
            tu = self.turbine
            phi = tu.phi
            phi[0] = yf
            phi[1] = hf
            phi[2] = 1.0
            co = self.column
            phi = co.phi
            phi[0] = self._hf1
            phi[1] = yf - self._yf1
            phi[2] = 1.0
            if rls_step(tu, pf) + rls_step(co, hf) == 2:
                ok = self._model(power_droop)
        self._y1 = y
        self._h1 = h
        self._yf1 = yf
        self._hf1 = hf
        self.state = STUNE_CONFIDENT if ok else STUNE_ESTIMATING
        return ok

    def _model(self, power_droop: float) -> bool:
        """Continuous model and the rule's gains from the estimates; True when confident and plausible."""
        tu = self.turbine
        co = self.column
        cov_t = tu.sigma2 * rls_trace(tu)
        cov_c = co.sigma2 * rls_trace(co)
        self.covariance = cov_t if cov_t > cov_c else cov_c
        if tu.updates < self.min_updates or not self.covariance <= self.covariance_max:
            return False
        pole = co.theta[0]
        if not 0.0 < pole < 1.0:
            return False
        ts = self.period * self.decimation
        tau = 0.5 * ts * (1.0 + pole) / (1.0 - pole)     # Tustin inverse
        beta = co.theta[1] * ts / (1.0 - pole)            # -e_qy T_w
        e_y = tu.theta[0]
        e_h = tu.theta[1]
        if not (beta < 0.0 and _K_LO <= e_y <= _K_HI and _TAU_LO <= tau <= _TAU_HI):
            return False
        tz = -tau - e_h * beta / e_y
        if not _TZ_LO <= tz <= _TZ_HI:
            return False
        self.gain = e_y
        self.head_gain = e_h
        self.column_time = tau
        self.zero_time = tz
        droop_gain = power_droop * e_y     # e_p K; a subnormal e_p underflows to 0 (no rule then)
        if not droop_gain > 0.0:
            return False
        k = power_loop_gain(tz, self.servo_time, self.zeta)
        ki = k / droop_gain
        kp = ki * tau
        self.kp_target = self.kp_min if kp < self.kp_min else (self.kp_max if kp > self.kp_max else kp)
        self.ki_target = self.ki_min if ki < self.ki_min else (self.ki_max if ki > self.ki_max else ki)
        self.retunes = (self.retunes + 1) & 0xFFFFFFFF
        return True
