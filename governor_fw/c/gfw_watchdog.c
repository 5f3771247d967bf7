/* gfw_watchdog.c -- mirrors governor_fw/kernel/watchdog.py (the counting and the latched trip;
 * the thread became gfw_wdt_timer_tick, the interrupt request a return value). */
#include "gfw_watchdog.h"

#include <math.h>
#include <stddef.h>

/* Python min(a, b): b only when b < a */
static gfw_real_t py_min(gfw_real_t a, gfw_real_t b)
{
    return (b < a) ? b : a;
}

const char *gfw_wdt_field_name(gfw_wdt_field_t field)
{
    const char *name;
    if (field == GFW_WDT_FIELD_TIMEOUT) {
        name = "timeout";
    } else {
        name = "";
    }
    return name;
}

gfw_status_t gfw_wdt_init(gfw_wdt_t *w, const gfw_wdt_cfg_t *cfg, gfw_wdt_field_t *field)
{
    gfw_status_t st;
    gfw_wdt_field_t bad = GFW_WDT_FIELD_NONE;
    if ((w == NULL) || (cfg == NULL)) {
        st = GFW_E_NULL;
    } else if (isfinite(cfg->timeout) == 0) {
        st = GFW_E_NOT_FINITE;
        bad = GFW_WDT_FIELD_TIMEOUT;
    } else if (!(cfg->timeout > GFW_R(0.0))) {
        st = GFW_E_RANGE;
        bad = GFW_WDT_FIELD_TIMEOUT;
    } else {
        st = GFW_OK;
        w->timeout = cfg->timeout;
        w->poll = w->timeout / GFW_R(4.0);
        w->timer = false;
        w->tripped = false;
        w->trips = 0U;
        w->last_gap = GFW_R(0.0);
        w->last_kick = GFW_R(0.0);
        w->armed = false;
        w->in_task = false;
        w->counted = GFW_R(0.0);
        w->last_wake = GFW_R(0.0);
    }
    if (field != NULL) {
        *field = bad;
    }
    return st;
}

void gfw_wdt_start(gfw_wdt_t *w, gfw_real_t now, bool timer)
{
    w->last_kick = now;
    w->armed = true;
    if (timer) {
        w->timer = true;
    }
}

void gfw_wdt_stop(gfw_wdt_t *w)
{
    w->armed = false;
    w->timer = false;
}

void gfw_wdt_begin(gfw_wdt_t *w, gfw_real_t now)
{
    w->last_kick = now;
    w->counted = GFW_R(0.0);
    w->last_wake = now;
    w->in_task = true;
}

/* watchdog.py _trip: true when this call tripped it (the interrupt to raise) */
static bool trip(gfw_wdt_t *w)
{
    bool fired = false;
    if (!w->tripped) {
        w->tripped = true;
        w->trips += 1U;
        fired = true;
    }
    return fired;
}

bool gfw_wdt_kick(gfw_wdt_t *w, gfw_real_t now, bool *irq)
{
    bool fired = false;
    w->in_task = false;
    if (w->timer) {
        /* counted time + the part since the timer's last tick */
        w->last_gap = w->counted + py_min(now - w->last_wake, w->poll);
    } else {
        w->last_gap = now - w->last_kick;
    }
    w->last_kick = now;
    if (w->armed && (w->last_gap > w->timeout)) {
        fired = trip(w);
    }
    if (irq != NULL) {
        *irq = fired;
    }
    return w->tripped;
}

void gfw_wdt_reset(gfw_wdt_t *w, gfw_real_t now)
{
    w->tripped = false;
    w->last_gap = GFW_R(0.0);
    w->last_kick = now;
}

bool gfw_wdt_timer_tick(gfw_wdt_t *w, gfw_real_t now)
{
    bool fired = false;
    bool over;
    if (w->in_task) {
        w->counted += py_min(now - w->last_wake, w->poll);   /* a halted core: not counted */
    }
    w->last_wake = now;
    over = w->in_task && (w->counted > w->timeout);
    if (w->armed && over && (!w->tripped)) {
        fired = trip(w);
    }
    return fired;
}
