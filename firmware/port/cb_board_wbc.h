/**
 * @file cb_board_wbc.h
 * @brief The WBC computer's own I/O below the portable WBC board (firmware/wbc_board,
 *        docs/architecture.md): the five limb CAN buses, the IMU and supply-pressure sample
 *        and the fault-report sink. The twin of cb_board_joint.h.
 *
 * Implemented once per target: the Linux/HIL port (firmware/apps/wbc_fw_io.c: CAN ports,
 * lockstep wiring, LCM CB_FAULT + stderr + faults_wbc.jsonl) and the bare-metal QEMU board
 * (firmware/port/mcu/board_wbc_qemu.c). Everything is called from the one control loop and
 * must not block; nothing allocates. The tick and the clock are cb_board.h's on bare metal
 * and the lockstep's on the HIL target: the board code is handed the time.
 */
#ifndef CB_BOARD_WBC_H
#define CB_BOARD_WBC_H

#include <stdint.h>

#include "can/cb_can_frames.h"

/** Sensors the WBC computer samples once per tick (the IMU on the pelvis, the manifold
 *  pressure sensor, the two sole force/torque sensors of the position-based baseline). */
typedef struct {
    double gyro_rad_s[3]; /**< body rates, base frame */
    double accel_m_s2[3]; /**< specific force, base frame */
    double supply_Pa;     /**< manifold pressure (<= 0 or NaN: no usable sample) */
    double sole_force_N[2][3];
    double sole_moment_Nm[2][3];
} cb_board_wbc_sensors_t;

/** Fault kinds and reactions of a report: the values of proto/lcm/fault.lcm (KIND_*,
 *  REACTION_*), so a port can publish them unchanged (the Linux port checks it). */
enum {
    CB_WBC_FAULT_BOARD_SILENT = 1,
    CB_WBC_FAULT_BOARD_FAULT = 2,
    CB_WBC_FAULT_BOARD_RECOVERED = 3,
    CB_WBC_FAULT_WBC_OVERRUN = 5,
    CB_WBC_FAULT_SUPPLY_LOW = 6,
    CB_WBC_FAULT_SUPPLY_OK = 7,
    CB_WBC_FAULT_NAN_CAN = 9,
    CB_WBC_FAULT_ASSERT = 10,
    CB_WBC_FAULT_CMD_REJECTED = 11,
    CB_WBC_FAULT_TOO_MANY_FAULTS = 12,
    CB_WBC_FAULT_WBC_STEP_FAILED = 13,
    CB_WBC_FAULT_PROTECTIVE_STOP = 14,
    CB_WBC_FAULT_IMU = 15,
};
enum {
    CB_WBC_REACTION_NONE = 0,
    CB_WBC_REACTION_JOINT_INACTIVE = 1,
    CB_WBC_REACTION_DESCENT = 2,
    CB_WBC_REACTION_TORQUE_SCALED = 5,
    CB_WBC_REACTION_SAFE_VALUE = 6,
    CB_WBC_REACTION_REJECTED = 8,
    CB_WBC_REACTION_JOINT_ACTIVE = 9,
    CB_WBC_REACTION_HOLD = 11,
    CB_WBC_REACTION_REARMED = 12,
    CB_WBC_REACTION_KIN_ATTITUDE = 13,
};

/** Which explanation a report carries (the board formats no text: no stdio on bare metal;
 *  a hosted port renders it with wbc_board_fault_text(), firmware/wbc_board/wbc_board_text.c). */
typedef enum {
    CB_WBC_MSG_TEXT = 0, /**< `text` holds it (a port's own report) */
    CB_WBC_MSG_SILENT,   /**< i[0] = age (us, -1 never seen), i[1] = leg/torso actuating */
    CB_WBC_MSG_LATCHED,  /**< i[0] = CAN fault bits, i[1] = command timeout only */
    CB_WBC_MSG_RECOVERED,
    CB_WBC_MSG_LEG_FAULTED, /**< leg/torso board faulted: descent */
    CB_WBC_MSG_LEG_LOST,    /**< leg/torso board lost: descent */
    CB_WBC_MSG_TOO_MANY,    /**< i[0] = boards lost, i[1] = the limit */
    CB_WBC_MSG_SUPPLY_LOW,  /**< d[0] = filtered MPa, d[1] = threshold MPa, d[2] = scale */
    CB_WBC_MSG_SUPPLY_OK,
    CB_WBC_MSG_ASSERT,      /**< s[0] = file, i[0] = line, s[1] = expression */
    CB_WBC_MSG_STEP_FAILED, /**< i[0] = ticks failed, s[0] = status name */
    CB_WBC_MSG_NAN_CAN,
    CB_WBC_MSG_PSTOP,   /**< i[0] = cause (wbc_board.h WBC_PSTOP_*), i[1] = ms since heartbeat */
    CB_WBC_MSG_REARMED, /**< i[0] = ms the protective stop held */
    CB_WBC_MSG_IMU,     /**< i[0] = wbc_imu_fault_t, i[1] = kinematic fallback in use,
                             d[0..2] = filtered rate residual (rad/s) */
} cb_wbc_msg_t;

/** One detection of the WBC board (the strings live for the call only). */
typedef struct {
    int64_t t_us;
    int32_t seq;        /**< 0, 1, ... per board */
    int kind;           /**< CB_WBC_FAULT_* */
    int target;         /**< joint index, -1 if none */
    int reaction;       /**< CB_WBC_REACTION_* */
    int mode;           /**< cmd_mode_t after the reaction */
    int32_t latency_us; /**< from the fault's onset, -1 unknown */
    int32_t detail;
    const char *target_name;
    cb_wbc_msg_t msg; /**< the explanation: CB_WBC_MSG_TEXT with `text`, else the arguments */
    const char *text;
    int64_t i[2];
    double d[3];
    const char *s[2];
} cb_board_wbc_fault_t;

/** This tick's sensor sample (called once per tick, at its start). */
void cb_board_wbc_sample(cb_board_wbc_sensors_t *s);

/** Next received frame of limb bus `bus` (0 .. CB_CAN_N_BUSES-1), non-blocking: 1 with the
 *  frame and its receive time, 0 if none. */
int cb_board_wbc_can_recv(int bus, cb_can_frame_t *f, int64_t *t_us);

/** Queues one frame on limb bus `bus` (now_us: the board clock). A full mailbox drops the
 *  frame (counted by the port). */
void cb_board_wbc_can_send(int bus, const cb_can_frame_t *f, int64_t now_us);

/** One detection, to the port's fault log / telemetry. Must not block. */
void cb_board_wbc_fault(const cb_board_wbc_fault_t *f);

#endif /* CB_BOARD_WBC_H */
