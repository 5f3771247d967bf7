/*
 * governor_pid_q.c - fixed-point PID kernels, Q2.29, integer only (seed 000).
 * See governor_pid.h.  Every expression mirrors governor_fw/control/pid_fixed.py
 * operation for operation; the golden vectors check it bit for bit.
 *
 * No floating-point type, constant or library call: the coefficients, limits,
 * slew per step and follow band come precomputed in a gpid_config_q_t (the
 * Python generator computes them from the double parameters), so a target
 * build links no floating-point helper at all.
 *
 * Relies on two's complement int32/int64 (exact-width types); the rounding
 * shift floors with unsigned shifts only, so no implementation-defined >> of
 * a negative value is involved.  On ARMv6-M (Cortex-M0/M0+/M1, no 32x32->64
 * multiply instruction) the product is formed from 16-bit halves instead of
 * calling the 64x64 multiply helper __aeabi_lmul; the bits are the same.
 */
#include "governor_pid.h"

#include <stddef.h>

/* Portable 32x32->64 product from 16-bit halves: default on ARMv6-M,
 * -DGPID_MUL32_HALVES=1 forces it anywhere (the host test does). */
#if !defined(GPID_MUL32_HALVES)
#if defined(__ARM_ARCH_6M__)
#define GPID_MUL32_HALVES 1
#else
#define GPID_MUL32_HALVES 0
#endif
#endif

#define Q_COEF_M_MAX   (1073741824)         /* 2^30: largest |mantissa| */
#define Q_COEF_S_MAX   (62)

/* ------------------------------------------------------------------ */
/* Helpers                                                             */
/* ------------------------------------------------------------------ */

int32_t gpid_sat32(int64_t x)
{
    int32_t v;
    if (x > (int64_t)GPID_Q_MAX) {
        v = GPID_Q_MAX;
    } else if (x < -(int64_t)GPID_Q_MAX) {
        v = -GPID_Q_MAX;
    } else {
        v = (int32_t)x;
    }
    return v;
}

int64_t gpid_mul32(int32_t a, int32_t b)
{
#if GPID_MUL32_HALVES
    /* |a| |b| from four 16x16 products (MULS only), then the sign */
    uint32_t ua = (a < 0) ? (0u - (uint32_t)a) : (uint32_t)a;
    uint32_t ub = (b < 0) ? (0u - (uint32_t)b) : (uint32_t)b;
    uint32_t al = ua & 0xFFFFu;
    uint32_t ah = ua >> 16u;
    uint32_t bl = ub & 0xFFFFu;
    uint32_t bh = ub >> 16u;
    uint32_t ll = al * bl;
    uint32_t lh = al * bh;
    uint32_t hl = ah * bl;
    uint32_t hh = ah * bh;
    uint32_t mid = (ll >> 16u) + (lh & 0xFFFFu) + (hl & 0xFFFFu);    /* < 3 * 2^16 */
    uint32_t lo = (ll & 0xFFFFu) | (mid << 16u);
    uint32_t hi = hh + (lh >> 16u) + (hl >> 16u) + (mid >> 16u);
    uint64_t mag = ((uint64_t)hi << 32u) | (uint64_t)lo;           /* <= 2^62 */
    int64_t p = (int64_t)mag;
    if ((a < 0) != (b < 0)) {
        p = -p;
    }
    return p;
#else
    return (int64_t)a * (int64_t)b;
#endif
}

/* floor(v / 2^s) for 0 <= s <= 62 from unsigned shifts only, so nothing depends
 * on the implementation-defined >> of a negative value (Python's >> floors too). */
static int64_t floor_shift(int64_t v, uint32_t s)
{
    uint64_t u;
    int64_t r;
    if (v >= 0) {
        u = (uint64_t)v;
        u = u >> s;
        r = (int64_t)u;
    } else {
        u = ~(uint64_t)v;               /* -v - 1 >= 0 */
        u = u >> s;
        r = -(int64_t)u - 1;
    }
    return r;
}

int32_t gpid_mulq(gpid_coef_q_t c, int32_t x)
{
    int64_t prod = gpid_mul32(c.m, x);                  /* |prod| <= 2^61 */
    uint32_t s;
    uint32_t s1;
    uint64_t half;
    if (c.s > 0) {
        s = (uint32_t)c.s;
        s1 = s - 1u;
        half = (uint64_t)1u << s1;                      /* 2^(s-1) <= 2^61 */
        prod = floor_shift(prod + (int64_t)half, s);    /* round half up */
    }
    return gpid_sat32(prod);
}

static int32_t clamp_q(int32_t y, int32_t lo, int32_t hi)
{
    int32_t v = y;
    if (v > hi) {
        v = hi;
    }
    if (v < lo) {
        v = lo;
    }
    return v;
}

static bool coef_ok(gpid_coef_q_t c)
{
    return (c.s >= 0) && (c.s <= Q_COEF_S_MAX) && (c.m >= -Q_COEF_M_MAX) && (c.m <= Q_COEF_M_MAX);
}

static int32_t check_gains_q(const gpid_gains_q_t *g)
{
    int32_t rc = GPID_OK;
    if (!coef_ok(g->kp)) {
        rc = GPID_E_KP;
    } else if (!coef_ok(g->ki)) {
        rc = GPID_E_TI;
    } else if (!coef_ok(g->kd)) {
        rc = GPID_E_TD;
    } else {
        rc = GPID_OK;
    }
    return rc;
}

/* What init checks: well-formed coefficients, limits inside the symmetric
 * range with out_min <= out_max, a slew of at least 1 LSB per step. */
static int32_t check_config_q(const gpid_config_q_t *cfg)
{
    int32_t rc = check_gains_q(&cfg->gains);
    if (rc == GPID_OK) {
        if ((cfg->out_min < -GPID_Q_MAX) || (cfg->out_max < -GPID_Q_MAX)
            || (cfg->out_min > cfg->out_max)) {
            rc = GPID_E_LIMITS;
        } else if (cfg->dmax < 1) {
            rc = GPID_E_RATE;
        } else {
            rc = GPID_OK;
        }
    }
    return rc;
}

static void core_forget_q(gpid_core_q_t *c)
{
    c->e_prev = 0;
    c->de_prev = 0;
    c->fault = false;
    c->fresh = false;
}

static void core_set_q(gpid_core_q_t *c, const gpid_config_q_t *cfg)
{
    c->gains = cfg->gains;
    c->out_min = cfg->out_min;
    c->out_max = cfg->out_max;
    c->dmax = cfg->dmax;
    core_forget_q(c);
}

static bool core_take_over_q(gpid_core_q_t *c, int32_t *y)
{
    bool ok = false;
    if (*y == GPID_Q_INVALID) {
        c->fault = true;
    } else {
        *y = clamp_q(*y, c->out_min, c->out_max);
        c->fresh = true;
        ok = true;
    }
    return ok;
}

static int32_t window_hi_q(int32_t ref, int32_t dmax, int32_t out_max)
{
    int32_t hi = gpid_sat32((int64_t)ref + dmax);
    return (hi > out_max) ? out_max : hi;
}

static int32_t window_lo_q(int32_t ref, int32_t dmax, int32_t out_min)
{
    int32_t lo = gpid_sat32((int64_t)ref - dmax);
    return (lo < out_min) ? out_min : lo;
}

/* ------------------------------------------------------------------ */
/* Positional                                                          */
/* ------------------------------------------------------------------ */

int32_t gpid_pos_q_init(gpid_pos_q_t *s, const gpid_config_q_t *cfg)
{
    int32_t rc = GPID_E_NULL;
    if ((s != NULL) && (cfg != NULL)) {
        rc = check_config_q(cfg);
        if (rc == GPID_OK) {
            core_set_q(&s->core, cfg);
            gpid_pos_q_reset(s);
        }
    }
    return rc;
}

void gpid_pos_q_reset(gpid_pos_q_t *s)
{
    if (s != NULL) {
        core_forget_q(&s->core);
        s->integral = 0;
        s->output = clamp_q(0, s->core.out_min, s->core.out_max);
    }
}

int32_t gpid_pos_q_set_gains(gpid_pos_q_t *s, const gpid_gains_q_t *g)
{
    int32_t rc = GPID_E_NULL;
    gpid_core_q_t *c;
    if ((s != NULL) && (g != NULL)) {
        rc = check_gains_q(g);
        if (rc == GPID_OK) {
            c = &s->core;
            /* keep P + I + D at the last sample */
            s->integral = gpid_sat32(((((int64_t)s->integral
                                        + gpid_mulq(c->gains.kp, c->e_prev))
                                       + gpid_mulq(c->gains.kd, c->de_prev))
                                      - gpid_mulq(g->kp, c->e_prev))
                                     - gpid_mulq(g->kd, c->de_prev));
            c->gains = *g;
        }
    }
    return rc;
}

void gpid_pos_q_track(gpid_pos_q_t *s, int32_t y)
{
    int32_t v = y;
    if (s != NULL) {
        if (core_take_over_q(&s->core, &v)) {
            s->output = v;
        }
    }
}

/* pos_law in Q2.29 (Y0(k-1) = s->output; stop as in governor_pid.c). */
static int32_t pos_law_q(gpid_pos_q_t *s, int32_t e, int32_t stop)
{
    gpid_core_q_t *c = &s->core;
    int32_t yp = s->output;
    int32_t e1;
    int32_t integ;
    int32_t de;
    int32_t p;
    int32_t d;
    int32_t ic;
    int32_t hi;
    int32_t lo;
    int32_t lim;
    int32_t m;
    int32_t u;
    int64_t u64;

    if (c->fault || c->fresh) {
        e1 = e;
        integ = gpid_sat32((int64_t)yp - gpid_mulq(c->gains.kp, e));
        c->fault = false;
        c->fresh = false;
    } else {
        e1 = c->e_prev;
        integ = s->integral;
    }
    de = gpid_sat32((int64_t)e - e1);
    p = gpid_mulq(c->gains.kp, e);
    d = gpid_mulq(c->gains.kd, de);
    ic = gpid_sat32((int64_t)integ + gpid_mulq(c->gains.ki, gpid_sat32((int64_t)e + e1)));
    if ((stop > 0) && (ic > integ)) {
        ic = integ;
    } else if ((stop < 0) && (ic < integ)) {
        ic = integ;
    } else {
        /* integrate freely */
    }
    u64 = ((int64_t)p + ic) + d;
    hi = window_hi_q(yp, c->dmax, c->out_max);
    lo = window_lo_q(yp, c->dmax, c->out_min);
    if (u64 > hi) {
        lim = gpid_sat32(((int64_t)hi - p) - d);
        m = (lim > integ) ? lim : integ;
        if (m < ic) {
            ic = m;
        }
        u = hi;
    } else if (u64 < lo) {
        lim = gpid_sat32(((int64_t)lo - p) - d);
        m = (lim < integ) ? lim : integ;
        if (m > ic) {
            ic = m;
        }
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
    int32_t u = 0;
    if (s != NULL) {
        if (e == GPID_Q_INVALID) {
            s->core.fault = true;
            u = s->output;
        } else {
            u = pos_law_q(s, e, 0);
        }
    }
    return u;
}

/* ------------------------------------------------------------------ */
/* Incremental                                                         */
/* ------------------------------------------------------------------ */

int32_t gpid_inc_q_init(gpid_inc_q_t *s, const gpid_config_q_t *cfg)
{
    int32_t rc = GPID_E_NULL;
    if ((s != NULL) && (cfg != NULL)) {
        rc = check_config_q(cfg);
        if (rc == GPID_OK) {
            core_set_q(&s->core, cfg);
            gpid_inc_q_reset(s);
        }
    }
    return rc;
}

void gpid_inc_q_reset(gpid_inc_q_t *s)
{
    if (s != NULL) {
        core_forget_q(&s->core);
        s->accumulator = clamp_q(0, s->core.out_min, s->core.out_max);
    }
}

int32_t gpid_inc_q_set_gains(gpid_inc_q_t *s, const gpid_gains_q_t *g)
{
    int32_t rc = GPID_E_NULL;
    if ((s != NULL) && (g != NULL)) {
        rc = check_gains_q(g);
        if (rc == GPID_OK) {
            s->core.gains = *g;
        }
    }
    return rc;
}

void gpid_inc_q_track(gpid_inc_q_t *s, int32_t y)
{
    int32_t v = y;
    if (s != NULL) {
        if (core_take_over_q(&s->core, &v)) {
            s->accumulator = v;
        }
    }
}

static int32_t inc_law_q(gpid_inc_q_t *s, int32_t e)
{
    gpid_core_q_t *c = &s->core;
    int32_t e1;
    int32_t de1;
    int32_t de;
    int32_t acc;
    int32_t hi;
    int32_t lo;
    int32_t nacc;
    int64_t dy64;
    int64_t target;

    if (c->fault || c->fresh) {
        e1 = e;
        de1 = 0;
        c->fault = false;
        c->fresh = false;
    } else {
        e1 = c->e_prev;
        de1 = c->de_prev;
    }
    de = gpid_sat32((int64_t)e - e1);
    dy64 = ((int64_t)gpid_mulq(c->gains.kp, de)
            + gpid_mulq(c->gains.ki, gpid_sat32((int64_t)e + e1)))
           + gpid_mulq(c->gains.kd, gpid_sat32((int64_t)de - de1));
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

int32_t gpid_inc_q_step(gpid_inc_q_t *s, int32_t e)
{
    int32_t dy = 0;
    if (s != NULL) {
        if (e == GPID_Q_INVALID) {
            s->core.fault = true;
        } else {
            dy = inc_law_q(s, e);
        }
    }
    return dy;
}

/* ------------------------------------------------------------------ */
/* Pseudo-incremental: the positional law on the command               */
/* ------------------------------------------------------------------ */

int32_t gpid_pse_q_init(gpid_pse_q_t *s, const gpid_config_q_t *cfg)
{
    int32_t rc = GPID_E_NULL;
    if ((s != NULL) && (cfg != NULL)) {
        rc = check_config_q(cfg);
        if ((rc == GPID_OK) && (cfg->follow_band < 1)) {
            rc = GPID_E_BAND;
        }
        if (rc == GPID_OK) {            /* nothing written before every check passed */
            core_set_q(&s->y0.core, cfg);
            s->follow_band = cfg->follow_band;
            gpid_pos_q_reset(&s->y0);
        }
    }
    return rc;
}

void gpid_pse_q_reset(gpid_pse_q_t *s)
{
    if (s != NULL) {
        gpid_pos_q_reset(&s->y0);
    }
}

int32_t gpid_pse_q_set_gains(gpid_pse_q_t *s, const gpid_gains_q_t *g)
{
    int32_t rc = GPID_E_NULL;
    if (s != NULL) {
        rc = gpid_pos_q_set_gains(&s->y0, g);
    }
    return rc;
}

void gpid_pse_q_track(gpid_pse_q_t *s, int32_t y)
{
    if (s != NULL) {
        gpid_pos_q_track(&s->y0, y);
    }
}

int32_t gpid_pse_q_step(gpid_pse_q_t *s, int32_t e, int32_t y)
{
    int32_t out = 0;
    int32_t yp;
    int32_t lag;
    int32_t stop = 0;

    if (s != NULL) {
        yp = s->y0.output;
        if (y == GPID_Q_INVALID) {
            s->y0.core.fault = true;
        } else if (e == GPID_Q_INVALID) {
            s->y0.core.fault = true;
            out = gpid_sat32((int64_t)yp - y);
        } else {
            lag = gpid_sat32((int64_t)yp - y);
            if (lag > s->follow_band) {
                stop = 1;
            } else if (lag < -s->follow_band) {
                stop = -1;
            } else {
                stop = 0;
            }
            out = gpid_sat32((int64_t)pos_law_q(&s->y0, e, stop) - y);
        }
    }
    return out;
}


int32_t gpid_sizeof_q(int32_t which)
{
    static const int32_t record_sizes_q[8] = {
        -1, -1, -1,
        (int32_t)sizeof(gpid_pos_q_t), (int32_t)sizeof(gpid_inc_q_t), (int32_t)sizeof(gpid_pse_q_t),
        (int32_t)sizeof(gpid_coef_q_t), (int32_t)sizeof(gpid_config_q_t),
    };
    int32_t n = -1;
    if ((which >= 3) && (which <= 6)) {
        n = record_sizes_q[which];
    } else if (which == 10) {
        n = record_sizes_q[7];
    } else {
        n = -1;
    }
    return n;
}
