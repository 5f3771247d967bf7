/* gfw_modes.h -- mirrors governor_fw/control/modes.py: the mode state machine of the governor.
 *
 * Pure: gfw_modes_step takes this tick's DI bits, commands and the already validated
 * measurements, and leaves the mode, the grid control mode and the event bits of this tick in
 * the state record. What each mode does with the gate is the law's job; the machine only decides
 * which mode applies. Modes and transitions: see modes.py (the same table, the same order).
 *
 * Start and stop requests act on their rising edge (the LCU pulses them); the emergency stop
 * request acts on its level and blocks the reset while it is held.
 *
 * Records: gfw_modes_params_t (the settings as the parameter table gives them, s and pu) ->
 * gfw_modes_init -> gfw_modes_cfg_t (read-only in the tick; the law may rewrite its five pu
 * thresholds between ticks with validated values, as a reconfiguration does) + gfw_modes_t (RAM).
 */
#ifndef GFW_MODES_H
#define GFW_MODES_H

#include "gfw_codes.h"
#include "gfw_types.h"

/* Longest timeout in periods: the counters are 32-bit and must count one tick beyond it. */
#define GFW_MODES_TICKS_MAX  GFW_R(4294967294.0)
/* The ticks-in-mode counter saturates here (it is only compared with start_ticks). */
#define GFW_MODES_COUNT_MAX  0xFFFFFFFFU

/* The setting a refused init names (the same name modes.py puts in its ValueError). */
typedef enum {
    GFW_MODES_F_NONE = 0,
    GFW_MODES_F_PERIOD,
    GFW_MODES_F_START_TIMEOUT,
    GFW_MODES_F_LOAD_REJECTION_BAND,
    GFW_MODES_F_START_RELEASE_SPEED,
    GFW_MODES_F_STOPPED_SPEED,
    GFW_MODES_F_LOAD_REJECTION_POWER,
    GFW_MODES_F_LOAD_REJECTION_GATE,
    GFW_MODES_F_LOAD_REJECTION_SETTLE_TIME,
    GFW_MODES_F_CONTROL_MODE,
    GFW_MODES_F_COUNT
} gfw_modes_field_t;

/* Settings (ModeMachine's arguments). Times in s, speeds/powers/strokes in pu. */
typedef struct {
    gfw_real_t period;                      /* control period T, finite > 0 */
    gfw_real_t start_release_speed;         /* STARTING -> NO_LOAD at this speed, finite >= 0 */
    gfw_real_t start_timeout;               /* longest STARTING before a start failure, finite > 0 */
    gfw_real_t stopped_speed;               /* standstill (NORMAL_STOP -> STOPPED, estop reset), >= 0 */
    gfw_real_t load_rejection_power;        /* breaker opening above it is a load rejection, >= 0 */
    gfw_real_t load_rejection_gate;         /* ... the same on the gate command without power, >= 0 */
    gfw_real_t load_rejection_band;         /* |speed - X0| that ends a load rejection, finite > 0 */
    gfw_real_t load_rejection_settle_time;  /* ... when held this long, finite >= 0 */
    int32_t control_mode;               /* initial GFW_CONTROL_OPENING / _POWER / _FREQUENCY */
} gfw_modes_params_t;

/* Configuration: what the tick reads. */
typedef struct {
    gfw_real_t start_release_speed;
    gfw_real_t stopped_speed;
    gfw_real_t load_rejection_power;
    gfw_real_t load_rejection_gate;
    gfw_real_t load_rejection_band;
    uint32_t start_ticks;               /* ceil(start_timeout / T) */
    uint32_t settle_ticks;              /* ceil(load_rejection_settle_time / T) */
} gfw_modes_cfg_t;

/* State. `mode`, `control_mode`, `events` and `changed` are the outputs of the last step. */
typedef struct {
    int32_t mode;                       /* GFW_MODE_* */
    int32_t control_mode;               /* GFW_CONTROL_OPENING / _POWER / _FREQUENCY */
    uint32_t events;                    /* GFW_EV_* bits 0..10 of this tick */
    bool changed;                       /* the mode changed this tick */
    bool start_prev;                    /* request levels of the previous tick (edges) */
    bool stop_prev;
    bool reset_prev;
    bool breaker_prev;
    bool loaded;                        /* the unit was loaded on the previous tick */
    uint32_t ticks_in_mode;             /* steps since the last change (saturating) */
    uint32_t settle;                    /* ticks in the load-rejection end band */
} gfw_modes_t;

/* One tick's inputs (ModeMachine.step's keyword arguments). */
typedef struct {
    bool breaker_closed;                /* generator breaker DI */
    bool start;                         /* start request level (acts on its rising edge) */
    bool stop;                          /* normal stop request level (rising edge) */
    bool estop;                         /* emergency stop request (level) */
    bool estop_reset;                   /* emergency stop reset (rising edge) */
    int32_t control_mode_request;       /* GFW_CONTROL_*; GFW_CONTROL_NONE or other = none */
    gfw_real_t speed;                       /* unit speed, pu */
    bool speed_known;                   /* a usable speed measurement exists */
    gfw_real_t power;                       /* active power, pu */
    bool power_known;                   /* the power measurement is usable */
    gfw_real_t gate_cmd;                    /* gate command of the previous tick, pu */
    gfw_real_t freq_setpoint;               /* frequency set point X0, pu */
    bool trip;                          /* a protection demands an emergency stop */
    bool start_allowed;                 /* no fault blocks a start */
} gfw_modes_in_t;

/* Name of a field ("period", "start_timeout", ...; "" for GFW_MODES_F_NONE or out of range). */
const char *gfw_modes_field_name(gfw_modes_field_t field);

/* Validate `p`, then fill `cfg` and reset `s` to STOPPED with p->control_mode. Call before the
 * first step (at boot). GFW_OK; GFW_E_NULL; GFW_E_RANGE with *bad naming the first refused
 * setting in modes.py's order (a time longer than GFW_MODES_TICKS_MAX periods is refused as
 * well); nothing written then. `bad` may be NULL. */
gfw_status_t gfw_modes_init(gfw_modes_cfg_t *cfg, gfw_modes_t *s, const gfw_modes_params_t *p,
                            gfw_modes_field_t *bad);

/* Back to STOPPED, edges and counters cleared; the grid control mode is kept. Any time between
 * steps. NULL: nothing. */
void gfw_modes_reset(gfw_modes_t *s);

/* Advance one tick: returns the new mode (also s->mode) and leaves this tick's events in
 * s->events. Once per control period, after init. Any double value is accepted (NaN compares
 * false: the machine stays where it is). NULL: returns GFW_MODE_EMERGENCY_STOP, nothing written. */
int32_t gfw_modes_step(const gfw_modes_cfg_t *cfg, gfw_modes_t *s, const gfw_modes_in_t *in);

/* True for the three grid modes (GFW_MODE_GRID_OPENING .. GFW_MODE_GRID_FREQUENCY). */
bool gfw_modes_is_grid(int32_t mode);

#endif /* GFW_MODES_H */
