/* gfw_signal.c -- the blocks of the error signal and the gate command (mirrors
 * governor_fw/control/signal.py): the same comparisons in the same order, so every output and
 * every state field is bit-identical with the Python, NaN included. */
#include "gfw_signal.h"

#include <math.h>
#include <stddef.h>

static void name_field(gfw_signal_field_t *field, gfw_signal_field_t f)
{
    if (field != NULL) {
        *field = f;
    }
}

/* ---- SignalHold ---------------------------------------------------------------------------- */

gfw_status_t gfw_hold_init(gfw_hold_t *s, const gfw_hold_config_t *cfg)
{
    gfw_status_t st = GFW_OK;
    if ((s == NULL) || (cfg == NULL)) {
        st = GFW_E_NULL;
    } else {
        s->value = cfg->initial;
        s->ok = false;
        s->lost = true;
        s->nan = false;
        s->miss = cfg->hold_ticks;
    }
    return st;
}

gfw_real_t gfw_hold_update(gfw_hold_t *s, const gfw_hold_config_t *cfg, gfw_real_t x, bool valid)
{
    if (valid && ((x - x) == GFW_R(0.0))) {      /* finite */
        s->value = x;
        s->ok = true;
        s->lost = false;
        s->nan = false;
        s->miss = 0U;
    } else {
        s->ok = false;
        s->nan = valid;                   /* flagged valid but not finite */
        if (s->miss < cfg->hold_ticks) {
            s->miss += 1U;
            s->lost = false;
        } else {
            s->lost = true;
        }
    }
    return s->value;
}

/* ---- the dead bands ------------------------------------------------------------------------ */

gfw_status_t gfw_dead_band_check(const gfw_dead_band_config_t *cfg, gfw_signal_field_t *field)
{
    gfw_status_t st = GFW_OK;
    gfw_signal_field_t f = GFW_SIGNAL_FIELD_NONE;
    if (cfg == NULL) {
        st = GFW_E_NULL;
    } else if (isfinite(cfg->width) == 0) {
        st = GFW_E_NOT_FINITE;
        f = GFW_SIGNAL_FIELD_WIDTH;
    } else if (cfg->width < GFW_R(0.0)) {
        st = GFW_E_RANGE;
        f = GFW_SIGNAL_FIELD_WIDTH;
    } else {
        /* accepted */
    }
    name_field(field, f);
    return st;
}

gfw_real_t gfw_frequency_dead_band(const gfw_dead_band_config_t *cfg, gfw_real_t setpoint, gfw_real_t measured)
{
    gfw_real_t d = measured - setpoint;
    gfw_real_t out = measured;
    if ((-cfg->width <= d) && (d <= cfg->width)) {
        out = setpoint;
    }
    return out;
}

gfw_real_t gfw_artificial_dead_band(const gfw_dead_band_config_t *cfg, gfw_real_t freq_error)
{
    gfw_real_t w = cfg->width;
    gfw_real_t out;
    if (freq_error > w) {
        out = freq_error - w;
    } else if (freq_error < -w) {
        out = freq_error + w;
    } else if (freq_error != freq_error) {
        out = freq_error;                 /* NaN passes through; the caller flags it */
    } else {
        out = GFW_R(0.0);
    }
    return out;
}

/* ---- Limiter ------------------------------------------------------------------------------- */

gfw_status_t gfw_limiter_init(gfw_limiter_t *s, const gfw_limiter_config_t *cfg,
                              gfw_signal_field_t *field)
{
    gfw_status_t st = GFW_OK;
    gfw_signal_field_t f = GFW_SIGNAL_FIELD_NONE;
    if ((s == NULL) || (cfg == NULL)) {
        st = GFW_E_NULL;
    } else if ((isfinite(cfg->lo) == 0) || (isfinite(cfg->hi) == 0)) {
        st = GFW_E_NOT_FINITE;
        f = GFW_SIGNAL_FIELD_BOUNDS;
    } else if (cfg->lo > cfg->hi) {
        st = GFW_E_CONFLICT;
        f = GFW_SIGNAL_FIELD_BOUNDS;
    } else {
        s->active = false;
        s->fault = false;
        s->last = cfg->lo;
    }
    name_field(field, f);
    return st;
}

gfw_real_t gfw_limiter_apply(gfw_limiter_t *s, const gfw_limiter_config_t *cfg, gfw_real_t x)
{
    gfw_real_t out;
    if (x != x) {
        s->fault = true;
        s->active = false;
        out = s->last;
    } else {
        s->fault = false;
        if (x > cfg->hi) {
            x = cfg->hi;
            s->active = true;
        } else if (x < cfg->lo) {
            x = cfg->lo;
            s->active = true;
        } else {
            s->active = false;
        }
        s->last = x;
        out = x;
    }
    return out;
}

/* ---- RateLimiter --------------------------------------------------------------------------- */

static gfw_status_t ramp_check(gfw_real_t rate_up, gfw_real_t rate_down, gfw_real_t period, gfw_real_t initial,
                               gfw_signal_field_t *f)
{
    gfw_status_t st = GFW_OK;
    if ((isfinite(period) == 0) || (period <= GFW_R(0.0))) {
        st = (isfinite(period) == 0) ? GFW_E_NOT_FINITE : GFW_E_RANGE;
        *f = GFW_SIGNAL_FIELD_PERIOD;
    } else if ((rate_up != rate_up) || (rate_up <= GFW_R(0.0))) {
        st = GFW_E_RANGE;
        *f = GFW_SIGNAL_FIELD_RATE_UP;
    } else if ((rate_down != rate_down) || (rate_down <= GFW_R(0.0))) {
        st = GFW_E_RANGE;
        *f = GFW_SIGNAL_FIELD_RATE_DOWN;
    } else if (isfinite(initial) == 0) {
        st = GFW_E_NOT_FINITE;
        *f = GFW_SIGNAL_FIELD_INITIAL;
    } else {
        *f = GFW_SIGNAL_FIELD_NONE;
    }
    return st;
}

static void ramp_start(gfw_ramp_t *s, gfw_real_t rate_up, gfw_real_t rate_down, gfw_real_t period,
                       gfw_real_t initial)
{
    s->up = rate_up * period;
    s->down = rate_down * period;
    s->value = initial;
#if defined(GFW_FLOAT32)
    s->lost = GFW_R(0.0);
#endif
}

gfw_status_t gfw_ramp_init(gfw_ramp_t *s, const gfw_ramp_config_t *cfg, gfw_signal_field_t *field)
{
    gfw_status_t st;
    gfw_signal_field_t f = GFW_SIGNAL_FIELD_NONE;
    if ((s == NULL) || (cfg == NULL)) {
        st = GFW_E_NULL;
    } else {
        st = ramp_check(cfg->rate_up, cfg->rate_down, cfg->period, cfg->initial, &f);
        if (st == GFW_OK) {
            ramp_start(s, cfg->rate_up, cfg->rate_down, cfg->period, cfg->initial);
        }
    }
    name_field(field, f);
    return st;
}

void gfw_ramp_reset(gfw_ramp_t *s, gfw_real_t value)
{
    if ((value - value) == GFW_R(0.0)) {         /* finite */
        s->value = value;
#if defined(GFW_FLOAT32)
        s->lost = GFW_R(0.0);
#endif
    }
}

gfw_real_t gfw_ramp_step(gfw_ramp_t *s, gfw_real_t target)
{
    gfw_real_t v = s->value;
    if ((target - target) == GFW_R(0.0)) {       /* a NaN or +-inf target holds */
        gfw_real_t d = target - v;
#if defined(GFW_FLOAT32)
        gfw_real_t lost = GFW_R(0.0);
        if (d > s->up) {
            v = gfw_sum_compensated(v, s->up + s->lost, &lost);
        } else if (d < -s->down) {
            v = gfw_sum_compensated(v, s->lost - s->down, &lost);
        } else {
            v = target;
        }
        s->lost = lost;
#else
        if (d > s->up) {
            v += s->up;
        } else if (d < -s->down) {
            v -= s->down;
        } else {
            v = target;
        }
#endif
        s->value = v;
    }
    return v;
}

/* ---- OpeningLimit -------------------------------------------------------------------------- */

gfw_status_t gfw_opening_limit_init(gfw_opening_limit_t *s, const gfw_opening_limit_config_t *cfg,
                                    gfw_signal_field_t *field)
{
    gfw_status_t st;
    gfw_signal_field_t f = GFW_SIGNAL_FIELD_NONE;
    if ((s == NULL) || (cfg == NULL)) {
        st = GFW_E_NULL;
    } else if (!((GFW_R(0.0) <= cfg->limit) && (cfg->limit <= GFW_R(1.0)))) {
        st = GFW_E_RANGE;
        f = GFW_SIGNAL_FIELD_LIMIT;
    } else {
        st = ramp_check(cfg->rate, cfg->rate, cfg->period, cfg->limit, &f);
        if (st == GFW_OK) {
            ramp_start(&s->ramp, cfg->rate, cfg->rate, cfg->period, cfg->limit);
            s->active = false;
            s->fault = false;
        }
    }
    name_field(field, f);
    return st;
}

void gfw_opening_limit_reset(gfw_opening_limit_t *s, gfw_real_t limit)
{
    gfw_ramp_reset(&s->ramp, limit);
}

gfw_real_t gfw_opening_limit_step(gfw_opening_limit_t *s, gfw_real_t target)
{
    if (target > GFW_R(1.0)) {
        target = GFW_R(1.0);
    } else if (target < GFW_R(0.0)) {
        target = GFW_R(0.0);
    } else {
        /* inside [0, 1] (or NaN: the ramp holds) */
    }
    return gfw_ramp_step(&s->ramp, target);
}

gfw_real_t gfw_opening_limit_apply(gfw_opening_limit_t *s, gfw_real_t y)
{
    gfw_real_t lim = s->ramp.value;
    gfw_real_t out = y;
    s->fault = y != y;
    if (y > lim) {
        s->active = true;
        out = lim;
    } else {
        s->active = false;
    }
    return out;
}
