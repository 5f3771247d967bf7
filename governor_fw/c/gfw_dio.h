/* gfw_dio.h -- mirrors governor_fw/hal/dio.py: the digital input / output ports (PPI#D in seed 000).
 *
 * DI arrive as a bit field on TPDO3 (byte 6; byte 7 bit 0 the emergency-stop reset); DO leave as a
 * bit field on RPDO2 (byte 2). The emergency-shutdown output is latched here: once set by
 * gfw_do_trip() it stays energised until gfw_do_reset_latch(), whatever the control task writes.
 * Bit values: codec.py DI_* / DO_* (the DBC's signals, gen/governor_can.h).
 */
#ifndef GFW_DIO_H
#define GFW_DIO_H

#include "gfw_types.h"

#define GFW_DI_BREAKER_CLOSED       ((uint8_t)0x01U)
#define GFW_DI_FIELD_BREAKER        ((uint8_t)0x02U)
#define GFW_DI_START                ((uint8_t)0x04U)
#define GFW_DI_STOP                 ((uint8_t)0x08U)
#define GFW_DI_ESTOP                ((uint8_t)0x10U)
#define GFW_DI_SERVO_LOCK_RELEASED  ((uint8_t)0x20U)
#define GFW_DI_MODE_SHIFT           6U
#define GFW_DI_MODE_MASK            ((uint8_t)0x03U)
#define GFW_DI2_ESTOP_RESET         ((uint8_t)0x01U)

#define GFW_MODE_REQ_NONE       0U
#define GFW_MODE_REQ_OPENING    1U
#define GFW_MODE_REQ_POWER      2U
#define GFW_MODE_REQ_FREQUENCY  3U

#define GFW_DO_EMERGENCY_SHUTDOWN   ((uint8_t)0x01U)
#define GFW_DO_SPEED_RELAY_95       ((uint8_t)0x02U)
#define GFW_DO_SPEED_RELAY_5        ((uint8_t)0x04U)
#define GFW_DO_GOVERNOR_FAULT       ((uint8_t)0x08U)
#define GFW_DO_READY                ((uint8_t)0x10U)
#define GFW_DO_SYNC_PERMIT          ((uint8_t)0x20U)

/* The digital inputs as last received (dio.py DigitalInputs). */
typedef struct {
    uint8_t bits;                    /* TPDO3 byte 6 */
    uint8_t bits2;                   /* TPDO3 byte 7 (bit 0) */
    bool breaker_closed;
    bool field_breaker;
    bool start_request;
    bool stop_request;
    bool estop_request;
    bool servo_lock_released;
    uint8_t control_mode_request;    /* GFW_MODE_REQ_* */
    bool estop_reset;
} gfw_di_t;

/* All inputs off, no mode request. Boot time. */
void gfw_di_init(gfw_di_t *di);

/* Decode one DI word pair; input side of the tick, before the law's step. */
void gfw_di_update(gfw_di_t *di, uint8_t bits, uint8_t bits2);

/* The digital outputs and the emergency-shutdown latch (dio.py DigitalOutputs). */
typedef struct {
    uint8_t bits;       /* the DO word last written (RPDO2 byte 2) */
    bool esd_latched;
} gfw_do_t;

/* All outputs off, not latched. Boot time. */
void gfw_do_init(gfw_do_t *d);

/* The law's outputs -> the DO word (the latch forces the shutdown on, ready and sync permit off).
 * Output side of the tick, after the law's step. */
uint8_t gfw_do_write(gfw_do_t *d, bool emergency_shutdown, bool speed_relay_95, bool speed_relay_5,
                     bool governor_fault, bool ready, bool sync_permit);

/* Latch the emergency-shutdown solenoid (safe state, any context); returns the DO word. */
uint8_t gfw_do_trip(gfw_do_t *d);

/* Release the latch (emergency-stop reset after the cause is gone). */
void gfw_do_reset_latch(gfw_do_t *d);

#endif /* GFW_DIO_H */
