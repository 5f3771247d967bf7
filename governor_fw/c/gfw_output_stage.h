/* gfw_output_stage.h -- mirrors governor_fw/hal/output_stage.py: the law's outputs of tick k ->
 * D/A counts, the DO word, and the frames RPDO1 (stroke commands) / RPDO2 (DO, mode, FaultMask)
 * tagged k, packed with the codec generated from configs/governor.dbc (gen/governor_can.h).
 *
 * Per tick, output side, after the law's step: gfw_out_write() then gfw_out_pack(), both inside
 * the one critical section of the control task (the watchdog ISR cannot tear them); then
 * gfw_out_send() queues RPDO1 and RPDO2 on the HAL (gfw_hal.h can_send; a refused frame is the
 * caller's CAN_TX_ERROR). gfw_out_force_safe_state() is the watchdog ISR's path: emergency
 * shutdown latched, gate D/A to its closed end, both frames sent at once.
 *
 * Records: the configuration (gfw_out_cfg_t, the two D/A spans: what a porter may keep in flash) is
 * read by init only; gfw_out_t holds the channels, the DO port, the two frames and what this tick
 * wrote. A refused init names the refused field ("gate.span" / "blade.span", the Python's
 * "gate: span ..." / "blade: span ...") and writes nothing. Every function takes a NULL record
 * without dereferencing it (and then does nothing, returning 0).
 */
#ifndef GFW_OUTPUT_STAGE_H
#define GFW_OUTPUT_STAGE_H

#include "gfw_dio.h"
#include "gfw_hal.h"
#include "gfw_hal_analog.h"
#include "gfw_types.h"

typedef enum {
    GFW_OUT_FIELD_NONE = 0,
    GFW_OUT_FIELD_GATE_SPAN = 1,
    GFW_OUT_FIELD_BLADE_SPAN = 2
} gfw_out_field_t;

/* Name of a field ("gate.span", "blade.span"; "" for NONE or an unknown value). */
const char *gfw_out_field_name(gfw_out_field_t field);

typedef struct {
    gfw_ao_cfg_t gate;     /* guide-vane command D/A: pu at 4 mA / 20 mA (AO_GATE_4MA / _20MA) */
    gfw_ao_cfg_t blade;    /* runner-blade command D/A (AO_BLADE_4MA / _20MA) */
} gfw_out_cfg_t;

/* The law's outputs the stage reads (control/governor.py GovernorOutputs fields, same names). */
typedef struct {
    gfw_real_t gate_cmd;             /* pu; NaN / inf hold the last count */
    gfw_real_t blade_cmd;            /* pu */
    bool emergency_shutdown;
    bool speed_relay_95;
    bool speed_relay_5;
    bool ready;
    bool sync_permit;
} gfw_out_law_outputs_t;

typedef struct {
    gfw_ao_t ao_gate;
    gfw_ao_t ao_blade;
    gfw_do_t dout;                 /* the DO port with the emergency-shutdown latch */
    gfw_can_frame_t tx_rpdo1;      /* 0x202, 6 bytes */
    gfw_can_frame_t tx_rpdo2;      /* 0x302, 8 bytes */
    int32_t gate_count;            /* what this tick wrote: D/A counts 0..65535, DO word */
    int32_t blade_count;
    uint8_t do_bits;
} gfw_out_t;

/* Configure: GFW_OK; GFW_E_NULL; or the D/A channel's refusal (gfw_ao_init: a span that is not
 * finite, empty, or whose scale overflows) with *field naming the channel (gate first), *o
 * untouched. `field` may be NULL. Boot time. After init: both D/A at 4 mA, DO off and not
 * latched, counts and DO word 0, both frames all zero with their identifiers and lengths set. */
gfw_status_t gfw_out_init(gfw_out_t *o, const gfw_out_cfg_t *cfg, gfw_out_field_t *field);

/* D/A and DO from the law's outputs (OutputStage.write); with the emergency shutdown latched the
 * gate goes to its closed end (0 pu) whatever the law commands. `governor_fault`: the governor
 * fault DO (the law's governor_fault, or any LAW_MASK fault bit). Output side of the tick, in the
 * control task's critical section. */
void gfw_out_write(gfw_out_t *o, const gfw_out_law_outputs_t *out, bool governor_fault);

/* RPDO1 (gate_count, blade_count) and RPDO2 (do_bits, mode, fault_mask) of tick k (k >= 0; the
 * frames carry k mod 2^16, mode its low 8 bits). After gfw_out_write, same critical section. */
void gfw_out_pack(gfw_out_t *o, int64_t k, int32_t mode, uint32_t fault_mask);

/* Queue RPDO1 then RPDO2 on the HAL (OutputStage.send): true when both were taken; when RPDO1 is
 * refused RPDO2 is not offered (the Python's `and`). After gfw_out_pack, outside the critical
 * section. false for a NULL record or HAL. */
bool gfw_out_send(const gfw_out_t *o, const gfw_hal_t *hal);

/* Watchdog ISR: latch the emergency shutdown, gate D/A to 0 pu, pack RPDO1 (that gate count, the
 * blade's last count) and RPDO2 (the tripped DO word, mode, fault_mask) of tick k, and send both
 * on the HAL now, whatever the first send answers (`hal` NULL: packed only, the caller sends).
 * gate_count / blade_count / do_bits (this tick's record of the control task) are not changed.
 * ISR context; any time after init. */
void gfw_out_force_safe_state(gfw_out_t *o, const gfw_hal_t *hal, int64_t k, int32_t mode, uint32_t fault_mask);

#endif /* GFW_OUTPUT_STAGE_H */
