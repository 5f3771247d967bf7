/* gfw_hal_freq.h -- mirrors governor_fw/hal/freq.py: the frequency-capture driver (测频),
 * period counts -> per-unit frequency.
 *
 * A clock_hz counter (10 MHz) gated by one period of the residual-voltage / PT signal:
 * f = clock_hz / count, per-unit = f / rated_hz (rated 50 Hz -> 200000 counts). Count 0 = no zero
 * crossing in the board's window (signal lost, or standstill). A count giving more than max_pu is
 * implausible (garbage). An invalid sample leaves value at the last good value.
 *
 * The configuration record is read by init only; a refused init names the field the Python names
 * ("<channel>.clock_hz" ...) and writes nothing. Bit-identical with the Python
 * (tests/test_c_analog_in.py).
 */
#ifndef GFW_HAL_FREQ_H
#define GFW_HAL_FREQ_H

#include "gfw_types.h"

typedef enum {
    GFW_FC_OK = 0,
    GFW_FC_NO_SIGNAL = 1,
    GFW_FC_IMPLAUSIBLE = 2
} gfw_fc_status_t;

typedef enum {
    GFW_FC_FIELD_NONE = 0,
    GFW_FC_FIELD_CLOCK_HZ = 1,
    GFW_FC_FIELD_RATED_HZ = 2,
    GFW_FC_FIELD_MAX_PU = 3
} gfw_fc_field_t;

/* Name of a field ("clock_hz", "rated_hz", "max_pu"; "" for NONE or an unknown value). */
const char *gfw_fc_field_name(gfw_fc_field_t field);

typedef struct {
    gfw_real_t clock_hz;   /* capture counter clock, Hz (finite, > 0; the Python default 10e6) */
    gfw_real_t rated_hz;   /* rated frequency, Hz (finite, > 0; default 50.0) */
    gfw_real_t max_pu;     /* highest plausible frequency, pu (finite, > 0; default 2.0) */
    gfw_real_t initial;    /* value before the first good sample, pu (default 0.0) */
} gfw_fc_cfg_t;

typedef struct {
    /* scale, fixed at init */
    gfw_real_t num;        /* counts per period at 1 pu: clock_hz / rated_hz */
    gfw_real_t min_count;  /* ceil(num / max_pu), an integer-valued double: below it, implausible */
    /* state */
    gfw_real_t value;      /* pu, the last good value (held while invalid) */
    bool valid;
    gfw_fc_status_t status;
    uint32_t count;    /* the last count */
} gfw_fc_t;

/* Configure a capture channel. GFW_OK; GFW_E_NULL; GFW_E_NOT_FINITE or GFW_E_RANGE naming the
 * first bad field in the order clock_hz, rated_hz, max_pu (each must be finite and > 0); or
 * GFW_E_RANGE naming clock_hz when clock_hz / rated_hz / max_pu is not finite. On error *fc is
 * untouched; `field` may be NULL. Boot time. After init: value = cfg->initial, invalid, status
 * NO_SIGNAL, count 0. */
gfw_status_t gfw_fc_init(gfw_fc_t *fc, const gfw_fc_cfg_t *cfg, gfw_fc_field_t *field);

/* One capture count (0..2^32-1) -> status; value = num / count when OK. Input side of the tick,
 * before the law's step. */
gfw_fc_status_t gfw_fc_update(gfw_fc_t *fc, uint32_t count);

#endif /* GFW_HAL_FREQ_H */
