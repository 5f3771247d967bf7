/* gfw_host_opts.c -- the command line of `governor-fw-c` (gfw_host_opts.h). */
#include "gfw_host_opts.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "gfw_app.h"

/* options of `governor-fw run` that the C build does not have, and why */
static const char *const NOT_HERE[][2] = {
    {"--params", "the C build boots from the EEPROM image only (--eeprom; `governor-fw params import FILE.parm "
                 "--eeprom FILE` writes one)"},
    {"--defaults", "the C build boots from the EEPROM image only (--eeprom; `governor-fw params import FILE.parm "
                   "--eeprom FILE` writes one)"},
    {"--trace", "the C build writes no firmware trace (the plant node records the bus: hil-plant node --log)"},
    {"--log", "the C build keeps no bus log (the plant node records the bus: hil-plant node --log)"},
    {"--mavlink", "the C build has no MAVLink link"},
    {"--tlog", "the C build has no MAVLink link"},
    {"--mavlink-key", "the C build has no MAVLink link"},
    {"--lockstep-hold", "the C build has no MAVLink link to release a hold"},
    {"--time-epoch", "the C build writes no recording to time-stamp"},
    {"--rx-thread", "the C build receives in its input waits, in one thread"},
    {"--rx-spin", "the C build receives in its input waits, in one thread"},
};

typedef enum { POSITIVE, NONNEG } number_kind_t;

static int refuse(char *err, size_t n, const char *fmt, const char *a, const char *b)
{
    (void)snprintf(err, n, fmt, a, b);
    return 2;
}

/* a finite number (strtod, the whole text) of the kind; false when not */
static bool number(const char *text, number_kind_t kind, double *out)
{
    char *end = NULL;
    errno = 0;
    const double v = strtod(text, &end);
    if (end == text || *end != '\0' || !isfinite(v)) {
        return false;
    }
    if (kind == POSITIVE ? !(v > 0.0) : !(v >= 0.0)) {
        return false;
    }
    *out = v;
    return true;
}

/* a whole number in [lo, hi] (the whole text) */
static bool whole(const char *text, long long lo, long long hi, long long *out)
{
    char *end = NULL;
    errno = 0;
    const long long v = strtoll(text, &end, 10);
    if (end == text || *end != '\0' || errno != 0 || v < lo || v > hi) {
        return false;
    }
    *out = v;
    return true;
}

int gfw_host_parse(gfw_host_opts_t *o, int argc, char *const argv[], char *err, size_t n)
{
    memset(o, 0, sizeof *o);
    o->bus = "socketcan:vcan0";
    o->mode = GFW_APP_LOCKSTEP;
    o->period = 0.02;
    o->plant_timeout = GFW_HOST_PLANT_TIMEOUT;
    o->boot_wait = GFW_HOST_BOOT_WAIT;
    o->watchdog = GFW_HOST_WATCHDOG;
    bool duration_given = false;
    double duration = 0.0;
    bool rt_given = false;
    err[0] = '\0';
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        if (strcmp(arg, "-h") == 0 || strcmp(arg, "--help") == 0) {
            o->help = true;
            return 0;
        }
        if (strcmp(arg, "--version") == 0) {
            o->version = true;
            return 0;
        }
        char name[64];
        const char *value = NULL;
        const char *eq = strchr(arg, '=');
        const size_t len = eq != NULL ? (size_t)(eq - arg) : strlen(arg);
        if (strncmp(arg, "--", 2) != 0 || len >= sizeof name) {
            return refuse(err, n, "unrecognized arguments: %s%s", arg, "");
        }
        memcpy(name, arg, len);
        name[len] = '\0';
        for (size_t j = 0U; j < sizeof NOT_HERE / sizeof NOT_HERE[0]; j++) {
            if (strcmp(name, NOT_HERE[j][0]) == 0) {
                return refuse(err, n, "argument %s: not in the C build: %s", name, NOT_HERE[j][1]);
            }
        }
        static const char *const TAKES_VALUE[] = {"--bus", "--eeprom", "--mode", "--speedup", "--period", "--ticks",
                                                  "--duration", "--plant-timeout", "--boot-wait", "--watchdog",
                                                  "--rt-priority", "--cpu", "--late-limit"};
        bool known = false;
        for (size_t j = 0U; j < sizeof TAKES_VALUE / sizeof TAKES_VALUE[0]; j++) {
            known = known || strcmp(name, TAKES_VALUE[j]) == 0;
        }
        if (!known) {
            return refuse(err, n, "unrecognized arguments: %s%s", arg, "");
        }
        if (eq != NULL) {
            value = eq + 1;
        } else if (i + 1 < argc && (strncmp(argv[i + 1], "--", 2) != 0 || argv[i + 1][2] == '\0')) {
            value = argv[++i];
        } else {
            return refuse(err, n, "argument %s: expected one argument%s", name, "");
        }
        double d = 0.0;
        long long w = 0;
        if (strcmp(name, "--bus") == 0) {
            o->bus = value;
        } else if (strcmp(name, "--eeprom") == 0) {
            o->eeprom = value;
        } else if (strcmp(name, "--mode") == 0) {
            if (strcmp(value, "lockstep") == 0) {
                o->mode = GFW_APP_LOCKSTEP;
            } else if (strcmp(value, "realtime") == 0) {
                o->mode = GFW_APP_REALTIME;
            } else {
                return refuse(err, n, "argument --mode: invalid choice: '%s' (choose from 'lockstep', "
                              "'realtime')%s", value, "");
            }
        } else if (strcmp(name, "--ticks") == 0) {
            if (duration_given) {
                return refuse(err, n, "argument --ticks: not allowed with argument --duration%s%s", "", "");
            }
            if (!whole(value, 0, INT64_MAX, &w)) {
                return refuse(err, n, "argument --ticks: must be a whole number >= 0, got '%s'%s", value, "");
            }
            o->ticks_given = true;
            o->ticks = (int64_t)w;
        } else if (strcmp(name, "--rt-priority") == 0 || strcmp(name, "--cpu") == 0) {
            const bool prio = strcmp(name, "--rt-priority") == 0;
            if (!whole(value, prio ? INT32_MIN : 0, INT32_MAX, &w)) {
                return refuse(err, n, prio ? "argument %s: invalid int value: '%s'"
                                           : "argument %s: must be a CPU number >= 0, got '%s'", name, value);
            }
            if (prio) {
                o->rt_priority = (int32_t)w;
                rt_given = rt_given || w != 0;
            } else {
                o->cpu_given = true;
                o->cpu = (int32_t)w;
                rt_given = true;
            }
        } else {
            const bool nonneg = strcmp(name, "--speedup") == 0 || strcmp(name, "--duration") == 0 ||
                                strcmp(name, "--boot-wait") == 0;
            if (!number(value, nonneg ? NONNEG : POSITIVE, &d)) {
                return refuse(err, n, nonneg ? "argument %s: must be a finite number >= 0, got '%s'"
                                             : "argument %s: must be a finite number > 0, got '%s'", name, value);
            }
            if (strcmp(name, "--speedup") == 0) {
                o->speedup = d;
            } else if (strcmp(name, "--period") == 0) {
                o->period = d;
            } else if (strcmp(name, "--duration") == 0) {
                if (o->ticks_given) {
                    return refuse(err, n, "argument --duration: not allowed with argument --ticks%s%s", "", "");
                }
                duration_given = true;
                duration = d;
            } else if (strcmp(name, "--plant-timeout") == 0) {
                o->plant_timeout = d;
            } else if (strcmp(name, "--boot-wait") == 0) {
                o->boot_wait = d;
            } else if (strcmp(name, "--watchdog") == 0) {
                o->watchdog = d;
            } else {
                o->late_limit_given = true;
                o->late_limit = d;
            }
        }
    }
    if (duration_given) {
        const double t = nearbyint(duration / o->period);   /* Python's round(): half to even */
        if (!(t < 9.2e18)) {
            return refuse(err, n, "argument --duration: %s s is too many ticks of the period%s",
                          "the duration", "");
        }
        o->ticks_given = true;
        o->ticks = (int64_t)t;
    }
    if (rt_given && o->mode != GFW_APP_REALTIME) {
        return refuse(err, n, "--rt-priority / --cpu: realtime only (lockstep keeps no wall-clock period)%s%s",
                      "", "");
    }
    return 0;
}

void gfw_host_usage(FILE *out)
{
    (void)fputs("usage: " GFW_HOST_PROG " [--bus socketcan:IFACE] [--eeprom FILE] [--mode lockstep|realtime]\n"
                "                     [--speedup N] [--period S] [--ticks N | --duration S] [--plant-timeout S]\n"
                "                     [--boot-wait S] [--watchdog S] [--rt-priority N] [--cpu N] [--late-limit S]\n",
                out);
}

void gfw_host_help(FILE *out)
{
    gfw_host_usage(out);
    (void)fputs(
        "\nThe governor firmware in C (governor_fw/c/: the application gfw_app over the HAL gfw_hal.h) as a\n"
        "process on a Linux SocketCAN bus, like `governor-fw run`: the same frames, the same super-loop.\n"
        "Lockstep (default): one tick per complete input set of the I/O node; realtime: one tick per\n"
        "period T of wall time.\n\n"
        "options:\n"
        "  -h, --help            show this help and exit\n"
        "  --version             print the version and exit\n"
        "  --bus socketcan:IFACE the CAN interface (default socketcan:vcan0)\n"
        "  --eeprom FILE         EEPROM image file (the parameters; default: none, the table's defaults)\n"
        "  --mode MODE           lockstep | realtime (default lockstep)\n"
        "  --speedup N           lockstep pacing relative to real time (0 = as fast as the plant answers)\n"
        "  --period S            control period T, s (default 0.02)\n"
        "  --ticks N             number of ticks to run (default: until SIGTERM / SIGINT)\n"
        "  --duration S          simulated duration, s (instead of --ticks)\n"
        "  --plant-timeout S     lockstep: wall s without any frame from the I/O node before PLANT_LOST\n"
        "                        (default 5; realtime uses the parameter PEER_HB_MS)\n"
        "  --boot-wait S         wall s to wait at boot for the I/O node's heartbeat before SYNC(0) (default 60;\n"
        "                        0 = start at once)\n"
        "  --watchdog S          control task / super-loop watchdog timeout, wall s (default 0.5)\n"
        "  --rt-priority N       realtime: SCHED_FIFO at priority N (0 = the normal scheduler); with it, and\n"
        "                        always in realtime, mlockall; a step the system refuses is reported\n"
        "  --cpu N               realtime: pin the process to CPU N\n"
        "  --late-limit S        realtime: a wake-up later than S wall s is a late cycle (default T/2)\n\n"
        "exit status: 0 the run ended (its ticks ran, or SIGTERM / SIGINT); 2 bad input (option, bus,\n"
        "parameters), nothing run\n",
        out);
}
