/*
 * governor_pid.h - C99 reference of the governor PID kernels (seed 000).
 *
 * Three forms, each in double and in fixed point (Q2.29):
 *   gpid_pos_*     positional           Y0(k)
 *   gpid_inc_*     incremental          dY0(k), owns the accumulator
 *   gpid_pse_*     pseudo-incremental   dY0'(k) = Y0(k) - Y(k)
 * and the same with a _q suffix in fixed point.
 *
 * This is the porting reference of governor_fw/control/pid.py and
 * pid_fixed.py: the same operations in the same order, so that a build with
 *   cc -std=c99 -O2 -ffp-contract=off
 * gives the same bits as the Python kernels on every golden vector
 * (tests/golden).  Semantics (limits, anti-windup, bumpless transfer,
 * fault hold) are documented in those modules.
 *
 * No malloc, no globals: the caller owns every state record.
 * Units: per-unit (pu) signals, seconds for T_I, T_D, T, pu/s for rate_max.
 * Unlimited: out_min = -INFINITY, out_max = INFINITY, rate_max = INFINITY,
 * follow_band = INFINITY.
 */
#ifndef GOVERNOR_PID_H
#define GOVERNOR_PID_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Return codes of *_init and *_set_gains. */
#define GPID_OK             0
#define GPID_E_KP          -1   /* kp NaN or infinite */
#define GPID_E_TI          -2   /* ti NaN or <= 0 (INFINITY disables I), or KI = kp T/(2 ti) overflows */
#define GPID_E_TD          -3   /* td NaN, infinite or < 0, or KD = kp td/T overflows */
#define GPID_E_PERIOD      -4   /* period NaN, infinite or <= 0 */
#define GPID_E_LIMITS      -5   /* out_min/out_max NaN, out_min > out_max, out_min = +inf, out_max = -inf */
#define GPID_E_RATE        -6   /* rate_max NaN or <= 0 */
#define GPID_E_BAND        -7   /* follow_band NaN or <= 0 */
#define GPID_E_RANGE       -8   /* fixed point: value not representable (limit, coefficient, slew) */

/* ------------------------------------------------------------------ */
/* Double precision                                                    */
/* ------------------------------------------------------------------ */

/* Configuration and e history shared by the three forms. */
typedef struct {
    double kp, ki, kd;          /* Kp, KI = Kp T/(2 T_I), KD = Kp T_D/T */
    double period;              /* T, s */
    double out_min, out_max;    /* pu */
    double dmax;                /* rate_max * T, pu per step */
    double e_prev, de_prev;     /* e(k-1), de(k-1), pu */
    int fault;                  /* 1 after a non-finite input */
    int fresh;                  /* 1: no history, next step continues from the held command */
} gpid_core_t;

typedef struct {
    gpid_core_t core;
    double integral;            /* KI * sum, pu */
    double output;              /* Y0(k-1), pu */
} gpid_pos_t;

typedef struct {
    gpid_core_t core;
    double accumulator;         /* intermediate servomotor, pu */
} gpid_inc_t;

/* Pseudo-incremental: its command Y0 is the positional law (y0.output,
 * y0.integral, y0.core.fault) plus the follow-band integral stop. */
typedef struct {
    gpid_pos_t y0;              /* Y0(k-1) = y0.output, pu */
    double follow_band;         /* pu */
} gpid_pse_t;

int    gpid_pos_init(gpid_pos_t *s, double kp, double ti, double td, double period,
                     double out_min, double out_max, double rate_max);
void   gpid_pos_reset(gpid_pos_t *s);
int    gpid_pos_set_gains(gpid_pos_t *s, double kp, double ti, double td);
void   gpid_pos_track(gpid_pos_t *s, double y);
double gpid_pos_step(gpid_pos_t *s, double e);

int    gpid_inc_init(gpid_inc_t *s, double kp, double ti, double td, double period,
                     double out_min, double out_max, double rate_max);
void   gpid_inc_reset(gpid_inc_t *s);
int    gpid_inc_set_gains(gpid_inc_t *s, double kp, double ti, double td);
void   gpid_inc_track(gpid_inc_t *s, double y);
double gpid_inc_step(gpid_inc_t *s, double e);

int    gpid_pse_init(gpid_pse_t *s, double kp, double ti, double td, double period,
                     double out_min, double out_max, double rate_max, double follow_band);
void   gpid_pse_reset(gpid_pse_t *s);
int    gpid_pse_set_gains(gpid_pse_t *s, double kp, double ti, double td);
void   gpid_pse_track(gpid_pse_t *s, double y);
double gpid_pse_step(gpid_pse_t *s, double e, double y);

/* ------------------------------------------------------------------ */
/* Fixed point                                                         */
/* ------------------------------------------------------------------ */
/*
 * Signals and states: int32 Q2.29 (value = q / 2^29, range [-4, 4),
 * LSB 1.86e-9 pu).  Saturation is symmetric, to +/-GPID_Q_MAX;
 * GPID_Q_INVALID (INT32_MIN) is reserved as "no valid sample", the
 * fixed-point NaN: an input equal to it sets the fault flag.
 *
 * Coefficients: int32 mantissa m with its own right shift s, c = m * 2^-s
 * (format Q(31-s).s), normalised at configuration so that
 * 2^29 <= |m| <= 2^30 (30 significant bits) with 0 <= s <= 62.
 * Product: (int64)m * x, + 2^(s-1), >> s (arithmetic shift: round half up),
 * saturated to int32.
 */
#define GPID_Q_FRAC     29
#define GPID_Q_MAX      INT32_MAX
#define GPID_Q_INVALID  INT32_MIN

typedef struct {
    int32_t m;                  /* mantissa */
    int32_t s;                  /* right shift, 0..62 */
} gpid_coef_q_t;

typedef struct {
    gpid_coef_q_t kp, ki, kd;
    double period;              /* s, kept for set_gains */
    int32_t out_min, out_max;   /* Q2.29 */
    int32_t dmax;               /* Q2.29 per step (GPID_Q_MAX = no limit) */
    int32_t e_prev, de_prev;    /* Q2.29 */
    int fault;
    int fresh;
} gpid_core_q_t;

typedef struct {
    gpid_core_q_t core;
    int32_t integral;           /* Q2.29 */
    int32_t output;             /* Y0(k-1), Q2.29 */
} gpid_pos_q_t;

typedef struct {
    gpid_core_q_t core;
    int32_t accumulator;        /* Q2.29 */
} gpid_inc_q_t;

typedef struct {
    gpid_pos_q_t y0;            /* Y0(k-1) = y0.output, Q2.29 */
    int32_t follow_band;        /* Q2.29 (GPID_Q_MAX = never freeze) */
} gpid_pse_q_t;

/* Helpers, exported so that the harness can check them one by one. */
int32_t gpid_sat32(int64_t x);
int32_t gpid_mulq(gpid_coef_q_t c, int32_t x);
int32_t gpid_to_q(double x);            /* round half up, saturating; non-finite -> GPID_Q_INVALID */
int     gpid_coef_q(double c, gpid_coef_q_t *out);

int     gpid_pos_q_init(gpid_pos_q_t *s, double kp, double ti, double td, double period,
                        double out_min, double out_max, double rate_max);
void    gpid_pos_q_reset(gpid_pos_q_t *s);
int     gpid_pos_q_set_gains(gpid_pos_q_t *s, double kp, double ti, double td);
void    gpid_pos_q_track(gpid_pos_q_t *s, int32_t y);
int32_t gpid_pos_q_step(gpid_pos_q_t *s, int32_t e);

int     gpid_inc_q_init(gpid_inc_q_t *s, double kp, double ti, double td, double period,
                        double out_min, double out_max, double rate_max);
void    gpid_inc_q_reset(gpid_inc_q_t *s);
int     gpid_inc_q_set_gains(gpid_inc_q_t *s, double kp, double ti, double td);
void    gpid_inc_q_track(gpid_inc_q_t *s, int32_t y);
int32_t gpid_inc_q_step(gpid_inc_q_t *s, int32_t e);

int     gpid_pse_q_init(gpid_pse_q_t *s, double kp, double ti, double td, double period,
                        double out_min, double out_max, double rate_max, double follow_band);
void    gpid_pse_q_reset(gpid_pse_q_t *s);
int     gpid_pse_q_set_gains(gpid_pse_q_t *s, double kp, double ti, double td);
void    gpid_pse_q_track(gpid_pse_q_t *s, int32_t y);
int32_t gpid_pse_q_step(gpid_pse_q_t *s, int32_t e, int32_t y);

/* sizeof of each record, for the ctypes harness layout check. */
int     gpid_sizeof(int which);

#ifdef __cplusplus
}
#endif

#endif /* GOVERNOR_PID_H */
