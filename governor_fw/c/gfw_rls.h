/* gfw_rls.h -- mirrors governor_fw/control/rls.py: recursive least squares with a forgetting
 * factor, the estimator of the self-tuning governor (gfw_selftune).
 *
 * For y(k) = phi(k)^T theta + e(k), n <= GFW_RLS_N_MAX parameters, forgetting lambda:
 *     eps = y - phi^T theta,  P phi,  K = P phi / (lambda + phi^T P phi),  theta += K eps,
 *     P = [P - K (P phi)^T] / lambda  (no division by lambda when trace(P) would exceed
 *     trace_max: P cannot wind up),
 * and sigma2, the mean of eps^2 (plain over the first 1/(1 - lambda) steps, then weighted 1 -
 * lambda). The same loops in the same order as rls.py (upper triangle, mirrored), so every
 * double is bit-identical. Fixed cost (n^2 multiply-adds), no allocation.
 *
 * One record, field for field RlsState: n .. trace_max are written by init only; the caller
 * fills phi[0..n-1] before each step.
 */
#ifndef GFW_RLS_H
#define GFW_RLS_H

#include "gfw_types.h"

#define GFW_RLS_N_MAX 4   /* RLS_N_MAX */

/* The argument a refused init names (the name rls.py puts after "rls " in its ValueError). */
typedef enum {
    GFW_RLS_F_NONE = 0,
    GFW_RLS_F_N,            /* "n" */
    GFW_RLS_F_FORGETTING,   /* "forgetting" */
    GFW_RLS_F_P0,           /* "p0" */
    GFW_RLS_F_TRACE_MAX,    /* "trace_max" */
    GFW_RLS_F_COUNT
} gfw_rls_field_t;

/* RlsState. Units: theta and phi those of the regression, eps of y, sigma2 of y^2. */
typedef struct {
    uint32_t n;                                  /* parameters in use, 1..GFW_RLS_N_MAX */
    gfw_real_t theta[GFW_RLS_N_MAX];                 /* estimate theta */
    gfw_real_t P[GFW_RLS_N_MAX][GFW_RLS_N_MAX];      /* covariance (scaled by sigma^2) */
    gfw_real_t phi[GFW_RLS_N_MAX];                   /* regressor of the next step (the caller's) */
    gfw_real_t pphi[GFW_RLS_N_MAX];                  /* work vector P phi */
    gfw_real_t forgetting;                           /* lambda, [0.5, 1] */
    gfw_real_t p0;                                   /* P(0) = p0 I, > 0 */
    gfw_real_t trace_max;                            /* bound of trace(P), >= n p0 */
    gfw_real_t sigma2;                               /* mean of eps^2 (noise variance) */
    gfw_real_t eps;                                  /* last prediction error */
    uint32_t updates;                            /* steps taken since the reset (wraps) */
} gfw_rls_t;

/* Name of a field ("n", "forgetting", "p0", "trace_max"), "" for NONE / out of range. */
const char *gfw_rls_field_name(gfw_rls_field_t field);

/* RlsState(): the defaults of a fresh record (n = 4, lambda = 1, p0 = 1e3, trace_max = 4e3,
 * everything else 0). Any time; NULL: nothing. */
void gfw_rls_construct(gfw_rls_t *st);

/* rls_check: the checks of rls_init in its order, writing nothing: n in 1..GFW_RLS_N_MAX;
 * forgetting, p0, trace_max finite (in that order); forgetting in [0.5, 1]; p0 > 0;
 * trace_max >= n p0. GFW_OK, GFW_E_NOT_FINITE or GFW_E_RANGE with *bad (may be NULL). */
gfw_status_t gfw_rls_check(int32_t n, gfw_real_t forgetting, gfw_real_t p0, gfw_real_t trace_max,
                           gfw_rls_field_t *bad);

/* rls_init: check, then configure `st` and reset it with theta0 (n values; NULL: zeros).
 * Outside the tick. GFW_OK; GFW_E_NULL (st NULL); else the status of gfw_rls_check, nothing
 * written. */
gfw_status_t gfw_rls_init(gfw_rls_t *st, int32_t n, gfw_real_t forgetting, gfw_real_t p0,
                          gfw_real_t trace_max, const gfw_real_t *theta0, gfw_rls_field_t *bad);

/* rls_reset: theta = theta0 (its first n values; NULL: 0), P = p0 I, phi = pphi = 0, sigma2 =
 * eps = 0, no updates. theta0 is read, not kept. Any time; NULL st: nothing. */
void gfw_rls_reset(gfw_rls_t *st, const gfw_real_t *theta0);

/* rls_trace: trace(P) over the n parameters in use. NULL: 0. */
gfw_real_t gfw_rls_trace(const gfw_rls_t *st);

/* rls_step: one step with the regressor st->phi[0..n-1] and the measurement y. Returns 1 when
 * the estimate was updated; 0 when refused (a non-finite prediction error, or a denominator
 * lambda + phi^T P phi not finite and positive): then only the work vector pphi may have
 * changed, as in rls.py. Any double accepted. NULL: 0. */
int32_t gfw_rls_step(gfw_rls_t *st, gfw_real_t y);

#endif /* GFW_RLS_H */
