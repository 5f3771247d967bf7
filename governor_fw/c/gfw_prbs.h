/* gfw_prbs.h -- mirrors governor_fw/control/prbs.py: the binary M-sequence (PRBS) generator of
 * the identification test and of the self-tuning governor's optional excitation.
 *
 * A Fibonacci LFSR of n bits (3..16) in a uint32 register (bits above n always 0): bit 0 is the
 * output, the feedback is the parity of the register masked with the tap mask (bit 0 included),
 * the register shifts right and the feedback enters at bit n-1. Period N = 2^n - 1 bits; each bit
 * is held for clock_ticks ticks and emitted as +amplitude (bit 1) or -amplitude (bit 0). The taps
 * are scipy.signal.max_len_seq's, so the bench regenerates the same sequence.
 *
 * One record, field for field PrbsState (the configuration fields register_length .. amplitude
 * are written by init/copy only; the tick writes reg, tick, bits, value). No allocation.
 */
#ifndef GFW_PRBS_H
#define GFW_PRBS_H

#include "gfw_types.h"

#define GFW_PRBS_REGISTER_MIN 3   /* REGISTER_MIN */
#define GFW_PRBS_REGISTER_MAX 16  /* REGISTER_MAX */

/* The argument a refused init names (the name prbs.py puts after "prbs " in its ValueError). */
typedef enum {
    GFW_PRBS_F_NONE = 0,
    GFW_PRBS_F_REGISTER_LENGTH,   /* "register_length" */
    GFW_PRBS_F_CLOCK_TICKS,       /* "clock_ticks" */
    GFW_PRBS_F_AMPLITUDE,         /* "amplitude" */
    GFW_PRBS_F_SEED,              /* "seed" */
    GFW_PRBS_F_COUNT
} gfw_prbs_field_t;

/* PrbsState ("register" is a C keyword: the register is `reg`). */
typedef struct {
    uint32_t register_length;     /* n, 3..16 */
    uint32_t mask;                /* 2^n - 1 */
    uint32_t tap_mask;            /* bit 0 and the feedback taps */
    uint32_t seed;                /* initial register, 1 .. 2^n - 1 */
    uint32_t reg;                 /* the shift register */
    uint32_t clock_ticks;         /* ticks per bit, >= 1 */
    uint32_t tick;                /* tick within the current bit, 0 .. clock_ticks - 1 */
    uint32_t bits;                /* bits emitted since the reset (wraps) */
    uint32_t period_bits;         /* N = 2^n - 1 */
    gfw_real_t amplitude;             /* a, pu, finite >= 0 */
    gfw_real_t value;                 /* output of the last step, +-a (0 after a reset) */
} gfw_prbs_t;

/* Name of a field ("register_length", ...), "" for NONE / out of range. */
const char *gfw_prbs_field_name(gfw_prbs_field_t field);

/* PrbsState(): the defaults of a fresh record (n = 3, seed 1, one tick a bit, amplitude 0).
 * Any time; NULL: nothing. */
void gfw_prbs_construct(gfw_prbs_t *st);

/* N = 2^n - 1 (prbs_period_bits); n in 0..31. */
uint32_t gfw_prbs_period_bits(uint32_t n);

/* The checks of prbs_init, in its order, writing nothing: register_length in 3..16, clock_ticks
 * >= 1, amplitude finite >= 0, seed in 1 .. 2^n - 1. GFW_OK or GFW_E_RANGE with *bad (may be
 * NULL) naming the first refused argument. */
gfw_status_t gfw_prbs_check(int32_t register_length, int32_t clock_ticks, gfw_real_t amplitude,
                            int32_t seed, gfw_prbs_field_t *bad);

/* prbs_init: check (gfw_prbs_check), then configure `st` and reset it. Outside the tick.
 * GFW_OK; GFW_E_NULL (st NULL); GFW_E_RANGE with *bad; a refused init writes nothing. */
gfw_status_t gfw_prbs_init(gfw_prbs_t *st, int32_t register_length, int32_t clock_ticks,
                           gfw_real_t amplitude, int32_t seed, gfw_prbs_field_t *bad);

/* prbs_reset: register = seed, first bit next, value 0. Any time; NULL: nothing. */
void gfw_prbs_reset(gfw_prbs_t *st);

/* prbs_step: one tick, returns +-amplitude (a new bit every clock_ticks ticks), also st->value.
 * After init, once per tick. NULL: 0. */
gfw_real_t gfw_prbs_step(gfw_prbs_t *st);

/* prbs_copy: dst takes src's configuration and is reset (no validation). NULL: nothing. */
void gfw_prbs_copy(gfw_prbs_t *dst, const gfw_prbs_t *src);

#endif /* GFW_PRBS_H */
