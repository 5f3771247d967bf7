/* gfw_mapping.c -- mirrors governor_fw/params/mapping.py (governor_config), boot.py (boot_config)
 * and the parameter part of settings.py (FirmwareSettings.apply_params). Which parameter feeds
 * which field is the generated table's (gfw_params_table.h: GFW_PARAM_GOVERNOR_FIELDS_INIT,
 * GFW_PARAM_GOVERNOR_GRIDS_INIT); this file only knows how a kind of value is taken. */
#include "gfw_mapping.h"

#include <math.h>
#include <stddef.h>

/* the kinds of GFW_PARAM_GOVERNOR_FIELDS_INIT (mapping.py's rule for each value) */
#define GFW_PARAM_MAP_FLOAT 0U    /* a float32 parameter: float(value) */
#define GFW_PARAM_MAP_INT   1U    /* an int or enum parameter: int(value), truncated */
#define GFW_PARAM_MAP_BOOL  2U    /* a bool field: bool(value) */
#define GFW_PARAM_MAP_CAM   3U    /* the cam's enable: bool(value) builds the KaplanCam */
/* the grids of GFW_PARAM_GOVERNOR_GRIDS_INIT */
#define GFW_PARAM_GRID_ADT_HEADS  0U
#define GFW_PARAM_GRID_ADT_POWERS 1U
#define GFW_PARAM_GRID_ADT_KP     2U
#define GFW_PARAM_GRID_ADT_KI     3U
#define GFW_PARAM_GRID_ADT_KD     4U
#define GFW_PARAM_GRID_CAM_GATES  5U
#define GFW_PARAM_GRID_CAM_HEADS  6U
#define GFW_PARAM_GRID_CAM_BLADE  7U

typedef struct {
    uint32_t param;              /* GFW_PARAM_<NAME> */
    gfw_config_field_t field;    /* the GovernorConfig field it sets */
    uint8_t kind;                /* GFW_PARAM_MAP_* */
} map_field_t;

typedef struct {
    uint32_t param;
    uint8_t grid;                /* GFW_PARAM_GRID_* */
    uint32_t i;                  /* axis point, or grid row */
    uint32_t j;                  /* grid column (0 for an axis) */
} map_grid_t;

static const map_field_t governor_fields[GFW_PARAM_GOVERNOR_FIELD_COUNT] = GFW_PARAM_GOVERNOR_FIELDS_INIT;
static const map_grid_t governor_grids[GFW_PARAM_GOVERNOR_GRID_COUNT] = GFW_PARAM_GOVERNOR_GRIDS_INIT;

/* ---- gfw_mapping_law ------------------------------------------------------------------------ */

/* c->f = v for a double field f; false when f is not one. */
static bool set_double(gfw_config_t *c, gfw_config_field_t f, gfw_real_t v)
{
    bool ok = true;
    switch (f) {
    case GFW_CFG_TEMPORARY_DROOP: c->temporary_droop = v; break;
    case GFW_CFG_DASHPOT_TIME: c->dashpot_time = v; break;
    case GFW_CFG_ACCELERATION_TIME: c->acceleration_time = v; break;
    case GFW_CFG_POWER_TEMPORARY_DROOP: c->power_temporary_droop = v; break;
    case GFW_CFG_POWER_DASHPOT_TIME: c->power_dashpot_time = v; break;
    case GFW_CFG_POWER_ACCELERATION_TIME: c->power_acceleration_time = v; break;
    case GFW_CFG_NO_LOAD_TEMPORARY_DROOP: c->no_load_temporary_droop = v; break;
    case GFW_CFG_NO_LOAD_DASHPOT_TIME: c->no_load_dashpot_time = v; break;
    case GFW_CFG_NO_LOAD_ACCELERATION_TIME: c->no_load_acceleration_time = v; break;
    case GFW_CFG_SERVO_TIME: c->servo_time = v; break;
    case GFW_CFG_DERIVATIVE_FILTER: c->derivative_filter = v; break;
    case GFW_CFG_PERMANENT_DROOP: c->permanent_droop = v; break;
    case GFW_CFG_POWER_DROOP: c->power_droop = v; break;
    case GFW_CFG_FREQUENCY_DEAD_BAND: c->frequency_dead_band = v; break;
    case GFW_CFG_ARTIFICIAL_DEAD_BAND: c->artificial_dead_band = v; break;
    case GFW_CFG_GATE_MIN: c->gate_min = v; break;
    case GFW_CFG_GATE_MAX: c->gate_max = v; break;
    case GFW_CFG_GATE_RATE_MAX: c->gate_rate_max = v; break;
    case GFW_CFG_OPENING_LIMIT: c->opening_limit = v; break;
    case GFW_CFG_NO_LOAD_OPENING_LIMIT: c->no_load_opening_limit = v; break;
    case GFW_CFG_OPENING_LIMIT_RATE: c->opening_limit_rate = v; break;
    case GFW_CFG_FOLLOW_BAND: c->follow_band = v; break;
    case GFW_CFG_START_OPENING: c->start_opening = v; break;
    case GFW_CFG_START_OPENING_RATE: c->start_opening_rate = v; break;
    case GFW_CFG_START_RELEASE_SPEED: c->start_release_speed = v; break;
    case GFW_CFG_START_TIMEOUT: c->start_timeout = v; break;
    case GFW_CFG_NORMAL_STOP_RATE: c->normal_stop_rate = v; break;
    case GFW_CFG_STOPPED_SPEED: c->stopped_speed = v; break;
    case GFW_CFG_SPEED_RELAY_HIGH: c->speed_relay_high = v; break;
    case GFW_CFG_SPEED_RELAY_LOW: c->speed_relay_low = v; break;
    case GFW_CFG_OVERSPEED_TRIP: c->overspeed_trip = v; break;
    case GFW_CFG_NO_LOAD_GATE: c->no_load_gate = v; break;
    case GFW_CFG_FULL_LOAD_GATE: c->full_load_gate = v; break;
    case GFW_CFG_FREQ_SETPOINT_DEFAULT: c->freq_setpoint_default = v; break;
    case GFW_CFG_FREQ_SETPOINT_RATE: c->freq_setpoint_rate = v; break;
    case GFW_CFG_POWER_SETPOINT_RATE: c->power_setpoint_rate = v; break;
    case GFW_CFG_TRACKING_RANGE: c->tracking_range = v; break;
    case GFW_CFG_SYNC_WINDOW: c->sync_window = v; break;
    case GFW_CFG_LOAD_REJECTION_POWER: c->load_rejection_power = v; break;
    case GFW_CFG_LOAD_REJECTION_GATE: c->load_rejection_gate = v; break;
    case GFW_CFG_LOAD_REJECTION_BAND: c->load_rejection_band = v; break;
    case GFW_CFG_LOAD_REJECTION_SETTLE_TIME: c->load_rejection_settle_time = v; break;
    case GFW_CFG_SIGNAL_LOSS_TIME: c->signal_loss_time = v; break;
    case GFW_CFG_IDENT_AMPLITUDE: c->ident_amplitude = v; break;
    case GFW_CFG_IDENT_SPEED_BAND: c->ident_speed_band = v; break;
    case GFW_CFG_SELFTUNE_FORGETTING: c->selftune_forgetting = v; break;
    case GFW_CFG_SELFTUNE_EXCITATION_MIN: c->selftune_excitation_min = v; break;
    case GFW_CFG_SELFTUNE_COVARIANCE_MAX: c->selftune_covariance_max = v; break;
    case GFW_CFG_SELFTUNE_ZETA: c->selftune_zeta = v; break;
    case GFW_CFG_SELFTUNE_SERVO_TIME: c->selftune_servo_time = v; break;
    case GFW_CFG_SELFTUNE_KP_MIN: c->selftune_kp_min = v; break;
    case GFW_CFG_SELFTUNE_KP_MAX: c->selftune_kp_max = v; break;
    case GFW_CFG_SELFTUNE_KI_MIN: c->selftune_ki_min = v; break;
    case GFW_CFG_SELFTUNE_KI_MAX: c->selftune_ki_max = v; break;
    case GFW_CFG_SELFTUNE_STEP_MAX: c->selftune_step_max = v; break;
    case GFW_CFG_SELFTUNE_PRBS_AMPLITUDE: c->selftune_prbs_amplitude = v; break;
    default: ok = false; break;
    }
    return ok;
}

/* c->f = v for an int32_t field f; false when f is not one. */
static bool set_int(gfw_config_t *c, gfw_config_field_t f, int32_t v)
{
    bool ok = true;
    switch (f) {
    case GFW_CFG_ALGORITHM: c->algorithm = v; break;
    case GFW_CFG_CONTROL_MODE: c->control_mode = v; break;
    case GFW_CFG_IDENT_REGISTER_LENGTH: c->ident_register_length = v; break;
    case GFW_CFG_IDENT_CLOCK_TICKS: c->ident_clock_ticks = v; break;
    case GFW_CFG_IDENT_SEED: c->ident_seed = v; break;
    case GFW_CFG_IDENT_LOOP: c->ident_loop = v; break;
    case GFW_CFG_IDENT_PERIODS: c->ident_periods = v; break;
    case GFW_CFG_SELFTUNE_DECIMATION: c->selftune_decimation = v; break;
    case GFW_CFG_SELFTUNE_MIN_UPDATES: c->selftune_min_updates = v; break;
    case GFW_CFG_SELFTUNE_PRBS_CLOCK: c->selftune_prbs_clock = v; break;
    default: ok = false; break;
    }
    return ok;
}

/* c->f = v for a bool field f; false when f is not one. */
static bool set_bool(gfw_config_t *c, gfw_config_field_t f, bool v)
{
    bool ok = true;
    switch (f) {
    case GFW_CFG_DERIVATIVE_ON_MEASUREMENT: c->derivative_on_measurement = v; break;
    case GFW_CFG_FREQUENCY_TRACKING: c->frequency_tracking = v; break;
    case GFW_CFG_ADAPTIVE_ENABLED: c->adaptive_enabled = v; break;
    case GFW_CFG_SELFTUNE_ENABLED: c->selftune_enabled = v; break;
    default: ok = false; break;
    }
    return ok;
}

/* The Python's int(v) where the law's range checks can tell: NaN and +-inf have no integer
 * (false); beyond int32 saturates (the Python's unbounded int is outside every range the law
 * accepts for an int field, and so is the saturated value: the same field is refused). */
static bool to_int(gfw_real_t v, int32_t *out)
{
    bool ok = (isfinite(v) != 0);
    if (ok) {
        if (v >= GFW_R(2147483648.0)) {
            *out = INT32_MAX;
        } else if (v <= -GFW_R(2147483649.0)) {
            *out = INT32_MIN;
        } else {
            *out = (int32_t)v;    /* truncation toward zero, as int() */
        }
    }
    return ok;
}

/* One scalar row into c (and *cam_on): false when the value or the row is not one the kind takes. */
static bool take_scalar(gfw_config_t *c, bool *cam_on, const map_field_t *row, gfw_real_t v)
{
    bool ok;
    int32_t n = 0;
    if (row->kind == GFW_PARAM_MAP_FLOAT) {
        ok = set_double(c, row->field, v);
    } else if (row->kind == GFW_PARAM_MAP_INT) {
        ok = to_int(v, &n) && set_int(c, row->field, n);
    } else if (row->kind == GFW_PARAM_MAP_BOOL) {
        ok = set_bool(c, row->field, v != GFW_R(0.0));
    } else if ((row->kind == GFW_PARAM_MAP_CAM) && (row->field == GFW_CFG_CAM)) {
        *cam_on = (v != GFW_R(0.0));
        ok = true;
    } else {
        ok = false;
    }
    return ok;
}

/* One point of the adaptive table or the cam into p (the generator checked i, j against the
 * axes' sizes). */
static void take_point(gfw_law_params_t *p, const map_grid_t *row, gfw_real_t v)
{
    switch (row->grid) {
    case GFW_PARAM_GRID_ADT_HEADS: p->adaptive.heads[row->i] = v; break;
    case GFW_PARAM_GRID_ADT_POWERS: p->adaptive.powers[row->i] = v; break;
    case GFW_PARAM_GRID_ADT_KP: p->adaptive.kp[row->i][row->j] = v; break;
    case GFW_PARAM_GRID_ADT_KI: p->adaptive.ki[row->i][row->j] = v; break;
    case GFW_PARAM_GRID_ADT_KD: p->adaptive.kd[row->i][row->j] = v; break;
    case GFW_PARAM_GRID_CAM_GATES: p->cam.gates[row->i] = v; break;
    case GFW_PARAM_GRID_CAM_HEADS: p->cam.heads[row->i] = v; break;
    case GFW_PARAM_GRID_CAM_BLADE: p->cam.blade[row->i][row->j] = v; break;
    default: break;
    }
}

/* Every point 0.0 and the sizes of governor_config's lists (the Python's _grid). */
static void clear_tables(gfw_law_params_t *p)
{
    uint32_t i;
    uint32_t j;
    p->adaptive.n_heads = GFW_PARAM_ADT_N_HEADS;
    p->adaptive.n_powers = GFW_PARAM_ADT_N_POWERS;
    p->cam.n_gates = GFW_PARAM_CAM_N_GATES;
    p->cam.n_heads = GFW_PARAM_CAM_N_HEADS;
    for (i = 0U; i < GFW_TABLE_AXIS_MAX; i++) {
        p->adaptive.heads[i] = GFW_R(0.0);
        p->adaptive.powers[i] = GFW_R(0.0);
        p->cam.gates[i] = GFW_R(0.0);
        p->cam.heads[i] = GFW_R(0.0);
        for (j = 0U; j < GFW_TABLE_AXIS_MAX; j++) {
            p->adaptive.kp[i][j] = GFW_R(0.0);
            p->adaptive.ki[i][j] = GFW_R(0.0);
            p->adaptive.kd[i][j] = GFW_R(0.0);
            p->cam.blade[i][j] = GFW_R(0.0);
        }
    }
}

gfw_status_t gfw_mapping_law(gfw_law_params_t *out, const gfw_real_t values[GFW_PARAM_COUNT], gfw_real_t period,
                             gfw_config_field_t *field)
{
    gfw_status_t st = GFW_OK;
    gfw_config_field_t bad = GFW_CFG_NONE;
    if ((out == NULL) || (values == NULL)) {
        st = GFW_E_NULL;
    } else {
        gfw_law_params_t cand;     /* built whole, then copied: a refusal writes nothing of *out */
        bool cam_on = false;
        uint32_t k;
        gfw_config_defaults(&cand.law);
        cand.law.period = period;
        clear_tables(&cand);
        /* governor_config's loop, in table order; int() of NaN / inf raises there, naming no field */
        for (k = 0U; (k < GFW_PARAM_GOVERNOR_FIELD_COUNT) && (st == GFW_OK); k++) {
            const map_field_t *row = &governor_fields[k];
            if (!take_scalar(&cand.law, &cam_on, row, values[row->param])) {
                st = GFW_E_NOT_FINITE;
            }
        }
        for (k = 0U; k < GFW_PARAM_GOVERNOR_GRID_COUNT; k++) {
            const map_grid_t *row = &governor_grids[k];
            take_point(&cand, row, values[row->param]);
        }
        /* then the constructors, table first (AdaptiveGainTable, KaplanCam when on), then validate() */
        if (st == GFW_OK) {
            st = gfw_adaptive_validate(&cand.adaptive, NULL, NULL);
            bad = (st == GFW_OK) ? GFW_CFG_NONE : GFW_CFG_ADAPTIVE_TABLE;
        }
        if ((st == GFW_OK) && cam_on) {
            st = gfw_cam_config_check(&cand.cam, NULL);
            bad = (st == GFW_OK) ? GFW_CFG_NONE : GFW_CFG_CAM;
        }
        if (st == GFW_OK) {
            cand.law.adaptive_table = &cand.adaptive;
            cand.law.cam = cam_on ? &cand.cam : NULL;
            st = gfw_config_validate(&cand.law, &bad);
        }
        if (st == GFW_OK) {
            *out = cand;
            gfw_mapping_law_rebase(out);
        }
    }
    if (field != NULL) {
        *field = bad;
    }
    return st;
}

void gfw_mapping_law_rebase(gfw_law_params_t *out)
{
    if (out != NULL) {
        out->law.adaptive_table = &out->adaptive;
        out->law.cam = (out->law.cam != NULL) ? &out->cam : NULL;
    }
}

/* ---- gfw_mapping_boot ----------------------------------------------------------------------- */

gfw_status_t gfw_mapping_boot(gfw_law_params_t *out, gfw_params_t *p, gfw_real_t period, gfw_config_field_t *field)
{
    gfw_status_t st = GFW_E_NULL;
    gfw_config_field_t bad = GFW_CFG_NONE;
    if ((out != NULL) && (p != NULL)) {
        bool tried[GFW_CFG_FIELD_COUNT];    /* boot.py's `tried`: fields reverted for once */
        bool done = false;
        uint32_t round;
        uint32_t k;
        for (k = 0U; k < (uint32_t)GFW_CFG_FIELD_COUNT; k++) {
            tried[k] = false;
        }
        st = GFW_E_STATE;    /* boot.py: "no configuration the control law accepts" */
        for (round = 0U; (round < (GFW_PARAM_GOVERNOR_COUNT + 2U)) && (!done); round++) {
            st = gfw_mapping_law(out, p->value, period, &bad);
            if (st == GFW_OK) {
                done = true;
            } else {
                /* a rule of the law names its field; the table's and the cam's constructors, and
                 * int() of a value that is no number, name none (not a ConfigFieldError) */
                const bool named = (bad < GFW_CFG_FIELD_COUNT) && (bad != GFW_CFG_ADAPTIVE_TABLE) &&
                                   (bad != GFW_CFG_CAM);
                const gfw_status_t rst = gfw_params_boot_revert(p, named ? gfw_config_field_name(bad) : NULL,
                                                                named && tried[bad], NULL);
                if (named) {
                    tried[bad] = true;
                }
                if (rst != GFW_OK) {
                    st = rst;    /* GFW_E_RANGE: the period; GFW_E_STATE: the defaults */
                    done = true;
                } else {
                    st = GFW_E_STATE;
                }
            }
        }
        if (st == GFW_OK) {
            bad = GFW_CFG_NONE;
        }
    }
    if (field != NULL) {
        *field = bad;
    }
    return st;
}

/* ---- gfw_mapping_settings ------------------------------------------------------------------- */

typedef struct {
    uint32_t lo;                  /* <prefix>_4MA */
    uint32_t hi;                  /* <prefix>_20MA */
    gfw_mapping_field_t field;
} span_t;

const char *gfw_mapping_field_name(gfw_mapping_field_t field)
{
    static const char *const names[] = {"", "AI_GATE", "AI_BLADE", "AI_POWER", "AI_HEAD", "AO_GATE", "AO_BLADE"};
    const char *name = "";
    if ((field > GFW_MAP_FIELD_NONE) && (field <= GFW_MAP_FIELD_AO_BLADE)) {
        name = names[field];
    }
    return name;
}

gfw_status_t gfw_mapping_settings(gfw_hw_settings_t *s, const gfw_real_t values[GFW_PARAM_COUNT], bool blade_used,
                                  gfw_mapping_field_t *field)
{
    /* apply_params' order: the A/D channels (settings.AI_CHANNELS), then the D/A (AO_CHANNELS) */
    static const span_t spans[] = {
        {GFW_PARAM_AI_GATE_4MA, GFW_PARAM_AI_GATE_20MA, GFW_MAP_FIELD_AI_GATE},
        {GFW_PARAM_AI_BLADE_4MA, GFW_PARAM_AI_BLADE_20MA, GFW_MAP_FIELD_AI_BLADE},
        {GFW_PARAM_AI_POWER_4MA, GFW_PARAM_AI_POWER_20MA, GFW_MAP_FIELD_AI_POWER},
        {GFW_PARAM_AI_HEAD_4MA, GFW_PARAM_AI_HEAD_20MA, GFW_MAP_FIELD_AI_HEAD},
        {GFW_PARAM_AO_GATE_4MA, GFW_PARAM_AO_GATE_20MA, GFW_MAP_FIELD_AO_GATE},
        {GFW_PARAM_AO_BLADE_4MA, GFW_PARAM_AO_BLADE_20MA, GFW_MAP_FIELD_AO_BLADE},
    };
    gfw_status_t st = GFW_OK;
    gfw_mapping_field_t bad = GFW_MAP_FIELD_NONE;
    uint32_t k;
    if ((s == NULL) || (values == NULL)) {
        st = GFW_E_NULL;
    } else {
        /* _span: both values finite and different */
        for (k = 0U; (k < (sizeof(spans) / sizeof(spans[0]))) && (st == GFW_OK); k++) {
            const gfw_real_t lo = values[spans[k].lo];
            const gfw_real_t hi = values[spans[k].hi];
            if ((isfinite(lo) == 0) || (isfinite(hi) == 0) || (hi == lo)) {
                st = GFW_E_RANGE;
                bad = spans[k].field;
            }
        }
    }
    if (st == GFW_OK) {
        s->cond.gate_lo = values[GFW_PARAM_AI_GATE_4MA];
        s->cond.gate_hi = values[GFW_PARAM_AI_GATE_20MA];
        s->cond.blade_lo = values[GFW_PARAM_AI_BLADE_4MA];
        s->cond.blade_hi = values[GFW_PARAM_AI_BLADE_20MA];
        s->cond.power_lo = values[GFW_PARAM_AI_POWER_4MA];
        s->cond.power_hi = values[GFW_PARAM_AI_POWER_20MA];
        s->cond.head_lo = values[GFW_PARAM_AI_HEAD_4MA];
        s->cond.head_hi = values[GFW_PARAM_AI_HEAD_20MA];
        s->cond.fcap_clock_hz = values[GFW_PARAM_FCAP_CLK_HZ];
        s->cond.rated_hz = values[GFW_PARAM_FREQ_RATED];
        s->cond.blade_used = blade_used;
        s->out.gate.lo_pu = values[GFW_PARAM_AO_GATE_4MA];
        s->out.gate.hi_pu = values[GFW_PARAM_AO_GATE_20MA];
        s->out.blade.lo_pu = values[GFW_PARAM_AO_BLADE_4MA];
        s->out.blade.hi_pu = values[GFW_PARAM_AO_BLADE_20MA];
        s->input_window = values[GFW_PARAM_IN_WINDOW_MS] / GFW_R(1000.0);
        s->input_miss_time = values[GFW_PARAM_IN_MISS_S];
        s->peer_timeout = values[GFW_PARAM_PEER_HB_MS] / GFW_R(1000.0);
    }
    if (field != NULL) {
        *field = bad;
    }
    return st;
}
