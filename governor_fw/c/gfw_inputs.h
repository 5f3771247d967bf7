/* gfw_inputs.h -- mirrors governor_fw/hal/inputs.py: the input process image, the receive ISR of
 * the I/O node's TPDOs with a double buffer, the tick-tag checks and the end-of-burst rules.
 *
 * Per tick k the application calls gfw_inputs_open_window(k) (before sending SYNC(k)), waits
 * until gfw_inputs_burst_over() (lockstep) or its window closes (realtime), then
 * gfw_inputs_latch() swaps the buffers: the control task reads gfw_inputs_front() (a consistent
 * set for tick k) while the receive ISR only ever writes the back buffer. open_window and latch
 * must run with the CAN receive interrupt disabled (the HAL's critical section); gfw_inputs_rx
 * and gfw_inputs_own_frame run in the receive ISR.
 *
 * The ISR checks each frame's length and tick tag (k mod 2^16, compared wrap-safe):
 *   tag == k, window open, first copy            -> stored in the back buffer
 *   tag == k, copy already stored                -> duplicate (dropped, first copy kept)
 *   tag == k after the window closed, or k - 1   -> late (dropped; or duplicate of the kept copy)
 *   any other tag                                -> stale (dropped)
 *   a known identifier with a wrong length       -> counted (FRAME_LENGTH), nothing else
 * Counters are cumulative; latch turns their increments since the previous latch into this
 * tick's fault bits (gfw_faults.h). The end-of-burst rules (a TPDO4-id frame of this burst, an
 * I/O-node heartbeat after a frame of the burst, NO_ANSWER_HEARTBEATS heartbeats and no TPDO, a
 * "stopped" heartbeat) and the NMT "stopped" / back rules are the Python module's, word for word
 * (its docstring explains each).
 *
 * No time here: what the Python does to its software timers and its interrupt controller, the C
 * returns as event bits (GFW_IN_EV_*) for the HAL to act on. Besides them, the application starts
 * the plant timer at open_window when it is not running, and clears its wake flag there (the
 * Python open_window does both).
 *
 * Frames are decoded by the codec generated from configs/governor.dbc (included as
 * "gen/governor_can.h": governor_fw/c/ is the one include path). Of TPDO3 byte 7 only bit 0
 * (EstopReset) is a DBC signal: di2 holds that bit (the Python keeps the raw byte and uses only
 * that bit).
 */
#ifndef GFW_INPUTS_H
#define GFW_INPUTS_H

#include "gfw_types.h"

#define GFW_PDO1    ((uint8_t)1U)   /* TPDO1: gate, blade, power */
#define GFW_PDO2    ((uint8_t)2U)   /* TPDO2: unit frequency capture, head */
#define GFW_PDO3    ((uint8_t)4U)   /* TPDO3: grid frequency capture, DI */
#define GFW_PDO4    ((uint8_t)8U)   /* TPDO4: LCU set points */
#define GFW_PDO_ALL ((uint8_t)15U)

#define GFW_NO_ANSWER_HEARTBEATS 3U   /* heartbeats without a TPDO after SYNC(k): burst not sent */
#define GFW_TICK_MASK 0xFFFFU

/* Event bits returned by the ISR entries: what the HAL does next. */
#define GFW_IN_EV_WAKE        ((uint32_t)1U << 0)  /* wake the super-loop (pic.wake) */
#define GFW_IN_EV_PLANT_ALIVE ((uint32_t)1U << 1)  /* restart the plant timer */
#define GFW_IN_EV_HEARTBEAT   ((uint32_t)1U << 2)  /* restart the heartbeat consumer timer */
#define GFW_IN_EV_NOT_MINE    ((uint32_t)1U << 3)  /* not an identifier of the image (the caller counts it) */

/* Raw counts of one tick as received (one buffer of the double buffer; inputs.py InputRecord). */
typedef struct {
    int64_t tick;          /* k of the window that wrote it, -1 before the first */
    uint8_t present;       /* GFW_PDO* bits received */
    uint8_t di;            /* TPDO3 byte 6, DI bits (codec.py DI_*) */
    uint8_t di2;           /* TPDO3 byte 7 bit 0, emergency-stop reset */
    uint16_t gate;         /* A/D counts */
    uint16_t blade;
    uint16_t power;
    uint16_t head;
    uint32_t unit_count;   /* frequency capture counts */
    uint32_t grid_count;
    int16_t power_sp;      /* Q2.14 pu */
    uint16_t freq_sp;      /* Q1.15 pu */
} gfw_input_record_t;

/* The image (inputs.py InputImage without its timers and interrupt controller). State only: it
 * has no configuration. Counters are modulo 2^32 (only their differences are used). */
typedef struct {
    gfw_input_record_t buf[2];
    uint8_t front_ix;         /* buf[front_ix] is the front (control task), the other the back (ISR) */
    int64_t k;                /* the window's tick, -1 before the first */
    int32_t tag;              /* k mod 2^16, -1 before the first window */
    bool open;
    bool complete;
    uint32_t n_frames;        /* valid I/O-node frames of any kind (incl. heartbeats) */
    uint32_t n_late;
    uint32_t n_duplicate;
    uint32_t n_stale;
    uint32_t n_length;
    uint32_t n_heartbeat;
    int32_t hb_state;         /* the last heartbeat's NMT state, -1 before the first */
    uint32_t seen_late;
    uint32_t seen_dup;
    uint32_t seen_stale;
    uint32_t seen_length;
    uint32_t seen_frames;
    uint32_t frames_this_window;
    uint32_t n_tpdo;          /* TPDO-id frames of any tag (right length) */
    uint32_t seen_tpdo;
    bool over;                /* lockstep: the node's burst of this window is over */
    bool in_burst;            /* a frame of this window's burst came (not a late one of k - 1) */
    uint32_t win_heartbeats;  /* I/O-node heartbeats since open_window (counted ones) */
    uint32_t n_no_answer;     /* windows closed by the no-answer heartbeat rule */
    bool echo_known;          /* the bus hands our own frames back */
    bool sync_echoed;         /* ... and the echo of this window's SYNC(k) came */
    bool peer_stopped;        /* the node's last word was NMT "stopped" */
    uint32_t n_peer_back;     /* times a stopped node was taken up again */
    uint32_t n_stopped;       /* "stopped" heartbeats received */
} gfw_inputs_t;

/* Signed distance tag - (k mod 2^16) in -32768..32767 (codec.py tick_distance). Any time. */
int32_t gfw_tick_distance(uint16_t tag, int64_t k);

/* The image as the Python constructs it (both buffers empty, tick -1, no window). Boot time,
 * before the receive interrupt is enabled. GFW_E_NULL for a NULL record. */
gfw_status_t gfw_inputs_init(gfw_inputs_t *img);

/* Receive ISR: one frame (identifier, data, length in bytes). TPDO1..4 and the I/O-node heartbeat
 * are checked and taken or dropped as the module says; any other identifier returns
 * GFW_IN_EV_NOT_MINE and changes nothing. Returns the GFW_IN_EV_* bits. `data` may be NULL only
 * with dlc 0. */
uint32_t gfw_inputs_rx(gfw_inputs_t *img, uint32_t can_id, const uint8_t *data, uint8_t dlc);

/* Receive ISR: our own frame handed back by a bus that echoes (inputs.py own_frame); the echo of
 * SYNC(k) of this window marks where the answer to it begins. */
void gfw_inputs_own_frame(gfw_inputs_t *img, uint32_t can_id, const uint8_t *data, uint8_t dlc);

/* Open the window of tick k (k >= 0, increasing) before SYNC(k) goes out; critical section. */
void gfw_inputs_open_window(gfw_inputs_t *img, int64_t k);

/* Close the window, swap the buffers; returns the fault bits of this tick (INPUT_MISSING,
 * INPUT_LATE, INPUT_DUPLICATE, INPUT_STALE, FRAME_LENGTH). Critical section; the control task
 * then reads gfw_inputs_front(). */
uint32_t gfw_inputs_latch(gfw_inputs_t *img);

/* The front buffer (the set of the last latched tick). */
const gfw_input_record_t *gfw_inputs_front(const gfw_inputs_t *img);

/* All four TPDOs of this window are in. */
bool gfw_inputs_is_complete(const gfw_inputs_t *img);

/* Any TPDO (whatever its tag) arrived since open_window, or the set is complete. */
bool gfw_inputs_answered(const gfw_inputs_t *img);

/* Boot: the I/O node's heartbeat was heard and its last word was not "stopped". */
bool gfw_inputs_peer_alive(const gfw_inputs_t *img);

/* Lockstep: the set of this window is complete or will not complete. */
bool gfw_inputs_burst_over(const gfw_inputs_t *img);

#endif /* GFW_INPUTS_H */
