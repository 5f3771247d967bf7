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

static bool finite(double x)
{
    return (x - x) == 0.0;
}

double gfw_tuning_power_loop_gain(double zero_time, double servo_time, double zeta)
{
    double k;
    if (zero_time <= 1e-9) {
        double d = 4.0 * zeta * zeta * servo_time;
        k = (d > 0.0) ? (1.0 / d) : (double)INFINITY;  /* a subnormal zeta or T_y: inf */
    } else {
        double r = (sqrt((zeta * zeta * servo_time) + zero_time) - (zeta * sqrt(servo_time)))
                   / zero_time;
        k = r * r;
    }
    return k;
}

gfw_status_t gfw_tuning_power_pi_gains(double gain, double column_time, double zero_time,
                                       double servo_time, double power_droop, double zeta,
                                       double *kp, double *ki, gfw_tuning_field_t *bad)
{
    gfw_status_t rc = GFW_E_RANGE;
    gfw_tuning_field_t f = GFW_TUNING_F_NONE;
    if ((kp == NULL) || (ki == NULL)) {
        rc = GFW_E_NULL;
    } else if (!(finite(gain) && (gain > 0.0))) {
        f = GFW_TUNING_F_GAIN;
    } else if (!(finite(column_time) && (column_time > 0.0))) {
        f = GFW_TUNING_F_COLUMN_TIME;
    } else if (!(finite(servo_time) && (servo_time > 0.0))) {
        f = GFW_TUNING_F_SERVO_TIME;
    } else if (!(finite(power_droop) && (power_droop > 0.0))) {
        f = GFW_TUNING_F_POWER_DROOP;
    } else if (!(finite(zero_time) && (zero_time >= 0.0))) {
        f = GFW_TUNING_F_ZERO_TIME;
    } else if (!(finite(zeta) && (0.0 < zeta) && (zeta <= 1.0))) {
        f = GFW_TUNING_F_ZETA;
    } else if (!((power_droop * gain) > 0.0)) {
        f = GFW_TUNING_F_POWER_DROOP;  /* e_p K underflows to 0 */
    } else {
        double k = gfw_tuning_power_loop_gain(zero_time, servo_time, zeta);
        double k_i = k / (power_droop * gain);
        *kp = k_i * column_time;
        *ki = k_i;
        rc = GFW_OK;
    }
    if (bad != NULL) {
        *bad = f;
    }
    return rc;
}

void gfw_tuning_power_model_of_linearization(double e_y, double e_h, double e_qy, double e_qh,
                                             double t_w, double *gain, double *column_time,
                                             double *zero_time)
{
    if ((gain != NULL) && (column_time != NULL) && (zero_time != NULL)) {
        *gain = e_y;
        *column_time = e_qh * t_w;
        *zero_time = ((e_h * e_qy / e_y) - e_qh) * t_w;
    }
}
