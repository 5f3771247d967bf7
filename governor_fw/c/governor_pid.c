/*
 * governor_pid.c - double-precision PID kernels (seed 000).  See governor_pid.h.
 * Every expression mirrors governor_fw/control/pid.py operation for
 * operation: keep them in step, the golden vectors check it bit for bit.
 *
 * Build: cc -std=c99 -O2 -ffp-contract=off -Wall -Werror (no FMA contraction,
 * or double results would differ from the Python kernels).
 * Relies on IEEE-754 binary64 double.
 */
#include "governor_pid.h"

#include <float.h>
#include <math.h>
#include <stddef.h>

#if defined(__FAST_MATH__)
#error "governor_pid.c: -ffast-math breaks bit-exactness (NaN checks, rounding)"
#endif
#if defined(FLT_EVAL_METHOD) && (FLT_EVAL_METHOD != 0)
#error "governor_pid.c: needs FLT_EVAL_METHOD == 0 (x87 excess precision changes the bits)"
#endif

/* ------------------------------------------------------------------ */
/* Configuration checks                                                */
/* ------------------------------------------------------------------ */

static bool finite_d(gfw_real_t x) { return isfinite(x) != 0; }
static bool nan_d(gfw_real_t x) { return isnan(x) != 0; }
/* +inf / -inf tests without comparing against the float INFINITY macro */
static bool pinf_d(gfw_real_t x) { return (isinf(x) != 0) && (x > GFW_R(0.0)); }
static bool ninf_d(gfw_real_t x) { return (isinf(x) != 0) && (x < GFW_R(0.0)); }

static int32_t check_period(gfw_real_t period)
{
    int32_t rc = GPID_OK;
    if (!(finite_d(period) && (period > GFW_R(0.0)))) {
        rc = GPID_E_PERIOD;
    }
    return rc;
}

static int32_t check_gains(gfw_real_t kp, gfw_real_t ti, gfw_real_t td)
{
    int32_t rc = GPID_OK;
    if (!finite_d(kp)) {
        rc = GPID_E_KP;
    } else if (!(ti > GFW_R(0.0))) {                       /* also NaN */
        rc = GPID_E_TI;
    } else if (!(finite_d(td) && (td >= GFW_R(0.0)))) {
        rc = GPID_E_TD;
    } else {
        rc = GPID_OK;
    }
    return rc;
}

static int32_t check_limits(gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max)
{
    int32_t rc = GPID_OK;
    if (nan_d(out_min) || nan_d(out_max)) {
        rc = GPID_E_LIMITS;
    } else if (pinf_d(out_min) || ninf_d(out_max)) {
        rc = GPID_E_LIMITS;
    } else if (out_min > out_max) {
        rc = GPID_E_LIMITS;
    } else if (!(rate_max > GFW_R(0.0))) {                 /* also NaN */
        rc = GPID_E_RATE;
    } else {
        rc = GPID_OK;
    }
    return rc;
}

/* KI = Kp T/(2 T_I) (0 when T_I = inf), KD = Kp T_D/T; a gain set whose
 * KI or KD overflows is refused. */
static int32_t coefficients_d(gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                              gfw_real_t *ki, gfw_real_t *kd)
{
    int32_t rc = GPID_OK;
    *ki = (isinf(ti) != 0) ? GFW_R(0.0) : ((kp * period) / (GFW_R(2.0) * ti));
    *kd = (kp * td) / period;
    if (!finite_d(*ki)) {
        rc = GPID_E_TI;
    } else if (!finite_d(*kd)) {
        rc = GPID_E_TD;
    } else {
        rc = GPID_OK;
    }
    return rc;
}

/* derivative_filter N: 0 (derivative on the error, pid.py's None) or finite > 0 */
static int32_t check_filter(gfw_real_t n)
{
    int32_t rc = GPID_OK;
    if ((n != GFW_R(0.0)) && !(finite_d(n) && (n > GFW_R(0.0)))) {
        rc = GPID_E_FILTER;
    }
    return rc;
}

/* Every check of init, in the Python order: period, gains, limits, filter, coefficients. */
static int32_t check_all(gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                         gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max, gfw_real_t d_filter,
                         gfw_real_t *ki, gfw_real_t *kd)
{
    int32_t rc = check_period(period);
    if (rc == GPID_OK) {
        rc = check_gains(kp, ti, td);
    }
    if (rc == GPID_OK) {
        rc = check_limits(out_min, out_max, rate_max);
    }
    if (rc == GPID_OK) {
        rc = check_filter(d_filter);
    }
    if (rc == GPID_OK) {
        rc = coefficients_d(kp, ti, td, period, ki, kd);
    }
    return rc;
}

static gfw_real_t clamp_d(gfw_real_t y, gfw_real_t lo, gfw_real_t hi)
{
    gfw_real_t v = y;
    if (v > hi) {
        v = hi;
    }
    if (v < lo) {
        v = lo;
    }
    return v;
}

/* Seed's initial history: e(-1) = e(-2) = 0, no fault. */
static void core_forget(gpid_core_t *c)
{
    c->e_prev = GFW_R(0.0);
    c->de_prev = GFW_R(0.0);
    c->m_prev = GFW_R(0.0);
    c->d_state = GFW_R(0.0);
    c->fault = false;
    c->fresh = false;
}

/* a and (1 - a) KD of the filtered derivative on measurement for T_D = td (s) and KD = kd
 * (pid.py _derivative_filter) */
static void set_derivative_filter(gpid_core_t *c, gfw_real_t td, gfw_real_t kd)
{
    if (c->d_filter == GFW_R(0.0)) {
        c->d_pole = GFW_R(0.0);
        c->d_gain = GFW_R(0.0);
    } else {
        gfw_real_t tf = td / c->d_filter;
        c->d_pole = tf / (tf + c->period);
        c->d_gain = (GFW_R(1.0) - c->d_pole) * kd;
    }
}

/* D(k-1) under the new KD (bumpless set_gains), then a and (1 - a) KD for the new T_D
 * (pid.py _rescale_derivative); returns the rescaled D(k-1). */
static gfw_real_t rescale_derivative(gpid_core_t *c, gfw_real_t td, gfw_real_t kd)
{
    gfw_real_t d = (c->kd != GFW_R(0.0)) ? (c->d_state * (kd / c->kd)) : GFW_R(0.0);
    c->d_state = d;
    set_derivative_filter(c, td, kd);
    return d;
}

/* D(k) of the derivative on measurement for m(k); updates m(k-1), D(k-1)
 * (pid.py _filtered_derivative) */
static gfw_real_t filtered_derivative(gpid_core_t *c, gfw_real_t m, bool restart)
{
    gfw_real_t d = GFW_R(0.0);
    if (!restart) {
        d = (c->d_pole * c->d_state) + (c->d_gain * (m - c->m_prev));
    }
    c->m_prev = m;
    c->d_state = d;
    return d;
}

/* Writes the core; the caller has checked everything (check_all). */
static void core_set(gpid_core_t *c, gfw_real_t kp, gfw_real_t ki, gfw_real_t kd, gfw_real_t td, gfw_real_t period,
                     gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max, gfw_real_t d_filter)
{
    c->kp = kp;
    c->ki = ki;
    c->kd = kd;
    c->period = period;
    c->out_min = out_min;
    c->out_max = out_max;
    c->dmax = rate_max * period;
    c->d_filter = d_filter;
    set_derivative_filter(c, td, kd);
    core_forget(c);
}

/* track(): true with *y clamped to the limits, or false (fault set) for a non-finite y. */
static bool core_take_over(gpid_core_t *c, gfw_real_t *y)
{
    bool ok = false;
    if (!finite_d(*y)) {
        c->fault = true;
    } else {
        *y = clamp_d(*y, c->out_min, c->out_max);
        c->fresh = true;
        ok = true;
    }
    return ok;
}

/* Slew window of a command: at most dmax per step from ref, inside the limits. */
static gfw_real_t window_hi(gfw_real_t ref, gfw_real_t dmax, gfw_real_t out_max)
{
    gfw_real_t hi = ref + dmax;
    return (hi > out_max) ? out_max : hi;
}

static gfw_real_t window_lo(gfw_real_t ref, gfw_real_t dmax, gfw_real_t out_min)
{
    gfw_real_t lo = ref - dmax;
    return (lo < out_min) ? out_min : lo;
}

/* ------------------------------------------------------------------ */
/* Positional                                                          */
/* ------------------------------------------------------------------ */

int32_t gpid_pos_init_dm(gpid_pos_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                         gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max,
                         gfw_real_t derivative_filter)
{
    gfw_real_t ki = GFW_R(0.0);
    gfw_real_t kd = GFW_R(0.0);
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = check_all(kp, ti, td, period, out_min, out_max, rate_max, derivative_filter,
                       &ki, &kd);
        if (rc == GPID_OK) {
            core_set(&s->core, kp, ki, kd, td, period, out_min, out_max, rate_max,
                     derivative_filter);
            gpid_pos_reset(s);
        }
    }
    return rc;
}

int32_t gpid_pos_init(gpid_pos_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                      gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max)
{
    return gpid_pos_init_dm(s, kp, ti, td, period, out_min, out_max, rate_max, GFW_R(0.0));
}


void gpid_pos_reset(gpid_pos_t *s)
{
    if (s != NULL) {
        core_forget(&s->core);
        s->integral = GFW_R(0.0);
#if defined(GFW_FLOAT32)
        s->integral_lost = GFW_R(0.0);
#endif
        s->output = clamp_d(GFW_R(0.0), s->core.out_min, s->core.out_max);
    }
}

/* The new gains' coefficients, or an error code (record untouched). */
static int32_t new_gains(const gpid_core_t *c, gfw_real_t kp, gfw_real_t ti, gfw_real_t td,
                         gfw_real_t *ki, gfw_real_t *kd)
{
    int32_t rc = check_gains(kp, ti, td);
    if (rc == GPID_OK) {
        rc = coefficients_d(kp, ti, td, c->period, ki, kd);
    }
    return rc;
}

int32_t gpid_pos_set_gains(gpid_pos_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td)
{
    gfw_real_t ki = GFW_R(0.0);
    gfw_real_t kd = GFW_R(0.0);
    gfw_real_t e1;
    gfw_real_t de1;
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = new_gains(&s->core, kp, ti, td, &ki, &kd);
        if (rc == GPID_OK) {
            e1 = s->core.e_prev;
            de1 = s->core.de_prev;
            /* keep the unlimited sum at the last sample: output continuous */
            if (s->core.d_filter != GFW_R(0.0)) {      /* derivative on measurement: D(k-1) rescaled */
                gfw_real_t d1 = s->core.d_state;
                gfw_real_t d1_new = rescale_derivative(&s->core, td, kd);
                s->integral = (s->integral + ((s->core.kp * e1) + d1))
                              - ((kp * e1) + d1_new);
            } else {
                s->integral = (s->integral + ((s->core.kp * e1) + (s->core.kd * de1)))
                              - ((kp * e1) + (kd * de1));
            }
            s->core.kp = kp;
            s->core.ki = ki;
            s->core.kd = kd;
        }
    }
    return rc;
}

void gpid_pos_track(gpid_pos_t *s, gfw_real_t y)
{
    gfw_real_t v = y;
    if (s != NULL) {
        if (core_take_over(&s->core, &v)) {
            s->output = v;
        }
    }
}

/*
 * Y0(k) of the positional law for a finite e, with limits and anti-windup;
 * Y0(k-1) is s->output.  Also the pseudo-incremental command (its record
 * holds a gpid_pos_t), which adds the follow-band stop:
 * stop = 0 integrate freely, +1 the integral may not rise, -1 not fall.
 */
static gfw_real_t pos_law(gpid_pos_t *s, gfw_real_t e, int32_t stop, gfw_real_t meas)
{
    gpid_core_t *c = &s->core;
    gfw_real_t kp = c->kp;
    gfw_real_t yp = s->output;
    bool restart = c->fault || c->fresh;
    gfw_real_t e1;
    gfw_real_t integ;
    gfw_real_t de;
    gfw_real_t p;
    gfw_real_t d;
    gfw_real_t ic;
    gfw_real_t u;
    gfw_real_t hi;
    gfw_real_t lo;
    gfw_real_t lim;
    gfw_real_t m;
#if defined(GFW_FLOAT32)
    gfw_real_t free_sum;
    gfw_real_t lost = GFW_R(0.0);
#endif

    if (restart) {                      /* bumpless resume from the held command */
        e1 = e;
        integ = yp - (kp * e);
        c->fault = false;
        c->fresh = false;
    } else {
        e1 = c->e_prev;
        integ = s->integral;
    }
    de = e - e1;
    p = kp * e;
    if (c->d_filter != GFW_R(0.0)) {
        d = filtered_derivative(c, meas, restart);
    } else {
        d = c->kd * de;
    }
#if defined(GFW_FLOAT32)
    ic = gfw_sum_compensated(integ, (c->ki * (e + e1)) + (restart ? GFW_R(0.0) : s->integral_lost), &lost);
    free_sum = ic;
#else
    ic = integ + (c->ki * (e + e1));
#endif
    if ((stop > 0) && (ic > integ)) {
        ic = integ;
    } else if ((stop < 0) && (ic < integ)) {
        ic = integ;
    } else {
        /* integrate freely */
    }
    u = (p + ic) + d;
    hi = window_hi(yp, c->dmax, c->out_max);
    lo = window_lo(yp, c->dmax, c->out_min);
    if (u > hi) {
        /* the integral may rise only up to the limit, never below its old value */
        lim = (hi - p) - d;
        m = (lim > integ) ? lim : integ;
        if (m < ic) {
            ic = m;
        }
        u = hi;
    } else if (u < lo) {
        lim = (lo - p) - d;
        m = (lim < integ) ? lim : integ;
        if (m > ic) {
            ic = m;
        }
        u = lo;
    } else {
        /* inside the window */
    }
    s->integral = ic;
#if defined(GFW_FLOAT32)
    s->integral_lost = (ic == free_sum) ? lost : GFW_R(0.0);   /* a stopped or clamped sum keeps none */
#endif
    c->e_prev = e;
    c->de_prev = de;
    s->output = u;
    return u;
}

gfw_real_t gpid_pos_step_dm(gpid_pos_t *s, gfw_real_t e, gfw_real_t m)
{
    gfw_real_t u = GFW_R(0.0);
    if (s != NULL) {
        if (!finite_d(e) || !finite_d(m)) {
            s->core.fault = true;
            u = s->output;              /* hold */
        } else {
            u = pos_law(s, e, 0, m);
        }
    }
    return u;
}

gfw_real_t gpid_pos_step(gpid_pos_t *s, gfw_real_t e)
{
    return gpid_pos_step_dm(s, e, GFW_R(0.0));
}

/* ------------------------------------------------------------------ */
/* Incremental                                                         */
/* ------------------------------------------------------------------ */

int32_t gpid_inc_init_dm(gpid_inc_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                         gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max,
                         gfw_real_t derivative_filter)
{
    gfw_real_t ki = GFW_R(0.0);
    gfw_real_t kd = GFW_R(0.0);
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = check_all(kp, ti, td, period, out_min, out_max, rate_max, derivative_filter,
                       &ki, &kd);
        if (rc == GPID_OK) {
            core_set(&s->core, kp, ki, kd, td, period, out_min, out_max, rate_max,
                     derivative_filter);
            gpid_inc_reset(s);
        }
    }
    return rc;
}

int32_t gpid_inc_init(gpid_inc_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                      gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max)
{
    return gpid_inc_init_dm(s, kp, ti, td, period, out_min, out_max, rate_max, GFW_R(0.0));
}

void gpid_inc_reset(gpid_inc_t *s)
{
    if (s != NULL) {
        core_forget(&s->core);
        s->accumulator = clamp_d(GFW_R(0.0), s->core.out_min, s->core.out_max);
#if defined(GFW_FLOAT32)
        s->accumulator_lost = GFW_R(0.0);
#endif
    }
}

int32_t gpid_inc_set_gains(gpid_inc_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td)
{
    gfw_real_t ki = GFW_R(0.0);
    gfw_real_t kd = GFW_R(0.0);
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = new_gains(&s->core, kp, ti, td, &ki, &kd);
        if (rc == GPID_OK) {
            if (s->core.d_filter != GFW_R(0.0)) {
                (void)rescale_derivative(&s->core, td, kd);
            }
            s->core.kp = kp;
            s->core.ki = ki;
            s->core.kd = kd;
        }
    }
    return rc;
}

void gpid_inc_track(gpid_inc_t *s, gfw_real_t y)
{
    gfw_real_t v = y;
    if (s != NULL) {
        if (core_take_over(&s->core, &v)) {
            s->accumulator = v;
#if defined(GFW_FLOAT32)
            s->accumulator_lost = GFW_R(0.0);
#endif
        }
    }
}

static gfw_real_t inc_law(gpid_inc_t *s, gfw_real_t e, gfw_real_t meas)
{
    gpid_core_t *c = &s->core;
    bool restart = c->fault || c->fresh;
    gfw_real_t e1;
    gfw_real_t de1;
    gfw_real_t de;
    gfw_real_t dd;
    gfw_real_t dy;
    gfw_real_t acc;
    gfw_real_t hi;
    gfw_real_t lo;
    gfw_real_t target;
#if defined(GFW_FLOAT32)
    gfw_real_t lost = GFW_R(0.0);
#endif

    if (restart) {
        e1 = e;
        de1 = GFW_R(0.0);
        c->fault = false;
        c->fresh = false;
    } else {
        e1 = c->e_prev;
        de1 = c->de_prev;
    }
    de = e - e1;
    if (c->d_filter != GFW_R(0.0)) {
        gfw_real_t d1 = restart ? GFW_R(0.0) : c->d_state;
        dd = filtered_derivative(c, meas, restart) - d1;
    } else {
        dd = c->kd * (de - de1);
    }
    dy = ((c->kp * de) + (c->ki * (e + e1))) + dd;
    acc = s->accumulator;
    hi = window_hi(acc, c->dmax, c->out_max);
    lo = window_lo(acc, c->dmax, c->out_min);
#if defined(GFW_FLOAT32)
    target = gfw_sum_compensated(acc, dy + (restart ? GFW_R(0.0) : s->accumulator_lost), &lost);
#else
    target = acc + dy;
#endif
    if (target > hi) {                  /* trim the increment at the limit */
        dy = hi - acc;
        target = hi;
#if defined(GFW_FLOAT32)
        lost = GFW_R(0.0);
#endif
    } else if (target < lo) {
        dy = lo - acc;
        target = lo;
#if defined(GFW_FLOAT32)
        lost = GFW_R(0.0);
#endif
    } else {
        /* inside the window */
    }
    s->accumulator = target;
#if defined(GFW_FLOAT32)
    s->accumulator_lost = lost;
#endif
    c->e_prev = e;
    c->de_prev = de;
    return dy;
}

gfw_real_t gpid_inc_step_dm(gpid_inc_t *s, gfw_real_t e, gfw_real_t m)
{
    gfw_real_t dy = GFW_R(0.0);
    if (s != NULL) {
        if (!finite_d(e) || !finite_d(m)) {
            s->core.fault = true;       /* accumulator holds, increment 0 */
        } else {
            dy = inc_law(s, e, m);
        }
    }
    return dy;
}

gfw_real_t gpid_inc_step(gpid_inc_t *s, gfw_real_t e)
{
    return gpid_inc_step_dm(s, e, GFW_R(0.0));
}

/* ------------------------------------------------------------------ */
/* Pseudo-incremental: the positional law on the command               */
/* ------------------------------------------------------------------ */

int32_t gpid_pse_init_dm(gpid_pse_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                         gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max, gfw_real_t follow_band,
                         gfw_real_t derivative_filter)
{
    gfw_real_t ki = GFW_R(0.0);
    gfw_real_t kd = GFW_R(0.0);
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = check_all(kp, ti, td, period, out_min, out_max, rate_max, derivative_filter,
                       &ki, &kd);
        if ((rc == GPID_OK) && !(follow_band > GFW_R(0.0))) {     /* also NaN */
            rc = GPID_E_BAND;
        }
        if (rc == GPID_OK) {            /* nothing written before every check passed */
            core_set(&s->y0.core, kp, ki, kd, td, period, out_min, out_max, rate_max,
                     derivative_filter);
            s->follow_band = follow_band;
            gpid_pos_reset(&s->y0);
        }
    }
    return rc;
}

int32_t gpid_pse_init(gpid_pse_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                      gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max, gfw_real_t follow_band)
{
    return gpid_pse_init_dm(s, kp, ti, td, period, out_min, out_max, rate_max, follow_band, GFW_R(0.0));
}

void gpid_pse_reset(gpid_pse_t *s)
{
    if (s != NULL) {
        gpid_pos_reset(&s->y0);
    }
}

int32_t gpid_pse_set_gains(gpid_pse_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td)
{
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = gpid_pos_set_gains(&s->y0, kp, ti, td);
    }
    return rc;
}

void gpid_pse_track(gpid_pse_t *s, gfw_real_t y)
{
    if (s != NULL) {
        gpid_pos_track(&s->y0, y);
    }
}

gfw_real_t gpid_pse_step_dm(gpid_pse_t *s, gfw_real_t e, gfw_real_t y, gfw_real_t m)
{
    gfw_real_t out = GFW_R(0.0);
    gfw_real_t yp;
    gfw_real_t lag;
    int32_t stop = 0;

    if (s != NULL) {
        yp = s->y0.output;
        if (!finite_d(y)) {
            s->y0.core.fault = true;    /* valve at null: the stroke holds */
        } else if (!finite_d(e) || !finite_d(m)) {
            s->y0.core.fault = true;
            out = yp - y;               /* servo keeps following the held command */
        } else {
            lag = yp - y;
            if (lag > s->follow_band) {         /* stroke cannot follow: no integration that way */
                stop = 1;
            } else if (lag < -s->follow_band) {
                stop = -1;
            } else {
                stop = 0;
            }
            out = pos_law(&s->y0, e, stop, m) - y;
        }
    }
    return out;
}

gfw_real_t gpid_pse_step(gpid_pse_t *s, gfw_real_t e, gfw_real_t y)
{
    return gpid_pse_step_dm(s, e, y, GFW_R(0.0));
}


int32_t gpid_sizeof(int32_t which)
{
    static const int32_t record_sizes[3] = {
        (int32_t)sizeof(gpid_pos_t), (int32_t)sizeof(gpid_inc_t), (int32_t)sizeof(gpid_pse_t),
    };
    int32_t n = -1;
    if ((which >= 0) && (which < 3)) {
        n = record_sizes[which];
    }
    return n;
}
