/* gfw_hal.c -- the one check of a HAL record (gfw_hal.h); the implementations live with the
 * application's builds (the ctypes core, the SocketCAN host, a board). */
#include "gfw_hal.h"

#include <stddef.h>

bool gfw_hal_complete(const gfw_hal_t *hal)
{
    bool ok = false;
    if (hal != NULL) {
        const bool pit_both = (hal->tick_wait == NULL) == (hal->cycle_done == NULL);
        ok = pit_both && (hal->can_send != NULL) && (hal->can_flush != NULL) && (hal->counters != NULL) &&
             (hal->wall_now != NULL) && (hal->wait_wake != NULL) && (hal->wake != NULL) &&
             (hal->critical_enter != NULL) && (hal->critical_exit != NULL) && (hal->di_read != NULL) &&
             (hal->do_write != NULL) && (hal->watchdog_timer_start != NULL) &&
             (hal->watchdog_timer_stop != NULL) && (hal->watchdog_kick != NULL) && (hal->nv_read != NULL) &&
             (hal->nv_write != NULL);
    }
    return ok;
}
