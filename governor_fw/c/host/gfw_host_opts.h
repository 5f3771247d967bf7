/* gfw_host_opts.h -- the command line of `governor-fw-c`, the C firmware on a SocketCAN bus: the
 * options of `governor-fw run` (governor_fw/run_cli.py build_parser, settings.py build_settings)
 * that the C build has, with the same names, defaults and checks, and argparse's wording for a
 * refusal ("governor-fw-c: error: argument --period: must be ...", exit status 2).
 *
 *   --bus socketcan:IFACE      default socketcan:vcan0 (the C build opens SocketCAN only)
 *   --eeprom FILE              the EEPROM image (default: none, the table's defaults)
 *   --mode lockstep|realtime   default lockstep
 *   --speedup N                lockstep pace, x real time (0 = as fast as the plant answers)
 *   --period S                 control period T (0.02)
 *   --ticks N | --duration S   ticks to run (default: until SIGTERM / SIGINT)
 *   --plant-timeout S          lockstep: wall s of silence before PLANT_LOST (5)
 *   --boot-wait S              wall s to wait for the I/O node's heartbeat at boot (60)
 *   --watchdog S               control task / background watchdog timeout, wall s (0.5)
 *   --rt-priority N, --cpu N, --late-limit S   realtime hardening (kernel/realtime.py)
 *
 * `--opt VALUE` and `--opt=VALUE`; options of `governor-fw run` the C build does not have
 * (--trace, --mavlink, --params ...) are refused naming why. Host code.
 */
#ifndef GFW_HOST_OPTS_H
#define GFW_HOST_OPTS_H

#include <stddef.h>
#include <stdio.h>

#include "gfw_types.h"

#define GFW_HOST_PROG "governor-fw-c"
#define GFW_HOST_BOOT_WAIT 60.0          /* s, run_cli.py BOOT_WAIT */
#define GFW_HOST_PLANT_TIMEOUT 5.0       /* s, settings.py LOCKSTEP_PLANT_TIMEOUT */
#define GFW_HOST_WATCHDOG 0.5            /* s, settings.py watchdog_timeout */
#define GFW_HOST_HEARTBEAT_PERIOD 0.1    /* s simulated, settings.py heartbeat_period */

typedef struct {
    const char *bus;          /* the --bus text */
    const char *eeprom;       /* NULL: no EEPROM */
    int32_t mode;             /* GFW_APP_LOCKSTEP / GFW_APP_REALTIME */
    double speedup;
    double period;
    bool ticks_given;
    int64_t ticks;            /* from --ticks, or round(--duration / --period) */
    double plant_timeout;
    double boot_wait;
    double watchdog;
    int32_t rt_priority;
    bool cpu_given;
    int32_t cpu;
    bool late_limit_given;
    double late_limit;
    bool help;
    bool version;
} gfw_host_opts_t;

/* Parse argv[1 .. argc-1] into *o. 0, or 2 with argparse's kind of message (without the
 * "governor-fw-c: error: " prefix) in err[0 .. n-1]. */
int gfw_host_parse(gfw_host_opts_t *o, int argc, char *const argv[], char *err, size_t n);

/* The usage line(s), and the full help (--help). */
void gfw_host_usage(FILE *out);
void gfw_host_help(FILE *out);

#endif /* GFW_HOST_OPTS_H */
