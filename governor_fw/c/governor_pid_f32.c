/*
 * governor_pid_f32.c - single-precision (binary32) PID kernels (seed 000).
 * See governor_pid.h.  The double kernels of governor_pid.c with every
 * double replaced by float, operation for operation; it mirrors
 * governor_fw/control/pid_float32.py (numpy float32, same order), and the
 * golden vectors tests/golden/pid_<form>_float32.json check it bit for bit.
 * For cores with a single-precision FPU: no double operation, no double
 * constant (a build with -Wdouble-promotion stays clean), so on a
 * Cortex-M4F nothing of the soft-double library (__aeabi_d*) is linked.
 *
 * Build: cc -std=c99 -O2 -ffp-contract=off; relies on IEEE-754 binary32
 * float with FLT_EVAL_METHOD == 0 (checked below).
 */
#include "governor_pid.h"

#include <float.h>
#include <math.h>
#include <stddef.h>

#if defined(__FAST_MATH__)
#error "governor_pid_f32.c: -ffast-math breaks bit-exactness (NaN checks, rounding)"
#endif
#if defined(FLT_EVAL_METHOD) && (FLT_EVAL_METHOD != 0)
#error "governor_pid_f32.c: needs FLT_EVAL_METHOD == 0 (x87 excess precision changes the bits)"
#endif

/* ------------------------------------------------------------------ */
/* Configuration checks                                                */
/* ------------------------------------------------------------------ */

static bool finite_f(float x) { return isfinite(x) != 0; }
static bool nan_f(float x) { return isnan(x) != 0; }
/* +inf / -inf tests without comparing against the float INFINITY macro */
static bool pinf_f(float x) { return (isinf(x) != 0) && (x > 0.0f); }
static bool ninf_f(float x) { return (isinf(x) != 0) && (x < 0.0f); }

static int32_t check_period(float period)
{
    int32_t rc = GPID_OK;
    if (!(finite_f(period) && (period > 0.0f))) {
        rc = GPID_E_PERIOD;
    }
    return rc;
}

static int32_t check_gains(float kp, float ti, float td)
{
    int32_t rc = GPID_OK;
    if (!finite_f(kp)) {
        rc = GPID_E_KP;
    } else if (!(ti > 0.0f)) {                       /* also NaN */
        rc = GPID_E_TI;
    } else if (!(finite_f(td) && (td >= 0.0f))) {
        rc = GPID_E_TD;
    } else {
        rc = GPID_OK;
    }
    return rc;
}

static int32_t check_limits(float out_min, float out_max, float rate_max)
{
    int32_t rc = GPID_OK;
    if (nan_f(out_min) || nan_f(out_max)) {
        rc = GPID_E_LIMITS;
    } else if (pinf_f(out_min) || ninf_f(out_max)) {
        rc = GPID_E_LIMITS;
    } else if (out_min > out_max) {
        rc = GPID_E_LIMITS;
    } else if (!(rate_max > 0.0f)) {                 /* also NaN */
        rc = GPID_E_RATE;
    } else {
        rc = GPID_OK;
    }
    return rc;
}

/* KI = Kp T/(2 T_I) (0 when T_I = inf), KD = Kp T_D/T; a gain set whose
 * KI or KD overflows is refused. */
static int32_t coefficients_f(float kp, float ti, float td, float period,
                              float *ki, float *kd)
{
    int32_t rc = GPID_OK;
    *ki = (isinf(ti) != 0) ? 0.0f : ((kp * period) / (2.0f * ti));
    *kd = (kp * td) / period;
    if (!finite_f(*ki)) {
        rc = GPID_E_TI;
    } else if (!finite_f(*kd)) {
        rc = GPID_E_TD;
    } else {
        rc = GPID_OK;
    }
    return rc;
}

/* Every check of init, in the Python order: period, gains, limits, coefficients. */
static int32_t check_all(float kp, float ti, float td, float period,
                         float out_min, float out_max, float rate_max,
                         float *ki, float *kd)
{
    int32_t rc = check_period(period);
    if (rc == GPID_OK) {
        rc = check_gains(kp, ti, td);
    }
    if (rc == GPID_OK) {
        rc = check_limits(out_min, out_max, rate_max);
    }
    if (rc == GPID_OK) {
        rc = coefficients_f(kp, ti, td, period, ki, kd);
    }
    return rc;
}

static float clamp_f(float y, float lo, float hi)
{
    float v = y;
    if (v > hi) {
        v = hi;
    }
    if (v < lo) {
        v = lo;
    }
    return v;
}

/* Seed's initial history: e(-1) = e(-2) = 0, no fault. */
static void core_forget(gpid_core_f_t *c)
{
    c->e_prev = 0.0f;
    c->de_prev = 0.0f;
    c->fault = false;
    c->fresh = false;
}

/* Writes the core; the caller has checked everything (check_all). */
static void core_set(gpid_core_f_t *c, float kp, float ki, float kd, float period,
                     float out_min, float out_max, float rate_max)
{
    c->kp = kp;
    c->ki = ki;
    c->kd = kd;
    c->period = period;
    c->out_min = out_min;
    c->out_max = out_max;
    c->dmax = rate_max * period;
    core_forget(c);
}

/* track(): true with *y clamped to the limits, or false (fault set) for a non-finite y. */
static bool core_take_over(gpid_core_f_t *c, float *y)
{
    bool ok = false;
    if (!finite_f(*y)) {
        c->fault = true;
    } else {
        *y = clamp_f(*y, c->out_min, c->out_max);
        c->fresh = true;
        ok = true;
    }
    return ok;
}

/* Slew window of a command: at most dmax per step from ref, inside the limits. */
static float window_hi(float ref, float dmax, float out_max)
{
    float hi = ref + dmax;
    return (hi > out_max) ? out_max : hi;
}

static float window_lo(float ref, float dmax, float out_min)
{
    float lo = ref - dmax;
    return (lo < out_min) ? out_min : lo;
}

/* ------------------------------------------------------------------ */
/* Positional                                                          */
/* ------------------------------------------------------------------ */

int32_t gpid_pos_f_init(gpid_pos_f_t *s, float kp, float ti, float td, float period,
                      float out_min, float out_max, float rate_max)
{
    float ki = 0.0f;
    float kd = 0.0f;
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = check_all(kp, ti, td, period, out_min, out_max, rate_max, &ki, &kd);
        if (rc == GPID_OK) {
            core_set(&s->core, kp, ki, kd, period, out_min, out_max, rate_max);
            gpid_pos_f_reset(s);
        }
    }
    return rc;
}

void gpid_pos_f_reset(gpid_pos_f_t *s)
{
    if (s != NULL) {
        core_forget(&s->core);
        s->integral = 0.0f;
        s->output = clamp_f(0.0f, s->core.out_min, s->core.out_max);
    }
}

/* The new gains' coefficients, or an error code (record untouched). */
static int32_t new_gains(const gpid_core_f_t *c, float kp, float ti, float td,
                         float *ki, float *kd)
{
    int32_t rc = check_gains(kp, ti, td);
    if (rc == GPID_OK) {
        rc = coefficients_f(kp, ti, td, c->period, ki, kd);
    }
    return rc;
}

int32_t gpid_pos_f_set_gains(gpid_pos_f_t *s, float kp, float ti, float td)
{
    float ki = 0.0f;
    float kd = 0.0f;
    float e1;
    float de1;
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = new_gains(&s->core, kp, ti, td, &ki, &kd);
        if (rc == GPID_OK) {
            e1 = s->core.e_prev;
            de1 = s->core.de_prev;
            /* keep the unlimited sum at the last sample: output continuous */
            s->integral = (s->integral + ((s->core.kp * e1) + (s->core.kd * de1)))
                          - ((kp * e1) + (kd * de1));
            s->core.kp = kp;
            s->core.ki = ki;
            s->core.kd = kd;
        }
    }
    return rc;
}

void gpid_pos_f_track(gpid_pos_f_t *s, float y)
{
    float v = y;
    if (s != NULL) {
        if (core_take_over(&s->core, &v)) {
            s->output = v;
        }
    }
}

/*
 * Y0(k) of the positional law for a finite e, with limits and anti-windup;
 * Y0(k-1) is s->output.  Also the pseudo-incremental command (its record
 * holds a gpid_pos_f_t), which adds the follow-band stop:
 * stop = 0 integrate freely, +1 the integral may not rise, -1 not fall.
 */
static float pos_law(gpid_pos_f_t *s, float e, int32_t stop)
{
    gpid_core_f_t *c = &s->core;
    float kp = c->kp;
    float yp = s->output;
    float e1;
    float integ;
    float de;
    float p;
    float d;
    float ic;
    float u;
    float hi;
    float lo;
    float lim;
    float m;

    if (c->fault || c->fresh) {         /* bumpless resume from the held command */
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
    d = c->kd * de;
    ic = integ + (c->ki * (e + e1));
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
    c->e_prev = e;
    c->de_prev = de;
    s->output = u;
    return u;
}

float gpid_pos_f_step(gpid_pos_f_t *s, float e)
{
    float u = 0.0f;
    if (s != NULL) {
        if (!finite_f(e)) {
            s->core.fault = true;
            u = s->output;              /* hold */
        } else {
            u = pos_law(s, e, 0);
        }
    }
    return u;
}

/* ------------------------------------------------------------------ */
/* Incremental                                                         */
/* ------------------------------------------------------------------ */

int32_t gpid_inc_f_init(gpid_inc_f_t *s, float kp, float ti, float td, float period,
                      float out_min, float out_max, float rate_max)
{
    float ki = 0.0f;
    float kd = 0.0f;
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = check_all(kp, ti, td, period, out_min, out_max, rate_max, &ki, &kd);
        if (rc == GPID_OK) {
            core_set(&s->core, kp, ki, kd, period, out_min, out_max, rate_max);
            gpid_inc_f_reset(s);
        }
    }
    return rc;
}

void gpid_inc_f_reset(gpid_inc_f_t *s)
{
    if (s != NULL) {
        core_forget(&s->core);
        s->accumulator = clamp_f(0.0f, s->core.out_min, s->core.out_max);
    }
}

int32_t gpid_inc_f_set_gains(gpid_inc_f_t *s, float kp, float ti, float td)
{
    float ki = 0.0f;
    float kd = 0.0f;
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = new_gains(&s->core, kp, ti, td, &ki, &kd);
        if (rc == GPID_OK) {
            s->core.kp = kp;
            s->core.ki = ki;
            s->core.kd = kd;
        }
    }
    return rc;
}

void gpid_inc_f_track(gpid_inc_f_t *s, float y)
{
    float v = y;
    if (s != NULL) {
        if (core_take_over(&s->core, &v)) {
            s->accumulator = v;
        }
    }
}

static float inc_law(gpid_inc_f_t *s, float e)
{
    gpid_core_f_t *c = &s->core;
    float e1;
    float de1;
    float de;
    float dy;
    float acc;
    float hi;
    float lo;
    float target;

    if (c->fault || c->fresh) {
        e1 = e;
        de1 = 0.0f;
        c->fault = false;
        c->fresh = false;
    } else {
        e1 = c->e_prev;
        de1 = c->de_prev;
    }
    de = e - e1;
    dy = ((c->kp * de) + (c->ki * (e + e1))) + (c->kd * (de - de1));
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
    } else {
        /* inside the window */
    }
    s->accumulator = target;
    c->e_prev = e;
    c->de_prev = de;
    return dy;
}

float gpid_inc_f_step(gpid_inc_f_t *s, float e)
{
    float dy = 0.0f;
    if (s != NULL) {
        if (!finite_f(e)) {
            s->core.fault = true;       /* accumulator holds, increment 0 */
        } else {
            dy = inc_law(s, e);
        }
    }
    return dy;
}

/* ------------------------------------------------------------------ */
/* Pseudo-incremental: the positional law on the command               */
/* ------------------------------------------------------------------ */

int32_t gpid_pse_f_init(gpid_pse_f_t *s, float kp, float ti, float td, float period,
                      float out_min, float out_max, float rate_max, float follow_band)
{
    float ki = 0.0f;
    float kd = 0.0f;
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = check_all(kp, ti, td, period, out_min, out_max, rate_max, &ki, &kd);
        if ((rc == GPID_OK) && !(follow_band > 0.0f)) {     /* also NaN */
            rc = GPID_E_BAND;
        }
        if (rc == GPID_OK) {            /* nothing written before every check passed */
            core_set(&s->y0.core, kp, ki, kd, period, out_min, out_max, rate_max);
            s->follow_band = follow_band;
            gpid_pos_f_reset(&s->y0);
        }
    }
    return rc;
}

void gpid_pse_f_reset(gpid_pse_f_t *s)
{
    if (s != NULL) {
        gpid_pos_f_reset(&s->y0);
    }
}

int32_t gpid_pse_f_set_gains(gpid_pse_f_t *s, float kp, float ti, float td)
{
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = gpid_pos_f_set_gains(&s->y0, kp, ti, td);
    }
    return rc;
}

void gpid_pse_f_track(gpid_pse_f_t *s, float y)
{
    if (s != NULL) {
        gpid_pos_f_track(&s->y0, y);
    }
}

float gpid_pse_f_step(gpid_pse_f_t *s, float e, float y)
{
    float out = 0.0f;
    float yp;
    float lag;
    int32_t stop = 0;

    if (s != NULL) {
        yp = s->y0.output;
        if (!finite_f(y)) {
            s->y0.core.fault = true;    /* valve at null: the stroke holds */
        } else if (!finite_f(e)) {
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
            out = pos_law(&s->y0, e, stop) - y;
        }
    }
    return out;
}


int32_t gpid_sizeof_f(int32_t which)
{
    static const int32_t record_sizes_f[3] = {
        (int32_t)sizeof(gpid_pos_f_t), (int32_t)sizeof(gpid_inc_f_t), (int32_t)sizeof(gpid_pse_f_t),
    };
    int32_t n = -1;
    if ((which >= 7) && (which <= 9)) {
        n = record_sizes_f[which - 7];
    }
    return n;
}
