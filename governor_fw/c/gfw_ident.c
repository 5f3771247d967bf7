/* gfw_ident.c -- mirrors governor_fw/control/ident_test.py: the identification test mode (see
 * gfw_ident.h). The same tests in the same order as IdentTest.tick, so the state, the event
 * bits, the offsets and the gate command equal the Python's after every tick. */
#include "gfw_ident.h"

#include <stddef.h>

static const char *const field_names[GFW_IDENT_F_COUNT] = {
    "", "loop", "register_length", "clock_ticks", "amplitude", "seed",
};

const char *gfw_ident_field_name(gfw_ident_field_t field)
{
    const char *name = "";
    if ((field > GFW_IDENT_F_NONE) && (field < GFW_IDENT_F_COUNT)) {
        name = field_names[field];
    }
    return name;
}

/* no load and the grid modes (_regulated) */
static bool regulated(int32_t mode)
{
    return (mode == GFW_MODE_NO_LOAD)
           || ((mode >= GFW_MODE_GRID_OPENING) && (mode <= GFW_MODE_GRID_FREQUENCY));
}

void gfw_ident_construct(gfw_ident_t *st)
{
    if (st != NULL) {
        gfw_prbs_construct(&st->prbs);
        gfw_prbs_construct(&st->staged);
        st->loop = GFW_IDENT_LOOP_GATE;
        st->periods = 0;
        st->speed_band = GFW_R(0.05);
        st->next_loop = GFW_IDENT_LOOP_GATE;
        st->next_periods = 0;
        st->next_band = GFW_R(0.05);
        st->state = GFW_IDENT_OFF;
        st->request = GFW_IDENT_REQ_NONE;
        st->mode = 0;
        st->hold = GFW_R(0.0);
        st->x0_offset = GFW_R(0.0);
        st->pc_offset = GFW_R(0.0);
        st->fault_mask = 0U;
        st->fault_hold = 0;
        st->fault_ticks = 0U;
    }
}

static gfw_ident_field_t prbs_field(gfw_prbs_field_t f)
{
    gfw_ident_field_t out;
    switch (f) {
    case GFW_PRBS_F_REGISTER_LENGTH:
        out = GFW_IDENT_F_REGISTER_LENGTH;
        break;
    case GFW_PRBS_F_CLOCK_TICKS:
        out = GFW_IDENT_F_CLOCK_TICKS;
        break;
    case GFW_PRBS_F_AMPLITUDE:
        out = GFW_IDENT_F_AMPLITUDE;
        break;
    case GFW_PRBS_F_SEED:
        out = GFW_IDENT_F_SEED;
        break;
    default:
        out = GFW_IDENT_F_NONE;
        break;
    }
    return out;
}

gfw_status_t gfw_ident_configure(gfw_ident_t *st, const gfw_ident_params_t *p,
                                 gfw_ident_field_t *bad)
{
    gfw_status_t rc = GFW_E_NULL;
    gfw_ident_field_t f = GFW_IDENT_F_NONE;
    if ((st != NULL) && (p != NULL)) {
        if ((p->loop != GFW_IDENT_LOOP_GATE) && (p->loop != GFW_IDENT_LOOP_SETPOINT)) {
            f = GFW_IDENT_F_LOOP;
            rc = GFW_E_RANGE;
        } else {
            gfw_prbs_field_t pf = GFW_PRBS_F_NONE;
            rc = gfw_prbs_init(&st->staged, p->register_length, p->clock_ticks, p->amplitude,
                               p->seed, &pf);
            f = prbs_field(pf);
        }
        if (rc == GFW_OK) {
            st->next_loop = p->loop;
            st->next_periods = p->periods;
            st->next_band = p->speed_band;
            st->fault_mask = p->fault_mask;
            st->fault_hold = p->fault_hold;
        }
    }
    if (bad != NULL) {
        *bad = f;
    }
    return rc;
}

void gfw_ident_reset(gfw_ident_t *st)
{
    if (st != NULL) {
        st->state = GFW_IDENT_OFF;
        st->request = GFW_IDENT_REQ_NONE;
        st->x0_offset = GFW_R(0.0);
        st->pc_offset = GFW_R(0.0);
    }
}

bool gfw_ident_command(gfw_ident_t *st, bool start, int32_t mode)
{
    bool ok = false;
    if (st != NULL) {
        if (start) {
            if ((st->state == GFW_IDENT_OFF) && regulated(mode)) {
                st->request = GFW_IDENT_REQ_START;
                ok = true;
            }
        } else if ((st->state != GFW_IDENT_OFF) || (st->request == GFW_IDENT_REQ_START)) {
            st->request = GFW_IDENT_REQ_STOP;
            ok = true;
        } else {
            /* no test to stop */
        }
    }
    return ok;
}

bool gfw_ident_busy(const gfw_ident_t *st)
{
    return (st != NULL) && ((st->state != GFW_IDENT_OFF) || (st->request != GFW_IDENT_REQ_NONE));
}

/* the start request: the staged settings become the running test's */
static uint32_t start(gfw_ident_t *st, int32_t mode, uint32_t faults, gfw_real_t gate_cmd_prev)
{
    uint32_t ev;
    if (regulated(mode) && (faults == 0U)) {
        gfw_prbs_copy(&st->prbs, &st->staged);
        st->loop = st->next_loop;
        st->periods = st->next_periods;
        st->speed_band = st->next_band;
        st->mode = mode;
        st->hold = gate_cmd_prev;
        if (st->loop == GFW_IDENT_LOOP_GATE) {
            st->state = GFW_IDENT_OPEN_LOOP;
        } else {
            st->state = GFW_IDENT_CLOSED_LOOP;
        }
        st->fault_ticks = 0U;
        ev = GFW_EV_IDENT_STARTED;
    } else {
        ev = GFW_EV_IDENT_ABORTED;  /* the mode changed or a fault rose since the command */
    }
    return ev;
}

/* a running test, after the start: abort, end, or this tick's PRBS */
static uint32_t run(gfw_ident_t *st, int32_t req, int32_t mode, uint32_t faults, gfw_real_t dev)
{
    uint32_t ev = 0U;
    gfw_real_t band = st->speed_band;
    const gfw_prbs_t *p = &st->prbs;
    if (faults != 0U) {
        if (st->fault_ticks < 0xFFFFFFFFU) {
            st->fault_ticks += 1U;  /* beyond any fault_hold: the test aborts first */
        }
    } else {
        st->fault_ticks = 0U;
    }
    if (((faults & st->fault_mask) != 0U) || ((int64_t)st->fault_ticks > (int64_t)st->fault_hold)
        || (mode != st->mode)
        || ((st->state == GFW_IDENT_OPEN_LOOP) && ((dev > band) || (dev < -band)))) {
        ev = GFW_EV_IDENT_ABORTED;
        gfw_ident_reset(st);
    } else if ((req == GFW_IDENT_REQ_STOP)
               || ((st->periods > 0) && (p->tick == 0U)
                   && ((uint64_t)p->bits >= ((uint64_t)st->periods * (uint64_t)p->period_bits)))) {
        ev = GFW_EV_IDENT_DONE;
        gfw_ident_reset(st);
    } else {
        gfw_real_t w = gfw_prbs_step(&st->prbs);
        if (st->state == GFW_IDENT_CLOSED_LOOP) {
            if (mode == GFW_MODE_GRID_POWER) {
                st->pc_offset = w;
            } else {
                st->x0_offset = w;
            }
        }
    }
    return ev;
}

uint32_t gfw_ident_tick(gfw_ident_t *st, int32_t mode, uint32_t faults, gfw_real_t speed, gfw_real_t x0,
                        gfw_real_t gate_cmd_prev)
{
    uint32_t ev = 0U;
    if (st != NULL) {
        int32_t req = st->request;
        st->request = GFW_IDENT_REQ_NONE;
        if ((req == GFW_IDENT_REQ_START) && (st->state == GFW_IDENT_OFF)) {
            ev |= start(st, mode, faults, gate_cmd_prev);
        }
        if (st->state == GFW_IDENT_OFF) {
            st->x0_offset = GFW_R(0.0);
            st->pc_offset = GFW_R(0.0);
        } else {
            ev |= run(st, req, mode, faults, speed - x0);
        }
    }
    return ev;
}

gfw_real_t gfw_ident_gate(const gfw_ident_t *st, gfw_real_t gate_cmd_prev, gfw_real_t step_max)
{
    gfw_real_t out = gate_cmd_prev;
    if (st != NULL) {
        gfw_real_t d = (st->hold + st->prbs.value) - gate_cmd_prev;
        if (d > step_max) {
            d = step_max;
        } else if (d < -step_max) {
            d = -step_max;
        } else {
            /* within the slew */
        }
        out = gate_cmd_prev + d;
    }
    return out;
}
