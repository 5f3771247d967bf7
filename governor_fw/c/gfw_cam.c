/* gfw_cam.c -- the Kaplan electrical cam (mirrors governor_fw/control/cam.py) and its bilinear
 * table (mirrors BilinearTable of governor_fw/control/adaptive.py): the same operations in the
 * same order, so the blade commands are bit-identical with the Python. */
#include "gfw_cam.h"

#include <math.h>
#include <stddef.h>

gfw_status_t gfw_bilinear_axis_check(const double *axis, uint32_t n)
{
    gfw_status_t st = GFW_OK;
    uint32_t k;
    if (axis == NULL) {
        st = GFW_E_NULL;
    } else if ((n < 2U) || (n > GFW_TABLE_AXIS_MAX)) {
        st = GFW_E_RANGE;
    } else {
        for (k = 0U; (k < n) && (st == GFW_OK); k++) {
            if (isfinite(axis[k]) == 0) {
                st = GFW_E_NOT_FINITE;
            }
        }
        for (k = 0U; ((k + 1U) < n) && (st == GFW_OK); k++) {
            if (!((axis[k + 1U] - axis[k]) > 0.0)) {
                st = GFW_E_RANGE;       /* not strictly increasing */
            }
        }
        for (k = 0U; ((k + 1U) < n) && (st == GFW_OK); k++) {
            if (isfinite(axis[k + 1U] - axis[k]) == 0) {
                st = GFW_E_NOT_FINITE;  /* a step beyond the doubles: the fractions would be NaN */
            }
        }
    }
    return st;
}

gfw_status_t gfw_bilinear_grid_check(const double (*grid)[GFW_TABLE_AXIS_MAX], uint32_t n0,
                                     uint32_t n1, bool has_lo, double lo)
{
    gfw_status_t st = GFW_OK;
    uint32_t i;
    uint32_t j;
    if (grid == NULL) {
        st = GFW_E_NULL;
    } else {
        for (i = 0U; (i < n0) && (st == GFW_OK); i++) {
            for (j = 0U; (j < n1) && (st == GFW_OK); j++) {
                if (isfinite(grid[i][j]) == 0) {
                    st = GFW_E_NOT_FINITE;
                }
            }
        }
        if (has_lo) {
            for (i = 0U; (i < n0) && (st == GFW_OK); i++) {
                for (j = 0U; (j < n1) && (st == GFW_OK); j++) {
                    if (grid[i][j] < lo) {
                        st = GFW_E_RANGE;
                    }
                }
            }
        }
    }
    return st;
}

/* Python's bisect_right(a, x): the number of leading points <= x (NaN compares as Python's). */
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

void gfw_bilinear_locate(gfw_bilinear_t *b, const double *ua, uint32_t nu, const double *va,
                         uint32_t nv, double u, double v)
{
    bool clamped = false;
    uint32_t i;
    uint32_t j;
    if (u <= ua[0]) {
        clamped = u < ua[0];
        u = ua[0];
    } else if (u >= ua[nu - 1U]) {
        clamped = u > ua[nu - 1U];
        u = ua[nu - 1U];
    } else {
        /* inside the axis */
    }
    if (v <= va[0]) {
        clamped = clamped || (v < va[0]);
        v = va[0];
    } else if (v >= va[nv - 1U]) {
        clamped = clamped || (v > va[nv - 1U]);
        v = va[nv - 1U];
    } else {
        /* inside the axis */
    }
    i = bisect_right(ua, nu, u) - 1U;
    if (i > (nu - 2U)) {
        i = nu - 2U;
    }
    j = bisect_right(va, nv, v) - 1U;
    if (j > (nv - 2U)) {
        j = nv - 2U;
    }
    b->i = i;
    b->j = j;
    b->fu = (u - ua[i]) / (ua[i + 1U] - ua[i]);
    b->fv = (v - va[j]) / (va[j + 1U] - va[j]);
    b->clamped = clamped;
}

double gfw_bilinear_interp(const gfw_bilinear_t *b, const double (*grid)[GFW_TABLE_AXIS_MAX])
{
    const double *r0 = grid[b->i];
    const double *r1 = grid[b->i + 1U];
    uint32_t j = b->j;
    double a = r0[j] + (b->fv * (r0[j + 1U] - r0[j]));
    double c = r1[j] + (b->fv * (r1[j + 1U] - r1[j]));
    return a + (b->fu * (c - a));
}

gfw_status_t gfw_cam_config_check(const gfw_cam_config_t *cfg, gfw_cam_part_t *part)
{
    gfw_status_t st;
    gfw_cam_part_t bad = GFW_CAM_PART_NONE;
    uint32_t i;
    uint32_t j;
    if (cfg == NULL) {
        st = GFW_E_NULL;
    } else {
        st = gfw_bilinear_axis_check(cfg->gates, cfg->n_gates);
        bad = GFW_CAM_PART_GATES;
        if (st == GFW_OK) {
            st = gfw_bilinear_axis_check(cfg->heads, cfg->n_heads);
            bad = GFW_CAM_PART_HEADS;
        }
        if (st == GFW_OK) {
            st = gfw_bilinear_grid_check(cfg->blade, cfg->n_gates, cfg->n_heads, true, 0.0);
            bad = GFW_CAM_PART_BLADE;
        }
        for (i = 0U; (i < cfg->n_gates) && (st == GFW_OK); i++) {
            for (j = 0U; (j < cfg->n_heads) && (st == GFW_OK); j++) {
                if (cfg->blade[i][j] > 1.0) {
                    st = GFW_E_RANGE;
                }
            }
        }
        if (st == GFW_OK) {
            bad = GFW_CAM_PART_NONE;
        }
    }
    if (part != NULL) {
        *part = bad;
    }
    return st;
}

gfw_status_t gfw_cam_init(gfw_cam_t *cam, const gfw_cam_config_t *cfg, gfw_cam_part_t *part)
{
    gfw_status_t st;
    if (cam == NULL) {
        st = GFW_E_NULL;
        if (part != NULL) {
            *part = GFW_CAM_PART_NONE;
        }
    } else {
        st = gfw_cam_config_check(cfg, part);
    }
    if (st == GFW_OK) {
        gfw_bilinear_t b;
        gfw_bilinear_locate(&b, cfg->gates, cfg->n_gates, cfg->heads, cfg->n_heads,
                            cfg->gates[0], 1.0);
        cam->last = gfw_bilinear_interp(&b, cfg->blade);
        cam->table = b;
        cam->head = 1.0;
        cam->fault = false;
        cam->clamped = false;
    }
    return st;
}

double gfw_cam_blade(gfw_cam_t *cam, const gfw_cam_config_t *cfg, double gate, double head)
{
    double out;
    if ((gate != gate) || (gate == (double)INFINITY) || (gate == -(double)INFINITY)) {
        cam->fault = true;
        out = cam->last;
    } else {
        bool fault = false;
        double v;
        if ((head != head) || (head == (double)INFINITY) || (head == -(double)INFINITY)) {
            head = cam->head;
            fault = true;
        } else {
            cam->head = head;
        }
        gfw_bilinear_locate(&cam->table, cfg->gates, cfg->n_gates, cfg->heads, cfg->n_heads,
                            gate, head);
        v = gfw_bilinear_interp(&cam->table, cfg->blade);
        cam->clamped = cam->table.clamped;
        cam->fault = fault;
        cam->last = v;
        out = v;
    }
    return out;
}
