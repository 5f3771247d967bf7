/* gfw_tuning.c -- mirrors governor_fw/control/tuning.py: the tuning rule of the power loop (see
 * gfw_tuning.h). The same operations in the same order as the Python, so the gains are
 * bit-identical (sqrt is correctly rounded in both). */
#include "gfw_tuning.h"

#include <math.h>
#include <stddef.h>

static const char *const field_names[GFW_TUNING_F_COUNT] = {
    "", "gain", "column_time", "servo_time", "power_droop", "zero_time", "zeta",
};

const char *gfw_tuning_field_name(gfw_tuning_field_t field)
{
    const char *name = "";
    if ((field > GFW_TUNING_F_NONE) && (field < GFW_TUNING_F_COUNT)) {
        name = field_names[field];
    }
    return name;
}

static bool finite(gfw_real_t x)
{
    return (x - x) == GFW_R(0.0);
}

gfw_real_t gfw_tuning_power_loop_gain(gfw_real_t zero_time, gfw_real_t servo_time, gfw_real_t zeta)
{
    gfw_real_t k;
    if (zero_time <= GFW_R(1e-9)) {
        gfw_real_t d = GFW_R(4.0) * zeta * zeta * servo_time;
        k = (d > GFW_R(0.0)) ? (GFW_R(1.0) / d) : (gfw_real_t)INFINITY;  /* a subnormal zeta or T_y: inf */
    } else {
        gfw_real_t r = (GFW_SQRT((zeta * zeta * servo_time) + zero_time) - (zeta * GFW_SQRT(servo_time)))
                   / zero_time;
        k = r * r;
    }
    return k;
}

gfw_status_t gfw_tuning_power_pi_gains(gfw_real_t gain, gfw_real_t column_time, gfw_real_t zero_time,
                                       gfw_real_t servo_time, gfw_real_t power_droop, gfw_real_t zeta,
                                       gfw_real_t *kp, gfw_real_t *ki, gfw_tuning_field_t *bad)
{
    gfw_status_t rc = GFW_E_RANGE;
    gfw_tuning_field_t f = GFW_TUNING_F_NONE;
    if ((kp == NULL) || (ki == NULL)) {
        rc = GFW_E_NULL;
    } else if (!(finite(gain) && (gain > GFW_R(0.0)))) {
        f = GFW_TUNING_F_GAIN;
    } else if (!(finite(column_time) && (column_time > GFW_R(0.0)))) {
        f = GFW_TUNING_F_COLUMN_TIME;
    } else if (!(finite(servo_time) && (servo_time > GFW_R(0.0)))) {
        f = GFW_TUNING_F_SERVO_TIME;
    } else if (!(finite(power_droop) && (power_droop > GFW_R(0.0)))) {
        f = GFW_TUNING_F_POWER_DROOP;
    } else if (!(finite(zero_time) && (zero_time >= GFW_R(0.0)))) {
        f = GFW_TUNING_F_ZERO_TIME;
    } else if (!(finite(zeta) && (GFW_R(0.0) < zeta) && (zeta <= GFW_R(1.0)))) {
        f = GFW_TUNING_F_ZETA;
    } else if (!((power_droop * gain) > GFW_R(0.0))) {
        f = GFW_TUNING_F_POWER_DROOP;  /* e_p K underflows to 0 */
    } else {
        gfw_real_t k = gfw_tuning_power_loop_gain(zero_time, servo_time, zeta);
        gfw_real_t k_i = k / (power_droop * gain);
        *kp = k_i * column_time;
        *ki = k_i;
        rc = GFW_OK;
    }
    if (bad != NULL) {
        *bad = f;
    }
    return rc;
}

void gfw_tuning_power_model_of_linearization(gfw_real_t e_y, gfw_real_t e_h, gfw_real_t e_qy, gfw_real_t e_qh,
                                             gfw_real_t t_w, gfw_real_t *gain, gfw_real_t *column_time,
                                             gfw_real_t *zero_time)
{
    if ((gain != NULL) && (column_time != NULL) && (zero_time != NULL)) {
        *gain = e_y;
        *column_time = e_qh * t_w;
        *zero_time = ((e_h * e_qy / e_y) - e_qh) * t_w;
    }
}
