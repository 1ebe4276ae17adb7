/**
 * @file cb_board_joint.h
 * @brief The joint board's own I/O (docs/mcu.md): the sensor sample of the tick and the tick's
 *        output (the valve current; the rest is the board's diagnostic view, which a board may
 *        log and the QEMU replay board records). Plain types only: the port sits below the
 *        cores (tools/lint/layers.txt); the joint board app (firmware/apps/joint_board_main.c)
 *        converts to and from jboard. Implemented by the board file (QEMU:
 *        firmware/replay/board_replay.c, replayed from a recorded input stream).
 */
#ifndef CB_BOARD_JOINT_H
#define CB_BOARD_JOINT_H

#include <stdint.h>

#include "port/cb_board.h"

/** What the ADCs and the encoder interface deliver in one tick. */
typedef struct {
    int32_t encoder_counts;
    float rod_force_N;
    float p_a_Pa, p_b_Pa;
    uint8_t has_pressure;
} cb_board_joint_sample_t;

/** The tick's output: the valve current to drive, and what the board computed. */
typedef struct {
    float valve_current_A; /**< the servo-valve command */
    float q_rad, dq_rad_s, tau_meas_Nm, force_des_N, force_meas_N;
    uint32_t faults, flags;                        /**< controller fault / flag bits */
    uint8_t active;                                /**< active mode */
    int8_t status;                                 /**< cb_status_t of the step */
    uint32_t rx_accepted, rx_rejected, rx_ignored; /**< CAN validator counters */
} cb_board_joint_out_t;

/** Which joint this board drives (a real board: strapping pins or flash config). */
int cb_board_joint_id(void);

/** Samples encoder, load cell and pressures for this tick; *t_us is the sample time.
 *  @return CB_OK, or CB_ERR_IO if the sample could not be taken. */
int cb_board_joint_sample(cb_board_joint_sample_t *s, int64_t *t_us);

/** End of the tick: drives the servo valve with o->valve_current_A (and may record the
 *  whole output: the QEMU replay writes it to the output trace). */
void cb_board_joint_output(const cb_board_joint_out_t *o);

#endif /* CB_BOARD_JOINT_H */
