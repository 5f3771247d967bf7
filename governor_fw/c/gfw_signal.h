/* gfw_signal.h -- the blocks of the error signal and the gate command (mirrors
 * governor_fw/control/signal.py): last-good input hold, the measurement and the artificial
 * dead band, the output limiter, the rate limiter (set-point ramps) and the opening limit.
 *
 * Per-unit throughout: speed/frequency X (1.0 = rated), power P (pu of rated), stroke Y (0..1).
 * Each block has a configuration record (may live in flash, read-only in the tick) and, where
 * it keeps anything between steps, a state record (RAM). init checks the configuration and
 * writes nothing when it refuses it; step/apply allocate nothing and may be called once per
 * law step after init (the law calls them in the order of governor.py's tick).
 * C99, no malloc, no globals, no I/O.
 */
#ifndef GFW_SIGNAL_H
#define GFW_SIGNAL_H

#include "gfw_types.h"

/* The value a refused block configuration names (signal.py's ValueError messages name them). */
typedef enum {
    GFW_SIGNAL_FIELD_NONE = 0,
    GFW_SIGNAL_FIELD_WIDTH = 1,     /* a dead band's width */
    GFW_SIGNAL_FIELD_BOUNDS = 2,    /* limiter lo / hi */
    GFW_SIGNAL_FIELD_PERIOD = 3,
    GFW_SIGNAL_FIELD_RATE_UP = 4,
    GFW_SIGNAL_FIELD_RATE_DOWN = 5,
    GFW_SIGNAL_FIELD_INITIAL = 6,
    GFW_SIGNAL_FIELD_LIMIT = 7      /* the opening limit's initial limit */
} gfw_signal_field_t;

/* ---- SignalHold: last-good hold of one analog input (pu) ---------------------------------- */

typedef struct {
    gfw_real_t initial;         /* value before the first good sample, pu */
    uint32_t hold_ticks;    /* bad samples in a row held before the signal counts as lost */
} gfw_hold_config_t;

typedef struct {
    gfw_real_t value;           /* last good sample (initial until the first), pu */
    uint32_t miss;          /* bad samples in a row, up to hold_ticks */
    bool ok;                /* this tick's sample was good */
    bool lost;              /* hold_ticks bad samples have passed (starts lost) */
    bool nan;               /* this tick's sample was flagged valid but not finite */
} gfw_hold_t;

/* Starts the hold lost, at cfg->initial, with hold_ticks misses behind it. Any finite or
 * non-finite initial is taken as it is (SignalHold takes it unchecked). */
gfw_status_t gfw_hold_init(gfw_hold_t *s, const gfw_hold_config_t *cfg);

/* A finite, valid x becomes the value; otherwise the last good value is held. Returns the
 * value (pu). cfg->hold_ticks may change between calls (the law's reconfigure). */
gfw_real_t gfw_hold_update(gfw_hold_t *s, const gfw_hold_config_t *cfg, gfw_real_t x, bool valid);

/* ---- FrequencyDeadBand: measurement dead band around the set point ------------------------ */

typedef struct {
    gfw_real_t width;           /* pu, finite, >= 0 (0 disables) */
} gfw_dead_band_config_t;

/* GFW_OK, or GFW_E_NOT_FINITE / GFW_E_RANGE (width < 0) naming GFW_SIGNAL_FIELD_WIDTH. Used by
 * both dead bands; configuration time only. */
gfw_status_t gfw_dead_band_check(const gfw_dead_band_config_t *cfg, gfw_signal_field_t *field);

/* setpoint when |measured - setpoint| <= width, else measured unchanged (NaN passes, pu). */
gfw_real_t gfw_frequency_dead_band(const gfw_dead_band_config_t *cfg, gfw_real_t setpoint, gfw_real_t measured);

/* ---- ArtificialDeadBand: intentional dead band on the frequency error (grid modes) -------- */

/* 0 inside +-width, freq_error -/+ width outside (continuous); a NaN passes (the caller flags
 * it). pu. */
gfw_real_t gfw_artificial_dead_band(const gfw_dead_band_config_t *cfg, gfw_real_t freq_error);

/* ---- Limiter: clamp to [lo, hi] ----------------------------------------------------------- */

typedef struct {
    gfw_real_t lo;              /* finite, <= hi */
    gfw_real_t hi;              /* finite */
} gfw_limiter_config_t;

typedef struct {
    gfw_real_t last;            /* last output (lo before the first) */
    bool active;            /* the last value was clipped */
    bool fault;             /* the last input was NaN (the last output was returned) */
} gfw_limiter_t;

/* GFW_OK, or GFW_E_NOT_FINITE / GFW_E_CONFLICT (lo > hi) naming GFW_SIGNAL_FIELD_BOUNDS. */
gfw_status_t gfw_limiter_init(gfw_limiter_t *s, const gfw_limiter_config_t *cfg,
                              gfw_signal_field_t *field);

/* x clamped to [lo, hi]; a NaN returns the last output and sets fault: never NaN or inf. */
gfw_real_t gfw_limiter_apply(gfw_limiter_t *s, const gfw_limiter_config_t *cfg, gfw_real_t x);

/* ---- RateLimiter: ramp toward a target at a bounded rate ---------------------------------- */

typedef struct {
    gfw_real_t rate_up;         /* pu/s, > 0 (INFINITY: no limit) */
    gfw_real_t rate_down;       /* pu/s, > 0 (INFINITY: no limit) */
    gfw_real_t period;          /* s, finite, > 0 */
    gfw_real_t initial;         /* pu, finite */
} gfw_ramp_config_t;

typedef struct {
    gfw_real_t up;              /* rate_up * period, derived at init */
    gfw_real_t down;            /* rate_down * period, derived at init */
    gfw_real_t value;           /* the ramped value, pu (always finite) */
#if defined(GFW_FLOAT32)
    gfw_real_t lost;            /* float build: what rounding the ramp's steps lost, pu (compensated sum) */
#endif
} gfw_ramp_t;

/* GFW_OK, or a GFW_E_* code naming PERIOD, RATE_UP, RATE_DOWN or INITIAL (signal.py's order). */
gfw_status_t gfw_ramp_init(gfw_ramp_t *s, const gfw_ramp_config_t *cfg, gfw_signal_field_t *field);

/* The ramp jumps to value; a non-finite value is ignored (the ramp keeps its value). */
void gfw_ramp_reset(gfw_ramp_t *s, gfw_real_t value);

/* One period toward target; returns the value. A non-finite target holds the value. */
gfw_real_t gfw_ramp_step(gfw_ramp_t *s, gfw_real_t target);

/* ---- OpeningLimit: an upper bound on the gate command, moving at a rate ------------------- */

typedef struct {
    gfw_real_t limit;           /* initial limit, pu, in [0, 1] */
    gfw_real_t rate;            /* pu/s, > 0 (INFINITY: no limit) */
    gfw_real_t period;          /* s, finite, > 0 */
} gfw_opening_limit_config_t;

typedef struct {
    gfw_ramp_t ramp;        /* the limit itself (ramp.value) */
    bool active;            /* the last apply clipped */
    bool fault;             /* the last apply had a NaN input (returned as it is) */
} gfw_opening_limit_t;

/* GFW_OK, or a GFW_E_* code naming LIMIT, PERIOD or RATE_UP / RATE_DOWN (both are cfg->rate). */
gfw_status_t gfw_opening_limit_init(gfw_opening_limit_t *s, const gfw_opening_limit_config_t *cfg,
                                    gfw_signal_field_t *field);

/* The limit jumps to limit (non-finite: ignored). */
void gfw_opening_limit_reset(gfw_opening_limit_t *s, gfw_real_t limit);

/* Moves the limit one period toward target clamped to [0, 1]; returns the limit, pu. */
gfw_real_t gfw_opening_limit_step(gfw_opening_limit_t *s, gfw_real_t target);

/* y clipped to the current limit (active set when it clips); a NaN y is returned as it is with
 * fault set (the stroke limiter after it holds its last output). */
gfw_real_t gfw_opening_limit_apply(gfw_opening_limit_t *s, gfw_real_t y);

#endif /* GFW_SIGNAL_H */
