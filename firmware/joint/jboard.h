/**
 * @file jboard.h
 * @brief One joint board's firmware logic above the hardware (paper §IV-A): CAN command
 *        frames -> validated command -> jctl_step (L1-L4) -> state frame. Pure C, float, no
 *        heap, no I/O, no clock: the port layer hands in frames, sensor samples and the time.
 *
 * The same code runs in every image: the HIL process cb_joint_fw (34 instances), the host
 * golden-vector recorder (tests/mcu) and the bare-metal Cortex-M4F image (firmware/port/mcu,
 * docs/mcu.md). Calling rules per 5 kHz tick: jboard_on_frame() for every frame the CAN
 * peripheral received since the last tick, then jboard_step(); every CB_WBC_DIVISOR ticks
 * jboard_state_frame() gives the state frame to send.
 */
#ifndef JBOARD_H
#define JBOARD_H

#include <stdint.h>

#include "can/cb_can_frames.h"
#include "can/cb_can_rx.h"
#include "jctl.h"

/** Board sensors of one tick (what the ADCs and the encoder interface deliver). */
typedef struct {
    int32_t encoder_counts;
    float rod_force_N;
    float p_a_Pa, p_b_Pa;
    uint8_t has_pressure;
} jboard_sensors_t;

typedef struct {
    int joint;
    int bus;
    int slot;
    jctl_t ctl;
    cb_can_rx_t rx;     /**< validator of this board's bus (role BOARD) */
    jctl_command_t cmd; /**< latest accepted command, stamped with the board clock */
    jctl_output_t out;  /**< output of the last jboard_step */
    uint8_t state_seq;  /**< sequence counter of the state frames */
} jboard_t;

/** Controller defaults, validator defaults for the joint's bus. CB_OK or CB_ERR_ARG. */
cb_status_t jboard_init(jboard_t *b, int joint);

/** One received frame (frame_t_us: the peripheral's receive stamp, now_us: board clock).
 *  Validated by cb_can_rx (rejections counted in b->rx.stats, never applied); an accepted
 *  command frame updates this board's command from its slot.
 *  @return 1 if a command was applied, 0 if not (ignored or rejected), CB_ERR_ARG. */
int jboard_on_frame(jboard_t *b, const cb_can_frame_t *f, int64_t frame_t_us, int64_t now_us);

/** One 5 kHz tick: jctl_step on the sensors and the latest command; b->out and *out (may be
 *  NULL) get the result. @return the jctl_step status. */
cb_status_t jboard_step(jboard_t *b, const jboard_sensors_t *s, int64_t now_us, jctl_output_t *out);

/** The state frame's fields of the last tick, before encoding (sequence counter advances):
 *  for a caller that checks them (cb_can_guard_state) before cb_can_encode_state. */
void jboard_state_fields(jboard_t *b, cb_can_state_t *st);

/** The state frame of the last tick (sequence counter advances).
 *  @return CB_OK, or the codec's error (out-of-range value: nothing to send). */
int jboard_state_frame(jboard_t *b, cb_can_frame_t *f);

/** jctl fault bits -> CAN fault bits of proto/cb.dbc; jctl active mode -> CAN mode. */
uint16_t jboard_faults_to_can(uint32_t jctl_faults);
cb_can_mode_t jboard_mode_to_can(uint8_t jctl_active);

#endif /* JBOARD_H */
