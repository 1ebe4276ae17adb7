/**
 * @file cb_board_joint.h
 * @brief The joint board's own I/O below jboard (docs/mcu.md): sensor sample of the tick and
 *        the valve output. Implemented by the board file (QEMU: board_qemu.c, replayed from a
 *        recorded input stream).
 */
#ifndef CB_BOARD_JOINT_H
#define CB_BOARD_JOINT_H

#include "joint/jboard.h"
#include "port/cb_board.h"

/** Which joint this board drives (a real board: strapping pins or flash config). */
int cb_board_joint_id(void);

/** Samples encoder, load cell and pressures for this tick; *t_us is the sample time.
 *  @return CB_OK, or CB_ERR_IO if the sample could not be taken. */
int cb_board_joint_sample(jboard_sensors_t *s, int64_t *t_us);

/** End of the tick: drives the servo valve with b->out.valve_current_A (and may record the
 *  whole board output: the QEMU replay writes it to the output trace). */
void cb_board_joint_output(const jboard_t *b, cb_status_t status);

#endif /* CB_BOARD_JOINT_H */
