/*
 * governor_pid.h - C99 reference of the governor PID kernels (seed 000).
 *
 * Three forms, each in three number formats, side by side the way CMSIS-DSP
 * writes arm_pid_f32 / arm_pid_q31 (one translation unit per format, a
 * build links the ones it uses):
 *
 *   format          file                 suffix   Python model (porting reference)
 *   double          governor_pid.c       (none)   governor_fw/control/pid.py
 *   float32         governor_pid_f32.c   _f       governor_fw/control/pid_float32.py
 *   Q2.29 integer   governor_pid_q.c     _q       governor_fw/control/pid_fixed.py
 *
 *   gpid_pos_*     positional           Y0(k)
 *   gpid_inc_*     incremental          dY0(k), owns the accumulator
 *   gpid_pse_*     pseudo-incremental   dY0'(k) = Y0(k) - Y(k)
 *
 * Each file does the operations of its Python model in the same order, so a
 * build with -ffp-contract=off gives the same bits as the model on every
 * golden vector (tests/golden).  Semantics (limits, anti-windup, bumpless
 * transfer, fault hold) are documented in governor_fw/control/pid.py.
 *
 * No malloc, no globals: the caller owns every state record.
 * Units: per-unit (pu) signals, seconds for T_I, T_D and T, pu/s for rate_max.
 * Unlimited: out_min = -INFINITY, out_max = INFINITY, rate_max = INFINITY,
 * follow_band = INFINITY (floating point); GPID_Q_MAX (fixed point).
 *
 * API edge: every function accepts a NULL record (init/set_gains return
 * GPID_E_NULL, step returns 0, the others do nothing); a refused init or
 * set_gains leaves the record exactly as it was.
 */
#ifndef GOVERNOR_PID_H
#define GOVERNOR_PID_H

#include <stdbool.h>
#include <stdint.h>

#include "gfw_types.h"   /* gfw_real_t: the double kernels' type (float in the GFW_FLOAT32 build) */

#ifdef __cplusplus
extern "C" {
#endif

/* Return codes of *_init and *_set_gains. */
#define GPID_OK             (0)
#define GPID_E_KP          (-1)   /* kp NaN or infinite (fixed: Kp coefficient malformed) */
#define GPID_E_TI          (-2)   /* ti NaN or <= 0 (INFINITY disables I), or KI = kp T/(2 ti) overflows */
#define GPID_E_TD          (-3)   /* td NaN, infinite or < 0, or KD = kp td/T overflows */
#define GPID_E_PERIOD      (-4)   /* period NaN, infinite or <= 0 */
#define GPID_E_LIMITS      (-5)   /* out_min/out_max NaN, out_min > out_max, out_min = +inf, out_max = -inf */
#define GPID_E_RATE        (-6)   /* rate_max NaN or <= 0 (fixed: slew below 1 LSB per step) */
#define GPID_E_BAND        (-7)   /* follow_band NaN or <= 0 (fixed: below 1 LSB) */
#define GPID_E_RANGE       (-8)   /* fixed point: value not representable */
#define GPID_E_NULL        (-9)   /* a NULL pointer */
#define GPID_E_FILTER     (-10)   /* derivative_filter NaN, infinite or < 0 (0: derivative on the error) */

/* ------------------------------------------------------------------ */
/* Double precision (governor_pid.c)                                   */
/* ------------------------------------------------------------------ */

/* Configuration and e history shared by the three forms. */
typedef struct {
    gfw_real_t kp;                  /* Kp */
    gfw_real_t ki;                  /* KI = Kp T/(2 T_I) */
    gfw_real_t kd;                  /* KD = Kp T_D/T */
    gfw_real_t period;              /* T, s */
    gfw_real_t out_min;             /* pu */
    gfw_real_t out_max;             /* pu */
    gfw_real_t dmax;                /* rate_max * T, pu per step */
    gfw_real_t e_prev;              /* e(k-1), pu */
    gfw_real_t de_prev;             /* de(k-1), pu */
    bool fault;                 /* true after a non-finite input */
    bool fresh;                 /* true: no history, next step continues from the held command */
    /* derivative on measurement (pid.py derivative_filter=N; *_init_dm, *_step_dm) */
    gfw_real_t d_filter;            /* N (0: derivative on the error, the seed's equations) */
    gfw_real_t d_pole;              /* a = T_f/(T_f + T), T_f = T_D/N */
    gfw_real_t d_gain;              /* (1 - a) KD */
    gfw_real_t m_prev;              /* m(k-1), pu */
    gfw_real_t d_state;             /* D(k-1), pu */
} gpid_core_t;

typedef struct {
    gpid_core_t core;
    gfw_real_t integral;            /* KI * sum, pu */
    gfw_real_t output;              /* Y0(k-1), pu */
#if defined(GFW_FLOAT32)
    gfw_real_t integral_lost;       /* float build: what rounding the integral lost, pu (compensated sum) */
#endif
} gpid_pos_t;

typedef struct {
    gpid_core_t core;
    gfw_real_t accumulator;         /* intermediate servomotor, pu */
#if defined(GFW_FLOAT32)
    gfw_real_t accumulator_lost;    /* float build: what rounding the accumulator lost, pu */
#endif
} gpid_inc_t;

/* Pseudo-incremental: its command Y0 is the positional law (y0.output,
 * y0.integral, y0.core.fault) plus the follow-band integral stop. */
typedef struct {
    gpid_pos_t y0;              /* Y0(k-1) = y0.output, pu */
    gfw_real_t follow_band;         /* pu */
} gpid_pse_t;

/*
 * Derivative on measurement (double kernels only, as in pid.py; float32 and Q2.29 have the
 * derivative on the error): *_init_dm takes derivative_filter N (finite > 0; 0 = derivative
 * on the error, exactly the plain *_init), checked after the limits and before the KI/KD
 * overflow, as pid.py does. The D term then acts on the measurement m(k) given to *_step_dm
 * (the measurement with the sign of the error, -X for speed), through a first-order filter
 * T_f = T_D/N (backward Euler):
 *     D(k) = a D(k-1) + (1 - a) KD [m(k) - m(k-1)],   a = T_f/(T_f + T)
 * positional/pseudo use D(k) in place of KD de(k), incremental D(k) - D(k-1) in place of
 * KD [de(k) - de(k-1)]; track() and a fault resume with m(k-1) = m(k) and D = 0; set_gains
 * rescales D(k-1) to the new KD (bumpless). A non-finite m is a fault like a non-finite e.
 * The plain *_step is *_step_dm with m = 0 (pid.py's default).
 */
int32_t gpid_pos_init(gpid_pos_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                      gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max);
int32_t gpid_pos_init_dm(gpid_pos_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                         gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max,
                         gfw_real_t derivative_filter);
void    gpid_pos_reset(gpid_pos_t *s);
int32_t gpid_pos_set_gains(gpid_pos_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td);
void    gpid_pos_track(gpid_pos_t *s, gfw_real_t y);
gfw_real_t  gpid_pos_step(gpid_pos_t *s, gfw_real_t e);
gfw_real_t  gpid_pos_step_dm(gpid_pos_t *s, gfw_real_t e, gfw_real_t m);

int32_t gpid_inc_init(gpid_inc_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                      gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max);
int32_t gpid_inc_init_dm(gpid_inc_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                         gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max,
                         gfw_real_t derivative_filter);
void    gpid_inc_reset(gpid_inc_t *s);
int32_t gpid_inc_set_gains(gpid_inc_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td);
void    gpid_inc_track(gpid_inc_t *s, gfw_real_t y);
gfw_real_t  gpid_inc_step(gpid_inc_t *s, gfw_real_t e);
gfw_real_t  gpid_inc_step_dm(gpid_inc_t *s, gfw_real_t e, gfw_real_t m);

int32_t gpid_pse_init(gpid_pse_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                      gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max, gfw_real_t follow_band);
int32_t gpid_pse_init_dm(gpid_pse_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td, gfw_real_t period,
                         gfw_real_t out_min, gfw_real_t out_max, gfw_real_t rate_max, gfw_real_t follow_band,
                         gfw_real_t derivative_filter);
void    gpid_pse_reset(gpid_pse_t *s);
int32_t gpid_pse_set_gains(gpid_pse_t *s, gfw_real_t kp, gfw_real_t ti, gfw_real_t td);
void    gpid_pse_track(gpid_pse_t *s, gfw_real_t y);
gfw_real_t  gpid_pse_step(gpid_pse_t *s, gfw_real_t e, gfw_real_t y);
gfw_real_t  gpid_pse_step_dm(gpid_pse_t *s, gfw_real_t e, gfw_real_t y, gfw_real_t m);

/* ------------------------------------------------------------------ */
/* Single precision (governor_pid_f32.c)                               */
/* ------------------------------------------------------------------ */
/*
 * The double kernels with every double replaced by float (binary32):
 * parameters, coefficients (computed at init in float), signals, states.
 * For cores with a single-precision FPU (Cortex-M4F: no double helper is
 * linked).  Bit-exact with governor_fw/control/pid_float32.py; NOT with the
 * double kernels (24-bit mantissa: see that module on small integral
 * increments).  Needs FLT_EVAL_METHOD == 0 (checked below).
 */
typedef struct {
    float kp;
    float ki;
    float kd;
    float period;
    float out_min;
    float out_max;
    float dmax;
    float e_prev;
    float de_prev;
    bool fault;
    bool fresh;
} gpid_core_f_t;

typedef struct {
    gpid_core_f_t core;
    float integral;
    float output;
} gpid_pos_f_t;

typedef struct {
    gpid_core_f_t core;
    float accumulator;
} gpid_inc_f_t;

typedef struct {
    gpid_pos_f_t y0;
    float follow_band;
} gpid_pse_f_t;

int32_t gpid_pos_f_init(gpid_pos_f_t *s, float kp, float ti, float td, float period,
                        float out_min, float out_max, float rate_max);
void    gpid_pos_f_reset(gpid_pos_f_t *s);
int32_t gpid_pos_f_set_gains(gpid_pos_f_t *s, float kp, float ti, float td);
void    gpid_pos_f_track(gpid_pos_f_t *s, float y);
float   gpid_pos_f_step(gpid_pos_f_t *s, float e);

int32_t gpid_inc_f_init(gpid_inc_f_t *s, float kp, float ti, float td, float period,
                        float out_min, float out_max, float rate_max);
void    gpid_inc_f_reset(gpid_inc_f_t *s);
int32_t gpid_inc_f_set_gains(gpid_inc_f_t *s, float kp, float ti, float td);
void    gpid_inc_f_track(gpid_inc_f_t *s, float y);
float   gpid_inc_f_step(gpid_inc_f_t *s, float e);

int32_t gpid_pse_f_init(gpid_pse_f_t *s, float kp, float ti, float td, float period,
                        float out_min, float out_max, float rate_max, float follow_band);
void    gpid_pse_f_reset(gpid_pse_f_t *s);
int32_t gpid_pse_f_set_gains(gpid_pse_f_t *s, float kp, float ti, float td);
void    gpid_pse_f_track(gpid_pse_f_t *s, float y);
float   gpid_pse_f_step(gpid_pse_f_t *s, float e, float y);

/* ------------------------------------------------------------------ */
/* Fixed point, integer only (governor_pid_q.c)                        */
/* ------------------------------------------------------------------ */
/*
 * Signals and states: int32 Q2.29 (value = q / 2^29, range [-4, 4),
 * LSB 1.86e-9 pu).  Saturation is symmetric, to +/-GPID_Q_MAX;
 * GPID_Q_INVALID (INT32_MIN) is reserved as "no valid sample", the
 * fixed-point NaN: an input equal to it sets the fault flag.
 *
 * Coefficients: int32 mantissa m with its own right shift s, c = m * 2^-s
 * (format Q(31-s).s), 2^29 <= |m| <= 2^30 with 0 <= s <= 62 (below 2^-33
 * fewer significant bits, s = 62).  Product: (int64)m * x, + 2^(s-1), >> s
 * (arithmetic shift: round half up), saturated to int32.
 *
 * Nothing here takes or computes a floating-point value: the coefficients,
 * limits, slew per step and follow band are computed offline from the
 * double parameters (kp, T_I, T_D, T, limits, rate_max, follow_band) by the
 * Python generator (governor_fw/control/pid_fixed.py, emitted as a const
 * gpid_config_q_t by `python -m tests.golden.qconfig`), and init checks
 * that the integers are well formed.
 */
#define GPID_Q_FRAC     (29)
#define GPID_Q_MAX      INT32_MAX
#define GPID_Q_INVALID  INT32_MIN

typedef struct {
    int32_t m;                  /* mantissa, |m| <= 2^30 */
    int32_t s;                  /* right shift, 0..62 */
} gpid_coef_q_t;

/* Kp, KI = Kp T/(2 T_I), KD = Kp T_D/T as Q coefficients. */
typedef struct {
    gpid_coef_q_t kp;
    gpid_coef_q_t ki;
    gpid_coef_q_t kd;
} gpid_gains_q_t;

/* Everything init needs (a porter keeps it const, in flash). */
typedef struct {
    gpid_gains_q_t gains;
    int32_t out_min;            /* Q2.29, -GPID_Q_MAX..GPID_Q_MAX, <= out_max */
    int32_t out_max;            /* Q2.29 */
    int32_t dmax;               /* Q2.29 per step, >= 1 (GPID_Q_MAX = no limit) */
    int32_t follow_band;        /* Q2.29, >= 1 (GPID_Q_MAX = never freeze); pseudo form only */
} gpid_config_q_t;

typedef struct {
    gpid_gains_q_t gains;
    int32_t out_min;            /* Q2.29 */
    int32_t out_max;            /* Q2.29 */
    int32_t dmax;               /* Q2.29 per step (GPID_Q_MAX = no limit) */
    int32_t e_prev;             /* e(k-1), Q2.29 */
    int32_t de_prev;            /* de(k-1), Q2.29 */
    bool fault;
    bool fresh;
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
int64_t gpid_mul32(int32_t a, int32_t b);   /* exact a*b; no __aeabi_lmul on ARMv6-M */

int32_t gpid_pos_q_init(gpid_pos_q_t *s, const gpid_config_q_t *cfg);
void    gpid_pos_q_reset(gpid_pos_q_t *s);
int32_t gpid_pos_q_set_gains(gpid_pos_q_t *s, const gpid_gains_q_t *g);
void    gpid_pos_q_track(gpid_pos_q_t *s, int32_t y);
int32_t gpid_pos_q_step(gpid_pos_q_t *s, int32_t e);

int32_t gpid_inc_q_init(gpid_inc_q_t *s, const gpid_config_q_t *cfg);
void    gpid_inc_q_reset(gpid_inc_q_t *s);
int32_t gpid_inc_q_set_gains(gpid_inc_q_t *s, const gpid_gains_q_t *g);
void    gpid_inc_q_track(gpid_inc_q_t *s, int32_t y);
int32_t gpid_inc_q_step(gpid_inc_q_t *s, int32_t e);

int32_t gpid_pse_q_init(gpid_pse_q_t *s, const gpid_config_q_t *cfg);
void    gpid_pse_q_reset(gpid_pse_q_t *s);
int32_t gpid_pse_q_set_gains(gpid_pse_q_t *s, const gpid_gains_q_t *g);
void    gpid_pse_q_track(gpid_pse_q_t *s, int32_t y);
int32_t gpid_pse_q_step(gpid_pse_q_t *s, int32_t e, int32_t y);

/* sizeof of each record, for the ctypes harness layout check:
 * 0..2 double pos/inc/pse, 3..5 Q pos/inc/pse, 6 gpid_coef_q_t,
 * 7..9 float pos/inc/pse, 10 gpid_config_q_t; -1 otherwise.  Each file
 * answers for its own records (gpid_sizeof, gpid_sizeof_f, gpid_sizeof_q). */
int32_t gpid_sizeof(int32_t which);
int32_t gpid_sizeof_f(int32_t which);
int32_t gpid_sizeof_q(int32_t which);

#ifdef __cplusplus
}
#endif

#endif /* GOVERNOR_PID_H */
