/* gfw_codes.h -- mirrors governor_fw/control/codes.py: the numbers of the control law's interface
 * that the mode machine (gfw_modes) uses.
 *
 * Provisional subset: the generated header of every constant of codes.py replaces this file with
 * the same names (GFW_<name in codes.py>) and the same values; tests/test_c_modes.py checks each
 * constant here against codes.py.
 */
#ifndef GFW_CODES_H
#define GFW_CODES_H

/* modes (the law's `mode` output; the transitions are in gfw_modes.c) */
#define GFW_MODE_STOPPED          0
#define GFW_MODE_STARTING         1
#define GFW_MODE_NO_LOAD          2
#define GFW_MODE_GRID_OPENING     3
#define GFW_MODE_GRID_POWER       4
#define GFW_MODE_GRID_FREQUENCY   5
#define GFW_MODE_LOAD_REJECTION   6
#define GFW_MODE_NORMAL_STOP      7
#define GFW_MODE_EMERGENCY_STOP   8

/* grid control mode (request and output; 0 = no request) */
#define GFW_CONTROL_NONE          0
#define GFW_CONTROL_OPENING       1
#define GFW_CONTROL_POWER         2
#define GFW_CONTROL_FREQUENCY     3

/* event word, bits 0..10: the mode machine */
#define GFW_EV_MODE_CHANGE          (1U << 0)
#define GFW_EV_START                (1U << 1)
#define GFW_EV_STOP                 (1U << 2)
#define GFW_EV_ESTOP                (1U << 3)
#define GFW_EV_BREAKER_CLOSED       (1U << 4)
#define GFW_EV_BREAKER_OPENED       (1U << 5)
#define GFW_EV_LOAD_REJECTION       (1U << 6)
#define GFW_EV_START_FAILED         (1U << 7)
#define GFW_EV_CONTROL_MODE_CHANGE  (1U << 8)
#define GFW_EV_ESTOP_RESET          (1U << 9)
#define GFW_EV_REQUEST_IGNORED      (1U << 10)

#endif /* GFW_CODES_H */
