/* app_types.h - the records of the firmware's golden frames (tests/golden/c/app_loop.h, written by
 * tests/golden/app_vectors.py): one CAN frame as recorded, identifier, length and payload. */
#ifndef GA_APP_TYPES_H
#define GA_APP_TYPES_H

#include <stdint.h>

typedef struct {
    uint16_t id;        /* 11-bit identifier */
    uint8_t dlc;        /* bytes, 0..8 */
    uint8_t data[8];    /* data[0 .. dlc-1] */
} ga_frame_t;

#endif
