/* gfw_hal_analog.c -- mirrors governor_fw/hal/analog.py (A/D, D/A: counts <-> pu, NAMUR NE 43).
 * Same operations in the same order as the Python (see the header). */
#include "gfw_hal_analog.h"

#include <math.h>
#include <stddef.h>

/* GFW_ADC_FULL_SCALE + 1, the first count above the converter's range, as a double */
static const gfw_real_t ADC_COUNTS = (gfw_real_t)GFW_ADC_FULL_SCALE + GFW_R(1.0);

/* (int32_t)(x + 0.5) of the Python's int(x + 0.5), for 0 <= x < 2^31 */
static int32_t round_half_up(gfw_real_t x)
{
    gfw_real_t r = x + GFW_R(0.5);
    return (int32_t)r;
}

#define COUNTS_PER_MA ((gfw_real_t)GFW_ADC_FULL_SCALE / GFW_MA_FULL_SCALE)   /* 65535 / 24.0 */
#define MA_PER_COUNT  (GFW_MA_FULL_SCALE / (gfw_real_t)GFW_ADC_FULL_SCALE)   /* 24.0 / 65535 */

const char *gfw_hal_analog_field_name(gfw_hal_analog_field_t field)
{
    const char *name;
    if (field == GFW_HAL_ANALOG_FIELD_SPAN) {
        name = "span";
    } else {
        name = "";
    }
    return name;
}

int32_t gfw_ma_to_count(gfw_real_t ma)
{
    const gfw_real_t c = GFW_FLOOR((ma * COUNTS_PER_MA) + GFW_R(0.5));
    int32_t out;
    if (c < GFW_R(0.0)) {
        out = 0;
    } else if (c > (gfw_real_t)GFW_ADC_FULL_SCALE) {
        out = GFW_ADC_FULL_SCALE;
    } else if (c == c) {
        out = (int32_t)c;
    } else {
        out = 0;    /* NaN */
    }
    return out;
}

gfw_real_t gfw_count_to_ma(int32_t count)
{
    return (gfw_real_t)count * MA_PER_COUNT;
}

/* The status of an init (analog.py _check_span for the span lo..hi): GFW_E_NULL unless
 * `pointers_ok`, else GFW_OK when the drivers can scale the span; *field (may be NULL) names the
 * span when it is refused. */
static gfw_status_t init_status(bool pointers_ok, gfw_real_t lo, gfw_real_t hi,
                                gfw_hal_analog_field_t *field)
{
    gfw_status_t st;
    gfw_hal_analog_field_t bad = GFW_HAL_ANALOG_FIELD_SPAN;
    if (!pointers_ok) {
        st = GFW_E_NULL;
        bad = GFW_HAL_ANALOG_FIELD_NONE;
    } else if ((isfinite(lo) == 0) || (isfinite(hi) == 0)) {
        st = GFW_E_NOT_FINITE;
    } else if (hi == lo) {
        st = GFW_E_CONFLICT;
    } else if ((isfinite(hi - lo) == 0) || (isfinite((GFW_R(16.0) * COUNTS_PER_MA) / (hi - lo)) == 0)) {
        st = GFW_E_RANGE;
    } else {
        st = GFW_OK;
        bad = GFW_HAL_ANALOG_FIELD_NONE;
    }
    if (field != NULL) {
        *field = bad;
    }
    return st;
}

gfw_status_t gfw_ai_init(gfw_ai_t *ai, const gfw_ai_cfg_t *cfg, gfw_hal_analog_field_t *field)
{
    const bool ok = (ai != NULL) && (cfg != NULL);
    const gfw_status_t st = init_status(ok, ok ? cfg->lo_pu : GFW_R(0.0), ok ? cfg->hi_pu : GFW_R(0.0), field);
    if (st == GFW_OK) {
        ai->lo_pu = cfg->lo_pu;
        ai->hi_pu = cfg->hi_pu;
        ai->value = cfg->initial;
        ai->valid = false;
        ai->status = GFW_AI_OPEN;
        ai->count = 0;
        ai->open_max = gfw_ma_to_count(GFW_R(3.6));
        ai->warn_lo = gfw_ma_to_count(GFW_R(3.8));
        ai->c4 = GFW_R(4.0) * COUNTS_PER_MA;
        ai->c20 = GFW_R(20.0) * COUNTS_PER_MA;
        ai->warn_hi = gfw_ma_to_count(GFW_R(20.5));
        ai->short_min = gfw_ma_to_count(GFW_R(21.0));
        ai->pu_per_count = (ai->hi_pu - ai->lo_pu) / (ai->c20 - ai->c4);
    }
    return st;
}

gfw_ai_status_t gfw_ai_update(gfw_ai_t *ai, int32_t count)
{
    gfw_ai_status_t st;
    ai->count = count;
    if (count <= ai->open_max) {
        st = GFW_AI_OPEN;
        ai->valid = false;
    } else if (count >= ai->short_min) {
        st = GFW_AI_OVERRANGE;
        ai->valid = false;
    } else {
        gfw_real_t c = (gfw_real_t)count;
        if ((count < ai->warn_lo) || (count > ai->warn_hi)) {
            st = GFW_AI_WARNING;
        } else {
            st = GFW_AI_OK;
        }
        if (c < ai->c4) {
            c = ai->c4;
        } else if (c > ai->c20) {
            c = ai->c20;
        } else {
            /* inside the span: as measured */
        }
        ai->value = ai->lo_pu + ((c - ai->c4) * ai->pu_per_count);
        ai->valid = true;
    }
    ai->status = st;
    return st;
}

gfw_status_t gfw_ao_init(gfw_ao_t *ao, const gfw_ao_cfg_t *cfg, gfw_hal_analog_field_t *field)
{
    const bool ok = (ao != NULL) && (cfg != NULL);
    const gfw_status_t st = init_status(ok, ok ? cfg->lo_pu : GFW_R(0.0), ok ? cfg->hi_pu : GFW_R(0.0), field);
    if (st == GFW_OK) {
        ao->lo_pu = cfg->lo_pu;
        ao->hi_pu = cfg->hi_pu;
        ao->c4 = GFW_R(4.0) * COUNTS_PER_MA;
        ao->counts_per_pu = (GFW_R(16.0) * COUNTS_PER_MA) / (ao->hi_pu - ao->lo_pu);
        /* Python min(lo, hi) / max(lo, hi): the first argument unless the second is beyond it */
        ao->min_pu = (ao->hi_pu < ao->lo_pu) ? ao->hi_pu : ao->lo_pu;
        ao->max_pu = (ao->hi_pu > ao->lo_pu) ? ao->hi_pu : ao->lo_pu;
        ao->count = round_half_up(ao->c4);    /* 4 mA */
    }
    return st;
}

int32_t gfw_ao_write(gfw_ao_t *ao, gfw_real_t value_pu)
{
    gfw_real_t v = value_pu;
    if ((v != v) || (v == (gfw_real_t)INFINITY) || (v == -(gfw_real_t)INFINITY)) {
        /* a non-finite command holds the last count */
    } else {
        gfw_real_t c;
        if (v < ao->min_pu) {
            v = ao->min_pu;
        } else if (v > ao->max_pu) {
            v = ao->max_pu;
        } else {
            /* inside the span */
        }
        c = (ao->c4 + ((v - ao->lo_pu) * ao->counts_per_pu)) + GFW_R(0.5);
        /* int() truncates toward zero; the clamped command keeps c within about -1..65536 */
        if (c <= -GFW_R(1.0)) {
            ao->count = 0;
        } else if (c >= ADC_COUNTS) {
            ao->count = GFW_ADC_FULL_SCALE;
        } else {
            const int32_t ci = (int32_t)c;
            ao->count = (ci < 0) ? 0 : ((ci > GFW_ADC_FULL_SCALE) ? GFW_ADC_FULL_SCALE : ci);
        }
    }
    return ao->count;
}

gfw_real_t gfw_ao_to_pu(const gfw_ao_t *ao, int32_t count)
{
    return ao->lo_pu + (((gfw_real_t)count - ao->c4) / ao->counts_per_pu);
}
