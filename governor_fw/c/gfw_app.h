/* gfw_app.h -- mirrors governor_fw/app.py (Firmware): the firmware application over the HAL
 * (gfw_hal.h). Boot, the cycle of tick k (SYNC and the input window, the control task, the
 * background), the receive ISR entry and the watchdog timer entry; what the Python's kernel
 * objects do (soft timers, the mailbox, the watchdog's logic) is done here on the HAL's wall clock.
 *
 *     gfw_app_t app;                                      (static: see PORTING.md for its size)
 *     gfw_app_init(&app, &cfg, &hal, &params, &err);      boot: params from gfw_app_load_params
 *     gfw_app_boot(&app);                                 boot-up heartbeat, peer wait, watchdog on
 *     for (;;) { k = hal.tick_wait(ctx); if (k < 0) break; gfw_app_cycle(&app, k, next); }
 *     gfw_app_shutdown(&app);                             the "stopped" heartbeat
 *   receive ISR:  gfw_app_rx(&app, id, data, dlc)   (frames with this node's ids: gfw_app_own_rx)
 *   timer ISR:    gfw_app_watchdog_timer(&app)      (every watchdog timeout / 4, when started)
 *
 * A super-loop the caller runs itself (the ctypes core keeps the Python PIT) calls gfw_app_cycle
 * per tick exactly as above; tick_wait / cycle_done are then NULL in the HAL. The cycle's phases
 * are also entries of their own (gfw_app_start_tick, gfw_app_wait_inputs, gfw_app_control_task,
 * gfw_app_background), in app.py's order; gfw_app_cycle calls them with the watchdog's sections.
 *
 * Contexts (gfw_hal.h): every function here is task context except gfw_app_rx, gfw_app_own_rx
 * and gfw_app_watchdog_timer (ISR). The ISR entries touch the input image, the timers and the
 * watchdog only; the task takes the HAL's critical section around what it shares with them.
 * C99, no malloc, no globals; all state is in gfw_app_t. A refused init writes nothing.
 */
#ifndef GFW_APP_H
#define GFW_APP_H

#include "gfw_conditioning.h"
#include "gfw_hal.h"
#include "gfw_inputs.h"
#include "gfw_law.h"
#include "gfw_mapping.h"
#include "gfw_output_stage.h"
#include "gfw_params_image.h"
#include "gfw_supervision.h"
#include "gfw_types.h"
#include "gfw_watchdog.h"

#define GFW_APP_LOCKSTEP 0   /* kernel/pit.py LOCKSTEP: tick k when the plant answered k - 1 */
#define GFW_APP_REALTIME 1   /* kernel/pit.py REALTIME: tick k at k T of wall time */

#define GFW_APP_MAILBOX_DEPTH 8U   /* app.py Mailbox(8) */

/* NMT states of the heartbeat (codec.py NMT_*) */
#define GFW_NMT_BOOT_UP         0x00U
#define GFW_NMT_STOPPED         0x04U
#define GFW_NMT_OPERATIONAL     0x05U
#define GFW_NMT_PRE_OPERATIONAL 0x7FU

/* What the command line gives (FirmwareSettings without the parameter-derived part: that comes
 * from the parameter values, gfw_mapping_settings). */
typedef struct {
    gfw_real_t period;             /* T, s: finite, > 0 */
    int32_t mode;              /* GFW_APP_LOCKSTEP / GFW_APP_REALTIME */
    gfw_real_t plant_timeout;      /* s wall, lockstep (--plant-timeout, 5 s); realtime: PEER_HB_MS */
    gfw_real_t heartbeat_period;   /* s simulated, our heartbeat (0.1 s) */
    gfw_real_t watchdog_timeout;   /* s wall, control task budget (0.5 s) */
    gfw_real_t boot_wait;          /* s wall to wait for the I/O node's heartbeat at boot, 0 = none */
} gfw_app_cfg_t;

/* Which part refused the init (gfw_app_error_text gives the Python's wording of the field). */
typedef enum {
    GFW_APP_PART_NONE = 0,
    GFW_APP_PART_SETTINGS,     /* gfw_app_cfg_t: field 0 period, 1 mode, 2 plant_timeout, 3 heartbeat_period, 4 watchdog_timeout, 5 boot_wait */
    GFW_APP_PART_HAL,          /* gfw_hal_complete false */
    GFW_APP_PART_LAW,          /* gfw_mapping_boot: field a gfw_config_field_t */
    GFW_APP_PART_SPANS,        /* gfw_mapping_settings: field a gfw_mapping_field_t */
    GFW_APP_PART_CONDITIONING, /* gfw_cond_init: gfw_cond_field_t */
    GFW_APP_PART_OUTPUTS,      /* gfw_out_init: gfw_out_field_t */
    GFW_APP_PART_SUPERVISION,  /* gfw_sup_init: gfw_sup_field_t */
    GFW_APP_PART_WATCHDOG,     /* gfw_wdt_init: gfw_wdt_field_t */
    GFW_APP_PART_PLATFORM      /* gfw_platform_check: field the GFW_PLATFORM_* bits of the broken build rules */
} gfw_app_part_t;

typedef struct {
    gfw_status_t status;
    gfw_app_part_t part;
    int32_t field;
} gfw_app_error_t;

/* "<part>: <field>" as text (e.g. "law: no_load_gate"), at most n - 1 bytes and a NUL. */
void gfw_app_error_text(const gfw_app_error_t *err, char *buf, uint32_t n);

/* kernel/clock.py SoftTimer on the HAL's wall clock (restart from an ISR, expired from the task). */
typedef struct {
    gfw_real_t timeout;    /* s, >= 0 (0: never expires) */
    gfw_real_t start;      /* wall s of the last restart */
    bool running;
} gfw_soft_timer_t;

/* What the Python's FirmwareSnapshot holds besides the law's inputs and outputs (app.py _publish). */
typedef struct {
    int64_t k;                 /* tick of the last control task, -1 before the first */
    gfw_real_t t;                  /* k T, s */
    uint32_t faults;           /* the fault word sent in RPDO2 (gfw_faults.h) */
    uint32_t law_faults;       /* the law's faults of the tick */
    uint32_t events;           /* the law's events */
    uint32_t fw_events;        /* GFW_SUP_EV_* | EV_COMMAND */
    int32_t gate_cmd_count;    /* D/A counts written */
    int32_t blade_cmd_count;
    uint8_t do_bits;
    uint8_t di_bits;
    uint8_t rx_present;        /* GFW_PDO* bits of the latched set */
} gfw_app_snapshot_t;

typedef struct {
    /* configuration (fixed at init) */
    const gfw_hal_t *hal;
    gfw_app_cfg_t cfg;
    gfw_hw_settings_t hw;
    uint32_t hb_every;                    /* our heartbeat every hb_every ticks */
    /* the parameter values and the law's configuration (three slots: running, staged, next) */
    gfw_params_t params;
    gfw_law_params_t law_params[3];
    uint8_t law_running;                  /* slot the running law points into */
    int8_t law_staged;                    /* slot handed to gfw_law_reconfigure, -1 none */
    /* the rooms */
    gfw_law_t law;
    gfw_law_inputs_t gin;
    gfw_inputs_t inputs;
    gfw_cond_t cond;
    gfw_sup_t sup;
    gfw_out_t out;
    gfw_wdt_t wdt;
    gfw_soft_timer_t plant_timer;         /* any frame from the I/O node */
    gfw_soft_timer_t heartbeat_timer;     /* its heartbeat (after the first) */
    /* mailbox (kernel/mailbox.py) */
    int32_t mb_code[GFW_APP_MAILBOX_DEPTH];
    gfw_real_t mb_value[GFW_APP_MAILBOX_DEPTH];
    uint32_t mb_head;
    uint32_t mb_count;
    uint32_t mb_dropped;
    gfw_real_t mb_last_value;                 /* value of the code last fetched */
    /* the loop */
    gfw_can_frame_t tx_sync;
    gfw_can_frame_t tx_hb;
    uint8_t nmt_state;
    int64_t opened;                       /* tick whose SYNC already went out, -1 none */
    uint64_t ticks_run;
    uint32_t command_event;
    gfw_real_t fired_at;                      /* wall s the cycle began (the realtime input window's origin) */
    int64_t tick;                         /* k of the cycle running (the watchdog ISR's tick) */
    bool store_reset;                     /* a fault reset acknowledged to the store (take_store_reset) */
    bool stop_requested;
    bool closed;
    int32_t peer_heard_at_boot;           /* 1 heard, 0 given up, -1 not waited */
    uint32_t rx_isr_faults;               /* frames the receive entry could not take (bad length args) */
    gfw_app_snapshot_t snap;
} gfw_app_t;

/* The parameter store at boot from the HAL's nonvolatile image (ParamStore.boot without a
 * defaults file: the store as constructed, gfw_params_defaults, then nv_read and gfw_params_load). GFW_OK (a bad image is a fault in p->faults, and the
 * values are the defaults) or GFW_E_NULL. Boot, before gfw_app_init. */
gfw_status_t gfw_app_load_params(gfw_params_t *p, const gfw_hal_t *hal, uint8_t *buf, uint32_t cap);

/* Configure every room from cfg and the parameter values *params (copied; the law by the boot
 * rule, gfw_mapping_boot, which may revert values: app->params has them). First of all the build
 * rules' self-test (gfw_platform_check, PORTING.md): a build that breaks one (FMA contraction,
 * flush-to-zero...) would not compute the reference's bits, so it does not boot (GFW_E_STATE,
 * part PLATFORM). GFW_OK, or the refusal in *err (may be NULL) and *app untouched. Boot time; the
 * HAL must outlive the app. */
gfw_status_t gfw_app_init(gfw_app_t *app, const gfw_app_cfg_t *cfg, const gfw_hal_t *hal,
                          const gfw_params_t *params, gfw_app_error_t *err);

/* app.py boot(): the boot-up heartbeat, pre-operational, the wait for the I/O node's heartbeat
 * (cfg.boot_wait > 0: heartbeats every heartbeat period meanwhile), operational, the watchdog
 * armed (its timer started when the HAL has one). After init, before the first cycle. */
void gfw_app_boot(gfw_app_t *app);

/* app.py shutdown(): the watchdog stopped, the "stopped" heartbeat sent. Once; later calls do nothing. */
void gfw_app_shutdown(gfw_app_t *app);

/* Ask the loop to end (a signal handler's request; any context): the input wait returns. */
void gfw_app_stop(gfw_app_t *app);

/* app.py cycle(k, next_tick): start tick k (unless already started ahead), wait for its inputs,
 * the control task and the background, each supervised by the watchdog; next_tick >= 0:
 * SYNC(next_tick) goes out between them (a lockstep run as fast as the plant answers, with no hold
 * point: app.py _sync_ahead; the caller decides). The HAL's cycle_done at the end when set. */
void gfw_app_cycle(gfw_app_t *app, int64_t k, int64_t next_tick);

/* The phases (app.py _start_tick, _wait_for_inputs, control_task, background). */
void gfw_app_start_tick(gfw_app_t *app, int64_t k);
void gfw_app_wait_inputs(gfw_app_t *app);
void gfw_app_control_task(gfw_app_t *app, int64_t k);
void gfw_app_background(gfw_app_t *app, int64_t k);

/* Receive ISR: one frame from the bus (not one of this node's own identifiers). Returns the
 * GFW_IN_EV_* bits acted on (the wake and the timers are done here). */
uint32_t gfw_app_rx(gfw_app_t *app, uint32_t can_id, const uint8_t *data, uint8_t dlc);

/* Receive ISR: the echo of a frame this node sent (a bus that hands own frames back). */
void gfw_app_own_rx(gfw_app_t *app, uint32_t can_id, const uint8_t *data, uint8_t dlc);

/* Watchdog timer ISR (gfw_wdt_timer_tick); on a trip the safe state goes out at once. */
void gfw_app_watchdog_timer(gfw_app_t *app);

/* Mailbox (kernel/mailbox.py post): a command code (non-zero) with a value for the next control
 * task; false when full (counted) or code 0. Task context (the ground link's background pass). */
bool gfw_app_post(gfw_app_t *app, int32_t code, gfw_real_t value);

/* A live parameter change (app.py _service_link + mapping.apply_live): the values -> the law's
 * configuration -> gfw_law_reconfigure (the next tick takes the live fields). GFW_OK or the
 * refusal (*field, may be NULL), the law as it was. Background. */
gfw_status_t gfw_app_set_params(gfw_app_t *app, const gfw_real_t values[GFW_PARAM_COUNT], gfw_config_field_t *field);

/* The parameter store's fault bits the supervision reports (ParamStore.faults: a host store
 * outside the app may own them; they are app->params.faults otherwise). Background. */
void gfw_app_set_store_faults(gfw_app_t *app, uint32_t faults);

/* A fault reset the supervision acknowledged to the store since the last call (its background
 * clears the latched EEPROM faults of app->params; a store outside the app does the same to its
 * own: ParamStore.reset_faults). Background, once per cycle. */
bool gfw_app_take_store_reset(gfw_app_t *app);

/* The application's counters and boot outcome (what `governor-fw run` reports at the end). */
typedef struct {
    uint64_t ticks_run;            /* cycles completed */
    uint32_t watchdog_trips;       /* trips since init */
    int32_t peer_heard_at_boot;    /* 1 heard, 0 given up, -1 not waited */
    uint32_t mailbox_dropped;      /* posts refused by a full mailbox */
    uint32_t rx_isr_faults;        /* receive entry calls with no data */
    uint8_t nmt_state;             /* GFW_NMT_* of our heartbeat */
} gfw_app_status_t;

/* *out = the status now. Task context. */
void gfw_app_status(const gfw_app_t *app, gfw_app_status_t *out);

/* Read-only views for telemetry and the trace (valid until the next control task). */
const gfw_app_snapshot_t *gfw_app_snapshot(const gfw_app_t *app);
const gfw_law_inputs_t *gfw_app_law_inputs(const gfw_app_t *app);
const gfw_law_outputs_t *gfw_app_law_outputs(const gfw_app_t *app);
const gfw_selftune_t *gfw_app_selftune(const gfw_app_t *app);

/* sizeof of the records a host binding mirrors (ctypes): [0] gfw_app_t, [1] gfw_law_inputs_t,
 * [2] gfw_law_outputs_t, [3] gfw_selftune_t, [4] gfw_app_snapshot_t, [5] gfw_hal_t,
 * [6] gfw_can_frame_t, [7] gfw_hal_counters_t, [8] gfw_params_t, [9] gfw_app_cfg_t, [10] gfw_app_status_t,
 * [11] gfw_app_error_t. n entries at most; returns 12. */
uint32_t gfw_app_layout(uint32_t *sizes, uint32_t n);

#endif /* GFW_APP_H */
