/* main.c -- `governor-fw-c`: the C firmware application (gfw_app) on a Linux SocketCAN bus, the
 * C build of `governor-fw run` (governor_fw/run_cli.py main): options, the parameter image from the
 * EEPROM file, the application's init and boot, the super-loop (tick_wait / gfw_app_cycle, as
 * app.py Firmware.run), shutdown, and the exit report `governor-fw run` prints, in its words, with
 * this program's name (the bench reads the "timing" line: hil/bench/timing.py).
 *
 * Exit status: 0 the run ended (its ticks ran, or SIGTERM / SIGINT); 2 bad input (an option, the
 * bus, the parameters), nothing run. Host code (POSIX, Linux).
 */
#define _GNU_SOURCE   /* sched_setaffinity */

#include <errno.h>
#include <sched.h>
#include <stdio.h>
#include <string.h>
#include <sys/mman.h>

#include "gfw_app.h"
#include "gfw_faults.h"
#include "gfw_hal_socketcan.h"
#include "gfw_host_opts.h"
#include "gfw_host_report.h"
#include "gfw_params_image.h"

#ifndef GFW_HOST_VERSION
#define GFW_HOST_VERSION "unknown"
#endif

#define P GFW_HOST_PROG

/* everything the process keeps, allocated once (no malloc) */
static gfw_host_opts_t opts;
static gfw_sc_t bus;
static gfw_hal_t hal;
static gfw_params_t params;
static gfw_app_t app;
static gfw_alarm_log_t alarms;
static uint8_t image[GFW_EEPROM_IMAGE_MAX];

/* realtime hardening, step by step (kernel/realtime.py harden): each step "ok ..." or "refused: why" */
typedef struct {
    char sched_fifo[96];
    char mlockall[96];
    char cpu_affinity[96];
} hardening_t;

static hardening_t hardening;

static void harden(const gfw_host_opts_t *o, hardening_t *h)
{
    if (o->rt_priority > 0) {
        struct sched_param sp;
        memset(&sp, 0, sizeof sp);
        sp.sched_priority = o->rt_priority;
        if (sched_setscheduler(0, SCHED_FIFO, &sp) == 0) {
            (void)snprintf(h->sched_fifo, sizeof h->sched_fifo, "ok, priority %d", (int)o->rt_priority);
        } else {
            (void)snprintf(h->sched_fifo, sizeof h->sched_fifo, "refused: %s", strerror(errno));
        }
    } else {
        (void)snprintf(h->sched_fifo, sizeof h->sched_fifo, "not asked (--rt-priority 0)");
    }
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
        (void)snprintf(h->mlockall, sizeof h->mlockall, "ok");
    } else {
        (void)snprintf(h->mlockall, sizeof h->mlockall, "refused: %s", strerror(errno));
    }
    if (o->cpu_given) {
        cpu_set_t set;
        CPU_ZERO(&set);
        int rc = EINVAL;
        if (o->cpu < CPU_SETSIZE) {
            CPU_SET((size_t)o->cpu, &set);
            rc = sched_setaffinity(0, sizeof set, &set) == 0 ? 0 : errno;
        }
        if (rc == 0) {
            (void)snprintf(h->cpu_affinity, sizeof h->cpu_affinity, "ok, cpu %d", (int)o->cpu);
        } else {
            (void)snprintf(h->cpu_affinity, sizeof h->cpu_affinity, "refused: %s", strerror(rc));
        }
    } else {
        (void)snprintf(h->cpu_affinity, sizeof h->cpu_affinity, "not asked");
    }
}

static void hardening_line(const hardening_t *h)
{
    (void)fprintf(stderr, P ": realtime: sched_fifo %s; mlockall %s; cpu_affinity %s\n", h->sched_fifo,
                  h->mlockall, h->cpu_affinity);
}

/* eeprom.py's wording of why an image was refused */
static const char *image_error_text(gfw_eeprom_error_t e)
{
    switch (e) {
    case GFW_EEPROM_TRUNCATED: return "truncated image";
    case GFW_EEPROM_BAD_MAGIC: return "bad magic";
    case GFW_EEPROM_BAD_VERSION: return "unsupported format version";
    case GFW_EEPROM_BAD_RECORD_SIZE: return "bad record size";
    case GFW_EEPROM_BAD_SIZE: return "the image's size is not the header's";
    case GFW_EEPROM_BAD_CRC: return "CRC mismatch";
    case GFW_EEPROM_UNREADABLE: return "unreadable";
    case GFW_EEPROM_OK: break;
    default: break;
    }
    return "";
}

/* What the Python store says at boot as STATUSTEXT (params/store.py load); the C build has no
 * MAVLink, so it says it here, on stderr, once. */
static void eeprom_lines(const char *path, const gfw_params_t *p, const gfw_sc_t *s)
{
    char why[256];
    const uint32_t f = p->faults;
    if ((f & GFW_PARAMS_FAULT_EEPROM_MISSING) != 0U) {
        (void)fprintf(stderr, P ": EEPROM %s missing (first boot): defaults\n", path);
    } else if ((f & GFW_PARAMS_FAULT_EEPROM_CORRUPT) != 0U) {
        if (p->image_error == GFW_EEPROM_UNREADABLE) {
            gfw_nv_file_error(&s->nv, why, sizeof why);
            (void)fprintf(stderr, P ": EEPROM %s unreadable (%s): defaults\n", path, why);
        } else {
            (void)fprintf(stderr, P ": EEPROM %s corrupt (%s): booted on defaults\n", path,
                          image_error_text(p->image_error));
        }
    } else if (p->broken_rule >= 0) {
        (void)fprintf(stderr, P ": EEPROM %s: %s\n" P ": EEPROM %s inconsistent: booted on defaults\n", path,
                      gfw_param_rule_message(p->broken_rule), path);
    } else {
        if (p->dropped > 0U) {
            (void)fprintf(stderr, P ": EEPROM %s: %u record(s) dropped (unknown name, wrong type or out of range): "
                          "their defaults\n", path, (unsigned)p->dropped);
        }
        (void)fprintf(stderr, P ": EEPROM %s: %u saved values loaded\n", path, (unsigned)p->loaded);
    }
    if ((f & GFW_PARAMS_FAULT_REPORTED) != 0U) {
        (void)fprintf(stderr, P ": EEPROM %s: PARAMS_FAULT raised (latched until a fault reset)\n", path);
    }
}

/* boot.py boot_config's messages: values the law refused at this period went back to defaults */
static void boot_revert_lines(const gfw_params_t *before, const gfw_params_t *after, double period)
{
    for (uint32_t i = 0U; i < GFW_PARAM_COUNT; i++) {
        if (before->saved[i] && !after->saved[i]) {
            const gfw_param_def_t *d = gfw_param_def(i);
            (void)fprintf(stderr, P ": EEPROM value %s = %.9g refused by the control law at T = %g s: booted on "
                          "its default %.9g (PARAMS_FAULT)\n", d->name, before->value[i], period, after->value[i]);
        }
    }
}

static void timing_json(gfw_sc_t *s, const gfw_sc_timing_t *st, const gfw_app_status_t *a)
{
    const bool rt = opts.mode == GFW_APP_REALTIME;
    (void)fprintf(stderr, P ": timing {\"mode\": \"%s\", \"ticks\": %llu", rt ? "realtime" : "lockstep",
                  (unsigned long long)a->ticks_run);
    if (rt) {
        (void)fprintf(stderr, ", \"lateness_p50_us\": %.1f, \"lateness_p99_us\": %.1f, \"lateness_max_us\": %.1f, "
                      "\"late_limit_us\": %.1f, \"missed_cycles\": %u, \"late_cycles\": %u, \"overruns\": %u, "
                      "\"exec_max_us\": %.1f, \"realtime\": {\"sched_fifo\": ",
                      st->jitter_p50 * 1e6, st->jitter_p99 * 1e6, st->jitter_max * 1e6, s->cfg.late_limit * 1e6,
                      (unsigned)st->missed, (unsigned)st->late, (unsigned)st->overruns, st->exec_max * 1e6);
        gfw_json_string(stderr, hardening.sched_fifo);
        (void)fputs(", \"mlockall\": ", stderr);
        gfw_json_string(stderr, hardening.mlockall);
        (void)fputs(", \"cpu_affinity\": ", stderr);
        gfw_json_string(stderr, hardening.cpu_affinity);
        (void)fputc('}', stderr);
    }
    (void)fprintf(stderr, ", \"watchdog_trips\": %u, \"alarms\": ", (unsigned)a->watchdog_trips);
    gfw_alarm_json(stderr, &alarms, opts.period);
    if (alarms.not_kept > 0U) {
        (void)fprintf(stderr, ", \"alarms_not_kept\": %u", (unsigned)alarms.not_kept);
    }
    (void)fputs("}\n", stderr);
}

static void exit_report(void)
{
    gfw_sc_timing_t st;
    gfw_sc_timing(&bus, &st);
    gfw_app_status_t status;
    gfw_app_status(&app, &status);
    const gfw_app_snapshot_t *snap = gfw_app_snapshot(&app);
    char names[1024];
    (void)gfw_fault_describe(GFW_ALARM_WORD_FAULTS, snap->faults, names, sizeof names);
    (void)fprintf(stderr, P ": %llu ticks, faults 0x%08x (%s), rx %u tx %u own-echo dropped 0 unknown %u rx errors %u "
                  "bus conflicts %u", (unsigned long long)status.ticks_run, (unsigned)snap->faults, names,
                  (unsigned)bus.rx_frames, (unsigned)bus.tx_frames, (unsigned)bus.rx_unknown, (unsigned)bus.rx_errors,
                  (unsigned)bus.rx_conflict);
    if (opts.mode == GFW_APP_REALTIME) {
        (void)fprintf(stderr, ", jitter p50 %.0f us p99 %.0f us max %.0f us, missed %u, overruns %u",
                      st.jitter_p50 * 1e6, st.jitter_p99 * 1e6, st.jitter_max * 1e6, (unsigned)st.missed,
                      (unsigned)st.overruns);
    }
    (void)fputc('\n', stderr);
    gfw_alarm_lines(stderr, P, &alarms, opts.period);
    if (opts.mode == GFW_APP_REALTIME) {
        hardening_line(&hardening);
    }
    timing_json(&bus, &st, &status);
}

static int bad_input(const char *what)
{
    (void)fprintf(stderr, P ": %s\n", what);
    return 2;
}

int main(int argc, char *argv[])
{
    char err[512];
    if (gfw_host_parse(&opts, argc, argv, err, sizeof err) != 0) {
        gfw_host_usage(stderr);
        (void)fprintf(stderr, P ": error: %s\n", err);
        return 2;
    }
    if (opts.help) {
        gfw_host_help(stdout);
        return 0;
    }
    if (opts.version) {
        (void)printf(P " %s\n", GFW_HOST_VERSION);
        return 0;
    }
    char ifname[GFW_SC_IFNAME_MAX];
    switch (gfw_sc_parse_bus(opts.bus, ifname)) {
    case GFW_SC_SPEC_OK: break;
    case GFW_SC_SPEC_EMPTY:
        return bad_input("--bus: empty bus spec ''");
    case GFW_SC_SPEC_NOT_SOCKETCAN:
        (void)snprintf(err, sizeof err, "--bus '%s': the C build opens SocketCAN only (socketcan:IFACE, e.g. "
                       "socketcan:vcan0, socketcan:can0)", opts.bus);
        return bad_input(err);
    case GFW_SC_SPEC_NO_CHANNEL:
        (void)snprintf(err, sizeof err, "--bus '%s': expected socketcan:IFACE (e.g. socketcan:vcan0)", opts.bus);
        return bad_input(err);
    case GFW_SC_SPEC_OPTIONS:
        (void)snprintf(err, sizeof err, "--bus '%s': the C build takes no bus options (a SocketCAN interface's "
                       "bitrate is set with ip link)", opts.bus);
        return bad_input(err);
    case GFW_SC_SPEC_NAME:
    default:
        (void)snprintf(err, sizeof err, "--bus '%s': not an interface name (at most %u characters, no '/' or ':')",
                       opts.bus, (unsigned)(GFW_SC_IFNAME_MAX - 1U));
        return bad_input(err);
    }
    if (opts.mode == GFW_APP_REALTIME) {
        harden(&opts, &hardening);   /* before anything else (kernel/realtime.py) */
        hardening_line(&hardening);
        (void)fflush(stderr);
    }
    const gfw_sc_cfg_t sc_cfg = {
        .mode = opts.mode, .period = opts.period, .speedup = opts.speedup,
        .late_limit = opts.late_limit_given ? opts.late_limit : 0.5 * opts.period,
    };
    if (gfw_sc_init(&bus, &sc_cfg, opts.eeprom) != GFW_OK) {
        (void)snprintf(err, sizeof err, "--eeprom '%s': not a usable file name (empty, or longer than %u bytes)",
                       opts.eeprom != NULL ? opts.eeprom : "", (unsigned)(GFW_NV_PATH_MAX - 5U));
        return bad_input(err);
    }
    gfw_sc_hal(&bus, &hal);
    if (opts.eeprom != NULL) {   /* ParamStore.boot without a defaults file: the defaults, then the image */
        (void)gfw_app_load_params(&params, &hal, image, (uint32_t)sizeof image);
        eeprom_lines(opts.eeprom, &params, &bus);
    } else {                     /* no EEPROM (governor-fw run without --eeprom): the table's defaults */
        (void)gfw_params_defaults(&params);
    }
    const gfw_app_cfg_t cfg = {
        .period = opts.period, .mode = opts.mode, .plant_timeout = opts.plant_timeout,
        .heartbeat_period = GFW_HOST_HEARTBEAT_PERIOD, .watchdog_timeout = opts.watchdog,
        .boot_wait = opts.boot_wait,
    };
    /* app.py _sync_ahead: lockstep as fast as the plant answers (no hold point here: no MAVLink) */
    const bool sync_ahead = opts.mode == GFW_APP_LOCKSTEP && opts.speedup == 0.0;
    gfw_app_error_t refused;
    if (gfw_app_init(&app, &cfg, &hal, &params, &refused) != GFW_OK) {
        char text[256];
        gfw_app_error_text(&refused, text, (uint32_t)sizeof text);
        (void)snprintf(err, sizeof err, "%s: the firmware refuses to boot: %s", opts.eeprom != NULL ? opts.eeprom
                       : "the table defaults", text);
        return bad_input(err);
    }
    boot_revert_lines(&params, &app.params, opts.period);
    const int open_rc = gfw_sc_open(&bus, ifname, err, sizeof err);
    if (open_rc != 0) {
        (void)fprintf(stderr, P ": --bus '%s': %s\n", opts.bus, err);
        return 2;
    }
    gfw_sc_attach(&bus, &app);
    const int sig_rc = gfw_sc_install_signals();
    if (sig_rc != 0) {
        gfw_sc_close(&bus);
        (void)fprintf(stderr, P ": cannot install the SIGINT / SIGTERM handlers: %s\n", strerror(sig_rc));
        return 2;
    }
    gfw_app_boot(&app);
    gfw_app_status_t status;
    gfw_app_status(&app, &status);
    if (status.peer_heard_at_boot == 0) {
        (void)fprintf(stderr, P ": no I/O node heartbeat within --boot-wait %g s; starting anyway\n", opts.boot_wait);
    }
    gfw_alarm_start(&alarms, hal.wall_now(hal.ctx));
    /* the super-loop (app.py Firmware.run; SYNC ahead as _sync_ahead decides) */
    const int64_t limit = opts.ticks_given ? opts.ticks : -1;
    int64_t last_k = -1;
    for (uint64_t ran = 0U; limit < 0 || (int64_t)ran < limit; ran = status.ticks_run) {
        const int64_t k = hal.tick_wait(hal.ctx);
        if (k < 0 || (limit >= 0 && k >= limit)) {
            break;
        }
        const int64_t next = sync_ahead && (limit < 0 || k + 1 < limit) ? k + 1 : -1;
        gfw_app_cycle(&app, k, next);
        const gfw_app_snapshot_t *snap = gfw_app_snapshot(&app);
        if (snap->k != last_k) {   /* the control task ran (not cut short by a stop in the window) */
            last_k = snap->k;
            const double now = hal.wall_now(hal.ctx);
            gfw_alarm_update(&alarms, snap->k, GFW_ALARM_WORD_FAULTS, snap->faults, now);
            gfw_alarm_update(&alarms, snap->k, GFW_ALARM_WORD_LAW, snap->law_faults, now);
        }
        gfw_app_status(&app, &status);
        if (bus.stopping) {
            break;
        }
    }
    gfw_app_shutdown(&app);
    gfw_sc_close(&bus);
    exit_report();
    return 0;
}
