/* gfw_hal_socketcan.c -- the SocketCAN HAL of `governor-fw-c` (gfw_hal_socketcan.h). */
#define _GNU_SOURCE   /* ppoll */

#include "gfw_hal_socketcan.h"

#include <errno.h>
#include <math.h>
#include <net/if.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>

#include "gen/governor_can.h"

/* the identifiers this node transmits (codec.py FW_TX_IDS) and the ones it consumes */
static const uint32_t OWN_IDS[] = {
    GOVERNOR_CAN_SYNC_FRAME_ID, GOVERNOR_CAN_FW_RPDO1_ACTUATORS_FRAME_ID,
    GOVERNOR_CAN_FW_RPDO2_DIGITAL_OUT_FRAME_ID, GOVERNOR_CAN_FW_HEARTBEAT_FRAME_ID,
};
static const uint32_t CONSUMED_IDS[] = {
    GOVERNOR_CAN_IO_TPDO1_ANALOG_FRAME_ID, GOVERNOR_CAN_IO_TPDO2_UNIT_FREQ_HEAD_FRAME_ID,
    GOVERNOR_CAN_IO_TPDO3_GRID_FREQ_DI_FRAME_ID, GOVERNOR_CAN_IO_TPDO4_LCU_SETPOINTS_FRAME_ID,
    GOVERNOR_CAN_IO_HEARTBEAT_FRAME_ID,
};
#define N_OWN (sizeof OWN_IDS / sizeof OWN_IDS[0])
#define N_CONSUMED (sizeof CONSUMED_IDS / sizeof CONSUMED_IDS[0])

/* set by the SIGINT / SIGTERM handler, read by the waits (the one static: a signal needs it) */
static volatile sig_atomic_t stop_signal = 0;
static sigset_t wait_mask;   /* the mask inside ppoll: the two signals unblocked */

static void on_stop_signal(int signum)
{
    (void)signum;
    stop_signal = 1;
}

int gfw_sc_install_signals(void)
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_stop_signal;
    (void)sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;   /* no SA_RESTART: a wait in progress returns EINTR */
    sigset_t both;
    (void)sigemptyset(&both);
    (void)sigaddset(&both, SIGINT);
    (void)sigaddset(&both, SIGTERM);
    if (sigaction(SIGINT, &sa, NULL) != 0 || sigaction(SIGTERM, &sa, NULL) != 0) {
        return errno;
    }
    sigset_t old;
    if (sigprocmask(SIG_BLOCK, &both, &old) != 0) {
        return errno;
    }
    wait_mask = old;
    (void)sigdelset(&wait_mask, SIGINT);
    (void)sigdelset(&wait_mask, SIGTERM);
    return 0;
}

/* -- bus spec ------------------------------------------------------------------------------ */
gfw_sc_spec_error_t gfw_sc_parse_bus(const char *spec, char ifname[GFW_SC_IFNAME_MAX])
{
    static const char prefix[] = "socketcan";
    if (spec == NULL || spec[0] == '\0') {
        return GFW_SC_SPEC_EMPTY;
    }
    const size_t np = sizeof prefix - 1U;
    if (strncmp(spec, prefix, np) != 0 || (spec[np] != ':' && spec[np] != '\0')) {
        return GFW_SC_SPEC_NOT_SOCKETCAN;
    }
    const char *chan = spec[np] == ':' ? &spec[np + 1U] : &spec[np];
    if (strchr(chan, ',') != NULL) {
        return chan[0] == ',' ? GFW_SC_SPEC_NO_CHANNEL : GFW_SC_SPEC_OPTIONS;
    }
    const size_t n = strlen(chan);
    if (n == 0U) {
        return GFW_SC_SPEC_NO_CHANNEL;
    }
    if (n >= (size_t)GFW_SC_IFNAME_MAX || strchr(chan, '/') != NULL || strchr(chan, ':') != NULL) {
        return GFW_SC_SPEC_NAME;
    }
    memcpy(ifname, chan, n + 1U);
    return GFW_SC_SPEC_OK;
}

/* -- time --------------------------------------------------------------------------------- */
static double mono_now(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static struct timespec to_timespec(double s)
{
    struct timespec ts;
    if (!(s > 0.0)) {
        s = 0.0;
    }
    double whole = floor(s);
    long ns = (long)((s - whole) * 1e9);
    if (ns >= 1000000000L) {
        whole += 1.0;
        ns -= 1000000000L;
    }
    ts.tv_sec = (time_t)whole;
    ts.tv_nsec = ns;
    return ts;
}

static double hal_wall_now(void *ctx)
{
    (void)ctx;
    return mono_now();
}

/* -- receive (the ISR) -------------------------------------------------------------------- */
static bool is_own(uint32_t id)
{
    for (size_t i = 0U; i < N_OWN; i++) {
        if (OWN_IDS[i] == id) {
            return true;
        }
    }
    return false;
}

/* one frame read from the socket: can_controller.py _rx_isr's order */
static void rx_isr(gfw_sc_t *sc, const struct can_frame *cf)
{
    const uint32_t raw = cf->can_id;
    const uint32_t id = raw & CAN_SFF_MASK;
    if ((raw & (CAN_ERR_FLAG | CAN_EFF_FLAG)) == 0U && is_own(id)) {
        sc->rx_conflict++;        /* SocketCAN never echoes: another sender with our identifier */
        sc->last_conflict_id = id;
        return;
    }
    if ((raw & CAN_ERR_FLAG) != 0U) {
        sc->rx_error_frames++;
        return;
    }
    sc->rx_frames++;
    if ((raw & (CAN_EFF_FLAG | CAN_RTR_FLAG)) != 0U || sc->app == NULL) {
        sc->rx_unknown++;
        sc->last_unknown_id = raw & CAN_EFF_MASK;
        return;
    }
    const uint8_t dlc = cf->len > CAN_MAX_DLEN ? (uint8_t)CAN_MAX_DLEN : cf->len;
    const uint32_t ev = gfw_app_rx(sc->app, id, cf->data, dlc);
    if ((ev & GFW_IN_EV_NOT_MINE) != 0U) {
        sc->rx_unknown++;
        sc->last_unknown_id = id;
    }
}

/* a signal came: the run ends (task context, so gfw_app_stop may touch the app) */
static void check_stop(gfw_sc_t *sc)
{
    if (stop_signal != 0 && !sc->stopping) {
        sc->stopping = true;
        if (sc->app != NULL) {
            gfw_app_stop(sc->app);
        }
    }
}

/* Wait up to timeout s for the socket to be readable (signals delivered meanwhile); true when it is. */
static bool wait_readable(gfw_sc_t *sc, double timeout)
{
    struct pollfd pfd = { .fd = sc->fd, .events = POLLIN, .revents = 0 };
    const struct timespec ts = to_timespec(timeout);
    const int r = ppoll(sc->fd >= 0 ? &pfd : NULL, sc->fd >= 0 ? 1U : 0U, &ts, &wait_mask);
    check_stop(sc);
    return r > 0 && (pfd.revents & (POLLIN | POLLERR)) != 0;
}

/* Take every frame waiting (at most GFW_SC_RX_DRAIN_MAX); returns how many were read. */
static uint32_t drain(gfw_sc_t *sc)
{
    uint32_t n = 0U;
    while (sc->fd >= 0 && n < GFW_SC_RX_DRAIN_MAX) {
        struct can_frame cf;
        const ssize_t r = recv(sc->fd, &cf, sizeof cf, MSG_DONTWAIT);
        if (r < 0) {
            if (errno == EAGAIN || errno == EWOULDBLOCK) {
                break;
            }
            if (errno == EINTR) {
                continue;
            }
            sc->rx_errors++;      /* e.g. ENETDOWN once when the interface goes down */
            sc->last_rx_errno = errno;
            break;
        }
        if ((size_t)r != sizeof cf) {
            sc->rx_errors++;      /* not a classic frame (FD frames are not enabled) */
            continue;
        }
        rx_isr(sc, &cf);
        n++;
    }
    return n;
}

static bool hal_wait_wake(void *ctx, double timeout_s)
{
    gfw_sc_t *sc = (gfw_sc_t *)ctx;
    const double deadline = mono_now() + (timeout_s > 0.0 ? timeout_s : 0.0);
    (void)wait_readable(sc, 0.0);   /* deliver a pending signal */
    for (;;) {
        (void)drain(sc);
        if (sc->woken) {
            sc->woken = false;
            return true;
        }
        if (sc->stopping) {
            return false;
        }
        const double left = deadline - mono_now();
        if (left <= 0.0) {
            return false;
        }
        (void)wait_readable(sc, left);
    }
}

static void hal_wake(void *ctx)
{
    ((gfw_sc_t *)ctx)->woken = true;
}

/* -- transmit ------------------------------------------------------------------------------ */
static void flush_queue(gfw_sc_t *sc)
{
    while (sc->tx_count > 0U) {
        const gfw_can_frame_t *f = &sc->txq[sc->tx_head];
        struct can_frame cf;
        memset(&cf, 0, sizeof cf);
        cf.can_id = f->id & CAN_SFF_MASK;
        cf.len = f->dlc > CAN_MAX_DLEN ? (uint8_t)CAN_MAX_DLEN : f->dlc;
        memcpy(cf.data, f->data, cf.len);
        const ssize_t w = sc->fd >= 0 ? send(sc->fd, &cf, sizeof cf, MSG_DONTWAIT) : -1;
        if (w != (ssize_t)sizeof cf) {
            sc->tx_errors++;      /* stays queued for the next attempt */
            sc->last_tx_errno = w < 0 ? errno : EIO;
            return;
        }
        sc->tx_head = (sc->tx_head + 1U) % GFW_SC_TX_DEPTH;
        sc->tx_count--;
        sc->tx_frames++;
    }
}

static bool hal_can_send(void *ctx, const gfw_can_frame_t *frame)
{
    gfw_sc_t *sc = (gfw_sc_t *)ctx;
    if (frame == NULL) {
        return false;
    }
    for (uint32_t i = 0U; i < sc->tx_count; i++) {
        gfw_can_frame_t *q = &sc->txq[(sc->tx_head + i) % GFW_SC_TX_DEPTH];
        if (q->id == frame->id) {
            *q = *frame;          /* its mailbox still waits: the newest value goes out */
            flush_queue(sc);
            return true;
        }
    }
    if (sc->tx_count >= GFW_SC_TX_DEPTH) {
        sc->tx_overflow++;
        return false;
    }
    sc->txq[(sc->tx_head + sc->tx_count) % GFW_SC_TX_DEPTH] = *frame;
    sc->tx_count++;
    flush_queue(sc);
    return true;
}

static uint32_t hal_can_flush(void *ctx)
{
    gfw_sc_t *sc = (gfw_sc_t *)ctx;
    flush_queue(sc);
    return sc->tx_count;
}

static void hal_counters(void *ctx, gfw_hal_counters_t *out)
{
    const gfw_sc_t *sc = (const gfw_sc_t *)ctx;
    if (out == NULL) {
        return;
    }
    out->rx_unknown = sc->rx_unknown;
    out->rx_errors = sc->rx_errors + sc->rx_error_frames;
    out->tx_errors = sc->tx_errors + sc->tx_overflow;
    out->rx_conflict = sc->rx_conflict;
    out->overruns = sc->overruns + sc->missed;
}

/* -- the PIT --------------------------------------------------------------------------------- */
static double interval(const gfw_sc_t *sc)
{
    if (sc->cfg.mode == GFW_APP_REALTIME) {
        return sc->cfg.period;
    }
    return sc->cfg.speedup > 0.0 ? sc->cfg.period / sc->cfg.speedup : 0.0;
}

static int64_t hal_tick_wait(void *ctx)
{
    gfw_sc_t *sc = (gfw_sc_t *)ctx;
    const double step = interval(sc);
    check_stop(sc);
    if (!sc->started) {
        sc->t0 = mono_now() - step * (double)sc->next;
        sc->started = true;
    }
    if (sc->stopping) {
        return -1;
    }
    int64_t k = sc->next;
    double now = mono_now();
    double late = 0.0;
    if (step > 0.0) {
        double due = sc->t0 + (double)k * step;
        if (sc->cfg.mode == GFW_APP_REALTIME && now - due >= step) {
            const int64_t skip = (int64_t)((now - due) / step);
            sc->missed += (uint32_t)skip;
            k += skip;
            due = sc->t0 + (double)k * step;
        }
        const struct timespec ts = to_timespec(due);
        while (now < due) {
            const int r = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);
            if (r != 0 && r != EINTR) {
                break;
            }
            now = mono_now();
        }
        late = now - due;
        if (sc->cfg.mode == GFW_APP_REALTIME) {
            (void)wait_readable(sc, 0.0);
            (void)drain(sc);       /* the frames that came while the tick slept */
        } else {
            check_stop(sc);
        }
        if (sc->stopping) {
            return -1;
        }
    }
    sc->fire_wall = now;
    sc->jitter[sc->slot] = late;
    if (late > sc->max_jitter) {
        sc->max_jitter = late;
    }
    if (late > sc->cfg.late_limit) {
        sc->late++;
    }
    sc->next = k + 1;
    return k;
}

static void hal_cycle_done(void *ctx)
{
    gfw_sc_t *sc = (gfw_sc_t *)ctx;
    const double dt = mono_now() - sc->fire_wall;
    sc->exec[sc->slot] = dt;
    if (dt > sc->max_exec) {
        sc->max_exec = dt;
    }
    if (sc->cfg.mode == GFW_APP_REALTIME && dt > sc->cfg.period) {
        sc->overruns++;
    }
    sc->cycles++;
    sc->slot = (sc->slot + 1U) % GFW_SC_STATS_DEPTH;
}

/* -- the rest: one thread, no local I/O, no watchdog timer ------------------------------------ */
static uint32_t hal_critical_enter(void *ctx)
{
    (void)ctx;
    return 0U;
}

static void hal_critical_exit(void *ctx, uint32_t state)
{
    (void)ctx;
    (void)state;
}

static bool hal_di_read(void *ctx, uint8_t *bits, uint8_t *bits2)
{
    (void)ctx;
    (void)bits;
    (void)bits2;
    return false;
}

static void hal_do_write(void *ctx, uint8_t bits)
{
    ((gfw_sc_t *)ctx)->do_bits = bits;
}

static bool hal_watchdog_timer_start(void *ctx, double period_s)
{
    (void)ctx;
    (void)period_s;
    return false;
}

static void hal_nothing(void *ctx)
{
    (void)ctx;
}

static gfw_nv_status_t hal_nv_read(void *ctx, uint8_t *buf, uint32_t cap, uint32_t *len)
{
    gfw_sc_t *sc = (gfw_sc_t *)ctx;
    if (!sc->has_nv) {
        if (len != NULL) {
            *len = 0U;
        }
        return GFW_NV_MISSING;
    }
    return gfw_nv_file_read(&sc->nv, buf, cap, len);
}

static bool hal_nv_write(void *ctx, const uint8_t *image, uint32_t len, bool move_bad)
{
    gfw_sc_t *sc = (gfw_sc_t *)ctx;
    return sc->has_nv && gfw_nv_file_write(&sc->nv, image, len, move_bad);
}

/* -- set-up ---------------------------------------------------------------------------------- */
gfw_status_t gfw_sc_init(gfw_sc_t *sc, const gfw_sc_cfg_t *cfg, const char *eeprom)
{
    if (sc == NULL || cfg == NULL) {
        return GFW_E_NULL;
    }
    gfw_nv_file_t nv;
    if (eeprom != NULL && gfw_nv_file_init(&nv, eeprom) != GFW_OK) {
        return GFW_E_RANGE;
    }
    memset(sc, 0, sizeof *sc);
    sc->cfg = *cfg;
    sc->fd = -1;
    if (eeprom != NULL) {
        sc->nv = nv;
        sc->has_nv = true;
    }
    return GFW_OK;
}

void gfw_sc_hal(gfw_sc_t *sc, gfw_hal_t *hal)
{
    memset(hal, 0, sizeof *hal);
    hal->ctx = sc;
    hal->can_send = hal_can_send;
    hal->can_flush = hal_can_flush;
    hal->counters = hal_counters;
    hal->tick_wait = hal_tick_wait;
    hal->cycle_done = hal_cycle_done;
    hal->wall_now = hal_wall_now;
    hal->wait_wake = hal_wait_wake;
    hal->wake = hal_wake;
    hal->critical_enter = hal_critical_enter;
    hal->critical_exit = hal_critical_exit;
    hal->di_read = hal_di_read;
    hal->do_write = hal_do_write;
    hal->watchdog_timer_start = hal_watchdog_timer_start;
    hal->watchdog_timer_stop = hal_nothing;
    hal->watchdog_kick = hal_nothing;
    hal->nv_read = hal_nv_read;
    hal->nv_write = hal_nv_write;
}

void gfw_sc_attach(gfw_sc_t *sc, gfw_app_t *app)
{
    sc->app = app;
}

/* close fd, return err (the caller wrote why) */
static int open_failed(int fd, int err)
{
    if (fd >= 0) {
        (void)close(fd);
    }
    return err;
}

int gfw_sc_open(gfw_sc_t *sc, const char *ifname, char *why, size_t n)
{
    const int fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) {
        const int err = errno;
        if (err == EAFNOSUPPORT) {
            (void)snprintf(why, n, "cannot open %s: %s; this kernel has no SocketCAN (AF_CAN): use a Linux kernel "
                           "with CAN (`make test-vcan` boots one in a VM)", ifname, strerror(err));
        } else {
            (void)snprintf(why, n, "cannot open a CAN socket for %s: %s", ifname, strerror(err));
        }
        return open_failed(-1, err);
    }
    struct can_filter filters[N_CONSUMED + N_OWN];
    for (size_t i = 0U; i < N_CONSUMED + N_OWN; i++) {
        filters[i].can_id = i < N_CONSUMED ? CONSUMED_IDS[i] : OWN_IDS[i - N_CONSUMED];
        filters[i].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG;   /* standard frames of that id only */
    }
    const can_err_mask_t err_mask = CAN_ERR_MASK;
    if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, filters, sizeof filters) != 0 ||
        setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) != 0) {
        const int err = errno;
        (void)snprintf(why, n, "cannot set the receive filters on %s: %s", ifname, strerror(err));
        return open_failed(fd, err);
    }
    const unsigned int index = if_nametoindex(ifname);
    if (index == 0U) {
        const int err = errno == 0 ? ENODEV : errno;
        (void)snprintf(why, n, "cannot open %s: %s; there is no interface %s: create it (ip link add dev %s type "
                       "vcan; ip link set up %s) or plug in the adapter", ifname, strerror(err), ifname, ifname,
                       ifname);
        return open_failed(fd, err);
    }
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = (int)index;
    if (bind(fd, (const struct sockaddr *)&addr, sizeof addr) != 0) {
        const int err = errno;
        if (err == ENETDOWN) {
            (void)snprintf(why, n, "cannot open %s: %s; interface %s is down: ip link set up %s", ifname,
                           strerror(err), ifname, ifname);
        } else {
            (void)snprintf(why, n, "cannot bind to %s: %s", ifname, strerror(err));
        }
        return open_failed(fd, err);
    }
    (void)snprintf(sc->ifname, sizeof sc->ifname, "%s", ifname);
    sc->fd = fd;
    return 0;
}

void gfw_sc_close(gfw_sc_t *sc)
{
    if (sc != NULL && sc->fd >= 0) {
        (void)close(sc->fd);
        sc->fd = -1;
    }
}

/* -- exit report ----------------------------------------------------------------------------- */
static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a;
    const double y = *(const double *)b;
    return (x > y) - (x < y);
}

/* numpy.percentile's default ("linear"): the sorted samples interpolated at (n - 1) q / 100 */
static double percentile(const double *sorted, uint32_t n, double q)
{
    const double pos = (double)(n - 1U) * q / 100.0;
    const uint32_t lo = (uint32_t)floor(pos);
    const uint32_t hi = lo + 1U < n ? lo + 1U : lo;
    return sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - (double)lo);
}

void gfw_sc_timing(gfw_sc_t *sc, gfw_sc_timing_t *out)
{
    memset(out, 0, sizeof *out);
    out->ticks = sc->cycles;
    out->missed = sc->missed;
    out->late = sc->late;
    out->overruns = sc->overruns;
    out->jitter_max = sc->max_jitter;
    out->exec_max = sc->max_exec;
    const uint32_t m = sc->cycles < GFW_SC_STATS_DEPTH ? (uint32_t)sc->cycles : GFW_SC_STATS_DEPTH;
    if (m > 0U) {
        qsort(sc->jitter, m, sizeof sc->jitter[0], cmp_double);
        qsort(sc->exec, m, sizeof sc->exec[0], cmp_double);
        out->have_percentiles = true;
        out->jitter_p50 = percentile(sc->jitter, m, 50.0);
        out->jitter_p99 = percentile(sc->jitter, m, 99.0);
        out->exec_p50 = percentile(sc->exec, m, 50.0);
        out->exec_p99 = percentile(sc->exec, m, 99.0);
    }
}
