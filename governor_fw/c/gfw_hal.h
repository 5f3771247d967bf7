/* gfw_hal.h -- the hardware abstraction the C firmware application runs on (the AP_HAL idea in C):
 * everything the application needs from a board, and nothing else, as one record of function
 * pointers with the implementation's own context. The rooms of governor_fw/c/ know no hardware;
 * the application calls these, and the board's code calls back into the application only through
 * its entries (the CAN receive entry from the receive ISR, the watchdog timer entry from a timer
 * ISR, the cycle of tick k from the super-loop).
 *
 * Mirrors what governor_fw/ takes from governor_fw/kernel/ and the bus side of governor_fw/hal/:
 *   Python                                        gfw_hal_t
 *   CanController.transmit / flush / counters     can_send, can_flush, counters
 *   IntervalTimer.wait_tick / cycle_done / stats  tick_wait, cycle_done, counters.overruns
 *   Clock.now (wall), SoftTimer                   wall_now
 *   InterruptController.critical_section / wake   critical_enter / critical_exit, wake
 *   InputWait (wait for the receive ISR's wake)   wait_wake
 *   Watchdog thread (timer_tick every timeout/4)  watchdog_timer_start / _stop; watchdog_kick
 *   the EEPROM file (ParamStore.load / save)      nv_read, nv_write
 *   DI / DO (on the I/O node's frames here)       di_read, do_write
 *
 * Two implementations are intended, and the record is shaped for both:
 *   - ctypes core (`governor-fw run --core c`): the Python super-loop and bus stay; Python fills a
 *     gfw_hal_t with ctypes CFUNCTYPE callbacks (ctx unused or a handle), calls the application's
 *     cycle of tick k, and feeds received frames to the receive entry. No C globals are needed: every
 *     call gets `ctx`. tick_wait / cycle_done may be NULL there (the Python PIT runs the loop).
 *   - Linux SocketCAN host build (`governor-fw-c --bus socketcan:vcan0 --eeprom FILE --mode
 *     lockstep|realtime`): ctx is the process's state (socket, timerfd, eventfd, file name); the
 *     receive "ISR" is the receive thread or the polled read of the socket; the critical section a
 *     mutex (or, single-threaded, nothing); wall_now clock_gettime(CLOCK_MONOTONIC).
 *   A microcontroller board: ctx the driver state; critical_enter/exit disable / restore the CAN
 *   receive interrupt (PRIMASK or the CAN IRQ's enable bit), wait_wake a WFI loop, the watchdog
 *   timer a hardware timer, watchdog_kick the independent watchdog's refresh, nv_* the data flash.
 *
 * Contexts: "task" = the super-loop (boot, the cycle's control task and background); "ISR" =
 * an interrupt or the thread standing in for one. Units: seconds as gfw_real_t (wall time from
 * wall_now, monotonic; simulated time is k T and the HAL does not keep it), bytes, counts. In the
 * float build (GFW_FLOAT32) wall_now should count from boot: binary32 resolves 1 ms up to 4.6 h and
 * 8 ms at a day (the wall times only time out the peer, the boot wait and the watchdog, 0.1-5 s).
 * Every member must be set unless it says it may be NULL. No member is called before the
 * application's init has been handed the record, and none after its shutdown.
 */
#ifndef GFW_HAL_H
#define GFW_HAL_H

#include "gfw_types.h"

/* The drivers' cumulative error counters (modulo 2^32; the supervision compares each with the
 * value it had at the last check, so only changes matter). Python: CanController and PIT stats. */
typedef struct {
    uint32_t rx_unknown;     /* frames with an identifier not in the database (rx_unknown) */
    uint32_t rx_errors;      /* receive errors + error frames + receive ISR faults */
    uint32_t tx_errors;      /* transmit errors + transmit queue overflows */
    uint32_t rx_conflict;    /* frames with one of this node's own identifiers that it did not send */
    uint32_t overruns;       /* PIT: cycles longer than T + ticks missed (realtime; 0 in lockstep) */
} gfw_hal_counters_t;

typedef struct {
    void *ctx;   /* the implementation's state, passed back as the first argument of every call */

    /* -- CAN --------------------------------------------------------------------------------- */
    /* Queue one frame for transmission and send what the controller accepts (CanController.transmit):
     * true when queued or sent, false when the transmit queue is full (the frame is dropped and the
     * implementation counts it in tx_errors). Frames of one caller leave in the order queued. Task
     * (SYNC, RPDO1/2, heartbeats) and ISR context (the watchdog ISR's safe state): the
     * implementation makes it safe to call from both. */
    bool (*can_send)(void *ctx, const gfw_can_frame_t *frame);
    /* Retry the queued frames; returns how many still wait. Task context (background), once per
     * cycle when frames were left. */
    uint32_t (*can_flush)(void *ctx);
    /* The drivers' counters now (into *out). Task context, in the control task's supervision. */
    void (*counters)(void *ctx, gfw_hal_counters_t *out);

    /* -- tick timer (PIT) -------------------------------------------------------------------- */
    /* Block until tick k is due and return k (0, 1, 2 ...), or a negative value when the run ends
     * (a stop request). Lockstep: as soon as cycle_done of k-1 was called (paced by a speed-up
     * when one is set); realtime: at the absolute deadline k T of wall time. Task context, only by
     * the application's own super-loop; may be NULL when the implementation runs the loop itself
     * and calls the application's cycle (the ctypes core). */
    int64_t (*tick_wait)(void *ctx);
    /* Cycle k is complete (IntervalTimer.cycle_done: the PIT measures the overrun). Task context,
     * at the end of each cycle; may be NULL with tick_wait. */
    void (*cycle_done)(void *ctx);
    /* Monotonic wall time in s (the watchdog, the plant and heartbeat timers, the input window).
     * Any context. */
    gfw_real_t (*wall_now)(void *ctx);

    /* -- waiting for the receive ISR ----------------------------------------------------------- */
    /* Sleep until wake() was called since the last wait_wake, or timeout_s (s, >= 0; 0: poll)
     * passed; returns true when woken. The application checks its input image after each return.
     * Task context (the input wait of the cycle; a polled implementation runs its receive ISR
     * here: SocketCAN lockstep reads the socket, an MCU may poll the controller's flag). */
    bool (*wait_wake)(void *ctx, gfw_real_t timeout_s);
    /* Wake the super-loop's wait_wake (InterruptController.wake). ISR context: called by the
     * application's receive entry when the input image says so (GFW_IN_EV_WAKE). */
    void (*wake)(void *ctx);
    /* Critical section against the receive ISR and the watchdog ISR: enter returns the state to
     * restore, exit restores it (nestable: an inner pair restores what the outer entered with).
     * Task context, around the input window's open and latch, the trips and resets, and the
     * output stage's write + pack; held for a few microseconds, never around a wait. */
    uint32_t (*critical_enter)(void *ctx);
    void (*critical_exit)(void *ctx, uint32_t state);

    /* -- DI / DO ---------------------------------------------------------------------------------- */
    /* The board's own digital inputs (TPDO3 byte 6 and byte 7 bit 0 layout, gfw_dio.h GFW_DI_*):
     * true with *bits / *bits2 set, false when the DI are not local (they come with the I/O
     * node's TPDO3, the emulator's case; then the application uses those). Task context, at the
     * start of the control task. */
    bool (*di_read)(void *ctx, uint8_t *bits, uint8_t *bits2);
    /* The DO word of this tick (gfw_dio.h GFW_DO_*, the byte RPDO2 carries) to the board's own
     * outputs, e.g. a local emergency-shutdown solenoid driver; an implementation whose DO are all
     * remote (on RPDO2) records it or does nothing. Task context after the output stage's write,
     * and ISR context from the watchdog ISR's safe state (the tripped word). */
    void (*do_write)(void *ctx, uint8_t bits);

    /* -- watchdog ------------------------------------------------------------------------------- */
    /* Start the periodic timer that calls the application's watchdog timer entry every period_s
     * (s, the watchdog timeout / 4; gfw_watchdog.h gfw_wdt_timer_tick) in ISR context; false when
     * the board has none (then the watchdog measures each supervised section at its kick only).
     * Boot, task context. */
    bool (*watchdog_timer_start)(void *ctx, gfw_real_t period_s);
    /* Stop that timer. Shutdown, task context. */
    void (*watchdog_timer_stop)(void *ctx);
    /* Refresh the hardware (independent) watchdog: called once per cycle, after both supervised
     * sections closed without a trip; a board without one does nothing. Task context. */
    void (*watchdog_kick)(void *ctx);

    /* -- nonvolatile parameter image ------------------------------------------------------------ */
    /* Read the parameter image (the EEPROM file, the data flash) into buf[0 .. cap-1]: GFW_NV_IMAGE
     * with *len its size in bytes; GFW_NV_MISSING when there is none (first boot); GFW_NV_UNREADABLE
     * when the medium fails, or the image is larger than cap (*len 0 then). The application passes
     * cap = GFW_EEPROM_IMAGE_MAX (gfw_params_image.h) and checks the image (gfw_params_load).
     * Boot, task context, once. */
    gfw_nv_status_t (*nv_read)(void *ctx, uint8_t *buf, uint32_t cap, uint32_t *len);
    /* Replace the image atomically with image[0 .. len-1] (after a reset either the old or the new
     * image is read, never a mix: eeprom.write_atomic); move_bad: keep the old image aside first
     * (a corrupt one, store.py). true when written. Background (task context), never in the
     * control task: a flash erase takes milliseconds. */
    bool (*nv_write)(void *ctx, const uint8_t *image, uint32_t len, bool move_bad);

    /* -- the board's own background work ---------------------------------------------------------- */
    /* Called at the end of the application's background of tick k, inside its supervised section
     * (the watchdog counts it): what the board adds to the super-loop's background, e.g. a ground
     * link, a trace recorder, the write-back of a parameter store the board keeps (the ctypes core:
     * the Python trace, ParamStore.service and the MAVLink pass). May be NULL. Task context. */
    void (*background)(void *ctx, int64_t k);
} gfw_hal_t;

/* true when every member that must be set is set (tick_wait / cycle_done may be NULL together).
 * The application's init refuses a record this says false for. Any time. */
bool gfw_hal_complete(const gfw_hal_t *hal);

#endif /* GFW_HAL_H */
