/*
 * governor_pid.c - C99 reference of the governor PID kernels (seed 000).
 * See governor_pid.h.  Every expression mirrors governor_fw/control/pid.py
 * (double) or pid_fixed.py (Q2.29) operation for operation: keep them in
 * step, the golden vectors check it bit for bit.
 *
 * Build: cc -std=c99 -O2 -ffp-contract=off -Wall -Werror (no FMA contraction,
 * or double results would differ from the Python kernels).
 * Relies on: IEEE-754 binary64 double, two's complement int32/int64 and an
 * arithmetic right shift of negative int64 (implementation-defined in C99;
 * gcc and clang document it as arithmetic).
 */
#include "governor_pid.h"

#include <math.h>
#include <stddef.h>

/* ------------------------------------------------------------------ */
/* Configuration checks (shared)                                      */
/* ------------------------------------------------------------------ */

/* +inf / -inf tests without comparing against the float INFINITY macro */
static int is_pinf(double x) { return isinf(x) && x > 0.0; }
static int is_ninf(double x) { return isinf(x) && x < 0.0; }

static int check_period(double period)
{
    if (!(isfinite(period) && period > 0.0)) return GPID_E_PERIOD;
    return GPID_OK;
}

static int check_gains(double kp, double ti, double td)
{
    if (!isfinite(kp)) return GPID_E_KP;
    if (!(ti > 0.0)) return GPID_E_TI;                  /* also NaN */
    if (!(isfinite(td) && td >= 0.0)) return GPID_E_TD;
    return GPID_OK;
}

static int check_limits(double out_min, double out_max, double rate_max)
{
    if (isnan(out_min) || isnan(out_max)) return GPID_E_LIMITS;
    if (is_pinf(out_min) || is_ninf(out_max)) return GPID_E_LIMITS;
    if (out_min > out_max) return GPID_E_LIMITS;
    if (!(rate_max > 0.0)) return GPID_E_RATE;          /* also NaN */
    return GPID_OK;
}

static int check_all(double kp, double ti, double td, double period,
                     double out_min, double out_max, double rate_max)
{
    int rc = check_period(period);
    if (rc != GPID_OK) return rc;
    rc = check_gains(kp, ti, td);
    if (rc != GPID_OK) return rc;
    return check_limits(out_min, out_max, rate_max);
}

/* KI = Kp T/(2 T_I) (0 when T_I = inf), KD = Kp T_D/T. */
static void coefficients(double kp, double ti, double td, double period,
                         double *ki, double *kd)
{
    *ki = isinf(ti) ? 0.0 : kp * period / (2.0 * ti);
    *kd = kp * td / period;
}

/* The double kernels' coefficients; a gain set whose KI or KD overflows is refused. */
static int coefficients_d(double kp, double ti, double td, double period,
                          double *ki, double *kd)
{
    coefficients(kp, ti, td, period, ki, kd);
    if (!isfinite(*ki)) return GPID_E_TI;
    if (!isfinite(*kd)) return GPID_E_TD;
    return GPID_OK;
}

static double clamp_initial(double out_min, double out_max)
{
    double y = 0.0;
    if (y > out_max) y = out_max;
    if (y < out_min) y = out_min;
    return y;
}

static double clamp_d(double y, double lo, double hi)
{
    if (y > hi) y = hi;
    if (y < lo) y = lo;
    return y;
}

/* Seed's initial history: e(-1) = e(-2) = 0, no fault. */
static void core_forget(gpid_core_t *c)
{
    c->e_prev = 0.0;
    c->de_prev = 0.0;
    c->fault = 0;
    c->fresh = 0;
}

static int core_init(gpid_core_t *c, double kp, double ti, double td, double period,
                     double out_min, double out_max, double rate_max)
{
    double ki, kd;
    int rc = check_all(kp, ti, td, period, out_min, out_max, rate_max);
    if (rc == GPID_OK) rc = coefficients_d(kp, ti, td, period, &ki, &kd);
    if (rc != GPID_OK) return rc;
    c->kp = kp;
    c->ki = ki;
    c->kd = kd;
    c->period = period;
    c->out_min = out_min;
    c->out_max = out_max;
    c->dmax = rate_max * period;
    core_forget(c);
    return GPID_OK;
}

/* track(): 1 with *y clamped to the limits, or 0 (fault set) for a non-finite y. */
static int core_take_over(gpid_core_t *c, double *y)
{
    if (!isfinite(*y)) {
        c->fault = 1;
        return 0;
    }
    *y = clamp_d(*y, c->out_min, c->out_max);
    c->fresh = 1;
    return 1;
}

/* Slew window of a command: at most dmax per step from ref, inside the limits. */
static double window_hi(double ref, double dmax, double out_max)
{
    double hi = ref + dmax;
    return hi > out_max ? out_max : hi;
}

static double window_lo(double ref, double dmax, double out_min)
{
    double lo = ref - dmax;
    return lo < out_min ? out_min : lo;
}

/* ------------------------------------------------------------------ */
/* Positional, double                                                  */
/* ------------------------------------------------------------------ */

int gpid_pos_init(gpid_pos_t *s, double kp, double ti, double td, double period,
                  double out_min, double out_max, double rate_max)
{
    int rc = core_init(&s->core, kp, ti, td, period, out_min, out_max, rate_max);
    if (rc != GPID_OK) return rc;
    gpid_pos_reset(s);
    return GPID_OK;
}

void gpid_pos_reset(gpid_pos_t *s)
{
    core_forget(&s->core);
    s->integral = 0.0;
    s->output = clamp_initial(s->core.out_min, s->core.out_max);
}

int gpid_pos_set_gains(gpid_pos_t *s, double kp, double ti, double td)
{
    double ki, kd, e1, de1;
    int rc = check_gains(kp, ti, td);
    if (rc == GPID_OK) rc = coefficients_d(kp, ti, td, s->core.period, &ki, &kd);
    if (rc != GPID_OK) return rc;
    e1 = s->core.e_prev;
    de1 = s->core.de_prev;
    /* keep the unlimited sum at the last sample: output continuous */
    s->integral = s->integral + (s->core.kp * e1 + s->core.kd * de1) - (kp * e1 + kd * de1);
    s->core.kp = kp;
    s->core.ki = ki;
    s->core.kd = kd;
    return GPID_OK;
}

void gpid_pos_track(gpid_pos_t *s, double y)
{
    if (core_take_over(&s->core, &y)) s->output = y;
}


/*
 * Y0(k) of the positional law for a finite e, with limits and anti-windup;
 * Y0(k-1) is s->output.  Also the pseudo-incremental command (its record
 * holds a gpid_pos_t), which adds the follow-band stop:
 * stop = 0 integrate freely, +1 the integral may not rise, -1 not fall.
 */
static double pos_law(gpid_pos_t *s, double e, int stop)
{
    gpid_core_t *c = &s->core;
    double kp, yp, e1, integ, de, p, d, ic, u, hi, lo, lim, m;

    kp = c->kp;
    yp = s->output;
    if (c->fault || c->fresh) {         /* bumpless resume from the held command */
        e1 = e;
        integ = yp - kp * e;
        c->fault = 0;
        c->fresh = 0;
    } else {
        e1 = c->e_prev;
        integ = s->integral;
    }
    de = e - e1;
    p = kp * e;
    d = c->kd * de;
    ic = integ + c->ki * (e + e1);
    if (stop > 0) {
        if (ic > integ) ic = integ;
    } else if (stop < 0) {
        if (ic < integ) ic = integ;
    }
    u = p + ic + d;
    hi = window_hi(yp, c->dmax, c->out_max);
    lo = window_lo(yp, c->dmax, c->out_min);
    if (u > hi) {
        /* the integral may rise only up to the limit, never below its old value */
        lim = hi - p - d;
        m = lim > integ ? lim : integ;
        if (m < ic) ic = m;
        u = hi;
    } else if (u < lo) {
        lim = lo - p - d;
        m = lim < integ ? lim : integ;
        if (m > ic) ic = m;
        u = lo;
    }
    s->integral = ic;
    c->e_prev = e;
    c->de_prev = de;
    s->output = u;
    return u;
}

double gpid_pos_step(gpid_pos_t *s, double e)
{
    if (!isfinite(e)) {
        s->core.fault = 1;
        return s->output;               /* hold */
    }
    return pos_law(s, e, 0);
}

/* ------------------------------------------------------------------ */
/* Incremental, double                                                 */
/* ------------------------------------------------------------------ */

int gpid_inc_init(gpid_inc_t *s, double kp, double ti, double td, double period,
                  double out_min, double out_max, double rate_max)
{
    int rc = core_init(&s->core, kp, ti, td, period, out_min, out_max, rate_max);
    if (rc != GPID_OK) return rc;
    gpid_inc_reset(s);
    return GPID_OK;
}

void gpid_inc_reset(gpid_inc_t *s)
{
    core_forget(&s->core);
    s->accumulator = clamp_initial(s->core.out_min, s->core.out_max);
}

int gpid_inc_set_gains(gpid_inc_t *s, double kp, double ti, double td)
{
    double ki, kd;
    int rc = check_gains(kp, ti, td);
    if (rc == GPID_OK) rc = coefficients_d(kp, ti, td, s->core.period, &ki, &kd);
    if (rc != GPID_OK) return rc;
    s->core.kp = kp;
    s->core.ki = ki;
    s->core.kd = kd;
    return GPID_OK;
}

void gpid_inc_track(gpid_inc_t *s, double y)
{
    if (core_take_over(&s->core, &y)) s->accumulator = y;
}

double gpid_inc_step(gpid_inc_t *s, double e)
{
    gpid_core_t *c = &s->core;
    double e1, de1, de, dy, acc, hi, lo, target;

    if (!isfinite(e)) {
        c->fault = 1;
        return 0.0;                     /* accumulator holds */
    }
    if (c->fault || c->fresh) {
        e1 = e;
        de1 = 0.0;
        c->fault = 0;
        c->fresh = 0;
    } else {
        e1 = c->e_prev;
        de1 = c->de_prev;
    }
    de = e - e1;
    dy = c->kp * de + c->ki * (e + e1) + c->kd * (de - de1);
    acc = s->accumulator;
    hi = window_hi(acc, c->dmax, c->out_max);
    lo = window_lo(acc, c->dmax, c->out_min);
    target = acc + dy;
    if (target > hi) {                  /* trim the increment at the limit */
        dy = hi - acc;
        target = hi;
    } else if (target < lo) {
        dy = lo - acc;
        target = lo;
    }
    s->accumulator = target;
    c->e_prev = e;
    c->de_prev = de;
    return dy;
}

/* ------------------------------------------------------------------ */
/* Pseudo-incremental, double: the positional law on the command       */
/* ------------------------------------------------------------------ */

int gpid_pse_init(gpid_pse_t *s, double kp, double ti, double td, double period,
                  double out_min, double out_max, double rate_max, double follow_band)
{
    int rc = check_all(kp, ti, td, period, out_min, out_max, rate_max);
    if (rc != GPID_OK) return rc;
    if (!(follow_band > 0.0)) return GPID_E_BAND;       /* also NaN */
    s->follow_band = follow_band;
    return gpid_pos_init(&s->y0, kp, ti, td, period, out_min, out_max, rate_max);
}

void gpid_pse_reset(gpid_pse_t *s) { gpid_pos_reset(&s->y0); }

int gpid_pse_set_gains(gpid_pse_t *s, double kp, double ti, double td)
{
    return gpid_pos_set_gains(&s->y0, kp, ti, td);
}

void gpid_pse_track(gpid_pse_t *s, double y) { gpid_pos_track(&s->y0, y); }

double gpid_pse_step(gpid_pse_t *s, double e, double y)
{
    double yp, lag;
    int stop = 0;

    yp = s->y0.output;
    if (!isfinite(y)) {
        s->y0.core.fault = 1;
        return 0.0;                     /* valve at null: the stroke holds */
    }
    if (!isfinite(e)) {
        s->y0.core.fault = 1;
        return yp - y;                  /* servo keeps following the held command */
    }
    lag = yp - y;
    if (lag > s->follow_band) stop = 1;         /* stroke cannot follow: no integration that way */
    else if (lag < -s->follow_band) stop = -1;
    return pos_law(&s->y0, e, stop) - y;
}

/* ------------------------------------------------------------------ */
/* Fixed point helpers                                                 */
/* ------------------------------------------------------------------ */

int32_t gpid_sat32(int64_t x)
{
    if (x > (int64_t)GPID_Q_MAX) return GPID_Q_MAX;
    if (x < -(int64_t)GPID_Q_MAX) return -GPID_Q_MAX;
    return (int32_t)x;
}

int32_t gpid_mulq(gpid_coef_q_t c, int32_t x)
{
    int64_t prod = (int64_t)c.m * (int64_t)x;          /* |prod| <= 2^61 */
    if (c.s > 0) {
        prod = (prod + ((int64_t)1 << (c.s - 1))) >> c.s;   /* round half up */
    }
    return gpid_sat32(prod);
}

int32_t gpid_to_q(double x)
{
    double v;
    if (!isfinite(x)) return GPID_Q_INVALID;
    v = floor(x * 536870912.0 + 0.5);                   /* 2^29 */
    if (v >= 2147483647.0) return GPID_Q_MAX;
    if (v <= -2147483647.0) return -GPID_Q_MAX;
    return (int32_t)v;
}

int gpid_coef_q(double c, gpid_coef_q_t *out)
{
    int ex;
    double f;
    if (!isfinite(c)) return GPID_E_RANGE;
    if (c == 0.0) {
        out->m = 0;
        out->s = 0;
        return GPID_OK;
    }
    f = frexp(c, &ex);                                  /* c = f 2^ex, 0.5 <= |f| < 1 */
    if (30 - ex < 0) return GPID_E_RANGE;               /* |c| >= 2^30 */
    if (30 - ex > 62) {                                 /* tiny: fewer significant bits */
        out->m = (int32_t)floor(ldexp(c, 62) + 0.5);
        out->s = 62;
        return GPID_OK;
    }
    out->m = (int32_t)floor(ldexp(f, 30) + 0.5);        /* 2^29 <= |m| <= 2^30 */
    out->s = 30 - ex;
    return GPID_OK;
}

static int coef_set_q(double kp, double ti, double td, double period,
                      gpid_coef_q_t *qp, gpid_coef_q_t *qi, gpid_coef_q_t *qd)
{
    double ki, kd;
    int rc;
    coefficients(kp, ti, td, period, &ki, &kd);
    rc = gpid_coef_q(kp, qp);
    if (rc == GPID_OK) rc = gpid_coef_q(ki, qi);
    if (rc == GPID_OK) rc = gpid_coef_q(kd, qd);
    return rc;
}

/* Finite limits must lie strictly inside (-4, 4); infinite ones map to +/-GPID_Q_MAX. */
static int limit_q(double x, int32_t *q)
{
    if (is_pinf(x)) { *q = GPID_Q_MAX; return GPID_OK; }
    if (is_ninf(x)) { *q = -GPID_Q_MAX; return GPID_OK; }
    if (!(x > -4.0 && x < 4.0)) return GPID_E_RANGE;
    *q = gpid_to_q(x);
    return GPID_OK;
}

/* Per-step slew rate_max * T; INFINITY -> no limit; must be >= 1 LSB. */
static int slew_q(double rate_max, double period, int32_t *q)
{
    if (is_pinf(rate_max)) { *q = GPID_Q_MAX; return GPID_OK; }
    *q = gpid_to_q(rate_max * period);
    if (*q < 1) return GPID_E_RANGE;
    return GPID_OK;
}

static int config_q(double kp, double ti, double td, double period,
                    double out_min, double out_max, double rate_max,
                    gpid_coef_q_t *qp, gpid_coef_q_t *qi, gpid_coef_q_t *qd,
                    int32_t *qmin, int32_t *qmax, int32_t *qdmax)
{
    int rc = check_all(kp, ti, td, period, out_min, out_max, rate_max);
    if (rc != GPID_OK) return rc;
    rc = limit_q(out_min, qmin);
    if (rc == GPID_OK) rc = limit_q(out_max, qmax);
    if (rc == GPID_OK) rc = slew_q(rate_max, period, qdmax);
    if (rc == GPID_OK) rc = coef_set_q(kp, ti, td, period, qp, qi, qd);
    return rc;
}

static int32_t clamp_initial_q(int32_t out_min, int32_t out_max)
{
    int32_t y = 0;
    if (y > out_max) y = out_max;
    if (y < out_min) y = out_min;
    return y;
}

static int32_t clamp_q(int32_t y, int32_t lo, int32_t hi)
{
    if (y > hi) y = hi;
    if (y < lo) y = lo;
    return y;
}

static void core_forget_q(gpid_core_q_t *c)
{
    c->e_prev = 0;
    c->de_prev = 0;
    c->fault = 0;
    c->fresh = 0;
}

static int core_init_q(gpid_core_q_t *c, double kp, double ti, double td, double period,
                       double out_min, double out_max, double rate_max)
{
    gpid_coef_q_t qp, qi, qd;
    int32_t qmin, qmax, qdmax;
    int rc = config_q(kp, ti, td, period, out_min, out_max, rate_max,
                      &qp, &qi, &qd, &qmin, &qmax, &qdmax);
    if (rc != GPID_OK) return rc;
    c->kp = qp;
    c->ki = qi;
    c->kd = qd;
    c->period = period;
    c->out_min = qmin;
    c->out_max = qmax;
    c->dmax = qdmax;
    core_forget_q(c);
    return GPID_OK;
}

/* set_gains(): the new coefficients, or an error code (record untouched). */
static int new_coefs_q(const gpid_core_q_t *c, double kp, double ti, double td,
                       gpid_coef_q_t *qp, gpid_coef_q_t *qi, gpid_coef_q_t *qd)
{
    int rc = check_gains(kp, ti, td);
    if (rc == GPID_OK) rc = coef_set_q(kp, ti, td, c->period, qp, qi, qd);
    return rc;
}

static int core_take_over_q(gpid_core_q_t *c, int32_t *y)
{
    if (*y == GPID_Q_INVALID) {
        c->fault = 1;
        return 0;
    }
    *y = clamp_q(*y, c->out_min, c->out_max);
    c->fresh = 1;
    return 1;
}

static int32_t window_hi_q(int32_t ref, int32_t dmax, int32_t out_max)
{
    int32_t hi = gpid_sat32((int64_t)ref + dmax);
    return hi > out_max ? out_max : hi;
}

static int32_t window_lo_q(int32_t ref, int32_t dmax, int32_t out_min)
{
    int32_t lo = gpid_sat32((int64_t)ref - dmax);
    return lo < out_min ? out_min : lo;
}

/* ------------------------------------------------------------------ */
/* Positional, fixed                                                   */
/* ------------------------------------------------------------------ */

int gpid_pos_q_init(gpid_pos_q_t *s, double kp, double ti, double td, double period,
                    double out_min, double out_max, double rate_max)
{
    int rc = core_init_q(&s->core, kp, ti, td, period, out_min, out_max, rate_max);
    if (rc != GPID_OK) return rc;
    gpid_pos_q_reset(s);
    return GPID_OK;
}

void gpid_pos_q_reset(gpid_pos_q_t *s)
{
    core_forget_q(&s->core);
    s->integral = 0;
    s->output = clamp_initial_q(s->core.out_min, s->core.out_max);
}

int gpid_pos_q_set_gains(gpid_pos_q_t *s, double kp, double ti, double td)
{
    gpid_coef_q_t qp, qi, qd;
    int rc = new_coefs_q(&s->core, kp, ti, td, &qp, &qi, &qd);
    if (rc != GPID_OK) return rc;
    /* keep P + I + D at the last sample */
    s->integral = gpid_sat32((int64_t)s->integral
                             + gpid_mulq(s->core.kp, s->core.e_prev)
                             + gpid_mulq(s->core.kd, s->core.de_prev)
                             - gpid_mulq(qp, s->core.e_prev) - gpid_mulq(qd, s->core.de_prev));
    s->core.kp = qp;
    s->core.ki = qi;
    s->core.kd = qd;
    return GPID_OK;
}

void gpid_pos_q_track(gpid_pos_q_t *s, int32_t y)
{
    if (core_take_over_q(&s->core, &y)) s->output = y;
}


/* pos_law in Q2.29 (Y0(k-1) = s->output; stop as in pos_law). */
static int32_t pos_law_q(gpid_pos_q_t *s, int32_t e, int stop)
{
    gpid_core_q_t *c = &s->core;
    int32_t yp, e1, integ, de, p, d, ic, hi, lo, lim, m, u;
    int64_t u64;

    yp = s->output;
    if (c->fault || c->fresh) {
        e1 = e;
        integ = gpid_sat32((int64_t)yp - gpid_mulq(c->kp, e));
        c->fault = 0;
        c->fresh = 0;
    } else {
        e1 = c->e_prev;
        integ = s->integral;
    }
    de = gpid_sat32((int64_t)e - e1);
    p = gpid_mulq(c->kp, e);
    d = gpid_mulq(c->kd, de);
    ic = gpid_sat32((int64_t)integ + gpid_mulq(c->ki, gpid_sat32((int64_t)e + e1)));
    if (stop > 0) {
        if (ic > integ) ic = integ;
    } else if (stop < 0) {
        if (ic < integ) ic = integ;
    }
    u64 = (int64_t)p + ic + d;
    hi = window_hi_q(yp, c->dmax, c->out_max);
    lo = window_lo_q(yp, c->dmax, c->out_min);
    if (u64 > hi) {
        lim = gpid_sat32((int64_t)hi - p - d);
        m = lim > integ ? lim : integ;
        if (m < ic) ic = m;
        u = hi;
    } else if (u64 < lo) {
        lim = gpid_sat32((int64_t)lo - p - d);
        m = lim < integ ? lim : integ;
        if (m > ic) ic = m;
        u = lo;
    } else {
        u = (int32_t)u64;
    }
    s->integral = ic;
    c->e_prev = e;
    c->de_prev = de;
    s->output = u;
    return u;
}

int32_t gpid_pos_q_step(gpid_pos_q_t *s, int32_t e)
{
    if (e == GPID_Q_INVALID) {
        s->core.fault = 1;
        return s->output;
    }
    return pos_law_q(s, e, 0);
}

/* ------------------------------------------------------------------ */
/* Incremental, fixed                                                  */
/* ------------------------------------------------------------------ */

int gpid_inc_q_init(gpid_inc_q_t *s, double kp, double ti, double td, double period,
                    double out_min, double out_max, double rate_max)
{
    int rc = core_init_q(&s->core, kp, ti, td, period, out_min, out_max, rate_max);
    if (rc != GPID_OK) return rc;
    gpid_inc_q_reset(s);
    return GPID_OK;
}

void gpid_inc_q_reset(gpid_inc_q_t *s)
{
    core_forget_q(&s->core);
    s->accumulator = clamp_initial_q(s->core.out_min, s->core.out_max);
}

int gpid_inc_q_set_gains(gpid_inc_q_t *s, double kp, double ti, double td)
{
    gpid_coef_q_t qp, qi, qd;
    int rc = new_coefs_q(&s->core, kp, ti, td, &qp, &qi, &qd);
    if (rc != GPID_OK) return rc;
    s->core.kp = qp;
    s->core.ki = qi;
    s->core.kd = qd;
    return GPID_OK;
}

void gpid_inc_q_track(gpid_inc_q_t *s, int32_t y)
{
    if (core_take_over_q(&s->core, &y)) s->accumulator = y;
}

int32_t gpid_inc_q_step(gpid_inc_q_t *s, int32_t e)
{
    gpid_core_q_t *c = &s->core;
    int32_t e1, de1, de, acc, hi, lo, nacc;
    int64_t dy64, target;

    if (e == GPID_Q_INVALID) {
        c->fault = 1;
        return 0;
    }
    if (c->fault || c->fresh) {
        e1 = e;
        de1 = 0;
        c->fault = 0;
        c->fresh = 0;
    } else {
        e1 = c->e_prev;
        de1 = c->de_prev;
    }
    de = gpid_sat32((int64_t)e - e1);
    dy64 = (int64_t)gpid_mulq(c->kp, de)
         + gpid_mulq(c->ki, gpid_sat32((int64_t)e + e1))
         + gpid_mulq(c->kd, gpid_sat32((int64_t)de - de1));
    acc = s->accumulator;
    hi = window_hi_q(acc, c->dmax, c->out_max);
    lo = window_lo_q(acc, c->dmax, c->out_min);
    target = (int64_t)acc + dy64;
    if (target > hi) {
        nacc = hi;
    } else if (target < lo) {
        nacc = lo;
    } else {
        nacc = (int32_t)target;
    }
    s->accumulator = nacc;
    c->e_prev = e;
    c->de_prev = de;
    return gpid_sat32((int64_t)nacc - acc);
}

/* ------------------------------------------------------------------ */
/* Pseudo-incremental, fixed: the positional law on the command        */
/* ------------------------------------------------------------------ */

int gpid_pse_q_init(gpid_pse_q_t *s, double kp, double ti, double td, double period,
                    double out_min, double out_max, double rate_max, double follow_band)
{
    gpid_coef_q_t qp, qi, qd;
    int32_t qmin, qmax, qdmax, qband;
    int rc = config_q(kp, ti, td, period, out_min, out_max, rate_max,
                      &qp, &qi, &qd, &qmin, &qmax, &qdmax);
    if (rc != GPID_OK) return rc;
    if (!(follow_band > 0.0)) return GPID_E_BAND;
    if (is_pinf(follow_band)) {
        qband = GPID_Q_MAX;
    } else {
        qband = gpid_to_q(follow_band);
        if (qband < 1) return GPID_E_RANGE;
    }
    s->follow_band = qband;
    return gpid_pos_q_init(&s->y0, kp, ti, td, period, out_min, out_max, rate_max);
}

void gpid_pse_q_reset(gpid_pse_q_t *s) { gpid_pos_q_reset(&s->y0); }

int gpid_pse_q_set_gains(gpid_pse_q_t *s, double kp, double ti, double td)
{
    return gpid_pos_q_set_gains(&s->y0, kp, ti, td);
}

void gpid_pse_q_track(gpid_pse_q_t *s, int32_t y) { gpid_pos_q_track(&s->y0, y); }

int32_t gpid_pse_q_step(gpid_pse_q_t *s, int32_t e, int32_t y)
{
    int32_t yp, lag;
    int stop = 0;

    yp = s->y0.output;
    if (y == GPID_Q_INVALID) {
        s->y0.core.fault = 1;
        return 0;
    }
    if (e == GPID_Q_INVALID) {
        s->y0.core.fault = 1;
        return gpid_sat32((int64_t)yp - y);
    }
    lag = gpid_sat32((int64_t)yp - y);
    if (lag > s->follow_band) stop = 1;
    else if (lag < -s->follow_band) stop = -1;
    return gpid_sat32((int64_t)pos_law_q(&s->y0, e, stop) - y);
}

int gpid_sizeof(int which)
{
    switch (which) {
    case 0: return (int)sizeof(gpid_pos_t);
    case 1: return (int)sizeof(gpid_inc_t);
    case 2: return (int)sizeof(gpid_pse_t);
    case 3: return (int)sizeof(gpid_pos_q_t);
    case 4: return (int)sizeof(gpid_inc_q_t);
    case 5: return (int)sizeof(gpid_pse_q_t);
    case 6: return (int)sizeof(gpid_coef_q_t);
    default: return -1;
    }
}
