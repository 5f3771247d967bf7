/* gfw_cam.h -- the Kaplan electrical cam (mirrors governor_fw/control/cam.py), a bilinear table
 * (gfw_bilinear, BilinearTable of governor_fw/control/adaptive.py) over gate x head.
 *
 * blade = f(gate, head): the on-cam relation of runner-blade stroke to guide-vane stroke, a 2-D
 * table (gate x head) interpolated bilinearly and clamped at the table edges. Units: gate pu of
 * full gate stroke, head pu of rated head, blade pu of full blade stroke (0..1).
 *
 * Configuration (gfw_cam_config_t, may live in flash) is separate from state (gfw_cam_t, RAM).
 * C99, no malloc, no globals, no I/O.
 */
#ifndef GFW_CAM_H
#define GFW_CAM_H

#include "gfw_bilinear.h"
#include "gfw_types.h"

/* blade[i][j] is the blade stroke at (gates[i], heads[j]); axes strictly increasing. */
typedef struct {
    uint32_t n_gates;                                     /* 2 .. GFW_TABLE_AXIS_MAX */
    uint32_t n_heads;                                     /* 2 .. GFW_TABLE_AXIS_MAX */
    gfw_real_t gates[GFW_TABLE_AXIS_MAX];                     /* pu gate stroke */
    gfw_real_t heads[GFW_TABLE_AXIS_MAX];                     /* pu of rated head */
    gfw_real_t blade[GFW_TABLE_AXIS_MAX][GFW_TABLE_AXIS_MAX]; /* pu blade stroke, each in [0, 1] */
} gfw_cam_config_t;

/* The part of a cam configuration refused (cam.py's ValueError names "cam.blade.gates",
 * "cam.blade.heads", "cam.blade"). */
typedef enum {
    GFW_CAM_PART_NONE = 0,
    GFW_CAM_PART_GATES = 1,
    GFW_CAM_PART_HEADS = 2,
    GFW_CAM_PART_BLADE = 3
} gfw_cam_part_t;

typedef struct {
    gfw_bilinear_t table;   /* the last lookup */
    gfw_real_t head;            /* last good head, pu (KaplanCam._head) */
    gfw_real_t last;            /* last blade command, pu */
    bool fault;             /* the last call had a non-finite gate or head */
    bool clamped;           /* the last good point lay outside the table */
} gfw_cam_t;

/* Checks a cam configuration in KaplanCam's order (gates axis, heads axis, blade grid finite
 * and >= 0, blade <= 1). GFW_OK, or a GFW_E_* code with *part (may be NULL) naming the part.
 * Configuration time only. */
gfw_status_t gfw_cam_config_check(const gfw_cam_config_t *cfg, gfw_cam_part_t *part);

/* Checks cfg and starts the cam: head 1.0, no fault, last = f(gates[0], 1.0). On a refused
 * cfg nothing of *cam is written. Before the first gfw_cam_blade. */
gfw_status_t gfw_cam_init(gfw_cam_t *cam, const gfw_cam_config_t *cfg, gfw_cam_part_t *part);

/* KaplanCam.blade: the cam blade stroke (pu, within the table's values) for gate (pu) and head
 * (pu). A non-finite gate returns the last value (fault set, nothing else changes); a
 * non-finite head uses the last good head (fault set). Once per law step, after init. */
gfw_real_t gfw_cam_blade(gfw_cam_t *cam, const gfw_cam_config_t *cfg, gfw_real_t gate, gfw_real_t head);

#endif /* GFW_CAM_H */
