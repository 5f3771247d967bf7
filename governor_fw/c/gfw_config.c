/* gfw_config.c -- the control law's configuration record and its validation (mirrors
 * governor_fw/control/config.py, GovernorConfig.validate, check for check in its order; the
 * adaptive table is checked by gfw_adaptive_validate, the cam by gfw_cam_config_check, the
 * gain sets derived by gfw_analog_to_pid, as config.py calls analog.py). */
#include "gfw_config.h"

#include <math.h>
#include <stddef.h>

#define INF ((gfw_real_t)INFINITY)

/* The first refusal of a validation: later checks do nothing once one has refused. */
typedef struct {
    gfw_status_t status;
    gfw_config_field_t field;
} verdict_t;

static bool pending(const verdict_t *vd)
{
    return vd->status == GFW_OK;
}

static void refuse(verdict_t *vd, gfw_config_field_t f, gfw_status_t st)
{
    if (pending(vd)) {
        vd->status = st;
        vd->field = f;
    }
}

/* validate()'s num(): finite, and lo <= v (lo < v when open_lo) and v <= hi. */
static void num(verdict_t *vd, gfw_config_field_t f, gfw_real_t v, gfw_real_t lo, gfw_real_t hi, bool open_lo)
{
    if (pending(vd)) {
        if (isfinite(v) == 0) {
            refuse(vd, f, GFW_E_NOT_FINITE);
        } else if ((open_lo ? (v <= lo) : (v < lo)) || (v > hi)) {
            refuse(vd, f, GFW_E_RANGE);
        } else {
            /* accepted */
        }
    }
}

/* validate()'s integer ranges: lo <= v <= hi. */
static void integer(verdict_t *vd, gfw_config_field_t f, int32_t v, int32_t lo, int32_t hi)
{
    if (pending(vd) && ((v < lo) || (v > hi))) {
        refuse(vd, f, GFW_E_RANGE);
    }
}

/* validate()'s gain_set(): the set (b_t, T_d, T_n) must give the kernels finite gains
 * (gfw_analog_to_pid refuses Kp or T_D overflowing, naming b_t or T_n) and finite coefficients
 * KI = Kp T / (2 T_I), KD = Kp T_D / T (pid.py's pid_coefficients). */
static void gain_set(verdict_t *vd, gfw_real_t period, gfw_real_t bt, gfw_real_t td, gfw_real_t tn,
                     gfw_config_field_t f_bt, gfw_config_field_t f_tn)
{
    if (pending(vd)) {
        if ((bt * td) == GFW_R(0.0)) {
            refuse(vd, f_bt, GFW_E_RANGE);
        } else {
            gfw_real_t kp = GFW_R(0.0);
            gfw_real_t ti = GFW_R(0.0);
            gfw_real_t t_d = GFW_R(0.0);
            gfw_analog_field_t bad = GFW_ANALOG_F_NONE;
            if (gfw_analog_to_pid(bt, td, tn, &kp, &ti, &t_d, &bad) != GFW_OK) {
                refuse(vd, (bad == GFW_ANALOG_F_DERIVATIVE_TIME) ? f_tn : f_bt, GFW_E_RANGE);
            } else {
                gfw_real_t ki = (ti == INF) ? GFW_R(0.0) : ((kp * period) / (GFW_R(2.0) * ti));
                gfw_real_t kd = (kp * t_d) / period;
                if ((isfinite(kp) == 0) || (isfinite(ki) == 0)) {
                    refuse(vd, f_bt, GFW_E_RANGE);
                } else if ((isfinite(ti) == 0) || (isfinite(t_d) == 0) || (isfinite(kd) == 0)) {
                    refuse(vd, f_tn, GFW_E_RANGE);
                } else {
                    /* accepted */
                }
            }
        }
    }
}

gfw_status_t gfw_config_validate(const gfw_config_t *c, gfw_config_field_t *field)
{
    verdict_t vd;
    vd.status = GFW_OK;
    vd.field = GFW_CFG_NONE;
    if (c == NULL) {
        vd.status = GFW_E_NULL;
    } else {
        num(&vd, GFW_CFG_PERIOD, c->period, GFW_R(0.0), GFW_R(1.0), true);
        if ((c->algorithm < 0) || (c->algorithm > 3)) {
            refuse(&vd, GFW_CFG_ALGORITHM, GFW_E_RANGE);
        }
        num(&vd, GFW_CFG_TEMPORARY_DROOP, c->temporary_droop, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_NO_LOAD_TEMPORARY_DROOP, c->no_load_temporary_droop, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_DASHPOT_TIME, c->dashpot_time, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_NO_LOAD_DASHPOT_TIME, c->no_load_dashpot_time, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_POWER_TEMPORARY_DROOP, c->power_temporary_droop, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_POWER_DASHPOT_TIME, c->power_dashpot_time, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_SERVO_TIME, c->servo_time, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_GATE_RATE_MAX, c->gate_rate_max, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_OPENING_LIMIT_RATE, c->opening_limit_rate, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_FOLLOW_BAND, c->follow_band, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_START_OPENING_RATE, c->start_opening_rate, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_START_TIMEOUT, c->start_timeout, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_NORMAL_STOP_RATE, c->normal_stop_rate, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_FREQ_SETPOINT_RATE, c->freq_setpoint_rate, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_POWER_SETPOINT_RATE, c->power_setpoint_rate, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_LOAD_REJECTION_BAND, c->load_rejection_band, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_SIGNAL_LOSS_TIME, c->signal_loss_time, GFW_R(0.0), INF, true);
        num(&vd, GFW_CFG_ACCELERATION_TIME, c->acceleration_time, GFW_R(0.0), INF, false);
        num(&vd, GFW_CFG_NO_LOAD_ACCELERATION_TIME, c->no_load_acceleration_time, GFW_R(0.0), INF, false);
        num(&vd, GFW_CFG_POWER_ACCELERATION_TIME, c->power_acceleration_time, GFW_R(0.0), INF, false);
        num(&vd, GFW_CFG_PERMANENT_DROOP, c->permanent_droop, GFW_R(0.0), GFW_R(0.5), false);
        num(&vd, GFW_CFG_POWER_DROOP, c->power_droop, GFW_R(0.0), GFW_R(0.5), false);
        num(&vd, GFW_CFG_FREQUENCY_DEAD_BAND, c->frequency_dead_band, GFW_R(0.0), GFW_R(0.1), false);
        num(&vd, GFW_CFG_ARTIFICIAL_DEAD_BAND, c->artificial_dead_band, GFW_R(0.0), GFW_R(0.1), false);
        num(&vd, GFW_CFG_TRACKING_RANGE, c->tracking_range, GFW_R(0.0), GFW_R(0.1), false);
        num(&vd, GFW_CFG_SYNC_WINDOW, c->sync_window, GFW_R(0.0), GFW_R(0.1), false);
        num(&vd, GFW_CFG_GATE_MIN, c->gate_min, GFW_R(0.0), GFW_R(1.0), false);
        num(&vd, GFW_CFG_GATE_MAX, c->gate_max, GFW_R(0.0), GFW_R(1.0), false);
        num(&vd, GFW_CFG_OPENING_LIMIT, c->opening_limit, GFW_R(0.0), GFW_R(1.0), false);
        num(&vd, GFW_CFG_NO_LOAD_OPENING_LIMIT, c->no_load_opening_limit, GFW_R(0.0), GFW_R(1.0), false);
        num(&vd, GFW_CFG_START_OPENING, c->start_opening, GFW_R(0.0), GFW_R(1.0), false);
        num(&vd, GFW_CFG_NO_LOAD_GATE, c->no_load_gate, GFW_R(0.0), GFW_R(1.0), false);
        num(&vd, GFW_CFG_FULL_LOAD_GATE, c->full_load_gate, GFW_R(0.0), GFW_R(1.0), false);
        num(&vd, GFW_CFG_LOAD_REJECTION_GATE, c->load_rejection_gate, GFW_R(0.0), GFW_R(1.0), false);
        if (pending(&vd) && (c->gate_min >= c->gate_max)) {
            refuse(&vd, GFW_CFG_GATE_MAX, GFW_E_CONFLICT);
        }
        if (pending(&vd) && (c->no_load_gate >= c->full_load_gate)) {
            refuse(&vd, GFW_CFG_FULL_LOAD_GATE, GFW_E_CONFLICT);
        }
        num(&vd, GFW_CFG_START_RELEASE_SPEED, c->start_release_speed, GFW_R(0.0), GFW_R(1.5), false);
        num(&vd, GFW_CFG_STOPPED_SPEED, c->stopped_speed, GFW_R(0.0), GFW_R(1.5), false);
        num(&vd, GFW_CFG_SPEED_RELAY_HIGH, c->speed_relay_high, GFW_R(0.0), GFW_R(1.5), false);
        num(&vd, GFW_CFG_SPEED_RELAY_LOW, c->speed_relay_low, GFW_R(0.0), GFW_R(1.5), false);
        num(&vd, GFW_CFG_LOAD_REJECTION_POWER, c->load_rejection_power, GFW_R(0.0), GFW_R(1.5), false);
        num(&vd, GFW_CFG_OVERSPEED_TRIP, c->overspeed_trip, GFW_R(1.0), GFW_R(2.0), true);
        num(&vd, GFW_CFG_FREQ_SETPOINT_DEFAULT, c->freq_setpoint_default, GFW_R(0.8), GFW_R(1.2), false);
        num(&vd, GFW_CFG_LOAD_REJECTION_SETTLE_TIME, c->load_rejection_settle_time, GFW_R(0.0), INF, false);
        /* each gain set: finite gains and kernel coefficients at this period */
        gain_set(&vd, c->period, c->temporary_droop, c->dashpot_time, c->acceleration_time,
                 GFW_CFG_TEMPORARY_DROOP, GFW_CFG_ACCELERATION_TIME);
        gain_set(&vd, c->period, c->power_temporary_droop, c->power_dashpot_time,
                 c->power_acceleration_time, GFW_CFG_POWER_TEMPORARY_DROOP,
                 GFW_CFG_POWER_ACCELERATION_TIME);
        gain_set(&vd, c->period, c->no_load_temporary_droop, c->no_load_dashpot_time,
                 c->no_load_acceleration_time, GFW_CFG_NO_LOAD_TEMPORARY_DROOP,
                 GFW_CFG_NO_LOAD_ACCELERATION_TIME);
        /* the derivative on the stroke droop: b_p Kp T_D / T < 1/2 (config.py says why) */
        if (pending(&vd)) {
            gfw_real_t kp = GFW_R(0.0);
            gfw_real_t ti = GFW_R(0.0);
            gfw_real_t t_d = GFW_R(0.0);
            gfw_real_t a;
            (void)gfw_analog_to_pid(c->temporary_droop, c->dashpot_time, c->acceleration_time,
                                    &kp, &ti, &t_d, NULL);
            a = ((c->permanent_droop * kp) * t_d) / c->period;
            if ((a >= GFW_R(0.5)) && (!c->derivative_on_measurement)) {
                refuse(&vd, GFW_CFG_ACCELERATION_TIME, GFW_E_CONFLICT);
            }
        }
        if (pending(&vd) && (c->start_release_speed <= c->stopped_speed)) {
            refuse(&vd, GFW_CFG_START_RELEASE_SPEED, GFW_E_CONFLICT);
        }
        if ((c->control_mode < 1) || (c->control_mode > 3)) {
            refuse(&vd, GFW_CFG_CONTROL_MODE, GFW_E_RANGE);
        }
        num(&vd, GFW_CFG_DERIVATIVE_FILTER, c->derivative_filter, GFW_R(1.0), GFW_R(100.0), false);
        /* frequency_tracking, adaptive_enabled, derivative_on_measurement: bool by type */
        if ((c->adaptive_table != NULL)
                && (gfw_adaptive_validate(c->adaptive_table, NULL, NULL) != GFW_OK)) {
            refuse(&vd, GFW_CFG_ADAPTIVE_TABLE, GFW_E_RANGE);
        }
        if (c->adaptive_enabled && (c->adaptive_table == NULL)) {
            refuse(&vd, GFW_CFG_ADAPTIVE_ENABLED, GFW_E_CONFLICT);
        }
        if ((c->cam != NULL) && (gfw_cam_config_check(c->cam, NULL) != GFW_OK)) {
            refuse(&vd, GFW_CFG_CAM, GFW_E_RANGE);
        }
        integer(&vd, GFW_CFG_IDENT_REGISTER_LENGTH, c->ident_register_length, 3, 16);
        integer(&vd, GFW_CFG_IDENT_CLOCK_TICKS, c->ident_clock_ticks, 1, 10000);
        integer(&vd, GFW_CFG_IDENT_SEED, c->ident_seed, 1, 65535);
        integer(&vd, GFW_CFG_IDENT_LOOP, c->ident_loop, 0, 1);
        integer(&vd, GFW_CFG_IDENT_PERIODS, c->ident_periods, 0, 10000);
        if (pending(&vd)) {
            const uint32_t span = (uint32_t)1U << (uint32_t)c->ident_register_length;  /* 3..16 bits */
            if (c->ident_seed >= (int32_t)span) {
                refuse(&vd, GFW_CFG_IDENT_SEED, GFW_E_CONFLICT);
            }
        }
        num(&vd, GFW_CFG_IDENT_AMPLITUDE, c->ident_amplitude, GFW_R(0.0), GFW_R(0.2), true);
        num(&vd, GFW_CFG_IDENT_SPEED_BAND, c->ident_speed_band, GFW_R(0.0), GFW_R(0.5), true);
        /* selftune_enabled: bool by type */
        integer(&vd, GFW_CFG_SELFTUNE_DECIMATION, c->selftune_decimation, 1, 100);
        integer(&vd, GFW_CFG_SELFTUNE_MIN_UPDATES, c->selftune_min_updates, 1, 100000);
        integer(&vd, GFW_CFG_SELFTUNE_PRBS_CLOCK, c->selftune_prbs_clock, 1, 10000);
        num(&vd, GFW_CFG_SELFTUNE_FORGETTING, c->selftune_forgetting, GFW_R(0.9), GFW_R(1.0), false);
        num(&vd, GFW_CFG_SELFTUNE_EXCITATION_MIN, c->selftune_excitation_min, GFW_R(0.0), GFW_R(1.0), true);
        num(&vd, GFW_CFG_SELFTUNE_COVARIANCE_MAX, c->selftune_covariance_max, GFW_R(0.0), GFW_R(100.0), true);
        num(&vd, GFW_CFG_SELFTUNE_ZETA, c->selftune_zeta, GFW_R(0.0), GFW_R(1.0), true);
        num(&vd, GFW_CFG_SELFTUNE_SERVO_TIME, c->selftune_servo_time, GFW_R(0.0), GFW_R(10.0), true);
        num(&vd, GFW_CFG_SELFTUNE_KP_MIN, c->selftune_kp_min, GFW_R(0.0), GFW_R(100.0), true);
        num(&vd, GFW_CFG_SELFTUNE_KP_MAX, c->selftune_kp_max, GFW_R(0.0), GFW_R(100.0), true);
        num(&vd, GFW_CFG_SELFTUNE_KI_MIN, c->selftune_ki_min, GFW_R(0.0), GFW_R(100.0), true);
        num(&vd, GFW_CFG_SELFTUNE_KI_MAX, c->selftune_ki_max, GFW_R(0.0), GFW_R(100.0), true);
        if (pending(&vd) && (c->selftune_kp_max < c->selftune_kp_min)) {
            refuse(&vd, GFW_CFG_SELFTUNE_KP_MAX, GFW_E_CONFLICT);
        }
        if (pending(&vd) && (c->selftune_ki_max < c->selftune_ki_min)) {
            refuse(&vd, GFW_CFG_SELFTUNE_KI_MAX, GFW_E_CONFLICT);
        }
        num(&vd, GFW_CFG_SELFTUNE_STEP_MAX, c->selftune_step_max, GFW_R(0.0), GFW_R(1.0), true);
        num(&vd, GFW_CFG_SELFTUNE_PRBS_AMPLITUDE, c->selftune_prbs_amplitude, GFW_R(0.0), GFW_R(0.1), false);
    }
    if (field != NULL) {
        *field = vd.field;
    }
    return vd.status;
}

const char *gfw_config_field_name(gfw_config_field_t f)
{
    static const char *const names[GFW_CFG_FIELD_COUNT] = {
        "period",
        "algorithm",
        "temporary_droop",
        "dashpot_time",
        "acceleration_time",
        "power_temporary_droop",
        "power_dashpot_time",
        "power_acceleration_time",
        "no_load_temporary_droop",
        "no_load_dashpot_time",
        "no_load_acceleration_time",
        "servo_time",
        "derivative_on_measurement",
        "derivative_filter",
        "permanent_droop",
        "power_droop",
        "frequency_dead_band",
        "artificial_dead_band",
        "gate_min",
        "gate_max",
        "gate_rate_max",
        "opening_limit",
        "no_load_opening_limit",
        "opening_limit_rate",
        "follow_band",
        "start_opening",
        "start_opening_rate",
        "start_release_speed",
        "start_timeout",
        "normal_stop_rate",
        "stopped_speed",
        "speed_relay_high",
        "speed_relay_low",
        "overspeed_trip",
        "no_load_gate",
        "full_load_gate",
        "freq_setpoint_default",
        "freq_setpoint_rate",
        "power_setpoint_rate",
        "frequency_tracking",
        "tracking_range",
        "sync_window",
        "control_mode",
        "load_rejection_power",
        "load_rejection_gate",
        "load_rejection_band",
        "load_rejection_settle_time",
        "signal_loss_time",
        "adaptive_enabled",
        "adaptive_table",
        "cam",
        "ident_register_length",
        "ident_clock_ticks",
        "ident_amplitude",
        "ident_seed",
        "ident_loop",
        "ident_periods",
        "ident_speed_band",
        "selftune_enabled",
        "selftune_forgetting",
        "selftune_decimation",
        "selftune_excitation_min",
        "selftune_covariance_max",
        "selftune_min_updates",
        "selftune_zeta",
        "selftune_servo_time",
        "selftune_kp_min",
        "selftune_kp_max",
        "selftune_ki_min",
        "selftune_ki_max",
        "selftune_step_max",
        "selftune_prbs_amplitude",
        "selftune_prbs_clock"
    };
    const char *out = "";
    if ((uint32_t)f < (uint32_t)GFW_CFG_FIELD_COUNT) {   /* one unsigned compare: a negative value wraps past the count */
        out = names[f];
    }
    return out;
}

bool gfw_config_field_reconfigurable(gfw_config_field_t f)
{
    static const bool reconfigurable[GFW_CFG_FIELD_COUNT] = {
        false   /* period */,
        false   /* algorithm */,
        true   /* temporary_droop */,
        true   /* dashpot_time */,
        true   /* acceleration_time */,
        true   /* power_temporary_droop */,
        true   /* power_dashpot_time */,
        true   /* power_acceleration_time */,
        true   /* no_load_temporary_droop */,
        true   /* no_load_dashpot_time */,
        true   /* no_load_acceleration_time */,
        true   /* servo_time */,
        false   /* derivative_on_measurement */,
        false   /* derivative_filter */,
        true   /* permanent_droop */,
        true   /* power_droop */,
        true   /* frequency_dead_band */,
        true   /* artificial_dead_band */,
        false   /* gate_min */,
        false   /* gate_max */,
        false   /* gate_rate_max */,
        true   /* opening_limit */,
        true   /* no_load_opening_limit */,
        false   /* opening_limit_rate */,
        true   /* follow_band */,
        true   /* start_opening */,
        false   /* start_opening_rate */,
        true   /* start_release_speed */,
        false   /* start_timeout */,
        false   /* normal_stop_rate */,
        true   /* stopped_speed */,
        true   /* speed_relay_high */,
        true   /* speed_relay_low */,
        true   /* overspeed_trip */,
        false   /* no_load_gate */,
        false   /* full_load_gate */,
        true   /* freq_setpoint_default */,
        false   /* freq_setpoint_rate */,
        false   /* power_setpoint_rate */,
        true   /* frequency_tracking */,
        true   /* tracking_range */,
        true   /* sync_window */,
        false   /* control_mode */,
        true   /* load_rejection_power */,
        true   /* load_rejection_gate */,
        true   /* load_rejection_band */,
        false   /* load_rejection_settle_time */,
        true   /* signal_loss_time */,
        false   /* adaptive_enabled */,
        true   /* adaptive_table */,
        false   /* cam */,
        true   /* ident_register_length */,
        true   /* ident_clock_ticks */,
        true   /* ident_amplitude */,
        true   /* ident_seed */,
        true   /* ident_loop */,
        true   /* ident_periods */,
        true   /* ident_speed_band */,
        true   /* selftune_enabled */,
        true   /* selftune_forgetting */,
        true   /* selftune_decimation */,
        true   /* selftune_excitation_min */,
        true   /* selftune_covariance_max */,
        true   /* selftune_min_updates */,
        true   /* selftune_zeta */,
        true   /* selftune_servo_time */,
        true   /* selftune_kp_min */,
        true   /* selftune_kp_max */,
        true   /* selftune_ki_min */,
        true   /* selftune_ki_max */,
        true   /* selftune_step_max */,
        true   /* selftune_prbs_amplitude */,
        true   /* selftune_prbs_clock */
    };
    bool out = false;
    if ((uint32_t)f < (uint32_t)GFW_CFG_FIELD_COUNT) {   /* one unsigned compare: a negative value wraps past the count */
        out = reconfigurable[f];
    }
    return out;
}

bool gfw_config_field_selftune(gfw_config_field_t f)
{
    return ((int32_t)f >= (int32_t)GFW_CFG_SELFTUNE_ENABLED)
        && ((int32_t)f <= (int32_t)GFW_CFG_SELFTUNE_PRBS_CLOCK);
}

void gfw_config_defaults(gfw_config_t *c)
{
    if (c != NULL) {
        c->period = GFW_R(0.02);
        c->algorithm = 0;
        c->temporary_droop = GFW_R(0.5);
        c->dashpot_time = GFW_R(5.0);
        c->acceleration_time = GFW_R(0.0);
        c->power_temporary_droop = GFW_R(0.125);
        c->power_dashpot_time = GFW_R(1.0);
        c->power_acceleration_time = GFW_R(0.0);
        c->no_load_temporary_droop = GFW_R(0.5);
        c->no_load_dashpot_time = GFW_R(5.0);
        c->no_load_acceleration_time = GFW_R(0.5);
        c->servo_time = GFW_R(0.1);
        c->derivative_on_measurement = false;
        c->derivative_filter = GFW_R(8.0);
        c->permanent_droop = GFW_R(0.04);
        c->power_droop = GFW_R(0.04);
        c->frequency_dead_band = GFW_R(0.0);
        c->artificial_dead_band = GFW_R(0.0);
        c->gate_min = GFW_R(0.0);
        c->gate_max = GFW_R(1.0);
        c->gate_rate_max = GFW_R(1.0);
        c->opening_limit = GFW_R(1.0);
        c->no_load_opening_limit = GFW_R(0.35);
        c->opening_limit_rate = GFW_R(0.1);
        c->follow_band = GFW_R(0.05);
        c->start_opening = GFW_R(0.25);
        c->start_opening_rate = GFW_R(0.05);
        c->start_release_speed = GFW_R(0.9);
        c->start_timeout = GFW_R(120.0);
        c->normal_stop_rate = GFW_R(0.05);
        c->stopped_speed = GFW_R(0.05);
        c->speed_relay_high = GFW_R(0.95);
        c->speed_relay_low = GFW_R(0.05);
        c->overspeed_trip = GFW_R(1.45);
        c->no_load_gate = GFW_R(0.12);
        c->full_load_gate = GFW_R(0.95);
        c->freq_setpoint_default = GFW_R(1.0);
        c->freq_setpoint_rate = GFW_R(0.01);
        c->power_setpoint_rate = GFW_R(0.02);
        c->frequency_tracking = true;
        c->tracking_range = GFW_R(0.05);
        c->sync_window = GFW_R(0.002);
        c->control_mode = 1;
        c->load_rejection_power = GFW_R(0.05);
        c->load_rejection_gate = GFW_R(0.2);
        c->load_rejection_band = GFW_R(0.01);
        c->load_rejection_settle_time = GFW_R(2.0);
        c->signal_loss_time = GFW_R(0.1);
        c->adaptive_enabled = false;
        c->adaptive_table = NULL;
        c->cam = NULL;
        c->ident_register_length = 7;
        c->ident_clock_ticks = 5;
        c->ident_amplitude = GFW_R(0.02);
        c->ident_seed = 1;
        c->ident_loop = 0;
        c->ident_periods = 3;
        c->ident_speed_band = GFW_R(0.05);
        c->selftune_enabled = false;
        c->selftune_forgetting = GFW_R(0.98);
        c->selftune_decimation = 5;
        c->selftune_excitation_min = GFW_R(1e-06);
        c->selftune_covariance_max = GFW_R(0.01);
        c->selftune_min_updates = 20;
        c->selftune_zeta = GFW_R(0.8);
        c->selftune_servo_time = GFW_R(0.55);
        c->selftune_kp_min = GFW_R(0.2);
        c->selftune_kp_max = GFW_R(20.0);
        c->selftune_ki_min = GFW_R(0.2);
        c->selftune_ki_max = GFW_R(40.0);
        c->selftune_step_max = GFW_R(0.05);
        c->selftune_prbs_amplitude = GFW_R(0.0);
        c->selftune_prbs_clock = 25;
    }
}
