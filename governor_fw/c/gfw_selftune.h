/* gfw_selftune.h -- mirrors governor_fw/control/selftune.py: the self-tuning governor, on-line
 * RLS identification of the unit at its operating point (two gfw_rls estimators: the turbine
 * P = e_y y + e_h h + c1 and the water column h(k) = p h(k-1) + b [y(k) - y(k-1)] + c2, on
 * block averages of `decimation` ticks, high-passed) and the rule's gains (gfw_tuning) for the
 * adaptive gain table's cell. Safeguards, in selftune.py's order: excitation check, confidence
 * (min_updates, sigma^2 trace(P) <= covariance_max), plausibility (0 < p < 1, beta < 0, K, tau,
 * T_z inside GFW_STUNE_* bounds), gains clamped to [kp_min, kp_max] x [ki_min, ki_max]. The
 * optional PRBS (gfw_prbs, n = GFW_STUNE_PRBS_REGISTER) goes on the power set point.
 *
 * One record, field for field SelfTuner (the Python's private _x fields without the
 * underscore): the settings enabled .. prbs_amplitude are written by configure /
 * configure_prbs only, the rest by reset / idle / tick. No allocation, no exception in the tick.
 *
 * Use (as governor.py does): gfw_selftune_construct, gfw_selftune_configure at boot (and on a
 * reconfiguration that changes a setting); each tick in power control with the table on and
 * good signals gfw_selftune_tick (true: retune the table towards kp_target / ki_target, add
 * pc_offset to Pc), any other tick gfw_selftune_idle.
 */
#ifndef GFW_SELFTUNE_H
#define GFW_SELFTUNE_H

#include "gfw_prbs.h"
#include "gfw_rls.h"
#include "gfw_types.h"

/* state (STUNE_*) */
#define GFW_STUNE_OFF         0   /* disabled (parameter) */
#define GFW_STUNE_IDLE        1   /* enabled, not in power control with valid signals, table on */
#define GFW_STUNE_ESTIMATING  2   /* estimating, not (yet) confident or not excited */
#define GFW_STUNE_CONFIDENT   3   /* the last sample gave a confident, plausible model */
#define GFW_STUNE_STATE_NAMES_COUNT 4U
#define GFW_STUNE_STATE_NAMES_INIT  { "off", "idle", "estimating", "confident" }

/* MODEL_BOUNDS: plausible stroke -> power models */
#define GFW_STUNE_GAIN_LO          GFW_R(0.1)    /* K, pu/pu */
#define GFW_STUNE_GAIN_HI          GFW_R(5.0)
#define GFW_STUNE_COLUMN_TIME_LO   GFW_R(0.01)   /* tau, s */
#define GFW_STUNE_COLUMN_TIME_HI   GFW_R(10.0)
#define GFW_STUNE_ZERO_TIME_LO     GFW_R(0.0)    /* T_z, s */
#define GFW_STUNE_ZERO_TIME_HI     GFW_R(20.0)

#define GFW_STUNE_PRBS_REGISTER    7      /* PRBS_REGISTER: period 127 bits */

/* The setting a refused configure names: the name selftune.py's ValueError gives after
 * "selftune " ("forgetting": after "rls ", rls_init's check). */
typedef enum {
    GFW_STUNE_F_NONE = 0,
    GFW_STUNE_F_ENABLED,
    GFW_STUNE_F_DECIMATION,
    GFW_STUNE_F_MIN_UPDATES,
    GFW_STUNE_F_PERIOD,
    GFW_STUNE_F_EXCITATION_MIN,
    GFW_STUNE_F_COVARIANCE_MAX,
    GFW_STUNE_F_SERVO_TIME,
    GFW_STUNE_F_KP_MIN,
    GFW_STUNE_F_KI_MIN,
    GFW_STUNE_F_STEP_MAX,
    GFW_STUNE_F_ZETA,
    GFW_STUNE_F_KP_MAX,
    GFW_STUNE_F_KI_MAX,
    GFW_STUNE_F_FORGETTING,
    GFW_STUNE_F_PRBS_CLOCK,
    GFW_STUNE_F_PRBS_AMPLITUDE,
    GFW_STUNE_F_COUNT
} gfw_selftune_field_t;

/* SelfTuner.configure's arguments, in its order (GovernorConfig's selftune_* fields). */
typedef struct {
    bool enabled;
    gfw_real_t period;            /* control period T, s, finite > 0 */
    gfw_real_t forgetting;        /* RLS lambda per sample, [0.5, 1] */
    int32_t decimation;       /* ticks per RLS sample, >= 1 */
    gfw_real_t excitation_min;    /* pu^2, finite > 0 */
    gfw_real_t covariance_max;    /* sigma^2 trace(P), finite > 0 */
    int32_t min_updates;      /* RLS steps before a retune, >= 1 */
    gfw_real_t zeta;              /* damping ratio of the retuned power loop, (0, 1] */
    gfw_real_t servo_time;        /* T_y + lags, s, finite > 0 */
    gfw_real_t kp_min;            /* gain bounds, finite > 0, max >= min */
    gfw_real_t kp_max;
    gfw_real_t ki_min;            /* 1/s */
    gfw_real_t ki_max;
    gfw_real_t step_max;          /* relative table change per retune, finite > 0 */
    gfw_real_t prbs_amplitude;    /* PRBS on Pc, pu, [0, 0.1] (0: none) */
    int32_t prbs_clock;       /* ticks per PRBS bit, >= 1 */
} gfw_selftune_params_t;

/* SelfTuner. */
typedef struct {
    gfw_rls_t turbine;        /* theta1 = (e_y, e_h, c1) */
    gfw_rls_t column;         /* theta2 = (p, b, c2) */
    gfw_prbs_t prbs;
    bool enabled;
    uint32_t decimation;      /* ticks per RLS sample */
    gfw_real_t period;            /* control period T, s */
    gfw_real_t excitation_min;    /* pu^2 */
    gfw_real_t covariance_max;    /* sigma^2 trace(P) */
    uint32_t min_updates;
    gfw_real_t zeta;
    gfw_real_t servo_time;        /* s */
    gfw_real_t kp_min;
    gfw_real_t kp_max;
    gfw_real_t ki_min;            /* 1/s */
    gfw_real_t ki_max;
    gfw_real_t step_max;
    gfw_real_t prbs_amplitude;    /* pu of power; 0 = no PRBS */
    int32_t state;            /* GFW_STUNE_* */
    uint32_t n;               /* ticks in the current block (_n) */
    gfw_real_t sum_y;             /* block sums of stroke, head, power, pu */
    gfw_real_t sum_h;
    gfw_real_t sum_p;
    bool have_prev;           /* a previous sample exists */
    gfw_real_t y1;                /* previous block's stroke average y(k-1), pu */
    gfw_real_t h1;                /* previous block's head average h(k-1), pu */
    gfw_real_t y_slow;            /* slow EW means (the high-pass of the regressions), pu */
    gfw_real_t h_slow;
    gfw_real_t p_slow;
    gfw_real_t yf1;               /* previous high-passed stroke and head, pu */
    gfw_real_t hf1;
    gfw_real_t excitation;        /* EW mean square of the stroke increments, pu^2 */
    gfw_real_t covariance;        /* the larger sigma^2 trace(P) of the two estimators */
    gfw_real_t gain;              /* K = e_y, pu/pu */
    gfw_real_t head_gain;         /* e_h, pu/pu */
    gfw_real_t column_time;       /* tau = e_qh T_w, s */
    gfw_real_t zero_time;         /* T_z, s */
    gfw_real_t kp_target;         /* the rule's gains for the estimated model */
    gfw_real_t ki_target;         /* 1/s */
    uint32_t retunes;         /* retunes requested since the construction (wraps) */
    gfw_real_t pc_offset;         /* PRBS on Pc this tick, pu */
    gfw_real_t theta_turbine[3];  /* initial estimates (the ideal turbine at rated head) */
    gfw_real_t theta_column[3];   /* ... and a column of tau = 2 T_s */
} gfw_selftune_t;

/* Name of a setting ("enabled", "decimation", ...), "" for NONE / out of range. */
const char *gfw_selftune_field_name(gfw_selftune_field_t field);

/* SelfTuner(): the defaults of a fresh record (disabled, STUNE_OFF). At boot; NULL: nothing. */
void gfw_selftune_construct(gfw_selftune_t *st);

/* SelfTuner.configure: check every setting in selftune.py's order (forgetting after ki_max,
 * then prbs_clock, prbs_amplitude), then re-initialize both estimators and the PRBS, store the
 * settings and reset. Outside the tick. GFW_OK; GFW_E_NULL; GFW_E_RANGE / GFW_E_NOT_FINITE
 * with *bad (may be NULL) naming the first refused setting; a refused configure writes nothing.
 * retunes is kept. */
gfw_status_t gfw_selftune_configure(gfw_selftune_t *st, const gfw_selftune_params_t *p,
                                    gfw_selftune_field_t *bad);

/* SelfTuner.configure_prbs: the optional PRBS on Pc (amplitude in [0, 0.1] pu, clock >= 1
 * ticks a bit; checked clock first); the estimates are kept. Outside the tick. GFW_OK;
 * GFW_E_NULL; GFW_E_RANGE with *bad (GFW_STUNE_F_PRBS_CLOCK / _AMPLITUDE), nothing written. */
gfw_status_t gfw_selftune_configure_prbs(gfw_selftune_t *st, gfw_real_t amplitude, int32_t clock,
                                         gfw_selftune_field_t *bad);

/* SelfTuner.reset: forget the estimates (P = p0 I, theta = the initial guesses), the model and
 * the block; state IDLE or OFF. Between ticks; NULL: nothing. */
void gfw_selftune_reset(gfw_selftune_t *st);

/* SelfTuner.idle: a tick in which self-tuning cannot run (another mode, a signal fault, the
 * table off, an identification test): the block and the sample chain restart, the estimates
 * are kept, pc_offset = 0. In the tick; NULL: nothing. */
void gfw_selftune_idle(gfw_selftune_t *st);

/* SelfTuner.tick: one tick in power control with valid signals: measured stroke `gate`, `head`,
 * `power` (pu) and the power droop e_p. Leaves pc_offset for this tick's Pc. Returns true when
 * this tick's sample gave a confident, plausible model: kp_target / ki_target [1/s] are then the
 * gains to retune the table to (gfw_adaptive_retune with step_max and the bounds). Any double
 * accepted: a non-finite (or overflowing) sample gives no retune, the estimator whose regression
 * it reaches refuses the step, and the high-pass means keep the non-finite value until the next
 * idle or reset (as in selftune.py: the tuner then stays ESTIMATING). NULL: false. */
bool gfw_selftune_tick(gfw_selftune_t *st, gfw_real_t gate, gfw_real_t head, gfw_real_t power,
                       gfw_real_t power_droop);

#endif /* GFW_SELFTUNE_H */
