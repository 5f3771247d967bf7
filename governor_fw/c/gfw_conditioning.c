/* gfw_conditioning.c -- mirrors governor_fw/hal/conditioning.py (counts of one tick -> the law's
 * per-unit inputs, fault bits, set points and their overrides). Statement for statement the
 * Python's. */
#include "gfw_conditioning.h"

#include <stddef.h>

#include "gfw_faults.h"

#define POWER_SETPOINT_LSB (GFW_R(1.0) / GFW_R(16384.0))   /* Q2.14 */
#define FREQ_SETPOINT_LSB  (GFW_R(1.0) / GFW_R(32768.0))   /* Q1.15 */
#define MAX_PU GFW_R(2.0)                            /* FrequencyCapture's default */

const char *gfw_cond_field_name(gfw_cond_field_t field)
{
    const char *name;
    switch (field) {
    case GFW_COND_FIELD_GATE_SPAN:
        name = "gate.span";
        break;
    case GFW_COND_FIELD_BLADE_SPAN:
        name = "blade.span";
        break;
    case GFW_COND_FIELD_POWER_SPAN:
        name = "power.span";
        break;
    case GFW_COND_FIELD_HEAD_SPAN:
        name = "head.span";
        break;
    case GFW_COND_FIELD_UNIT_FREQ_CLOCK_HZ:
        name = "unit_freq.clock_hz";
        break;
    case GFW_COND_FIELD_UNIT_FREQ_RATED_HZ:
        name = "unit_freq.rated_hz";
        break;
    case GFW_COND_FIELD_UNIT_FREQ_MAX_PU:
        name = "unit_freq.max_pu";
        break;
    default:
        name = "";
        break;
    }
    return name;
}

/* GovernorInputs() defaults (control/governor.py) */
static void law_inputs_init(gfw_cond_law_inputs_t *gi)
{
    gi->speed = GFW_R(0.0);
    gi->speed_valid = true;
    gi->grid_freq = GFW_R(1.0);
    gi->grid_freq_valid = true;
    gi->gate = GFW_R(0.0);
    gi->gate_valid = true;
    gi->blade = GFW_R(0.0);
    gi->blade_valid = true;
    gi->power = GFW_R(0.0);
    gi->power_valid = true;
    gi->head = GFW_R(1.0);
    gi->head_valid = true;
    gi->power_setpoint = GFW_R(0.0);
    gi->power_setpoint_valid = true;
    gi->freq_setpoint = GFW_R(1.0);
    gi->freq_setpoint_valid = true;
    gi->breaker_closed = false;
    gi->start_request = false;
    gi->stop_request = false;
    gi->estop_request = false;
    gi->estop_reset_request = false;
    gi->control_mode_request = 0U;   /* CONTROL_NONE */
}

#define N_AI 4U   /* gate, blade, power, head: the order the Python builds (and refuses) them */

gfw_status_t gfw_cond_init(gfw_cond_t *c, const gfw_cond_cfg_t *cfg, gfw_cond_field_t *field)
{
    static const gfw_cond_field_t span_field[N_AI] = {
        GFW_COND_FIELD_GATE_SPAN, GFW_COND_FIELD_BLADE_SPAN, GFW_COND_FIELD_POWER_SPAN, GFW_COND_FIELD_HEAD_SPAN
    };
    gfw_status_t st = GFW_OK;
    gfw_cond_field_t bad = GFW_COND_FIELD_NONE;
    /* built in locals first: a refused init writes nothing of *c */
    gfw_ai_t ai[N_AI];
    gfw_fc_t unit;
    gfw_fc_t grid;
    if ((c == NULL) || (cfg == NULL)) {
        st = GFW_E_NULL;
    } else {
        const gfw_real_t lo[N_AI] = { cfg->gate_lo, cfg->blade_lo, cfg->power_lo, cfg->head_lo };
        const gfw_real_t hi[N_AI] = { cfg->gate_hi, cfg->blade_hi, cfg->power_hi, cfg->head_hi };
        const gfw_real_t initial[N_AI] = { cfg->gate_lo, cfg->blade_lo, cfg->power_lo, GFW_R(1.0) };   /* head: 1.0 pu */
        uint32_t i;
        for (i = 0U; (i < N_AI) && (st == GFW_OK); i++) {
            gfw_ai_cfg_t a;
            a.lo_pu = lo[i];
            a.hi_pu = hi[i];
            a.initial = initial[i];
            st = gfw_ai_init(&ai[i], &a, NULL);
            if (st != GFW_OK) {
                bad = span_field[i];
            }
        }
        if (st == GFW_OK) {
            gfw_fc_cfg_t fc;
            gfw_fc_field_t ff = GFW_FC_FIELD_NONE;
            fc.clock_hz = cfg->fcap_clock_hz;
            fc.rated_hz = cfg->rated_hz;
            fc.max_pu = MAX_PU;
            fc.initial = GFW_R(0.0);
            st = gfw_fc_init(&unit, &fc, &ff);
            if (st != GFW_OK) {
                if (ff == GFW_FC_FIELD_CLOCK_HZ) {
                    bad = GFW_COND_FIELD_UNIT_FREQ_CLOCK_HZ;
                } else if (ff == GFW_FC_FIELD_RATED_HZ) {
                    bad = GFW_COND_FIELD_UNIT_FREQ_RATED_HZ;
                } else {
                    bad = GFW_COND_FIELD_UNIT_FREQ_MAX_PU;
                }
            } else {
                fc.initial = GFW_R(1.0);
                st = gfw_fc_init(&grid, &fc, NULL);   /* the same parameters: accepted */
            }
        }
        if (st == GFW_OK) {
            c->ai_gate = ai[0];
            c->ai_blade = ai[1];
            c->ai_power = ai[2];
            c->ai_head = ai[3];
            c->fc_unit = unit;
            c->fc_grid = grid;
            gfw_di_init(&c->din);
            law_inputs_init(&c->law);
            c->blade_used = cfg->blade_used;
            c->unit_lost = false;
            c->psp_override_set = false;
            c->psp_override = GFW_R(0.0);
            c->fsp_override_set = false;
            c->fsp_override = GFW_R(0.0);
            c->psp_lcu_raw = 0;
            c->fsp_lcu_raw = 0U;
        }
    }
    if (field != NULL) {
        *field = bad;
    }
    return st;
}

uint32_t gfw_ai_fault_bits(gfw_ai_status_t status, uint32_t fail_bit)
{
    uint32_t bits;
    if (status == GFW_AI_OK) {
        bits = 0U;
    } else if (status == GFW_AI_WARNING) {
        bits = GFW_F_AI_WARNING;
    } else if (status == GFW_AI_OPEN) {
        bits = GFW_F_AI_OPEN_CIRCUIT | fail_bit;
    } else {
        bits = GFW_F_AI_OVERRANGE | fail_bit;
    }
    return bits;
}

static uint32_t unit_frequency(gfw_cond_t *c, uint32_t count)
{
    gfw_fc_t *fu = &c->fc_unit;
    uint32_t fault = 0U;
    const gfw_fc_status_t st = gfw_fc_update(fu, count);
    if (st == GFW_FC_OK) {
        c->unit_lost = false;
    } else if ((st == GFW_FC_NO_SIGNAL) && (!c->unit_lost) && (fu->value < GFW_FREQ_STANDSTILL_PU)) {
        fu->value = GFW_R(0.0);     /* standstill: no residual voltage, speed 0 */
        fu->valid = true;
    } else {
        c->unit_lost = true;
        fault = GFW_F_UNIT_FREQ_FAIL;
    }
    return fault;
}

uint32_t gfw_cond_measurements(gfw_cond_t *c, const gfw_input_record_t *front, uint8_t present)
{
    uint32_t fault = 0U;
    if ((present & GFW_PDO1) != 0U) {
        gfw_ai_status_t st;
        fault |= gfw_ai_fault_bits(gfw_ai_update(&c->ai_gate, (int32_t)front->gate), GFW_F_GATE_FB_FAIL);
        st = gfw_ai_update(&c->ai_blade, (int32_t)front->blade);
        if (c->blade_used) {
            fault |= gfw_ai_fault_bits(st, GFW_F_BLADE_FB_FAIL);
        }
        fault |= gfw_ai_fault_bits(gfw_ai_update(&c->ai_power, (int32_t)front->power), GFW_F_POWER_MEAS_FAIL);
    } else {
        c->ai_gate.valid = false;
        c->ai_blade.valid = false;
        c->ai_power.valid = false;
    }
    if ((present & GFW_PDO2) != 0U) {
        fault |= gfw_ai_fault_bits(gfw_ai_update(&c->ai_head, (int32_t)front->head), GFW_F_HEAD_MEAS_FAIL);
        fault |= unit_frequency(c, front->unit_count);
    } else {
        c->ai_head.valid = false;
        c->fc_unit.valid = false;
    }
    /* DI hold their last state when the frame is missing */
    if ((present & GFW_PDO3) != 0U) {
        if (gfw_fc_update(&c->fc_grid, front->grid_count) != GFW_FC_OK) {
            fault |= GFW_F_GRID_FREQ_FAIL;
        }
        gfw_di_update(&c->din, front->di, front->di2);
    } else {
        c->fc_grid.valid = false;
    }
    return fault;
}

void gfw_cond_override_power_setpoint(gfw_cond_t *c, gfw_real_t value, const gfw_input_record_t *front,
                                      uint8_t present)
{
    c->psp_override_set = true;
    c->psp_override = value;
    if ((present & GFW_PDO4) != 0U) {
        c->psp_lcu_raw = front->power_sp;
    }
}

void gfw_cond_override_freq_setpoint(gfw_cond_t *c, gfw_real_t value, const gfw_input_record_t *front,
                                     uint8_t present)
{
    c->fsp_override_set = true;
    c->fsp_override = value;
    if ((present & GFW_PDO4) != 0U) {
        c->fsp_lcu_raw = front->freq_sp;
    }
}

uint32_t gfw_cond_setpoints(gfw_cond_t *c, const gfw_input_record_t *front, uint8_t present)
{
    gfw_cond_law_inputs_t *gi = &c->law;
    uint32_t fault = 0U;
    if ((present & GFW_PDO4) == 0U) {
        gi->power_setpoint_valid = false;
        gi->freq_setpoint_valid = false;
    } else {
        gfw_real_t psp;
        gfw_real_t fsp;
        bool psp_ok;
        bool fsp_ok;
        if (c->psp_override_set && (front->power_sp != c->psp_lcu_raw)) {
            c->psp_override_set = false;    /* the LCU moved its set point: it wins again */
        }
        if (c->fsp_override_set && (front->freq_sp != c->fsp_lcu_raw)) {
            c->fsp_override_set = false;
        }
        psp = c->psp_override_set ? c->psp_override : ((gfw_real_t)front->power_sp * POWER_SETPOINT_LSB);
        fsp = c->fsp_override_set ? c->fsp_override : ((gfw_real_t)front->freq_sp * FREQ_SETPOINT_LSB);
        psp_ok = (GFW_POWER_SETPOINT_MIN <= psp) && (psp <= GFW_POWER_SETPOINT_MAX);
        fsp_ok = (GFW_FREQ_SETPOINT_MIN <= fsp) && (fsp <= GFW_FREQ_SETPOINT_MAX);
        if (psp_ok) {
            gi->power_setpoint = psp;
        }
        if (fsp_ok) {
            gi->freq_setpoint = fsp;
        }
        gi->power_setpoint_valid = psp_ok;
        gi->freq_setpoint_valid = fsp_ok;
        if ((!psp_ok) || (!fsp_ok)) {
            fault = GFW_F_SETPOINT_RANGE;
        }
    }
    return fault;
}

void gfw_cond_publish(gfw_cond_t *c)
{
    gfw_cond_law_inputs_t *gi = &c->law;
    const gfw_di_t *d = &c->din;
    gi->speed = c->fc_unit.value;
    gi->speed_valid = c->fc_unit.valid;
    gi->grid_freq = c->fc_grid.value;
    gi->grid_freq_valid = c->fc_grid.valid;
    gi->gate = c->ai_gate.value;
    gi->gate_valid = c->ai_gate.valid;
    gi->blade = c->ai_blade.value;
    gi->blade_valid = c->ai_blade.valid;
    gi->power = c->ai_power.value;
    gi->power_valid = c->ai_power.valid;
    gi->head = c->ai_head.value;
    gi->head_valid = c->ai_head.valid;
    gi->breaker_closed = d->breaker_closed;
    gi->start_request = d->start_request;
    gi->stop_request = d->stop_request;
    gi->estop_request = d->estop_request;
    gi->estop_reset_request = d->estop_reset;
    gi->control_mode_request = d->control_mode_request;
}
