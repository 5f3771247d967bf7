/* gfw_dio.c -- mirrors governor_fw/hal/dio.py (DI decoding, DO word, emergency-shutdown latch). */
#include "gfw_dio.h"

void gfw_di_init(gfw_di_t *di)
{
    di->bits = 0U;
    di->bits2 = 0U;
    di->breaker_closed = false;
    di->field_breaker = false;
    di->start_request = false;
    di->stop_request = false;
    di->estop_request = false;
    di->servo_lock_released = false;
    di->control_mode_request = (uint8_t)GFW_MODE_REQ_NONE;
    di->estop_reset = false;
}

void gfw_di_update(gfw_di_t *di, uint8_t bits, uint8_t bits2)
{
    di->bits = bits;
    di->bits2 = bits2;
    di->breaker_closed = (bits & GFW_DI_BREAKER_CLOSED) != 0U;
    di->field_breaker = (bits & GFW_DI_FIELD_BREAKER) != 0U;
    di->start_request = (bits & GFW_DI_START) != 0U;
    di->stop_request = (bits & GFW_DI_STOP) != 0U;
    di->estop_request = (bits & GFW_DI_ESTOP) != 0U;
    di->servo_lock_released = (bits & GFW_DI_SERVO_LOCK_RELEASED) != 0U;
    di->control_mode_request = (uint8_t)(((uint32_t)bits >> GFW_DI_MODE_SHIFT) & (uint32_t)GFW_DI_MODE_MASK);
    di->estop_reset = (bits2 & GFW_DI2_ESTOP_RESET) != 0U;
}

void gfw_do_init(gfw_do_t *d)
{
    d->bits = 0U;
    d->esd_latched = false;
}

uint8_t gfw_do_write(gfw_do_t *d, bool emergency_shutdown, bool speed_relay_95, bool speed_relay_5,
                     bool governor_fault, bool ready, bool sync_permit)
{
    uint32_t b = 0U;
    if (emergency_shutdown || d->esd_latched) {
        b |= GFW_DO_EMERGENCY_SHUTDOWN;
    }
    if (speed_relay_95) {
        b |= GFW_DO_SPEED_RELAY_95;
    }
    if (speed_relay_5) {
        b |= GFW_DO_SPEED_RELAY_5;
    }
    if (governor_fault) {
        b |= GFW_DO_GOVERNOR_FAULT;
    }
    if (ready && (!d->esd_latched)) {
        b |= GFW_DO_READY;
    }
    if (sync_permit && (!d->esd_latched)) {
        b |= GFW_DO_SYNC_PERMIT;
    }
    d->bits = (uint8_t)b;
    return d->bits;
}

uint8_t gfw_do_trip(gfw_do_t *d)
{
    d->esd_latched = true;
    d->bits = (uint8_t)(((uint32_t)d->bits | GFW_DO_EMERGENCY_SHUTDOWN | GFW_DO_GOVERNOR_FAULT) &
                        ~((uint32_t)GFW_DO_READY | GFW_DO_SYNC_PERMIT));
    return d->bits;
}

void gfw_do_reset_latch(gfw_do_t *d)
{
    d->esd_latched = false;
}
