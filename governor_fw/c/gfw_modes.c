/* gfw_modes.c -- mirrors governor_fw/control/modes.py: the mode state machine (see gfw_modes.h).
 * The same tests in the same order as ModeMachine.step, so every mode, event word and counter
 * equals the Python one after every tick. */
#include "gfw_modes.h"

#include <math.h>
#include <stddef.h>

static const char *const field_names[GFW_MODES_F_COUNT] = {
    "", "period", "start_timeout", "load_rejection_band", "start_release_speed",
    "stopped_speed", "load_rejection_power", "load_rejection_gate",
    "load_rejection_settle_time", "control_mode",
};

const char *gfw_modes_field_name(gfw_modes_field_t field)
{
    const char *name = "";
    if ((field > GFW_MODES_F_NONE) && (field < GFW_MODES_F_COUNT)) {
        name = field_names[field];
    }
    return name;
}

static bool positive(gfw_real_t v)
{
    return (isfinite(v) != 0) && (v > GFW_R(0.0));
}

static bool non_negative(gfw_real_t v)
{
    return (isfinite(v) != 0) && (v >= GFW_R(0.0));
}

/* ceil(t / T) periods, refused (false) beyond GFW_MODES_TICKS_MAX (t / T may overflow) */
static bool ticks_of(gfw_real_t t, gfw_real_t period, uint32_t *ticks)
{
    gfw_real_t x = t / period;
    bool ok = x <= GFW_MODES_TICKS_MAX;
    if (ok) {
        *ticks = (uint32_t)GFW_CEIL(x);
    }
    return ok;
}

static bool valid_control_mode(int32_t cm)
{
    return (cm == GFW_CONTROL_OPENING) || (cm == GFW_CONTROL_POWER) || (cm == GFW_CONTROL_FREQUENCY);
}

gfw_status_t gfw_modes_init(gfw_modes_cfg_t *cfg, gfw_modes_t *s, const gfw_modes_params_t *p,
                            gfw_modes_field_t *bad)
{
    gfw_status_t st = GFW_OK;
    gfw_modes_field_t f = GFW_MODES_F_NONE;
    uint32_t start_ticks = 0U;
    uint32_t settle_ticks = 0U;
    if ((cfg == NULL) || (s == NULL) || (p == NULL)) {
        st = GFW_E_NULL;
    } else if (!positive(p->period)) {
        f = GFW_MODES_F_PERIOD;
    } else if (!positive(p->start_timeout)) {
        f = GFW_MODES_F_START_TIMEOUT;
    } else if (!positive(p->load_rejection_band)) {
        f = GFW_MODES_F_LOAD_REJECTION_BAND;
    } else if (!non_negative(p->start_release_speed)) {
        f = GFW_MODES_F_START_RELEASE_SPEED;
    } else if (!non_negative(p->stopped_speed)) {
        f = GFW_MODES_F_STOPPED_SPEED;
    } else if (!non_negative(p->load_rejection_power)) {
        f = GFW_MODES_F_LOAD_REJECTION_POWER;
    } else if (!non_negative(p->load_rejection_gate)) {
        f = GFW_MODES_F_LOAD_REJECTION_GATE;
    } else if (!non_negative(p->load_rejection_settle_time)) {
        f = GFW_MODES_F_LOAD_REJECTION_SETTLE_TIME;
    } else if (!ticks_of(p->start_timeout, p->period, &start_ticks)) {
        f = GFW_MODES_F_START_TIMEOUT;
    } else if (!ticks_of(p->load_rejection_settle_time, p->period, &settle_ticks)) {
        f = GFW_MODES_F_LOAD_REJECTION_SETTLE_TIME;
    } else if (!valid_control_mode(p->control_mode)) {
        f = GFW_MODES_F_CONTROL_MODE;
    } else {
        cfg->start_release_speed = p->start_release_speed;
        cfg->stopped_speed = p->stopped_speed;
        cfg->load_rejection_power = p->load_rejection_power;
        cfg->load_rejection_gate = p->load_rejection_gate;
        cfg->load_rejection_band = p->load_rejection_band;
        cfg->start_ticks = start_ticks;
        cfg->settle_ticks = settle_ticks;
        s->control_mode = p->control_mode;
        gfw_modes_reset(s);
    }
    if (f != GFW_MODES_F_NONE) {
        st = GFW_E_RANGE;
    }
    if (bad != NULL) {
        *bad = f;
    }
    return st;
}

void gfw_modes_reset(gfw_modes_t *s)
{
    if (s != NULL) {
        s->mode = GFW_MODE_STOPPED;
        s->events = 0U;
        s->changed = false;
        s->start_prev = false;
        s->stop_prev = false;
        s->reset_prev = false;
        s->breaker_prev = false;
        s->ticks_in_mode = 0U;
        s->settle = 0U;
        s->loaded = false;
    }
}

bool gfw_modes_is_grid(int32_t mode)
{
    return (mode >= GFW_MODE_GRID_OPENING) && (mode <= GFW_MODE_GRID_FREQUENCY);
}

static void go(gfw_modes_t *s, int32_t mode)
{
    s->mode = mode;
    s->changed = true;
    s->events |= GFW_EV_MODE_CHANGE;
    s->ticks_in_mode = 0U;
    s->settle = 0U;
}

/* STARTING, NO_LOAD, GRID_*, LOAD_REJECTION after the stop edge was handled */
static void step_running(const gfw_modes_cfg_t *cfg, gfw_modes_t *s, const gfw_modes_in_t *in,
                         int32_t m, int32_t cm, bool breaker_edge_close)
{
    int32_t grid_mode = (GFW_MODE_GRID_OPENING + cm) - 1;
    if (m == GFW_MODE_STARTING) {
        if (in->breaker_closed) {
            go(s, grid_mode);
        } else if (in->speed_known && (in->speed >= cfg->start_release_speed)) {
            go(s, GFW_MODE_NO_LOAD);
        } else if (s->ticks_in_mode > cfg->start_ticks) {
            go(s, GFW_MODE_NORMAL_STOP);
            s->events |= GFW_EV_START_FAILED | GFW_EV_STOP;
        } else {
            /* still starting */
        }
    } else if (m == GFW_MODE_NO_LOAD) {
        if (in->breaker_closed) {
            go(s, grid_mode);
        }
    } else if (m == GFW_MODE_LOAD_REJECTION) {
        gfw_real_t d = in->speed - in->freq_setpoint;
        if (in->breaker_closed && breaker_edge_close) {
            go(s, grid_mode);
        } else if (in->speed_known && (-cfg->load_rejection_band < d)
                   && (d < cfg->load_rejection_band)) {
            s->settle += 1U;
            if (s->settle >= cfg->settle_ticks) {
                go(s, GFW_MODE_NO_LOAD);
            }
        } else {
            s->settle = 0U;
        }
    } else { /* grid modes */
        if (!in->breaker_closed) {
            /* judged on the previous tick: the power transducer reads 0 as soon as the breaker
             * is open */
            if (s->loaded) {
                go(s, GFW_MODE_LOAD_REJECTION);
                s->events |= GFW_EV_LOAD_REJECTION;
            } else {
                go(s, GFW_MODE_NO_LOAD);
            }
        } else if (m != grid_mode) {
            go(s, grid_mode);
        } else {
            /* stays in its grid mode */
        }
    }
    if (in->power_known) {
        s->loaded = in->power > cfg->load_rejection_power;
    } else {
        s->loaded = in->gate_cmd > cfg->load_rejection_gate;
    }
}

int32_t gfw_modes_step(const gfw_modes_cfg_t *cfg, gfw_modes_t *s, const gfw_modes_in_t *in)
{
    int32_t result = GFW_MODE_EMERGENCY_STOP;
    if ((cfg != NULL) && (s != NULL) && (in != NULL)) {
        bool start_edge = in->start && !s->start_prev;
        bool stop_edge = in->stop && !s->stop_prev;
        bool reset_edge = in->estop_reset && !s->reset_prev;
        bool breaker_edge_close = in->breaker_closed && !s->breaker_prev;
        bool breaker_edge_open = s->breaker_prev && !in->breaker_closed;
        uint32_t ev = 0U;
        int32_t m = s->mode;
        int32_t cm = s->control_mode;
        int32_t req = in->control_mode_request;
        s->start_prev = in->start;
        s->stop_prev = in->stop;
        s->reset_prev = in->estop_reset;
        s->breaker_prev = in->breaker_closed;
        if (breaker_edge_close) {
            ev |= GFW_EV_BREAKER_CLOSED;
        }
        if (breaker_edge_open) {
            ev |= GFW_EV_BREAKER_OPENED;
        }
        s->events = ev;
        s->changed = false;
        if (s->ticks_in_mode < GFW_MODES_COUNT_MAX) {
            s->ticks_in_mode += 1U;
        }

        if (valid_control_mode(req) && (req != cm)) {
            cm = req;
        }
        if ((cm == GFW_CONTROL_POWER) && !in->power_known) {
            cm = GFW_CONTROL_OPENING;  /* power control needs the power measurement */
        }
        if (cm != s->control_mode) {
            s->control_mode = cm;
            s->events |= GFW_EV_CONTROL_MODE_CHANGE;
        }

        if ((m != GFW_MODE_EMERGENCY_STOP) && (in->estop || in->trip)) {
            go(s, GFW_MODE_EMERGENCY_STOP);
            s->events |= GFW_EV_ESTOP;
        } else if (m == GFW_MODE_EMERGENCY_STOP) {
            if (reset_edge) {
                if (!in->estop && !in->trip
                    && (!in->speed_known || (in->speed < cfg->stopped_speed))) {
                    go(s, GFW_MODE_STOPPED);
                    s->events |= GFW_EV_ESTOP_RESET;
                } else {
                    s->events |= GFW_EV_REQUEST_IGNORED;
                }
            }
        } else if (m == GFW_MODE_STOPPED) {
            if (start_edge) {
                if (in->start_allowed) {
                    go(s, GFW_MODE_STARTING);
                    s->events |= GFW_EV_START;
                } else {
                    s->events |= GFW_EV_REQUEST_IGNORED;
                }
            }   /* a stop or reset edge: already stopped */
        } else if (m == GFW_MODE_NORMAL_STOP) {
            if (start_edge || reset_edge) {
                s->events |= GFW_EV_REQUEST_IGNORED;
            }
            if ((in->gate_cmd <= GFW_R(0.0))
                && (!in->speed_known || (in->speed < cfg->stopped_speed))) {
                go(s, GFW_MODE_STOPPED);
            }
        } else if (stop_edge) {  /* running modes: STARTING, NO_LOAD, GRID_*, LOAD_REJECTION */
            go(s, GFW_MODE_NORMAL_STOP);
            s->events |= GFW_EV_STOP;
        } else {
            if (start_edge || reset_edge) {
                s->events |= GFW_EV_REQUEST_IGNORED;
            }
            step_running(cfg, s, in, m, cm, breaker_edge_close);
        }
        result = s->mode;
    }
    return result;
}
