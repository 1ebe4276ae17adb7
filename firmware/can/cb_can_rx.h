/**
 * @file cb_can_rx.h
 * @brief Receive-side validator: one object per (bus, role). It decodes every received frame
 *        into a temporary, checks it completely, and hands it to the caller only if the whole
 *        frame is valid. Bad frames are counted per reason (cb_can_reject_t), remembered
 *        (last reason / ID / time) and never applied.
 *
 * Checks, in this order (the first failing one is the reason counted):
 *   1. ID: a CB frame that this role consumes on this bus (UNKNOWN_ID otherwise). Frames this
 *      role legitimately sees but does not consume (other boards' states on a board, the
 *      WBC's own commands on the WBC) are IGNORED, not rejected.
 *   2. FORMAT (CAN FD flag, RTR/error frame), LENGTH (payload length), CRC (the frame's E2E
 *      Profile 5 CRC over the payload and the data ID, cb_can_frames.h), FORMAT (reserved bits).
 *   3. STALE: now_us - frame_t_us > max_age_us (when max_age_us > 0).
 *   4. Sequence counter per source (8 bit, wrapping; the E2E counter): delta = seq - last
 *      (mod 256); 0 -> DUPLICATE; 1..CB_CAN_E2E_MAX_DELTA -> accepted, delta-1 counted as
 *      lost; anything else is a jump -> OUT_OF_ORDER, never applied: it is remembered as
 *      pending (if the rest of the frame is valid), and only a frame that follows the pending
 *      one by 1..CB_CAN_E2E_MAX_DELTA commits the new count (counted in resyncs). So a single
 *      bad counter costs one frame, not the next 64 (the old rule accepted a jump of 1..127).
 *      The first frame of a source, or one after the source was silent for resync_us, is
 *      accepted as a new start (counted in resyncs).
 *   5. NAN (reserved raw value) and RANGE (unknown mode, value outside the limits table).
 *      Commands: limits of the joint (model limits); states: widened plausibility limits.
 *
 * Pure C, no heap, no I/O. Time is an argument.
 */
#ifndef CB_CAN_RX_H
#define CB_CAN_RX_H

#include <stdint.h>

#include "can/cb_can_frames.h"

/** Who receives: the WBC consumes state frames, a joint board consumes command frames. */
typedef enum {
    CB_CAN_ROLE_WBC = 0,
    CB_CAN_ROLE_BOARD = 1,
} cb_can_role_t;

/** Accepted range of one joint's values (SI). Symmetric bounds are magnitudes. */
typedef struct {
    float q_min_rad, q_max_rad;
    float dq_max_rad_s;
    float tau_max_Nm;
    float rod_force_max_N;
} cb_can_joint_limits_t;

/** Widening of the model limits for measured values (plausibility, not control limits). */
#define CB_CAN_STATE_Q_MARGIN_RAD 0.2f
#define CB_CAN_STATE_DQ_FACTOR 3.0f
#define CB_CAN_STATE_TAU_FACTOR 2.0f
/** Rod force plausibility: this factor times supply pressure times the full bore area. */
#define CB_CAN_STATE_FORCE_FACTOR 1.5f
/** Default max frame age and resync silence (in WBC periods). */
#define CB_CAN_DEFAULT_MAX_AGE_US (5 * CB_WBC_PERIOD_US)
#define CB_CAN_DEFAULT_RESYNC_US (100 * CB_WBC_PERIOD_US)

typedef struct {
    int bus;
    cb_can_role_t role;
    int64_t max_age_us; /**< <= 0 disables the STALE check */
    int64_t resync_us;  /**< <= 0: a source never resynchronises after its first frame */
    cb_can_joint_limits_t cmd_limits[CB_N_JOINTS];
    cb_can_joint_limits_t state_limits[CB_N_JOINTS];
} cb_can_rx_config_t;

typedef struct {
    uint32_t accepted;
    uint32_t ignored;
    uint32_t lost;    /**< frames missing according to sequence gaps */
    uint32_t resyncs; /**< sources (re)started */
    uint32_t rejected_total;
    uint32_t rejected[CB_CAN_REJ_COUNT];
    cb_can_reject_t last_reason;
    uint32_t last_reject_id;
    int64_t last_reject_t_us;
} cb_can_rx_stats_t;

typedef struct {
    uint8_t valid;
    uint8_t seq;
    uint8_t pending;     /**< a jump frame awaits confirmation */
    uint8_t pending_seq; /**< its counter */
    int64_t t_us;        /**< receive time (now_us) of the last accepted frame */
} cb_can_rx_source_t;

typedef struct {
    cb_can_rx_config_t cfg;
    cb_can_rx_source_t src[CB_CAN_SLOTS_PER_BUS]; /**< WBC: per slot; board: src[0] */
    cb_can_rx_stats_t stats;
} cb_can_rx_t;

typedef enum { CB_CAN_MSG_CMD = 1, CB_CAN_MSG_STATE = 2 } cb_can_msg_kind_t;

/** An accepted message. */
typedef struct {
    cb_can_msg_kind_t kind;
    int bus;
    int joint;    /**< state: the sending joint board; cmd: -1 */
    int64_t t_us; /**< frame timestamp */
    cb_can_cmd_t cmd;
    cb_can_state_t state;
} cb_can_msg_t;

#define CB_CAN_RX_ACCEPTED 1
#define CB_CAN_RX_IGNORED 0

/** Fills the default limits (from cb_joints / cb_actuators in cb_model.h) and timings. */
int cb_can_rx_default_config(cb_can_rx_config_t *cfg, int bus, cb_can_role_t role);
/** Validates cfg and zeroes the state. @return CB_OK or CB_ERR_ARG. */
int cb_can_rx_init(cb_can_rx_t *rx, const cb_can_rx_config_t *cfg);
/** Validates one received frame. Call for every frame the port returns.
 *  @return CB_CAN_RX_ACCEPTED (1, *out written), CB_CAN_RX_IGNORED (0), CB_ERR_FRAME (the
 *  frame was rejected; reason in rx->stats.last_reason and *why when not NULL; *out untouched),
 *  CB_ERR_ARG. */
int cb_can_rx_process(cb_can_rx_t *rx, const cb_can_frame_t *f, int64_t frame_t_us, int64_t now_us,
                      cb_can_msg_t *out, cb_can_reject_t *why);

#endif /* CB_CAN_RX_H */
