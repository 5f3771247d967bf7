/* gfw_hal_freq.c -- mirrors governor_fw/hal/freq.py (frequency capture: counts -> pu).
 * Same operations in the same order as the Python (see the header). */
#include "gfw_hal_freq.h"

#include <math.h>
#include <stddef.h>

const char *gfw_fc_field_name(gfw_fc_field_t field)
{
    const char *name;
    if (field == GFW_FC_FIELD_CLOCK_HZ) {
        name = "clock_hz";
    } else if (field == GFW_FC_FIELD_RATED_HZ) {
        name = "rated_hz";
    } else if (field == GFW_FC_FIELD_MAX_PU) {
        name = "max_pu";
    } else {
        name = "";
    }
    return name;
}

/* freq.py: "must be a finite number > 0" */
static gfw_status_t check_positive(gfw_real_t v)
{
    gfw_status_t st;
    if (isfinite(v) == 0) {
        st = GFW_E_NOT_FINITE;
    } else if (!(v > GFW_R(0.0))) {
        st = GFW_E_RANGE;
    } else {
        st = GFW_OK;
    }
    return st;
}

gfw_status_t gfw_fc_init(gfw_fc_t *fc, const gfw_fc_cfg_t *cfg, gfw_fc_field_t *field)
{
    gfw_status_t st;
    gfw_fc_field_t bad = GFW_FC_FIELD_NONE;
    if ((fc == NULL) || (cfg == NULL)) {
        st = GFW_E_NULL;
    } else {
        st = check_positive(cfg->clock_hz);
        if (st != GFW_OK) {
            bad = GFW_FC_FIELD_CLOCK_HZ;
        } else {
            st = check_positive(cfg->rated_hz);
            if (st != GFW_OK) {
                bad = GFW_FC_FIELD_RATED_HZ;
            } else {
                st = check_positive(cfg->max_pu);
                if (st != GFW_OK) {
                    bad = GFW_FC_FIELD_MAX_PU;
                } else if (isfinite((cfg->clock_hz / cfg->rated_hz) / cfg->max_pu) == 0) {
                    st = GFW_E_RANGE;
                    bad = GFW_FC_FIELD_CLOCK_HZ;
                } else {
                    fc->num = cfg->clock_hz / cfg->rated_hz;
                    fc->min_count = GFW_CEIL(fc->num / cfg->max_pu);
                    fc->value = cfg->initial;
                    fc->valid = false;
                    fc->status = GFW_FC_NO_SIGNAL;
                    fc->count = 0U;
                }
            }
        }
    }
    if (field != NULL) {
        *field = bad;
    }
    return st;
}

gfw_fc_status_t gfw_fc_update(gfw_fc_t *fc, uint32_t count)
{
    gfw_fc_status_t st;
    fc->count = count;
    if (count == 0U) {
        st = GFW_FC_NO_SIGNAL;
        fc->valid = false;
    } else if ((gfw_real_t)count < fc->min_count) {
        /* exact, as the Python int compare: the count is an exact double, min_count an integer */
        st = GFW_FC_IMPLAUSIBLE;
        fc->valid = false;
    } else {
        fc->value = fc->num / (gfw_real_t)count;
        fc->valid = true;
        st = GFW_FC_OK;
    }
    fc->status = st;
    return st;
}
