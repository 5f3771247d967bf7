/* gfw_tuning.h -- mirrors governor_fw/control/tuning.py: the tuning rule of the grid-connected
 * power loop, from the unit's stroke -> power model P/y = K (1 - T_z s) / (1 + tau s) to PI gains
 * (the PI zero on the column pole, T_I = tau; the loop gain k = e_p K Kp / tau that closes the
 * remaining loop k (1 - T_z s) / (s (1 + T_y s)) with the damping ratio zeta). Pure formulas,
 * no state; the self-tuning governor (gfw_selftune) calls gfw_tuning_power_loop_gain.
 */
#ifndef GFW_TUNING_H
#define GFW_TUNING_H

#include "gfw_types.h"

/* The argument gfw_tuning_power_pi_gains refuses (the name tuning.py puts after
 * "power_pi_gains " in its ValueError). */
typedef enum {
    GFW_TUNING_F_NONE = 0,
    GFW_TUNING_F_GAIN,          /* "gain" */
    GFW_TUNING_F_COLUMN_TIME,   /* "column_time" */
    GFW_TUNING_F_SERVO_TIME,    /* "servo_time" */
    GFW_TUNING_F_POWER_DROOP,   /* "power_droop" */
    GFW_TUNING_F_ZERO_TIME,     /* "zero_time" */
    GFW_TUNING_F_ZETA,          /* "zeta" */
    GFW_TUNING_F_COUNT
} gfw_tuning_field_t;

/* Name of a field ("gain", ...), "" for NONE / out of range. */
const char *gfw_tuning_field_name(gfw_tuning_field_t field);

/* power_loop_gain: loop gain k [1/s] for the damping ratio zeta. zero_time T_z >= 0 s (at most
 * 1e-9 counts as 0: k = 1 / (4 zeta^2 T_y)), servo_time T_y > 0 s, zeta in (0, 1]; the
 * caller checks its inputs (no check here, as in tuning.py). Any time. */
gfw_real_t gfw_tuning_power_loop_gain(gfw_real_t zero_time, gfw_real_t servo_time, gfw_real_t zeta);

/* power_pi_gains: (*kp, *ki [1/s]) of the rule. gain K > 0, column_time tau > 0 s, servo_time
 * T_y > 0 s, power_droop e_p > 0 (each finite, checked in this order), zero_time T_z finite >=
 * 0 s, zeta in (0, 1]. GFW_OK; GFW_E_NULL (kp or ki NULL); GFW_E_RANGE with *bad (may be NULL)
 * naming the first refused argument, *kp / *ki untouched. */
gfw_status_t gfw_tuning_power_pi_gains(gfw_real_t gain, gfw_real_t column_time, gfw_real_t zero_time,
                                       gfw_real_t servo_time, gfw_real_t power_droop, gfw_real_t zeta,
                                       gfw_real_t *kp, gfw_real_t *ki, gfw_tuning_field_t *bad);

/* power_model_of_linearization: (*gain K, *column_time tau [s], *zero_time T_z [s]) of the
 * stroke -> power model from the linear coefficients e_y, e_h, e_qy, e_qh and T_w [s]:
 * K = e_y, tau = e_qh T_w, T_z = (e_h e_qy / e_y - e_qh) T_w. A NULL output: nothing written. */
void gfw_tuning_power_model_of_linearization(gfw_real_t e_y, gfw_real_t e_h, gfw_real_t e_qy, gfw_real_t e_qh,
                                             gfw_real_t t_w, gfw_real_t *gain, gfw_real_t *column_time,
                                             gfw_real_t *zero_time);

#endif /* GFW_TUNING_H */
