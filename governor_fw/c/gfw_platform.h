/* gfw_platform.h -- the build and platform rules the C firmware needs to give the Python
 * reference's bits (no Python counterpart: the Python interpreter is the IEEE binary64 machine
 * these rules describe). Every gfw_* file includes this header through gfw_types.h.
 *
 * The rules (PORTING.md, "Build rules"):
 *   R1 double is IEEE-754 binary64, integers two's complement (the float build, GFW_FLOAT32: float is
 *      IEEE-754 binary32, and R2..R6 apply to float; the self-test runs on the build's real type).
 *   R2 no excess precision: FLT_EVAL_METHOD == 0 (each operation rounded to double).
 *   R3 no contraction of a * b + c into a fused multiply-add (-ffp-contract=off).
 *   R4 no value-changing optimisation (-ffast-math and its parts: finite-math-only, reassociation).
 *   R5 no flush-to-zero / denormals-are-zero: subnormal results and operands are kept.
 *   R6 rounding to nearest, ties to even (the default mode, never changed at run time).
 *   R7 >> of a negative signed integer is arithmetic (sign-extending), as the Python's >>: for a
 *      port's own code; the firmware's sources shift no negative value.
 *
 * What the compiler can tell is refused below with #error (R1 from <float.h>, R2, R4, R7).
 * What it cannot (R3: no macro says contraction is on; __FP_FAST_FMA only says fma() is fast, and
 * is defined with -mfma whether or not a * b + c gets fused; R5 and R6: set at run time, by start-up
 * code or by a library such as gcc's crtfastmath.o) is checked by gfw_platform_check(), which
 * tests R1 to R6 again on the running core. Call it once at boot, before the application's init,
 * and keep the outputs in their safe state when it returns non-zero.
 */
#ifndef GFW_PLATFORM_H
#define GFW_PLATFORM_H

#include <float.h>
#include <stdint.h>

/* The firmware's real type (PORTING.md, "The float32 build"): double by default (IEEE binary64,
 * the Python reference's arithmetic, bit-identical with it), float (IEEE binary32, for cores with
 * a single-precision FPU such as the Cortex-M4F) when the build defines GFW_FLOAT32. Every
 * floating-point object, constant and math call of the firmware goes through these names, so the
 * float build contains no double operation (it builds clean with -Wdouble-promotion
 * -Wfloat-conversion -Werror) and links no double helper.
 *   GFW_R(c)       a constant of the real type: c in the double build, c with the f suffix (the
 *                  compiler rounds the decimal once, correctly, to binary32) in the float build
 *   GFW_FLOOR ...  the math function of the real type (floor / floorf, ...)
 *   GFW_REAL_MAX   DBL_MAX / FLT_MAX */
#include <math.h>

#if defined(GFW_FLOAT32)
typedef float gfw_real_t;
#define GFW_R(c) (c##f)
#define GFW_FLOOR(x) floorf(x)
#define GFW_CEIL(x) ceilf(x)
#define GFW_RINT(x) rintf(x)
#define GFW_FABS(x) fabsf(x)
#define GFW_SQRT(x) sqrtf(x)
#define GFW_LDEXP(x, e) ldexpf((x), (e))
#define GFW_REAL_MAX FLT_MAX
#define GFW_REAL_BITS 32U
#else
typedef double gfw_real_t;
#define GFW_R(c) (c)
#define GFW_FLOOR(x) floor(x)
#define GFW_CEIL(x) ceil(x)
#define GFW_RINT(x) rint(x)
#define GFW_FABS(x) fabs(x)
#define GFW_SQRT(x) sqrt(x)
#define GFW_LDEXP(x, e) ldexp((x), (e))
#define GFW_REAL_MAX DBL_MAX
#define GFW_REAL_BITS 64U
#endif


/* Each <float.h> test only where its macros are defined: every C99 compiler defines them, and a
 * checker that does not read the system headers (cppcheck) must not stop at the #error. */
/* R1: binary64 (radix 2, 53-bit significand, exponents -1021..1024 as <float.h> counts them) */
#if defined(GFW_FLOAT32)
/* the float build (GFW_FLOAT32, gfw_types.h): the same rules for float, IEEE-754 binary32 (radix 2,
 * 24-bit significand, exponents -125..128 as <float.h> counts them); double is not used */
#if defined(FLT_RADIX) && defined(FLT_MANT_DIG) && defined(FLT_MAX_EXP) && defined(FLT_MIN_EXP)
#if (FLT_RADIX != 2) || (FLT_MANT_DIG != 24) || (FLT_MAX_EXP != 128) || (FLT_MIN_EXP != -125)
#error "gfw: the GFW_FLOAT32 build needs float to be IEEE-754 binary32"
#endif
#endif
#else
#if defined(FLT_RADIX) && defined(DBL_MANT_DIG) && defined(DBL_MAX_EXP) && defined(DBL_MIN_EXP)
#if (FLT_RADIX != 2) || (DBL_MANT_DIG != 53) || (DBL_MAX_EXP != 1024) || (DBL_MIN_EXP != -1021)
#error "gfw: double must be IEEE-754 binary64 (a 32-bit double, e.g. avr-gcc or -fshort-double, changes every result)"
#endif
#endif
#endif
/* R2 */
#if defined(FLT_EVAL_METHOD) && (FLT_EVAL_METHOD != 0)
#error "gfw: needs FLT_EVAL_METHOD == 0 (x87 excess precision, -mfpmath=387 or i386 without -msse2 -mfpmath=sse, changes the bits)"
#endif
/* R4: gcc and clang announce -ffast-math and -ffinite-math-only (which folds isnan() to false) */
#if defined(__FAST_MATH__)
#error "gfw: -ffast-math breaks bit-exactness (reassociation, reciprocals, flush-to-zero, NaN checks)"
#endif
#if defined(__FINITE_MATH_ONLY__) && (__FINITE_MATH_ONLY__ != 0)
#error "gfw: -ffinite-math-only removes the NaN and infinity checks the firmware's fault handling needs"
#endif
/* R7: the preprocessor computes in the target's intmax_t with the compiler's own >> (gcc and
 * clang document one behaviour for both: sign extension). Compile time only: the firmware's
 * sources shift no negative value (MISRA C:2012 rule 10.1, which the MISRA check enforces; the
 * Q2.29 kernel floors with unsigned shifts), so a run-time test would be the one violation. */
#if ((-1 >> 1) != -1) || ((-5 >> 1) != -3)
#error "gfw: >> of a negative integer must be arithmetic (sign-extending)"
#endif

#if defined(GFW_FLOAT32)
/* The float build's compensated sum (PORTING.md, "The float32 build"), for the accumulators
 * (the PID integral and accumulator, the ramps): a + b rounded, and in *lost
 * exactly what the rounding dropped (Knuth's TwoSum, six operations, any magnitudes). An integral
 * carries *lost into its next sum, so an increment below half a unit in the last place of the
 * integral is not dropped and a larger one is not rounded step after step. Pure, any time. */
static inline gfw_real_t gfw_sum_compensated(gfw_real_t a, gfw_real_t b, gfw_real_t *lost)
{
    const gfw_real_t t = a + b;
    const gfw_real_t bp = t - a;
    const gfw_real_t ap = t - bp;
    *lost = (a - ap) + (b - bp);
    return t;
}
#endif

/* The rules gfw_platform_check() found broken, one bit each (0: all hold). */
#define GFW_PLATFORM_OK          0x00U
#define GFW_PLATFORM_BINARY64    0x01U   /* R1: binary64 (float build: binary32) significand, int32 wrap */
#define GFW_PLATFORM_EVAL_METHOD 0x02U   /* R2: (1 + 2^-53) - 1 kept its 2^-53 (excess precision) */
#define GFW_PLATFORM_CONTRACTION 0x04U   /* R3: a * b + c was fused (one rounding instead of two) */
#define GFW_PLATFORM_NAN         0x08U   /* R4: a NaN or an infinity not recognised as such */
#define GFW_PLATFORM_SUBNORMAL   0x10U   /* R5: a subnormal result or operand flushed to zero */
#define GFW_PLATFORM_ROUNDING    0x20U   /* R6: not round-to-nearest-even */
#define GFW_PLATFORM_RULES       6U      /* number of bits above */

/* Test rules R1..R6 on the running core and return the GFW_PLATFORM_* bits of those broken
 * (GFW_PLATFORM_OK when all hold). Pure: no state, no I/O, a few hundred instructions. Boot, task
 * context, before gfw_app_init; also valid at any later time (a changed FPU mode shows). */
uint32_t gfw_platform_check(void);

/* The rule of one GFW_PLATFORM_* bit as text (e.g. "contraction"); "" for 0 or several bits. */
const char *gfw_platform_rule_name(uint32_t bit);

#endif /* GFW_PLATFORM_H */
