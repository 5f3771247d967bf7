/* gfw_prbs.c -- mirrors governor_fw/control/prbs.py: the M-sequence generator (see gfw_prbs.h).
 * The same register operations in the same order as prbs_step, so every register, bit count
 * and output equals the Python one after every tick. */
#include "gfw_prbs.h"

#include <stddef.h>

static const char *const field_names[GFW_PRBS_F_COUNT] = {
    "", "register_length", "clock_ticks", "amplitude", "seed",
};

/* _tap_mask(n) for n = 3..16: bit 0 and the taps of scipy.signal.max_len_seq's table */
static const uint32_t tap_masks[GFW_PRBS_REGISTER_MAX + 1] = {
    0U, 0U, 0U,
    0x0005U,   /*  3: (2,) */
    0x0009U,   /*  4: (3,) */
    0x0009U,   /*  5: (3,) */
    0x0021U,   /*  6: (5,) */
    0x0041U,   /*  7: (6,) */
    0x00C3U,   /*  8: (7, 6, 1) */
    0x0021U,   /*  9: (5,) */
    0x0081U,   /* 10: (7,) */
    0x0201U,   /* 11: (9,) */
    0x0C11U,   /* 12: (11, 10, 4) */
    0x1901U,   /* 13: (12, 11, 8) */
    0x3005U,   /* 14: (13, 12, 2) */
    0x4001U,   /* 15: (14,) */
    0xA011U,   /* 16: (15, 13, 4) */
};

const char *gfw_prbs_field_name(gfw_prbs_field_t field)
{
    const char *name = "";
    if ((field > GFW_PRBS_F_NONE) && (field < GFW_PRBS_F_COUNT)) {
        name = field_names[field];
    }
    return name;
}

uint32_t gfw_prbs_period_bits(uint32_t n)
{
    uint32_t period = 0xFFFFFFFFU;
    if (n < 32U) {
        period = ((uint32_t)1U << n) - 1U;
    }
    return period;
}

void gfw_prbs_construct(gfw_prbs_t *st)
{
    if (st != NULL) {
        st->register_length = (uint32_t)GFW_PRBS_REGISTER_MIN;
        st->mask = gfw_prbs_period_bits((uint32_t)GFW_PRBS_REGISTER_MIN);
        st->tap_mask = tap_masks[GFW_PRBS_REGISTER_MIN];
        st->seed = 1U;
        st->reg = 1U;
        st->clock_ticks = 1U;
        st->tick = 0U;
        st->bits = 0U;
        st->period_bits = st->mask;
        st->amplitude = GFW_R(0.0);
        st->value = GFW_R(0.0);
    }
}

/* parity of a uint32 (XOR folding, _parity32) */
static uint32_t parity32(uint32_t v)
{
    uint32_t x = v;
    x ^= x >> 16;
    x ^= x >> 8;
    x ^= x >> 4;
    x ^= x >> 2;
    x ^= x >> 1;
    return x & 1U;
}

gfw_status_t gfw_prbs_check(int32_t register_length, int32_t clock_ticks, gfw_real_t amplitude,
                            int32_t seed, gfw_prbs_field_t *bad)
{
    gfw_prbs_field_t f = GFW_PRBS_F_NONE;
    if ((register_length < GFW_PRBS_REGISTER_MIN) || (register_length > GFW_PRBS_REGISTER_MAX)) {
        f = GFW_PRBS_F_REGISTER_LENGTH;
    } else if (clock_ticks < 1) {
        f = GFW_PRBS_F_CLOCK_TICKS;
    } else if (!(((amplitude - amplitude) == GFW_R(0.0)) && (amplitude >= GFW_R(0.0)))) {
        f = GFW_PRBS_F_AMPLITUDE;  /* a NaN or an infinity gives a NaN difference */
    } else if ((seed < 1) || ((uint32_t)seed > gfw_prbs_period_bits((uint32_t)register_length))) {
        f = GFW_PRBS_F_SEED;
    } else {
        /* accepted */
    }
    if (bad != NULL) {
        *bad = f;
    }
    return (f == GFW_PRBS_F_NONE) ? GFW_OK : GFW_E_RANGE;
}

gfw_status_t gfw_prbs_init(gfw_prbs_t *st, int32_t register_length, int32_t clock_ticks,
                           gfw_real_t amplitude, int32_t seed, gfw_prbs_field_t *bad)
{
    gfw_status_t rc;
    if (st == NULL) {
        rc = GFW_E_NULL;
        if (bad != NULL) {
            *bad = GFW_PRBS_F_NONE;
        }
    } else {
        rc = gfw_prbs_check(register_length, clock_ticks, amplitude, seed, bad);
    }
    if (rc == GFW_OK) {
        uint32_t n = (uint32_t)register_length;
        uint32_t mask = gfw_prbs_period_bits(n);
        st->register_length = n;
        st->mask = mask;
        st->tap_mask = tap_masks[n];
        st->seed = (uint32_t)seed;
        st->clock_ticks = (uint32_t)clock_ticks;
        st->period_bits = mask;
        st->amplitude = amplitude;
        gfw_prbs_reset(st);
    }
    return rc;
}

void gfw_prbs_reset(gfw_prbs_t *st)
{
    if (st != NULL) {
        st->reg = st->seed & st->mask;
        st->tick = 0U;
        st->bits = 0U;
        st->value = GFW_R(0.0);
    }
}

gfw_real_t gfw_prbs_step(gfw_prbs_t *st)
{
    gfw_real_t out = GFW_R(0.0);
    if (st != NULL) {
        if (st->tick == 0U) {
            uint32_t r = st->reg;
            uint32_t bit = r & 1U;
            uint32_t fb = parity32(r & st->tap_mask);
            /* register_length is 1..31 here (init, construct, copy): the shift is defined */
            st->reg = ((r >> 1) | (fb << ((st->register_length - 1U) & 31U))) & st->mask;
            st->bits += 1U;  /* wraps, as the Python's & 0xFFFFFFFF */
            st->value = (bit != 0U) ? st->amplitude : -st->amplitude;
        }
        st->tick += 1U;
        if (st->tick >= st->clock_ticks) {
            st->tick = 0U;
        }
        out = st->value;
    }
    return out;
}

void gfw_prbs_copy(gfw_prbs_t *dst, const gfw_prbs_t *src)
{
    if ((dst != NULL) && (src != NULL)) {
        dst->register_length = src->register_length;
        dst->mask = src->mask;
        dst->tap_mask = src->tap_mask;
        dst->seed = src->seed;
        dst->clock_ticks = src->clock_ticks;
        dst->period_bits = src->period_bits;
        dst->amplitude = src->amplitude;
        gfw_prbs_reset(dst);
    }
}
