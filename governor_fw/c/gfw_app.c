/* gfw_app.c -- mirrors governor_fw/app.py (Firmware) over the HAL (gfw_hal.h): boot, the cycle of
 * tick k, the control task, the background, the receive and watchdog ISR entries. Each function
 * is the Python method of the same name, statement for statement where the rooms allow; what the
 * Python's kernel objects do (SoftTimer, Mailbox, the watchdog's IRQ) is written out here. */
#include "gfw_app.h"

#include <math.h>
#include <stddef.h>

#include "gfw_faults.h"
#include "gfw_platform.h"
#include "gen/governor_can.h"

#define APP_NAP_S GFW_R(0.25)            /* input_wait.py wait_event: the longest sleep between checks */
#define APP_WAIT_MIN_S GFW_R(0.001)      /* ... and the shortest WFI */

/* -- small pieces: soft timers (kernel/clock.py SoftTimer), the critical section ------------------ */
static gfw_real_t wall(const gfw_app_t *app)
{
    return app->hal->wall_now(app->hal->ctx);
}

static void timer_restart(gfw_app_t *app, gfw_soft_timer_t *t)
{
    t->start = wall(app);
    t->running = true;
}

static bool timer_expired(const gfw_app_t *app, const gfw_soft_timer_t *t)
{
    return t->running && (t->timeout > GFW_R(0.0)) && ((wall(app) - t->start) > t->timeout);
}

static gfw_real_t timer_elapsed(const gfw_app_t *app, const gfw_soft_timer_t *t)
{
    return t->running ? (wall(app) - t->start) : GFW_R(0.0);
}

static uint32_t enter(const gfw_app_t *app)
{
    return app->hal->critical_enter(app->hal->ctx);
}

static void leave(const gfw_app_t *app, uint32_t state)
{
    app->hal->critical_exit(app->hal->ctx, state);
}

static bool send(const gfw_app_t *app, const gfw_can_frame_t *f)
{
    return app->hal->can_send(app->hal->ctx, f);
}

static void send_heartbeat(gfw_app_t *app, uint8_t state)
{
    struct governor_can_fw_heartbeat_t m;
    m.nmt_state = state;
    (void)governor_can_fw_heartbeat_pack(app->tx_hb.data, &m, (size_t)GOVERNOR_CAN_FW_HEARTBEAT_LENGTH);
    (void)send(app, &app->tx_hb);
}

static bool settings_ok(gfw_real_t v, bool zero_ok)
{
    return isfinite(v) && (zero_ok ? (v >= GFW_R(0.0)) : (v > GFW_R(0.0)));
}

/* -- init --------------------------------------------------------------------------------------- */
/* text into buf[i ..], leaving room for the NUL of a buffer of n bytes; returns the next index */
static uint32_t append(char *buf, uint32_t n, uint32_t i, const char *text)
{
    uint32_t at = i;
    for (uint32_t j = 0U; (text[j] != '\0') && ((at + 1U) < n); j++) {
        buf[at] = text[j];
        at++;
    }
    return at;
}

void gfw_app_error_text(const gfw_app_error_t *err, char *buf, uint32_t n)
{
    static const char *const parts[] = {"", "settings", "hal", "law", "spans", "conditioning", "outputs",
                                        "supervision", "watchdog", "platform"};
    static const char *const settings_fields[] = {"period", "mode", "plant_timeout", "heartbeat_period",
                                                  "watchdog_timeout", "boot_wait"};
    const char *part = "";
    const char *field = "";
    uint32_t i;
    if ((buf == NULL) || (n == 0U)) {
        return;
    }
    if ((err != NULL) && ((uint32_t)err->part < (uint32_t)(sizeof parts / sizeof parts[0]))) {
        part = parts[err->part];
        switch (err->part) {
        case GFW_APP_PART_SETTINGS:
            if ((err->field >= 0) && (err->field < 6)) {
                field = settings_fields[err->field];
            }
            break;
        case GFW_APP_PART_LAW:
            field = gfw_config_field_name((gfw_config_field_t)err->field);
            break;
        case GFW_APP_PART_SPANS:
            field = gfw_mapping_field_name((gfw_mapping_field_t)err->field);
            break;
        case GFW_APP_PART_CONDITIONING:
            field = gfw_cond_field_name((gfw_cond_field_t)err->field);
            break;
        case GFW_APP_PART_OUTPUTS:
            field = gfw_out_field_name((gfw_out_field_t)err->field);
            break;
        case GFW_APP_PART_SUPERVISION:
            field = gfw_sup_field_name((gfw_sup_field_t)err->field);
            break;
        case GFW_APP_PART_WATCHDOG:
            field = gfw_wdt_field_name((gfw_wdt_field_t)err->field);
            break;
        case GFW_APP_PART_PLATFORM:   /* the first broken rule's name */
            for (uint32_t b = 0U; b < GFW_PLATFORM_RULES; b++) {
                if (((uint32_t)err->field & (1UL << b)) != 0U) {
                    field = gfw_platform_rule_name(1UL << b);
                    break;
                }
            }
            break;
        default:
            break;
        }
    }
    i = append(buf, n, 0U, part);
    if ((field[0] != '\0') && (i + 3U < n)) {
        i = append(buf, n, append(buf, n, i, ": "), field);
    }
    buf[i] = '\0';
}

static gfw_status_t refuse(gfw_app_error_t *err, gfw_status_t st, gfw_app_part_t part, int32_t field)
{
    if (err != NULL) {
        err->status = st;
        err->part = part;
        err->field = field;
    }
    return st;
}

gfw_status_t gfw_app_load_params(gfw_params_t *p, const gfw_hal_t *hal, uint8_t *buf, uint32_t cap)
{
    gfw_status_t st = GFW_E_NULL;
    if ((p != NULL) && (hal != NULL) && (hal->nv_read != NULL) && (buf != NULL)) {
        uint32_t len = 0U;
        const gfw_nv_status_t read = hal->nv_read(hal->ctx, buf, cap, &len);
        (void)gfw_params_defaults(p);    /* the store as constructed, then its load */
        if ((read == GFW_NV_IMAGE) && (len <= cap)) {
            st = gfw_params_load(p, read, buf, len);
        } else {
            st = gfw_params_load(p, (read == GFW_NV_MISSING) ? GFW_NV_MISSING : GFW_NV_UNREADABLE, NULL, 0U);
        }
    }
    return st;
}

static gfw_status_t check_cfg(const gfw_app_cfg_t *cfg, gfw_app_error_t *err)
{
    gfw_status_t st = GFW_OK;
    if (!settings_ok(cfg->period, false)) {
        st = refuse(err, GFW_E_RANGE, GFW_APP_PART_SETTINGS, 0);
    } else if ((cfg->mode != GFW_APP_LOCKSTEP) && (cfg->mode != GFW_APP_REALTIME)) {
        st = refuse(err, GFW_E_RANGE, GFW_APP_PART_SETTINGS, 1);
    } else if (!settings_ok(cfg->plant_timeout, true)) {
        st = refuse(err, GFW_E_RANGE, GFW_APP_PART_SETTINGS, 2);
    } else if (!settings_ok(cfg->heartbeat_period, false)) {
        st = refuse(err, GFW_E_RANGE, GFW_APP_PART_SETTINGS, 3);
    } else if (!settings_ok(cfg->watchdog_timeout, false)) {
        st = refuse(err, GFW_E_RANGE, GFW_APP_PART_SETTINGS, 4);
    } else if (!settings_ok(cfg->boot_wait, true)) {
        st = refuse(err, GFW_E_RANGE, GFW_APP_PART_SETTINGS, 5);
    } else {
        /* accepted */
    }
    return st;
}

static void retarget(gfw_config_t *c, const gfw_law_params_t *from, const gfw_law_params_t *to)
{
    if (c->adaptive_table == &from->adaptive) {
        c->adaptive_table = &to->adaptive;
    }
    if (c->cam == &from->cam) {
        c->cam = &to->cam;
    }
}

gfw_status_t gfw_app_init(gfw_app_t *app, const gfw_app_cfg_t *cfg, const gfw_hal_t *hal,
                          const gfw_params_t *params, gfw_app_error_t *err)
{
    /* Every check runs on local records first and the law is built last, so that a refusal
     * leaves *app untouched (the law's own init writes nothing when it refuses). */
    gfw_params_t p;
    gfw_law_params_t lp;
    gfw_hw_settings_t hw;
    gfw_cond_t cond;
    gfw_out_t out;
    gfw_sup_t sup;
    gfw_wdt_t wdt;
    gfw_sup_cfg_t sup_cfg;
    gfw_wdt_cfg_t wdt_cfg;
    gfw_config_field_t cf = GFW_CFG_NONE;
    gfw_mapping_field_t mf = GFW_MAP_FIELD_NONE;
    gfw_cond_field_t kf = GFW_COND_FIELD_NONE;
    gfw_out_field_t of = GFW_OUT_FIELD_NONE;
    gfw_sup_field_t sf = GFW_SUP_FIELD_NONE;
    gfw_wdt_field_t wf = GFW_WDT_FIELD_NONE;
    gfw_real_t plant_timeout;
    gfw_real_t hb_ticks;
    gfw_status_t st;
    if ((app == NULL) || (cfg == NULL) || (params == NULL)) {
        return refuse(err, GFW_E_NULL, GFW_APP_PART_NONE, 0);
    }
    if (!gfw_hal_complete(hal)) {
        return refuse(err, GFW_E_NULL, GFW_APP_PART_HAL, 0);
    }
    {
        const uint32_t broken = gfw_platform_check();
        if (broken != GFW_PLATFORM_OK) {
            return refuse(err, GFW_E_STATE, GFW_APP_PART_PLATFORM, (int32_t)broken);
        }
    }
    st = check_cfg(cfg, err);
    if (st != GFW_OK) {
        return st;
    }
    p = *params;
    st = gfw_mapping_boot(&lp, &p, cfg->period, &cf);
    if (st != GFW_OK) {
        return refuse(err, st, GFW_APP_PART_LAW, (int32_t)cf);
    }
    st = gfw_mapping_settings(&hw, p.value, lp.law.cam != NULL, &mf);
    if (st != GFW_OK) {
        return refuse(err, st, GFW_APP_PART_SPANS, (int32_t)mf);
    }
    if (!settings_ok(hw.input_window, false)) {   /* FirmwareSettings.check: input_window */
        return refuse(err, GFW_E_RANGE, GFW_APP_PART_SETTINGS, 0);
    }
    /* settings.py: realtime takes the plant and heartbeat timeout from PEER_HB_MS */
    plant_timeout = (cfg->mode == GFW_APP_LOCKSTEP) ? cfg->plant_timeout : hw.peer_timeout;
    sup_cfg.period = cfg->period;
    sup_cfg.input_miss_time = hw.input_miss_time;
    wdt_cfg.timeout = cfg->watchdog_timeout;
    st = gfw_cond_init(&cond, &hw.cond, &kf);
    if (st != GFW_OK) {
        return refuse(err, st, GFW_APP_PART_CONDITIONING, (int32_t)kf);
    }
    st = gfw_out_init(&out, &hw.out, &of);
    if (st != GFW_OK) {
        return refuse(err, st, GFW_APP_PART_OUTPUTS, (int32_t)of);
    }
    st = gfw_sup_init(&sup, &sup_cfg, &sf);
    if (st != GFW_OK) {
        return refuse(err, st, GFW_APP_PART_SUPERVISION, (int32_t)sf);
    }
    st = gfw_wdt_init(&wdt, &wdt_cfg, &wf);
    if (st != GFW_OK) {
        return refuse(err, st, GFW_APP_PART_WATCHDOG, (int32_t)wf);
    }
    st = gfw_law_init(&app->law, &lp.law, &cf);
    if (st != GFW_OK) {
        return refuse(err, st, GFW_APP_PART_LAW, (int32_t)cf);
    }
    /* the law keeps pointers into its configuration's tables: move them to the app's slot */
    app->law_params[0] = lp;
    gfw_mapping_law_rebase(&app->law_params[0]);
    retarget(&app->law.config, &lp, &app->law_params[0]);
    retarget(&app->law.staged, &lp, &app->law_params[0]);
    app->hal = hal;
    app->cfg = *cfg;
    app->cfg.plant_timeout = plant_timeout;
    app->hw = hw;
    app->params = p;
    app->law_running = 0U;
    app->law_staged = -1;
    app->cond = cond;
    app->out = out;
    app->sup = sup;
    app->wdt = wdt;
    (void)gfw_inputs_init(&app->inputs);
    app->gin = (gfw_law_inputs_t){0};
    app->gin.control_mode_request = GFW_CONTROL_NONE;
    app->plant_timer = (gfw_soft_timer_t){plant_timeout, GFW_R(0.0), false};
    app->heartbeat_timer = (gfw_soft_timer_t){plant_timeout, GFW_R(0.0), false};
    app->mb_head = 0U;
    app->mb_count = 0U;
    app->mb_dropped = 0U;
    app->mb_last_value = GFW_R(0.0);
    for (uint32_t i = 0U; i < GFW_APP_MAILBOX_DEPTH; i++) {
        app->mb_code[i] = 0;
        app->mb_value[i] = GFW_R(0.0);
    }
    app->tx_sync = (gfw_can_frame_t){GOVERNOR_CAN_SYNC_FRAME_ID, (uint8_t)GOVERNOR_CAN_SYNC_LENGTH, {0U}};
    app->tx_hb = (gfw_can_frame_t){GOVERNOR_CAN_FW_HEARTBEAT_FRAME_ID, (uint8_t)GOVERNOR_CAN_FW_HEARTBEAT_LENGTH,
                                   {0U}};
    app->nmt_state = GFW_NMT_PRE_OPERATIONAL;
    app->opened = -1;
    app->ticks_run = 0U;
    hb_ticks = GFW_RINT(cfg->heartbeat_period / cfg->period);   /* max(1, int(round(hb / T))): half to even */
    app->hb_every = (hb_ticks >= GFW_R(1.0)) ? ((hb_ticks < GFW_R(4294967295.0)) ? (uint32_t)hb_ticks : 4294967295U) : 1U;
    app->command_event = 0U;
    app->fired_at = GFW_R(0.0);
    app->tick = 0;
    app->store_reset = false;
    app->stop_requested = false;
    app->closed = false;
    app->peer_heard_at_boot = -1;
    app->rx_isr_faults = 0U;
    app->snap = (gfw_app_snapshot_t){0};
    app->snap.k = -1;
    return refuse(err, GFW_OK, GFW_APP_PART_NONE, 0);
}

/* -- boot / shutdown ---------------------------------------------------------------------------- */
static bool wait_for_peer(gfw_app_t *app, gfw_real_t limit)
{
    const gfw_real_t start = wall(app);
    const gfw_real_t step = (app->cfg.heartbeat_period < limit) ? app->cfg.heartbeat_period : limit;
    while (!gfw_inputs_peer_alive(&app->inputs)) {
        gfw_real_t t0;
        bool heard = false;
        if (app->stop_requested || ((wall(app) - start) > limit)) {
            return false;
        }
        t0 = wall(app);     /* input_wait.wait_for(peer_alive, step) */
        while (!heard && !app->stop_requested) {
            const gfw_real_t left = (t0 + step) - wall(app);
            if (left <= GFW_R(0.0)) {
                break;
            }
            (void)app->hal->wait_wake(app->hal->ctx, left);
            heard = gfw_inputs_peer_alive(&app->inputs);
        }
        if (!heard) {
            send_heartbeat(app, GFW_NMT_PRE_OPERATIONAL);
        }
    }
    return true;
}

void gfw_app_boot(gfw_app_t *app)
{
    if (app == NULL) {
        return;
    }
    send_heartbeat(app, GFW_NMT_BOOT_UP);
    app->nmt_state = GFW_NMT_PRE_OPERATIONAL;
    if (app->cfg.boot_wait > GFW_R(0.0)) {
        app->peer_heard_at_boot = wait_for_peer(app, app->cfg.boot_wait) ? 1 : 0;
    }
    app->nmt_state = GFW_NMT_OPERATIONAL;
    {
        const bool timer = app->hal->watchdog_timer_start(app->hal->ctx, app->wdt.poll);
        gfw_wdt_start(&app->wdt, wall(app), timer);
    }
}

void gfw_app_shutdown(gfw_app_t *app)
{
    if ((app == NULL) || app->closed) {
        return;
    }
    app->closed = true;
    if (app->wdt.timer) {
        app->hal->watchdog_timer_stop(app->hal->ctx);
    }
    gfw_wdt_stop(&app->wdt);
    send_heartbeat(app, GFW_NMT_STOPPED);
}

void gfw_app_stop(gfw_app_t *app)
{
    if (app != NULL) {
        app->stop_requested = true;
        app->hal->wake(app->hal->ctx);
    }
}

/* -- the cycle ---------------------------------------------------------------------------------- */
static void watchdog_isr(gfw_app_t *app)
{
    /* supervision._watchdog_isr: the snapshot's mode and faults of the last tick */
    gfw_sup_watchdog_isr(&app->sup, &app->out, app->hal, app->tick, app->law.out.mode, app->snap.faults);
    app->hal->do_write(app->hal->ctx, app->out.dout.bits);
}

static bool kick(gfw_app_t *app)
{
    bool irq = false;
    const bool tripped = gfw_wdt_kick(&app->wdt, wall(app), &irq);
    if (irq) {
        watchdog_isr(app);
    }
    return tripped;
}

void gfw_app_cycle(gfw_app_t *app, int64_t k, int64_t next_tick)
{
    bool tripped;
    if ((app == NULL) || (k < 0)) {
        return;
    }
    app->fired_at = wall(app);
    app->tick = k;
    if (app->opened != k) {
        gfw_app_start_tick(app, k);
    }
    gfw_app_wait_inputs(app);
    if (app->stop_requested && !app->inputs.complete) {
        return;     /* a stop during the window: no control task on partial inputs */
    }
    gfw_wdt_begin(&app->wdt, wall(app));
    gfw_app_control_task(app, k);
    tripped = kick(app);
    if ((next_tick >= 0) && !app->stop_requested) {
        gfw_app_start_tick(app, next_tick);
        app->opened = next_tick;
    }
    gfw_wdt_begin(&app->wdt, wall(app));
    gfw_app_background(app, k);
    tripped = kick(app) || tripped;
    if (!tripped) {
        app->hal->watchdog_kick(app->hal->ctx);
    }
    if (app->hal->cycle_done != NULL) {
        app->hal->cycle_done(app->hal->ctx);
    }
    app->ticks_run++;
}

void gfw_app_start_tick(gfw_app_t *app, int64_t k)
{
    struct governor_can_sync_t m;
    uint32_t cs;
    if ((app == NULL) || (k < 0)) {
        return;
    }
    if (app->cfg.mode == GFW_APP_LOCKSTEP) {
        /* what came before SYNC(k) is handled before its window opens (app.py _start_tick) */
        (void)app->hal->wait_wake(app->hal->ctx, GFW_R(0.0));
    }
    cs = enter(app);
    gfw_inputs_open_window(&app->inputs, k);
    leave(app, cs);
    if (!app->plant_timer.running) {
        timer_restart(app, &app->plant_timer);   /* the plant gets a full timeout from the first SYNC */
    }
    m.sync_tick = (uint32_t)((uint64_t)k & 0xFFFFFFFFU);
    (void)governor_can_sync_pack(app->tx_sync.data, &m, (size_t)GOVERNOR_CAN_SYNC_LENGTH);
    (void)send(app, &app->tx_sync);
}

/* input_wait.py _wait: until done or the wall time `due` */
static bool wait_until(gfw_app_t *app, bool complete_only, gfw_real_t due)
{
    for (;;) {
        const bool done = complete_only ? gfw_inputs_is_complete(&app->inputs)
                                        : gfw_inputs_burst_over(&app->inputs);
        gfw_real_t left;
        if (done) {
            return true;
        }
        if (app->stop_requested) {
            return false;
        }
        left = due - wall(app);
        if (left <= GFW_R(0.0)) {
            return false;
        }
        (void)app->hal->wait_wake(app->hal->ctx, left);
    }
}

void gfw_app_wait_inputs(gfw_app_t *app)
{
    if (app == NULL) {
        return;
    }
    if (app->cfg.mode == GFW_APP_LOCKSTEP) {
        if (timer_expired(app, &app->plant_timer) || app->inputs.peer_stopped) {
            /* the plant is lost or said "stopped": one period of wall time per tick */
            (void)wait_until(app, false, app->fired_at + app->cfg.period);
        } else {
            /* input_wait.py wait_event: the burst's end, bounded by the plant timer only */
            while (!gfw_inputs_burst_over(&app->inputs)) {
                gfw_real_t left;
                if (app->stop_requested || timer_expired(app, &app->plant_timer)) {
                    break;
                }
                left = app->plant_timer.running ? (app->plant_timer.timeout - timer_elapsed(app, &app->plant_timer))
                                                : APP_NAP_S;
                left = (left > GFW_R(0.0)) ? left : GFW_R(0.0);
                (void)app->hal->wait_wake(app->hal->ctx, (left < APP_NAP_S) ? left : APP_NAP_S);
            }
        }
    } else {
        const gfw_real_t half = GFW_R(0.5) * app->cfg.period;
        const gfw_real_t window = (app->hw.input_window < half) ? app->hw.input_window : half;
        (void)wait_until(app, true, app->fired_at + window);
    }
}

/* kernel/mailbox.py fetch: the oldest code (0 when empty), its value in mb_last_value */
static int32_t mailbox_fetch(gfw_app_t *app)
{
    int32_t code = 0;
    uint32_t cs = enter(app);
    if (app->mb_count == 0U) {
        app->mb_last_value = GFW_R(0.0);
    } else {
        const uint32_t i = app->mb_head;
        app->mb_head = (i + 1U) % GFW_APP_MAILBOX_DEPTH;
        app->mb_count--;
        app->mb_last_value = app->mb_value[i];
        code = app->mb_code[i];
    }
    leave(app, cs);
    return code;
}

static int32_t fetch_command(gfw_app_t *app, const gfw_input_record_t *front, uint8_t present)
{
    const int32_t cmd = mailbox_fetch(app);
    app->command_event = (cmd != 0) ? GFW_SUP_EV_COMMAND : 0U;
    if (cmd == GFW_CMD_POWER_SETPOINT) {
        gfw_cond_override_power_setpoint(&app->cond, app->mb_last_value, front, present);
        return 0;
    }
    if (cmd == GFW_CMD_FREQ_SETPOINT) {
        gfw_cond_override_freq_setpoint(&app->cond, app->mb_last_value, front, present);
        return 0;
    }
    return cmd;
}

static void copy_conditioned(gfw_law_inputs_t *gi, const gfw_cond_law_inputs_t *c)
{
    gi->speed = c->speed;
    gi->speed_valid = c->speed_valid;
    gi->grid_freq = c->grid_freq;
    gi->grid_freq_valid = c->grid_freq_valid;
    gi->gate = c->gate;
    gi->gate_valid = c->gate_valid;
    gi->blade = c->blade;
    gi->blade_valid = c->blade_valid;
    gi->power = c->power;
    gi->power_valid = c->power_valid;
    gi->head = c->head;
    gi->head_valid = c->head_valid;
    gi->power_setpoint = c->power_setpoint;
    gi->power_setpoint_valid = c->power_setpoint_valid;
    gi->freq_setpoint = c->freq_setpoint;
    gi->freq_setpoint_valid = c->freq_setpoint_valid;
    gi->breaker_closed = c->breaker_closed;
    gi->start_request = c->start_request;
    gi->stop_request = c->stop_request;
    gi->estop_request = c->estop_request;
    gi->estop_reset_request = c->estop_reset_request;
    gi->control_mode_request = (int32_t)c->control_mode_request;
}

static const gfw_law_outputs_t *step_law(gfw_app_t *app, int32_t cmd, uint32_t fault)
{
    gfw_law_inputs_t *gi = &app->gin;
    const gfw_law_outputs_t *out;
    gfw_cond_publish(&app->cond);
    copy_conditioned(gi, &app->cond.law);
    gi->estop_request = gi->estop_request || ((app->sup.latched & GFW_F_ESD_LATCHED) != 0U);
    gi->command = cmd;
    gi->io_faults = fault & GFW_F_LAW_MASK;
    out = gfw_law_step(&app->law, gi);
    if ((app->law_staged >= 0) && !gfw_law_reconfigure_pending(&app->law)) {
        app->law_running = (uint8_t)app->law_staged;   /* the step took the staged configuration over */
        app->law_staged = -1;
    }
    return out;
}

static uint32_t write_outputs(gfw_app_t *app, int64_t k, const gfw_law_outputs_t *out, uint32_t fault)
{
    gfw_out_law_outputs_t o;
    uint32_t cs;
    o.gate_cmd = out->gate_cmd;
    o.blade_cmd = out->blade_cmd;
    o.emergency_shutdown = out->emergency_shutdown;
    o.speed_relay_95 = out->speed_relay_95;
    o.speed_relay_5 = out->speed_relay_5;
    o.ready = out->ready;
    o.sync_permit = out->sync_permit;
    cs = enter(app);    /* the watchdog ISR cannot tear them */
    gfw_out_write(&app->out, &o, out->governor_fault || ((fault & GFW_F_LAW_MASK) != 0U));
    fault |= app->sup.latched;
    gfw_out_pack(&app->out, k, out->mode, fault);
    leave(app, cs);
    app->hal->do_write(app->hal->ctx, app->out.do_bits);
    if (!gfw_out_send(&app->out, app->hal)) {
        fault |= GFW_F_CAN_TX_ERROR;
    }
    return fault;
}

static void publish(gfw_app_t *app, int64_t k, const gfw_law_outputs_t *out, uint32_t fault)
{
    gfw_app_snapshot_t *s = &app->snap;
    s->faults = fault;
    s->k = k;
    s->t = (gfw_real_t)k * app->cfg.period;
    s->law_faults = out->faults;
    s->events = out->events;
    s->fw_events = app->sup.events | app->command_event;
    s->gate_cmd_count = app->out.gate_count;
    s->blade_cmd_count = app->out.blade_count;
    s->do_bits = app->out.do_bits;
    s->di_bits = app->cond.din.bits;
    s->rx_present = gfw_inputs_front(&app->inputs)->present;
}

void gfw_app_control_task(gfw_app_t *app, int64_t k)
{
    const gfw_input_record_t *front;
    const gfw_law_outputs_t *out;
    gfw_sup_in_t in;
    uint32_t fault;
    uint8_t present;
    int32_t cmd;
    uint32_t cs;
    uint8_t bits = 0U;
    uint8_t bits2 = 0U;
    if ((app == NULL) || (k < 0)) {
        return;
    }
    cs = enter(app);
    fault = gfw_inputs_latch(&app->inputs);
    leave(app, cs);
    front = gfw_inputs_front(&app->inputs);
    present = front->present;
    fault = gfw_sup_input_set(&app->sup, present, fault);
    fault |= gfw_cond_measurements(&app->cond, front, present);
    if (app->hal->di_read(app->hal->ctx, &bits, &bits2)) {
        gfw_di_update(&app->cond.din, bits, bits2);   /* a board with its own DI */
    }
    cmd = fetch_command(app, front, present);
    fault |= gfw_cond_setpoints(&app->cond, front, present);
    app->hal->counters(app->hal->ctx, &in.hw);
    in.heartbeat_expired = timer_expired(app, &app->heartbeat_timer);
    in.plant_expired = timer_expired(app, &app->plant_timer);
    in.peer_stopped = app->inputs.peer_stopped;
    in.n_stopped = app->inputs.n_stopped;
    in.store_faults = app->params.faults;
    fault |= gfw_sup_supervise(&app->sup, &in, &app->out, app->hal);
    gfw_sup_operator_reset(&app->sup, app->cond.din.estop_reset,
                           (cmd == GFW_CMD_ESTOP_RESET) || (cmd == GFW_CMD_FAULT_RESET),
                           timer_expired(app, &app->plant_timer), app->inputs.peer_stopped,
                           in.hw.rx_conflict, &app->out, &app->wdt, wall(app), app->hal);
    gfw_sup_plant_events(&app->sup, present, timer_expired(app, &app->plant_timer));
    fault |= app->sup.latched;
    out = step_law(app, cmd, fault);
    fault = write_outputs(app, k, out, fault);
    publish(app, k, out, fault);
}

void gfw_app_background(gfw_app_t *app, int64_t k)
{
    if ((app == NULL) || (k < 0)) {
        return;
    }
    if (((uint64_t)k % (uint64_t)app->hb_every) == 0U) {
        send_heartbeat(app, app->nmt_state);
    }
    (void)app->hal->can_flush(app->hal->ctx);
    if (app->sup.fault_reset_seen) {
        app->store_reset = true;
    }
    (void)gfw_sup_acknowledge_store_faults(&app->sup, &app->params);
    if (app->hal->background != NULL) {
        app->hal->background(app->hal->ctx, k);
    }
}

/* -- ISR entries ---------------------------------------------------------------------------------- */
uint32_t gfw_app_rx(gfw_app_t *app, uint32_t can_id, const uint8_t *data, uint8_t dlc)
{
    uint32_t ev;
    if (app == NULL) {
        return 0U;
    }
    if ((data == NULL) && (dlc != 0U)) {
        app->rx_isr_faults++;
        return 0U;
    }
    ev = gfw_inputs_rx(&app->inputs, can_id, data, dlc);
    if ((ev & GFW_IN_EV_PLANT_ALIVE) != 0U) {
        timer_restart(app, &app->plant_timer);
    }
    if ((ev & GFW_IN_EV_HEARTBEAT) != 0U) {
        timer_restart(app, &app->heartbeat_timer);
    }
    if ((ev & GFW_IN_EV_WAKE) != 0U) {
        app->hal->wake(app->hal->ctx);
    }
    return ev;
}

void gfw_app_own_rx(gfw_app_t *app, uint32_t can_id, const uint8_t *data, uint8_t dlc)
{
    if ((app != NULL) && ((data != NULL) || (dlc == 0U))) {
        gfw_inputs_own_frame(&app->inputs, can_id, data, dlc);
    }
}

void gfw_app_watchdog_timer(gfw_app_t *app)
{
    if ((app != NULL) && gfw_wdt_timer_tick(&app->wdt, wall(app))) {
        watchdog_isr(app);
    }
}

/* -- mailbox, parameters, views ------------------------------------------------------------------- */
bool gfw_app_post(gfw_app_t *app, int32_t code, gfw_real_t value)
{
    bool ok = false;
    uint32_t cs;
    if ((app == NULL) || (code == 0)) {
        return false;
    }
    cs = enter(app);
    if (app->mb_count >= GFW_APP_MAILBOX_DEPTH) {
        app->mb_dropped++;
    } else {
        const uint32_t i = (app->mb_head + app->mb_count) % GFW_APP_MAILBOX_DEPTH;
        app->mb_code[i] = code;
        app->mb_value[i] = value;
        app->mb_count++;
        ok = true;
    }
    leave(app, cs);
    return ok;
}

gfw_status_t gfw_app_set_params(gfw_app_t *app, const gfw_real_t values[GFW_PARAM_COUNT], gfw_config_field_t *field)
{
    gfw_status_t st;
    uint8_t slot = 0U;
    if ((app == NULL) || (values == NULL)) {
        return GFW_E_NULL;
    }
    while ((slot == app->law_running) || ((int32_t)slot == (int32_t)app->law_staged)) {
        slot++;     /* the slot neither running nor staged (three slots, two in use at most) */
    }
    st = gfw_mapping_law(&app->law_params[slot], values, app->cfg.period, field);
    if (st == GFW_OK) {
        st = gfw_law_reconfigure(&app->law, &app->law_params[slot].law, field);
    }
    if (st == GFW_OK) {
        app->law_staged = (int8_t)slot;
        for (uint32_t i = 0U; i < GFW_PARAM_COUNT; i++) {
            app->params.value[i] = values[i];
        }
    }
    return st;
}

void gfw_app_set_store_faults(gfw_app_t *app, uint32_t faults)
{
    if (app != NULL) {
        app->params.faults = faults;
    }
}

bool gfw_app_take_store_reset(gfw_app_t *app)
{
    bool r = false;
    if (app != NULL) {
        r = app->store_reset;
        app->store_reset = false;
    }
    return r;
}

void gfw_app_status(const gfw_app_t *app, gfw_app_status_t *out)
{
    if ((app != NULL) && (out != NULL)) {
        out->ticks_run = app->ticks_run;
        out->watchdog_trips = app->wdt.trips;
        out->peer_heard_at_boot = app->peer_heard_at_boot;
        out->mailbox_dropped = app->mb_dropped;
        out->rx_isr_faults = app->rx_isr_faults;
        out->nmt_state = app->nmt_state;
    }
}

const gfw_app_snapshot_t *gfw_app_snapshot(const gfw_app_t *app)
{
    return (app != NULL) ? &app->snap : NULL;
}

const gfw_law_inputs_t *gfw_app_law_inputs(const gfw_app_t *app)
{
    return (app != NULL) ? &app->gin : NULL;
}

const gfw_law_outputs_t *gfw_app_law_outputs(const gfw_app_t *app)
{
    return (app != NULL) ? &app->law.out : NULL;
}

const gfw_selftune_t *gfw_app_selftune(const gfw_app_t *app)
{
    return (app != NULL) ? &app->law.stune : NULL;
}

uint32_t gfw_app_layout(uint32_t *sizes, uint32_t n)
{
    const uint32_t all[12] = {
        (uint32_t)sizeof(gfw_app_t), (uint32_t)sizeof(gfw_law_inputs_t), (uint32_t)sizeof(gfw_law_outputs_t),
        (uint32_t)sizeof(gfw_selftune_t), (uint32_t)sizeof(gfw_app_snapshot_t), (uint32_t)sizeof(gfw_hal_t),
        (uint32_t)sizeof(gfw_can_frame_t), (uint32_t)sizeof(gfw_hal_counters_t), (uint32_t)sizeof(gfw_params_t),
        (uint32_t)sizeof(gfw_app_cfg_t), (uint32_t)sizeof(gfw_app_status_t), (uint32_t)sizeof(gfw_app_error_t)};
    if (sizes != NULL) {
        for (uint32_t i = 0U; (i < n) && (i < 12U); i++) {
            sizes[i] = all[i];
        }
    }
    return 12U;
}
