/* gfw_law.h -- mirrors governor_fw/control/governor.py: one whole control-law tick of the
 * governor (GovernorLaw), over the rooms ported beside it (gfw_config, gfw_signal, gfw_modes,
 * gfw_adaptive, gfw_cam, gfw_analog, governor_pid, gfw_ident, gfw_selftune).
 *
 *     gfw_law_t law;                            (static or owned by the caller: 5.4 KiB, x86-64)
 *     gfw_law_init(&law, &cfg, &field);         at boot, from a configuration record
 *     out = gfw_law_step(&law, &in);            once per control period T = cfg.period
 *
 * Per tick, gfw_law_step calls its phases in governor.py's order, one static function each, named
 * like the Python method (read_inputs, select_speed, decode_command, step_modes,
 * take_over_on_change, set_points, ident_and_selftune, error_signal, gains, gate_command,
 * limit_output, kaplan_cam, publish); they hand each other what they found through the tick
 * record (gfw_law_tick_t, _Tick). Same operations in the same order as the Python, so every output
 * and every state field is bit-identical with GovernorLaw fed the same GovernorInputs
 * (tests/test_c_law.py). Policies (invalid inputs, droop, take-over, reconfiguration): governor.py's
 * module doc; the numbers: gfw_codes.h.
 *
 * Records: gfw_config_t (the caller's; may live in flash: the law reads it at init and at
 * reconfigure only, and keeps the adaptive table's and the cam's pointers) -> gfw_law_t (RAM: the
 * running configuration -- a copy, since a reconfiguration rewrites its RECONFIGURABLE_FIELDS --,
 * the block records, the kernels, the staging record, the tick record and the output record).
 * C99, no malloc, no globals, no I/O, no time; nothing allocated in the tick.
 */
#ifndef GFW_LAW_H
#define GFW_LAW_H

#include "gfw_adaptive.h"
#include "gfw_analog.h"
#include "gfw_cam.h"
#include "gfw_codes.h"
#include "gfw_config.h"
#include "gfw_ident.h"
#include "gfw_modes.h"
#include "gfw_selftune.h"
#include "gfw_signal.h"
#include "gfw_types.h"
#include "governor_pid.h"

/* Largest signal-loss hold in periods: round(signal_loss_time / T) saturates here (a hold of
 * 2^32 - 1 periods is 2.7 years at 20 ms; the Python's count is unbounded). */
#define GFW_LAW_HOLD_MAX  GFW_R(4294967295.0)

/* GovernorInputs: one tick of inputs (pu; each analog with its *_valid flag from the HAL). */
typedef struct {
    gfw_real_t speed;                  /* unit frequency / rated */
    bool speed_valid;
    gfw_real_t grid_freq;              /* grid frequency / rated */
    bool grid_freq_valid;
    gfw_real_t gate;                   /* measured guide-vane stroke 0..1 */
    bool gate_valid;
    gfw_real_t blade;                  /* measured runner-blade stroke 0..1 */
    bool blade_valid;
    gfw_real_t power;                  /* active power, pu of rated */
    bool power_valid;
    gfw_real_t head;                   /* pu of rated head */
    bool head_valid;
    gfw_real_t power_setpoint;         /* Pc from the LCU, pu */
    bool power_setpoint_valid;
    gfw_real_t freq_setpoint;          /* X0 from the LCU, pu */
    bool freq_setpoint_valid;
    bool breaker_closed;
    bool start_request;
    bool stop_request;
    bool estop_request;
    bool estop_reset_request;
    int32_t control_mode_request;  /* GFW_CONTROL_*, GFW_CONTROL_NONE = no request */
    int32_t command;               /* pending command code (GFW_CMD_*), 0 = none */
    uint32_t io_faults;            /* bit mask from the HAL */
} gfw_law_inputs_t;

/* GovernorOutputs: one tick of outputs (pu, DO bits, codes). */
typedef struct {
    gfw_real_t gate_cmd;
    gfw_real_t blade_cmd;
    bool emergency_shutdown;
    bool speed_relay_95;
    bool speed_relay_5;
    bool governor_fault;
    bool ready;
    bool sync_permit;
    int32_t mode;                  /* GFW_MODE_* */
    int32_t control_mode;          /* GFW_CONTROL_* */
    int32_t algorithm;             /* GFW_ALGORITHM_* */
    gfw_real_t error;                  /* e(k) fed to the kernel, pu */
    gfw_real_t speed;                  /* speed measurement used (pu), NaN-free */
    gfw_real_t freq_setpoint;          /* active X0 (after tracking / ramp), pu */
    gfw_real_t power_setpoint;         /* active Pc (after ramp), pu */
    gfw_real_t opening_limit;          /* active opening limit, pu */
    gfw_real_t kp;                     /* active gains (Kp, T_I s, T_D s) */
    gfw_real_t ti;
    gfw_real_t td;
    uint32_t faults;               /* GFW_FAULT_* of this tick */
    uint32_t events;               /* GFW_EV_* of this tick */
    int32_t ident_test;            /* GFW_IDENT_* */
} gfw_law_outputs_t;

/* _Tick: what one tick's phases hand each other (overwritten every tick). */
typedef struct {
    uint32_t events;               /* event word of this tick (GFW_EV_*) */
    uint32_t faults;               /* fault word of this tick (GFW_FAULT_*) */
    bool breaker;                  /* generator breaker closed (DI) */
    gfw_real_t speed;                  /* X, the speed measurement used, pu */
    bool speed_known;              /* a usable speed measurement exists */
    bool freq_term;                /* the error has a frequency term */
    bool start;                    /* requests of this tick (DI or command) */
    bool stop;
    bool estop;
    bool reset;
    int32_t control_request;
    gfw_real_t y_prev;                 /* gate command the kernel continues from, pu */
    bool grid_mode;
    bool running;                  /* the opening limit acts */
    bool regulated;                /* the regulation kernel runs */
    gfw_real_t x0;                     /* active X0, pu (after tracking, ramp and test offsets) */
    gfw_real_t pc;                     /* active Pc, pu */
    gfw_real_t limit;                  /* active opening limit, pu */
    gfw_real_t error;                  /* e(k), pu */
    gfw_real_t d_input;                /* m(k) = -X, the derivative on measurement's input, pu */
    bool hold;                     /* gate held (gate feedback lost) */
    gfw_real_t gate_cmd;               /* Y before the output limits, pu */
    gfw_real_t blade_cmd;              /* runner-blade command, pu */
} gfw_law_tick_t;

/* A gain set: Kp, T_I s (INFINITY: no integral), T_D s. */
typedef struct {
    gfw_real_t kp;
    gfw_real_t ti;
    gfw_real_t td;
} gfw_law_gains_t;

/* One last-good hold: its settings (hold_ticks rewritten by a reconfiguration) and state. */
typedef struct {
    gfw_hold_config_t cfg;
    gfw_hold_t s;
} gfw_law_hold_t;

/* GovernorLaw. Read-only for the caller (telemetry may read `out`, `modes`, `stune`, `ident`). */
typedef struct {
    gfw_config_t config;           /* the running configuration (copy of the init record) */
    gfw_law_outputs_t out;         /* the output record gfw_law_step returns */
    gfw_modes_cfg_t modes_cfg;     /* the mode machine */
    gfw_modes_t modes;
    gfw_real_t period;                 /* T, s */
    gpid_pos_t pos;                /* the four kernels; only the active one is stepped */
    gpid_inc_t inc;
    gpid_pse_t pseudo;
    gfw_analog_cfg_t analog_cfg;   /* out_max: the opening limit, written each analog tick */
    gfw_analog_t analog;
    int32_t alg;                   /* GFW_ALGORITHM_*: the active kernel */
    gfw_law_gains_t grid_gains;    /* the named sets, from the analog settings */
    gfw_law_gains_t nl_gains;
    gfw_law_gains_t power_gains;
    int32_t gains_src;             /* GFW_GAINS_*: the set the kernel runs with */
    gfw_real_t kp;                     /* the gains in use */
    gfw_real_t ti;
    gfw_real_t td;
    gfw_law_hold_t speed;          /* last-good holds of the analogs and the set points */
    gfw_law_hold_t grid;
    gfw_law_hold_t gate;
    gfw_law_hold_t blade;
    gfw_law_hold_t power;
    gfw_law_hold_t head;
    gfw_law_hold_t pc_in;
    gfw_law_hold_t x0_in;
    gfw_dead_band_config_t fdb;    /* measurement dead band (reconfigurable width) */
    gfw_dead_band_config_t adb;    /* artificial dead band (reconfigurable width) */
    gfw_ramp_t x0_ramp;
    gfw_ramp_t pc_ramp;
    gfw_ramp_t start_ramp;
    gfw_ramp_t stop_ramp;
    gfw_opening_limit_t opening_limit;
    gfw_limiter_config_t stroke_cfg;
    gfw_limiter_t stroke_limit;
    gfw_adaptive_t adaptive;       /* the table's working state (config.adaptive_table non-NULL) */
    gfw_cam_t cam;                 /* the cam's state (config.cam non-NULL) */
    gfw_real_t gate_cmd;               /* Y(k-1), the last published gate command, pu */
    uint32_t faults;               /* fault word of the last tick */
    uint32_t latched;              /* latched faults (start failure, overspeed) */
    bool speed_from_grid;
    bool sync;
    bool lim_active;
    bool adaptive_on;
    bool cmd_start;                /* command levels (one tick) and the latched estop command */
    bool cmd_stop;
    bool cmd_estop;
    bool cmd_reset;
    int32_t cmd_ctrl;              /* a commanded control mode, for the next decode */
    gfw_real_t dy_max;                 /* gate_rate_max T, pu per tick */
    gfw_real_t ylc;                    /* Yc, the opening set point of the last regulated tick */
    gfw_real_t ynl;                    /* no_load_gate, full_load_gate */
    gfw_real_t yfl;
    gfw_config_t staged;           /* reconfigure(): the staged configuration */
    gfw_law_gains_t staged_gains[3];   /* no load, grid, power */
    uint32_t staged_hold;
    bool reconf_pending;
    gfw_ident_t ident;
    gfw_selftune_t stune;
    gfw_law_tick_t tick;
} gfw_law_t;

/* GovernorLaw(config): validate *cfg (gfw_config_validate: the first refused field, as the
 * Python's ConfigFieldError names it), then build every block and kernel and reset. At boot.
 * GFW_OK; GFW_E_NULL; the validation's GFW_E_* with *field (may be NULL) naming the field;
 * a refused init writes nothing of *law. Beyond the validation, the checks the Python's
 * blocks raise (AnalogPID: the no-load set's difference equation; ModeMachine: the timeouts in
 * periods), named as their GovernorConfig fields. The adaptive table and the cam are kept by pointer (they must
 * outlive the law; the table's working copies are law->adaptive, and a reconfiguration handing a
 * different table record starts them from that record). */
gfw_status_t gfw_law_init(gfw_law_t *law, const gfw_config_t *cfg, gfw_config_field_t *field);

/* GovernorLaw.reset: back to STOPPED, gate closed, all kernels at 0 (the algorithm, the adaptive
 * switch and the holds are kept). Between steps. NULL: nothing. */
void gfw_law_reset(gfw_law_t *law);

/* GovernorLaw.reconfigure: validate *cfg (gfw_config_validate, then the rules of a running law:
 * the same period -- GFW_E_CONFLICT naming GFW_CFG_PERIOD --, an adaptive table while the table
 * is in use or enabled at boot -- GFW_E_CONFLICT naming GFW_CFG_ADAPTIVE_TABLE) and stage its
 * RECONFIGURABLE_FIELDS with the derived gain sets and the hold count; the next gfw_law_step takes
 * them over before it reads anything (EV_RECONFIGURED). BOOT_FIELDS keep their running values. A
 * second call before the next step replaces the staged configuration. From the background work,
 * between steps. A refused call writes nothing (an earlier staged configuration stays staged). */
gfw_status_t gfw_law_reconfigure(gfw_law_t *law, const gfw_config_t *cfg,
                                 gfw_config_field_t *field);

/* GovernorLaw.reconfigure_pending: true between an accepted reconfigure and the step that takes
 * it. NULL: false. */
bool gfw_law_reconfigure_pending(const gfw_law_t *law);

/* GovernorLaw.step: one control-law tick, the phases in order; returns the output record (inside
 * *law, overwritten by the next step). Once per control period, after init. Any double input is
 * accepted: NaN, inf and 1e308 are held or flagged (FAULT_NAN_INPUT), never a NaN or inf output.
 * NULL law or inputs: NULL, nothing written. */
const gfw_law_outputs_t *gfw_law_step(gfw_law_t *law, const gfw_law_inputs_t *in);

#endif /* GFW_LAW_H */
