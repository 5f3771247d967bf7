/* gfw_adaptive.c -- mirrors governor_fw/control/adaptive.py: the adaptive gain table on the
 * bilinear table of gfw_bilinear (see gfw_adaptive.h). The same operations in the same order as
 * the Python, so the gains and the retuned cells are bit-identical. */
#include "gfw_adaptive.h"

#include <math.h>
#include <stddef.h>

#define N_MAX GFW_TABLE_AXIS_MAX
#define INF ((gfw_real_t)INFINITY)

static const char *const field_names[GFW_ADAPTIVE_F_COUNT] = {
    "", "adaptive.kp.heads", "adaptive.kp.powers", "adaptive.kp", "adaptive.ki", "adaptive.kd",
};

const char *gfw_adaptive_field_name(gfw_adaptive_field_t field)
{
    const char *name = "";
    if ((field > GFW_ADAPTIVE_F_NONE) && (field < GFW_ADAPTIVE_F_COUNT)) {
        name = field_names[field];
    }
    return name;
}

/* ---- validation ---------------------------------------------------------------------------- */

gfw_status_t gfw_adaptive_validate(const gfw_adaptive_cfg_t *cfg, gfw_adaptive_field_t *bad,
                                   gfw_bilinear_problem_t *problem)
{
    gfw_status_t st;
    gfw_adaptive_field_t f = GFW_ADAPTIVE_F_NONE;
    gfw_bilinear_problem_t p = GFW_BILINEAR_P_NONE;
    if (cfg == NULL) {
        st = GFW_E_NULL;
    } else {
        st = gfw_bilinear_axis_check(cfg->heads, cfg->n_heads, &p);
        f = GFW_ADAPTIVE_F_HEADS;
        if (st == GFW_OK) {
            st = gfw_bilinear_axis_check(cfg->powers, cfg->n_powers, &p);
            f = GFW_ADAPTIVE_F_POWERS;
        }
        if (st == GFW_OK) {
            st = gfw_bilinear_grid_check(cfg->kp, cfg->n_heads, cfg->n_powers,
                                         GFW_BILINEAR_LO_ABOVE, GFW_R(0.0), &p);
            f = GFW_ADAPTIVE_F_KP;
        }
        if (st == GFW_OK) {
            st = gfw_bilinear_grid_check(cfg->ki, cfg->n_heads, cfg->n_powers,
                                         GFW_BILINEAR_LO_MIN, GFW_R(0.0), &p);
            f = GFW_ADAPTIVE_F_KI;
        }
        if (st == GFW_OK) {
            st = gfw_bilinear_grid_check(cfg->kd, cfg->n_heads, cfg->n_powers,
                                         GFW_BILINEAR_LO_MIN, GFW_R(0.0), &p);
            f = GFW_ADAPTIVE_F_KD;
        }
        if (st == GFW_OK) {
            f = GFW_ADAPTIVE_F_NONE;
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
                               gfw_adaptive_field_t *bad, gfw_bilinear_problem_t *problem)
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
        s->cell.fu = GFW_R(0.0);
        s->cell.fv = GFW_R(0.0);
        s->cell.clamped = false;
        s->clamped = false;
        s->kp = GFW_R(0.0);
        s->ti = INF;
        s->td = GFW_R(0.0);
        (void)gfw_adaptive_update(s, cfg, cfg->heads[0], cfg->powers[0]);
    }
    return st;
}

bool gfw_adaptive_update(gfw_adaptive_t *s, const gfw_adaptive_cfg_t *cfg, gfw_real_t head,
                         gfw_real_t power)
{
    bool ok = false;
    if ((s != NULL) && (cfg != NULL) && (isfinite(head) != 0) && (isfinite(power) != 0)) {
        gfw_real_t kp;
        gfw_real_t ki;
        gfw_real_t kd;
        gfw_real_t ti = INF;
        gfw_real_t td = GFW_R(0.0);
        gfw_bilinear_locate(&s->cell, cfg->heads, cfg->n_heads, cfg->powers, cfg->n_powers,
                            head, power);
        /* cppcheck-suppress misra-c2012-17.7 ; false positive, MISRA.md D1 */
        kp = gfw_bilinear_interp(&s->cell, (const gfw_table_row_t *)s->kp_cells);
        /* cppcheck-suppress misra-c2012-17.7 ; false positive, MISRA.md D1 */
        ki = gfw_bilinear_interp(&s->cell, (const gfw_table_row_t *)s->ki_cells);
        /* cppcheck-suppress misra-c2012-17.7 ; false positive, MISRA.md D1 */
        kd = gfw_bilinear_interp(&s->cell, (const gfw_table_row_t *)s->kd_cells);
        /* kernel gains only: Kp in (0, inf), T_I > 0, T_D finite (rounding in an extreme table,
         * or a NaN corner, gives others) */
        ok = (kp > GFW_R(0.0)) && (kp < INF);
        if (ok) {
            if (ki > GFW_R(0.0)) {
                ti = kp / ki;
            }
            td = kd / kp;
            ok = (ti > GFW_R(0.0)) && (td < INF);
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

static gfw_real_t clamp(gfw_real_t x, gfw_real_t lo, gfw_real_t hi)
{
    gfw_real_t r = x;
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
    gfw_real_t w00;
    gfw_real_t w01;
    gfw_real_t w10;
    gfw_real_t w11;
    gfw_real_t inv;
} weights_t;

static void retune_cell(gfw_real_t (*t)[N_MAX], uint32_t i, uint32_t j, const weights_t *w,
                        gfw_real_t now, gfw_real_t target, gfw_real_t step_max, gfw_real_t lo, gfw_real_t hi)
{
    gfw_real_t d = target - now;
    gfw_real_t lim = step_max * now;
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

void gfw_adaptive_retune(gfw_adaptive_t *s, const gfw_adaptive_cfg_t *cfg, gfw_real_t head,
                         gfw_real_t power, gfw_real_t kp, gfw_real_t ki, gfw_real_t step_max, gfw_real_t kp_lo,
                         gfw_real_t kp_hi, gfw_real_t ki_lo, gfw_real_t ki_hi)
{
    if ((s != NULL) && (cfg != NULL)) {
        weights_t w;
        gfw_real_t fu;
        gfw_real_t fv;
        gfw_real_t kp_now;
        gfw_real_t ki_now;
        gfw_bilinear_locate(&s->cell, cfg->heads, cfg->n_heads, cfg->powers, cfg->n_powers,
                            head, power);
        fu = s->cell.fu;
        fv = s->cell.fv;
        w.w00 = (GFW_R(1.0) - fu) * (GFW_R(1.0) - fv);
        w.w01 = (GFW_R(1.0) - fu) * fv;
        w.w10 = fu * (GFW_R(1.0) - fv);
        w.w11 = fu * fv;
        w.inv = GFW_R(1.0) / ((((w.w00 * w.w00) + (w.w01 * w.w01)) + (w.w10 * w.w10)) + (w.w11 * w.w11));
        /* cppcheck-suppress misra-c2012-17.7 ; false positive, MISRA.md D1 */
        kp_now = gfw_bilinear_interp(&s->cell, (const gfw_table_row_t *)s->kp_cells);
        retune_cell(s->kp_cells, s->cell.i, s->cell.j, &w, kp_now, kp, step_max, kp_lo, kp_hi);
        /* cppcheck-suppress misra-c2012-17.7 ; false positive, MISRA.md D1 */
        ki_now = gfw_bilinear_interp(&s->cell, (const gfw_table_row_t *)s->ki_cells);
        retune_cell(s->ki_cells, s->cell.i, s->cell.j, &w, ki_now, ki, step_max, ki_lo, ki_hi);
    }
}
