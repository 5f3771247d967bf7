/* gfw_inputs.c -- mirrors governor_fw/hal/inputs.py (input process image: tick tags, duplicates,
 * late and stale frames, the double buffer, the end of the I/O node's burst). Statement for
 * statement the Python's; see the header for what became event bits. */
#include "gfw_inputs.h"

#include <stddef.h>

#include "gfw_faults.h"
#include "gen/governor_can.h"

#define NMT_STOPPED 0x04U

static void record_init(gfw_input_record_t *r)
{
    r->tick = -1;
    r->present = 0U;
    r->di = 0U;
    r->di2 = 0U;
    r->gate = 0U;
    r->blade = 0U;
    r->power = 0U;
    r->head = 0U;
    r->unit_count = 0U;
    r->grid_count = 0U;
    r->power_sp = 0;
    r->freq_sp = 0U;
}

static gfw_input_record_t *back_of(gfw_inputs_t *img)
{
    return &img->buf[(img->front_ix == 0U) ? 1U : 0U];
}

int32_t gfw_tick_distance(uint16_t tag, int64_t k)
{
    /* (tag - k) mod 2^16 in unsigned arithmetic (the Python's & on its unbounded ints) */
    const uint32_t d = (uint32_t)(((uint64_t)tag - (uint64_t)k) & (uint64_t)GFW_TICK_MASK);
    int32_t out;
    if ((d & 0x8000U) != 0U) {
        out = (int32_t)d - 0x10000;
    } else {
        out = (int32_t)d;
    }
    return out;
}

gfw_status_t gfw_inputs_init(gfw_inputs_t *img)
{
    gfw_status_t st = GFW_OK;
    if (img == NULL) {
        st = GFW_E_NULL;
    } else {
        record_init(&img->buf[0]);
        record_init(&img->buf[1]);
        img->front_ix = 0U;
        img->k = -1;
        img->tag = -1;
        img->open = false;
        img->complete = false;
        img->n_frames = 0U;
        img->n_late = 0U;
        img->n_duplicate = 0U;
        img->n_stale = 0U;
        img->n_length = 0U;
        img->n_heartbeat = 0U;
        img->hb_state = -1;
        img->seen_late = 0U;
        img->seen_dup = 0U;
        img->seen_stale = 0U;
        img->seen_length = 0U;
        img->seen_frames = 0U;
        img->frames_this_window = 0U;
        img->n_tpdo = 0U;
        img->seen_tpdo = 0U;
        img->over = false;
        img->in_burst = false;
        img->win_heartbeats = 0U;
        img->n_no_answer = 0U;
        img->echo_known = false;
        img->sync_echoed = false;
        img->peer_stopped = false;
        img->n_peer_back = 0U;
        img->n_stopped = 0U;
    }
    return st;
}

/* -- control-task side ------------------------------------------------------------------------ */
void gfw_inputs_open_window(gfw_inputs_t *img, int64_t k)
{
    gfw_input_record_t *b = back_of(img);
    uint64_t tag;
    b->present = 0U;
    b->tick = k;
    img->k = k;
    tag = (uint64_t)k & (uint64_t)GFW_TICK_MASK;
    img->tag = (int32_t)tag;
    img->complete = false;
    img->open = true;
    img->seen_frames = img->n_frames;
    img->seen_tpdo = img->n_tpdo;
    img->over = false;
    img->in_burst = false;
    img->sync_echoed = false;
    img->win_heartbeats = 0U;
}

uint32_t gfw_inputs_latch(gfw_inputs_t *img)
{
    uint32_t fault = 0U;
    img->open = false;
    img->front_ix = (img->front_ix == 0U) ? 1U : 0U;
    if (img->buf[img->front_ix].present != GFW_PDO_ALL) {
        fault |= GFW_F_INPUT_MISSING;
    }
    if (img->n_late != img->seen_late) {
        fault |= GFW_F_INPUT_LATE;
        img->seen_late = img->n_late;
    }
    if (img->n_duplicate != img->seen_dup) {
        fault |= GFW_F_INPUT_DUPLICATE;
        img->seen_dup = img->n_duplicate;
    }
    if (img->n_stale != img->seen_stale) {
        fault |= GFW_F_INPUT_STALE;
        img->seen_stale = img->n_stale;
    }
    if (img->n_length != img->seen_length) {
        fault |= GFW_F_FRAME_LENGTH;
        img->seen_length = img->n_length;
    }
    img->frames_this_window = img->n_frames - img->seen_frames;
    return fault;
}

const gfw_input_record_t *gfw_inputs_front(const gfw_inputs_t *img)
{
    return &img->buf[img->front_ix];
}

bool gfw_inputs_is_complete(const gfw_inputs_t *img)
{
    return img->complete;
}

bool gfw_inputs_answered(const gfw_inputs_t *img)
{
    return (img->n_tpdo != img->seen_tpdo) || img->complete;
}

bool gfw_inputs_peer_alive(const gfw_inputs_t *img)
{
    return (img->n_heartbeat > 0U) && (!img->peer_stopped);
}

bool gfw_inputs_burst_over(const gfw_inputs_t *img)
{
    return img->complete || img->over;
}

/* -- ISR side ----------------------------------------------------------------------------------- */
static void peer_back(gfw_inputs_t *img)
{
    if (img->peer_stopped) {
        img->peer_stopped = false;
        img->n_peer_back += 1U;
    }
}

static uint32_t end_burst(gfw_inputs_t *img)
{
    uint32_t ev = 0U;
    if (img->open && (!img->over)) {
        img->over = true;
        ev = GFW_IN_EV_WAKE;
    }
    return ev;
}

/* Tick-tag check (inputs.py _accept): the buffer to write, or NULL (frame dropped). */
static gfw_input_record_t *accept(gfw_inputs_t *img, uint16_t tag, uint8_t bit, uint32_t *ev)
{
    gfw_input_record_t *out = NULL;
    img->n_frames += 1U;
    img->n_tpdo += 1U;
    if (img->peer_stopped) {
        peer_back(img);
    }
    if ((img->n_tpdo - img->seen_tpdo) == 1U) {
        *ev |= GFW_IN_EV_PLANT_ALIVE;     /* once per window is enough (a long timeout) */
    }
    if ((int32_t)tag == img->tag) {
        img->in_burst = true;
        if (img->open) {
            gfw_input_record_t *b = back_of(img);
            if ((b->present & bit) != 0U) {
                img->n_duplicate += 1U;
            } else {
                out = b;
            }
        } else {
            const gfw_input_record_t *f = &img->buf[img->front_ix];
            if ((f->tick == img->k) && ((f->present & bit) != 0U)) {
                img->n_duplicate += 1U;
            } else {
                img->n_late += 1U;
            }
        }
    } else if (gfw_tick_distance(tag, img->k) == -1) {
        const gfw_input_record_t *f = &img->buf[img->front_ix];
        if ((f->tick == (img->k - 1)) && ((f->present & bit) != 0U)) {
            img->n_duplicate += 1U;
        } else {
            img->n_late += 1U;
        }
        /* an answer to the previous SYNC: says nothing about this burst */
    } else {
        img->n_stale += 1U;
        img->in_burst = true;   /* the node's answer to this SYNC, with a wrong tag */
    }
    return out;
}

static uint32_t done(gfw_inputs_t *img, gfw_input_record_t *b, uint8_t bit)
{
    uint32_t ev = 0U;
    b->present = (uint8_t)(b->present | bit);
    if (b->present == GFW_PDO_ALL) {
        img->complete = true;
        ev = GFW_IN_EV_WAKE;
    }
    return ev;
}

static uint32_t isr_tpdo1(gfw_inputs_t *img, const uint8_t *data)
{
    struct governor_can_io_tpdo1_analog_t m;
    uint32_t ev = 0U;
    gfw_input_record_t *b;
    (void)governor_can_io_tpdo1_analog_unpack(&m, data, GOVERNOR_CAN_IO_TPDO1_ANALOG_LENGTH);
    b = accept(img, m.tick, GFW_PDO1, &ev);
    if (b != NULL) {
        b->gate = m.gate_stroke;
        b->blade = m.blade_stroke;
        b->power = m.active_power;
        ev |= done(img, b, GFW_PDO1);
    }
    return ev;
}

static uint32_t isr_tpdo2(gfw_inputs_t *img, const uint8_t *data)
{
    struct governor_can_io_tpdo2_unit_freq_head_t m;
    uint32_t ev = 0U;
    gfw_input_record_t *b;
    (void)governor_can_io_tpdo2_unit_freq_head_unpack(&m, data, GOVERNOR_CAN_IO_TPDO2_UNIT_FREQ_HEAD_LENGTH);
    b = accept(img, m.tick, GFW_PDO2, &ev);
    if (b != NULL) {
        b->unit_count = m.unit_freq_count;
        b->head = m.head;
        ev |= done(img, b, GFW_PDO2);
    }
    return ev;
}

static uint32_t isr_tpdo3(gfw_inputs_t *img, const uint8_t *data)
{
    struct governor_can_io_tpdo3_grid_freq_di_t m;
    uint32_t ev = 0U;
    gfw_input_record_t *b;
    (void)governor_can_io_tpdo3_grid_freq_di_unpack(&m, data, GOVERNOR_CAN_IO_TPDO3_GRID_FREQ_DI_LENGTH);
    b = accept(img, m.tick, GFW_PDO3, &ev);
    if (b != NULL) {
        b->grid_count = m.grid_freq_count;
        /* the DI byte, bit for bit (codec.py DI_*: the DBC's eight signals of byte 6) */
        b->di = (uint8_t)((uint32_t)m.gen_breaker_closed | ((uint32_t)m.field_breaker_closed << 1U) |
                          ((uint32_t)m.start_request << 2U) | ((uint32_t)m.stop_request << 3U) |
                          ((uint32_t)m.estop_request << 4U) | ((uint32_t)m.servo_lock_released << 5U) |
                          ((uint32_t)m.control_mode_request << 6U));
        b->di2 = m.estop_reset;
        ev |= done(img, b, GFW_PDO3);
    }
    return ev;
}

static uint32_t isr_tpdo4(gfw_inputs_t *img, const uint8_t *data)
{
    struct governor_can_io_tpdo4_lcu_setpoints_t m;
    uint32_t ev = 0U;
    gfw_input_record_t *b;
    (void)governor_can_io_tpdo4_lcu_setpoints_unpack(&m, data, GOVERNOR_CAN_IO_TPDO4_LCU_SETPOINTS_LENGTH);
    b = accept(img, m.tick, GFW_PDO4, &ev);
    if (b != NULL) {
        b->power_sp = m.power_setpoint;
        b->freq_sp = m.freq_setpoint;
        ev |= done(img, b, GFW_PDO4);
    }
    if (img->in_burst && (gfw_tick_distance(m.tick, img->k) != -1)) {
        ev |= end_burst(img);    /* the last frame of the node's burst for this SYNC */
    }
    return ev;
}

static uint32_t isr_heartbeat(gfw_inputs_t *img, const uint8_t *data)
{
    struct governor_can_io_heartbeat_t m;
    uint32_t ev = GFW_IN_EV_PLANT_ALIVE | GFW_IN_EV_HEARTBEAT;
    (void)governor_can_io_heartbeat_unpack(&m, data, GOVERNOR_CAN_IO_HEARTBEAT_LENGTH);
    img->n_frames += 1U;
    img->n_heartbeat += 1U;
    img->hb_state = (int32_t)m.nmt_state;
    if (m.nmt_state == NMT_STOPPED) {
        img->peer_stopped = true;
        img->n_stopped += 1U;
    } else {
        peer_back(img);
    }
    if ((!img->echo_known) || img->sync_echoed) {
        img->win_heartbeats += 1U;   /* only heartbeats queued after our SYNC(k) */
    }
    if (img->k < 0) {
        ev |= GFW_IN_EV_WAKE;        /* before SYNC(0): the boot waits for this */
    }
    if (img->open && (!img->over)) {
        if (img->in_burst) {
            ev |= end_burst(img);    /* sent after the whole burst */
        } else if ((img->win_heartbeats >= GFW_NO_ANSWER_HEARTBEATS) || (m.nmt_state == NMT_STOPPED)) {
            img->n_no_answer += 1U;
            ev |= end_burst(img);
        } else {
            /* the window goes on */
        }
    }
    return ev;
}

uint32_t gfw_inputs_rx(gfw_inputs_t *img, uint32_t can_id, const uint8_t *data, uint8_t dlc)
{
    uint32_t ev = 0U;
    uint32_t want;
    switch (can_id) {
    case GOVERNOR_CAN_IO_TPDO1_ANALOG_FRAME_ID:
        want = GOVERNOR_CAN_IO_TPDO1_ANALOG_LENGTH;
        break;
    case GOVERNOR_CAN_IO_TPDO2_UNIT_FREQ_HEAD_FRAME_ID:
        want = GOVERNOR_CAN_IO_TPDO2_UNIT_FREQ_HEAD_LENGTH;
        break;
    case GOVERNOR_CAN_IO_TPDO3_GRID_FREQ_DI_FRAME_ID:
        want = GOVERNOR_CAN_IO_TPDO3_GRID_FREQ_DI_LENGTH;
        break;
    case GOVERNOR_CAN_IO_TPDO4_LCU_SETPOINTS_FRAME_ID:
        want = GOVERNOR_CAN_IO_TPDO4_LCU_SETPOINTS_LENGTH;
        break;
    case GOVERNOR_CAN_IO_HEARTBEAT_FRAME_ID:
        want = GOVERNOR_CAN_IO_HEARTBEAT_LENGTH;
        break;
    default:
        want = 0U;
        break;
    }
    if (want == 0U) {
        ev = GFW_IN_EV_NOT_MINE;
    } else if (((uint32_t)dlc != want) || (data == NULL)) {
        /* inputs.py bad_length: discarded and flagged, and that is all (not known to come from
         * the node: it neither ends the wait, nor counts as a sign of life) */
        img->n_length += 1U;
    } else if (can_id == GOVERNOR_CAN_IO_TPDO1_ANALOG_FRAME_ID) {
        ev = isr_tpdo1(img, data);
    } else if (can_id == GOVERNOR_CAN_IO_TPDO2_UNIT_FREQ_HEAD_FRAME_ID) {
        ev = isr_tpdo2(img, data);
    } else if (can_id == GOVERNOR_CAN_IO_TPDO3_GRID_FREQ_DI_FRAME_ID) {
        ev = isr_tpdo3(img, data);
    } else if (can_id == GOVERNOR_CAN_IO_TPDO4_LCU_SETPOINTS_FRAME_ID) {
        ev = isr_tpdo4(img, data);
    } else {
        ev = isr_heartbeat(img, data);
    }
    return ev;
}

void gfw_inputs_own_frame(gfw_inputs_t *img, uint32_t can_id, const uint8_t *data, uint8_t dlc)
{
    struct governor_can_sync_t m;
    img->echo_known = true;
    if ((can_id == GOVERNOR_CAN_SYNC_FRAME_ID) && (data != NULL)) {
        if (governor_can_sync_unpack(&m, data, (size_t)dlc) == 0) {
            if ((int64_t)m.sync_tick == img->k) {
                img->sync_echoed = true;
            }
        }
    }
}
