/* gfw_bilinear.c -- the bilinear table (mirrors BilinearTable, _axis and _grid of
 * governor_fw/control/adaptive.py): the same operations in the same order, so every located
 * cell and interpolated value is bit-identical with the Python. */
#include "gfw_bilinear.h"

#include <math.h>
#include <stddef.h>

static const char *const problem_texts[GFW_BILINEAR_P_COUNT] = {
    "",
    "axis must be 1-D with at least 2 points",
    "values must be finite",
    "axis must be strictly increasing",
    "axis steps must be finite",
    "table values must be >= the lower bound",
    "table values must be > the lower bound",
};

const char *gfw_bilinear_problem_text(gfw_bilinear_problem_t problem)
{
    const char *text = "";
    if ((problem > GFW_BILINEAR_P_NONE) && (problem < GFW_BILINEAR_P_COUNT)) {
        text = problem_texts[problem];
    }
    return text;
}

/* the status a problem is refused with */
static gfw_status_t status_of(gfw_bilinear_problem_t p)
{
    gfw_status_t st;
    if (p == GFW_BILINEAR_P_NONE) {
        st = GFW_OK;
    } else if ((p == GFW_BILINEAR_P_NOT_FINITE) || (p == GFW_BILINEAR_P_STEP_NOT_FINITE)) {
        st = GFW_E_NOT_FINITE;
    } else {
        st = GFW_E_RANGE;
    }
    return st;
}

gfw_status_t gfw_bilinear_axis_check(const gfw_real_t *axis, uint32_t n,
                                     gfw_bilinear_problem_t *problem)
{
    gfw_status_t st;
    gfw_bilinear_problem_t p = GFW_BILINEAR_P_NONE;
    uint32_t k;
    if (axis == NULL) {
        st = GFW_E_NULL;
    } else {
        if ((n < 2U) || (n > GFW_TABLE_AXIS_MAX)) {
            p = GFW_BILINEAR_P_POINTS;
        }
        for (k = 0U; (k < n) && (p == GFW_BILINEAR_P_NONE); k++) {
            if (isfinite(axis[k]) == 0) {
                p = GFW_BILINEAR_P_NOT_FINITE;
            }
        }
        for (k = 0U; ((k + 1U) < n) && (p == GFW_BILINEAR_P_NONE); k++) {
            if (!((axis[k + 1U] - axis[k]) > GFW_R(0.0))) {
                p = GFW_BILINEAR_P_NOT_INCREASING;
            }
        }
        for (k = 0U; ((k + 1U) < n) && (p == GFW_BILINEAR_P_NONE); k++) {
            if (isfinite(axis[k + 1U] - axis[k]) == 0) {
                p = GFW_BILINEAR_P_STEP_NOT_FINITE;   /* the fractions would be NaN */
            }
        }
        st = status_of(p);
    }
    if (problem != NULL) {
        *problem = p;
    }
    return st;
}

gfw_status_t gfw_bilinear_grid_check(const gfw_table_row_t *grid, uint32_t n0, uint32_t n1,
                                     gfw_bilinear_bound_t bound, gfw_real_t lo,
                                     gfw_bilinear_problem_t *problem)
{
    gfw_status_t st;
    gfw_bilinear_problem_t p = GFW_BILINEAR_P_NONE;
    uint32_t i;
    uint32_t j;
    if (grid == NULL) {
        st = GFW_E_NULL;
    } else {
        for (i = 0U; (i < n0) && (p == GFW_BILINEAR_P_NONE); i++) {
            for (j = 0U; (j < n1) && (p == GFW_BILINEAR_P_NONE); j++) {
                if (isfinite(grid[i][j]) == 0) {
                    p = GFW_BILINEAR_P_NOT_FINITE;
                }
            }
        }
        for (i = 0U; (i < n0) && (p == GFW_BILINEAR_P_NONE); i++) {
            for (j = 0U; (j < n1) && (p == GFW_BILINEAR_P_NONE); j++) {
                if ((bound == GFW_BILINEAR_LO_MIN) && (grid[i][j] < lo)) {
                    p = GFW_BILINEAR_P_BELOW;
                } else if ((bound == GFW_BILINEAR_LO_ABOVE) && (grid[i][j] <= lo)) {
                    p = GFW_BILINEAR_P_NOT_ABOVE;
                } else {
                    /* within the bound */
                }
            }
        }
        st = status_of(p);
    }
    if (problem != NULL) {
        *problem = p;
    }
    return st;
}

/* Python's bisect_right(a, x): the number of leading points <= x (a NaN x compares false: n). */
static uint32_t bisect_right(const gfw_real_t *a, uint32_t n, gfw_real_t x)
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

/* the cell index of x on an axis of n points: bisect_right - 1, at most n - 2 */
static uint32_t cell_of(const gfw_real_t *a, uint32_t n, gfw_real_t x)
{
    uint32_t k = bisect_right(a, n, x);
    uint32_t i = (k > 0U) ? (k - 1U) : 0U;  /* k >= 1 after the clamp (a[0] <= x) */
    if (i > (n - 2U)) {
        i = n - 2U;
    }
    return i;
}

void gfw_bilinear_locate(gfw_bilinear_t *b, const gfw_real_t *u_axis, uint32_t nu,
                         const gfw_real_t *v_axis, uint32_t nv, gfw_real_t u, gfw_real_t v)
{
    if ((b != NULL) && (u_axis != NULL) && (v_axis != NULL) && (nu >= 2U) && (nv >= 2U)) {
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
            /* inside the axis */
        }
        if (v <= v_axis[0]) {
            clamped = clamped || (v < v_axis[0]);
            v = v_axis[0];
        } else if (v >= v_axis[nv - 1U]) {
            clamped = clamped || (v > v_axis[nv - 1U]);
            v = v_axis[nv - 1U];
        } else {
            /* inside the axis */
        }
        i = cell_of(u_axis, nu, u);
        j = cell_of(v_axis, nv, v);
        b->i = i;
        b->j = j;
        b->fu = (u - u_axis[i]) / (u_axis[i + 1U] - u_axis[i]);
        b->fv = (v - v_axis[j]) / (v_axis[j + 1U] - v_axis[j]);
        b->clamped = clamped;
    }
}

gfw_real_t gfw_bilinear_interp(const gfw_bilinear_t *b, const gfw_table_row_t *grid)
{
    gfw_real_t result = (gfw_real_t)NAN;
    if ((b != NULL) && (grid != NULL)) {
        const gfw_real_t *r0 = grid[b->i];
        const gfw_real_t *r1 = grid[b->i + 1U];
        uint32_t j = b->j;
        gfw_real_t fv = b->fv;
        gfw_real_t a = r0[j] + (fv * (r0[j + 1U] - r0[j]));
        gfw_real_t c = r1[j] + (fv * (r1[j + 1U] - r1[j]));
        result = a + (b->fu * (c - a));
    }
    return result;
}
