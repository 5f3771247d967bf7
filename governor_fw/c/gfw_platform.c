/* gfw_platform.c -- the boot-time self-test of the build and platform rules (gfw_platform.h).
 *
 * Every operand comes from a volatile object, so the compiler cannot fold the test away at
 * compile time: each check runs on the FPU / the software floating point the firmware's own
 * arithmetic uses, with the compiler's code generation for the flags this file was built with.
 * Build it with the flags of every other file (a check built differently proves nothing).
 */
#include "gfw_platform.h"

#include <math.h>

/* 2^-52 and 2^-53 without relying on DBL_EPSILON's spelling */
#define EPS52 2.220446049250313080847263336181640625e-16
#define EPS53 1.1102230246251565404236316680908203125e-16
/* 2^-1074, the smallest subnormal double; 2^-1022, the smallest normal one */
#define SUBNORMAL_MIN 4.9406564584124654417656879286822137236505980e-324
#define NORMAL_MIN 2.2250738585072013830902327173324040642192159804623318306e-308

/* R1: the sizes and the significand of binary64, and the two's complement wrap of int32_t */
static uint32_t check_binary64(void)
{
    volatile double one = 1.0;
    volatile double eps = EPS52;
    volatile uint32_t all_ones = 0xFFFFFFFFU;
    const double above = one + eps;          /* 1 + 2^-52: the next double after 1 */
    uint32_t bad = GFW_PLATFORM_OK;
    if ((sizeof(double) != 8U) || (!(above > one)) || (!((above - one) == eps))) {
        bad = GFW_PLATFORM_BINARY64;
    }
    if ((int32_t)all_ones != (int32_t)-1) {
        bad = GFW_PLATFORM_BINARY64;
    }
    return bad;
}

/* R2: (1 + 2^-53) - 1 is 0 in binary64 (the sum rounds to 1, a tie to even); with excess
 * precision (x87) or reassociation to (1 - 1) + 2^-53 it is 2^-53 */
static uint32_t check_eval_method(void)
{
    volatile double one = 1.0;
    volatile double half_eps = EPS53;
    const double d = (one + half_eps) - one;
    return (d == 0.0) ? GFW_PLATFORM_OK : GFW_PLATFORM_EVAL_METHOD;
}

/* R3: a = 1 + 2^-27, a a = 1 + 2^-26 + 2^-54 exactly. Rounded (two roundings), a a - (1 + 2^-26)
 * is 0; fused into one fma it is 2^-54. */
static uint32_t check_contraction(void)
{
    volatile double a = 1.0000000074505805969238281250;     /* 1 + 2^-27 */
    volatile double c = -1.0000000149011611938476562500;    /* -(1 + 2^-26) */
    const double x = a;
    const double r = (x * x) + c;      /* the expression a contracting compiler fuses */
    return (r == 0.0) ? GFW_PLATFORM_OK : GFW_PLATFORM_CONTRACTION;
}

/* R4: NaN and infinity exist and are recognised (-ffinite-math-only folds isnan to false) */
static uint32_t check_nan(void)
{
    volatile double zero = 0.0;
    volatile double one = 1.0;
    const double nan_v = zero / zero;
    const double inf_v = one / zero;
    uint32_t bad = GFW_PLATFORM_OK;
    if ((isnan(nan_v) == 0) || (nan_v == nan_v) || (isinf(inf_v) == 0) || (isfinite(inf_v) != 0)) {
        bad = GFW_PLATFORM_NAN;
    }
    if ((isfinite(one) == 0) || (!(inf_v > 1.0e308))) {
        bad = GFW_PLATFORM_NAN;
    }
    return bad;
}

/* R5: a subnormal result (flush-to-zero) and a subnormal operand (denormals-are-zero) */
static uint32_t check_subnormal(void)
{
    volatile double normal_min = NORMAL_MIN;
    volatile double eps = EPS52;
    volatile double sub_min = SUBNORMAL_MIN;
    volatile double result = 0.0;
    volatile double operand = 0.0;
    uint32_t bad = GFW_PLATFORM_OK;
    result = normal_min * eps;                 /* 2^-1074: FTZ gives 0 */
    operand = sub_min + sub_min;               /* 2^-1073: DAZ reads the operands as 0 */
    if ((!(result > 0.0)) || (!(result == sub_min))) {
        bad = GFW_PLATFORM_SUBNORMAL;
    }
    if ((!(operand > sub_min)) || (!((operand * 0.5) == sub_min))) {
        bad = GFW_PLATFORM_SUBNORMAL;
    }
    return bad;
}

/* R6: round to nearest, ties to even (each result stored before it is compared, so R2 cannot
 * mask it) */
static uint32_t check_rounding(void)
{
    volatile double one = 1.0;
    volatile double eps = EPS52;
    volatile double up = 0.0;
    volatile double down = 0.0;
    volatile double tie = 0.0;
    uint32_t bad = GFW_PLATFORM_OK;
    up = one + (0.75 * eps);                   /* nearest: 1 + 2^-52 (toward zero / down: 1) */
    down = -one - (0.75 * eps);                /* nearest: -(1 + 2^-52) (toward zero / up: -1) */
    tie = (one + eps) + (0.5 * eps);           /* a tie between 1 + 2^-52 and 1 + 2^-51: even */
    if ((!(up == (one + eps))) || (!(down == (-one - eps)))) {
        bad = GFW_PLATFORM_ROUNDING;
    }
    if (!(tie == (one + (2.0 * eps)))) {
        bad = GFW_PLATFORM_ROUNDING;
    }
    return bad;
}

uint32_t gfw_platform_check(void)
{
    return check_binary64() | check_eval_method() | check_contraction() | check_nan()
           | check_subnormal() | check_rounding();
}

const char *gfw_platform_rule_name(uint32_t bit)
{
    const char *name;
    switch (bit) {
    case GFW_PLATFORM_BINARY64:
        name = "binary64";
        break;
    case GFW_PLATFORM_EVAL_METHOD:
        name = "eval_method";
        break;
    case GFW_PLATFORM_CONTRACTION:
        name = "contraction";
        break;
    case GFW_PLATFORM_NAN:
        name = "nan";
        break;
    case GFW_PLATFORM_SUBNORMAL:
        name = "subnormal";
        break;
    case GFW_PLATFORM_ROUNDING:
        name = "rounding";
        break;
    default:
        name = "";
        break;
    }
    return name;
}
