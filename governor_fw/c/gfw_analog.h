/* gfw_analog.h -- mirrors governor_fw/control/analog.py: the analog governor's parameters
 * (b_t temporary droop, T_d dashpot time, T_n derivative time, b_p permanent droop) and the
 * analog-equivalent regulation structure (the fourth kernel, AnalogPID).
 *
 * Neglecting T_y and b_p the analog governor is the PID
 *     Kp = (T_d + T_n)/(b_t T_d),  T_I = T_d + T_n,  T_D = T_n T_d/(T_d + T_n)
 * (gfw_analog_to_pid; gfw_pid_to_analog is its inverse). The structure keeps T_y and b_p,
 *     G_PID(s) = -(T_d s + 1)(T_n s + 1) / (T_AL T_d s^2 + T_ALP s + b_p),
 *     T_AL = b_lambda T_y,  T_ALP = T_AL + (b_p + b_t) T_d,
 * integrated with the trapezoidal rule on the physical states of the analog governor: the main
 * servomotor stroke y (end stops, rate limit) and the dashpot; the droop reference is the stroke
 * set point Yc (the load changer). See analog.py for the derivation.
 *
 * Records: gfw_analog_cfg_t (period, end stops, servomotor speed: fixed at boot, flash) and
 * gfw_analog_t (RAM: the parameters in use -- a running law changes them bumplessly with
 * gfw_analog_set_analog / _set_gains --, the coefficients and the state).
 */
#ifndef GFW_ANALOG_H
#define GFW_ANALOG_H

#include "gfw_types.h"

/* The parameter a refusal names (the first word of analog.py's ValueError). */
typedef enum {
    GFW_ANALOG_F_NONE = 0,
    GFW_ANALOG_F_PERIOD,            /* "period" */
    GFW_ANALOG_F_OUT_LIMITS,        /* "out_min/out_max" */
    GFW_ANALOG_F_RATE_MAX,          /* "rate_max" */
    GFW_ANALOG_F_PERMANENT_DROOP,   /* "permanent_droop" b_p */
    GFW_ANALOG_F_TEMPORARY_DROOP,   /* "temporary_droop" b_t */
    GFW_ANALOG_F_DASHPOT_TIME,      /* "dashpot_time" T_d */
    GFW_ANALOG_F_DERIVATIVE_TIME,   /* "derivative_time" T_n */
    GFW_ANALOG_F_SERVO_TIME,        /* "servo_time" T_AL */
    GFW_ANALOG_F_KP,                /* "kp" */
    GFW_ANALOG_F_TI,                /* "ti" */
    GFW_ANALOG_F_TD,                /* "td" */
    GFW_ANALOG_F_COUNT
} gfw_analog_field_t;

/* Set-up of the structure (AnalogPID's arguments). */
typedef struct {
    gfw_real_t permanent_droop;   /* b_p, finite >= 0 */
    gfw_real_t temporary_droop;   /* b_t, finite > 0 */
    gfw_real_t dashpot_time;      /* T_d, s, finite > 0 */
    gfw_real_t derivative_time;   /* T_n, s, finite >= 0 */
    gfw_real_t servo_time;        /* T_AL = b_lambda T_y, s, finite > 0 */
    gfw_real_t period;            /* T, s, finite > 0 */
    gfw_real_t out_min;           /* servomotor end stops, pu stroke (-INFINITY..INFINITY, not NaN) */
    gfw_real_t out_max;           /* >= out_min */
    gfw_real_t rate_max;          /* servomotor speed, pu/s, > 0 (INFINITY: unlimited) */
} gfw_analog_params_t;

typedef struct {
    gfw_real_t period;
    gfw_real_t out_min;
    gfw_real_t out_max;
    gfw_real_t rate_max;
    gfw_real_t dy_max;            /* rate_max * T, pu per step */
} gfw_analog_cfg_t;

typedef struct {
    /* parameters in use */
    gfw_real_t permanent_droop;
    gfw_real_t temporary_droop;
    gfw_real_t dashpot_time;
    gfw_real_t derivative_time;
    gfw_real_t servo_time;
    gfw_real_t stroke_setpoint;   /* Yc, pu: the droop reference; the caller writes it before step */
    /* coefficients (from the parameters and T) */
    gfw_real_t h;
    gfw_real_t g;
    gfw_real_t c;
    gfw_real_t a11;
    gfw_real_t a12;
    gfw_real_t a21;
    gfw_real_t a22;
    gfw_real_t det;
    /* state: w = T_AL y - T_n e, q = b_t y - z (z the transient feedback), y, e(k-1), f(k-1) */
    gfw_real_t w;
    gfw_real_t q;
    gfw_real_t y;
    gfw_real_t e;
    gfw_real_t f;
    bool fault;               /* the last step held the stroke (non-finite or overflowing input) */
    bool fresh;               /* the next step resumes bumplessly (after track) */
} gfw_analog_t;

/* Name of a field ("period", "temporary_droop", ...; "" for NONE or out of range). */
const char *gfw_analog_field_name(gfw_analog_field_t field);

/* (b_t, T_d s, T_n s) -> (Kp, T_I s, T_D s). GFW_OK; GFW_E_NOT_FINITE / GFW_E_RANGE with *bad
 * naming the parameter (b_t <= 0, T_d <= 0, T_n < 0, or gains that overflow); outputs written
 * only on GFW_OK. Pointers may not be NULL except `bad`. Offline or at init (config checks). */
gfw_status_t gfw_analog_to_pid(gfw_real_t temporary_droop, gfw_real_t dashpot_time,
                               gfw_real_t derivative_time, gfw_real_t *kp, gfw_real_t *ti, gfw_real_t *t_d,
                               gfw_analog_field_t *bad);

/* (Kp, T_I s, T_D s) -> (b_t, T_d s, T_n s): T_d the larger root of s^2 - T_I s + T_I T_D.
 * Refused (GFW_E_*, *bad): Kp <= 0, T_I <= 0 or not finite, T_D < 0, T_I < 4 T_D (complex
 * roots: GFW_E_CONFLICT naming "ti"), or values that overflow. Outputs written only on GFW_OK. */
gfw_status_t gfw_pid_to_analog(gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t *temporary_droop,
                               gfw_real_t *dashpot_time, gfw_real_t *derivative_time,
                               gfw_analog_field_t *bad);

/* Validate `p` in analog.py's order, fill `cfg`, set the parameters and reset `s` (stroke set
 * point 0). At boot. Refused: GFW_E_* with *bad, nothing written. `bad` may be NULL. */
gfw_status_t gfw_analog_init(gfw_analog_cfg_t *cfg, gfw_analog_t *s,
                             const gfw_analog_params_t *p, gfw_analog_field_t *bad);

/* Zero state: stroke 0 (out_min when 0 is outside the end stops), dashpot at rest, e = 0. */
void gfw_analog_reset(const gfw_analog_cfg_t *cfg, gfw_analog_t *s);

/* Change b_t, T_d, T_n, b_p, T_AL bumplessly (stroke and dashpot displacement continuous);
 * pass the values in use (s->permanent_droop, s->servo_time) to keep them. Between steps.
 * Refused: GFW_E_* with *bad, nothing written. */
gfw_status_t gfw_analog_set_analog(const gfw_analog_cfg_t *cfg, gfw_analog_t *s,
                                   gfw_real_t temporary_droop, gfw_real_t dashpot_time,
                                   gfw_real_t derivative_time, gfw_real_t permanent_droop,
                                   gfw_real_t servo_time, gfw_analog_field_t *bad);

/* Apply PID gains through the inverse of gfw_analog_to_pid, bumplessly. Returns false and
 * changes nothing when they have no analog realisation (see gfw_pid_to_analog) -- a gain table
 * meant for the digital forms cannot break this kernel in the tick. Between steps. */
bool gfw_analog_set_gains(const gfw_analog_cfg_t *cfg, gfw_analog_t *s, gfw_real_t kp, gfw_real_t ti,
                          gfw_real_t td);

/* Take over from the actual stroke y (pu, clamped to the end stops): the next step continues
 * from y with the integral action only. A non-finite y sets fault and changes nothing else. */
void gfw_analog_track(const gfw_analog_cfg_t *cfg, gfw_analog_t *s, gfw_real_t y);

/* One period: error e (pu, positive opens) -> stroke command y(k) (pu), within the end stops
 * and the rate limit. A non-finite e, or a finite one so large that the difference equation
 * overflows, sets fault and returns the held stroke (state kept); the next valid step resumes
 * bumplessly. NULL: NAN. */
gfw_real_t gfw_analog_step(const gfw_analog_cfg_t *cfg, gfw_analog_t *s, gfw_real_t e);

#endif /* GFW_ANALOG_H */
