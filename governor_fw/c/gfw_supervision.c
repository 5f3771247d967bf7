/* gfw_supervision.c -- mirrors governor_fw/supervision.py (faults, trips, resets, the watchdog
 * ISR, the firmware events). Statement for statement the Python's; see the header for what became
 * arguments. */
#include "gfw_supervision.h"

#include <math.h>
#include <stddef.h>

#include "gfw_faults.h"
#include "gfw_inputs.h"

const char *gfw_sup_field_name(gfw_sup_field_t field)
{
    const char *name;
    switch (field) {
    case GFW_SUP_FIELD_PERIOD:
        name = "period";
        break;
    case GFW_SUP_FIELD_INPUT_MISS_TIME:
        name = "input_miss_time";
        break;
    default:
        name = "";
        break;
    }
    return name;
}

static bool positive_finite(gfw_real_t v)
{
    return isfinite(v) && (v > GFW_R(0.0));
}

uint32_t gfw_sup_input_miss_ticks(gfw_real_t miss_time, gfw_real_t period)
{
    uint32_t n = 0U;
    if (positive_finite(miss_time) && positive_finite(period)) {
        const gfw_real_t ticks = GFW_CEIL((miss_time / period) - GFW_R(1e-9));
        if (!(ticks <= GFW_R(4294967295.0))) {
            n = 0U;                      /* beyond 32 bits (or inf): refused by init */
        } else if (ticks < GFW_R(1.0)) {
            n = 1U;
        } else {
            n = (uint32_t)ticks;
        }
    }
    return n;
}

gfw_status_t gfw_sup_init(gfw_sup_t *s, const gfw_sup_cfg_t *cfg, gfw_sup_field_t *field)
{
    gfw_status_t st = GFW_OK;
    gfw_sup_field_t bad = GFW_SUP_FIELD_NONE;
    if ((s == NULL) || (cfg == NULL)) {
        st = GFW_E_NULL;
    } else if (!positive_finite(cfg->period)) {
        st = isfinite(cfg->period) ? GFW_E_RANGE : GFW_E_NOT_FINITE;
        bad = GFW_SUP_FIELD_PERIOD;
    } else if (!positive_finite(cfg->input_miss_time)) {
        st = isfinite(cfg->input_miss_time) ? GFW_E_RANGE : GFW_E_NOT_FINITE;
        bad = GFW_SUP_FIELD_INPUT_MISS_TIME;
    } else {
        const uint32_t ticks = gfw_sup_input_miss_ticks(cfg->input_miss_time, cfg->period);
        if (ticks == 0U) {
            st = GFW_E_RANGE;            /* more ticks than 32 bits count (the Python has no limit) */
            bad = GFW_SUP_FIELD_INPUT_MISS_TIME;
        } else {
            s->input_miss_ticks = ticks;
            s->latched = 0U;
            s->events = 0U;
            s->miss_run = 0U;
            s->seen_unknown_id = 0U;
            s->seen_rx_errors = 0U;
            s->seen_tx_errors = 0U;
            s->seen_overruns = 0U;
            s->seen_stopped = 0U;
            s->seen_conflicts = 0U;
            s->reset_prev = false;
            s->fault_reset_seen = false;
            s->watchdog_event = false;
            s->plant_lost_prev = false;
            s->plant_silent = false;
        }
    }
    if (field != NULL) {
        *field = bad;
    }
    return st;
}

uint32_t gfw_sup_input_set(gfw_sup_t *s, uint8_t present, uint32_t fault)
{
    uint32_t f = fault;
    if (s != NULL) {
        if (present != GFW_PDO_ALL) {
            s->events = GFW_SUP_EV_INPUT_INCOMPLETE;
            if (s->miss_run < 0xFFFFFFFFU) {
                s->miss_run++;
            }
        } else {
            s->events = 0U;
            s->miss_run = 0U;
        }
        if (s->miss_run < s->input_miss_ticks) {
            f &= ~GFW_F_INPUT_MISSING;
        }
    }
    return f;
}

static uint32_t enter(const gfw_hal_t *hal)
{
    uint32_t state = 0U;
    if ((hal != NULL) && (hal->critical_enter != NULL)) {
        state = hal->critical_enter(hal->ctx);
    }
    return state;
}

static void leave(const gfw_hal_t *hal, uint32_t state)
{
    if ((hal != NULL) && (hal->critical_exit != NULL)) {
        hal->critical_exit(hal->ctx, state);
    }
}

void gfw_sup_trip(gfw_sup_t *s, uint32_t cause, gfw_out_t *out, const gfw_hal_t *hal)
{
    if ((s != NULL) && (out != NULL)) {
        const uint32_t state = enter(hal);
        s->latched |= cause | GFW_F_ESD_LATCHED;
        (void)gfw_do_trip(&out->dout);
        leave(hal, state);
    }
}

uint32_t gfw_sup_supervise(gfw_sup_t *s, const gfw_sup_in_t *in, gfw_out_t *out, const gfw_hal_t *hal)
{
    uint32_t fault = 0U;
    if ((s != NULL) && (in != NULL) && (out != NULL)) {
        bool stopped;
        if (in->hw.rx_unknown != s->seen_unknown_id) {
            s->seen_unknown_id = in->hw.rx_unknown;
            fault |= GFW_F_FRAME_UNKNOWN_ID;
        }
        if (in->hw.rx_errors != s->seen_rx_errors) {
            s->seen_rx_errors = in->hw.rx_errors;
            fault |= GFW_F_CAN_RX_ERROR;
        }
        if (in->hw.tx_errors != s->seen_tx_errors) {
            s->seen_tx_errors = in->hw.tx_errors;
            fault |= GFW_F_CAN_TX_ERROR;
        }
        if (in->hw.overruns != s->seen_overruns) {
            s->seen_overruns = in->hw.overruns;
            fault |= GFW_F_OVERRUN;
        }
        if (in->heartbeat_expired) {
            fault |= GFW_F_HEARTBEAT_LOST;
        }
        if (in->hw.rx_conflict != s->seen_conflicts) {
            /* a frame with our own identifier that we did not send: a second SYNC / RPDO producer
             * on the bus; the plant may follow it, so the unit is shut down */
            s->seen_conflicts = in->hw.rx_conflict;
            fault |= GFW_F_BUS_CONFLICT;
            if ((s->latched & GFW_F_BUS_CONFLICT) == 0U) {
                gfw_sup_trip(s, GFW_F_BUS_CONFLICT, out, hal);
            }
        }
        stopped = (in->n_stopped != s->seen_stopped);   /* a "stopped" heartbeat since the last tick */
        s->seen_stopped = in->n_stopped;
        if ((in->plant_expired || in->peer_stopped || stopped) && ((s->latched & GFW_F_PLANT_LOST) == 0U)) {
            gfw_sup_trip(s, GFW_F_PLANT_LOST, out, hal);
        }
        if ((in->store_faults & GFW_SUP_PARAMS_FAULT_BITS) != 0U) {
            fault |= GFW_F_PARAMS_FAULT;
        }
    }
    return fault;
}

/* Supervision.try_reset: clear each latched cause that is gone */
static void try_reset(gfw_sup_t *s, bool plant_expired, bool peer_stopped, uint32_t rx_conflict, gfw_out_t *out,
                      gfw_wdt_t *wdt, gfw_real_t now, const gfw_hal_t *hal)
{
    const uint32_t state = enter(hal);
    if (((s->latched & GFW_F_PLANT_LOST) != 0U) && (!plant_expired) && (!peer_stopped)) {
        s->latched &= ~GFW_F_PLANT_LOST;
    }
    if ((s->latched & GFW_F_WATCHDOG) != 0U) {
        gfw_wdt_reset(wdt, now);
        s->latched &= ~GFW_F_WATCHDOG;
    }
    if (((s->latched & GFW_F_BUS_CONFLICT) != 0U) && (rx_conflict == s->seen_conflicts)) {
        s->latched &= ~GFW_F_BUS_CONFLICT;     /* no conflicting frame since this tick's check */
    }
    if ((s->latched & (GFW_F_PLANT_LOST | GFW_F_WATCHDOG | GFW_F_BUS_CONFLICT)) == 0U) {
        s->latched &= ~GFW_F_ESD_LATCHED;
        gfw_do_reset_latch(&out->dout);
    }
    leave(hal, state);
}

void gfw_sup_operator_reset(gfw_sup_t *s, bool estop_reset, bool reset_command, bool plant_expired,
                            bool peer_stopped, uint32_t rx_conflict, gfw_out_t *out, gfw_wdt_t *wdt, gfw_real_t now,
                            const gfw_hal_t *hal)
{
    if ((s != NULL) && (out != NULL) && (wdt != NULL)) {
        const bool reset = (estop_reset && (!s->reset_prev)) || reset_command;
        s->reset_prev = estop_reset;
        if (reset) {
            s->fault_reset_seen = true;
        }
        if (reset && (s->latched != 0U)) {
            try_reset(s, plant_expired, peer_stopped, rx_conflict, out, wdt, now, hal);
            if (s->latched == 0U) {
                s->events |= GFW_SUP_EV_ESD_RESET;
            }
        }
    }
}

void gfw_sup_plant_events(gfw_sup_t *s, uint8_t present, bool plant_expired)
{
    if (s != NULL) {
        const bool lost = (s->latched & GFW_F_PLANT_LOST) != 0U;
        if (lost && (!s->plant_lost_prev)) {
            s->events |= GFW_SUP_EV_PLANT_LOST;
            s->plant_silent = true;
        } else if (lost && plant_expired) {
            /* silent again while the latch holds (a frame still in flight when the link went down
             * took it "back" once): the next frames are the plant coming back */
            s->plant_silent = true;
        } else {
            /* not lost, or lost and still heard */
        }
        if (s->plant_silent && (present != 0U)) {
            s->events |= GFW_SUP_EV_PLANT_BACK;     /* frames again (the latch stays until a reset) */
            s->plant_silent = false;
        }
        s->plant_lost_prev = lost;
        if (s->watchdog_event) {
            s->events |= GFW_SUP_EV_WATCHDOG;
            s->watchdog_event = false;
        }
    }
}

void gfw_sup_watchdog_isr(gfw_sup_t *s, gfw_out_t *out, const gfw_hal_t *hal, int64_t k, int32_t mode,
                          uint32_t faults)
{
    if ((s != NULL) && (out != NULL)) {
        s->latched |= GFW_F_WATCHDOG | GFW_F_ESD_LATCHED;
        s->watchdog_event = true;
        gfw_out_force_safe_state(out, hal, k, mode, faults | s->latched);
    }
}

bool gfw_sup_acknowledge_store_faults(gfw_sup_t *s, gfw_params_t *store)
{
    bool cleared = false;
    if ((s != NULL) && (store != NULL) && s->fault_reset_seen) {
        s->fault_reset_seen = false;
        if ((store->faults & GFW_PARAMS_FAULT_LATCHED) != 0U) {   /* ParamStore.reset_faults */
            store->faults &= ~GFW_PARAMS_FAULT_LATCHED;
            cleared = true;
        }
    }
    return cleared;
}
