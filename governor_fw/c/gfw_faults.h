/* gfw_faults.h -- mirrors governor_fw/hal/faults.py: the firmware (HAL / supervision) fault bits,
 * FaultMask on RPDO2 and the faults column of the firmware trace.
 *
 * Each bit names the condition; the safe action the firmware takes is written next to it in the
 * Python module. The values are the Python ones bit for bit (tests/test_c_inputs.py compares).
 */
#ifndef GFW_FAULTS_H
#define GFW_FAULTS_H

#include <stdint.h>

#define GFW_F_INPUT_MISSING     ((uint32_t)1U << 0)   /* input set incomplete */
#define GFW_F_INPUT_LATE        ((uint32_t)1U << 1)   /* a frame of an earlier tick after its window */
#define GFW_F_INPUT_DUPLICATE   ((uint32_t)1U << 2)   /* a second frame with the same id for tick k */
#define GFW_F_INPUT_STALE       ((uint32_t)1U << 3)   /* tick tag neither k nor k-1 */
#define GFW_F_FRAME_LENGTH      ((uint32_t)1U << 4)   /* known id with a wrong DLC */
#define GFW_F_FRAME_UNKNOWN_ID  ((uint32_t)1U << 5)   /* identifier not in the database */
#define GFW_F_AI_OVERRANGE      ((uint32_t)1U << 6)   /* A/D count >= 21 mA */
#define GFW_F_AI_OPEN_CIRCUIT   ((uint32_t)1U << 7)   /* A/D count <= 3.6 mA */
#define GFW_F_AI_WARNING        ((uint32_t)1U << 8)   /* A/D count in a NAMUR warning band */
#define GFW_F_GATE_FB_FAIL      ((uint32_t)1U << 9)   /* guide-vane stroke feedback invalid */
#define GFW_F_BLADE_FB_FAIL     ((uint32_t)1U << 10)  /* runner-blade stroke feedback invalid */
#define GFW_F_POWER_MEAS_FAIL   ((uint32_t)1U << 11)  /* active power measurement invalid */
#define GFW_F_HEAD_MEAS_FAIL    ((uint32_t)1U << 12)  /* head measurement invalid */
#define GFW_F_UNIT_FREQ_FAIL    ((uint32_t)1U << 13)  /* unit frequency capture lost or implausible */
#define GFW_F_GRID_FREQ_FAIL    ((uint32_t)1U << 14)  /* grid frequency capture lost or implausible */
#define GFW_F_PLANT_LOST        ((uint32_t)1U << 15)  /* latched: I/O node silent beyond the plant timeout */
#define GFW_F_WATCHDOG          ((uint32_t)1U << 16)  /* latched: watchdog expired */
#define GFW_F_OVERRUN           ((uint32_t)1U << 17)  /* control cycle longer than T (realtime) */
#define GFW_F_CAN_RX_ERROR      ((uint32_t)1U << 18)  /* receive error or ISR fault */
#define GFW_F_CAN_TX_ERROR      ((uint32_t)1U << 19)  /* transmit failed or queue overflow */
#define GFW_F_HEARTBEAT_LOST    ((uint32_t)1U << 20)  /* I/O node heartbeat not seen within the consumer time */
#define GFW_F_PARAMS_FAULT      ((uint32_t)1U << 21)  /* parameter store booted with an EEPROM fault */
#define GFW_F_SETPOINT_RANGE    ((uint32_t)1U << 22)  /* LCU set point outside its plausible range */
#define GFW_F_ESD_LATCHED       ((uint32_t)1U << 23)  /* emergency shutdown output latched */
#define GFW_F_BUS_CONFLICT      ((uint32_t)1U << 24)  /* latched: another sender with one of our ids */

#define GFW_F_LATCHED  (GFW_F_PLANT_LOST | GFW_F_WATCHDOG | GFW_F_BUS_CONFLICT | GFW_F_ESD_LATCHED)
/* bits passed to the law as io_faults (faults.py LAW_MASK) */
#define GFW_F_LAW_MASK (GFW_F_INPUT_MISSING | GFW_F_PLANT_LOST | GFW_F_WATCHDOG | GFW_F_BUS_CONFLICT | \
                        GFW_F_CAN_RX_ERROR | GFW_F_CAN_TX_ERROR | GFW_F_ESD_LATCHED)

#endif /* GFW_FAULTS_H */
