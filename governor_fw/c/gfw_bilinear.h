/* gfw_bilinear.h -- the bilinear table (mirrors BilinearTable of governor_fw/control/adaptive.py,
 * with its axis and grid checks _axis and _grid): z = f(u, v) on a rectangular grid, bilinear,
 * clamped at the edges. The Kaplan cam (gfw_cam) and the adaptive gain table (gfw_adaptive)
 * are built on it, as cam.py and AdaptiveGainTable are built on BilinearTable.
 *
 * The axes and grids live in the caller's configuration records (at most GFW_TABLE_AXIS_MAX
 * points per axis, grids [u][v] with GFW_TABLE_AXIS_MAX columns); the lookup state is a
 * gfw_bilinear_t. C99, no malloc, no globals (one const name table), no I/O.
 */
#ifndef GFW_BILINEAR_H
#define GFW_BILINEAR_H

#include "gfw_types.h"

/* Largest number of points on one axis of a table this build holds (the cam, the adaptive gain
 * table; the Python has no limit: a longer axis is refused as "at least 2 points" is). */
#define GFW_TABLE_AXIS_MAX 8U

/* One row of a grid: a grid is `const gfw_table_row_t *` (grid[i][j] = f(u_axis[i], v_axis[j])). */
typedef gfw_real_t gfw_table_row_t[GFW_TABLE_AXIS_MAX];

/* Where the last lookup landed (BilinearTable._i, _j, _fu, _fv, clamped). */
typedef struct {
    uint32_t i;          /* u cell: u_axis[i] <= u <= u_axis[i + 1] */
    uint32_t j;          /* v cell */
    gfw_real_t fu;           /* (u - u_axis[i]) / (u_axis[i + 1] - u_axis[i]), 0..1 */
    gfw_real_t fv;           /* likewise on the v axis */
    bool clamped;        /* (u, v) lay outside the grid */
} gfw_bilinear_t;

/* What an axis or grid check refused (the message _axis / _grid / the tables' constructors
 * raise, gfw_bilinear_problem_text). */
typedef enum {
    GFW_BILINEAR_P_NONE = 0,
    GFW_BILINEAR_P_POINTS = 1,           /* axis: fewer than 2 points (or more than this build holds) */
    GFW_BILINEAR_P_NOT_FINITE = 2,       /* axis or grid values not finite */
    GFW_BILINEAR_P_NOT_INCREASING = 3,   /* axis not strictly increasing */
    GFW_BILINEAR_P_STEP_NOT_FINITE = 4,  /* an axis step beyond the doubles (fractions NaN) */
    GFW_BILINEAR_P_BELOW = 5,            /* grid value < lo (">= lo") */
    GFW_BILINEAR_P_NOT_ABOVE = 6,        /* grid value <= lo ("> lo", AdaptiveGainTable's kp) */
    GFW_BILINEAR_P_COUNT = 7
} gfw_bilinear_problem_t;

/* The lower bound a grid check applies. */
typedef enum {
    GFW_BILINEAR_LO_NONE = 0,    /* finite only (_grid with lo None) */
    GFW_BILINEAR_LO_MIN = 1,     /* every value >= lo (_grid with lo) */
    GFW_BILINEAR_LO_ABOVE = 2    /* every value > lo (_grid with lo None, then "must be > lo") */
} gfw_bilinear_bound_t;

/* Text of a problem (adaptive.py's message without the table's name), "" for NONE / out of
 * range. */
const char *gfw_bilinear_problem_text(gfw_bilinear_problem_t problem);

/* _axis: 2 <= n <= GFW_TABLE_AXIS_MAX points, all finite, strictly increasing, every step
 * finite, checked in that order. GFW_OK, GFW_E_NULL (axis NULL), GFW_E_RANGE (points,
 * order) or GFW_E_NOT_FINITE (a value, a step), with *problem (may be NULL) naming the
 * problem. Configuration time only. */
gfw_status_t gfw_bilinear_axis_check(const gfw_real_t *axis, uint32_t n,
                                     gfw_bilinear_problem_t *problem);

/* _grid: every value of the n0 x n1 grid finite, then every value within the bound (all of
 * the grid checked for finiteness before any bound). n0, n1 already checked by
 * gfw_bilinear_axis_check. GFW_OK, GFW_E_NULL, GFW_E_NOT_FINITE or GFW_E_RANGE, with *problem
 * (may be NULL). Configuration time only. */
gfw_status_t gfw_bilinear_grid_check(const gfw_table_row_t *grid, uint32_t n0, uint32_t n1,
                                     gfw_bilinear_bound_t bound, gfw_real_t lo,
                                     gfw_bilinear_problem_t *problem);

/* BilinearTable.locate: finds the cell and fractions of (u, v) on checked axes u_axis (nu
 * points) and v_axis (nv points), clamping at the edges, the cell found by the same binary
 * search as Python's bisect_right. Finite u, v (the caller checks; a NaN gives a NaN fraction,
 * as in the Python). NULL or fewer than 2 points: nothing. Any time. */
void gfw_bilinear_locate(gfw_bilinear_t *b, const gfw_real_t *u_axis, uint32_t nu,
                         const gfw_real_t *v_axis, uint32_t nv, gfw_real_t u, gfw_real_t v);

/* BilinearTable.interp: the grid's value at the point last located by gfw_bilinear_locate
 * (a = r0[j] + fv (r0[j+1] - r0[j]), c likewise on row i+1, a + fu (c - a)); a grid of the
 * axes' shape. NULL: NaN. Any time after a locate. */
gfw_real_t gfw_bilinear_interp(const gfw_bilinear_t *b, const gfw_table_row_t *grid);

#endif /* GFW_BILINEAR_H */
