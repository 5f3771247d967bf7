/* gfw_law.c -- one whole control-law tick (mirrors governor_fw/control/governor.py,
 * GovernorLaw): the phases in the Python's order, one static function each, the same comparisons
 * and the same arithmetic in the same order, so every double is bit-identical with the Python. */
#include "gfw_law.h"

#include <math.h>
#include <stddef.h>

static void name_field(gfw_config_field_t *field, gfw_config_field_t f)
{
    if (field != NULL) {
        *field = f;
    }
}

/* int(round(signal_loss_time / T)) (round half to even, as Python's round), saturated. */
static uint32_t hold_count(gfw_real_t signal_loss_time, gfw_real_t period)
{
    gfw_real_t n = GFW_RINT(signal_loss_time / period);
    uint32_t c;
    if (!(n >= GFW_R(0.0))) {
        c = 0U;
    } else if (n >= GFW_LAW_HOLD_MAX) {
        c = 0xFFFFFFFFU;
    } else {
        c = (uint32_t)n;
    }
    return c;
}

static gfw_status_t derive_gains(const gfw_config_t *c, gfw_law_gains_t g[3])
{
    /* analog_to_pid of the no-load, grid and power sets (validated: cannot fail then) */
    gfw_status_t st = gfw_analog_to_pid(c->no_load_temporary_droop, c->no_load_dashpot_time,
                                        c->no_load_acceleration_time, &g[0].kp, &g[0].ti,
                                        &g[0].td, NULL);
    if (st == GFW_OK) {
        st = gfw_analog_to_pid(c->temporary_droop, c->dashpot_time, c->acceleration_time,
                               &g[1].kp, &g[1].ti, &g[1].td, NULL);
    }
    if (st == GFW_OK) {
        st = gfw_analog_to_pid(c->power_temporary_droop, c->power_dashpot_time,
                               c->power_acceleration_time, &g[2].kp, &g[2].ti, &g[2].td, NULL);
    }
    return st;
}

/* The RECONFIGURABLE_FIELDS of src into dst (config.py's list, in its order). */
static void copy_reconfigurable(gfw_config_t *dst, const gfw_config_t *src)
{
    dst->temporary_droop = src->temporary_droop;
    dst->dashpot_time = src->dashpot_time;
    dst->acceleration_time = src->acceleration_time;
    dst->power_temporary_droop = src->power_temporary_droop;
    dst->power_dashpot_time = src->power_dashpot_time;
    dst->power_acceleration_time = src->power_acceleration_time;
    dst->no_load_temporary_droop = src->no_load_temporary_droop;
    dst->no_load_dashpot_time = src->no_load_dashpot_time;
    dst->no_load_acceleration_time = src->no_load_acceleration_time;
    dst->servo_time = src->servo_time;
    dst->permanent_droop = src->permanent_droop;
    dst->power_droop = src->power_droop;
    dst->frequency_dead_band = src->frequency_dead_band;
    dst->artificial_dead_band = src->artificial_dead_band;
    dst->opening_limit = src->opening_limit;
    dst->no_load_opening_limit = src->no_load_opening_limit;
    dst->follow_band = src->follow_band;
    dst->start_opening = src->start_opening;
    dst->start_release_speed = src->start_release_speed;
    dst->stopped_speed = src->stopped_speed;
    dst->speed_relay_high = src->speed_relay_high;
    dst->speed_relay_low = src->speed_relay_low;
    dst->overspeed_trip = src->overspeed_trip;
    dst->freq_setpoint_default = src->freq_setpoint_default;
    dst->frequency_tracking = src->frequency_tracking;
    dst->tracking_range = src->tracking_range;
    dst->sync_window = src->sync_window;
    dst->load_rejection_power = src->load_rejection_power;
    dst->load_rejection_gate = src->load_rejection_gate;
    dst->load_rejection_band = src->load_rejection_band;
    dst->signal_loss_time = src->signal_loss_time;
    dst->adaptive_table = src->adaptive_table;
    dst->ident_register_length = src->ident_register_length;
    dst->ident_clock_ticks = src->ident_clock_ticks;
    dst->ident_amplitude = src->ident_amplitude;
    dst->ident_seed = src->ident_seed;
    dst->ident_loop = src->ident_loop;
    dst->ident_periods = src->ident_periods;
    dst->ident_speed_band = src->ident_speed_band;
    dst->selftune_enabled = src->selftune_enabled;
    dst->selftune_forgetting = src->selftune_forgetting;
    dst->selftune_decimation = src->selftune_decimation;
    dst->selftune_excitation_min = src->selftune_excitation_min;
    dst->selftune_covariance_max = src->selftune_covariance_max;
    dst->selftune_min_updates = src->selftune_min_updates;
    dst->selftune_zeta = src->selftune_zeta;
    dst->selftune_servo_time = src->selftune_servo_time;
    dst->selftune_kp_min = src->selftune_kp_min;
    dst->selftune_kp_max = src->selftune_kp_max;
    dst->selftune_ki_min = src->selftune_ki_min;
    dst->selftune_ki_max = src->selftune_ki_max;
    dst->selftune_step_max = src->selftune_step_max;
    dst->selftune_prbs_amplitude = src->selftune_prbs_amplitude;
    dst->selftune_prbs_clock = src->selftune_prbs_clock;
}

static gfw_status_t configure_ident(gfw_law_t *law, uint32_t hold)
{
    const gfw_config_t *c = &law->config;
    gfw_ident_params_t p;
    p.register_length = c->ident_register_length;
    p.clock_ticks = c->ident_clock_ticks;
    p.amplitude = c->ident_amplitude;
    p.seed = c->ident_seed;
    p.loop = c->ident_loop;
    p.periods = c->ident_periods;
    p.speed_band = c->ident_speed_band;
    p.fault_mask = GFW_GOVERNOR_FAULT_MASK;
    p.fault_hold = (hold > (uint32_t)INT32_MAX) ? INT32_MAX : (int32_t)hold;
    return gfw_ident_configure(&law->ident, &p, NULL);
}

static gfw_status_t configure_selftune(gfw_law_t *law)
{
    const gfw_config_t *c = &law->config;
    gfw_selftune_params_t p;
    p.enabled = c->selftune_enabled;
    p.period = c->period;
    p.forgetting = c->selftune_forgetting;
    p.decimation = c->selftune_decimation;
    p.excitation_min = c->selftune_excitation_min;
    p.covariance_max = c->selftune_covariance_max;
    p.min_updates = c->selftune_min_updates;
    p.zeta = c->selftune_zeta;
    p.servo_time = c->selftune_servo_time;
    p.kp_min = c->selftune_kp_min;
    p.kp_max = c->selftune_kp_max;
    p.ki_min = c->selftune_ki_min;
    p.ki_max = c->selftune_ki_max;
    p.step_max = c->selftune_step_max;
    p.prbs_amplitude = c->selftune_prbs_amplitude;
    p.prbs_clock = c->selftune_prbs_clock;
    return gfw_selftune_configure(&law->stune, &p, NULL);
}

/* ---- gains and take-over ------------------------------------------------------------------- */

/* _mode_gain_set: the named gain set (GFW_GAINS_*) of a mode. */
static int32_t mode_gain_set(int32_t mode)
{
    int32_t g;
    if (mode == GFW_MODE_GRID_POWER) {
        g = GFW_GAINS_POWER;
    } else if ((mode == GFW_MODE_GRID_OPENING) || (mode == GFW_MODE_GRID_FREQUENCY)) {
        g = GFW_GAINS_GRID;
    } else {
        g = GFW_GAINS_NO_LOAD;
    }
    return g;
}

/* _apply_gains: the one path by which gains reach the active kernel (bumpless). */
static void apply_gains(gfw_law_t *law, int32_t src, gfw_real_t kp, gfw_real_t ti, gfw_real_t td)
{
    const gfw_config_t *c = &law->config;
    gfw_analog_t *an = &law->analog;
    bool applied = true;
    law->gains_src = src;
    if (law->alg == GFW_ALGORITHM_ANALOG) {
        if (src == GFW_GAINS_NO_LOAD) {
            applied = gfw_analog_set_analog(&law->analog_cfg, an, c->no_load_temporary_droop,
                                            c->no_load_dashpot_time, c->no_load_acceleration_time,
                                            an->permanent_droop, c->servo_time, NULL) == GFW_OK;
        } else if (src == GFW_GAINS_POWER) {
            applied = gfw_analog_set_analog(&law->analog_cfg, an, c->power_temporary_droop,
                                            c->power_dashpot_time, c->power_acceleration_time,
                                            an->permanent_droop, c->servo_time, NULL) == GFW_OK;
        } else if (src == GFW_GAINS_GRID) {
            applied = gfw_analog_set_analog(&law->analog_cfg, an, c->temporary_droop,
                                            c->dashpot_time, c->acceleration_time,
                                            an->permanent_droop, c->servo_time, NULL) == GFW_OK;
        } else {
            applied = gfw_analog_set_gains(&law->analog_cfg, an, kp, ti, td);
        }
    } else if (law->alg == GFW_ALGORITHM_POSITIONAL) {
        applied = gpid_pos_set_gains(&law->pos, kp, ti, td) == GPID_OK;
    } else if (law->alg == GFW_ALGORITHM_INCREMENTAL) {
        applied = gpid_inc_set_gains(&law->inc, kp, ti, td) == GPID_OK;
    } else {
        applied = gpid_pse_set_gains(&law->pseudo, kp, ti, td) == GPID_OK;
    }
    if (applied) {
        law->kp = kp;
        law->ti = ti;
        law->td = td;
    }
}

/* _set_gain_set: apply the named set GAINS_NO_LOAD, GAINS_GRID or GAINS_POWER. */
static void set_gain_set(gfw_law_t *law, int32_t src)
{
    const gfw_law_gains_t *g;
    if (src == GFW_GAINS_NO_LOAD) {
        g = &law->nl_gains;
    } else if (src == GFW_GAINS_POWER) {
        g = &law->power_gains;
    } else {
        g = &law->grid_gains;
    }
    apply_gains(law, src, g->kp, g->ti, g->td);
}

/* _take_over: the active kernel continues from the stroke y (pu). */
static void take_over(gfw_law_t *law, gfw_real_t y)
{
    if (law->alg == GFW_ALGORITHM_POSITIONAL) {
        gpid_pos_track(&law->pos, y);
    } else if (law->alg == GFW_ALGORITHM_INCREMENTAL) {
        gpid_inc_track(&law->inc, y);
    } else if (law->alg == GFW_ALGORITHM_PSEUDO_INCREMENTAL) {
        gpid_pse_track(&law->pseudo, y);
    } else {
        gfw_analog_track(&law->analog_cfg, &law->analog, y);
    }
}

static void switch_algorithm(gfw_law_t *law, int32_t alg)
{
    if (alg != law->alg) {
        int32_t src = law->gains_src;
        law->alg = alg;
        if (src == GFW_GAINS_ADAPTIVE) {
            /* the mode's set first, then kept as the table's (its next update re-applies it) */
            set_gain_set(law, mode_gain_set(law->modes.mode));
            apply_gains(law, GFW_GAINS_ADAPTIVE, law->kp, law->ti, law->td);
        } else {
            set_gain_set(law, src);
        }
        take_over(law, law->gate_cmd);
    }
}

/* ---- init, reset, reconfigure -------------------------------------------------------------- */

static void hold_init(gfw_law_hold_t *h, gfw_real_t initial, uint32_t hold_ticks)
{
    h->cfg.initial = initial;
    h->cfg.hold_ticks = hold_ticks;
    (void)gfw_hold_init(&h->s, &h->cfg);
}

/* AnalogPID(0.0, no-load b_t, T_d, T_n, servo_time, T, gate limits) of GovernorLaw(). */
static void analog_params(const gfw_config_t *c, gfw_analog_params_t *ap)
{
    ap->permanent_droop = GFW_R(0.0);
    ap->temporary_droop = c->no_load_temporary_droop;
    ap->dashpot_time = c->no_load_dashpot_time;
    ap->derivative_time = c->no_load_acceleration_time;
    ap->servo_time = c->servo_time;
    ap->period = c->period;
    ap->out_min = c->gate_min;
    ap->out_max = c->gate_max;
    ap->rate_max = c->gate_rate_max;
}

/* ModeMachine(T, ...) of GovernorLaw(). */
static void modes_params(const gfw_config_t *c, gfw_modes_params_t *mp)
{
    mp->period = c->period;
    mp->start_release_speed = c->start_release_speed;
    mp->start_timeout = c->start_timeout;
    mp->stopped_speed = c->stopped_speed;
    mp->load_rejection_power = c->load_rejection_power;
    mp->load_rejection_gate = c->load_rejection_gate;
    mp->load_rejection_band = c->load_rejection_band;
    mp->load_rejection_settle_time = c->load_rejection_settle_time;
    mp->control_mode = c->control_mode;
}

static gfw_status_t build(gfw_law_t *law)
{
    const gfw_config_t *c = &law->config;
    gfw_real_t T = c->period;
    gfw_real_t dfilt;
    gfw_status_t st;
    gfw_law_gains_t g[3];
    uint32_t hold;
    gfw_modes_params_t mp;
    gfw_analog_params_t ap;
    gfw_ramp_config_t rc;
    gfw_opening_limit_config_t oc;

    law->period = T;
    st = derive_gains(c, g);
    law->nl_gains = g[0];
    law->grid_gains = g[1];
    law->power_gains = g[2];
    /* derivative on the speed measurement (filtered, T_f = T_D/N) or, by default, on e(k) */
    dfilt = c->derivative_on_measurement ? c->derivative_filter : GFW_R(0.0);
    if (st == GFW_OK) {
        st = (gpid_pos_init_dm(&law->pos, g[0].kp, g[0].ti, g[0].td, T, c->gate_min, c->gate_max,
                               c->gate_rate_max, dfilt) == GPID_OK) ? GFW_OK : GFW_E_STATE;
    }
    if (st == GFW_OK) {
        st = (gpid_inc_init_dm(&law->inc, g[0].kp, g[0].ti, g[0].td, T, c->gate_min, c->gate_max,
                               c->gate_rate_max, dfilt) == GPID_OK) ? GFW_OK : GFW_E_STATE;
    }
    if (st == GFW_OK) {
        st = (gpid_pse_init_dm(&law->pseudo, g[0].kp, g[0].ti, g[0].td, T, c->gate_min,
                               c->gate_max, c->gate_rate_max, c->follow_band, dfilt) == GPID_OK)
             ? GFW_OK : GFW_E_STATE;
    }
    if (st == GFW_OK) {
        analog_params(c, &ap);
        st = gfw_analog_init(&law->analog_cfg, &law->analog, &ap, NULL);
    }
    law->alg = c->algorithm;
    law->gains_src = GFW_GAINS_NO_LOAD;
    law->kp = g[0].kp;
    law->ti = g[0].ti;
    law->td = g[0].td;
    hold = hold_count(c->signal_loss_time, T);
    hold_init(&law->speed, GFW_R(0.0), hold);
    hold_init(&law->grid, GFW_R(1.0), hold);
    hold_init(&law->gate, GFW_R(0.0), hold);
    hold_init(&law->blade, GFW_R(0.0), hold);
    hold_init(&law->power, GFW_R(0.0), hold);
    hold_init(&law->head, GFW_R(1.0), hold);
    hold_init(&law->pc_in, GFW_R(0.0), 0U);
    hold_init(&law->x0_in, c->freq_setpoint_default, 0U);
    law->fdb.width = c->frequency_dead_band;
    law->adb.width = c->artificial_dead_band;
    rc.period = T;
    if (st == GFW_OK) {
        rc.rate_up = c->freq_setpoint_rate;
        rc.rate_down = c->freq_setpoint_rate;
        rc.initial = c->freq_setpoint_default;
        st = gfw_ramp_init(&law->x0_ramp, &rc, NULL);
    }
    if (st == GFW_OK) {
        rc.rate_up = c->power_setpoint_rate;
        rc.rate_down = c->power_setpoint_rate;
        rc.initial = GFW_R(0.0);
        st = gfw_ramp_init(&law->pc_ramp, &rc, NULL);
    }
    if (st == GFW_OK) {
        oc.limit = GFW_R(0.0);
        oc.rate = c->opening_limit_rate;
        oc.period = T;
        st = gfw_opening_limit_init(&law->opening_limit, &oc, NULL);
    }
    if (st == GFW_OK) {
        law->stroke_cfg.lo = c->gate_min;
        law->stroke_cfg.hi = c->gate_max;
        st = gfw_limiter_init(&law->stroke_limit, &law->stroke_cfg, NULL);
    }
    if (st == GFW_OK) {
        rc.rate_up = c->start_opening_rate;
        rc.rate_down = INFINITY;
        rc.initial = GFW_R(0.0);
        st = gfw_ramp_init(&law->start_ramp, &rc, NULL);
    }
    if (st == GFW_OK) {
        rc.rate_up = INFINITY;
        rc.rate_down = c->normal_stop_rate;
        st = gfw_ramp_init(&law->stop_ramp, &rc, NULL);
    }
    if (st == GFW_OK) {
        modes_params(c, &mp);
        st = gfw_modes_init(&law->modes_cfg, &law->modes, &mp, NULL);
    }
    law->dy_max = c->gate_rate_max * T;
    law->ynl = c->no_load_gate;
    law->yfl = c->full_load_gate;
    law->ylc = GFW_R(0.0);
    law->adaptive_on = c->adaptive_enabled;
    if ((st == GFW_OK) && (c->adaptive_table != NULL)) {
        st = gfw_adaptive_init(&law->adaptive, c->adaptive_table, NULL, NULL);
    }
    if ((st == GFW_OK) && (c->cam != NULL)) {
        st = gfw_cam_init(&law->cam, c->cam, NULL);
    }
    gfw_ident_construct(&law->ident);
    if (st == GFW_OK) {
        st = configure_ident(law, hold);
    }
    gfw_selftune_construct(&law->stune);
    if (st == GFW_OK) {
        st = configure_selftune(law);
    }
    law->staged = law->config;
    law->staged_gains[0] = g[0];
    law->staged_gains[1] = g[1];
    law->staged_gains[2] = g[2];
    law->staged_hold = hold;
    law->reconf_pending = false;
    return st;
}

/* The checks of the blocks GovernorLaw() builds beyond GovernorConfig.validate (the Python raises
 * them from AnalogPID and ModeMachine): the analog structure's difference equation with the
 * no-load set, the mode machine's timeouts in periods. On local records: nothing of the law is
 * written before every check has passed. */
static gfw_status_t check_blocks(const gfw_config_t *c, gfw_config_field_t *f)
{
    gfw_analog_params_t ap;
    gfw_analog_cfg_t acfg;
    gfw_analog_t an;
    gfw_analog_field_t abad = GFW_ANALOG_F_NONE;
    gfw_modes_params_t mp;
    gfw_modes_cfg_t mcfg;
    gfw_modes_t mm;
    gfw_modes_field_t mbad = GFW_MODES_F_NONE;
    gfw_status_t st;
    analog_params(c, &ap);
    st = gfw_analog_init(&acfg, &an, &ap, &abad);
    if (st != GFW_OK) {
        if (abad == GFW_ANALOG_F_DASHPOT_TIME) {
            *f = GFW_CFG_NO_LOAD_DASHPOT_TIME;
        } else if (abad == GFW_ANALOG_F_SERVO_TIME) {
            *f = GFW_CFG_SERVO_TIME;
        } else {
            *f = GFW_CFG_NO_LOAD_TEMPORARY_DROOP;
        }
    } else {
        modes_params(c, &mp);
        st = gfw_modes_init(&mcfg, &mm, &mp, &mbad);
        if (st != GFW_OK) {
            *f = (mbad == GFW_MODES_F_START_TIMEOUT) ? GFW_CFG_START_TIMEOUT
                                                     : GFW_CFG_LOAD_REJECTION_SETTLE_TIME;
        }
    }
    return st;
}

gfw_status_t gfw_law_init(gfw_law_t *law, const gfw_config_t *cfg, gfw_config_field_t *field)
{
    gfw_status_t st = GFW_OK;
    gfw_config_field_t f = GFW_CFG_NONE;
    if ((law == NULL) || (cfg == NULL)) {
        st = GFW_E_NULL;
    } else {
        st = gfw_config_validate(cfg, &f);
        if (st == GFW_OK) {
            st = check_blocks(cfg, &f);
        }
    }
    if (st == GFW_OK) {
        law->config = *cfg;
        st = build(law);
        if (st == GFW_OK) {
            gfw_law_reset(law);
        } else {
            /* cannot happen for a validated record: every block's check is a subset of
             * gfw_config_validate's */
            f = GFW_CFG_NONE;
        }
    }
    name_field(field, f);
    return st;
}

void gfw_law_reset(gfw_law_t *law)
{
    if (law != NULL) {
        gfw_real_t y;
        gpid_pos_reset(&law->pos);
        gpid_inc_reset(&law->inc);
        gpid_pse_reset(&law->pseudo);
        gfw_analog_reset(&law->analog_cfg, &law->analog);
        gfw_modes_reset(&law->modes);
        y = law->config.gate_min;
        law->gate_cmd = y;
        gpid_pos_track(&law->pos, y);
        gpid_inc_track(&law->inc, y);
        gpid_pse_track(&law->pseudo, y);
        gfw_analog_track(&law->analog_cfg, &law->analog, y);
        law->faults = 0U;
        law->latched = 0U;
        law->speed_from_grid = false;
        law->sync = false;
        law->lim_active = false;
        law->cmd_start = false;
        law->cmd_stop = false;
        law->cmd_estop = false;
        law->cmd_reset = false;
        law->cmd_ctrl = 0;
        gfw_opening_limit_reset(&law->opening_limit, GFW_R(0.0));
        gfw_ramp_reset(&law->x0_ramp, law->config.freq_setpoint_default);
        gfw_ramp_reset(&law->pc_ramp, GFW_R(0.0));
        gfw_ident_reset(&law->ident);
        gfw_selftune_reset(&law->stune);
        set_gain_set(law, GFW_GAINS_NO_LOAD);
    }
}

gfw_status_t gfw_law_reconfigure(gfw_law_t *law, const gfw_config_t *cfg,
                                 gfw_config_field_t *field)
{
    gfw_status_t st = GFW_OK;
    gfw_config_field_t f = GFW_CFG_NONE;
    gfw_law_gains_t g[3];
    if ((law == NULL) || (cfg == NULL)) {
        st = GFW_E_NULL;
    } else {
        st = gfw_config_validate(cfg, &f);
        if (st != GFW_OK) {
            /* refused: named by the validation */
        } else if (cfg->period != law->period) {
            st = GFW_E_CONFLICT;        /* the period is fixed at boot */
            f = GFW_CFG_PERIOD;
        } else if ((cfg->adaptive_table == NULL)
                   && (law->adaptive_on || law->config.adaptive_enabled)) {
            st = GFW_E_CONFLICT;        /* switch the table off first */
            f = GFW_CFG_ADAPTIVE_TABLE;
        } else {
            st = derive_gains(cfg, g);
        }
    }
    if (st == GFW_OK) {
        law->reconf_pending = false;    /* the staging record is being written */
        copy_reconfigurable(&law->staged, cfg);
        law->staged_gains[0] = g[0];
        law->staged_gains[1] = g[1];
        law->staged_gains[2] = g[2];
        law->staged_hold = hold_count(cfg->signal_loss_time, law->period);
        law->reconf_pending = true;     /* last: the next tick takes the whole record */
    }
    name_field(field, f);
    return st;
}

bool gfw_law_reconfigure_pending(const gfw_law_t *law)
{
    return (law != NULL) && law->reconf_pending;
}

/* _take_staged: start of a tick, the staged configuration becomes the running one. */
static void take_staged(gfw_law_t *law)
{
    gfw_config_t *c = &law->config;
    const gfw_adaptive_cfg_t *table = c->adaptive_table;
    gfw_selftune_t *stn = &law->stune;
    uint32_t hold;
    law->reconf_pending = false;
    copy_reconfigurable(c, &law->staged);
    if ((c->adaptive_table != NULL) && (c->adaptive_table != table)) {
        /* a new table: its working copies start from its record (a new AdaptiveGainTable) */
        (void)gfw_adaptive_init(&law->adaptive, c->adaptive_table, NULL, NULL);
    }
    law->nl_gains = law->staged_gains[0];
    law->grid_gains = law->staged_gains[1];
    law->power_gains = law->staged_gains[2];
    law->fdb.width = c->frequency_dead_band;
    law->adb.width = c->artificial_dead_band;
    law->pseudo.follow_band = c->follow_band;
    hold = law->staged_hold;
    law->speed.cfg.hold_ticks = hold;
    law->grid.cfg.hold_ticks = hold;
    law->gate.cfg.hold_ticks = hold;
    law->blade.cfg.hold_ticks = hold;
    law->power.cfg.hold_ticks = hold;
    law->head.cfg.hold_ticks = hold;
    law->modes_cfg.start_release_speed = c->start_release_speed;
    law->modes_cfg.stopped_speed = c->stopped_speed;
    law->modes_cfg.load_rejection_power = c->load_rejection_power;
    law->modes_cfg.load_rejection_gate = c->load_rejection_gate;
    law->modes_cfg.load_rejection_band = c->load_rejection_band;
    if (law->gains_src != GFW_GAINS_ADAPTIVE) {   /* the adaptive table sets its own gains */
        set_gain_set(law, law->gains_src);
    }
    /* identification test: settings for the next start (validated with the config) */
    (void)configure_ident(law, hold);
    /* self-tuning: new settings restart the estimator; unchanged ones keep it running */
    if ((stn->enabled != c->selftune_enabled) || (stn->turbine.forgetting != c->selftune_forgetting)
        || ((int64_t)stn->decimation != (int64_t)c->selftune_decimation)
        || (stn->excitation_min != c->selftune_excitation_min)
        || (stn->covariance_max != c->selftune_covariance_max)
        || ((int64_t)stn->min_updates != (int64_t)c->selftune_min_updates)
        || (stn->zeta != c->selftune_zeta) || (stn->servo_time != c->selftune_servo_time)
        || (stn->kp_min != c->selftune_kp_min) || (stn->kp_max != c->selftune_kp_max)
        || (stn->ki_min != c->selftune_ki_min) || (stn->ki_max != c->selftune_ki_max)
        || (stn->step_max != c->selftune_step_max)) {
        (void)configure_selftune(law);
    } else if ((stn->prbs_amplitude != c->selftune_prbs_amplitude)
               || ((int64_t)stn->prbs.clock_ticks != (int64_t)c->selftune_prbs_clock)) {
        (void)gfw_selftune_configure_prbs(stn, c->selftune_prbs_amplitude,
                                          c->selftune_prbs_clock, NULL);
    } else {
        /* unchanged: the estimator keeps running */
    }
}

/* ---- the tick's phases --------------------------------------------------------------------- */

static gfw_real_t hold_update(gfw_law_hold_t *h, gfw_real_t x, bool valid)
{
    return gfw_hold_update(&h->s, &h->cfg, x, valid);
}

/* 1. Inputs: last-good hold of each analog and set point; the input fault bits; Y(k-1). */
static void read_inputs(gfw_law_t *law, const gfw_law_inputs_t *in)
{
    gfw_law_tick_t *tk = &law->tick;
    const gfw_hold_t *sp = &law->speed.s;
    const gfw_hold_t *gr = &law->grid.s;
    const gfw_hold_t *ga = &law->gate.s;
    const gfw_hold_t *bl = &law->blade.s;
    const gfw_hold_t *pw = &law->power.s;
    const gfw_hold_t *hd = &law->head.s;
    const gfw_hold_t *pci = &law->pc_in.s;
    const gfw_hold_t *x0i = &law->x0_in.s;
    uint32_t faults = 0U;
    (void)hold_update(&law->speed, in->speed, in->speed_valid);
    (void)hold_update(&law->grid, in->grid_freq, in->grid_freq_valid);
    (void)hold_update(&law->gate, in->gate, in->gate_valid);
    (void)hold_update(&law->blade, in->blade, in->blade_valid);
    (void)hold_update(&law->power, in->power, in->power_valid);
    (void)hold_update(&law->head, in->head, in->head_valid);
    (void)hold_update(&law->pc_in, in->power_setpoint, in->power_setpoint_valid);
    (void)hold_update(&law->x0_in, in->freq_setpoint, in->freq_setpoint_valid);
    if (sp->nan || gr->nan || ga->nan || bl->nan || pw->nan || hd->nan || pci->nan || x0i->nan) {
        faults |= GFW_FAULT_NAN_INPUT;
    }
    if (sp->lost) {
        faults |= GFW_FAULT_SPEED_SIGNAL;
    }
    if (gr->lost) {
        faults |= GFW_FAULT_GRID_FREQ;
    }
    if (ga->lost) {
        faults |= GFW_FAULT_GATE_FEEDBACK;
    }
    if (bl->lost && (law->config.cam != NULL)) {
        faults |= GFW_FAULT_BLADE_FEEDBACK;
    }
    if (pw->lost) {
        faults |= GFW_FAULT_POWER_SIGNAL;
    }
    if (hd->lost) {
        faults |= GFW_FAULT_HEAD_SIGNAL;
    }
    if (!(pci->ok && x0i->ok)) {
        faults |= GFW_FAULT_SETPOINT;
    }
    if (in->io_faults != 0U) {
        faults |= GFW_FAULT_IO;
    }
    tk->faults = faults;
    tk->breaker = in->breaker_closed;
    tk->y_prev = law->gate_cmd;          /* Y(k-1): the law's own gate command, noise-free */
}

/* 2. Speed measurement X: the unit's, else the grid frequency (breaker closed), else none. */
static void select_speed(gfw_law_t *law)
{
    gfw_law_tick_t *tk = &law->tick;
    const gfw_hold_t *sp = &law->speed.s;
    const gfw_hold_t *gr = &law->grid.s;
    tk->speed_known = true;
    tk->freq_term = true;
    if (!sp->lost) {
        tk->speed = sp->value;
        law->speed_from_grid = false;
    } else if (tk->breaker && !gr->lost) {
        tk->speed = gr->value;
        if (!law->speed_from_grid) {
            law->speed_from_grid = true;
            tk->events |= GFW_EV_SPEED_SOURCE_GRID;
        }
    } else {
        law->speed_from_grid = false;
        tk->speed = sp->value;
        tk->speed_known = false;
        tk->faults |= GFW_FAULT_SPEED_LOST;
        tk->freq_term = false;           /* no frequency term: the droop / power loop holds */
    }
}

/* 3. The pending command (CMD_*) and the DI requests -> this tick's requests. */
static void decode_command(gfw_law_t *law, const gfw_law_inputs_t *in)
{
    gfw_law_tick_t *tk = &law->tick;
    int32_t cmd = in->command;
    int32_t ctrl_req;
    bool reset;
    /* command pulses become one-tick levels so the machine sees an edge */
    law->cmd_start = false;
    law->cmd_stop = false;
    law->cmd_reset = false;
    if (cmd != GFW_CMD_NONE) {
        if (cmd == GFW_CMD_START) {
            law->cmd_start = true;
        } else if (cmd == GFW_CMD_STOP) {
            law->cmd_stop = true;
        } else if (cmd == GFW_CMD_ESTOP) {
            law->cmd_estop = true;       /* latched until a reset */
        } else if (cmd == GFW_CMD_ESTOP_RESET) {
            law->cmd_reset = true;
            law->cmd_estop = false;
        } else if ((GFW_CMD_CONTROL_OPENING <= cmd) && (cmd <= GFW_CMD_CONTROL_FREQUENCY)) {
            law->cmd_ctrl = (cmd - GFW_CMD_CONTROL_OPENING) + GFW_CONTROL_OPENING;
        } else if ((GFW_CMD_ALGORITHM_POSITIONAL <= cmd) && (cmd <= GFW_CMD_ALGORITHM_ANALOG)) {
            int32_t alg = cmd - GFW_CMD_ALGORITHM_POSITIONAL;
            if (alg != law->alg) {
                switch_algorithm(law, alg);
                tk->events |= GFW_EV_ALGORITHM_SWITCH;
            }
        } else if (cmd == GFW_CMD_ADAPTIVE_ON) {
            if (law->config.adaptive_table == NULL) {
                cmd = -1;
            } else {
                law->adaptive_on = true;
            }
        } else if (cmd == GFW_CMD_ADAPTIVE_OFF) {
            law->adaptive_on = false;
        } else if (cmd == GFW_CMD_FAULT_RESET) {
            law->latched = 0U;
        } else if ((cmd == GFW_CMD_IDENT_START) || (cmd == GFW_CMD_IDENT_STOP)) {
            if (!gfw_ident_command(&law->ident, cmd == GFW_CMD_IDENT_START, law->modes.mode)) {
                cmd = -1;
            }
        } else {
            cmd = -1;
        }
        tk->events |= (cmd == -1) ? GFW_EV_COMMAND_REJECTED : GFW_EV_COMMAND_ACCEPTED;
    }
    reset = in->estop_reset_request;
    if (reset) {
        law->cmd_estop = false;          /* a DI reset also clears a commanded estop */
    }
    tk->start = in->start_request || law->cmd_start;
    tk->stop = in->stop_request || law->cmd_stop;
    tk->estop = in->estop_request || law->cmd_estop;
    tk->reset = reset || law->cmd_reset;
    ctrl_req = in->control_mode_request;
    if ((ctrl_req == GFW_CONTROL_NONE) && (law->cmd_ctrl != 0)) {
        ctrl_req = law->cmd_ctrl;
    }
    tk->control_request = ctrl_req;
    law->cmd_ctrl = 0;
}

/* 4. Protections (overspeed, speed lost with the breaker open) and the mode machine. */
static void step_modes(gfw_law_t *law)
{
    gfw_law_tick_t *tk = &law->tick;
    const gfw_config_t *c = &law->config;
    int32_t mode = law->modes.mode;
    gfw_real_t x = tk->speed;
    bool speed_known = tk->speed_known;
    bool running_open;
    gfw_modes_in_t mi;
    if (speed_known && (x > c->overspeed_trip)) {
        law->latched |= GFW_FAULT_OVERSPEED;
    }
    running_open = ((mode == GFW_MODE_STARTING) || (mode == GFW_MODE_NO_LOAD)
                    || (mode == GFW_MODE_LOAD_REJECTION)) && !tk->breaker;
    mi.breaker_closed = tk->breaker;
    mi.start = tk->start;
    mi.stop = tk->stop;
    mi.estop = tk->estop;
    mi.estop_reset = tk->reset;
    mi.control_mode_request = tk->control_request;
    mi.speed = x;
    mi.speed_known = speed_known;
    mi.power = law->power.s.value;
    mi.power_known = !law->power.s.lost;
    mi.gate_cmd = law->gate_cmd;
    mi.freq_setpoint = law->x0_ramp.value;
    mi.trip = (!speed_known && running_open) || (speed_known && (x > c->overspeed_trip));
    mi.start_allowed = speed_known
                       && ((tk->faults & (GFW_FAULT_GATE_FEEDBACK | GFW_FAULT_IO)) == 0U)
                       && (law->latched == 0U);
    (void)gfw_modes_step(&law->modes_cfg, &law->modes, &mi);
    if ((law->modes.events & GFW_EV_START_FAILED) != 0U) {
        law->latched |= GFW_FAULT_START_FAILURE;
    }
    tk->events |= law->modes.events;
    tk->faults |= law->latched;
}

/* 5. A mode change: the new mode's gain set, ramps started from where the unit is, the kernel
 * continuing from the previous gate command (or the measured stroke when the servomotor did not
 * follow). */
static void take_over_on_change(gfw_law_t *law)
{
    gfw_law_tick_t *tk = &law->tick;
    const gfw_config_t *c = &law->config;
    int32_t mode = law->modes.mode;
    gfw_real_t y_prev = tk->y_prev;
    const gfw_hold_t *ga = &law->gate.s;
    gfw_real_t gate = ga->value;
    gfw_real_t y0 = y_prev;
    int32_t gset;
    if (ga->ok && (((gate - y_prev) > c->follow_band) || ((y_prev - gate) > c->follow_band))) {
        y0 = gate;
    }
    gset = mode_gain_set(mode);
    if ((law->gains_src != gset)
        && !((law->gains_src == GFW_GAINS_ADAPTIVE) && (gset != GFW_GAINS_NO_LOAD))) {
        set_gain_set(law, gset);
        tk->events |= GFW_EV_GAINS_CHANGED;
    }
    if (gfw_modes_is_grid(mode)) {
        /* set points start from where the unit is */
        if (mode == GFW_MODE_GRID_POWER) {
            gfw_ramp_reset(&law->pc_ramp, law->power.s.value);
        } else {
            gfw_ramp_reset(&law->pc_ramp, (y0 - law->ynl) / (law->yfl - law->ynl));
        }
    } else if (mode == GFW_MODE_NORMAL_STOP) {
        gfw_ramp_reset(&law->stop_ramp, y0);
    } else {
        /* no set point to start */
    }
    if (mode == GFW_MODE_STARTING) {
        gfw_ramp_reset(&law->start_ramp, y0);
        gfw_opening_limit_reset(&law->opening_limit, c->start_opening);
    } else if ((mode == GFW_MODE_STOPPED) || (mode == GFW_MODE_EMERGENCY_STOP)) {
        gfw_opening_limit_reset(&law->opening_limit, c->gate_min);
    } else {
        /* the limit keeps moving from where it is */
    }
    take_over(law, y0);
    tk->y_prev = y0;
}

/* 6. Set points: X0 (frequency tracking at no load, ramp), Pc (ramp, grid modes) and the opening
 * limit moving toward the mode's target. */
static void set_points(gfw_law_t *law)
{
    gfw_law_tick_t *tk = &law->tick;
    const gfw_config_t *c = &law->config;
    int32_t mode = law->modes.mode;
    const gfw_hold_t *gr = &law->grid.s;
    bool grid_mode = gfw_modes_is_grid(mode);
    bool running;
    bool isolated;
    gfw_real_t x0_target;
    gfw_opening_limit_t *ol = &law->opening_limit;
    if ((mode == GFW_MODE_NO_LOAD) && c->frequency_tracking && !gr->lost
        && (-c->tracking_range <= (gr->value - GFW_R(1.0))) && ((gr->value - GFW_R(1.0)) <= c->tracking_range)) {
        x0_target = gr->value;
    } else if (mode == GFW_MODE_LOAD_REJECTION) {
        x0_target = c->freq_setpoint_default;
    } else {
        x0_target = law->x0_in.s.value;
    }
    tk->x0 = gfw_ramp_step(&law->x0_ramp, x0_target);
    tk->pc = grid_mode ? gfw_ramp_step(&law->pc_ramp, law->pc_in.s.value) : law->pc_ramp.value;
    /* opening limit: the no-load limit belongs to no-load operation only; with the breaker open
     * a unit carrying load is an isolated unit and takes the grid limit */
    running = (mode == GFW_MODE_STARTING) || (mode == GFW_MODE_NO_LOAD) || grid_mode
              || (mode == GFW_MODE_LOAD_REJECTION);
    isolated = (mode == GFW_MODE_NO_LOAD) && (law->power.s.value >= c->load_rejection_power);
    if (mode == GFW_MODE_STARTING) {
        tk->limit = gfw_opening_limit_step(ol, c->start_opening);
    } else if (grid_mode || isolated) {
        tk->limit = gfw_opening_limit_step(ol, c->opening_limit);
    } else if (running) {
        tk->limit = gfw_opening_limit_step(ol, c->no_load_opening_limit);
    } else {
        tk->limit = ol->ramp.value;
    }
    tk->grid_mode = grid_mode;
    tk->running = running;
}

/* 6b. Identification test (start / stop / abort, this tick's PRBS) and the self-tuning governor
 * (power control with the table on and every signal it uses good; its PRBS goes on Pc). */
static void ident_and_selftune(gfw_law_t *law)
{
    gfw_law_tick_t *tk = &law->tick;
    int32_t mode = law->modes.mode;
    gfw_ident_t *idt = &law->ident;
    gfw_selftune_t *stn = &law->stune;
    if (gfw_ident_busy(idt)) {
        tk->events |= gfw_ident_tick(idt, mode, tk->faults, tk->speed, tk->x0, tk->y_prev);
        tk->x0 += idt->x0_offset;
        tk->pc += idt->pc_offset;
    }
    if (stn->enabled) {
        const gfw_hold_t *ga = &law->gate.s;
        const gfw_hold_t *pw = &law->power.s;
        const gfw_hold_t *hd = &law->head.s;
        if ((mode == GFW_MODE_GRID_POWER) && law->adaptive_on && ga->ok && pw->ok && hd->ok
            && ((tk->faults & GFW_GOVERNOR_FAULT_MASK) == 0U) && !gfw_ident_busy(idt)) {
            const gfw_config_t *c = &law->config;
            gfw_real_t head = hd->value;
            gfw_real_t power = pw->value;
            if (gfw_selftune_tick(stn, ga->value, head, power, c->power_droop)) {
                gfw_adaptive_retune(&law->adaptive, c->adaptive_table, head, power,
                                    stn->kp_target, stn->ki_target, stn->step_max, stn->kp_min,
                                    stn->kp_max, stn->ki_min, stn->ki_max);
                tk->events |= GFW_EV_STUNE_RETUNED;
            }
            tk->pc += stn->pc_offset;
        } else {
            gfw_selftune_idle(stn);
        }
    }
}

/* 7. Error e(k) in the regulated modes: the frequency term through the two dead bands, plus the
 * power droop e_p [Pc - P] or the stroke droop b_p [Yc - Y]. */
static void error_signal(gfw_law_t *law)
{
    gfw_law_tick_t *tk = &law->tick;
    const gfw_config_t *c = &law->config;
    int32_t mode = law->modes.mode;
    bool grid_mode = tk->grid_mode;
    gfw_real_t e = GFW_R(0.0);
    gfw_real_t m = GFW_R(0.0);
    bool hold = false;
    bool regulated = (mode == GFW_MODE_NO_LOAD) || (mode == GFW_MODE_LOAD_REJECTION) || grid_mode;
    if (regulated) {
        gfw_real_t x0 = tk->x0;
        gfw_real_t pc = tk->pc;
        gfw_real_t xm = gfw_frequency_dead_band(&law->fdb, x0, tk->speed);
        gfw_real_t ef = GFW_R(0.0);
        gfw_real_t bp = GFW_R(0.0);
        gfw_real_t droop = GFW_R(0.0);
        gfw_real_t ylc;
        if (tk->freq_term) {
            ef = x0 - xm;
            m = -xm;
        }
        if (mode == GFW_MODE_GRID_POWER) {
            ef = gfw_artificial_dead_band(&law->adb, ef);
            droop = c->power_droop * (pc - law->power.s.value);
        } else if (mode == GFW_MODE_GRID_OPENING) {
            ef = gfw_artificial_dead_band(&law->adb, ef);
            bp = c->permanent_droop;
        } else if (mode == GFW_MODE_GRID_FREQUENCY) {
            bp = c->permanent_droop;
        } else {
            /* no load, load rejection: no droop */
        }
        ylc = law->ynl + (pc * (law->yfl - law->ynl));
        law->ylc = ylc;
        if (law->alg == GFW_ALGORITHM_ANALOG) {
            gfw_analog_t *an = &law->analog;
            if (an->permanent_droop != bp) {
                (void)gfw_analog_set_analog(&law->analog_cfg, an, an->temporary_droop,
                                            an->dashpot_time, an->derivative_time, bp,
                                            an->servo_time, NULL);
            }
            an->stroke_setpoint = ylc;
            e = ef + droop;
        } else {
            e = (ef + droop) + (bp * (ylc - tk->y_prev));
        }
        /* gate feedback lost: hold the gate in no-load and grid operation */
        if (law->gate.s.lost && ((mode == GFW_MODE_NO_LOAD) || grid_mode)) {
            hold = true;
        }
    }
    tk->error = e;
    tk->d_input = m;
    tk->hold = hold;
    tk->regulated = regulated;
}

/* 7b. Gains in the regulated modes: the adaptive table's in grid operation with the table on,
 * else back to the mode's named set. */
static void gains(gfw_law_t *law)
{
    gfw_law_tick_t *tk = &law->tick;
    if (!tk->regulated) {
        /* the gains change only while the kernel regulates */
    } else if (tk->grid_mode && law->adaptive_on) {
        const gfw_adaptive_cfg_t *tab = law->config.adaptive_table;
        gfw_adaptive_t *ad = &law->adaptive;
        const gfw_hold_t *pw = &law->power.s;
        if ((tab != NULL) && gfw_adaptive_update(ad, tab, law->head.s.value,
                                                 (!pw->lost) ? pw->value : tk->pc)) {
            if ((law->gains_src != GFW_GAINS_ADAPTIVE) || (ad->kp != law->kp)
                || (ad->ti != law->ti) || (ad->td != law->td)) {
                if (law->gains_src != GFW_GAINS_ADAPTIVE) {
                    tk->events |= GFW_EV_GAINS_CHANGED;
                }
                apply_gains(law, GFW_GAINS_ADAPTIVE, ad->kp, ad->ti, ad->td);
            }
        }
    } else if (law->gains_src == GFW_GAINS_ADAPTIVE) {
        set_gain_set(law, mode_gain_set(law->modes.mode));
        tk->events |= GFW_EV_GAINS_CHANGED;
    } else {
        /* the mode's named set is in use */
    }
}

/* 8. Gate command Y: the mode's own (closed, ramps, held, open-loop test) or the active
 * regulation kernel's; a kernel fault or a non-finite result holds Y. */
static void gate_command(gfw_law_t *law)
{
    gfw_law_tick_t *tk = &law->tick;
    const gfw_config_t *c = &law->config;
    int32_t mode = law->modes.mode;
    gfw_real_t y_prev = tk->y_prev;
    bool kern_fault = false;
    gfw_real_t y;
    if ((mode == GFW_MODE_STOPPED) || (mode == GFW_MODE_EMERGENCY_STOP)) {
        y = c->gate_min;
        take_over(law, y);
    } else if (mode == GFW_MODE_NORMAL_STOP) {
        y = gfw_ramp_step(&law->stop_ramp, c->gate_min);
        take_over(law, y);
    } else if (mode == GFW_MODE_STARTING) {
        y = gfw_ramp_step(&law->start_ramp, c->start_opening);
        take_over(law, y);
    } else if (tk->hold) {
        y = y_prev;
        take_over(law, y);
    } else if (law->ident.state == GFW_IDENT_OPEN_LOOP) {
        y = gfw_ident_gate(&law->ident, y_prev, law->dy_max);  /* held opening + PRBS */
        take_over(law, y);
    } else {
        gfw_real_t e = tk->error;
        gfw_real_t m = tk->d_input;
        if (law->alg == GFW_ALGORITHM_POSITIONAL) {
            y = gpid_pos_step_dm(&law->pos, e, m);
            kern_fault = law->pos.core.fault;
        } else if (law->alg == GFW_ALGORITHM_INCREMENTAL) {
            (void)gpid_inc_step_dm(&law->inc, e, m);
            y = law->inc.accumulator;
            kern_fault = law->inc.core.fault;
        } else if (law->alg == GFW_ALGORITHM_PSEUDO_INCREMENTAL) {
            const gfw_hold_t *ga = &law->gate.s;
            gfw_real_t ym = ga->ok ? ga->value : y_prev;
            y = ym + gpid_pse_step_dm(&law->pseudo, e, ym, m);
            kern_fault = law->pseudo.y0.core.fault;
        } else {
            /* the opening limit is an end stop of the analog servomotor */
            gfw_real_t limit = tk->limit;
            law->analog_cfg.out_max = (limit < c->gate_max) ? limit : c->gate_max;
            y = gfw_analog_step(&law->analog_cfg, &law->analog, e);
            kern_fault = law->analog.fault;
        }
    }
    if (kern_fault || ((y - y) != GFW_R(0.0))) {
        tk->faults |= GFW_FAULT_KERNEL;
        if ((y - y) != GFW_R(0.0)) {
            y = y_prev;
            take_over(law, y);
        }
    }
    tk->gate_cmd = y;
}

/* 9. Opening limit (running modes) and the stroke limits; no wind-up behind the limit. */
static void limit_output(gfw_law_t *law)
{
    gfw_law_tick_t *tk = &law->tick;
    gfw_real_t y = tk->gate_cmd;
    bool lim_hit = false;
    if (tk->running) {
        y = gfw_opening_limit_apply(&law->opening_limit, y);
        lim_hit = law->opening_limit.active;
    }
    y = gfw_limiter_apply(&law->stroke_limit, &law->stroke_cfg, y);
    if (lim_hit && tk->regulated && !tk->hold && (law->alg != GFW_ALGORITHM_ANALOG)) {
        take_over(law, y);               /* no wind-up behind the opening limit */
    }
    if (lim_hit && !law->lim_active) {
        tk->events |= GFW_EV_OPENING_LIMIT;
    }
    law->lim_active = lim_hit;
    law->gate_cmd = y;
}

/* 10. Runner-blade command from the Kaplan cam (0 for a Francis unit). */
static void kaplan_cam(gfw_law_t *law)
{
    gfw_law_tick_t *tk = &law->tick;
    const gfw_cam_config_t *cam = law->config.cam;
    if (cam != NULL) {
        const gfw_hold_t *ga = &law->gate.s;
        tk->blade_cmd = gfw_cam_blade(&law->cam, cam, ga->ok ? ga->value : law->gate_cmd,
                                      law->head.s.value);
    } else {
        tk->blade_cmd = GFW_R(0.0);
    }
}

/* 11. DO bits, sync permit, fault and event words into the output record. */
static const gfw_law_outputs_t *publish(gfw_law_t *law)
{
    const gfw_law_tick_t *tk = &law->tick;
    const gfw_config_t *c = &law->config;
    uint32_t faults = tk->faults;
    uint32_t ev = tk->events;
    int32_t mode = law->modes.mode;
    gfw_real_t x = tk->speed;
    const gfw_hold_t *gr = &law->grid.s;
    gfw_law_outputs_t *out = &law->out;
    bool gfault;
    bool sync = (mode == GFW_MODE_NO_LOAD) && law->speed.s.ok && !gr->lost
                && (-c->sync_window < (x - gr->value)) && ((x - gr->value) < c->sync_window)
                && ((faults & GFW_GOVERNOR_FAULT_MASK) == 0U);
    if (sync && !law->sync) {
        ev |= GFW_EV_SYNC_PERMIT;
    }
    law->sync = sync;
    if ((faults & ~law->faults) != 0U) {
        ev |= GFW_EV_FAULT_RAISED;
    }
    if ((law->faults & ~faults) != 0U) {
        ev |= GFW_EV_FAULT_CLEARED;
    }
    law->faults = faults;
    gfault = (faults & GFW_GOVERNOR_FAULT_MASK) != 0U;

    out->gate_cmd = law->gate_cmd;
    out->blade_cmd = tk->blade_cmd;
    out->emergency_shutdown = mode == GFW_MODE_EMERGENCY_STOP;
    out->speed_relay_95 = tk->speed_known && (x > c->speed_relay_high);
    out->speed_relay_5 = tk->speed_known && (x < c->speed_relay_low);
    out->governor_fault = gfault;
    out->ready = !gfault && (mode != GFW_MODE_EMERGENCY_STOP);
    out->sync_permit = sync;
    out->mode = mode;
    out->control_mode = law->modes.control_mode;
    out->algorithm = law->alg;
    out->error = tk->error;
    out->speed = x;
    out->freq_setpoint = tk->x0;
    out->power_setpoint = tk->pc;
    out->opening_limit = tk->limit;
    out->kp = law->kp;
    out->ti = law->ti;
    out->td = law->td;
    out->faults = faults;
    out->events = ev;
    out->ident_test = law->ident.state;
    return out;
}

const gfw_law_outputs_t *gfw_law_step(gfw_law_t *law, const gfw_law_inputs_t *in)
{
    const gfw_law_outputs_t *out = NULL;
    if ((law != NULL) && (in != NULL)) {
        gfw_law_tick_t *tk = &law->tick;
        tk->events = 0U;
        if (law->reconf_pending) {
            take_staged(law);
            tk->events = GFW_EV_RECONFIGURED;
        }
        read_inputs(law, in);
        select_speed(law);
        decode_command(law, in);
        step_modes(law);
        if (law->modes.changed) {
            take_over_on_change(law);
        }
        set_points(law);
        ident_and_selftune(law);
        error_signal(law);
        gains(law);
        gate_command(law);
        limit_output(law);
        kaplan_cam(law);
        out = publish(law);
    }
    return out;
}
