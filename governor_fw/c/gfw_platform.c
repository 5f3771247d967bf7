/* gfw_platform.c -- the boot-time self-test of the build and platform rules (gfw_platform.h).
 *
 * Every operand comes from a volatile object, so the compiler cannot fold the test away at
 * compile time: each check runs on the FPU / the software floating point the firmware's own
 * arithmetic uses, with the compiler's code generation for the flags this file was built with.
 * Build it with the flags of every other file (a check built differently proves nothing).
 */
#include "gfw_platform.h"

#include <math.h>

#if defined(GFW_FLOAT32)
/* the float build (binary32): 2^-23, 2^-24; 2^-149 the smallest subnormal, 2^-126 the smallest
 * normal float; 1 + 2^-12 and -(1 + 2^-11) for the contraction test; a value above 1e38 */
#define EPS52 1.1920928955078125e-7f
#define EPS53 5.9604644775390625e-8f
#define SUBNORMAL_MIN 1.40129846432481707092e-45f
#define NORMAL_MIN 1.17549435082228750797e-38f
#define FMA_A 1.000244140625f
#define FMA_C (-1.00048828125f)
#define REAL_HUGE 1.0e38f
#else
/* 2^-52 and 2^-53 without relying on DBL_EPSILON's spelling */
#define EPS52 2.220446049250313080847263336181640625e-16
#define EPS53 1.1102230246251565404236316680908203125e-16
/* 2^-1074, the smallest subnormal double; 2^-1022, the smallest normal one */
#define SUBNORMAL_MIN 4.9406564584124654417656879286822137236505980e-324
#define NORMAL_MIN 2.2250738585072013830902327173324040642192159804623318306e-308
#define FMA_A 1.0000000074505805969238281250     /* 1 + 2^-27 */
#define FMA_C (-1.0000000149011611938476562500)  /* -(1 + 2^-26) */
#define REAL_HUGE 1.0e308
#endif

/* R1: the sizes and the significand of binary64 (binary32 in the float build), and the two's complement wrap of int32_t */
static uint32_t check_binary64(void)
{
    volatile gfw_real_t one = GFW_R(1.0);
    volatile gfw_real_t eps = EPS52;
    volatile uint32_t all_ones = 0xFFFFFFFFU;
    const gfw_real_t above = one + eps;          /* 1 + 2^-52: the next gfw_real_t after 1 */
    uint32_t bad = GFW_PLATFORM_OK;
    if ((sizeof(gfw_real_t) != (GFW_REAL_BITS / 8U)) || (!(above > one)) || (!((above - one) == eps))) {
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
    volatile gfw_real_t one = GFW_R(1.0);
    volatile gfw_real_t half_eps = EPS53;
    const gfw_real_t d = (one + half_eps) - one;
    return (d == GFW_R(0.0)) ? GFW_PLATFORM_OK : GFW_PLATFORM_EVAL_METHOD;
}

/* R3: a = 1 + 2^-27, a a = 1 + 2^-26 + 2^-54 exactly. Rounded (two roundings), a a - (1 + 2^-26)
 * is 0; fused into one fma it is 2^-54. */
static uint32_t check_contraction(void)
{
    volatile gfw_real_t a = FMA_A;
    volatile gfw_real_t c = FMA_C;
    const gfw_real_t x = a;
    const gfw_real_t r = (x * x) + c;      /* the expression a contracting compiler fuses */
    return (r == GFW_R(0.0)) ? GFW_PLATFORM_OK : GFW_PLATFORM_CONTRACTION;
}

/* R4: NaN and infinity exist and are recognised (-ffinite-math-only folds isnan to false) */
static uint32_t check_nan(void)
{
    volatile gfw_real_t zero = GFW_R(0.0);
    volatile gfw_real_t one = GFW_R(1.0);
    const gfw_real_t nan_v = zero / zero;
    const gfw_real_t inf_v = one / zero;
    uint32_t bad = GFW_PLATFORM_OK;
    if ((isnan(nan_v) == 0) || (nan_v == nan_v) || (isinf(inf_v) == 0) || (isfinite(inf_v) != 0)) {
        bad = GFW_PLATFORM_NAN;
    }
    if ((isfinite(one) == 0) || (!(inf_v > REAL_HUGE))) {
        bad = GFW_PLATFORM_NAN;
    }
    return bad;
}

/* R5: a subnormal result (flush-to-zero) and a subnormal operand (denormals-are-zero) */
static uint32_t check_subnormal(void)
{
    volatile gfw_real_t normal_min = NORMAL_MIN;
    volatile gfw_real_t eps = EPS52;
    volatile gfw_real_t sub_min = SUBNORMAL_MIN;
    volatile gfw_real_t result = GFW_R(0.0);
    volatile gfw_real_t operand = GFW_R(0.0);
    uint32_t bad = GFW_PLATFORM_OK;
    result = normal_min * eps;                 /* 2^-1074: FTZ gives 0 */
    operand = sub_min + sub_min;               /* 2^-1073: DAZ reads the operands as 0 */
    if ((!(result > GFW_R(0.0))) || (!(result == sub_min))) {
        bad = GFW_PLATFORM_SUBNORMAL;
    }
    if ((!(operand > sub_min)) || (!((operand * GFW_R(0.5)) == sub_min))) {
        bad = GFW_PLATFORM_SUBNORMAL;
    }
    return bad;
}

/* R6: round to nearest, ties to even (each result stored before it is compared, so R2 cannot
 * mask it) */
static uint32_t check_rounding(void)
{
    volatile gfw_real_t one = GFW_R(1.0);
    volatile gfw_real_t eps = EPS52;
    volatile gfw_real_t up = GFW_R(0.0);
    volatile gfw_real_t down = GFW_R(0.0);
    volatile gfw_real_t tie = GFW_R(0.0);
    uint32_t bad = GFW_PLATFORM_OK;
    up = one + (GFW_R(0.75) * eps);                   /* nearest: 1 + 2^-52 (toward zero / down: 1) */
    down = -one - (GFW_R(0.75) * eps);                /* nearest: -(1 + 2^-52) (toward zero / up: -1) */
    tie = (one + eps) + (GFW_R(0.5) * eps);           /* a tie between 1 + 2^-52 and 1 + 2^-51: even */
    if ((!(up == (one + eps))) || (!(down == (-one - eps)))) {
        bad = GFW_PLATFORM_ROUNDING;
    }
    if (!(tie == (one + (GFW_R(2.0) * eps)))) {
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
