/**
 * @file cb_can_frames.h
 * @brief CB robot CAN FD network: bus map, IDs and the codec of the command and state frames
 *        (layout in docs/can.md, machine-readable in proto/cb.dbc).
 *
 * Pure C: no heap, no I/O, no clock, no OS header. Frames are the project's own cb_can_frame_t
 * (below): the wire record of the codec, the vbus ring and the MCU mailbox. It has the field
 * layout of Linux `cb_can_frame_t`; port/socketcan converts between the two.
 *
 * Network: 5 buses (one per limb, torso and neck share one), CAN FD 1 Mbit/s arbitration /
 * 10 Mbit/s data, every frame every CB_WBC_PERIOD_US:
 *  - WBC -> boards: one packed command frame per bus, ID CB_CAN_CMD_ID_BASE + bus, 48 bytes,
 *    7 joint slots (mode, tau_des, q_des, dq_des) and one sequence counter.
 *  - board -> WBC: one state frame per joint, ID CB_CAN_STATE_ID_BASE + joint, 16 bytes
 *    (seq, mode, fault bits, q, dq, tau, rod force).
 * Every frame carries an AUTOSAR E2E Profile 5 header (docs/can.md "End-to-end protection"):
 * bytes 0-1 a CRC-16/CCITT-FALSE over bytes 2..len-1 and the data ID (the CAN ID), byte 2 the
 * sequence counter. The encoders seal it, the decoders check it first (CB_CAN_REJ_CRC).
 *
 * Values are float (single precision) so the same codec builds into the joint image
 * (-Wdouble-promotion); the WBC assigns its doubles.
 */
#ifndef CB_CAN_FRAMES_H
#define CB_CAN_FRAMES_H

#include <stdint.h>

#include "cb_config.h"
#include "cb_status.h"

/* ---- the frame record ------------------------------------------------------------------- */
/** can_id bits (the values SocketCAN uses, so traces and candump read the same). */
#define CB_CAN_EFF_FLAG 0x80000000u /**< extended (29-bit) identifier */
#define CB_CAN_RTR_FLAG 0x40000000u /**< remote transmission request */
#define CB_CAN_ERR_FLAG 0x20000000u /**< error frame */
#define CB_CAN_SFF_MASK 0x000007FFu /**< standard (11-bit) identifier */
#define CB_CAN_EFF_MASK 0x1FFFFFFFu /**< extended (29-bit) identifier */
#define CB_CAN_ERR_MASK 0x1FFFFFFFu /**< error class bits of an error frame */
/** flags bits */
#define CB_CAN_FL_BRS 0x01u   /**< CAN FD bit-rate switch */
#define CB_CAN_FL_ESI 0x02u   /**< CAN FD error state indicator */
#define CB_CAN_FL_FDF 0x04u   /**< CAN FD frame (set on every FD frame the ports hand out) */
#define CB_CAN_MAX_DLEN 8     /**< classic CAN payload */
#define CB_CAN_FD_MAX_DLEN 64 /**< CAN FD payload */

/** One CAN / CAN FD frame. Payload bytes past `len` are zero in frames the codec writes. */
typedef struct {
    uint32_t can_id; /**< identifier | CB_CAN_EFF_FLAG / _RTR_FLAG / _ERR_FLAG */
    uint8_t len;     /**< payload length in bytes, 0..64 */
    uint8_t flags;   /**< CB_CAN_FL_* */
    uint8_t res0, res1;
    uint8_t data[CB_CAN_FD_MAX_DLEN];
} cb_can_frame_t;

/** Buses, in index order. Default interface names are "vcan0".."vcan4". */
typedef enum {
    CB_CAN_BUS_R_LEG = 0,
    CB_CAN_BUS_L_LEG = 1,
    CB_CAN_BUS_TORSO_NECK = 2,
    CB_CAN_BUS_R_ARM = 3,
    CB_CAN_BUS_L_ARM = 4,
} cb_can_bus_t;
/* Bus count, slots per bus, IDs (command frame of bus b: CB_CAN_CMD_ID_BASE + b, state frame
 * of joint j: CB_CAN_STATE_ID_BASE + j), payload lengths, bit rates, every signal's start
 * bit, length and scale, and the bus map: generated from the one description of the network,
 * tools/can/cb_can_layout.py (which also generates proto/cb.dbc), into build/gen. */
#include "cb_can_layout.h"

/* Wire scaling (physical = raw * scale). The most negative raw value of each signed field is
 * reserved for "not a number": the encoder never produces it, receivers reject it. */
#define CB_CAN_TAU_SCALE_NM CB_CAN_CMD_SLOT_TAUDES_SCALE  /**< int16, tau_des and measured tau */
#define CB_CAN_QDES_SCALE_RAD CB_CAN_CMD_SLOT_QDES_SCALE  /**< int16, command q_des */
#define CB_CAN_DQ_SCALE_RAD_S CB_CAN_CMD_SLOT_DQDES_SCALE /**< int16, dq_des and measured dq */
#define CB_CAN_Q_SCALE_RAD CB_CAN_STATE_Q_SCALE           /**< int24, measured q */
#define CB_CAN_FORCE_SCALE_N CB_CAN_STATE_RODFORCE_SCALE  /**< int16, measured rod force */

/** Joint control mode (4 bits on the wire; 5..15 are invalid). */
typedef enum {
    CB_CAN_MODE_OFF = 0,          /**< valve closed / zero current */
    CB_CAN_MODE_TORQUE = 1,       /**< track tau_des (the paper's mode) */
    CB_CAN_MODE_POSITION = 2,     /**< track q_des, dq_des */
    CB_CAN_MODE_VELOCITY = 3,     /**< track dq_des */
    CB_CAN_MODE_CLEAR_FAULTS = 4, /**< clear latched faults, then OFF */
} cb_can_mode_t;

/** State frame fault bits (12 bits on the wire). */
enum {
    CB_CAN_FAULT_ENCODER = 1u << 0,
    CB_CAN_FAULT_FORCE_SENSOR = 1u << 1,
    CB_CAN_FAULT_VALVE = 1u << 2,
    CB_CAN_FAULT_POS_LIMIT = 1u << 3,
    CB_CAN_FAULT_VEL_LIMIT = 1u << 4,
    CB_CAN_FAULT_TAU_LIMIT = 1u << 5,
    CB_CAN_FAULT_CMD_TIMEOUT = 1u << 6,
    CB_CAN_FAULT_CMD_INVALID = 1u << 7,
    CB_CAN_FAULT_OVER_TEMP = 1u << 8,
    CB_CAN_FAULT_SUPPLY_PRESSURE = 1u << 9,
    CB_CAN_FAULT_WATCHDOG = 1u << 10,
    CB_CAN_FAULT_LATCHED = 1u << 11,
};
#define CB_CAN_FAULT_MASK 0x0FFFu

/** Why a received frame was rejected (counted per reason by the validator, cb_can_rx.h). */
typedef enum {
    CB_CAN_REJ_UNKNOWN_ID = 0, /**< not a CB ID, not on this bus, extended ID */
    CB_CAN_REJ_FORMAT,         /**< classic (non-FD) frame, RTR/error frame, reserved bits set */
    CB_CAN_REJ_LENGTH,         /**< payload length differs from the frame's layout */
    CB_CAN_REJ_STALE,          /**< timestamp older than the configured max age */
    CB_CAN_REJ_DUPLICATE,      /**< same sequence counter as the last accepted frame */
    CB_CAN_REJ_OUT_OF_ORDER,   /**< sequence counter behind the last accepted frame */
    CB_CAN_REJ_NAN,            /**< reserved "not a number" raw value */
    CB_CAN_REJ_RANGE,          /**< unknown mode or a value outside its configured limits */
    CB_CAN_REJ_CRC,            /**< E2E CRC mismatch (checked right after LENGTH) */
    CB_CAN_REJ_COUNT
} cb_can_reject_t;

/** Command for one joint (SI units). */
typedef struct {
    cb_can_mode_t mode;
    float tau_des_Nm;
    float q_des_rad;
    float dq_des_rad_s;
} cb_can_joint_cmd_t;

/** Command frame of one bus: slot k is joint cb_can_joint_of_slot(bus, k). Unused slots
 *  (torso_neck slot 6) must be all zero / OFF. */
typedef struct {
    uint8_t seq;
    cb_can_joint_cmd_t slot[CB_CAN_SLOTS_PER_BUS];
} cb_can_cmd_t;

/** State of one joint board (SI units). */
typedef struct {
    uint8_t seq;
    cb_can_mode_t mode; /**< active mode */
    uint16_t faults;    /**< CB_CAN_FAULT_* bits */
    float q_rad;
    float dq_rad_s;
    float tau_Nm;
    float rod_force_N;
} cb_can_state_t;

/* ---- bus map ---------------------------------------------------------------------------- */
/** Bus of joint j (firmware order), or CB_ERR_ARG. */
int cb_can_bus_of_joint(int joint);
/** Slot of joint j in its bus's command frame, or CB_ERR_ARG. */
int cb_can_slot_of_joint(int joint);
/** Joint in slot `slot` of bus `bus`, or -1 for an unused slot / bad argument. */
int cb_can_joint_of_slot(int bus, int slot);
/** Number of joints on a bus (0 for a bad bus). */
int cb_can_bus_n_joints(int bus);
/** Short bus name ("r_leg", ..., "l_arm"), or "?" */
const char *cb_can_bus_name(int bus);
/** Frame IDs. */
uint32_t cb_can_cmd_id(int bus);
uint32_t cb_can_state_id(int joint);
/** Short mode name ("torque") / reject reason name ("DUPLICATE"). Never NULL. */
const char *cb_can_mode_str(int mode);
const char *cb_can_reject_str(int reason);

/* ---- end-to-end protection (AUTOSAR E2E Profile 5, Offset 0) ------------------------------ */
/** CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF; AUTOSAR Crc_CalculateCRC16) of `n` bytes,
 *  continuing from `crc` (0xFFFF to start). */
uint16_t cb_can_crc16(uint16_t crc, const uint8_t *p, int n);
/** The E2E CRC of frame f: over data[2..len-1], then the data ID (CB_CAN_E2E_DATA_ID of the
 *  CAN ID) low byte, high byte. f->len must be >= 3. */
uint16_t cb_can_e2e_crc(const cb_can_frame_t *f);
/** Writes the E2E CRC into data[0..1] (little endian). The encoders call it; a test or a
 *  fault injector that edits a frame on purpose calls it to make the edit look genuine.
 *  No-op for f == NULL or len < 3. */
void cb_can_e2e_seal(cb_can_frame_t *f);
/** 1 if f's stored CRC matches cb_can_e2e_crc(f) (0 for NULL / len < 3). */
int cb_can_e2e_ok(const cb_can_frame_t *f);

/* ---- codec ------------------------------------------------------------------------------ */
/** Encodes the command frame of `bus` into *out (FD + BRS, 48 bytes).
 *  @return CB_OK; CB_ERR_ARG (bad bus/mode, NULL, unused slot not zero); CB_ERR_NAN (a NaN
 *  or Inf value); CB_ERR_RANGE (a value not representable on the wire). *out is written only
 *  on CB_OK. No limit check here: limits belong to the receiver (cb_can_rx.h). */
int cb_can_encode_cmd(int bus, const cb_can_cmd_t *cmd, cb_can_frame_t *out);
/** Encodes the state frame of `joint` (FD + BRS, 12 bytes). Same return codes. */
int cb_can_encode_state(int joint, const cb_can_state_t *st, cb_can_frame_t *out);

/** Decodes a command frame (structure only: ID, FD flag, length, E2E CRC, reserved bits, NaN
 *  raw values, mode range). @return CB_OK with *bus and *out set, or CB_ERR_FRAME with *why set
 *  (out untouched). `why` may be NULL. */
int cb_can_decode_cmd(const cb_can_frame_t *f, int *bus, cb_can_cmd_t *out, cb_can_reject_t *why);
/** Decodes a state frame. @return CB_OK with *joint and *out set, or CB_ERR_FRAME + *why. */
int cb_can_decode_state(const cb_can_frame_t *f, int *joint, cb_can_state_t *out,
                        cb_can_reject_t *why);

#endif /* CB_CAN_FRAMES_H */
