/* gfw_adaptive.h -- mirrors governor_fw/control/adaptive.py: the adaptive gain table (seed 000,
 * "adaptive sampling regulator"), a bilinear table (gfw_bilinear, BilinearTable) over head x
 * power.
 *
 * Offline, optimal (Kp, Ki [1/s], Kd [s]) are computed per operating sub-region and stored over
 * a head x power grid; on line the operating point is located in its cell and the gains are
 * interpolated bilinearly, clamped at the table edges, and handed to the kernel's bumpless
 * set_gains as Kp, T_I = Kp/Ki (Ki = 0: no integral, T_I = inf), T_D = Kd/Kp.
 *
 * Records: gfw_adaptive_cfg_t (the table as the parameter image gives it: flash) and
 * gfw_adaptive_t (RAM: the working copies the self-tuning governor retunes, the located cell and
 * the last gains). Arrays are [head i][power j], GFW_TABLE_AXIS_MAX columns per row.
 */
#ifndef GFW_ADAPTIVE_H
#define GFW_ADAPTIVE_H

#include "gfw_bilinear.h"
#include "gfw_types.h"

/* ---- the adaptive gain table (AdaptiveGainTable) ------------------------------------------- */

/* The table a refused validation names (the name adaptive.py puts first in its ValueError). */
typedef enum {
    GFW_ADAPTIVE_F_NONE = 0,
    GFW_ADAPTIVE_F_HEADS,        /* "adaptive.kp.heads" */
    GFW_ADAPTIVE_F_POWERS,       /* "adaptive.kp.powers" */
    GFW_ADAPTIVE_F_KP,           /* "adaptive.kp" */
    GFW_ADAPTIVE_F_KI,           /* "adaptive.ki" */
    GFW_ADAPTIVE_F_KD,           /* "adaptive.kd" */
    GFW_ADAPTIVE_F_COUNT
} gfw_adaptive_field_t;

/* Configuration (AdaptiveGainTable's constructor arguments; gfw_config_t's adaptive_table):
 * heads (pu of rated head) x powers (pu of rated power), 2 .. GFW_TABLE_AXIS_MAX points each,
 * both strictly increasing; kp > 0, ki [1/s] >= 0 (0: no integral), kd [s] >= 0, all finite. */
typedef struct {
    uint32_t n_heads;
    uint32_t n_powers;
    gfw_real_t heads[GFW_TABLE_AXIS_MAX];
    gfw_real_t powers[GFW_TABLE_AXIS_MAX];
    gfw_real_t kp[GFW_TABLE_AXIS_MAX][GFW_TABLE_AXIS_MAX];
    gfw_real_t ki[GFW_TABLE_AXIS_MAX][GFW_TABLE_AXIS_MAX];
    gfw_real_t kd[GFW_TABLE_AXIS_MAX][GFW_TABLE_AXIS_MAX];
} gfw_adaptive_cfg_t;

/* State. kp / ti / td / clamped: the gains of the last successful update. */
typedef struct {
    gfw_real_t kp_cells[GFW_TABLE_AXIS_MAX][GFW_TABLE_AXIS_MAX];  /* working copies */
    gfw_real_t ki_cells[GFW_TABLE_AXIS_MAX][GFW_TABLE_AXIS_MAX];
    gfw_real_t kd_cells[GFW_TABLE_AXIS_MAX][GFW_TABLE_AXIS_MAX];
    gfw_bilinear_t cell;       /* last located point (update and retune) */
    gfw_real_t kp;                 /* Kp */
    gfw_real_t ti;                 /* T_I = Kp/Ki, s (INFINITY: no integral) */
    gfw_real_t td;                 /* T_D = Kd/Kp, s */
    bool clamped;              /* the last updated point lay outside the grid */
} gfw_adaptive_t;

/* Name of a field ("adaptive.kp.heads", ...), "" for NONE / out of range (the problem's text:
 * gfw_bilinear_problem_text). */
const char *gfw_adaptive_field_name(gfw_adaptive_field_t field);

/* AdaptiveGainTable's validation, in adaptive.py's order: the heads axis, the powers axis
 * (gfw_bilinear_axis_check), kp finite then > 0, ki finite then >= 0, kd finite then >= 0
 * (gfw_bilinear_grid_check). GFW_OK, GFW_E_NULL, GFW_E_RANGE or GFW_E_NOT_FINITE with *bad /
 * *problem naming the first refusal (either may be NULL). The one check of the table:
 * gfw_config_validate calls it for adaptive_table. Any time (offline: a parameter image before
 * it is taken). */
gfw_status_t gfw_adaptive_validate(const gfw_adaptive_cfg_t *cfg, gfw_adaptive_field_t *bad,
                                   gfw_bilinear_problem_t *problem);

/* Validate, then load the working copies and update at (heads[0], powers[0]). At boot, or between
 * steps when a new table is taken. Refused: the status of gfw_adaptive_validate, `s` untouched. */
gfw_status_t gfw_adaptive_init(gfw_adaptive_t *s, const gfw_adaptive_cfg_t *cfg,
                               gfw_adaptive_field_t *bad, gfw_bilinear_problem_t *problem);

/* Interpolate at the operating point (head, power pu) into s->kp / ti / td / clamped; once per
 * step while the table is in use. Returns false and keeps the last gains when an input is not
 * finite, or when the interpolated gains are not a kernel's gains (Kp not in (0, inf), T_I = 0 or
 * T_D = inf, which extreme but valid tables can give through rounding). NULL: false. */
bool gfw_adaptive_update(gfw_adaptive_t *s, const gfw_adaptive_cfg_t *cfg, gfw_real_t head,
                         gfw_real_t power);

/* Move the cell of (head, power) towards the gains (kp, ki) (AdaptiveGainTable.retune): the
 * minimum-norm corner correction, limited to step_max of the interpolated value, each corner kept
 * in [lo, hi]; Kd untouched. Finite inputs (the caller checks); between steps or in the
 * self-tuner's part of the step. NULL: nothing. */
void gfw_adaptive_retune(gfw_adaptive_t *s, const gfw_adaptive_cfg_t *cfg, gfw_real_t head,
                         gfw_real_t power, gfw_real_t kp, gfw_real_t ki, gfw_real_t step_max, gfw_real_t kp_lo,
                         gfw_real_t kp_hi, gfw_real_t ki_lo, gfw_real_t ki_hi);

#endif /* GFW_ADAPTIVE_H */
