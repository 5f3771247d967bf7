/* gfw_supervision.h -- mirrors governor_fw/supervision.py: the firmware's faults, trips and resets,
 * and its event word (fw_events).
 *
 * Per tick it turns the drivers' and the kernel's counters into fault bits (each counter compared
 * with the value it had at the last check), judges the plant's silence, latches the emergency
 * shutdown (PLANT_LOST, WATCHDOG, BUS_CONFLICT: gfw_faults.h), runs the emergency-stop reset and
 * raises the plant-lost / back and watchdog events; the watchdog ISR forces the safe state on the
 * bus even while the control task is stuck. Input fault policy (IN_MISS_S): an incomplete input set
 * is EV_INPUT_INCOMPLETE at once, INPUT_MISSING only once the sets stay incomplete for
 * input_miss_time, counted in the ticks this firmware ran and rounded up
 * (gfw_sup_input_miss_ticks).
 *
 * Control task, in this order (app.py control_task): gfw_sup_input_set (first call of the tick),
 * gfw_sup_supervise, gfw_sup_operator_reset, gfw_sup_plant_events; then the fault word of the tick
 * is ORed with `latched`. Background: gfw_sup_acknowledge_store_faults. Watchdog ISR:
 * gfw_sup_watchdog_isr.
 *
 * What the Python reads from the CAN controller, the PIT, the input image and its timers, the C
 * takes as arguments, read by the caller when the call is made (gfw_sup_in_t, and the plant
 * timer's state at each call that uses it). Trips and resets run inside the HAL's critical
 * section (gfw_hal.h critical_enter / critical_exit; `hal` may be NULL when the caller holds the
 * section itself). The DO port with its latch is the output stage's (gfw_out_t.dout), the watchdog
 * record the caller's (gfw_watchdog.h), the parameter store's fault bits gfw_params_t.faults.
 *
 * Records: gfw_sup_cfg_t (read by init only) and the state gfw_sup_t (its fields the Python's
 * attributes of the same names). A refused init names the field as FirmwareSettings.check does
 * ("period", "input_miss_time") and writes nothing. Every function takes NULL pointers without
 * dereferencing them (and does nothing, returning 0 / false).
 */
#ifndef GFW_SUPERVISION_H
#define GFW_SUPERVISION_H

#include "gfw_hal.h"
#include "gfw_output_stage.h"
#include "gfw_params_image.h"
#include "gfw_types.h"
#include "gfw_watchdog.h"

/* firmware events (the fw_events trace column), per tick */
#define GFW_SUP_EV_INPUT_INCOMPLETE ((uint32_t)1U << 0)   /* the input set of this tick was incomplete */
#define GFW_SUP_EV_ESD_TRIP         ((uint32_t)1U << 1)   /* the firmware latched the emergency shutdown */
#define GFW_SUP_EV_ESD_RESET        ((uint32_t)1U << 2)   /* latched faults cleared by an e-stop reset */
#define GFW_SUP_EV_WATCHDOG         ((uint32_t)1U << 3)   /* the watchdog tripped (this or the last cycle) */
#define GFW_SUP_EV_PLANT_LOST       ((uint32_t)1U << 4)
#define GFW_SUP_EV_PLANT_BACK       ((uint32_t)1U << 5)   /* frames again after a silence, PLANT_LOST latched */
#define GFW_SUP_EV_COMMAND          ((uint32_t)1U << 6)   /* a mailbox command was passed to the law (app) */

/* EEPROM faults reported as PARAMS_FAULT (the store's FAULT_REPORTED) */
#define GFW_SUP_PARAMS_FAULT_BITS GFW_PARAMS_FAULT_REPORTED

typedef enum {
    GFW_SUP_FIELD_NONE = 0,
    GFW_SUP_FIELD_PERIOD = 1,
    GFW_SUP_FIELD_INPUT_MISS_TIME = 2
} gfw_sup_field_t;

/* Name of a field ("period", "input_miss_time"; "" for NONE or an unknown value). */
const char *gfw_sup_field_name(gfw_sup_field_t field);

typedef struct {
    gfw_real_t period;            /* s, the control period T: finite, > 0 */
    gfw_real_t input_miss_time;   /* s, IN_MISS_S: finite, > 0 */
} gfw_sup_cfg_t;

/* What supervise reads this tick (the Python's controller, PIT, input image and its timers). */
typedef struct {
    gfw_hal_counters_t hw;     /* the drivers' counters (gfw_hal_t counters) */
    bool heartbeat_expired;    /* the I/O node's heartbeat consumer timer expired */
    bool plant_expired;        /* the plant timer (no frame, no heartbeat) expired */
    bool peer_stopped;         /* gfw_inputs_t.peer_stopped: the node's last word was "stopped" */
    uint32_t n_stopped;        /* gfw_inputs_t.n_stopped: "stopped" heartbeats received */
    uint32_t store_faults;     /* gfw_params_t.faults (0 without a store) */
} gfw_sup_in_t;

typedef struct {
    uint32_t input_miss_ticks;   /* IN_MISS_S in ticks, fixed at init */
    uint32_t latched;            /* gfw_faults.h GFW_F_LATCHED bits */
    uint32_t events;             /* GFW_SUP_EV_* of the current tick */
    uint32_t miss_run;           /* consecutive incomplete input sets (saturates at 2^32 - 1) */
    uint32_t seen_unknown_id;    /* each counter as at the last check */
    uint32_t seen_rx_errors;
    uint32_t seen_tx_errors;
    uint32_t seen_overruns;
    uint32_t seen_stopped;
    uint32_t seen_conflicts;
    bool reset_prev;             /* DI EstopReset of the last tick (rising edge) */
    bool fault_reset_seen;       /* set in the task, acknowledged to the store in the background */
    bool watchdog_event;         /* set by the watchdog ISR, reported by the next tick */
    bool plant_lost_prev;
    bool plant_silent;
} gfw_sup_t;

/* IN_MISS_S -> the fewest ticks covering it, at least 1: max(1, ceil(miss_time / period - 1e-9))
 * (the 1e-9 absorbs 0.06 / 0.02 = 2.9999999999999996); 0 when it does not fit 32 bits or the
 * arguments are not finite and > 0. Any time. */
uint32_t gfw_sup_input_miss_ticks(gfw_real_t miss_time, gfw_real_t period);

/* GFW_OK; GFW_E_NULL; GFW_E_NOT_FINITE / GFW_E_RANGE naming period, then input_miss_time (not a
 * finite number > 0 s; and, C only, more than 2^32 - 1 ticks), *s untouched. `field` may be NULL.
 * Boot time. After init: nothing latched, no event, all counters seen as 0. */
gfw_status_t gfw_sup_init(gfw_sup_t *s, const gfw_sup_cfg_t *cfg, gfw_sup_field_t *field);

/* First call of the control task: `present` the latched set's GFW_PDO* bits, `fault` the input
 * image's fault bits of the latch; returns `fault` without INPUT_MISSING until the run of
 * incomplete sets reaches input_miss_ticks. Sets events to INPUT_INCOMPLETE or 0. */
uint32_t gfw_sup_input_set(gfw_sup_t *s, uint8_t present, uint32_t fault);

/* Counters, timeouts, overruns -> fault bits of this tick; trips (BUS_CONFLICT on a new frame with
 * one of our identifiers, PLANT_LOST on a silent or stopped plant) latch the emergency shutdown on
 * out->dout. Control task, after the input set. */
uint32_t gfw_sup_supervise(gfw_sup_t *s, const gfw_sup_in_t *in, gfw_out_t *out, const gfw_hal_t *hal);

/* Emergency-stop reset: a rising edge of the DI EstopReset (`estop_reset`, gfw_di_t.estop_reset)
 * or a reset command; clears each latched cause that is gone (the plant heard again
 * (plant_expired / peer_stopped now), the watchdog (gfw_wdt_reset(wdt, now)), no conflicting frame
 * since the tick's check (rx_conflict now)) and, when none is left, the emergency shutdown
 * (EV_ESD_RESET). Control task, after gfw_sup_supervise. */
void gfw_sup_operator_reset(gfw_sup_t *s, bool estop_reset, bool reset_command, bool plant_expired,
                            bool peer_stopped, uint32_t rx_conflict, gfw_out_t *out, gfw_wdt_t *wdt, gfw_real_t now,
                            const gfw_hal_t *hal);

/* EV_PLANT_LOST when the latch was set, EV_PLANT_BACK at the first frames (`present` != 0) after
 * a silence (`plant_expired` now: silent again while latched), EV_WATCHDOG for a trip of the
 * watchdog ISR since the last tick. Control task, after gfw_sup_operator_reset. */
void gfw_sup_plant_events(gfw_sup_t *s, uint8_t present, bool plant_expired);

/* Latch the emergency shutdown for `cause` (a GFW_F_LATCHED bit) in the critical section. Task. */
void gfw_sup_trip(gfw_sup_t *s, uint32_t cause, gfw_out_t *out, const gfw_hal_t *hal);

/* The watchdog ISR (IRQ_WATCHDOG): WATCHDOG and ESD latched, the safe state on the bus now
 * (gfw_out_force_safe_state of tick k with `mode` and `faults` | latched: the snapshot's mode
 * and fault word of the last tick). ISR context, even while the control task is stuck. */
void gfw_sup_watchdog_isr(gfw_sup_t *s, gfw_out_t *out, const gfw_hal_t *hal, int64_t k, int32_t mode,
                          uint32_t faults);

/* Background: a fault reset seen by the task since the last call also acknowledges a latched
 * EEPROM fault (ParamStore.reset_faults: store->faults loses GFW_PARAMS_FAULT_LATCHED). Returns
 * true when latched bits were cleared. Without a store (NULL) the reset stays pending. */
bool gfw_sup_acknowledge_store_faults(gfw_sup_t *s, gfw_params_t *store);

#endif /* GFW_SUPERVISION_H */
