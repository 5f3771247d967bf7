/*
 * app_runner.c - the whole C firmware (gfw_app.h) replayed against the frames of a closed-loop run
 * of the Python firmware (tests/golden/c/app_loop.h), on a HAL board made for replay.
 *
 * Boot as a board boots (gfw_app_load_params from the parameter image through nv_read, which checks
 * the EEPROM image; gfw_app_init; gfw_app_boot), then gfw_app_cycle(k, k + 1) for every recorded
 * tick (the lockstep super-loop of app.py run, SYNC(k + 1) sent ahead) and gfw_app_shutdown.
 * The board:
 *   wait_wake   hands the receive entry (gfw_app_rx, as the receive ISR would) every recorded frame
 *               that answers a SYNC the firmware already sent (ga_rx_group), then reports the wake
 *   can_send    compares each frame with the next one the Python firmware sent in that call
 *               (boot, cycle k, shutdown: ga_tx_seg); the first difference prints the tick, the
 *               identifier and both payloads and ends the run with exit code 1
 *   wall_now    simulated: k T at the start of cycle k, plus each wait's timeout when nothing came
 *   nv_read     the recorded parameter image; nv_write refused (counted: the run must not write)
 *   the rest    nothing to do on a single-threaded replay (no ISR pre-empts the task, no timer)
 * Prints "PASS app/<build> <ticks> ticks, <n> frames" or "FAIL ..."; exits 0 / 1 (semihosting on the
 * target, stdio on the host: platform.h).
 *
 * -DGA_BENCH: also prints the clock ticks of the gfw_app_cycle calls (platform.h gv_clock; under
 * QEMU -icount a fixed number per instruction: benchmarks/bench_mcu.py), "BENCH <min> <median>
 * <p90> <max> <tick of max>" over the ticks; they include the board's callbacks (the frame
 * compare: some tens of instructions per frame).
 */
#include <stdint.h>

#ifndef GA_HEADER
#define GA_HEADER "app_loop.h"
#endif
#include GA_HEADER
#include "gfw_app.h"
#include "platform.h"

#ifndef GA_BUILD
#define GA_BUILD "double"
#endif

typedef struct {
    uint32_t rx_next;        /* next ga_rx to hand over */
    uint32_t rx_open;        /* groups below rx_open may be handed over (1 + the SYNCs sent) */
    uint32_t seg;            /* ga_tx segment of the call running */
    uint32_t tx_next;        /* next expected ga_tx */
    int64_t tick;            /* cycle running, -1 boot */
    gfw_real_t wall;         /* s */
    bool woken;
    uint32_t idle_waits;     /* waits in this call that found nothing */
    uint32_t nv_writes;
    uint32_t failures;
} ga_board_t;

static gfw_app_t ga_app;
static uint8_t ga_buf[GFW_EEPROM_IMAGE_MAX];

/* ------------------------------------------------------------ text out */

static void ga_put_hex(char *p, uint32_t v, uint32_t digits)
{
    static const char hex[] = "0123456789abcdef";
    for (uint32_t i = 0u; i < digits; i++) {
        p[digits - 1u - i] = hex[(v >> (4u * i)) & 0xFu];
    }
    p[digits] = '\0';
}

static void ga_put_u(uint64_t v)
{
    char s[24];
    uint32_t i = 23u;
    s[i] = '\0';
    do {
        s[--i] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v != 0u && i > 0u);
    gv_puts(&s[i]);
}

static void ga_put_frame(uint32_t id, uint8_t dlc, const uint8_t *data)
{
    char s[20];
    ga_put_hex(s, id, 3u);
    gv_puts("0x");
    gv_puts(s);
    gv_puts(" [");
    for (uint32_t i = 0u; i < dlc && i < 8u; i++) {
        ga_put_hex(s, data[i], 2u);
        gv_puts(s);
    }
    gv_puts("]");
}

static void ga_where(const ga_board_t *b)
{
    gv_puts("FAIL ");
    if (b->tick < 0) {
        gv_puts(b->seg == 0u ? "boot" : "shutdown");
    } else {
        gv_puts("tick ");
        ga_put_u((uint64_t)b->tick);
    }
    gv_puts(": ");
}

static void ga_fail_end(ga_board_t *b)
{
    b->failures++;
    gv_puts("FAIL app/" GA_BUILD "\n");
    gv_exit(1);
}

/* "FAIL tick k: id 0x... expected 0x... [..], firmware sent 0x... [..]" (sent NULL: "nothing"), exit 1. */
static void ga_fail_expected(ga_board_t *b, const ga_frame_t *e, const gfw_can_frame_t *sent)
{
    char s[8];
    ga_where(b);
    gv_puts("id 0x");
    ga_put_hex(s, e->id, 3u);
    gv_puts(s);
    gv_puts(" expected ");
    ga_put_frame(e->id, e->dlc, e->data);
    gv_puts(", firmware sent ");
    if (sent == 0) {
        gv_puts("nothing");
    } else {
        ga_put_frame(sent->id, sent->dlc, sent->data);
    }
    gv_puts("\n");
    ga_fail_end(b);
}

/* ------------------------------------------------------------ the board */

static bool ga_can_send(void *ctx, const gfw_can_frame_t *f)
{
    ga_board_t *b = ctx;
    if (b->tx_next >= ga_tx_seg[b->seg + 1u]) {
        ga_where(b);
        gv_puts("unexpected frame ");
        ga_put_frame(f->id, f->dlc, f->data);
        gv_puts(" (the Python firmware sent nothing more here)\n");
        ga_fail_end(b);
    }
    const ga_frame_t *e = &ga_tx[b->tx_next];
    bool same = (f->id == e->id) && (f->dlc == e->dlc);
    for (uint32_t i = 0u; same && i < e->dlc; i++) {
        same = f->data[i] == e->data[i];
    }
    if (!same) {
        ga_fail_expected(b, e, f);
    }
    b->tx_next++;
    if (f->id == 0x080u) {
        b->rx_open++;        /* the plant's answers to this SYNC may come now */
    }
    return true;
}

static uint32_t ga_can_flush(void *ctx) { (void)ctx; return 0u; }

static void ga_counters(void *ctx, gfw_hal_counters_t *out)
{
    (void)ctx;
    out->rx_unknown = 0u;
    out->rx_errors = 0u;
    out->tx_errors = 0u;
    out->rx_conflict = 0u;
    out->overruns = 0u;
}

static gfw_real_t ga_wall_now(void *ctx) { return ((ga_board_t *)ctx)->wall; }

static bool ga_wait_wake(void *ctx, gfw_real_t timeout_s)
{
    ga_board_t *b = ctx;
    uint32_t end = ga_rx_group[b->rx_open < GA_TICKS + 1u ? b->rx_open : GA_TICKS + 1u];
    bool handed = false;
    while (b->rx_next < end) {
        const ga_frame_t *f = &ga_rx[b->rx_next++];
        (void)gfw_app_rx(&ga_app, f->id, f->data, f->dlc);   /* the receive ISR */
        handed = true;
    }
    if (!handed && !b->woken) {
        b->wall += timeout_s;
        if (++b->idle_waits > 100000u) {
            ga_where(b);
            gv_puts("the firmware waits for frames the recording does not have\n");
            ga_fail_end(b);
        }
    }
    bool woken = b->woken;
    b->woken = false;
    return woken;
}

static void ga_wake(void *ctx) { ((ga_board_t *)ctx)->woken = true; }
static uint32_t ga_crit_enter(void *ctx) { (void)ctx; return 0u; }
static void ga_crit_exit(void *ctx, uint32_t s) { (void)ctx; (void)s; }
static bool ga_di_read(void *ctx, uint8_t *b1, uint8_t *b2) { (void)ctx; (void)b1; (void)b2; return false; }
static void ga_do_write(void *ctx, uint8_t bits) { (void)ctx; (void)bits; }
static bool ga_timer_start(void *ctx, gfw_real_t p) { (void)ctx; (void)p; return false; }
static void ga_nothing(void *ctx) { (void)ctx; }

static gfw_nv_status_t ga_nv_read(void *ctx, uint8_t *buf, uint32_t cap, uint32_t *len)
{
    (void)ctx;
    if (GA_IMAGE_LEN > cap) {
        *len = 0u;
        return GFW_NV_UNREADABLE;
    }
    for (uint32_t i = 0u; i < GA_IMAGE_LEN; i++) {
        buf[i] = ga_image[i];
    }
    *len = GA_IMAGE_LEN;
    return GFW_NV_IMAGE;
}

static bool ga_nv_write(void *ctx, const uint8_t *image, uint32_t len, bool move_bad)
{
    (void)image; (void)len; (void)move_bad;
    ((ga_board_t *)ctx)->nv_writes++;
    return false;
}

/* The end of one call (boot, cycle, shutdown): every frame the Python firmware sent in it was sent. */
static void ga_segment_done(ga_board_t *b)
{
    if (b->tx_next != ga_tx_seg[b->seg + 1u]) {
        ga_fail_expected(b, &ga_tx[b->tx_next], 0);
    }
    b->tx_next = ga_tx_seg[b->seg + 1u];
    b->seg++;
    b->idle_waits = 0u;
}

#ifdef GA_BENCH
static uint64_t ga_insn[GA_TICKS];

static void ga_sort(uint64_t *v, uint32_t n)
{
    for (uint32_t i = 1u; i < n; i++) {
        uint64_t x = v[i];
        uint32_t j = i;
        while (j > 0u && v[j - 1u] > x) {
            v[j] = v[j - 1u];
            j--;
        }
        v[j] = x;
    }
}
#endif

int main(void)
{
    static ga_board_t board;
    static gfw_params_t params;
    ga_board_t *b = &board;
    b->tick = -1;
    b->rx_open = 1u;         /* group 0: what came before SYNC(0) */
    const gfw_hal_t hal = {
        .ctx = b, .can_send = ga_can_send, .can_flush = ga_can_flush, .counters = ga_counters,
        .tick_wait = 0, .cycle_done = 0, .wall_now = ga_wall_now, .wait_wake = ga_wait_wake,
        .wake = ga_wake, .critical_enter = ga_crit_enter, .critical_exit = ga_crit_exit,
        .di_read = ga_di_read, .do_write = ga_do_write, .watchdog_timer_start = ga_timer_start,
        .watchdog_timer_stop = ga_nothing, .watchdog_kick = ga_nothing, .nv_read = ga_nv_read,
        .nv_write = ga_nv_write, .background = 0,
    };
    /* governor-fw run's settings in the recorded run (FirmwareSettings, run_cli.py) */
    const gfw_app_cfg_t cfg = {
        .period = GA_PERIOD, .mode = GFW_APP_LOCKSTEP, .plant_timeout = GFW_R(5.0),
        .heartbeat_period = GFW_R(0.1), .watchdog_timeout = GFW_R(0.5), .boot_wait = GFW_R(60.0),
    };
    gfw_app_error_t err;
    if (gfw_app_load_params(&params, &hal, ga_buf, (uint32_t)sizeof ga_buf) != GFW_OK) {
        gv_puts("FAIL gfw_app_load_params\n");
        return 1;
    }
    if (params.faults != 0u) {
        gv_puts("FAIL the parameter image was refused (store faults 0x");
        char s[12];
        ga_put_hex(s, params.faults, 8u);
        gv_puts(s);
        gv_puts(")\n");
        return 1;
    }
    if (gfw_app_init(&ga_app, &cfg, &hal, &params, &err) != GFW_OK) {
        char text[64];
        gfw_app_error_text(&err, text, (uint32_t)sizeof text);
        gv_puts("FAIL gfw_app_init: ");
        gv_puts(text);
        gv_puts("\n");
        return 1;
    }
    gfw_app_boot(&ga_app);
    ga_segment_done(b);
    for (uint32_t k = 0u; k < GA_TICKS; k++) {
        b->tick = (int64_t)k;
        b->wall = (gfw_real_t)k * GA_PERIOD;
        int64_t next = (k + 1u < GA_TICKS) ? (int64_t)k + 1 : -1;
#ifdef GA_BENCH
        uint64_t t0 = gv_clock();
        gfw_app_cycle(&ga_app, (int64_t)k, next);
        ga_insn[k] = gv_clock() - t0;
#else
        gfw_app_cycle(&ga_app, (int64_t)k, next);
#endif
        ga_segment_done(b);
    }
    b->tick = -1;
    gfw_app_shutdown(&ga_app);
    ga_segment_done(b);
#ifdef GA_BENCH
    uint32_t kmax = 0u;
    for (uint32_t k = 1u; k < GA_TICKS; k++) {
        kmax = (ga_insn[k] > ga_insn[kmax]) ? k : kmax;
    }
    ga_sort(ga_insn, GA_TICKS);
    gv_puts("BENCH ");
    ga_put_u(ga_insn[0]);
    gv_puts(" ");
    ga_put_u(ga_insn[GA_TICKS / 2u]);
    gv_puts(" ");
    ga_put_u(ga_insn[(GA_TICKS * 9u) / 10u]);
    gv_puts(" ");
    ga_put_u(ga_insn[GA_TICKS - 1u]);
    gv_puts(" ");
    ga_put_u(kmax);
    gv_puts("\n");
#endif
    if (b->rx_next != GA_N_RX) {
        gv_puts("FAIL the firmware took ");
        ga_put_u(b->rx_next);
        gv_puts(" of the recorded frames\n");
        return 1;
    }
    if (b->nv_writes != 0u) {
        gv_puts("FAIL the firmware wrote its parameter image\n");
        return 1;
    }
    gv_puts("PASS app/" GA_BUILD " ");
    ga_put_u(GA_TICKS);
    gv_puts(" ticks, ");
    ga_put_u(GA_N_TX);
    gv_puts(" frames sent as recorded\n");
    return 0;
}
