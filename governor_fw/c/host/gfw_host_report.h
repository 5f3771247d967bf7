/* gfw_host_report.h -- what `governor-fw-c` tells at exit, in `governor-fw run`'s words
 * (governor_fw/run_cli.py): the names of the fault bits (hal/faults.py NAMES, the law's
 * control/codes.py FAULT_NAMES lower-cased), the alarm log (kernel/alarms.py AlarmLog: every
 * change of the fault word and of the law's fault bits with its tick and wall time, in a fixed
 * array; later changes only counted) and the JSON writer of the timing record the bench reads
 * (hil/bench/timing.py). Host code: the exit report, never in a tick.
 */
#ifndef GFW_HOST_REPORT_H
#define GFW_HOST_REPORT_H

#include <stddef.h>
#include <stdio.h>

#include "gfw_types.h"

#define GFW_ALARM_DEPTH 4096U   /* alarms.py ALARM_DEPTH */
#define GFW_ALARM_WORD_FAULTS 0U
#define GFW_ALARM_WORD_LAW 1U

/* "a|b|c": the names of the bits set in mask, in bit order ("" when none); word: GFW_ALARM_WORD_*.
 * At most n - 1 characters and a NUL; returns the length it needed. */
size_t gfw_fault_describe(uint32_t word, uint32_t mask, char *buf, size_t n);

/* The name of one bit of a word ("" for a bit without one). */
const char *gfw_fault_bit_name(uint32_t word, uint32_t bit);

typedef struct {
    int64_t k;
    double wall;       /* s since gfw_alarm_start */
    uint32_t word;     /* GFW_ALARM_WORD_* */
    uint32_t raised;
    uint32_t cleared;
} gfw_alarm_t;

typedef struct {
    gfw_alarm_t entry[GFW_ALARM_DEPTH];
    uint32_t n;
    uint32_t not_kept;
    uint32_t prev[2];
    double wall0;
} gfw_alarm_log_t;

/* Empty log, wall time origin wall0 (the PIT's tick 0). */
void gfw_alarm_start(gfw_alarm_log_t *log, double wall0);

/* The value of word at tick k, wall time now: a change is one entry (AlarmLog.update). */
void gfw_alarm_update(gfw_alarm_log_t *log, int64_t k, uint32_t word, uint32_t value, double now);

/* A JSON string literal of text (quotes, backslashes and control characters escaped). */
void gfw_json_string(FILE *out, const char *text);

/* The alarm list of the timing record: [{"k": .., "t": .., "wall_s": .., "word": "faults",
 * "raised": "..", "cleared": ".."}, ...] (run_cli.py alarm_list; t = k T rounded to 1 us). */
void gfw_alarm_json(FILE *out, const gfw_alarm_log_t *log, double period);

/* One "PREFIX: alarm WORD raised A; cleared B at t = T s (wall W s)" line per entry (run_cli.py). */
void gfw_alarm_lines(FILE *out, const char *prefix, const gfw_alarm_log_t *log, double period);

#endif /* GFW_HOST_REPORT_H */
