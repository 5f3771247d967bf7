/* gfw_rls.c -- mirrors governor_fw/control/rls.py: recursive least squares with forgetting (see
 * gfw_rls.h). The same sums in the same order as rls_step, so theta, P, sigma2 and eps are
 * bit-identical with the Python after every step. */
#include "gfw_rls.h"

#include <stddef.h>

static const char *const field_names[GFW_RLS_F_COUNT] = {
    "", "n", "forgetting", "p0", "trace_max",
};

const char *gfw_rls_field_name(gfw_rls_field_t field)
{
    const char *name = "";
    if ((field > GFW_RLS_F_NONE) && (field < GFW_RLS_F_COUNT)) {
        name = field_names[field];
    }
    return name;
}

/* finite: x - x is 0 (NaN and +-inf give NaN), the Python's v - v != 0.0 test */
static bool finite(gfw_real_t x)
{
    return (x - x) == GFW_R(0.0);
}

/* the parameters in use, never beyond the arrays (init keeps n in 1..GFW_RLS_N_MAX) */
static uint32_t used(const gfw_rls_t *st)
{
    return (st->n < (uint32_t)GFW_RLS_N_MAX) ? st->n : (uint32_t)GFW_RLS_N_MAX;
}

void gfw_rls_construct(gfw_rls_t *st)
{
    uint32_t i;
    uint32_t j;
    if (st != NULL) {
        st->n = (uint32_t)GFW_RLS_N_MAX;
        for (i = 0U; i < (uint32_t)GFW_RLS_N_MAX; i++) {
            st->theta[i] = GFW_R(0.0);
            st->phi[i] = GFW_R(0.0);
            st->pphi[i] = GFW_R(0.0);
            for (j = 0U; j < (uint32_t)GFW_RLS_N_MAX; j++) {
                st->P[i][j] = GFW_R(0.0);
            }
        }
        st->forgetting = GFW_R(1.0);
        st->p0 = GFW_R(1.0e3);
        st->trace_max = GFW_R(4.0e3);
        st->sigma2 = GFW_R(0.0);
        st->eps = GFW_R(0.0);
        st->updates = 0U;
    }
}

gfw_status_t gfw_rls_check(int32_t n, gfw_real_t forgetting, gfw_real_t p0, gfw_real_t trace_max,
                           gfw_rls_field_t *bad)
{
    gfw_status_t rc = GFW_E_RANGE;
    gfw_rls_field_t f = GFW_RLS_F_NONE;
    if ((n < 1) || (n > GFW_RLS_N_MAX)) {
        f = GFW_RLS_F_N;
    } else if (!finite(forgetting)) {
        f = GFW_RLS_F_FORGETTING;
        rc = GFW_E_NOT_FINITE;
    } else if (!finite(p0)) {
        f = GFW_RLS_F_P0;
        rc = GFW_E_NOT_FINITE;
    } else if (!finite(trace_max)) {
        f = GFW_RLS_F_TRACE_MAX;
        rc = GFW_E_NOT_FINITE;
    } else if (!((GFW_R(0.5) <= forgetting) && (forgetting <= GFW_R(1.0)))) {
        f = GFW_RLS_F_FORGETTING;
    } else if (!(p0 > GFW_R(0.0))) {
        f = GFW_RLS_F_P0;
    } else if (trace_max < ((gfw_real_t)n * p0)) {
        f = GFW_RLS_F_TRACE_MAX;
    } else {
        rc = GFW_OK;
    }
    if (bad != NULL) {
        *bad = f;
    }
    return rc;
}

gfw_status_t gfw_rls_init(gfw_rls_t *st, int32_t n, gfw_real_t forgetting, gfw_real_t p0,
                          gfw_real_t trace_max, const gfw_real_t *theta0, gfw_rls_field_t *bad)
{
    gfw_status_t rc;
    if (st == NULL) {
        rc = GFW_E_NULL;
        if (bad != NULL) {
            *bad = GFW_RLS_F_NONE;
        }
    } else {
        rc = gfw_rls_check(n, forgetting, p0, trace_max, bad);
    }
    if (rc == GFW_OK) {
        st->n = (uint32_t)n;
        st->forgetting = forgetting;
        st->p0 = p0;
        st->trace_max = trace_max;
        gfw_rls_reset(st, theta0);
    }
    return rc;
}

void gfw_rls_reset(gfw_rls_t *st, const gfw_real_t *theta0)
{
    uint32_t i;
    uint32_t j;
    if (st != NULL) {
        uint32_t n = used(st);
        for (i = 0U; i < (uint32_t)GFW_RLS_N_MAX; i++) {
            st->theta[i] = ((theta0 != NULL) && (i < n)) ? theta0[i] : GFW_R(0.0);
            st->phi[i] = GFW_R(0.0);
            st->pphi[i] = GFW_R(0.0);
            for (j = 0U; j < (uint32_t)GFW_RLS_N_MAX; j++) {
                st->P[i][j] = ((i == j) && (i < n)) ? st->p0 : GFW_R(0.0);
            }
        }
        st->sigma2 = GFW_R(0.0);
        st->eps = GFW_R(0.0);
        st->updates = 0U;
    }
}

gfw_real_t gfw_rls_trace(const gfw_rls_t *st)
{
    gfw_real_t s = GFW_R(0.0);
    uint32_t i;
    if (st != NULL) {
        uint32_t n = used(st);
        for (i = 0U; i < n; i++) {
            s += st->P[i][i];
        }
    }
    return s;
}

/* theta += K eps and P = (P - P phi phi^T P / den) / lambda (upper triangle, mirrored; no
 * forgetting at the covariance bound), then the eps^2 mean: the accepted step of rls_step */
static void update(gfw_rls_t *st, uint32_t n, gfw_real_t eps, gfw_real_t inv)
{
    gfw_real_t lam = st->forgetting;
    gfw_real_t tr = GFW_R(0.0);
    gfw_real_t scale;
    gfw_real_t w;
    uint32_t i;
    uint32_t j;
    for (i = 0U; i < n; i++) {
        st->theta[i] += st->pphi[i] * inv * eps;
    }
    for (i = 0U; i < n; i++) {
        tr += st->P[i][i] - (st->pphi[i] * st->pphi[i] * inv);
    }
    scale = ((tr / lam) <= st->trace_max) ? (GFW_R(1.0) / lam) : GFW_R(1.0);
    for (i = 0U; i < n; i++) {
        gfw_real_t ki = st->pphi[i] * inv;
        for (j = i; j < n; j++) {
            gfw_real_t v = (st->P[i][j] - (ki * st->pphi[j])) * scale;
            st->P[i][j] = v;
            st->P[j][i] = v;
        }
    }
    st->eps = eps;
    st->updates += 1U;  /* wraps, as the Python's & 0xFFFFFFFF */
    /* sigma2: the mean of eps^2 over the first steps, then EW with the weight 1 - lambda */
    w = GFW_R(1.0) - lam;
    if ((st->updates > 0U) && (((gfw_real_t)st->updates * w) < GFW_R(1.0))) {
        w = GFW_R(1.0) / (gfw_real_t)st->updates;
    }
    st->sigma2 += w * ((eps * eps) - st->sigma2);
}

int32_t gfw_rls_step(gfw_rls_t *st, gfw_real_t y)
{
    int32_t ok = 0;
    if (st != NULL) {
        uint32_t n = used(st);
        gfw_real_t yhat = GFW_R(0.0);
        gfw_real_t eps;
        uint32_t i;
        uint32_t j;
        for (i = 0U; i < n; i++) {
            yhat += st->phi[i] * st->theta[i];
        }
        eps = y - yhat;
        if (finite(eps)) {
            gfw_real_t den = st->forgetting;
            for (i = 0U; i < n; i++) {
                gfw_real_t s = GFW_R(0.0);
                for (j = 0U; j < n; j++) {
                    s += st->P[i][j] * st->phi[j];
                }
                st->pphi[i] = s;
                den += st->phi[i] * s;
            }
            if ((den > GFW_R(0.0)) && finite(den)) {
                update(st, n, eps, GFW_R(1.0) / den);
                ok = 1;
            }
        }
    }
    return ok;
}
