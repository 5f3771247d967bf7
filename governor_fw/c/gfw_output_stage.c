/* gfw_output_stage.c -- mirrors governor_fw/hal/output_stage.py (D/A, DO, RPDO1/RPDO2 of a tick,
 * the watchdog ISR's safe state). Statement for statement the Python's; the frames are packed by
 * the generated codec (gen/governor_can.h), the Python's codec.pack_rpdo1 / pack_rpdo2. */
#include "gfw_output_stage.h"

#include <stddef.h>

#include "gen/governor_can.h"

const char *gfw_out_field_name(gfw_out_field_t field)
{
    const char *name;
    switch (field) {
    case GFW_OUT_FIELD_GATE_SPAN:
        name = "gate.span";
        break;
    case GFW_OUT_FIELD_BLADE_SPAN:
        name = "blade.span";
        break;
    default:
        name = "";
        break;
    }
    return name;
}

static void frame_init(gfw_can_frame_t *f, uint32_t id, uint8_t dlc)
{
    uint32_t i;
    f->id = id;
    f->dlc = dlc;
    for (i = 0U; i < GFW_CAN_DATA_MAX; i++) {
        f->data[i] = 0U;
    }
}

gfw_status_t gfw_out_init(gfw_out_t *o, const gfw_out_cfg_t *cfg, gfw_out_field_t *field)
{
    gfw_status_t st;
    gfw_out_field_t bad = GFW_OUT_FIELD_NONE;
    gfw_ao_t gate;
    gfw_ao_t blade;
    if ((o == NULL) || (cfg == NULL)) {
        st = GFW_E_NULL;
    } else {
        /* built in locals first (gate, then blade, as the Python): a refused init writes nothing */
        st = gfw_ao_init(&gate, &cfg->gate, NULL);
        if (st != GFW_OK) {
            bad = GFW_OUT_FIELD_GATE_SPAN;
        } else {
            st = gfw_ao_init(&blade, &cfg->blade, NULL);
            if (st != GFW_OK) {
                bad = GFW_OUT_FIELD_BLADE_SPAN;
            }
        }
        if (st == GFW_OK) {
            o->ao_gate = gate;
            o->ao_blade = blade;
            gfw_do_init(&o->dout);
            frame_init(&o->tx_rpdo1, GOVERNOR_CAN_FW_RPDO1_ACTUATORS_FRAME_ID,
                       (uint8_t)GOVERNOR_CAN_FW_RPDO1_ACTUATORS_LENGTH);
            frame_init(&o->tx_rpdo2, GOVERNOR_CAN_FW_RPDO2_DIGITAL_OUT_FRAME_ID,
                       (uint8_t)GOVERNOR_CAN_FW_RPDO2_DIGITAL_OUT_LENGTH);
            o->gate_count = 0;
            o->blade_count = 0;
            o->do_bits = 0U;
        }
    }
    if (field != NULL) {
        *field = bad;
    }
    return st;
}

void gfw_out_write(gfw_out_t *o, const gfw_out_law_outputs_t *out, bool governor_fault)
{
    if ((o != NULL) && (out != NULL)) {
        if (o->dout.esd_latched) {
            o->gate_count = gfw_ao_write(&o->ao_gate, GFW_R(0.0));
        } else {
            o->gate_count = gfw_ao_write(&o->ao_gate, out->gate_cmd);
        }
        o->blade_count = gfw_ao_write(&o->ao_blade, out->blade_cmd);
        o->do_bits = gfw_do_write(&o->dout, out->emergency_shutdown, out->speed_relay_95, out->speed_relay_5,
                                  governor_fault, out->ready, out->sync_permit);
    }
}

/* codec.pack_rpdo1: tick & 0xFFFF, the two counts (0..65535 from gfw_ao_write) */
static void pack_rpdo1(gfw_can_frame_t *f, int64_t k, int32_t gate_count, int32_t blade_count)
{
    struct governor_can_fw_rpdo1_actuators_t m;
    m.tick = (uint16_t)((uint64_t)k & (uint64_t)0xFFFFU);
    m.gate_cmd = (uint16_t)((uint32_t)gate_count & 0xFFFFU);
    m.blade_cmd = (uint16_t)((uint32_t)blade_count & 0xFFFFU);
    (void)governor_can_fw_rpdo1_actuators_pack(f->data, &m, (size_t)GOVERNOR_CAN_FW_RPDO1_ACTUATORS_LENGTH);
}

/* codec.pack_rpdo2: tick & 0xFFFF, do & 0xFF (bits 0..5 are the DBC's DO signals, the only ones
 * gfw_do sets), mode & 0xFF, the fault mask */
static void pack_rpdo2(gfw_can_frame_t *f, int64_t k, uint8_t do_bits, int32_t mode, uint32_t fault_mask)
{
    struct governor_can_fw_rpdo2_digital_out_t m;
    const uint32_t d = (uint32_t)do_bits;
    m.tick = (uint16_t)((uint64_t)k & (uint64_t)0xFFFFU);
    m.emergency_shutdown = (uint8_t)(d & 0x01U);
    m.speed_relay95 = (uint8_t)((d >> 1U) & 0x01U);
    m.speed_relay5 = (uint8_t)((d >> 2U) & 0x01U);
    m.governor_fault = (uint8_t)((d >> 3U) & 0x01U);
    m.ready = (uint8_t)((d >> 4U) & 0x01U);
    m.sync_permit = (uint8_t)((d >> 5U) & 0x01U);
    m.governor_mode = (uint8_t)((uint32_t)mode & 0xFFU);
    m.fault_mask = fault_mask;
    (void)governor_can_fw_rpdo2_digital_out_pack(f->data, &m, (size_t)GOVERNOR_CAN_FW_RPDO2_DIGITAL_OUT_LENGTH);
}

void gfw_out_pack(gfw_out_t *o, int64_t k, int32_t mode, uint32_t fault_mask)
{
    if (o != NULL) {
        pack_rpdo1(&o->tx_rpdo1, k, o->gate_count, o->blade_count);
        pack_rpdo2(&o->tx_rpdo2, k, o->do_bits, mode, fault_mask);
    }
}

bool gfw_out_send(const gfw_out_t *o, const gfw_hal_t *hal)
{
    bool ok = false;
    if ((o != NULL) && (hal != NULL) && (hal->can_send != NULL)) {
        ok = hal->can_send(hal->ctx, &o->tx_rpdo1);
        if (ok) {
            ok = hal->can_send(hal->ctx, &o->tx_rpdo2);
        }
    }
    return ok;
}

void gfw_out_force_safe_state(gfw_out_t *o, const gfw_hal_t *hal, int64_t k, int32_t mode, uint32_t fault_mask)
{
    if (o != NULL) {
        const uint8_t do_bits = gfw_do_trip(&o->dout);
        const int32_t gate_count = gfw_ao_write(&o->ao_gate, GFW_R(0.0));
        pack_rpdo1(&o->tx_rpdo1, k, gate_count, o->ao_blade.count);
        pack_rpdo2(&o->tx_rpdo2, k, do_bits, mode, fault_mask);
        if ((hal != NULL) && (hal->can_send != NULL)) {
            (void)hal->can_send(hal->ctx, &o->tx_rpdo1);
            (void)hal->can_send(hal->ctx, &o->tx_rpdo2);
        }
    }
}
