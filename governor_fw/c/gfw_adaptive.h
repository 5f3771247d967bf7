/* gfw_adaptive.h -- mirrors governor_fw/control/adaptive.py: the adaptive gain table (seed 000,
 * "adaptive sampling regulator") and the bilinear table it is built on (BilinearTable, which the
 * Kaplan cam uses too).
 *
 * Offline, optimal (Kp, Ki [1/s], Kd [s]) are computed per operating sub-region and stored over
 * a head x power grid; on line the operating point is located in its cell and the gains are
 * interpolated bilinearly, clamped at the table edges, and handed to the kernel's bumpless
 * set_gains as Kp, T_I = Kp/Ki (Ki = 0: no integral, T_I = inf), T_D = Kd/Kp.
 *
 * Records: gfw_adaptive_cfg_t (the table as the parameter image gives it: flash) and
 * gfw_adaptive_t (RAM: the working copies the self-tuning governor retunes, the located cell and
 * the last gains). Arrays are [head i][power j], GFW_ADAPTIVE_POINTS_MAX columns per row.
 */
#ifndef GFW_ADAPTIVE_H
#define GFW_ADAPTIVE_H

#include "gfw_types.h"

#ifndef GFW_ADAPTIVE_POINTS_MAX
#define GFW_ADAPTIVE_POINTS_MAX 8U   /* points per axis this build holds (the Python has no limit) */
#endif

/* ---- the bilinear table (BilinearTable) ---------------------------------------------------- */

/* The cell of the last located point and its fractions (BilinearTable._i/_j/_fu/_fv/clamped). */
typedef struct {
    uint32_t i;          /* u cell: u_axis[i] <= u <= u_axis[i + 1] */
    uint32_t j;          /* v cell */
    double fu;           /* (u - u_axis[i]) / (u_axis[i + 1] - u_axis[i]), 0..1 */
    double fv;
    bool clamped;        /* (u, v) lay outside the grid */
} gfw_bilinear_cell_t;

/* Locate (u, v) on the strictly increasing axes u_axis[nu], v_axis[nv] (nu, nv >= 2, validated):
 * clamped at the edges, the cell found by the same binary search as Python's bisect_right.
 * Finite u, v (a NaN gives a NaN fraction, as in the Python). NULL: nothing. */
void gfw_bilinear_locate(gfw_bilinear_cell_t *c, const double *u_axis, uint32_t nu,
                         const double *v_axis, uint32_t nv, double u, double v);

/* Interpolate values[i * stride + j] (a grid of the axes' shape, rows `stride` apart) at the last
 * located cell: a = r0[j] + fv (r0[j+1] - r0[j]), b likewise on row i+1, a + fu (b - a). */
double gfw_bilinear_interp(const gfw_bilinear_cell_t *c, const double *values, uint32_t stride);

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

/* What is wrong with it (adaptive.py's message for each). */
typedef enum {
    GFW_ADAPTIVE_P_NONE = 0,
    GFW_ADAPTIVE_P_POINTS,         /* axis: fewer than 2 points (or more than this build holds) */
    GFW_ADAPTIVE_P_NOT_FINITE,     /* axis or table values not finite */
    GFW_ADAPTIVE_P_NOT_INCREASING, /* axis not strictly increasing */
    GFW_ADAPTIVE_P_NOT_POSITIVE,   /* Kp values must be > 0 */
    GFW_ADAPTIVE_P_NEGATIVE,       /* Ki, Kd values must be >= 0 */
    GFW_ADAPTIVE_P_COUNT
} gfw_adaptive_problem_t;

/* Configuration: heads (pu of rated head) x powers (pu of rated power), both strictly
 * increasing; kp > 0, ki [1/s] >= 0, kd [s] >= 0, all finite. */
typedef struct {
    uint32_t n_heads;
    uint32_t n_powers;
    double heads[GFW_ADAPTIVE_POINTS_MAX];
    double powers[GFW_ADAPTIVE_POINTS_MAX];
    double kp[GFW_ADAPTIVE_POINTS_MAX][GFW_ADAPTIVE_POINTS_MAX];
    double ki[GFW_ADAPTIVE_POINTS_MAX][GFW_ADAPTIVE_POINTS_MAX];
    double kd[GFW_ADAPTIVE_POINTS_MAX][GFW_ADAPTIVE_POINTS_MAX];
} gfw_adaptive_cfg_t;

/* State. kp / ti / td / clamped: the gains of the last successful update. */
typedef struct {
    double kp_cells[GFW_ADAPTIVE_POINTS_MAX][GFW_ADAPTIVE_POINTS_MAX];  /* working copies */
    double ki_cells[GFW_ADAPTIVE_POINTS_MAX][GFW_ADAPTIVE_POINTS_MAX];
    double kd_cells[GFW_ADAPTIVE_POINTS_MAX][GFW_ADAPTIVE_POINTS_MAX];
    gfw_bilinear_cell_t cell;  /* last located point (update and retune) */
    double kp;                 /* Kp */
    double ti;                 /* T_I = Kp/Ki, s (INFINITY: no integral) */
    double td;                 /* T_D = Kd/Kp, s */
    bool clamped;              /* the last updated point lay outside the grid */
} gfw_adaptive_t;

/* Name of a field ("adaptive.kp.heads", ...) and text of a problem ("" for NONE/out of range). */
const char *gfw_adaptive_field_name(gfw_adaptive_field_t field);
const char *gfw_adaptive_problem_text(gfw_adaptive_problem_t problem);

/* Check `cfg` in adaptive.py's order (heads, powers, kp; kp > 0; ki; kd). GFW_OK, GFW_E_NULL,
 * GFW_E_RANGE or GFW_E_NOT_FINITE with *bad / *problem naming the first refusal (either may be
 * NULL). Any time (offline: a parameter image before it is taken). */
gfw_status_t gfw_adaptive_validate(const gfw_adaptive_cfg_t *cfg, gfw_adaptive_field_t *bad,
                                   gfw_adaptive_problem_t *problem);

/* Validate, then load the working copies and update at (heads[0], powers[0]). At boot, or between
 * steps when a new table is taken. Refused: the status of gfw_adaptive_validate, `s` untouched. */
gfw_status_t gfw_adaptive_init(gfw_adaptive_t *s, const gfw_adaptive_cfg_t *cfg,
                               gfw_adaptive_field_t *bad, gfw_adaptive_problem_t *problem);

/* Interpolate at the operating point (head, power pu) into s->kp / ti / td / clamped; once per
 * step while the table is in use. Returns false and keeps the last gains when an input is not
 * finite, or when the interpolated gains are not a kernel's gains (Kp not in (0, inf), T_I = 0 or
 * T_D = inf, which extreme but valid tables can give through rounding). NULL: false. */
bool gfw_adaptive_update(gfw_adaptive_t *s, const gfw_adaptive_cfg_t *cfg, double head,
                         double power);

/* Move the cell of (head, power) towards the gains (kp, ki) (AdaptiveGainTable.retune): the
 * minimum-norm corner correction, limited to step_max of the interpolated value, each corner kept
 * in [lo, hi]; Kd untouched. Finite inputs (the caller checks); between steps or in the
 * self-tuner's part of the step. NULL: nothing. */
void gfw_adaptive_retune(gfw_adaptive_t *s, const gfw_adaptive_cfg_t *cfg, double head,
                         double power, double kp, double ki, double step_max, double kp_lo,
                         double kp_hi, double ki_lo, double ki_hi);

#endif /* GFW_ADAPTIVE_H */
