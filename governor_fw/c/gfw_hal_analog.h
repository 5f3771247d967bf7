/* gfw_hal_analog.h -- mirrors governor_fw/hal/analog.py: the A/D and D/A converter drivers,
 * counts <-> per-unit, with the NAMUR NE 43 checks on the A/D side.
 *
 * (Named gfw_hal_analog, not gfw_analog: gfw_analog mirrors the law's analog-equivalent
 * structure, governor_fw/control/analog.py.)
 *
 * Board convention: 16-bit converters, 0..65535 counts = 0..24 mA; 4-20 mA transducers
 * (4 mA = the low end of the span, 20 mA = the high end). NAMUR NE 43 on the A/D side:
 *
 *   current          status              action
 *   <= 3.6 mA        GFW_AI_OPEN         open circuit / transducer fault: invalid, value held
 *   3.6 .. 3.8 mA    GFW_AI_WARNING      clamped to the low end, flagged
 *   3.8 .. 20.5 mA   GFW_AI_OK           measurement (clamped to the span)
 *   20.5 .. 21 mA    GFW_AI_WARNING      clamped to the high end, flagged
 *   >= 21.0 mA       GFW_AI_OVERRANGE    short / beyond the span: invalid, value held
 *
 * The band limits are integer counts computed once at init: the count nearest to each NAMUR
 * current (a board that encodes exactly 3.6 mA or 21.0 mA is classified as a fault).
 *
 * Records: the configuration record (gfw_ai_cfg_t, gfw_ao_cfg_t: what a porter may keep in flash)
 * is read by init only; the channel record holds the scale fixed at init and the state. A refused
 * init returns a negative GFW_E_* code, names the refused field and writes nothing.
 * Arithmetic: operation for operation the Python's, so every double is bit-identical
 * (tests/test_c_analog_in.py).
 */
#ifndef GFW_HAL_ANALOG_H
#define GFW_HAL_ANALOG_H

#include "gfw_types.h"

#define GFW_ADC_FULL_SCALE 65535      /* counts */
#define GFW_MA_FULL_SCALE  GFW_R(24.0)       /* mA at full scale */

/* A/D channel status (analog.py AI_*) */
typedef enum {
    GFW_AI_OK = 0,
    GFW_AI_WARNING = 1,
    GFW_AI_OPEN = 2,
    GFW_AI_OVERRANGE = 3
} gfw_ai_status_t;

/* The field a refused init names (the Python's ValueError says "<channel>: span ..."). */
typedef enum {
    GFW_HAL_ANALOG_FIELD_NONE = 0,
    GFW_HAL_ANALOG_FIELD_SPAN = 1
} gfw_hal_analog_field_t;

/* Name of a field ("span"; "" for NONE or an unknown value). */
const char *gfw_hal_analog_field_name(gfw_hal_analog_field_t field);

/* mA -> the nearest converter count, halves rounded up, saturated 0..65535 (analog.py
 * ma_to_count). A NaN gives 0 (the Python raises). Any time. */
int32_t gfw_ma_to_count(gfw_real_t ma);

/* count (0..65535) -> mA (analog.py count_to_ma). Any time. */
gfw_real_t gfw_count_to_ma(int32_t count);

/* -- A/D input channel (analog.py AnalogInput) ---------------------------------------------- */
typedef struct {
    gfw_real_t lo_pu;      /* value at 4 mA, pu (finite) */
    gfw_real_t hi_pu;      /* value at 20 mA, pu (finite, != lo_pu; hi < lo: reverse-acting) */
    gfw_real_t initial;    /* value before the first good sample, pu (the Python default: lo_pu) */
} gfw_ai_cfg_t;

typedef struct {
    /* scale, fixed at init */
    gfw_real_t lo_pu;
    gfw_real_t hi_pu;
    int32_t open_max;      /* <= : open circuit (count nearest 3.6 mA) */
    int32_t warn_lo;       /* <  : low warning band (3.8 mA) */
    int32_t warn_hi;       /* >  : high warning band (20.5 mA) */
    int32_t short_min;     /* >= : short / overrange (21.0 mA) */
    gfw_real_t c4;             /* counts at 4 mA (not rounded) */
    gfw_real_t c20;            /* counts at 20 mA */
    gfw_real_t pu_per_count;
    /* state */
    gfw_real_t value;          /* pu: the last good value (held while invalid) */
    bool valid;            /* the last sample was a measurement */
    gfw_ai_status_t status;
    int32_t count;         /* the last count */
} gfw_ai_t;

/* Configure a channel: status GFW_OK; or GFW_E_NULL; or GFW_E_NOT_FINITE / GFW_E_CONFLICT /
 * GFW_E_RANGE with *field = GFW_HAL_ANALOG_FIELD_SPAN (a non-finite end, equal ends, or a span
 * whose scale would be inf or 0: analog.py _check_span), and *ai untouched. `field` may be NULL.
 * Boot time, before the first update. The state after init: value = cfg->initial, invalid,
 * status OPEN, count 0. */
gfw_status_t gfw_ai_init(gfw_ai_t *ai, const gfw_ai_cfg_t *cfg, gfw_hal_analog_field_t *field);

/* One A/D sample (count 0..65535) -> its status; updates value (pu, clamped to the span; held
 * when the status is OPEN or OVERRANGE), valid, status, count. Input side of the tick, before
 * the law's step; `ai` must have been initialised. */
gfw_ai_status_t gfw_ai_update(gfw_ai_t *ai, int32_t count);

/* -- D/A output channel (analog.py AnalogOutput) -------------------------------------------- */
typedef struct {
    gfw_real_t lo_pu;      /* command at 4 mA, pu (the Python default 0.0) */
    gfw_real_t hi_pu;      /* command at 20 mA, pu (default 1.0; hi < lo: reverse-acting valve) */
} gfw_ao_cfg_t;

typedef struct {
    /* scale, fixed at init */
    gfw_real_t lo_pu;
    gfw_real_t hi_pu;
    gfw_real_t c4;             /* counts at 4 mA */
    gfw_real_t counts_per_pu;
    gfw_real_t min_pu;         /* min(lo, hi) */
    gfw_real_t max_pu;         /* max(lo, hi) */
    /* state */
    int32_t count;         /* the last count written (4 mA after init) */
} gfw_ao_t;

/* Configure a D/A channel; status and *field as gfw_ai_init (the same span rule). Boot time. */
gfw_status_t gfw_ao_init(gfw_ao_t *ao, const gfw_ao_cfg_t *cfg, gfw_hal_analog_field_t *field);

/* Command (pu) -> count 0..65535, clamped to the span; a NaN or infinite command holds the last
 * count. Output side of the tick, after the law's step. */
int32_t gfw_ao_write(gfw_ao_t *ao, gfw_real_t value_pu);

/* Inverse mapping count -> pu (for the trace and the tests). Any time after init. */
gfw_real_t gfw_ao_to_pu(const gfw_ao_t *ao, int32_t count);

#endif /* GFW_HAL_ANALOG_H */
