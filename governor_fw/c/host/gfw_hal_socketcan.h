/* gfw_hal_socketcan.h -- the Linux SocketCAN host build's HAL (gfw_hal.h) for `governor-fw-c`:
 * one process on a kernel CAN bus like `governor-fw run` in its polled receive mode.
 *
 *   gfw_hal.h member      here (Python counterpart)
 *   can_send / can_flush  a raw CAN socket bound to the interface, non-blocking writes; a frame the
 *                         socket refuses (ENOBUFS, EAGAIN, ENETDOWN) stays queued and counts a
 *                         transmit error (hal/can_controller.py transmit / flush). The queue holds
 *                         one entry per identifier, like the Python's TxMailbox objects: a frame
 *                         whose identifier still waits replaces that entry's payload in place (the
 *                         newest value goes out), a new identifier beyond GFW_SC_TX_DEPTH is an
 *                         overflow (dropped, counted).
 *   counters              receive: error frames and failed reads (rx_errors), extended / remote
 *                         frames and identifiers the application does not take (rx_unknown),
 *                         frames with one of this node's own identifiers (codec.py FW_TX_IDS:
 *                         SocketCAN never hands a socket its own frames back, so each is another
 *                         sender's: rx_conflict); transmit errors + overflows; the PIT's overruns +
 *                         missed ticks (kernel/pit.py)
 *   wall_now              clock_gettime(CLOCK_MONOTONIC) (the Python's time.perf_counter)
 *   wait_wake / wake      the receive "ISR" runs in the wait: ppoll on the socket, each frame
 *                         read handed to gfw_app_rx (the Python's ReceiveMode.POLLED, in both
 *                         modes); wake sets a flag the wait returns on
 *   critical_enter/exit   nothing: one thread, the ISR runs only inside the waits
 *   tick_wait / cycle_done  the PIT: lockstep, tick k+1 as soon as cycle k is done, paced at
 *                         t0 + k T / speedup with clock_nanosleep(TIMER_ABSTIME) when a speed-up
 *                         is set; realtime, clock_nanosleep(TIMER_ABSTIME) to t0 + k T, a tick whose
 *                         deadline passed by a whole period skipped (missed), a cycle longer than
 *                         T an overrun, wake-up lateness and execution time kept in rings for the
 *                         exit report; after a realtime sleep the frames that came meanwhile are
 *                         taken at once (the Python's receive thread took them as they came)
 *   di_read / do_write    no local DI (they come with TPDO3), the DO word only recorded
 *   watchdog timer        none (watchdog_timer_start false): a single-threaded process cannot
 *                         preempt its own hung task, and a timerfd polled with the socket would
 *                         only be read between the supervised sections (with a timer the watchdog
 *                         counts supervised time in the timer's wake-ups alone, so it could never
 *                         trip); without one it measures each section's wall-clock gap at its kick,
 *                         as kernel/watchdog.py does without its thread. A hung process is the I/O
 *                         node's to catch (its silent-firmware safe reaction). watchdog_kick:
 *                         nothing (no hardware watchdog)
 *   nv_read / nv_write    the EEPROM file (gfw_nv_file.h)
 *
 * SIGINT / SIGTERM (gfw_sc_install_signals): the handler only sets a flag; the signals are
 * blocked except inside ppoll, so one that comes is seen at the next wait (within a period), and
 * the waits then call gfw_app_stop. Host code (POSIX, Linux): not a room of the firmware.
 */
#ifndef GFW_HAL_SOCKETCAN_H
#define GFW_HAL_SOCKETCAN_H

#include <stddef.h>

#include "gfw_app.h"
#include "gfw_hal.h"
#include "gfw_nv_file.h"
#include "gfw_types.h"

#define GFW_SC_TX_DEPTH 16U            /* transmit queue entries (settings.py tx_depth) */
#define GFW_SC_STATS_DEPTH 65536U      /* lateness / execution-time samples kept (pit.py STATS_DEPTH) */
#define GFW_SC_IFNAME_MAX 16U          /* IFNAMSIZ, with the NUL */
#define GFW_SC_RX_DRAIN_MAX 1024U      /* frames one drain takes at most (a flood cannot stall the loop) */

/* The bus spec of the C build: "socketcan:IFACE" (governor_fw/hal/busspec.py spells every bus
 * INTERFACE:CHANNEL[,key=value...]; this build opens SocketCAN only, without options). */
typedef enum {
    GFW_SC_SPEC_OK = 0,
    GFW_SC_SPEC_EMPTY,           /* "" */
    GFW_SC_SPEC_NOT_SOCKETCAN,   /* another interface (udp_multicast, virtual, pcan, ...) */
    GFW_SC_SPEC_NO_CHANNEL,      /* "socketcan" / "socketcan:" */
    GFW_SC_SPEC_OPTIONS,         /* ",key=value" options (bitrate is the interface's: ip link) */
    GFW_SC_SPEC_NAME             /* an interface name longer than 15 characters or with '/' */
} gfw_sc_spec_error_t;

/* Parse `spec` into ifname (GFW_SC_IFNAME_MAX bytes). */
gfw_sc_spec_error_t gfw_sc_parse_bus(const char *spec, char ifname[GFW_SC_IFNAME_MAX]);

/* What the command line sets. */
typedef struct {
    int32_t mode;          /* GFW_APP_LOCKSTEP / GFW_APP_REALTIME */
    double period;         /* T, s */
    double speedup;        /* lockstep pace, x real time; 0 = as fast as the plant answers */
    double late_limit;     /* realtime: a wake-up later than this (s) is a late cycle */
} gfw_sc_cfg_t;

typedef struct {
    /* configuration */
    gfw_sc_cfg_t cfg;
    char ifname[GFW_SC_IFNAME_MAX];
    /* the socket and the application its receive ISR feeds */
    int fd;
    gfw_app_t *app;
    bool woken;                          /* wake() since the last wait_wake returned */
    bool stopping;                       /* a signal asked the run to end (gfw_app_stop called) */
    /* transmit queue (a ring of frames, one per identifier) */
    gfw_can_frame_t txq[GFW_SC_TX_DEPTH];
    uint32_t tx_head;
    uint32_t tx_count;
    /* counters (cumulative, modulo 2^32) */
    uint32_t rx_frames;                  /* frames handed to the application */
    uint32_t rx_unknown;
    uint32_t rx_errors;                  /* failed reads */
    uint32_t rx_error_frames;            /* CAN error frames */
    uint32_t rx_conflict;
    uint32_t tx_frames;
    uint32_t tx_errors;
    uint32_t tx_overflow;
    int last_rx_errno;
    int last_tx_errno;
    uint32_t last_unknown_id;
    uint32_t last_conflict_id;
    uint8_t do_bits;                     /* the last DO word written */
    /* the PIT */
    bool started;
    double t0;                           /* wall s of tick 0 */
    int64_t next;                        /* tick that fires next */
    double fire_wall;                    /* wall s at which the current tick fired */
    uint32_t missed;                     /* ticks skipped (realtime) */
    uint32_t overruns;                   /* cycles longer than T (realtime) */
    uint32_t late;                       /* wake-ups later than late_limit */
    uint64_t cycles;                     /* cycle_done calls */
    double max_jitter;
    double max_exec;
    uint32_t slot;
    double jitter[GFW_SC_STATS_DEPTH];   /* wake-up lateness, s */
    double exec[GFW_SC_STATS_DEPTH];     /* fire to cycle_done, s */
    /* the EEPROM file */
    gfw_nv_file_t nv;
    bool has_nv;
} gfw_sc_t;

/* Configure (no socket yet); eeprom may be NULL (then nv_read says "missing" and nv_write fails).
 * GFW_OK; GFW_E_NULL; GFW_E_RANGE for an EEPROM path gfw_nv_file_init refuses. */
gfw_status_t gfw_sc_init(gfw_sc_t *sc, const gfw_sc_cfg_t *cfg, const char *eeprom);

/* Fill *hal with this HAL's members, ctx = sc. */
void gfw_sc_hal(gfw_sc_t *sc, gfw_hal_t *hal);

/* The application the receive ISR feeds (set after gfw_app_init, before gfw_app_boot). */
void gfw_sc_attach(gfw_sc_t *sc, gfw_app_t *app);

/* Open the raw CAN socket on ifname: kernel receive filters for what the firmware consumes and
 * its own transmit identifiers (codec.py FW_RX_FILTERS: standard frames only), error frames on,
 * non-blocking. 0, or the errno of the step that failed with a one-line reason and what to do in
 * why[0 .. n-1] (busspec.py open_error_hint's wording). */
int gfw_sc_open(gfw_sc_t *sc, const char *ifname, char *why, size_t n);

/* Close the socket (idempotent). */
void gfw_sc_close(gfw_sc_t *sc);

/* SIGINT and SIGTERM end the run (module doc): install the handlers and block both outside the
 * waits. 0 or errno. Once, before boot. */
int gfw_sc_install_signals(void);

/* The exit report's figures (pit.py TimingStats.summary): lateness / execution time in s. */
typedef struct {
    uint64_t ticks;
    uint32_t missed;
    uint32_t late;
    uint32_t overruns;
    double jitter_max;
    double exec_max;
    bool have_percentiles;
    double jitter_p50;
    double jitter_p99;
    double exec_p50;
    double exec_p99;
} gfw_sc_timing_t;

/* Percentiles by numpy's default (linear) rule, over the kept samples (sorted in place: call
 * once, after the loop). */
void gfw_sc_timing(gfw_sc_t *sc, gfw_sc_timing_t *out);

#endif /* GFW_HAL_SOCKETCAN_H */
