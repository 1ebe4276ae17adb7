/**
 * @file cm_replay.h
 * @brief Record format of the joint-board golden vectors (tests/mcu, docs/mcu.md): the input
 *        stream the QEMU board replays (sensor samples and received CAN frames per tick) and
 *        the output trace every image writes (jctl output, status, state frame, validator
 *        counters). Fixed little-endian layout, packed field by field, so the x86-64 host and
 *        the Cortex-M image read and write the same bytes. Header-only, no I/O.
 */
#ifndef CM_REPLAY_H
#define CM_REPLAY_H

#include <stdint.h>
#include <string.h>

#include "can/cb_can_frames.h"
#include "joint/jboard.h"
#include "port/cb_board_joint.h"

#define CM_REPLAY_MAGIC_IN "CBJGIN01"
#define CM_REPLAY_MAGIC_OUT "CBJGOUT1"
#define CM_REPLAY_HDR_LEN 16 /* magic[8], u32 joint, u32 reserved */
#define CM_REPLAY_MAX_FRAMES 4
#define CM_REPLAY_IN_FIXED                                                                         \
    32 /* i64 t_us, i32 enc, f32 force, pa, pb, u8 has_p, n_frames, 2 pad, u32 pad */
#define CM_REPLAY_FRAME_LEN 80 /* i64 t_us + the 72-byte cb_can_frame_t */
#define CM_REPLAY_IN_MAX (CM_REPLAY_IN_FIXED + CM_REPLAY_MAX_FRAMES * CM_REPLAY_FRAME_LEN)
#define CM_REPLAY_OUT_LEN (52 + CB_CAN_STATE_LEN) /* 68 with the 16-byte E2E state frame */

_Static_assert(sizeof(cb_can_frame_t) == 72, "cb_can_frame_t is 72 bytes with no padding");

/** One tick of board input. */
typedef struct {
    int64_t t_us;
    int32_t encoder_counts;
    float rod_force_N, p_a_Pa, p_b_Pa;
    uint8_t has_pressure;
    uint8_t n_frames;
    int64_t frame_t_us[CM_REPLAY_MAX_FRAMES];
    cb_can_frame_t frame[CM_REPLAY_MAX_FRAMES];
} cm_replay_in_t;

/** One tick of board output. */
typedef struct {
    float valve_current_A, q_rad, dq_rad_s, tau_meas_Nm, force_des_N, force_meas_N;
    uint32_t faults, flags;
    uint8_t active;
    int8_t status;
    uint8_t state_sent; /**< 1: a state frame went out this tick (id, data below) */
    uint32_t rx_accepted, rx_rejected, rx_ignored;
    uint32_t state_id;
    uint8_t state_data[CB_CAN_STATE_LEN];
} cm_replay_out_t;

static inline void cm_put(uint8_t *p, unsigned *o, const void *v, unsigned n)
{
    memcpy(p + *o, v, n);
    *o += n;
}
static inline void cm_get(const uint8_t *p, unsigned *o, void *v, unsigned n)
{
    memcpy(v, p + *o, n);
    *o += n;
}

/** Bytes of the record starting at p (needs CM_REPLAY_IN_FIXED bytes), 0 if malformed. */
static inline unsigned cm_replay_in_len(const uint8_t *p)
{
    const uint8_t n = p[25];
    return n > CM_REPLAY_MAX_FRAMES ? 0u : (unsigned)(CM_REPLAY_IN_FIXED + n * CM_REPLAY_FRAME_LEN);
}

static inline unsigned cm_replay_pack_in(const cm_replay_in_t *r, uint8_t *p)
{
    unsigned o = 0;
    const uint8_t pad[6] = {0};
    cm_put(p, &o, &r->t_us, 8);
    cm_put(p, &o, &r->encoder_counts, 4);
    cm_put(p, &o, &r->rod_force_N, 4);
    cm_put(p, &o, &r->p_a_Pa, 4);
    cm_put(p, &o, &r->p_b_Pa, 4);
    cm_put(p, &o, &r->has_pressure, 1);
    cm_put(p, &o, &r->n_frames, 1);
    cm_put(p, &o, pad, 6);
    for (unsigned k = 0; k < r->n_frames && k < CM_REPLAY_MAX_FRAMES; ++k) {
        cm_put(p, &o, &r->frame_t_us[k], 8);
        cm_put(p, &o, &r->frame[k], sizeof(cb_can_frame_t));
    }
    return o;
}

static inline unsigned cm_replay_unpack_in(const uint8_t *p, cm_replay_in_t *r)
{
    unsigned o = 0;
    cm_get(p, &o, &r->t_us, 8);
    cm_get(p, &o, &r->encoder_counts, 4);
    cm_get(p, &o, &r->rod_force_N, 4);
    cm_get(p, &o, &r->p_a_Pa, 4);
    cm_get(p, &o, &r->p_b_Pa, 4);
    cm_get(p, &o, &r->has_pressure, 1);
    cm_get(p, &o, &r->n_frames, 1);
    o += 6;
    if (r->n_frames > CM_REPLAY_MAX_FRAMES) {
        return 0;
    }
    for (unsigned k = 0; k < r->n_frames; ++k) {
        cm_get(p, &o, &r->frame_t_us[k], 8);
        cm_get(p, &o, &r->frame[k], sizeof(cb_can_frame_t));
    }
    return o;
}

static inline void cm_replay_pack_out(const cm_replay_out_t *r, uint8_t *p)
{
    unsigned o = 0;
    memset(p, 0, CM_REPLAY_OUT_LEN);
    cm_put(p, &o, &r->valve_current_A, 4);
    cm_put(p, &o, &r->q_rad, 4);
    cm_put(p, &o, &r->dq_rad_s, 4);
    cm_put(p, &o, &r->tau_meas_Nm, 4);
    cm_put(p, &o, &r->force_des_N, 4);
    cm_put(p, &o, &r->force_meas_N, 4);
    cm_put(p, &o, &r->faults, 4);
    cm_put(p, &o, &r->flags, 4);
    cm_put(p, &o, &r->active, 1);
    cm_put(p, &o, &r->status, 1);
    cm_put(p, &o, &r->state_sent, 1);
    o += 1;
    cm_put(p, &o, &r->rx_accepted, 4);
    cm_put(p, &o, &r->rx_rejected, 4);
    cm_put(p, &o, &r->rx_ignored, 4);
    cm_put(p, &o, &r->state_id, 4);
    cm_put(p, &o, r->state_data, CB_CAN_STATE_LEN);
}

static inline void cm_replay_unpack_out(const uint8_t *p, cm_replay_out_t *r)
{
    unsigned o = 0;
    cm_get(p, &o, &r->valve_current_A, 4);
    cm_get(p, &o, &r->q_rad, 4);
    cm_get(p, &o, &r->dq_rad_s, 4);
    cm_get(p, &o, &r->tau_meas_Nm, 4);
    cm_get(p, &o, &r->force_des_N, 4);
    cm_get(p, &o, &r->force_meas_N, 4);
    cm_get(p, &o, &r->faults, 4);
    cm_get(p, &o, &r->flags, 4);
    cm_get(p, &o, &r->active, 1);
    cm_get(p, &o, &r->status, 1);
    cm_get(p, &o, &r->state_sent, 1);
    o += 1;
    cm_get(p, &o, &r->rx_accepted, 4);
    cm_get(p, &o, &r->rx_rejected, 4);
    cm_get(p, &o, &r->rx_ignored, 4);
    cm_get(p, &o, &r->state_id, 4);
    cm_get(p, &o, r->state_data, CB_CAN_STATE_LEN);
}

/** The output record of one tick of board b (status of jboard_step; state frame sf if one
 *  was sent this tick, else NULL). */
static inline void cm_replay_out_fill(cm_replay_out_t *o, const jboard_t *b, cb_status_t status,
                                      const cb_can_frame_t *sf)
{
    memset(o, 0, sizeof(*o));
    o->valve_current_A = b->out.valve_current_A;
    o->q_rad = b->out.q_rad;
    o->dq_rad_s = b->out.dq_rad_s;
    o->tau_meas_Nm = b->out.tau_meas_Nm;
    o->force_des_N = b->out.force_des_N;
    o->force_meas_N = b->out.force_meas_N;
    o->faults = b->out.faults;
    o->flags = b->out.flags;
    o->active = b->out.active;
    o->status = (int8_t)status;
    o->rx_accepted = b->rx.stats.accepted;
    o->rx_rejected = b->rx.stats.rejected_total;
    o->rx_ignored = b->rx.stats.ignored;
    if (sf != NULL) {
        o->state_sent = 1;
        o->state_id = sf->can_id;
        memcpy(o->state_data, sf->data, CB_CAN_STATE_LEN);
    }
}

/** The same from the board interface's output (the replay board, cb_board_joint_output). */
static inline void cm_replay_out_from_board(cm_replay_out_t *o, const cb_board_joint_out_t *b,
                                            const cb_can_frame_t *sf)
{
    memset(o, 0, sizeof(*o));
    o->valve_current_A = b->valve_current_A;
    o->q_rad = b->q_rad;
    o->dq_rad_s = b->dq_rad_s;
    o->tau_meas_Nm = b->tau_meas_Nm;
    o->force_des_N = b->force_des_N;
    o->force_meas_N = b->force_meas_N;
    o->faults = b->faults;
    o->flags = b->flags;
    o->active = b->active;
    o->status = b->status;
    o->rx_accepted = b->rx_accepted;
    o->rx_rejected = b->rx_rejected;
    o->rx_ignored = b->rx_ignored;
    if (sf != NULL) {
        o->state_sent = 1;
        o->state_id = sf->can_id;
        memcpy(o->state_data, sf->data, CB_CAN_STATE_LEN);
    }
}

#endif /* CM_REPLAY_H */
