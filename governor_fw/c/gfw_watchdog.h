/* gfw_watchdog.h -- mirrors governor_fw/kernel/watchdog.py: the task watchdog's counting and trip
 * logic (the kick of the hardware watchdog and the timer that drives it are the HAL's).
 *
 * The control task opens its supervised section with gfw_wdt_begin() and closes it with
 * gfw_wdt_kick(). A section longer than the timeout trips the watchdog; the trip is latched until
 * gfw_wdt_reset(). Two ways to measure a section, as in the Python:
 *   - without a timer (start with timer = false): the wall-clock gap from begin to kick;
 *   - with a timer (timer = true): a periodic timer calls gfw_wdt_timer_tick() every timeout / 4 s
 *     (the Python's watchdog thread; an MCU's timer interrupt); each tick counts the supervised time
 *     since the previous one, at most one poll period (a halted core - debug freeze - or a stopped
 *     process is not counted), and trips a task that hangs; kick adds the part since the last tick.
 * Time is the HAL's monotonic wall clock in seconds, passed in as `now` (the C knows no clock).
 * When a call returns true in *irq (kick) or as its value (timer_tick), the watchdog has just
 * tripped: the caller raises the watchdog interrupt once (the Python's pic.request(IRQ_WATCHDOG,
 * trips)), whose handler forces the safe state.
 * The configuration record is read by init only; a refused init names the field and writes nothing.
 */
#ifndef GFW_WATCHDOG_H
#define GFW_WATCHDOG_H

#include "gfw_types.h"

typedef enum {
    GFW_WDT_FIELD_NONE = 0,
    GFW_WDT_FIELD_TIMEOUT = 1
} gfw_wdt_field_t;

/* Name of a field ("timeout"; "" for NONE or an unknown value). */
const char *gfw_wdt_field_name(gfw_wdt_field_t field);

typedef struct {
    gfw_real_t timeout;    /* s, finite, > 0 (the settings' watchdog_timeout) */
} gfw_wdt_cfg_t;

typedef struct {
    gfw_real_t timeout;    /* s, fixed at init */
    gfw_real_t poll;       /* timer period, timeout / 4 s, fixed at init */
    bool timer;        /* a periodic timer drives gfw_wdt_timer_tick (the Python's thread) */
    bool tripped;      /* latched until reset */
    uint32_t trips;    /* trips since init */
    gfw_real_t last_gap;   /* s, the last section measured by kick */
    gfw_real_t last_kick;  /* wall s of the last begin / kick / reset / start */
    bool armed;
    bool in_task;      /* inside a supervised section */
    gfw_real_t counted;    /* s of supervised time counted by the timer ticks */
    gfw_real_t last_wake;  /* wall s of the last timer tick (or begin) */
} gfw_wdt_t;

/* Configure: GFW_OK; GFW_E_NULL; GFW_E_NOT_FINITE or GFW_E_RANGE with *field = TIMEOUT (the Python
 * "watchdog timeout: must be a finite number > 0 s"), *w untouched. `field` may be NULL. Boot time.
 * After init: not armed, no timer, not tripped, all times 0. */
gfw_status_t gfw_wdt_init(gfw_wdt_t *w, const gfw_wdt_cfg_t *cfg, gfw_wdt_field_t *field);

/* Arm (watchdog.py start): at wall time now; with `timer`, the caller starts the periodic timer
 * that calls gfw_wdt_timer_tick (a started timer stays until gfw_wdt_stop). Boot, before the loop. */
void gfw_wdt_start(gfw_wdt_t *w, gfw_real_t now, bool timer);

/* Disarm and forget the timer (the caller stops it). Shutdown. */
void gfw_wdt_stop(gfw_wdt_t *w);

/* Open a supervised section at wall time now (start of the control task / the background). */
void gfw_wdt_begin(gfw_wdt_t *w, gfw_real_t now);

/* Close the section at wall time now; trips when it overran the timeout (armed only). Returns
 * true when the watchdog is (now or already) tripped; *irq (may be NULL) is set true only when
 * this call tripped it. */
bool gfw_wdt_kick(gfw_wdt_t *w, gfw_real_t now, bool *irq);

/* Clear the latched trip (operator reset) at wall time now. */
void gfw_wdt_reset(gfw_wdt_t *w, gfw_real_t now);

/* One wake-up of the watchdog's periodic timer at wall time now (timer ISR context). Returns true
 * when this tick tripped the watchdog (a hung task). */
bool gfw_wdt_timer_tick(gfw_wdt_t *w, gfw_real_t now);

#endif /* GFW_WATCHDOG_H */
