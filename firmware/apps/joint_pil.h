/**
 * @file joint_pil.h
 * @brief Processor in the loop for one joint board (docs/mcu.md "Processor in the loop"): the
 *        messages between the bare-metal M4F joint image in QEMU (joint_board_main.c on the
 *        PIL joint board, joint_pil_board.c) and its bridge in cb_joint_fw --pil (the other 33
 *        boards stay in cb_joint_fw). Same transport as wbc_pil.h: two named pipes, semihosting.
 *
 * host -> image: one joint_pil_cfg_t, then per 5 kHz tick one joint_pil_tick_t (time, the
 * sensor sample, the CAN frames this board's bus delivered) or STOP; image -> host: one
 * joint_pil_reply_t per tick (the state frame when it sent one, the board's output).
 */
#ifndef JOINT_PIL_H
#define JOINT_PIL_H

#include <stdint.h>

#include "can/cb_can_frames.h"
#include "port/cb_board_joint.h"

#define JOINT_PIL_MAGIC_CFG 0x314A4643u   /* "CFJ1" */
#define JOINT_PIL_MAGIC_TICK 0x314A4954u  /* "TIJ1" */
#define JOINT_PIL_MAGIC_STOP 0x504F5453u  /* "STOP" */
#define JOINT_PIL_MAGIC_REPLY 0x314A4552u /* "REJ1" */
#define JOINT_PIL_MAX_FRAMES 16           /**< frames of the bus per 200 us tick */

typedef struct {
    uint32_t magic, len;
    int32_t joint;
    uint32_t tick_len, reply_len;
    uint32_t pad;
} joint_pil_cfg_t;

typedef struct {
    int64_t t_us;
    cb_can_frame_t f;
} joint_pil_frame_t;

typedef struct {
    uint32_t magic, len;
    uint64_t lockstep_tick;
    int64_t now_us;
    cb_board_joint_sample_t s;
    uint32_t n_frames;
    uint32_t pad;
    joint_pil_frame_t frame[JOINT_PIL_MAX_FRAMES];
} joint_pil_tick_t;

typedef struct {
    uint32_t magic, len;
    uint32_t cost_insn; /**< the tick between the message and the reply, instructions */
    uint32_t overruns;  /**< 200 us SysTick periods missed (image clock) */
    uint32_t n_tx;      /**< 0 or 1: the state frame */
    uint32_t pad;
    cb_can_frame_t tx;
    cb_board_joint_out_t out;
} joint_pil_reply_t;

_Static_assert(sizeof(cb_board_joint_sample_t) == 20 && sizeof(cb_board_joint_out_t) == 48,
               "joint sample / output layout");
_Static_assert(sizeof(joint_pil_cfg_t) == 24 && sizeof(joint_pil_tick_t) == 1336 &&
                   sizeof(joint_pil_reply_t) == 144,
               "message sizes (both targets)");

#endif /* JOINT_PIL_H */
