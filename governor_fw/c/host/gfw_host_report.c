/* gfw_host_report.c -- the exit report's names, alarm log and JSON (gfw_host_report.h). */
#include "gfw_host_report.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "gfw_codes.h"
#include "gfw_faults.h"

typedef struct {
    uint32_t bit;
    const char *name;
} bit_name_t;

/* hal/faults.py NAMES (tests/test_c_host.py compares both tables with the Python's) */
static const bit_name_t IO_NAMES[] = {
    {GFW_F_INPUT_MISSING, "input_missing"}, {GFW_F_INPUT_LATE, "input_late"},
    {GFW_F_INPUT_DUPLICATE, "input_duplicate"}, {GFW_F_INPUT_STALE, "input_stale"},
    {GFW_F_FRAME_LENGTH, "frame_length"}, {GFW_F_FRAME_UNKNOWN_ID, "frame_unknown_id"},
    {GFW_F_AI_OVERRANGE, "ai_overrange"}, {GFW_F_AI_OPEN_CIRCUIT, "ai_open_circuit"},
    {GFW_F_AI_WARNING, "ai_warning"}, {GFW_F_GATE_FB_FAIL, "gate_fb_fail"},
    {GFW_F_BLADE_FB_FAIL, "blade_fb_fail"}, {GFW_F_POWER_MEAS_FAIL, "power_meas_fail"},
    {GFW_F_HEAD_MEAS_FAIL, "head_meas_fail"}, {GFW_F_UNIT_FREQ_FAIL, "unit_freq_fail"},
    {GFW_F_GRID_FREQ_FAIL, "grid_freq_fail"}, {GFW_F_PLANT_LOST, "plant_lost"}, {GFW_F_WATCHDOG, "watchdog"},
    {GFW_F_OVERRUN, "overrun"}, {GFW_F_CAN_RX_ERROR, "can_rx_error"}, {GFW_F_CAN_TX_ERROR, "can_tx_error"},
    {GFW_F_HEARTBEAT_LOST, "heartbeat_lost"}, {GFW_F_PARAMS_FAULT, "params_fault"},
    {GFW_F_SETPOINT_RANGE, "setpoint_range"}, {GFW_F_ESD_LATCHED, "esd_latched"},
    {GFW_F_BUS_CONFLICT, "bus_conflict"},
};
/* control/codes.py FAULT_NAMES, lower-cased as run_cli.py LAW_FAULT_NAMES */
static const bit_name_t LAW_NAMES[] = {
    {GFW_FAULT_SPEED_SIGNAL, "speed_signal"}, {GFW_FAULT_GRID_FREQ, "grid_freq"},
    {GFW_FAULT_GATE_FEEDBACK, "gate_feedback"}, {GFW_FAULT_BLADE_FEEDBACK, "blade_feedback"},
    {GFW_FAULT_POWER_SIGNAL, "power_signal"}, {GFW_FAULT_HEAD_SIGNAL, "head_signal"},
    {GFW_FAULT_SETPOINT, "setpoint"}, {GFW_FAULT_NAN_INPUT, "nan_input"}, {GFW_FAULT_KERNEL, "kernel"},
    {GFW_FAULT_START_FAILURE, "start_failure"}, {GFW_FAULT_OVERSPEED, "overspeed"}, {GFW_FAULT_IO, "io"},
    {GFW_FAULT_SPEED_LOST, "speed_lost"},
};

static const bit_name_t *table(uint32_t word, size_t *n)
{
    if (word == GFW_ALARM_WORD_LAW) {
        *n = sizeof LAW_NAMES / sizeof LAW_NAMES[0];
        return LAW_NAMES;
    }
    *n = sizeof IO_NAMES / sizeof IO_NAMES[0];
    return IO_NAMES;
}

const char *gfw_fault_bit_name(uint32_t word, uint32_t bit)
{
    size_t n;
    const bit_name_t *t = table(word, &n);
    for (size_t i = 0U; i < n; i++) {
        if (t[i].bit == bit) {
            return t[i].name;
        }
    }
    return "";
}

size_t gfw_fault_describe(uint32_t word, uint32_t mask, char *buf, size_t n)
{
    size_t count;
    const bit_name_t *t = table(word, &count);
    size_t len = 0U;
    bool fits = buf != NULL && n > 0U;
    if (fits) {
        buf[0] = '\0';
    }
    for (size_t i = 0U; i < count; i++) {
        if ((mask & t[i].bit) == 0U) {
            continue;
        }
        const size_t sep = len > 0U ? 1U : 0U;
        const size_t nl = strlen(t[i].name);
        fits = fits && len + sep + nl < n;
        if (fits) {
            buf[len] = '|';
            memcpy(&buf[len + sep], t[i].name, nl + 1U);
        }
        len += sep + nl;
    }
    return len;
}

void gfw_alarm_start(gfw_alarm_log_t *log, double wall0)
{
    memset(log, 0, sizeof *log);
    log->wall0 = wall0;
}

void gfw_alarm_update(gfw_alarm_log_t *log, int64_t k, uint32_t word, uint32_t value, double now)
{
    if (word > GFW_ALARM_WORD_LAW) {
        return;
    }
    const uint32_t prev = log->prev[word];
    if (value == prev) {
        return;
    }
    log->prev[word] = value;
    if (log->n >= GFW_ALARM_DEPTH) {
        log->not_kept++;
        return;
    }
    gfw_alarm_t *e = &log->entry[log->n];
    e->k = k;
    e->wall = now - log->wall0;
    e->word = word;
    e->raised = value & ~prev;
    e->cleared = prev & ~value;
    log->n++;
}

void gfw_json_string(FILE *out, const char *text)
{
    (void)fputc('"', out);
    for (const char *p = text; *p != '\0'; p++) {
        const unsigned char c = (unsigned char)*p;
        if (c == '"' || c == '\\') {
            (void)fprintf(out, "\\%c", c);
        } else if (c < 0x20U) {
            (void)fprintf(out, "\\u%04x", c);
        } else {
            (void)fputc(c, out);
        }
    }
    (void)fputc('"', out);
}

/* the shortest %g text that reads back to v (Python's repr of a float, give or take the form) */
static void json_number(FILE *out, double v)
{
    char text[40];
    for (int digits = 1; digits <= 17; digits++) {
        (void)snprintf(text, sizeof text, "%.*g", digits, v);
        if (strtod(text, NULL) == v) {
            break;
        }
    }
    (void)fputs(text, out);
}

static double round_to(double v, double scale)
{
    return nearbyint(v * scale) / scale;   /* Python's round(): half to even */
}

static const char *word_name(uint32_t word)
{
    return word == GFW_ALARM_WORD_LAW ? "law_faults" : "faults";
}

void gfw_alarm_json(FILE *out, const gfw_alarm_log_t *log, double period)
{
    char names[1024];
    (void)fputc('[', out);
    for (uint32_t i = 0U; i < log->n; i++) {
        const gfw_alarm_t *e = &log->entry[i];
        (void)fprintf(out, "%s{\"k\": %lld, \"t\": ", i > 0U ? ", " : "", (long long)e->k);
        json_number(out, round_to((double)e->k * period, 1e6));
        (void)fputs(", \"wall_s\": ", out);
        json_number(out, round_to(e->wall, 1e6));
        (void)fprintf(out, ", \"word\": \"%s\"", word_name(e->word));
        if (e->raised != 0U) {
            (void)gfw_fault_describe(e->word, e->raised, names, sizeof names);
            (void)fputs(", \"raised\": ", out);
            gfw_json_string(out, names);
        }
        if (e->cleared != 0U) {
            (void)gfw_fault_describe(e->word, e->cleared, names, sizeof names);
            (void)fputs(", \"cleared\": ", out);
            gfw_json_string(out, names);
        }
        (void)fputc('}', out);
    }
    (void)fputc(']', out);
}

void gfw_alarm_lines(FILE *out, const char *prefix, const gfw_alarm_log_t *log, double period)
{
    char raised[1024];
    char cleared[1024];
    for (uint32_t i = 0U; i < log->n; i++) {
        const gfw_alarm_t *e = &log->entry[i];
        (void)gfw_fault_describe(e->word, e->raised, raised, sizeof raised);
        (void)gfw_fault_describe(e->word, e->cleared, cleared, sizeof cleared);
        (void)fprintf(out, "%s: alarm %s ", prefix, word_name(e->word));
        if (e->raised != 0U) {
            (void)fprintf(out, "raised %s%s", raised, e->cleared != 0U ? "; " : "");
        }
        if (e->cleared != 0U) {
            (void)fprintf(out, "cleared %s", cleared);
        }
        (void)fprintf(out, " at t = %g s (wall %.3f s)\n", round_to((double)e->k * period, 1e6), e->wall);
    }
}
