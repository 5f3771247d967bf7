/* gfw_config.h -- the control law's configuration record and its validation (mirrors
 * governor_fw/control/config.py: GovernorConfig, validate(), RECONFIGURABLE_FIELDS / BOOT_FIELDS /
 * SELFTUNE_FIELDS). The gain sets are derived by gfw_analog_to_pid (gfw_analog.h, analog_to_pid
 * of governor_fw/control/analog.py), the adaptive table checked by gfw_adaptive_validate.
 *
 * gfw_config_t is configuration only (a porter may put it in flash): the law reads it, never
 * writes it. The fields are GovernorConfig's, in its order, with its units (s, pu, pu/s) and its
 * defaults (gfw_config_defaults). gfw_config_validate checks them in the order validate() does,
 * so a record with several bad fields names the same first field as the Python.
 * C99, no malloc, no globals, no I/O.
 */
#ifndef GFW_CONFIG_H
#define GFW_CONFIG_H

#include "gfw_adaptive.h"
#include "gfw_analog.h"
#include "gfw_cam.h"
#include "gfw_types.h"

/* GovernorConfig, field for field (NULL table / cam: None; cam NULL is a Francis unit). */
typedef struct {
    gfw_real_t period;                          /* T, s */
    int32_t algorithm;                      /* ALGORITHM_* (codes.py) */
    gfw_real_t temporary_droop;                 /* b_t */
    gfw_real_t dashpot_time;                    /* T_d, s */
    gfw_real_t acceleration_time;               /* T_n (derivative / acceleration time), s; PI in grid */
    gfw_real_t power_temporary_droop;           
    gfw_real_t power_dashpot_time;              
    gfw_real_t power_acceleration_time;         
    gfw_real_t no_load_temporary_droop;         
    gfw_real_t no_load_dashpot_time;            
    gfw_real_t no_load_acceleration_time;       
    gfw_real_t servo_time;                      /* T_AL = b_lambda T_y, analog structure, s */
    bool derivative_on_measurement;         /* D of the digital forms on -X through T_f = T_D/N (true) or on e(k) */
    gfw_real_t derivative_filter;               /* N, the derivative filter T_f = T_D / N */
    gfw_real_t permanent_droop;                 /* b_p, on stroke */
    gfw_real_t power_droop;                     /* e_p, on power */
    gfw_real_t frequency_dead_band;             /* measurement dead band, pu */
    gfw_real_t artificial_dead_band;            /* 人工失灵区 on the frequency error, pu (grid modes) */
    gfw_real_t gate_min;                        
    gfw_real_t gate_max;                        
    gfw_real_t gate_rate_max;                   /* command slew, pu/s */
    gfw_real_t opening_limit;                   /* grid operation, pu */
    gfw_real_t no_load_opening_limit;           /* no-load / load rejection, pu */
    gfw_real_t opening_limit_rate;              /* pu/s */
    gfw_real_t follow_band;                     /* servomotor follow band, pu */
    gfw_real_t start_opening;                   /* start opening limit, pu */
    gfw_real_t start_opening_rate;              /* gate opening rate while starting, pu/s */
    gfw_real_t start_release_speed;             
    gfw_real_t start_timeout;                   /* s */
    gfw_real_t normal_stop_rate;                /* controlled closing, pu/s */
    gfw_real_t stopped_speed;                   
    gfw_real_t speed_relay_high;                /* speed_relay_95 threshold */
    gfw_real_t speed_relay_low;                 /* speed_relay_5 threshold */
    gfw_real_t overspeed_trip;                  /* electrical overspeed -> emergency stop */
    gfw_real_t no_load_gate;                    
    gfw_real_t full_load_gate;                  
    gfw_real_t freq_setpoint_default;           /* X0 until the LCU sends one */
    gfw_real_t freq_setpoint_rate;              /* X0 ramp (tracking / LCU changes), pu/s */
    gfw_real_t power_setpoint_rate;             /* Pc ramp, pu/s */
    bool frequency_tracking;                /* no-load X0 follows the grid frequency */
    gfw_real_t tracking_range;                  /* grid frequency accepted for tracking, |fg - 1| */
    gfw_real_t sync_window;                     /* |speed - grid| for the sync permit, pu */
    int32_t control_mode;                   /* grid control mode at breaker closing */
    gfw_real_t load_rejection_power;            
    gfw_real_t load_rejection_gate;             
    gfw_real_t load_rejection_band;             
    gfw_real_t load_rejection_settle_time;      
    gfw_real_t signal_loss_time;                /* hold last good value this long, s */
    bool adaptive_enabled;                  
    const gfw_adaptive_cfg_t *adaptive_table;  /* None: no table (AdaptiveGainTable) */
    const gfw_cam_config_t *cam;            /* None: Francis, blade_cmd = 0 */
    int32_t ident_register_length;          /* n: period 2^n - 1 bits */
    int32_t ident_clock_ticks;              /* ticks per bit */
    gfw_real_t ident_amplitude;                 /* a, pu of the gate / set point */
    int32_t ident_seed;                     /* initial register, 1 .. 2^n - 1 */
    int32_t ident_loop;                     /* 0 gate (open loop), 1 set point (closed loop) */
    int32_t ident_periods;                  /* whole periods, then the test ends (0: until stopped) */
    gfw_real_t ident_speed_band;                /* open loop: abort when |speed - X0| > band, pu */
    bool selftune_enabled;                  
    gfw_real_t selftune_forgetting;             /* RLS forgetting factor lambda (per sample) */
    int32_t selftune_decimation;            /* control periods per RLS sample (block average) */
    gfw_real_t selftune_excitation_min;         /* EW mean square of the stroke increments below which nothing is learnt, pu^2 */
    gfw_real_t selftune_covariance_max;         /* confident when sigma^2 trace(P) <= this */
    int32_t selftune_min_updates;           /* ... and at least this many RLS steps since the reset */
    gfw_real_t selftune_zeta;                   /* damping ratio the retuned power loop is given */
    gfw_real_t selftune_servo_time;             /* T_y (+ pilot valve and sampling lags) in the rule, s */
    gfw_real_t selftune_kp_min;                 /* bounds of the retuned gains (Kp; Ki 1/s) */
    gfw_real_t selftune_kp_max;                 
    gfw_real_t selftune_ki_min;                 
    gfw_real_t selftune_ki_max;                 
    gfw_real_t selftune_step_max;               /* largest relative move of the table per retune */
    gfw_real_t selftune_prbs_amplitude;         /* optional PRBS on Pc while self-tuning, pu (0: none) */
    int32_t selftune_prbs_clock;            /* ... ticks per bit */
} gfw_config_t;

/* One value per GovernorConfig field, in its order (gfw_config_field_name gives the name). */
typedef enum {
    GFW_CFG_PERIOD = 0,
    GFW_CFG_ALGORITHM = 1,
    GFW_CFG_TEMPORARY_DROOP = 2,
    GFW_CFG_DASHPOT_TIME = 3,
    GFW_CFG_ACCELERATION_TIME = 4,
    GFW_CFG_POWER_TEMPORARY_DROOP = 5,
    GFW_CFG_POWER_DASHPOT_TIME = 6,
    GFW_CFG_POWER_ACCELERATION_TIME = 7,
    GFW_CFG_NO_LOAD_TEMPORARY_DROOP = 8,
    GFW_CFG_NO_LOAD_DASHPOT_TIME = 9,
    GFW_CFG_NO_LOAD_ACCELERATION_TIME = 10,
    GFW_CFG_SERVO_TIME = 11,
    GFW_CFG_DERIVATIVE_ON_MEASUREMENT = 12,
    GFW_CFG_DERIVATIVE_FILTER = 13,
    GFW_CFG_PERMANENT_DROOP = 14,
    GFW_CFG_POWER_DROOP = 15,
    GFW_CFG_FREQUENCY_DEAD_BAND = 16,
    GFW_CFG_ARTIFICIAL_DEAD_BAND = 17,
    GFW_CFG_GATE_MIN = 18,
    GFW_CFG_GATE_MAX = 19,
    GFW_CFG_GATE_RATE_MAX = 20,
    GFW_CFG_OPENING_LIMIT = 21,
    GFW_CFG_NO_LOAD_OPENING_LIMIT = 22,
    GFW_CFG_OPENING_LIMIT_RATE = 23,
    GFW_CFG_FOLLOW_BAND = 24,
    GFW_CFG_START_OPENING = 25,
    GFW_CFG_START_OPENING_RATE = 26,
    GFW_CFG_START_RELEASE_SPEED = 27,
    GFW_CFG_START_TIMEOUT = 28,
    GFW_CFG_NORMAL_STOP_RATE = 29,
    GFW_CFG_STOPPED_SPEED = 30,
    GFW_CFG_SPEED_RELAY_HIGH = 31,
    GFW_CFG_SPEED_RELAY_LOW = 32,
    GFW_CFG_OVERSPEED_TRIP = 33,
    GFW_CFG_NO_LOAD_GATE = 34,
    GFW_CFG_FULL_LOAD_GATE = 35,
    GFW_CFG_FREQ_SETPOINT_DEFAULT = 36,
    GFW_CFG_FREQ_SETPOINT_RATE = 37,
    GFW_CFG_POWER_SETPOINT_RATE = 38,
    GFW_CFG_FREQUENCY_TRACKING = 39,
    GFW_CFG_TRACKING_RANGE = 40,
    GFW_CFG_SYNC_WINDOW = 41,
    GFW_CFG_CONTROL_MODE = 42,
    GFW_CFG_LOAD_REJECTION_POWER = 43,
    GFW_CFG_LOAD_REJECTION_GATE = 44,
    GFW_CFG_LOAD_REJECTION_BAND = 45,
    GFW_CFG_LOAD_REJECTION_SETTLE_TIME = 46,
    GFW_CFG_SIGNAL_LOSS_TIME = 47,
    GFW_CFG_ADAPTIVE_ENABLED = 48,
    GFW_CFG_ADAPTIVE_TABLE = 49,
    GFW_CFG_CAM = 50,
    GFW_CFG_IDENT_REGISTER_LENGTH = 51,
    GFW_CFG_IDENT_CLOCK_TICKS = 52,
    GFW_CFG_IDENT_AMPLITUDE = 53,
    GFW_CFG_IDENT_SEED = 54,
    GFW_CFG_IDENT_LOOP = 55,
    GFW_CFG_IDENT_PERIODS = 56,
    GFW_CFG_IDENT_SPEED_BAND = 57,
    GFW_CFG_SELFTUNE_ENABLED = 58,
    GFW_CFG_SELFTUNE_FORGETTING = 59,
    GFW_CFG_SELFTUNE_DECIMATION = 60,
    GFW_CFG_SELFTUNE_EXCITATION_MIN = 61,
    GFW_CFG_SELFTUNE_COVARIANCE_MAX = 62,
    GFW_CFG_SELFTUNE_MIN_UPDATES = 63,
    GFW_CFG_SELFTUNE_ZETA = 64,
    GFW_CFG_SELFTUNE_SERVO_TIME = 65,
    GFW_CFG_SELFTUNE_KP_MIN = 66,
    GFW_CFG_SELFTUNE_KP_MAX = 67,
    GFW_CFG_SELFTUNE_KI_MIN = 68,
    GFW_CFG_SELFTUNE_KI_MAX = 69,
    GFW_CFG_SELFTUNE_STEP_MAX = 70,
    GFW_CFG_SELFTUNE_PRBS_AMPLITUDE = 71,
    GFW_CFG_SELFTUNE_PRBS_CLOCK = 72,
    GFW_CFG_FIELD_COUNT = 73,
    GFW_CFG_NONE = 74           /* no field (accepted, or a NULL record) */
} gfw_config_field_t;

/* The GovernorConfig field name of f ("period", ...), "" for GFW_CFG_NONE or out of range. */
const char *gfw_config_field_name(gfw_config_field_t f);

/* true for the RECONFIGURABLE_FIELDS (a running law takes them over at its next step), false
 * for the BOOT_FIELDS (kept until the next init) and for GFW_CFG_NONE. */
bool gfw_config_field_reconfigurable(gfw_config_field_t f);

/* true for the SELFTUNE_FIELDS (the self-tuning governor's settings). */
bool gfw_config_field_selftune(gfw_config_field_t f);

/* Fills *c with GovernorConfig's defaults (no table, no cam). */
void gfw_config_defaults(gfw_config_t *c);

/* GovernorConfig.validate: GFW_OK, or a negative GFW_E_* code with *field (may be NULL) naming
 * the first refused field, checked in validate()'s order (GFW_E_NOT_FINITE: NaN or inf;
 * GFW_E_RANGE: outside the field's range; GFW_E_CONFLICT: a rule between fields). The table and
 * the cam are checked where validate() checks them (gfw_adaptive_validate, gfw_cam_config_check)
 * and named "adaptive_table" / "cam". Configuration time, before the law's
 * init and before a reconfigure is staged; never in the tick. */
gfw_status_t gfw_config_validate(const gfw_config_t *c, gfw_config_field_t *field);

#endif /* GFW_CONFIG_H */
