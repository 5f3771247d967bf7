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

double gfw_hold_update(gfw_hold_t *s, const gfw_hold_config_t *cfg, double x, bool valid)
{
    if (valid && ((x - x) == 0.0)) {      /* finite */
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
    } else if (cfg->width < 0.0) {
        st = GFW_E_RANGE;
        f = GFW_SIGNAL_FIELD_WIDTH;
    } else {
        /* accepted */
    }
    name_field(field, f);
    return st;
}

double gfw_frequency_dead_band(const gfw_dead_band_config_t *cfg, double setpoint, double measured)
{
    double d = measured - setpoint;
    double out = measured;
    if ((-cfg->width <= d) && (d <= cfg->width)) {
        out = setpoint;
    }
    return out;
}

double gfw_artificial_dead_band(const gfw_dead_band_config_t *cfg, double freq_error)
{
    double w = cfg->width;
    double out;
    if (freq_error > w) {
        out = freq_error - w;
    } else if (freq_error < -w) {
        out = freq_error + w;
    } else if (freq_error != freq_error) {
        out = freq_error;                 /* NaN passes through; the caller flags it */
    } else {
        out = 0.0;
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

double gfw_limiter_apply(gfw_limiter_t *s, const gfw_limiter_config_t *cfg, double x)
{
    double out;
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

static gfw_status_t ramp_check(double rate_up, double rate_down, double period, double initial,
                               gfw_signal_field_t *f)
{
    gfw_status_t st = GFW_OK;
    if ((isfinite(period) == 0) || (period <= 0.0)) {
        st = (isfinite(period) == 0) ? GFW_E_NOT_FINITE : GFW_E_RANGE;
        *f = GFW_SIGNAL_FIELD_PERIOD;
    } else if ((rate_up != rate_up) || (rate_up <= 0.0)) {
        st = GFW_E_RANGE;
        *f = GFW_SIGNAL_FIELD_RATE_UP;
    } else if ((rate_down != rate_down) || (rate_down <= 0.0)) {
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

static void ramp_start(gfw_ramp_t *s, double rate_up, double rate_down, double period,
                       double initial)
{
    s->up = rate_up * period;
    s->down = rate_down * period;
    s->value = initial;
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

void gfw_ramp_reset(gfw_ramp_t *s, double value)
{
    if ((value - value) == 0.0) {         /* finite */
        s->value = value;
    }
}

double gfw_ramp_step(gfw_ramp_t *s, double target)
{
    double v = s->value;
    if ((target - target) == 0.0) {       /* a NaN or +-inf target holds */
        double d = target - v;
        if (d > s->up) {
            v += s->up;
        } else if (d < -s->down) {
            v -= s->down;
        } else {
            v = target;
        }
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
    } else if (!((0.0 <= cfg->limit) && (cfg->limit <= 1.0))) {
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

void gfw_opening_limit_reset(gfw_opening_limit_t *s, double limit)
{
    gfw_ramp_reset(&s->ramp, limit);
}

double gfw_opening_limit_step(gfw_opening_limit_t *s, double target)
{
    if (target > 1.0) {
        target = 1.0;
    } else if (target < 0.0) {
        target = 0.0;
    } else {
        /* inside [0, 1] (or NaN: the ramp holds) */
    }
    return gfw_ramp_step(&s->ramp, target);
}

double gfw_opening_limit_apply(gfw_opening_limit_t *s, double y)
{
    double lim = s->ramp.value;
    double out = y;
    s->fault = y != y;
    if (y > lim) {
        s->active = true;
        out = lim;
    } else {
        s->active = false;
    }
    return out;
}
