/* gfw_params_image.c -- mirrors governor_fw/params/eeprom.py (decode) and store.py (the
 * constructor's defaults, load) on the generated table (gfw_params_table.h), and table.py's
 * ParamDef.check and canon. See the header for the boot rules. */
#include "gfw_params_image.h"

#include <float.h>
#include <math.h>
#include <stddef.h>

static const gfw_param_def_t defs[GFW_PARAM_COUNT] = GFW_PARAM_DEFS_INIT;
static const gfw_param_rule_pair_t rule_pairs[GFW_PARAM_RULE_PAIR_COUNT] = GFW_PARAM_RULE_PAIRS_INIT;
static const char *const rule_msgs[GFW_PARAM_RULE_COUNT] = GFW_PARAM_RULE_MSGS_INIT;

const gfw_param_def_t *gfw_param_def(uint32_t i)
{
    const gfw_param_def_t *d = NULL;
    if (i < GFW_PARAM_COUNT) {
        d = &defs[i];
    }
    return d;
}

const char *gfw_param_rule_message(int32_t r)
{
    const char *m = "";
    if ((r >= 0) && ((uint32_t)r < GFW_PARAM_RULE_COUNT)) {
        m = rule_msgs[r];
    }
    return m;
}

int32_t gfw_param_find(const uint8_t name[GFW_PARAM_NAME_MAX])
{
    int32_t found = -1;
    uint32_t i;
    if (name != NULL) {
        for (i = 0U; (i < GFW_PARAM_COUNT) && (found < 0); i++) {
            const char *n = defs[i].name;
            bool same = true;
            bool ended = false;
            uint32_t j;
            for (j = 0U; (j < GFW_PARAM_NAME_MAX) && same; j++) {
                const uint8_t want = ended ? 0U : (uint8_t)n[j];
                if (want == 0U) {
                    ended = true;
                }
                same = (name[j] == want);
            }
            if (same) {
                found = (int32_t)i;
            }
        }
    }
    return found;
}

uint32_t gfw_crc32(const uint8_t *data, uint32_t len)
{
    uint32_t crc = 0xFFFFFFFFU;
    uint32_t i;
    if (data != NULL) {
        for (i = 0U; i < len; i++) {
            uint32_t b;
            crc ^= (uint32_t)data[i];
            for (b = 0U; b < 8U; b++) {
                const uint32_t mask = 0U - (crc & 1U);
                crc = (crc >> 1U) ^ (0xEDB88320U & mask);
            }
        }
    }
    return crc ^ 0xFFFFFFFFU;
}

#if !defined(GFW_FLOAT32)
/* -- table.canon: exact decimal arithmetic on small big numbers ---------------------------------
 * A float32 is M 2^E (M < 2^24); its rounding to d <= 9 significant digits is D 10^q, and the
 * double nearest to D 10^q is found from the exact quotient num / den. The numbers stay below
 * 2^300 (float32 magnitudes 2^-149 .. 2^128, 10^q with |q| <= 55, shifts of at most 2^60 for the
 * quotient bits): BIG_WORDS 32-bit words hold 2^384. */
#define BIG_WORDS 12U

typedef struct {
    uint32_t w[BIG_WORDS];   /* little-endian words */
} big_t;

static void big_set(big_t *x, uint64_t v)
{
    uint32_t i;
    for (i = 0U; i < BIG_WORDS; i++) {
        x->w[i] = 0U;
    }
    x->w[0] = (uint32_t)(v & 0xFFFFFFFFU);
    x->w[1] = (uint32_t)(v >> 32U);
}

static void big_mul_small(big_t *x, uint32_t m)
{
    uint64_t carry = 0U;
    uint32_t i;
    for (i = 0U; i < BIG_WORDS; i++) {
        const uint64_t t = ((uint64_t)x->w[i] * (uint64_t)m) + carry;
        x->w[i] = (uint32_t)(t & 0xFFFFFFFFU);
        carry = t >> 32U;
    }
}

static void big_pow10(big_t *x, int32_t n)
{
    int32_t i;
    for (i = 0; i < n; i++) {
        big_mul_small(x, 10U);
    }
}

static void big_shl(big_t *out, const big_t *x, uint32_t n)
{
    const uint32_t words = n / 32U;
    const uint32_t bits = n % 32U;
    uint32_t i;
    for (i = BIG_WORDS; i > 0U; i--) {
        const uint32_t k = i - 1U;
        uint32_t v = 0U;
        if (k >= words) {
            v = x->w[k - words] << bits;
            if ((bits != 0U) && (k > words)) {
                v |= x->w[k - words - 1U] >> (32U - bits);
            }
        }
        out->w[k] = v;
    }
}

static int32_t big_cmp(const big_t *a, const big_t *b)
{
    int32_t c = 0;
    uint32_t i;
    for (i = BIG_WORDS; (i > 0U) && (c == 0); i--) {
        if (a->w[i - 1U] > b->w[i - 1U]) {
            c = 1;
        } else if (a->w[i - 1U] < b->w[i - 1U]) {
            c = -1;
        } else {
            /* equal so far */
        }
    }
    return c;
}

static void big_sub(big_t *a, const big_t *b)   /* a -= b, a >= b */
{
    uint64_t borrow = 0U;
    uint32_t i;
    for (i = 0U; i < BIG_WORDS; i++) {
        const uint64_t t = ((uint64_t)a->w[i] - (uint64_t)b->w[i]) - borrow;
        a->w[i] = (uint32_t)(t & 0xFFFFFFFFU);
        borrow = (t >> 63U) & 1U;
    }
}

static uint32_t big_bitlen(const big_t *x)
{
    uint32_t n = 0U;
    uint32_t i;
    for (i = BIG_WORDS; (i > 0U) && (n == 0U); i--) {
        uint32_t v = x->w[i - 1U];
        if (v != 0U) {
            n = (i - 1U) * 32U;
            while (v != 0U) {
                n++;
                v >>= 1U;
            }
        }
    }
    return n;
}

static uint32_t bitlen_u32(uint32_t v)
{
    uint32_t n = 0U;
    uint32_t x = v;
    while (x != 0U) {
        n++;
        x >>= 1U;
    }
    return n;
}

static bool big_is_zero(const big_t *x)
{
    return big_bitlen(x) == 0U;
}

/* floor(num / den) when below 2^bits (bits <= 63), the remainder in *rem; returns false (and
 * nothing useful) when the quotient is 2^bits or more. den > 0. */
static bool big_div(const big_t *num, const big_t *den, uint32_t bits, uint64_t *quot, big_t *rem)
{
    bool ok = (big_bitlen(den) + bits) <= (BIG_WORDS * 32U);
    big_t t;
    *rem = *num;
    *quot = 0U;
    if (ok) {
        big_shl(&t, den, bits);
        ok = big_cmp(rem, &t) < 0;
    }
    if (ok) {
        uint32_t b;
        for (b = bits; b > 0U; b--) {
            big_shl(&t, den, b - 1U);
            if (big_cmp(rem, &t) >= 0) {
                big_sub(rem, &t);
                const uint32_t sh = b - 1U;
                const uint64_t bit = (uint64_t)1U << sh;
                *quot = *quot | bit;
            }
        }
    }
    return ok;
}

/* 2 rem compared with den: -1 below half, 0 exactly half, 1 above */
static int32_t half_cmp(const big_t *rem, const big_t *den)
{
    big_t twice;
    big_shl(&twice, rem, 1U);
    return big_cmp(&twice, den);
}

static uint64_t pow10_u64(int32_t n)
{
    uint64_t p = 1U;
    int32_t i;
    for (i = 0; i < n; i++) {
        p *= 10U;
    }
    return p;
}

/* a = m 2^e (m < 2^24, a > 0) rounded half-even to d significant digits: D 10^q, 10^(d-1) <= D < 10^d */
static void round_decimal(uint32_t m, int32_t e, int32_t d, uint64_t *digits, int32_t *exp10)
{
    const uint64_t lo = pow10_u64(d - 1);
    const uint64_t hi = lo * 10U;
    /* first guess of q from the binary exponent: log10(2) ~ 0.30103 */
    const int32_t top = ((int32_t)bitlen_u32(m) - 1) + e;   /* a < 2^(top + 1) */
    int32_t q = (int32_t)floor((double)top * 0.30102999566398120) - (d - 1);
    bool done = false;
    uint64_t f = 0U;
    big_t num;
    big_t den;
    big_t rem;
    while (!done) {
        big_set(&num, m);
        big_set(&den, 1U);
        if (e >= 0) {
            big_t t = num;
            big_shl(&num, &t, (uint32_t)e);
        } else {
            big_t t = den;
            big_shl(&den, &t, (uint32_t)(-e));
        }
        if (q >= 0) {
            big_pow10(&den, q);
        } else {
            big_pow10(&num, -q);
        }
        if (!big_div(&num, &den, 40U, &f, &rem) || (f >= hi)) {
            q++;
        } else if (f < lo) {
            q--;
        } else {
            done = true;
        }
    }
    {
        const int32_t h = half_cmp(&rem, &den);
        if ((h > 0) || ((h == 0) && ((f & 1U) != 0U))) {
            f++;
        }
        if (f == hi) {
            f = lo;
            q++;
        }
    }
    *digits = f;
    *exp10 = q;
}

/* the double nearest to D 10^q (round half even); D > 0, 10^(d-1) <= D < 10^9 */
static double nearest_double(uint64_t digits, int32_t q)
{
    big_t num;
    big_t den;
    big_t rem;
    uint64_t quot = 0U;
    uint64_t mant;
    int32_t s;
    bool done = false;
    big_set(&num, digits);
    big_set(&den, 1U);
    if (q >= 0) {
        big_pow10(&num, q);
    } else {
        big_pow10(&den, -q);
    }
    /* quot = floor(num 2^s / den) in [2^53, 2^54): 54 bits, the last one the rounding bit */
    s = 54 - ((int32_t)big_bitlen(&num) - (int32_t)big_bitlen(&den));
    while (!done) {
        big_t n2;
        big_t d2;
        if (s >= 0) {
            big_shl(&n2, &num, (uint32_t)s);
            d2 = den;
        } else {
            n2 = num;
            big_shl(&d2, &den, (uint32_t)(-s));
        }
        if (!big_div(&n2, &d2, 54U, &quot, &rem)) {
            s--;
        } else if (quot < ((uint64_t)1U << 53U)) {
            s++;
        } else {
            done = true;
        }
    }
    mant = quot >> 1U;
    if (((quot & 1U) != 0U) && ((!big_is_zero(&rem)) || ((mant & 1U) != 0U))) {
        mant++;   /* round half even: above half, or exactly half to an odd mantissa */
    }
    /* mant <= 2^53 here: 2^53 is exact as a double, ldexp keeps it */
    return ldexp((double)mant, 1 - s);
}

double gfw_params_canon(float v)
{
    double out = (double)v;
    if (isfinite(v) && (v != 0.0f)) {
        const float a = fabsf(v);
        int32_t e2 = 0;
        int ex = 0;
        const double fr = frexp((double)a, &ex);      /* a = fr 2^ex, fr in [0.5, 1) */
        const uint32_t m = (uint32_t)ldexp(fr, 24);    /* exact: a has at most 24 significant bits */
        int32_t d;
        bool found = false;
        e2 = (int32_t)ex - 24;
        for (d = 6; (d <= 9) && (!found); d++) {
            uint64_t digits = 0U;
            int32_t q = 0;
            double t;
            round_decimal(m, e2, d, &digits, &q);
            t = nearest_double(digits, q);
            if ((float)t == a) {
                found = true;
                out = (v < 0.0f) ? -t : t;
            }
        }
    }
    return out;
}

#else
/* The float build: table.canon(v) is the shortest decimal that rounds back to the float32 v, so in
 * binary32 the value a float parameter holds is v itself (no decimal arithmetic needed). */
gfw_real_t gfw_params_canon(float v)
{
    return v;
}
#endif

#if defined(GFW_FLOAT32)
/* m >> shift (1 <= shift <= 63) rounded to nearest, ties to even */
static uint64_t shift_round_even(uint64_t m, uint32_t shift)
{
    const uint64_t one = 1U;
    const uint32_t below = shift - 1U;
    const uint64_t half = one << below;
    const uint64_t rem = m & ((half << 1U) - one);
    uint64_t q = m >> shift;
    if ((rem > half) || ((rem == half) && ((q & 1U) != 0U))) {
        q++;
    }
    return q;
}
#endif

gfw_real_t gfw_real_from_binary64(uint64_t bits)
{
    const uint32_t ex = (uint32_t)((bits >> 52U) & 0x7FFU);
    const uint64_t frac = bits & 0xFFFFFFFFFFFFFU;
    const bool negative = (bits >> 63U) != 0U;
    gfw_real_t v;
    if (ex == 0x7FFU) {
        v = (frac == 0U) ? (gfw_real_t)INFINITY : (gfw_real_t)NAN;
#if defined(GFW_FLOAT32)
    } else if (ex == 0U) {
        v = GFW_R(0.0);                    /* a binary64 subnormal is below half of 2^-149 */
    } else {
        /* (2^52 + frac) 2^(ex - 1075); binary32 biased exponent ex - 896 */
        const uint64_t m = frac | ((uint64_t)1U << 52U);
        const int32_t ef = (int32_t)ex - 896;
        if (ef >= 1) {
            uint64_t q = shift_round_even(m, 29U);      /* 24 bits, or 2^24 when rounded up */
            int32_t e = ef;
            if (q == ((uint64_t)1U << 24U)) {
                q >>= 1U;
                e++;
            }
            v = (e >= 255) ? (gfw_real_t)INFINITY : GFW_LDEXP((gfw_real_t)(uint32_t)q, e - 150);
        } else if (ef >= -24) {
            /* a subnormal binary32 (or 2^-126 when rounded up): q 2^-149 */
            const int32_t shift = 30 - ef;               /* 30 .. 54 */
            const uint64_t q = shift_round_even(m, (uint32_t)shift);
            v = GFW_LDEXP((gfw_real_t)(uint32_t)q, -149);
        } else {
            v = GFW_R(0.0);                /* below half of 2^-149 */
        }
    }
#else
    } else if (ex == 0U) {
        v = GFW_LDEXP((gfw_real_t)frac, -1074);
    } else {
        const uint64_t m = frac | ((uint64_t)1U << 52U);
        v = GFW_LDEXP((gfw_real_t)m, (int32_t)ex - 1075);
    }
#endif
    return negative ? -v : v;
}

/* -- ParamDef.check ---------------------------------------------------------------------------- */
bool gfw_param_check(uint32_t i, gfw_real_t value, gfw_real_t *out)
{
    bool ok = (i < GFW_PARAM_COUNT) && (out != NULL) && isfinite(value);
    gfw_real_t v = value;
    if (ok) {
        const gfw_param_def_t *d = &defs[i];
        if (d->type == GFW_PARAM_FLOAT) {
            if (GFW_FABS(value) > (gfw_real_t)FLT_MAX) {
                ok = false;
            } else {
                /* canon keeps the order of float32 values (each canon rounds back to its float32),
                 * so canon(v) < canon(min) exactly when float32(v) < float32(min) */
                const float f = (float)value;
                ok = (f >= d->min_f) && (f <= d->max_f);
                v = gfw_params_canon(f);
            }
        } else {
            if (value != GFW_FLOOR(value)) {
                ok = false;
            } else if ((value < (gfw_real_t)d->min_i) || (value > (gfw_real_t)d->max_i)) {
                ok = false;
            } else if (d->type == GFW_PARAM_ENUM) {
                const int32_t offset = (int32_t)value - d->min_i;
                const uint32_t bit = (uint32_t)offset;
                ok = ((d->options >> bit) & 1U) != 0U;
            } else {
                /* an int within its range */
            }
        }
    }
    if (ok) {
        *out = v;
    }
    return ok;
}

gfw_status_t gfw_params_defaults(gfw_params_t *p)
{
    gfw_status_t st = GFW_OK;
    uint32_t i;
    if (p == NULL) {
        st = GFW_E_NULL;
    } else {
        for (i = 0U; i < GFW_PARAM_COUNT; i++) {
            p->value[i] = defs[i].default_value;
            p->saved[i] = false;
        }
        p->faults = 0U;
        p->sequence = 0U;
        p->table_version = 0U;
        p->image_error = GFW_EEPROM_OK;
        p->loaded = 0U;
        p->dropped = 0U;
        p->broken_rule = -1;
        p->dirty = false;
        p->keep_bad = false;
    }
    return st;
}

/* -- eeprom.decode -------------------------------------------------------------------------------- */
static uint32_t get_u16(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8U);
}

static uint32_t get_u32(const uint8_t *b)
{
    return (uint32_t)b[0] | ((uint32_t)b[1] << 8U) | ((uint32_t)b[2] << 16U) | ((uint32_t)b[3] << 24U);
}

gfw_eeprom_error_t gfw_eeprom_check(const uint8_t *image, uint32_t len, uint32_t *count)
{
    gfw_eeprom_error_t err = GFW_EEPROM_OK;
    uint32_t n = 0U;
    if ((image == NULL) || (len < (GFW_EEPROM_HEADER_SIZE + GFW_EEPROM_CRC_SIZE))) {
        err = GFW_EEPROM_TRUNCATED;
    } else if ((image[0] != (uint8_t)'H') || (image[1] != (uint8_t)'G') || (image[2] != (uint8_t)'E') ||
               (image[3] != (uint8_t)'E')) {
        err = GFW_EEPROM_BAD_MAGIC;
    } else if (get_u16(&image[4]) != GFW_EEPROM_FORMAT_VERSION) {
        err = GFW_EEPROM_BAD_VERSION;
    } else if (get_u16(&image[14]) != GFW_EEPROM_RECORD_SIZE) {
        err = GFW_EEPROM_BAD_RECORD_SIZE;
    } else {
        /* at most 16 + 21 * 65535 + 4 bytes: no overflow in 32 bits */
        uint32_t size;
        n = get_u16(&image[12]);
        size = GFW_EEPROM_HEADER_SIZE + (n * GFW_EEPROM_RECORD_SIZE) + GFW_EEPROM_CRC_SIZE;
        if (len != size) {
            err = GFW_EEPROM_BAD_SIZE;
        } else if (gfw_crc32(image, size - GFW_EEPROM_CRC_SIZE) != get_u32(&image[size - GFW_EEPROM_CRC_SIZE])) {
            err = GFW_EEPROM_BAD_CRC;
        } else {
            /* a valid image */
        }
    }
    if ((count != NULL) && (err == GFW_EEPROM_OK)) {
        *count = n;
    }
    return err;
}

/* the record's value widened to double, as eeprom.decode reads it: an IEEE-754 binary32 (built
 * from its fields, no type punning: exact, a float32 has 24 significant bits) or an int32 */
static gfw_real_t record_value(const uint8_t *raw, bool real)
{
    const uint32_t bits = get_u32(raw);
    gfw_real_t v;
    if (real) {
        const uint32_t ex = (bits >> 23U) & 0xFFU;
        const uint32_t frac = bits & 0x7FFFFFU;
        if (ex == 0xFFU) {
            v = (frac == 0U) ? (gfw_real_t)INFINITY : (gfw_real_t)NAN;
        } else if (ex == 0U) {
            v = GFW_LDEXP((gfw_real_t)frac, -149);
        } else {
            const uint32_t mant = frac | 0x800000U;
            v = GFW_LDEXP((gfw_real_t)mant, (int)ex - 150);
        }
        if ((bits & 0x80000000U) != 0U) {
            v = -v;
        }
    } else {
        /* two's complement read without an implementation-defined conversion */
        v = ((bits & 0x80000000U) != 0U) ? ((gfw_real_t)bits - GFW_R(4294967296.0)) : (gfw_real_t)bits;
    }
    return v;
}

static bool rule_holds(const gfw_param_rule_pair_t *r, const gfw_real_t *value)
{
    const gfw_real_t a = value[r->a];
    const gfw_real_t b = value[r->b];
    bool ok;
    if (r->op == GFW_PARAM_OP_LT) {
        ok = a < b;
    } else if (r->op == GFW_PARAM_OP_LE) {
        ok = a <= b;
    } else {
        ok = a != b;
    }
    return ok;
}

gfw_status_t gfw_params_load(gfw_params_t *p, gfw_nv_status_t read, const uint8_t *image, uint32_t len)
{
    gfw_status_t st = GFW_OK;
    if (p == NULL) {
        st = GFW_E_NULL;
    } else if (read == GFW_NV_MISSING) {
        p->faults |= GFW_PARAMS_FAULT_EEPROM_MISSING;
        p->dirty = true;           /* format a fresh image in the background */
    } else if (read != GFW_NV_IMAGE) {
        p->faults |= GFW_PARAMS_FAULT_EEPROM_CORRUPT;
        p->image_error = GFW_EEPROM_UNREADABLE;
    } else {
        uint32_t count = 0U;
        const gfw_eeprom_error_t err = gfw_eeprom_check(image, len, &count);
        if (err != GFW_EEPROM_OK) {
            p->faults |= GFW_PARAMS_FAULT_EEPROM_CORRUPT;
            p->image_error = err;
            p->keep_bad = true;    /* moved aside by the first save, not before */
            p->dirty = true;
        } else {
            /* built aside: the store takes them only when no cross rule is broken */
            gfw_real_t value[GFW_PARAM_COUNT];
            bool saved[GFW_PARAM_COUNT];
            uint32_t n;
            uint32_t i;
            int32_t broken = -1;
            p->table_version = (uint16_t)get_u16(&image[6]);
            p->sequence = get_u32(&image[8]);
            p->loaded = 0U;
            p->dropped = 0U;
            for (i = 0U; i < GFW_PARAM_COUNT; i++) {
                value[i] = p->value[i];
                saved[i] = false;
            }
            for (n = 0U; n < count; n++) {
                const uint8_t *rec = &image[GFW_EEPROM_HEADER_SIZE + (n * GFW_EEPROM_RECORD_SIZE)];
                const int32_t ix = gfw_param_find(rec);
                const uint32_t ptype = (uint32_t)rec[GFW_PARAM_NAME_MAX];
                bool take = (ix >= 0) && ((ptype == GFW_MAV_REAL32) || (ptype == GFW_MAV_INT32));
                if (take) {
                    if (defs[ix].type == GFW_PARAM_FLOAT) {
                        take = (ptype == GFW_MAV_REAL32);
                    } else {
                        take = (ptype == GFW_MAV_INT32);
                    }
                }
                if (take) {
                    gfw_real_t checked = GFW_R(0.0);
                    take = gfw_param_check((uint32_t)ix,
                                           record_value(&rec[GFW_PARAM_NAME_MAX + 1U], ptype == GFW_MAV_REAL32),
                                           &checked);
                    if (take) {
                        value[ix] = checked;
                        saved[ix] = true;
                        p->loaded++;
                    }
                }
                if (!take) {
                    p->dropped++;
                }
            }
            for (i = 0U; (i < GFW_PARAM_RULE_PAIR_COUNT) && (broken < 0); i++) {
                if (!rule_holds(&rule_pairs[i], value)) {
                    broken = (int32_t)rule_pairs[i].rule;
                }
            }
            p->broken_rule = broken;
            if (broken >= 0) {
                p->faults |= GFW_PARAMS_FAULT_EEPROM_INVALID;
                p->dirty = true;
            } else {
                if (p->dropped != 0U) {
                    p->faults |= GFW_PARAMS_FAULT_EEPROM_INVALID;
                    p->dirty = true;   /* rewrite without the dropped records */
                }
                for (i = 0U; i < GFW_PARAM_COUNT; i++) {
                    p->value[i] = value[i];
                    p->saved[i] = saved[i];
                }
            }
        }
    }
    return st;
}

/* -- boot.py: the fallback when the law refuses the values ------------------------------------- */

/* the table field `field_of` ("adaptive_table.kp") maps to the law's field `name` ("adaptive_table") */
static bool maps_to(const char *field_of, const char *name)
{
    bool same = true;
    bool done = false;
    uint32_t j = 0U;
    while (same && (!done)) {
        const char a = ((field_of[j] == '.') ? '\0' : field_of[j]);
        same = (a == name[j]);
        done = (a == '\0');
        j++;
    }
    return same;
}

static bool is_period(const char *name)
{
    return maps_to("period", name);
}

/* revert the saved governor parameters whose value differs from the default (those mapping to
 * `field` when it is not NULL); returns how many (count_only: counts, changes nothing) */
static uint32_t revert_saved_differing(gfw_params_t *p, const char *field, bool count_only)
{
    uint32_t n = 0U;
    uint32_t i;
    for (i = 0U; i < GFW_PARAM_COUNT; i++) {
        const gfw_param_def_t *d = &defs[i];
        if ((d->target == GFW_PARAM_TARGET_GOVERNOR) && p->saved[i] && (p->value[i] != d->default_value) &&
            ((field == NULL) || maps_to(d->field, field))) {
            n++;
            if (!count_only) {
                p->value[i] = d->default_value;
                p->saved[i] = false;
            }
        }
    }
    return n;
}

gfw_status_t gfw_params_boot_revert(gfw_params_t *p, const char *field, bool tried, uint32_t *reverted)
{
    gfw_status_t st = GFW_OK;
    uint32_t n = 0U;
    if (p == NULL) {
        st = GFW_E_NULL;
    } else if ((field != NULL) && is_period(field)) {
        st = GFW_E_RANGE;
    } else {
        const char *which = NULL;
        if ((field != NULL) && (!tried) && (revert_saved_differing(p, field, true) != 0U)) {
            which = field;
        }
        if ((which == NULL) && (revert_saved_differing(p, NULL, true) == 0U)) {
            st = GFW_E_STATE;
        } else {
            n = revert_saved_differing(p, which, false);
            p->faults |= GFW_PARAMS_FAULT_EEPROM_INVALID;
        }
    }
    if (reverted != NULL) {
        *reverted = n;
    }
    return st;
}
