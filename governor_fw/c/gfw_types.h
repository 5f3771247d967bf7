/* gfw_types.h -- the types and status codes every file of the C firmware shares.
 *
 * C99, fixed-width integers, no malloc: the caller owns every record. Each module keeps its
 * configuration (what a porter may put in flash, read-only in the tick) in a record of its own,
 * separate from its state (RAM, written by init/reset/step).
 *
 * Status: 0 is success; a refused configuration returns a negative GFW_E_* code and names the
 * refused field in the module's own field enumeration (the same field the Python validation
 * names), and writes nothing of the record it refused (no half-written state).
 *
 * Every file includes gfw_platform.h through this one: a build that breaks a rule the compiler
 * can see (-ffast-math, excess precision, a double that is not binary64) stops with #error.
 */
#ifndef GFW_TYPES_H
#define GFW_TYPES_H

#include <stdbool.h>
#include <stdint.h>

#include "gfw_platform.h"   /* the build rules' #error guards (bit-exactness with the Python) */

/* gfw_real_t, GFW_R() and the math names of the real type: gfw_platform.h (a build choice). */

typedef int32_t gfw_status_t;

#define GFW_OK            ((gfw_status_t)0)
#define GFW_E_NULL        ((gfw_status_t)-1)   /* a NULL record or configuration pointer */
#define GFW_E_RANGE       ((gfw_status_t)-2)   /* a value outside its documented range */
#define GFW_E_NOT_FINITE  ((gfw_status_t)-3)   /* NaN or infinity where a finite value is needed */
#define GFW_E_CONFLICT    ((gfw_status_t)-4)   /* values that are each valid but not together */
#define GFW_E_STATE       ((gfw_status_t)-5)   /* called before init, or in the wrong order */

/* One classic CAN frame as the firmware sends it (hal/can_controller.py TxMailbox): standard
 * 11-bit identifier, length 0..8 bytes, the payload in data[0 .. dlc-1] (the rest unused). The
 * rooms fill such records; the HAL's gfw_hal_can_send (gfw_hal.h) puts them on the bus. */
#define GFW_CAN_DATA_MAX 8U
typedef struct {
    uint32_t id;                        /* 11-bit identifier */
    uint8_t dlc;                        /* bytes, 0..GFW_CAN_DATA_MAX */
    uint8_t data[GFW_CAN_DATA_MAX];
} gfw_can_frame_t;

/* What the HAL's nonvolatile read (gfw_hal_nv_read, gfw_hal.h) found, as the Python store tells
 * its cases apart (params/store.py load): an image (its bytes), no image at all (first boot: the
 * file does not exist), or a medium that could not be read (an OSError). */
typedef enum {
    GFW_NV_IMAGE = 0,
    GFW_NV_MISSING = 1,
    GFW_NV_UNREADABLE = 2
} gfw_nv_status_t;

#endif /* GFW_TYPES_H */
