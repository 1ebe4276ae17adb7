/**
 * @file joint_fw_pil.h
 * @brief cb_joint_fw --pil DIR --pil-board NAME (joint_fw_pil.c): one of the 34 boards is the
 *        M4F joint image in QEMU (docs/mcu.md "Processor in the loop", channel joint_pil.h).
 */
#ifndef JOINT_FW_PIL_H
#define JOINT_FW_PIL_H

#include <stdint.h>

#include "can/cb_can_frames.h"
#include "joint/jboard.h"

/** Opens the channel, sends the configuration (the board's joint). 0, or the exit code 3. */
int joint_fw_pil_open(const char *dir, int joint);
/** A frame of the PIL board's bus, delivered this tick (queued for the image). */
void joint_fw_pil_frame(const cb_can_frame_t *f, int64_t t_us);
/** One 5 kHz tick of the board through the image: b->out and the validator counters from its
 *  answer; *state, *have_state: the state frame it sent this tick. 0, or -1 (reason printed). */
int joint_fw_pil_tick(jboard_t *b, uint64_t lockstep_tick, int64_t now_us,
                      const jboard_sensors_t *s, cb_can_frame_t *state, int *have_state);
/** STOP to the image; the figures to stderr and DIR/pil_joint.json. */
void joint_fw_pil_close(const char *run_dir);

#endif /* JOINT_FW_PIL_H */
