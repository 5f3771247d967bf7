/* gfw_adaptive.c -- mirrors governor_fw/control/adaptive.py: the adaptive gain table and the
 * bilinear table (see gfw_adaptive.h). The same operations in the same order as the Python, so
 * the gains and the retuned cells are bit-identical. */
#include "gfw_adaptive.h"

#include <math.h>
#include <stddef.h>

#define N_MAX GFW_ADAPTIVE_POINTS_MAX
#define INF ((double)INFINITY)

static const char *const field_names[GFW_ADAPTIVE_F_COUNT] = {
    "", "adaptive.kp.heads", "adaptive.kp.powers", "adaptive.kp", "adaptive.ki", "adaptive.kd",
};

static const char *const problem_texts[GFW_ADAPTIVE_P_COUNT] = {
    "",
    "axis must be 1-D with at least 2 points",
    "values must be finite",
    "axis must be strictly increasing",
    "table values must be > 0",
    "table values must be >= 0.0",
};

const char *gfw_adaptive_field_name(gfw_adaptive_field_t field)
{
    const char *name = "";
    if ((field > GFW_ADAPTIVE_F_NONE) && (field < GFW_ADAPTIVE_F_COUNT)) {
        name = field_names[field];
    }
    return name;
}

const char *gfw_adaptive_problem_text(gfw_adaptive_problem_t problem)
{
    const char *text = "";
    if ((problem > GFW_ADAPTIVE_P_NONE) && (problem < GFW_ADAPTIVE_P_COUNT)) {
        text = problem_texts[problem];
    }
    return text;
}

/* ---- bilinear table ------------------------------------------------------------------------ */

/* Python's bisect_right: the number of a[0..n) <= x (a NaN x compares false: n) */
static uint32_t bisect_right(const double *a, uint32_t n, double x)
{
    uint32_t lo = 0U;
    uint32_t hi = n;
    while (lo < hi) {
        uint32_t mid = (lo + hi) / 2U;
        if (x < a[mid]) {
            hi = mid;
        } else {
            lo = mid + 1U;
        }
    }
    return lo;
}

/* the cell index of x on an axis of n points (bisect_right - 1, at most n - 2) */
static uint32_t cell_of(const double *a, uint32_t n, double x)
{
    uint32_t k = bisect_right(a, n, x);
    uint32_t i = (k > 0U) ? (k - 1U) : 0U;  /* k >= 1 after the clamp (a[0] <= x) */
    if (i > (n - 2U)) {
        i = n - 2U;
    }
    return i;
}

void gfw_bilinear_locate(gfw_bilinear_cell_t *c, const double *u_axis, uint32_t nu,
                         const double *v_axis, uint32_t nv, double u, double v)
{
    if ((c != NULL) && (u_axis != NULL) && (v_axis != NULL) && (nu >= 2U) && (nv >= 2U)) {
        bool clamped = false;
        uint32_t i;
        uint32_t j;
        if (u <= u_axis[0]) {
            clamped = u < u_axis[0];
            u = u_axis[0];
        } else if (u >= u_axis[nu - 1U]) {
            clamped = u > u_axis[nu - 1U];
            u = u_axis[nu - 1U];
        } else {
            /* inside */
        }
        if (v <= v_axis[0]) {
            clamped = clamped || (v < v_axis[0]);
            v = v_axis[0];
        } else if (v >= v_axis[nv - 1U]) {
            clamped = clamped || (v > v_axis[nv - 1U]);
            v = v_axis[nv - 1U];
        } else {
            /* inside */
        }
        i = cell_of(u_axis, nu, u);
        j = cell_of(v_axis, nv, v);
        c->i = i;
        c->j = j;
        c->fu = (u - u_axis[i]) / (u_axis[i + 1U] - u_axis[i]);
        c->fv = (v - v_axis[j]) / (v_axis[j + 1U] - v_axis[j]);
        c->clamped = clamped;
    }
}

double gfw_bilinear_interp(const gfw_bilinear_cell_t *c, const double *values, uint32_t stride)
{
    double result = NAN;
    if ((c != NULL) && (values != NULL)) {
        const double *r0 = &values[c->i * stride];
        const double *r1 = &values[(c->i + 1U) * stride];
        uint32_t j = c->j;
        double fv = c->fv;
        double a = r0[j] + (fv * (r0[j + 1U] - r0[j]));
        double b = r1[j] + (fv * (r1[j + 1U] - r1[j]));
        result = a + (c->fu * (b - a));
    }
    return result;
}

/* ---- validation ---------------------------------------------------------------------------- */

static gfw_adaptive_problem_t check_axis(const double *a, uint32_t n)
{
    gfw_adaptive_problem_t p = GFW_ADAPTIVE_P_NONE;
    uint32_t k;
    if ((n < 2U) || (n > N_MAX)) {
        p = GFW_ADAPTIVE_P_POINTS;
    } else {
        for (k = 0U; k < n; k++) {
            if ((isfinite(a[k]) == 0) && (p == GFW_ADAPTIVE_P_NONE)) {
                p = GFW_ADAPTIVE_P_NOT_FINITE;
            }
        }
        for (k = 0U; (k + 1U) < n; k++) {
            if (!((a[k + 1U] - a[k]) > 0.0) && (p == GFW_ADAPTIVE_P_NONE)) {
                p = GFW_ADAPTIVE_P_NOT_INCREASING;
            }
        }
    }
    return p;
}

/* finite over the n0 x n1 grid first (as _grid), then the lower bound: `strict` kp > lo, else
 * >= lo */
static gfw_adaptive_problem_t check_grid(const double (*g)[N_MAX], uint32_t n0, uint32_t n1,
                                         bool strict)
{
    gfw_adaptive_problem_t p = GFW_ADAPTIVE_P_NONE;
    uint32_t i;
    uint32_t j;
    for (i = 0U; i < n0; i++) {
        for (j = 0U; j < n1; j++) {
            if ((isfinite(g[i][j]) == 0) && (p == GFW_ADAPTIVE_P_NONE)) {
                p = GFW_ADAPTIVE_P_NOT_FINITE;
            }
        }
    }
    for (i = 0U; i < n0; i++) {
        for (j = 0U; j < n1; j++) {
            if (p == GFW_ADAPTIVE_P_NONE) {
                if (strict && (g[i][j] <= 0.0)) {
                    p = GFW_ADAPTIVE_P_NOT_POSITIVE;
                } else if (!strict && (g[i][j] < 0.0)) {
                    p = GFW_ADAPTIVE_P_NEGATIVE;
                } else {
                    /* in range */
                }
            }
        }
    }
    return p;
}

gfw_status_t gfw_adaptive_validate(const gfw_adaptive_cfg_t *cfg, gfw_adaptive_field_t *bad,
                                   gfw_adaptive_problem_t *problem)
{
    gfw_status_t st = GFW_OK;
    gfw_adaptive_field_t f = GFW_ADAPTIVE_F_NONE;
    gfw_adaptive_problem_t p = GFW_ADAPTIVE_P_NONE;
    if (cfg == NULL) {
        st = GFW_E_NULL;
    } else {
        p = check_axis(cfg->heads, cfg->n_heads);
        f = GFW_ADAPTIVE_F_HEADS;
        if (p == GFW_ADAPTIVE_P_NONE) {
            p = check_axis(cfg->powers, cfg->n_powers);
            f = GFW_ADAPTIVE_F_POWERS;
        }
        if (p == GFW_ADAPTIVE_P_NONE) {
            p = check_grid(cfg->kp, cfg->n_heads, cfg->n_powers, true);
            f = GFW_ADAPTIVE_F_KP;
        }
        if (p == GFW_ADAPTIVE_P_NONE) {
            p = check_grid(cfg->ki, cfg->n_heads, cfg->n_powers, false);
            f = GFW_ADAPTIVE_F_KI;
        }
        if (p == GFW_ADAPTIVE_P_NONE) {
            p = check_grid(cfg->kd, cfg->n_heads, cfg->n_powers, false);
            f = GFW_ADAPTIVE_F_KD;
        }
        if (p == GFW_ADAPTIVE_P_NONE) {
            f = GFW_ADAPTIVE_F_NONE;
        } else if (p == GFW_ADAPTIVE_P_NOT_FINITE) {
            st = GFW_E_NOT_FINITE;
        } else {
            st = GFW_E_RANGE;
        }
    }
    if (bad != NULL) {
        *bad = f;
    }
    if (problem != NULL) {
        *problem = p;
    }
    return st;
}

/* ---- the gain table ------------------------------------------------------------------------ */

gfw_status_t gfw_adaptive_init(gfw_adaptive_t *s, const gfw_adaptive_cfg_t *cfg,
                               gfw_adaptive_field_t *bad, gfw_adaptive_problem_t *problem)
{
    gfw_status_t st = gfw_adaptive_validate(cfg, bad, problem);
    if ((st == GFW_OK) && (s == NULL)) {
        st = GFW_E_NULL;
    }
    if (st == GFW_OK) {
        uint32_t i;
        uint32_t j;
        for (i = 0U; i < N_MAX; i++) {
            for (j = 0U; j < N_MAX; j++) {
                s->kp_cells[i][j] = cfg->kp[i][j];
                s->ki_cells[i][j] = cfg->ki[i][j];
                s->kd_cells[i][j] = cfg->kd[i][j];
            }
        }
        s->cell.i = 0U;
        s->cell.j = 0U;
        s->cell.fu = 0.0;
        s->cell.fv = 0.0;
        s->cell.clamped = false;
        s->clamped = false;
        s->kp = 0.0;
        s->ti = INF;
        s->td = 0.0;
        (void)gfw_adaptive_update(s, cfg, cfg->heads[0], cfg->powers[0]);
    }
    return st;
}

bool gfw_adaptive_update(gfw_adaptive_t *s, const gfw_adaptive_cfg_t *cfg, double head,
                         double power)
{
    bool ok = false;
    if ((s != NULL) && (cfg != NULL) && (isfinite(head) != 0) && (isfinite(power) != 0)) {
        double kp;
        double ki;
        double kd;
        double ti = INF;
        double td = 0.0;
        gfw_bilinear_locate(&s->cell, cfg->heads, cfg->n_heads, cfg->powers, cfg->n_powers,
                            head, power);
        kp = gfw_bilinear_interp(&s->cell, &s->kp_cells[0][0], N_MAX);
        ki = gfw_bilinear_interp(&s->cell, &s->ki_cells[0][0], N_MAX);
        kd = gfw_bilinear_interp(&s->cell, &s->kd_cells[0][0], N_MAX);
        /* kernel gains only: Kp in (0, inf), T_I > 0, T_D finite (rounding in an extreme table,
         * or a NaN corner, gives others) */
        ok = (kp > 0.0) && (kp < INF);
        if (ok) {
            if (ki > 0.0) {
                ti = kp / ki;
            }
            td = kd / kp;
            ok = (ti > 0.0) && (td < INF);
        }
        if (ok) {
            s->kp = kp;
            s->ti = ti;
            s->td = td;
            s->clamped = s->cell.clamped;
        }
    }
    return ok;
}

static double clamp(double x, double lo, double hi)
{
    double r = x;
    if (x < lo) {
        r = lo;
    } else if (x > hi) {
        r = hi;
    } else {
        /* inside */
    }
    return r;
}

typedef struct {
    double w00;
    double w01;
    double w10;
    double w11;
    double inv;
} weights_t;

static void retune_cell(double (*t)[N_MAX], uint32_t i, uint32_t j, const weights_t *w,
                        double now, double target, double step_max, double lo, double hi)
{
    double d = target - now;
    double lim = step_max * now;
    if (d > lim) {
        d = lim;
    } else if (d < -lim) {
        d = -lim;
    } else {
        /* inside the step */
    }
    d *= w->inv;
    t[i][j] = clamp(t[i][j] + (w->w00 * d), lo, hi);
    t[i][j + 1U] = clamp(t[i][j + 1U] + (w->w01 * d), lo, hi);
    t[i + 1U][j] = clamp(t[i + 1U][j] + (w->w10 * d), lo, hi);
    t[i + 1U][j + 1U] = clamp(t[i + 1U][j + 1U] + (w->w11 * d), lo, hi);
}

void gfw_adaptive_retune(gfw_adaptive_t *s, const gfw_adaptive_cfg_t *cfg, double head,
                         double power, double kp, double ki, double step_max, double kp_lo,
                         double kp_hi, double ki_lo, double ki_hi)
{
    if ((s != NULL) && (cfg != NULL)) {
        weights_t w;
        double fu;
        double fv;
        double kp_now;
        double ki_now;
        gfw_bilinear_locate(&s->cell, cfg->heads, cfg->n_heads, cfg->powers, cfg->n_powers,
                            head, power);
        fu = s->cell.fu;
        fv = s->cell.fv;
        w.w00 = (1.0 - fu) * (1.0 - fv);
        w.w01 = (1.0 - fu) * fv;
        w.w10 = fu * (1.0 - fv);
        w.w11 = fu * fv;
        w.inv = 1.0 / ((((w.w00 * w.w00) + (w.w01 * w.w01)) + (w.w10 * w.w10)) + (w.w11 * w.w11));
        kp_now = gfw_bilinear_interp(&s->cell, &s->kp_cells[0][0], N_MAX);
        retune_cell(s->kp_cells, s->cell.i, s->cell.j, &w, kp_now, kp, step_max, kp_lo, kp_hi);
        ki_now = gfw_bilinear_interp(&s->cell, &s->ki_cells[0][0], N_MAX);
        retune_cell(s->ki_cells, s->cell.i, s->cell.j, &w, ki_now, ki, step_max, ki_lo, ki_hi);
    }
}
