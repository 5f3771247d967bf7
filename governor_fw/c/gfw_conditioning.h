/* gfw_conditioning.h -- mirrors governor_fw/hal/conditioning.py: the raw counts of one tick's
 * input set -> the law's per-unit inputs.
 *
 * Per channel: counts -> pu, validity, the driver status -> fault bits (gfw_faults.h), the
 * standstill rule of the unit frequency; the DI word; the LCU set points (with the ground
 * station's overrides) range-checked. A signal whose frame is missing this tick is passed invalid
 * with its last good value (the law holds it, then applies its signal-loss policy).
 *
 * The part of the law's input record this module fills is a record of its own
 * (gfw_cond_law_inputs_t, the fields of control/governor.py GovernorInputs it writes, same names);
 * the application copies it into the law's input record before the step.
 * Call order per tick, after gfw_inputs_latch(): gfw_cond_measurements, gfw_cond_setpoints,
 * gfw_cond_publish; the overrides any time between two ticks (the task context).
 */
#ifndef GFW_CONDITIONING_H
#define GFW_CONDITIONING_H

#include "gfw_types.h"
#include "gfw_dio.h"
#include "gfw_hal_analog.h"
#include "gfw_hal_freq.h"
#include "gfw_inputs.h"

#define GFW_FREQ_STANDSTILL_PU GFW_R(0.1)     /* below this a lost frequency signal is taken as standstill */
#define GFW_POWER_SETPOINT_MIN (-GFW_R(0.5))  /* plausible LCU set points, pu */
#define GFW_POWER_SETPOINT_MAX GFW_R(1.5)
#define GFW_FREQ_SETPOINT_MIN  GFW_R(0.8)
#define GFW_FREQ_SETPOINT_MAX  GFW_R(1.2)

/* The field a refused init names: "<channel>.span" (Python "<channel>: span ..."), or
 * "unit_freq.<parameter>" (Python "unit_freq.<parameter>: ..."). */
typedef enum {
    GFW_COND_FIELD_NONE = 0,
    GFW_COND_FIELD_GATE_SPAN,
    GFW_COND_FIELD_BLADE_SPAN,
    GFW_COND_FIELD_POWER_SPAN,
    GFW_COND_FIELD_HEAD_SPAN,
    GFW_COND_FIELD_UNIT_FREQ_CLOCK_HZ,
    GFW_COND_FIELD_UNIT_FREQ_RATED_HZ,
    GFW_COND_FIELD_UNIT_FREQ_MAX_PU
} gfw_cond_field_t;

/* Name of a field ("gate.span", ..., "unit_freq.clock_hz"; "" for NONE or an unknown value). */
const char *gfw_cond_field_name(gfw_cond_field_t field);

typedef struct {
    gfw_real_t gate_lo, gate_hi;      /* pu at 4 mA / 20 mA of each A/D channel (settings AI_*) */
    gfw_real_t blade_lo, blade_hi;
    gfw_real_t power_lo, power_hi;
    gfw_real_t head_lo, head_hi;
    gfw_real_t fcap_clock_hz;         /* frequency-capture clock, Hz */
    gfw_real_t rated_hz;              /* rated frequency, Hz */
    bool blade_used;              /* Kaplan: runner-blade feedback supervised */
} gfw_cond_cfg_t;

/* The law's inputs this module writes (GovernorInputs fields of the same names). */
typedef struct {
    gfw_real_t speed;
    bool speed_valid;
    gfw_real_t grid_freq;
    bool grid_freq_valid;
    gfw_real_t gate;
    bool gate_valid;
    gfw_real_t blade;
    bool blade_valid;
    gfw_real_t power;
    bool power_valid;
    gfw_real_t head;
    bool head_valid;
    gfw_real_t power_setpoint;
    bool power_setpoint_valid;
    gfw_real_t freq_setpoint;
    bool freq_setpoint_valid;
    bool breaker_closed;
    bool start_request;
    bool stop_request;
    bool estop_request;
    bool estop_reset_request;
    uint8_t control_mode_request;
} gfw_cond_law_inputs_t;

typedef struct {
    gfw_ai_t ai_gate;
    gfw_ai_t ai_blade;
    gfw_ai_t ai_power;
    gfw_ai_t ai_head;
    gfw_fc_t fc_unit;
    gfw_fc_t fc_grid;
    gfw_di_t din;
    gfw_cond_law_inputs_t law;    /* the law's inputs (initialised to GovernorInputs' defaults) */
    bool blade_used;
    bool unit_lost;               /* unit frequency signal lost while turning (sticky) */
    bool psp_override_set;        /* a ground-station power set point holds (Python: not None) */
    gfw_real_t psp_override;
    bool fsp_override_set;
    gfw_real_t fsp_override;
    int16_t psp_lcu_raw;          /* the LCU value the override replaced */
    uint16_t fsp_lcu_raw;
} gfw_cond_t;

/* Configure (conditioning.py SignalConditioning): the four A/D channels (head starts at 1.0 pu,
 * the others at their 4 mA value), the unit capture (starts at 0.0) and the grid capture (1.0),
 * both with max 2.0 pu. GFW_OK; GFW_E_NULL; or the channel's refusal naming the first bad field in
 * the Python's order (gate, blade, power, head spans, then the unit capture's parameters), with
 * *c untouched. `field` may be NULL. Boot time. */
gfw_status_t gfw_cond_init(gfw_cond_t *c, const gfw_cond_cfg_t *cfg, gfw_cond_field_t *field);

/* A/D channel status -> firmware fault bits (`fail_bit`: the channel's own FB/MEAS bit). */
uint32_t gfw_ai_fault_bits(gfw_ai_status_t status, uint32_t fail_bit);

/* A/D, frequency capture and DI of this tick's set (the latched front, `present` its GFW_PDO*
 * bits) -> fault bits. */
uint32_t gfw_cond_measurements(gfw_cond_t *c, const gfw_input_record_t *front, uint8_t present);

/* A ground-station power set point (pu): it holds until the LCU sends a different value. */
void gfw_cond_override_power_setpoint(gfw_cond_t *c, gfw_real_t value, const gfw_input_record_t *front,
                                      uint8_t present);

/* A ground-station frequency set point (pu), held like the power one. */
void gfw_cond_override_freq_setpoint(gfw_cond_t *c, gfw_real_t value, const gfw_input_record_t *front,
                                     uint8_t present);

/* LCU set points (TPDO4) or their overrides, range-checked into the law's inputs -> fault bits. */
uint32_t gfw_cond_setpoints(gfw_cond_t *c, const gfw_input_record_t *front, uint8_t present);

/* Measured values, validity and DI requests into the law's inputs. */
void gfw_cond_publish(gfw_cond_t *c);

#endif /* GFW_CONDITIONING_H */
