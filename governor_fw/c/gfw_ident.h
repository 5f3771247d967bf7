/* gfw_ident.h -- mirrors governor_fw/control/ident_test.py: the identification test mode of the
 * governor, a PRBS (gfw_prbs) on the unit.
 *
 * Two test loops: GFW_IDENT_LOOP_GATE, open loop (the regulator suspended, the gate command the
 * opening at the start plus the PRBS, slew-limited: gfw_ident_gate; aborted when |speed - X0|
 * exceeds speed_band) and GFW_IDENT_LOOP_SETPOINT, closed loop (the PRBS on Pc in power
 * control, on X0 in the other regulated modes). A test starts on a command in no load and the
 * grid modes, ends after `periods` whole M-sequence periods (0: until stopped) or on the stop
 * command, and aborts on a fault in fault_mask at once, on any other fault lasting more than
 * fault_hold ticks, on a mode change and (open loop) outside the speed band. Events:
 * GFW_EV_IDENT_STARTED / _DONE / _ABORTED; state: GFW_IDENT_OFF / _OPEN_LOOP / _CLOSED_LOOP
 * (gfw_codes.h).
 *
 * One record, field for field IdentTest (private _x fields without the underscore): `staged`
 * and next_* hold the settings for the next start (configure), the running test keeps the ones
 * it started with. No allocation in the tick.
 *
 * Use (as governor.py does): gfw_ident_construct + gfw_ident_configure at boot (configure
 * again on a reconfiguration); gfw_ident_command for CMD_IDENT_START / _STOP; each tick, after
 * the mode machine, gfw_ident_tick when gfw_ident_busy (then add x0_offset / pc_offset to the
 * set points), and in GFW_IDENT_OPEN_LOOP take the gate command from gfw_ident_gate.
 */
#ifndef GFW_IDENT_H
#define GFW_IDENT_H

#include "gfw_codes.h"
#include "gfw_prbs.h"
#include "gfw_types.h"

#define GFW_IDENT_LOOP_GATE      0   /* LOOP_GATE: PRBS on the gate command, open loop */
#define GFW_IDENT_LOOP_SETPOINT  1   /* LOOP_SETPOINT: PRBS on the set point, closed loop */

#define GFW_IDENT_REQ_NONE   0       /* request: none / start / stop (_REQ_*) */
#define GFW_IDENT_REQ_START  1
#define GFW_IDENT_REQ_STOP   2

/* The setting a refused configure names: "loop" (ident_test.py's "ident loop: ..."), else the
 * PRBS argument prbs_init names ("prbs register_length: ...", gfw_prbs_field_t). */
typedef enum {
    GFW_IDENT_F_NONE = 0,
    GFW_IDENT_F_LOOP,
    GFW_IDENT_F_REGISTER_LENGTH,
    GFW_IDENT_F_CLOCK_TICKS,
    GFW_IDENT_F_AMPLITUDE,
    GFW_IDENT_F_SEED,
    GFW_IDENT_F_COUNT
} gfw_ident_field_t;

/* IdentTest.configure's arguments, in its order (GovernorConfig's ident_* fields, the law's
 * GOVERNOR_FAULT_MASK and signal-loss hold). */
typedef struct {
    int32_t register_length;   /* n, 3..16 */
    int32_t clock_ticks;       /* ticks per bit, >= 1 */
    gfw_real_t amplitude;          /* a, pu of the gate / set point, finite >= 0 */
    int32_t seed;              /* initial register, 1 .. 2^n - 1 */
    int32_t loop;              /* GFW_IDENT_LOOP_GATE or _SETPOINT */
    int32_t periods;           /* whole periods, then the test ends (<= 0: until stopped) */
    gfw_real_t speed_band;         /* open loop: abort when |speed - X0| > band, pu (not checked) */
    uint32_t fault_mask;       /* faults that abort a test at once */
    int32_t fault_hold;        /* ticks any other fault may last */
} gfw_ident_params_t;

/* IdentTest. */
typedef struct {
    gfw_prbs_t prbs;           /* the running test's generator */
    gfw_prbs_t staged;         /* settings for the next start (_staged) */
    int32_t loop;              /* the running test's loop */
    int32_t periods;
    gfw_real_t speed_band;         /* pu */
    int32_t next_loop;         /* settings for the next start */
    int32_t next_periods;
    gfw_real_t next_band;
    int32_t state;             /* GFW_IDENT_OFF / _OPEN_LOOP / _CLOSED_LOOP */
    int32_t request;           /* GFW_IDENT_REQ_* */
    int32_t mode;              /* the mode the test runs in */
    gfw_real_t hold;               /* opening held by the open-loop test, pu */
    gfw_real_t x0_offset;          /* PRBS on X0 this tick, pu */
    gfw_real_t pc_offset;          /* PRBS on Pc this tick, pu */
    uint32_t fault_mask;       /* faults that abort at once */
    int32_t fault_hold;        /* ticks any other fault may last */
    uint32_t fault_ticks;      /* ticks the current fault has lasted (_fault_ticks) */
} gfw_ident_t;

/* Name of a setting ("loop", "register_length", ...), "" for NONE / out of range. */
const char *gfw_ident_field_name(gfw_ident_field_t field);

/* IdentTest(): the defaults of a fresh record (no test, gate loop). At boot; NULL: nothing. */
void gfw_ident_construct(gfw_ident_t *st);

/* IdentTest.configure: the settings for the next test (loop, then the PRBS checks of
 * gfw_prbs_check). Outside the tick. GFW_OK; GFW_E_NULL; GFW_E_RANGE with *bad (may be NULL);
 * a refused configure writes nothing. */
gfw_status_t gfw_ident_configure(gfw_ident_t *st, const gfw_ident_params_t *p,
                                 gfw_ident_field_t *bad);

/* IdentTest.reset: no test, no request, offsets 0. Any time; NULL: nothing. */
void gfw_ident_reset(gfw_ident_t *st);

/* IdentTest.command: a start (start true) or stop command in `mode` (GFW_MODE_*); false when it
 * cannot apply now (the law rejects it). Between ticks (command handling). NULL: false. */
bool gfw_ident_command(gfw_ident_t *st, bool start, int32_t mode);

/* IdentTest.busy: a test runs or a request waits (call gfw_ident_tick this tick). NULL: false. */
bool gfw_ident_busy(const gfw_ident_t *st);

/* IdentTest.tick: once per tick after the mode machine: start / stop / abort, then this tick's
 * PRBS. Leaves x0_offset / pc_offset for this tick's set points; returns the GFW_EV_IDENT_* bits.
 * faults: the law's fault word of this tick; speed, x0 and the previous gate command in pu (any
 * double: a NaN deviation never aborts, as in the Python). NULL: 0. */
uint32_t gfw_ident_tick(gfw_ident_t *st, int32_t mode, uint32_t faults, gfw_real_t speed, gfw_real_t x0,
                        gfw_real_t gate_cmd_prev);

/* IdentTest.gate: open loop: this tick's gate command, the held opening plus the PRBS, at most
 * step_max (pu per tick) from the previous command gate_cmd_prev. After gfw_ident_tick.
 * NULL: gate_cmd_prev. */
gfw_real_t gfw_ident_gate(const gfw_ident_t *st, gfw_real_t gate_cmd_prev, gfw_real_t step_max);

#endif /* GFW_IDENT_H */
